//! Shared by the command-line tests: the real `fedem` binary (progress bars off), the shipped
//! scenes, and fresh output folders.
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::{Command, Output};

/// The `fedem` binary of this build, with `FEDEM_PROGRESS=0` (no progress bars on stderr).
pub fn fedem() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_fedem"));
    c.env("FEDEM_PROGRESS", "0");
    c
}

/// Runs `fedem args…` to completion and returns its status and output.
pub fn output(args: &[&str]) -> Output {
    fedem().args(args).output().expect("fedem runs")
}

/// Runs `fedem args…`, asserts exit 0 (with its stderr in the message) and returns stdout
/// followed by stderr.
pub fn run_ok(args: &[&str]) -> String {
    let o = output(args);
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(o.status.success(), "{args:?}: {err}");
    String::from_utf8_lossy(&o.stdout).to_string() + &err
}

/// A shipped scene, `scenes/NAME`.
pub fn scene(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(name)
}

/// [`scene`] as a command-line argument.
pub fn scene_arg(name: &str) -> String {
    scene(name).display().to_string()
}

/// An output folder that is removed when it goes out of scope, unless the thread is
/// panicking: a failed test leaves its outputs for a look, a passing one leaves nothing in
/// the temporary directory.
pub struct TempOut(PathBuf);

impl std::ops::Deref for TempOut {
    type Target = std::path::Path;
    fn deref(&self) -> &std::path::Path {
        &self.0
    }
}

impl AsRef<std::path::Path> for TempOut {
    fn as_ref(&self) -> &std::path::Path {
        &self.0
    }
}

impl AsRef<std::ffi::OsStr> for TempOut {
    fn as_ref(&self) -> &std::ffi::OsStr {
        self.0.as_os_str()
    }
}

impl Drop for TempOut {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            std::fs::remove_dir_all(&self.0).ok();
        }
    }
}

/// A fresh, empty output folder of this test process, unique per call (a counter), so that
/// tests running in parallel threads never share one; named after the test crate; removed
/// when the returned guard is dropped without a panic ([`TempOut`]).
pub fn tmp(name: &str) -> TempOut {
    static NEXT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let k = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let d = std::env::temp_dir().join(format!(
        "fedem-{}-{}-{name}-{k}",
        env!("CARGO_CRATE_NAME"),
        std::process::id()
    ));
    std::fs::remove_dir_all(&d).ok();
    TempOut(d)
}

/// Runs `fedem dem SCENE --out OUT --set s…` (one `--set` per entry of `sets`) into a fresh
/// `out`, asserts exit 0 (with its stderr in the message) and returns its summary.json.
pub fn dem_ok<S: AsRef<str>>(
    scene: &std::path::Path,
    out: &std::path::Path,
    sets: &[S],
) -> serde_json::Value {
    std::fs::remove_dir_all(out).ok();
    let mut args = vec![
        "dem".to_string(),
        scene.display().to_string(),
        "--out".into(),
        out.display().to_string(),
    ];
    for s in sets {
        args.push("--set".into());
        args.push(s.as_ref().to_string());
    }
    let o = fedem().args(&args).output().expect("fedem runs");
    assert_eq!(
        o.status.code(),
        Some(0),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let text = std::fs::read_to_string(out.join("summary.json"))
        .unwrap_or_else(|e| panic!("{}: {e}", out.join("summary.json").display()));
    serde_json::from_str(&text).expect("summary.json parses")
}
