//! What the end-to-end tests of the binary share: the binary, with an echo-bank cache of the
//! tests' own, and a `brooks view --serve` process.
// Each test crate that includes this module uses a part of it.
#![allow(dead_code)]

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

/// The binary, with the procedural bank's disk cache in the build's temporary folder: the
/// tests share one snapshot and never touch the user's cache (a test may set its own).
pub fn brooks() -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_brooks"));
    cmd.env(
        "BROOKS_CACHE_DIR",
        Path::new(env!("CARGO_TARGET_TMPDIR")).join("bank-cache"),
    );
    cmd
}

/// A fresh trace of `episodes` episodes of the viewer's fixture (the box maze without test
/// boundaries, 1000-step limit) under `arbiter`, seed 1, in `dir`; and the JSON line
/// `brooks run --json` printed for it (its label rates and loop shares).
pub fn fixture_trace(dir: &Path, arbiter: &str, episodes: u32, percepts: bool) -> (PathBuf, serde_json::Value) {
    let spec = format!("{}/tests/fixtures/box-maze-long.toml", env!("CARGO_MANIFEST_DIR"));
    let path = dir.join(format!("{}.jsonl", arbiter.replace(':', "-")));
    let mut cmd = brooks();
    cmd.args(["run", &spec, "--arbiter", arbiter, "--seed", "1"])
        .args(["--episodes", &episodes.to_string(), "--json", "--trace"])
        .arg(&path);
    if percepts {
        cmd.arg("--trace-percepts");
    }
    let out = cmd.output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8_lossy(&out.stdout);
    let json = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    (path, json)
}

/// `brooks view --serve TRACES`, stopped when the test ends, passed or failed.
pub struct Server {
    child: Child,
    /// The address it printed, `http://127.0.0.1:PORT/`.
    pub url: String,
    pub port: u16,
}

impl Server {
    pub fn start(traces: &[&Path]) -> Self {
        let mut child = brooks()
            .args(["view", "--serve"])
            .args(traces)
            .stdout(Stdio::piped())
            .spawn()
            .unwrap();
        let mut line = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut line)
            .unwrap();
        let url = line
            .split_whitespace()
            .find(|w| w.starts_with("http://127.0.0.1:"))
            .unwrap_or_else(|| panic!("no address printed: {line}"))
            .to_string();
        let port = url["http://127.0.0.1:".len()..].trim_end_matches('/').parse().unwrap();
        Self { child, url, port }
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The JSON of a written page: between `<script type="application/json" id="brooks-data">`
/// and `</script>`.
pub fn inline_data(page: &str) -> serde_json::Value {
    let start = page.find(r#"id="brooks-data">"#).unwrap() + r#"id="brooks-data">"#.len();
    let len = page[start..].find("</script>").unwrap();
    serde_json::from_str(&page[start..start + len]).unwrap()
}
