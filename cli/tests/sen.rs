//! End-to-end tests of the SEN commands: train, resume, policy inspect, run --policy.

use std::path::{Path, PathBuf};
mod common;

use common::brooks;

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures").join(name)
}

fn train(out: &Path, iterations: u64, resume: Option<&Path>) {
    train_on("tiny-train.toml", out, iterations, resume);
}

fn train_on(spec: &str, out: &Path, iterations: u64, resume: Option<&Path>) {
    let spec = fixture(spec);
    let mut cmd = brooks();
    cmd.args([
        "train",
        spec.to_str().unwrap(),
        "--seed",
        "3",
        "--quiet",
        "--iterations",
        &iterations.to_string(),
        "--out",
        out.to_str().unwrap(),
    ]);
    if let Some(dir) = resume {
        cmd.args(["--resume", dir.to_str().unwrap()]);
    }
    let result = cmd.output().unwrap();
    assert!(result.status.success(), "{}", String::from_utf8_lossy(&result.stderr));
}

/// `dqn.envs = 5`: the bat's environments stepped together, one ring per environment in the
/// checkpoint, and a resume in the middle of their episodes gives the straight run's bytes.
#[test]
fn training_from_five_environments_resumes_bit_identically() {
    let dir = tempfile::tempdir().unwrap();
    let straight = dir.path().join("straight");
    let halves = dir.path().join("halves");
    train_on("tiny-train-envs.toml", &straight, 300, None);
    train_on("tiny-train-envs.toml", &halves, 170, None);
    train_on("tiny-train-envs.toml", &halves, 300, Some(&halves));
    for env in 1..5 {
        let ring = straight.join(format!("checkpoint/replay-{env}.bin"));
        assert!(ring.is_file(), "{} is missing", ring.display());
    }
    assert!(!straight.join("checkpoint/replay-5.bin").exists());
    let state: serde_json::Value =
        serde_json::from_slice(&std::fs::read(halves.join("checkpoint/state.json")).unwrap()).unwrap();
    assert_eq!(state["other_envs"].as_array().map(Vec::len), Some(4));
    let a = std::fs::read(straight.join("policy.safetensors")).unwrap();
    let b = std::fs::read(halves.join("policy.safetensors")).unwrap();
    assert!(a == b, "resumed training differs from straight training");
    // Five environments are not one: the same seed gives another policy.
    let one = dir.path().join("one");
    train(&one, 300, None);
    assert!(std::fs::read(one.join("policy.safetensors")).unwrap() != a);
}

#[test]
fn training_writes_checkpoints_metrics_and_a_policy_and_resumes_bit_identically() {
    let dir = tempfile::tempdir().unwrap();
    let straight = dir.path().join("straight");
    let halves = dir.path().join("halves");
    train(&straight, 400, None);
    train(&halves, 200, None);
    train(&halves, 400, Some(&halves));
    for d in [&straight, &halves] {
        for f in [
            "policy.safetensors",
            "metrics.jsonl",
            "checkpoint/state.json",
            "checkpoint/replay.bin",
        ] {
            assert!(d.join(f).is_file(), "{} is missing", d.join(f).display());
        }
    }
    // The same seed, straight or in two sessions: the same policy file, byte for byte.
    let a = std::fs::read(straight.join("policy.safetensors")).unwrap();
    let b = std::fs::read(halves.join("policy.safetensors")).unwrap();
    assert!(a == b, "resumed training differs from straight training");
    let metrics = std::fs::read_to_string(straight.join("metrics.jsonl")).unwrap();
    let first: serde_json::Value = serde_json::from_str(metrics.lines().next().unwrap()).unwrap();
    for key in ["iteration", "average_return", "loss", "epsilon", "wall_time_s"] {
        assert!(first.get(key).is_some(), "metrics line lacks {key}: {first}");
    }
    // inspect
    let out = brooks()
        .args([
            "policy",
            "inspect",
            straight.join("policy.safetensors").to_str().unwrap(),
            "--json",
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    let json: serde_json::Value = serde_json::from_str(text.lines().last().unwrap()).unwrap();
    assert_eq!(json["actions"], serde_json::json!(["avoid", "approach"]));
    assert_eq!(json["layers"], serde_json::json!([100, 128, 128, 128, 64, 2]));
    assert_eq!(json["iterations"], 400);
    assert_eq!(json["seed"], 3);
    // The policy flies the bat in a battery.
    let spec = Path::new(env!("CARGO_MANIFEST_DIR")).join("../specs/experiments/box-maze.toml");
    let out = brooks()
        .args([
            "run",
            spec.to_str().unwrap(),
            "--policy",
            straight.join("policy.safetensors").to_str().unwrap(),
            "--episodes",
            "2",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    // A damaged policy file is refused with a clear message.
    let damaged = dir.path().join("damaged.safetensors");
    let mut bytes = a.clone();
    let n = bytes.len();
    bytes[n - 5] ^= 0x40;
    std::fs::write(&damaged, &bytes).unwrap();
    let out = brooks()
        .args(["policy", "inspect", damaged.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("hash"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::write(&damaged, &a[..a.len() / 2]).unwrap();
    let out = brooks()
        .args(["policy", "inspect", damaged.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
}

#[test]
fn a_bad_training_spec_names_the_file_and_key() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(fixture("tiny-train.toml"))
        .unwrap()
        .replace("gamma = 0.999", "gamma = 1.5");
    let path = dir.path().join("bad.toml");
    std::fs::write(&path, text).unwrap();
    let out = brooks()
        .args([
            "train",
            path.to_str().unwrap(),
            "--out",
            dir.path().join("o").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.toml") && err.contains("dqn.gamma"), "{err}");
}
