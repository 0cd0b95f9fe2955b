//! Scene files: reading TOML, applying `--set` overrides, rejecting unknown keys, validating
//! values, and hashing what actually ran.
//!
//! Every scene has the keys fixed by DESIGN.md: top-level `kind` and `seed`, and `[run]
//! max_steps` and `[run] threads`. Each kind's schema is a struct in its own module with
//! `#[serde(deny_unknown_fields)]` on every table, so a misspelt key is an error naming the key.
//! [`load`] turns any parse, type or validation failure into [`FedemError::Input`] (exit 2) that
//! names the file, the key path (and the line, when the value came straight from the file) and
//! the rule.

pub mod calibrate;
pub mod dem;
pub mod dem_cohesion;
pub mod fe2;
pub mod fem;
pub mod fem_gradient;
pub mod homogenization;
pub mod rve;
pub mod validate;

use crate::error::{FedemError, Result, Violation};
use serde::Deserialize;
use serde::de::DeserializeOwned;
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

pub use validate::{Validate, Validator};

/// Name used in messages for the scene compiled into the binary.
pub const EMBEDDED: &str = "<embedded default>";

/// The `[run]` table every scene has.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RunSection {
    /// Hard cap on load or time steps; a run stopped by it says so (`stopped_by = "max_steps"`).
    pub max_steps: u64,
    /// Worker threads (rayon pool local to the run); 0 = all available cores. Results do not
    /// depend on it.
    #[serde(default)]
    pub threads: usize,
}

impl RunSection {
    /// Checks `[run]`.
    pub fn validate(&self, v: &mut Validator) {
        v.check(self.max_steps >= 1, "run.max_steps", "must be ≥ 1");
        v.check(
            self.threads <= 1024,
            "run.threads",
            "must be ≤ 1024 (0 = all cores)",
        );
    }

    /// The thread count this run will use.
    pub fn effective_threads(&self) -> usize {
        if self.threads == 0 {
            std::thread::available_parallelism().map_or(1, |n| n.get())
        } else {
            self.threads
        }
    }
}

/// Where a scene's text came from, and the `--set` overrides to apply to it.
#[derive(Debug, Clone)]
pub struct SceneSource {
    /// Path of the scene file; `None` for the embedded default scene.
    pub path: Option<PathBuf>,
    /// The TOML text.
    pub text: String,
    /// `--set key.path=value` overrides, in order.
    pub overrides: Vec<Override>,
}

/// One `--set key.path=value` override.
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    pub key: String,
    pub value: toml::Value,
}

impl Override {
    /// Parses `key.path=value`; the value is read as a TOML value (`1.5`, `true`, `[5, 9]`,
    /// `"text"`); a bare word that is not valid TOML is taken as a string.
    pub fn parse(s: &str) -> Result<Self> {
        let Some((key, raw)) = s.split_once('=') else {
            return Err(FedemError::input(
                "--set",
                None,
                format!("`{s}` must have the form key.path=value"),
            ));
        };
        let key = key.trim();
        if key.is_empty() || key.split('.').any(|p| p.trim().is_empty()) {
            return Err(FedemError::input(
                "--set",
                Some(key),
                "the key must be a dotted path of non-empty names",
            ));
        }
        let raw = raw.trim();
        let value = match toml::from_str::<toml::Table>(&format!("v = {raw}")) {
            Ok(mut t) => t.remove("v").expect("key v was just parsed"),
            Err(_) => toml::Value::String(raw.to_string()),
        };
        Ok(Override {
            key: key.to_string(),
            value,
        })
    }
}

impl SceneSource {
    /// Reads a scene file.
    pub fn from_file(path: &Path, overrides: Vec<Override>) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            FedemError::input(
                &path.display().to_string(),
                None,
                format!("cannot read scene file: {e}"),
            )
        })?;
        Ok(SceneSource {
            path: Some(path.to_path_buf()),
            text,
            overrides,
        })
    }

    /// The embedded default scene.
    pub fn embedded(text: &str, overrides: Vec<Override>) -> Self {
        SceneSource {
            path: None,
            text: text.to_string(),
            overrides,
        }
    }

    /// How the source is named in messages and in summary.json.
    pub fn name(&self) -> String {
        self.path
            .as_ref()
            .map_or_else(|| EMBEDDED.to_string(), |p| p.display().to_string())
    }

    /// A short stem for default output folders (`scenes/biaxial_dense.toml` → `biaxial_dense`).
    pub fn stem(&self) -> String {
        self.path.as_ref().and_then(|p| p.file_stem()).map_or_else(
            || "default".to_string(),
            |s| s.to_string_lossy().into_owned(),
        )
    }

    /// The scene as a TOML table with the overrides applied.
    pub fn table(&self) -> Result<toml::Table> {
        let file = self.name();
        let mut table: toml::Table = self.text.parse().map_err(|e: toml::de::Error| {
            FedemError::Input(vec![Violation {
                file: file.clone(),
                key: None,
                line: e.span().map(|s| line_of(&self.text, s.start)),
                rule: format!("not valid TOML: {}", e.message()),
            }])
        })?;
        for o in &self.overrides {
            set_path(&mut table, &o.key, o.value.clone())?;
        }
        Ok(table)
    }

    /// The `kind` key of the scene (after overrides).
    pub fn kind(&self) -> Result<String> {
        let t = self.table()?;
        match t.get("kind") {
            Some(toml::Value::String(s)) => Ok(s.clone()),
            Some(_) => Err(FedemError::input(
                &self.name(),
                Some("kind"),
                "must be a string",
            )),
            None => Err(FedemError::input(
                &self.name(),
                Some("kind"),
                "missing: every scene names its kind (\"dem\", \"fem\", \"fe2\", \"rve\", \"calibrate\")",
            )),
        }
    }
}

fn line_of(text: &str, byte: usize) -> usize {
    text[..byte.min(text.len())].matches('\n').count() + 1
}

/// Sets `key` (a dotted path; a number indexes an array of tables, `bc.0.value`) to `value`.
fn set_path(table: &mut toml::Table, key: &str, value: toml::Value) -> Result<()> {
    let parts: Vec<&str> = key.split('.').map(str::trim).collect();
    let mut root = toml::Value::Table(std::mem::take(table));
    let r = set_in(&mut root, &parts, 0, key, value);
    if let toml::Value::Table(t) = root {
        *table = t;
    }
    r
}

fn set_in(
    v: &mut toml::Value,
    parts: &[&str],
    depth: usize,
    key: &str,
    value: toml::Value,
) -> Result<()> {
    let head = parts[depth];
    let last = depth + 1 == parts.len();
    let prefix = parts[..depth].join(".");
    match v {
        toml::Value::Table(t) => {
            if last {
                t.insert(head.to_string(), value);
                return Ok(());
            }
            let entry = t
                .entry(head.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            set_in(entry, parts, depth + 1, key, value)
        }
        toml::Value::Array(a) => {
            let n = a.len();
            let i: usize = head.parse().map_err(|_| {
                FedemError::input(
                    "--set",
                    Some(key),
                    format!("`{prefix}` is an array: index it with a number (e.g. {prefix}.0)"),
                )
            })?;
            if i >= n {
                return Err(FedemError::input(
                    "--set",
                    Some(key),
                    format!("`{prefix}` has {n} entries: index {i} is out of range"),
                ));
            }
            if last {
                a[i] = value;
                Ok(())
            } else {
                set_in(&mut a[i], parts, depth + 1, key, value)
            }
        }
        _ => Err(FedemError::input(
            "--set",
            Some(key),
            format!("`{prefix}` is not a table"),
        )),
    }
}

/// A scene parsed into its schema `T`, with what is needed to report it.
#[derive(Debug, Clone)]
pub struct Loaded<T> {
    pub scene: T,
    /// File name for messages and summary.json.
    pub name: String,
    /// Short name for default output folders.
    pub stem: String,
    /// SHA-256 (hex) of the effective scene: the canonical TOML of the table after overrides.
    pub sha256: String,
    /// The effective scene as TOML text (written next to the results).
    pub effective_toml: String,
}

/// Parses, overrides, type-checks and validates a scene of kind `expected_kind`.
///
/// Unknown keys and wrong types are reported with the dotted key path; when the scene has no
/// overrides the line in the file is given too.
pub fn load<T: DeserializeOwned + Validate>(
    src: &SceneSource,
    expected_kind: &str,
) -> Result<Loaded<T>> {
    let name = src.name();
    let table = src.table()?;
    let kind = src.kind()?;
    if kind != expected_kind {
        return Err(FedemError::input(
            &name,
            Some("kind"),
            format!("is \"{kind}\" but this command runs scenes of kind \"{expected_kind}\""),
        ));
    }
    let effective_toml = toml::to_string(&table).map_err(|e| {
        FedemError::input(&name, None, format!("cannot re-serialize the scene: {e}"))
    })?;
    let scene: T = if src.overrides.is_empty() {
        deserialize_str(&src.text, &name)?
    } else {
        let value = toml::Value::Table(table);
        serde_path_to_error::deserialize(value).map_err(|e| {
            let path = e.path().to_string();
            FedemError::Input(vec![Violation {
                file: format!("{name} (with --set overrides)"),
                key: (path != ".").then_some(path),
                line: None,
                rule: e.into_inner().message().to_string(),
            }])
        })?
    };
    let mut v = Validator::new(&name);
    scene.validate(&mut v);
    v.finish()?;
    let sha256 = hex(&Sha256::digest(effective_toml.as_bytes()));
    Ok(Loaded {
        scene,
        name,
        stem: src.stem(),
        sha256,
        effective_toml,
    })
}

fn deserialize_str<T: DeserializeOwned>(text: &str, name: &str) -> Result<T> {
    let de = toml::Deserializer::parse(text).map_err(|e| {
        FedemError::Input(vec![Violation {
            file: name.to_string(),
            key: None,
            line: e.span().map(|s| line_of(text, s.start)),
            rule: format!("not valid TOML: {}", e.message()),
        }])
    })?;
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        FedemError::Input(vec![Violation {
            file: name.to_string(),
            key: (path != ".").then_some(path),
            line: inner.span().map(|s| line_of(text, s.start)),
            rule: inner.message().to_string(),
        }])
    })
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Toy {
        #[allow(dead_code)]
        kind: String,
        #[allow(dead_code)]
        seed: u64,
        run: RunSection,
        material: ToyMat,
    }
    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(non_snake_case)]
    struct ToyMat {
        E: f64,
    }
    impl Validate for Toy {
        fn validate(&self, v: &mut Validator) {
            self.run.validate(v);
            v.positive("material.E", self.material.E);
        }
    }

    const TOY: &str = "kind = \"dem\"\nseed = 1\n[run]\nmax_steps = 10\n[material]\nE = 2.0\n";

    #[test]
    fn loads_and_overrides() {
        let src = SceneSource::embedded(TOY, vec![Override::parse("material.E=5").unwrap()]);
        let l: Loaded<Toy> = load(&src, "dem").unwrap();
        assert_eq!(l.scene.material.E, 5.0);
        assert_eq!(l.scene.run.max_steps, 10);
        let plain: Loaded<Toy> = load(&SceneSource::embedded(TOY, vec![]), "dem").unwrap();
        assert_ne!(plain.sha256, l.sha256, "the hash covers the overrides");
    }

    #[test]
    fn unknown_key_names_key_and_line() {
        let text = TOY.replace("E = 2.0", "E = 2.0\nEE = 1.0");
        let err = load::<Toy>(&SceneSource::embedded(&text, vec![]), "dem").unwrap_err();
        let FedemError::Input(v) = &err else {
            panic!("{err}")
        };
        assert_eq!(v[0].key.as_deref(), Some("material.EE"));
        assert!(v[0].rule.contains("unknown field `EE`"), "{}", v[0].rule);
        assert_eq!(v[0].line, Some(7));
        assert_eq!(err.exit_code(), 2);
        let err = load::<Toy>(
            &SceneSource::embedded(TOY, vec![Override::parse("run.max_stepz=3").unwrap()]),
            "dem",
        )
        .unwrap_err();
        assert!(err.to_string().contains("max_stepz"), "{err}");
    }

    #[test]
    fn wrong_type_and_bad_value_and_wrong_kind() {
        let err = load::<Toy>(
            &SceneSource::embedded(TOY, vec![Override::parse("material.E=abc").unwrap()]),
            "dem",
        )
        .unwrap_err();
        assert!(err.to_string().contains("material.E"), "{err}");
        let err = load::<Toy>(
            &SceneSource::embedded(TOY, vec![Override::parse("material.E=-1").unwrap()]),
            "dem",
        )
        .unwrap_err();
        assert!(err.to_string().contains("material.E") && err.to_string().contains("> 0"));
        let err = load::<Toy>(&SceneSource::embedded(TOY, vec![]), "fem").unwrap_err();
        assert!(err.to_string().contains("kind"), "{err}");
    }

    #[test]
    fn override_parse_forms() {
        assert_eq!(
            Override::parse("a.b=[5, 9]").unwrap().value,
            toml::Value::Array(vec![5.into(), 9.into()])
        );
        assert_eq!(
            Override::parse("a=fem").unwrap().value,
            toml::Value::String("fem".into())
        );
        assert!(Override::parse("novalue").is_err());
        // Arrays of tables are indexed by number.
        let text = format!("{TOY}[[bc]]\ngroup = \"top\"\n[[bc]]\ngroup = \"left\"\n");
        let src = SceneSource::embedded(&text, vec![Override::parse("bc.1.group=right").unwrap()]);
        let t = src.table().unwrap();
        assert_eq!(t["bc"][1]["group"].as_str(), Some("right"));
        for bad in ["bc.2.group=x", "bc.first.group=x", "seed.x=1"] {
            let src = SceneSource::embedded(&text, vec![Override::parse(bad).unwrap()]);
            let err = src.table().unwrap_err().to_string();
            assert!(err.contains(bad.split('=').next().unwrap()), "{err}");
        }
        assert!(Override::parse("a..b=1").is_err());
    }
}
