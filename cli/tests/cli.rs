//! End-to-end tests of the `brooks` binary.

use std::process::Command;

fn brooks() -> Command {
    Command::new(env!("CARGO_BIN_EXE_brooks"))
}

fn last_json_line(stdout: &[u8]) -> serde_json::Value {
    let text = String::from_utf8_lossy(stdout);
    let line = text.lines().last().unwrap_or_default();
    serde_json::from_str(line).unwrap_or_else(|e| panic!("last line is not JSON ({e}): {text}"))
}

#[test]
fn demo_prints_rates_for_each_arbiter() {
    let out = brooks()
        .args(["demo", "--episodes", "10", "--seed", "3", "--json"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json = last_json_line(&out.stdout);
    assert_eq!(json["episodes"], 10);
    for arbiter in ["fixed:avoid", "random", "priority"] {
        let r = &json["rates"][arbiter];
        let total: f64 = ["capture", "collision", "time_limit"]
            .iter()
            .map(|k| r[k].as_f64().unwrap())
            .sum();
        assert!((total - 1.0).abs() < 1e-9, "{arbiter}: {r}");
    }
    // Deterministic: the same seed prints the same line.
    let again = brooks()
        .args(["demo", "--episodes", "10", "--seed", "3", "--json"])
        .output()
        .unwrap();
    assert_eq!(out.stdout, again.stdout);
}

#[test]
fn bad_flags_exit_with_usage_error() {
    let out = brooks().args(["demo", "--episodes", "many"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
}
