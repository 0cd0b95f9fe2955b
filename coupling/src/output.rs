//! What every command writes: the output folder and `summary.json` (the fixed contract of
//! DESIGN.md), and the progress bar of long runs.

use crate::error::{FedemError, Result};
use crate::scene::Loaded;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The main response curve of a run (`curve` in summary.json).
#[derive(Debug, Clone, Default, Serialize, PartialEq)]
pub struct Curve {
    pub x_label: String,
    pub y_label: String,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
}

/// The counts that apply to a run (`counts` in summary.json); absent ones are omitted.
#[derive(Debug, Clone, Default, Serialize, PartialEq)]
pub struct Counts {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub particles: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bonds: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub broken_bonds: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub steps: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub elements: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dofs: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gauss_points: Option<u64>,
}

/// How a run ended (`stopped_by`).
#[derive(Debug, Clone, PartialEq)]
pub enum StoppedBy {
    Completed,
    MaxSteps,
    Failure(String),
}

impl Serialize for StoppedBy {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        match self {
            StoppedBy::Completed => s.serialize_str("completed"),
            StoppedBy::MaxSteps => s.serialize_str("max_steps"),
            StoppedBy::Failure(m) => s.serialize_str(&format!("failure: {m}")),
        }
    }
}

/// `summary.json`. The fields up to `results` are fixed by DESIGN.md; `extra` holds
/// command-specific sections (timers, per-step reports) at the top level.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub fedem_version: String,
    pub command: String,
    pub scene: String,
    pub scene_sha256: String,
    pub seed: u64,
    pub threads: usize,
    pub wall_s: f64,
    pub stopped_by: StoppedBy,
    pub curve: Curve,
    pub counts: Counts,
    pub throughput: serde_json::Map<String, serde_json::Value>,
    pub results: serde_json::Map<String, serde_json::Value>,
    #[serde(flatten)]
    pub extra: serde_json::Map<String, serde_json::Value>,
}

impl Summary {
    /// A summary for the scene `loaded`, started at `start`, with the wall time taken now.
    pub fn new<T>(
        command: &str,
        loaded: &Loaded<T>,
        seed: u64,
        threads: usize,
        start: Instant,
    ) -> Self {
        Summary {
            fedem_version: env!("CARGO_PKG_VERSION").to_string(),
            command: command.to_string(),
            scene: loaded.name.clone(),
            scene_sha256: loaded.sha256.clone(),
            seed,
            threads,
            wall_s: start.elapsed().as_secs_f64(),
            stopped_by: StoppedBy::Completed,
            curve: Curve::default(),
            counts: Counts::default(),
            throughput: serde_json::Map::new(),
            results: serde_json::Map::new(),
            extra: serde_json::Map::new(),
        }
    }

    /// Writes `dir/summary.json`. A NaN or infinite number in the output is a numerical
    /// failure, never a result: the maps hold only what [`finite_json`] let through, and a
    /// non-finite point of the curve (which serde_json would silently write as `null`) makes
    /// this write the summary as a failure instead (`stopped_by = "failure: curve.y[k] is
    /// NaN …"` unless the run has failed already, the curve kept up to the last finite
    /// point) and return that error.
    pub fn write(&self, dir: &OutDir) -> Result<PathBuf> {
        let c = &self.curve;
        let bad = (c.x.iter().map(|x| ("x", x)))
            .enumerate()
            .chain(c.y.iter().map(|y| ("y", y)).enumerate())
            .filter(|(_, (_, v))| !v.is_finite())
            .min_by_key(|(k, _)| *k);
        if let Some((k, (axis, v))) = bad {
            let e = FedemError::numerical(
                format!(
                    "curve.{axis}[{k}] ({}) is {v}",
                    if axis == "x" { &c.x_label } else { &c.y_label }
                ),
                "summary.json curve",
                format!("point {k} of the response curve"),
            );
            let mut failed = self.clone();
            failed.curve.x.truncate(k);
            failed.curve.y.truncate(k);
            // A run that failed already keeps its own failure (the curve is cut all the same).
            if !matches!(failed.stopped_by, StoppedBy::Failure(_)) {
                failed.stopped_by = StoppedBy::Failure(e.to_string());
            }
            failed.write(dir)?;
            return Err(e);
        }
        let value = serde_json::to_value(self).map_err(|e| {
            FedemError::numerical(
                format!("summary not serializable: {e}"),
                "summary.json",
                "at the end of the run",
            )
        })?;
        let path = dir.file("summary.json");
        let text = serde_json::to_string_pretty(&value).expect("a Value always serializes");
        std::fs::write(&path, text).map_err(|e| FedemError::io(&path, e))?;
        Ok(path)
    }

    /// Ends the run as a failure: records `e` in `stopped_by` ("failure: …"), takes the wall
    /// time from `start`, writes the summary and returns `e` to propagate (or the I/O error
    /// of the write). For a failure found while the results are being written, so that the
    /// folder holds this run's failure, not an earlier run's summary.
    pub fn fail(&mut self, dir: &OutDir, start: Instant, e: FedemError) -> FedemError {
        self.stopped_by = StoppedBy::Failure(e.to_string());
        self.wall_s = start.elapsed().as_secs_f64();
        match self.write(dir) {
            Ok(_) => e,
            Err(FedemError::Numerical { .. }) => e,
            Err(io) => io,
        }
    }
}

/// Converts a finite f64 into JSON, or reports where a non-finite one appeared.
pub fn finite_json(x: f64, what: &str) -> Result<serde_json::Value> {
    serde_json::Number::from_f64(x)
        .map(serde_json::Value::Number)
        .ok_or_else(|| FedemError::numerical(format!("{what} is {x}"), what, "at output"))
}

/// The output folder of a command.
#[derive(Debug, Clone)]
pub struct OutDir {
    root: PathBuf,
}

impl OutDir {
    /// Creates `dir` (and parents).
    pub fn create(dir: &Path) -> Result<Self> {
        std::fs::create_dir_all(dir).map_err(|e| FedemError::io(dir, e))?;
        Ok(OutDir {
            root: dir.to_path_buf(),
        })
    }

    /// Creates `dir` for a new run and removes the `summary.json` an earlier run left in it:
    /// until this run writes its own, the folder shows no summary next to the new
    /// `scene.toml` (a run that then fails on input leaves none; a numerical failure writes
    /// its own with `stopped_by = "failure: …"`).
    pub fn create_for_run(dir: &Path) -> Result<Self> {
        let out = OutDir::create(dir)?;
        let stale = out.file("summary.json");
        match std::fs::remove_file(&stale) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(FedemError::io(&stale, e)),
            _ => Ok(out),
        }
    }

    /// The folder itself.
    pub fn path(&self) -> &Path {
        &self.root
    }

    /// A file inside the folder.
    pub fn file(&self, name: &str) -> PathBuf {
        self.root.join(name)
    }
}

/// Runs `f` in a rayon pool of `threads` workers local to this run (no global pool is
/// touched, so two runs in one process do not interfere).
pub fn with_threads<R: Send>(threads: usize, f: impl FnOnce() -> R + Send) -> R {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .build()
        .expect("a rayon pool of a few threads can always be built");
    pool.install(f)
}

/// A progress bar for long runs (drawn on stderr, hidden when stderr is not a terminal or
/// `FEDEM_PROGRESS=0`).
pub fn progress(len: u64, what: &str) -> indicatif::ProgressBar {
    let hidden = std::env::var("FEDEM_PROGRESS").is_ok_and(|v| v == "0");
    let pb = if hidden {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(len)
    };
    pb.set_style(
        indicatif::ProgressStyle::with_template(
            "{prefix:>10} [{elapsed_precise}] {wide_bar} {pos}/{len} {msg}",
        )
        .expect("template is valid"),
    );
    pb.set_prefix(what.to_string());
    pb
}

#[cfg(test)]
mod tests {
    use super::*;

    fn summary() -> Summary {
        let loaded = Loaded {
            scene: (),
            name: "test.toml".into(),
            stem: "test".into(),
            sha256: "0".into(),
            effective_toml: String::new(),
        };
        Summary::new("run", &loaded, 1, 1, Instant::now())
    }

    fn read(dir: &OutDir) -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(dir.file("summary.json")).unwrap()).unwrap()
    }

    /// A new run's folder loses the summary an earlier run left; a NaN in the curve is
    /// written as a failure naming the point (not as `null`), and `fail` records the error.
    #[test]
    fn stale_summaries_go_and_failures_are_written() {
        let dir = std::env::temp_dir().join(format!("fedem-output-test-{}", std::process::id()));
        let out = OutDir::create(&dir).unwrap();
        summary().write(&out).unwrap();
        let out = OutDir::create_for_run(&dir).unwrap();
        assert!(!out.file("summary.json").exists());

        let mut s = summary();
        s.curve = Curve {
            x_label: "λ".into(),
            y_label: "force".into(),
            x: vec![0.0, 0.5, 1.0],
            y: vec![0.0, 2.0, f64::NAN],
        };
        let e = s.write(&out).unwrap_err();
        assert_eq!(e.exit_code(), 3);
        let j = read(&out);
        let stopped = j["stopped_by"].as_str().unwrap();
        assert!(
            stopped.starts_with("failure: ") && stopped.contains("curve.y[2]"),
            "{stopped}"
        );
        assert_eq!(j["curve"]["y"].as_array().unwrap().len(), 2);

        let mut s = summary();
        let e = s.fail(
            &out,
            Instant::now(),
            finite_json(f64::NAN, "scf").unwrap_err(),
        );
        assert!(e.to_string().contains("scf is NaN"), "{e}");
        assert!(
            read(&out)["stopped_by"]
                .as_str()
                .unwrap()
                .contains("scf is NaN")
        );
        std::fs::remove_dir_all(&dir).ok();
    }
}
