//! `brooks` on the nectar-docking task (`brooks-docking`): the flower's echoes, and the
//! arbiters compared on the same docking episodes.

use std::process::Output;

mod common;

fn brooks(args: &[&str]) -> Output {
    common::brooks().args(args).output().expect("the brooks binary runs")
}

fn root() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

#[test]
fn echo_synth_writes_the_flower_like_any_class_and_its_opening_matters() {
    let dir = tempfile::tempdir().unwrap();
    let energy = |aspect: &str| -> f64 {
        let out = dir.path().join(format!("flower{aspect}.npy"));
        let o = brooks(&[
            "echo",
            "synth",
            "--class",
            "flower",
            "--distance",
            "1",
            "--aspect",
            aspect,
            "--repeats",
            "1",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let m = brooks_worlds::npy::read(&out).unwrap();
        assert_eq!(m.columns, 7000);
        // The echo of an object 1 m away lies 0.8–1.3 m one way.
        m.data[1400..2300].iter().map(|v| v * v).sum()
    };
    let (front, back) = (energy("0"), energy("180"));
    assert!(front > 10.0 * back, "front {front} back {back}");
}

#[test]
fn compare_flies_the_docking_arbiters_on_the_same_episodes() {
    let spec = root().join("docking/specs/two-flowers.toml");
    let o = brooks(&[
        "compare",
        spec.to_str().unwrap(),
        "--episodes",
        "4",
        "--arbiters",
        "utility,subsumption",
        "--json",
    ]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        stdout.contains("| arbiter | docked | collision | wrong_side | lost | timeout |"),
        "{stdout}"
    );
    let json: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    let utility = &json["arbiters"]["utility"];
    let total: f64 = ["docked", "collision", "wrong_side", "lost", "timeout"]
        .iter()
        .map(|l| utility["rates"][l].as_f64().unwrap())
        .sum();
    assert!((total - 1.0).abs() < 1e-9, "{json}");
    let differ = utility["decisions_differ"]["subsumption"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&differ));
    assert!(utility["steps"].as_u64().unwrap() > 0);
    let o = brooks(&[
        "compare",
        spec.to_str().unwrap(),
        "--episodes",
        "1",
        "--arbiters",
        "rule",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown arbiter `rule`"));
}
