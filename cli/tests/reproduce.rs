//! End-to-end tests of `brooks reproduce`, `merge`, `replay` and `compare` at a tiny scale:
//! the outputs exist, sharding and the thread count change nothing, traces replay exactly.

use serde_json::Value;
use std::path::Path;
mod common;

use common::brooks;

/// A reproduction at 0.4 % of the paper's episode counts with the oracle arbiter (which
/// needs no trained policy and succeeds often enough for the heat map's successes-only rule).
fn reproduce(out: &Path, extra: &[&str], threads: &str) -> Value {
    let mut cmd = brooks();
    cmd.env("RAYON_NUM_THREADS", threads).args([
        "reproduce",
        "--out",
        out.to_str().unwrap(),
        "--episodes-scale",
        "0.004",
        "--arbiter",
        "oracle",
        "--only",
        "box-maze,trap-box,actuator-noise,heat-map",
        "--quiet",
        "--json",
    ]);
    cmd.args(extra);
    let result = cmd.output().unwrap();
    assert!(result.status.success(), "{}", String::from_utf8_lossy(&result.stderr));
    let text = String::from_utf8_lossy(&result.stdout);
    serde_json::from_str(text.lines().last().unwrap_or("null")).unwrap_or(Value::Null)
}

/// results.json without its wall times.
fn results(dir: &Path) -> Value {
    let mut v: Value = serde_json::from_slice(&std::fs::read(dir.join("results.json")).unwrap()).unwrap();
    v["seconds"] = Value::Null;
    if let Some(b) = v["batteries"].as_object_mut() {
        for battery in b.values_mut() {
            battery["seconds"] = Value::Null;
            battery["episodes_per_s"] = Value::Null;
        }
    }
    v
}

#[test]
fn reproduce_writes_results_figures_and_traces_and_shards_merge_to_the_same_results() {
    let tmp = tempfile::tempdir().unwrap();
    let whole = tmp.path().join("whole");
    let summary = reproduce(&whole, &[], "2");
    for name in ["box-maze", "trap-box", "actuator-noise", "heat-map"] {
        let rates = &summary["batteries"][name]["rates"];
        for key in [
            "success",
            "relaxed_success",
            "collision",
            "collision_accidental",
            "collision_intentional",
            "miss",
            "bail",
            "wrong_way",
        ] {
            assert!(rates[key].is_number(), "{name}: {key} missing in {rates}");
        }
        assert!(whole.join(format!("traces/{name}.jsonl")).is_file());
        for ext in ["png", "svg"] {
            assert!(whole.join(format!("figures/outcomes-{name}.{ext}")).is_file());
        }
    }
    assert!(summary["batteries"]["box-maze"]["paper"]["success"].as_f64() == Some(0.946));
    // Counted as the paper counts: the relaxed successes are successes, the labels sum to one.
    let box_maze = &summary["batteries"]["box-maze"];
    let reported = &box_maze["as_reported"];
    assert_eq!(reported["success"], box_maze["rates"]["relaxed_success"], "{box_maze}");
    let total: f64 = ["success", "collision", "miss", "bail", "wrong_way"]
        .iter()
        .map(|k| reported[*k].as_f64().unwrap_or(f64::NAN))
        .sum();
    assert!((total - 1.0).abs() < 1e-9, "{reported}");
    // In results.json, Δ is as reported − paper.
    let written = &results(&whole)["batteries"]["box-maze"];
    let (ours, paper) = (
        written["as_reported"]["success"].as_f64(),
        written["paper"]["success"].as_f64(),
    );
    let diff = written["difference"]["success"].as_f64();
    assert!(
        matches!((ours, paper, diff), (Some(o), Some(p), Some(d)) if (o - p - d).abs() < 1e-12),
        "{written}"
    );
    // Loop shares by loop name, every loop of the bat.
    for window in ["loop_share_first_100", "loop_share_last_20"] {
        let shares = &summary[window];
        let total: f64 = ["avoid", "approach"]
            .iter()
            .map(|l| shares[*l].as_f64().unwrap_or(f64::NAN))
            .sum();
        assert!((total - 1.0).abs() < 1e-9, "{window}: {shares}");
    }
    assert!(summary["seconds"].is_number());
    for f in [
        "heat-map-approach.png",
        "heat-map-avoid.svg",
        "heat-map-confident.svg",
        "episode-box-maze.png",
        "episode-box-maze.svg",
    ] {
        assert!(whole.join("figures").join(f).is_file(), "{f} missing");
    }
    let md = std::fs::read_to_string(whole.join("results.md")).unwrap();
    assert!(md.contains("| success |") && md.contains("as reported") && md.contains("paper"));

    // The thread count changes nothing.
    let single = tmp.path().join("single-thread");
    reproduce(&single, &[], "1");
    assert_eq!(results(&single), results(&whole));

    // Two shards, merged, give the single run's results.
    let (a, b) = (tmp.path().join("shard0"), tmp.path().join("shard1"));
    reproduce(&a, &["--shard", "0/2"], "2");
    reproduce(&b, &["--shard", "1/2"], "2");
    assert!(a.join("partial-0-of-2.json").is_file());
    let merged = tmp.path().join("merged");
    let out = brooks()
        .args([
            "merge",
            a.to_str().unwrap(),
            b.to_str().unwrap(),
            "--out",
            merged.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(results(&merged), results(&whole));
    // A missing shard is refused.
    let out = brooks()
        .args([
            "merge",
            a.to_str().unwrap(),
            "--out",
            tmp.path().join("m2").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));

    // Every traced episode replays exactly.
    let trace = whole.join("traces/box-maze.jsonl");
    let out = brooks()
        .args(["replay", trace.to_str().unwrap(), "--episode", "0"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stdout).contains("reproduced exactly"));
    // A tampered trace does not.
    let text = std::fs::read_to_string(&trace).unwrap();
    let tampered = tmp.path().join("tampered.jsonl");
    std::fs::write(&tampered, text.replacen("\"reward\":0.0", "\"reward\":0.5", 1)).unwrap();
    let out = brooks()
        .args(["replay", tampered.to_str().unwrap(), "--episode", "0"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
}

#[test]
fn compare_runs_the_same_episodes_under_each_arbiter() {
    let spec = Path::new(env!("CARGO_MANIFEST_DIR")).join("../specs/experiments/box-maze.toml");
    let out = brooks()
        .args([
            "compare",
            spec.to_str().unwrap(),
            "--arbiters",
            "rule,oracle,fixed:avoid",
            "--episodes",
            "3",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("| oracle |") && text.contains("| fixed:avoid |"));
    let json: Value = serde_json::from_str(text.lines().last().unwrap()).unwrap();
    assert_eq!(json["task"], "foraging");
    assert_eq!(json["arbiters"]["fixed:avoid"]["rates"]["success"], 0.0);
    // Every loop is in the table and the JSON: fixed:avoid never lets approach drive.
    assert!(text.contains("avoid 100.0, approach 0.0"), "{text}");
    assert_eq!(json["arbiters"]["fixed:avoid"]["loop_shares"]["avoid"], 1.0);
    assert_eq!(json["arbiters"]["fixed:avoid"]["loop_shares"]["approach"], 0.0);
    // A fixed arbiter and the rule disagree on some steps; fixed:avoid with itself never.
    let differ = &json["arbiters"]["fixed:avoid"]["decisions_differ"];
    assert!(differ["rule"].as_f64().unwrap() > 0.0, "{differ}");
    let oracle = &json["arbiters"]["oracle"]["loop_shares"];
    let total = oracle["avoid"].as_f64().unwrap() + oracle["approach"].as_f64().unwrap();
    assert!((total - 1.0).abs() < 1e-12, "{oracle}");
}
