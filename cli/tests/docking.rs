//! `brooks` on the nectar-docking task (`brooks-docking`): the flower's echoes, and the
//! arbiters compared on the same docking episodes.

use std::process::Output;

mod common;

use common::inline_data;

fn brooks(args: &[&str]) -> Output {
    common::brooks().args(args).output().expect("the brooks binary runs")
}

/// `brooks compare SPEC --episodes N --arbiters ARBITERS` and `extra`.
fn compare(spec: &std::path::Path, episodes: &str, arbiters: &str, extra: &[&str]) -> Output {
    let mut args = vec![
        "compare",
        spec.to_str().unwrap(),
        "--episodes",
        episodes,
        "--arbiters",
        arbiters,
    ];
    args.extend_from_slice(extra);
    brooks(&args)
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
    let o = compare(&spec, "4", "utility,subsumption,fixed:search,fixed:dock", &["--json"]);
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
    // Two fixed arbiters of different loops disagree on every step, either way round.
    let differ = |a: &str, b: &str| json["arbiters"][a]["decisions_differ"][b].as_f64().unwrap();
    assert_eq!(differ("fixed:search", "fixed:dock"), 1.0);
    assert_eq!(differ("fixed:dock", "fixed:search"), 1.0);
    assert!(utility["steps"].as_u64().unwrap() >= 4);
    let o = compare(&spec, "1", "rule", &[]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown arbiter `rule`"));
}

#[test]
fn compare_draws_the_docking_figures() {
    let dir = tempfile::tempdir().unwrap();
    let spec = root().join("docking/specs/meadow.toml");
    let figures = dir.path().join("figures");
    let o = compare(&spec, "3", "subsumption", &["--figures", figures.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for what in ["paths", "speed", "outcomes"] {
        for ext in ["png", "svg"] {
            let file = figures.join(format!("meadow-subsumption-{what}.{ext}"));
            assert!(
                std::fs::metadata(&file).map(|m| m.len() > 1000).unwrap_or(false),
                "{}",
                file.display()
            );
        }
    }
    // Every task draws its comparison: the foraging bat's paths among the plants, too.
    let foraging = root().join("specs/experiments/box-maze.toml");
    let o = compare(&foraging, "2", "rule", &["--figures", figures.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for what in ["paths", "speed", "outcomes"] {
        let file = figures.join(format!("box-maze-rule-{what}.png"));
        assert!(std::fs::metadata(&file).is_ok(), "{}", file.display());
    }
}

/// `brooks train` on a docking schedule trains the three-loop SEN with the trainer of the
/// foraging one, and `brooks compare` flies the policy it writes; the committed policy flies too.
#[test]
fn train_writes_a_three_loop_policy_that_compare_flies() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let schedule = root().join("docking/specs/dock-train.toml");
    // The committed schedule with a short warm-up and evaluation, so that a few hundred
    // iterations train; the phase's experiment is named by its absolute path.
    let meadow = root().join("docking/specs/meadow.toml");
    let short = std::fs::read_to_string(&schedule)
        .unwrap()
        .replace("warmup_steps = 5000", "warmup_steps = 256")
        .replace("every = 25000", "every = 200")
        .replace("\nepisodes = 20", "\nepisodes = 2")
        .replace("confirm_episodes = 20", "confirm_episodes = 2")
        .replace("\"meadow.toml\"", &format!("{:?}", meadow.to_str().unwrap()));
    assert!(short.contains("warmup_steps = 256") && short.contains(meadow.to_str().unwrap()));
    let schedule = dir.path().join("dock-train-short.toml");
    std::fs::write(&schedule, short).unwrap();
    let o = brooks(&[
        "train",
        schedule.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--iterations",
        "400",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let spec = root().join("docking/specs/two-flowers.toml");
    for policy in [
        out.join("policy.safetensors"),
        root().join("models/sen-docking.safetensors"),
    ] {
        let o = compare(&spec, "2", "sen", &["--policy", policy.to_str().unwrap()]);
        assert!(
            o.status.success(),
            "{}: {}",
            policy.display(),
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(String::from_utf8_lossy(&o.stdout).contains("| sen |"));
    }
    // The foraging bat's two-loop policy is refused by the three-loop bat, naming both.
    let foraging = root().join("models/sen-default.safetensors");
    let o = compare(&spec, "1", "sen", &["--policy", foraging.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("agent.loops") && err.contains("\"dock\""), "{err}");
}

/// The docking task through the command line: `brooks run` gives the rates `brooks compare`
/// gives on the same seeds, its trace replays exactly, and `brooks view` draws it with the
/// flower and labels its episodes as the battery did.
#[test]
fn run_replay_and_view_fly_the_docking_task() {
    let dir = tempfile::tempdir().unwrap();
    let spec = root().join("docking/specs/meadow.toml");
    let trace = dir.path().join("meadow.jsonl");
    let o = brooks(&[
        "run",
        spec.to_str().unwrap(),
        "--arbiter",
        "subsumption",
        "--episodes",
        "3",
        "--seed",
        "2",
        "--json",
        "--trace",
        trace.to_str().unwrap(),
        "--trace-percepts",
    ]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(stdout.contains("of task docking with arbiter subsumption"), "{stdout}");
    let run: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    assert_eq!(run["task"], "docking");
    let o = compare(&spec, "3", "subsumption", &["--seed", "2", "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let compared: serde_json::Value =
        serde_json::from_str(String::from_utf8_lossy(&o.stdout).lines().last().unwrap()).unwrap();
    assert_eq!(run["rates"], compared["arbiters"]["subsumption"]["rates"]);
    // The header names the task and the arbiter by the names they were registered under.
    let text = std::fs::read_to_string(&trace).unwrap();
    let header: serde_json::Value = serde_json::from_str(text.lines().next().unwrap()).unwrap();
    let label: serde_json::Value = serde_json::from_str(header["label"].as_str().unwrap()).unwrap();
    assert_eq!(
        (label["task"].as_str(), label["arbiter"].as_str()),
        (Some("docking"), Some("subsumption"))
    );
    assert_eq!(header["arbiter"], "subsumption", "not its type's name, `priority`");
    for episode in ["0", "2"] {
        let o = brooks(&["replay", trace.to_str().unwrap(), "--episode", episode]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(String::from_utf8_lossy(&o.stdout).contains("reproduced exactly"));
    }
    // A tampered step no longer replays.
    let tampered = dir.path().join("tampered.jsonl");
    std::fs::write(&tampered, text.replacen("\"step\":3,", "\"step\":4,", 1)).unwrap();
    let o = brooks(&["replay", tampered.to_str().unwrap(), "--episode", "0"]);
    assert_eq!(o.status.code(), Some(1));
    // The viewer rebuilds the meadow (the flower among the plants) and labels every episode
    // with the docking labels, as the battery counted them.
    let page = dir.path().join("meadow.html");
    let o = brooks(&["view", trace.to_str().unwrap(), "--out", page.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let data = inline_data(&std::fs::read_to_string(&page).unwrap());
    let view = &data["episodes"]["0/0"];
    let classes: Vec<&str> = view["arena"]["classes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["name"].as_str().unwrap())
        .collect();
    assert!(classes.contains(&"flower") && classes.contains(&"plant"), "{classes:?}");
    // The flower is drawn as it declares itself; the plant, which declares nothing, by role.
    let flower = view["arena"]["classes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == "flower")
        .unwrap();
    assert_eq!(
        (&flower["colour"], &flower["shape"], &flower["role"]),
        (
            &serde_json::json!("#c2185b"),
            &serde_json::json!("disc"),
            &serde_json::json!("goal")
        )
    );
    assert_eq!(view["loops"], serde_json::json!(["avoid", "search", "dock"]));
    let labels: Vec<&str> = data["traces"][0]["episodes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["outcome"].as_str().unwrap())
        .collect();
    for (label, rate) in run["rates"].as_object().unwrap() {
        let share = labels.iter().filter(|l| **l == label).count() as f64 / labels.len() as f64;
        assert_eq!(Some(share), rate.as_f64(), "{label}: {labels:?} against {run}");
    }
}

/// Bad input names the file and the key: an unknown task, a battery of no episodes, a trace
/// naming a task this program does not have, a trace whose task and experiment disagree.
#[test]
fn unknown_tasks_and_empty_batteries_are_refused_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let meadow = root().join("docking/specs/meadow.toml");
    let text = std::fs::read_to_string(&meadow).unwrap();
    let moth = dir.path().join("moth.toml");
    std::fs::write(&moth, text.replace("task = \"docking\"", "task = \"moth\"")).unwrap();
    let o = brooks(&["run", moth.to_str().unwrap(), "--episodes", "1"]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("moth.toml: key `agent.task`: unknown task `moth`; registered: foraging, docking"),
        "{err}"
    );
    // Without its task the meadow is the default task's, which says what is missing.
    let untasked = dir.path().join("untasked.toml");
    std::fs::write(&untasked, text.replace("task = \"docking\"\n", "")).unwrap();
    let o = brooks(&["run", untasked.to_str().unwrap(), "--episodes", "1"]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("key `agent.cues`") && err.contains("agent.task"), "{err}");
    let o = brooks(&["run", meadow.to_str().unwrap(), "--episodes", "0"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--episodes 0"));
    // A trace of a task this program does not have, and one whose label and spec disagree.
    let trace = dir.path().join("meadow.jsonl");
    let o = brooks(&[
        "run",
        meadow.to_str().unwrap(),
        "--episodes",
        "1",
        "--trace",
        trace.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let recorded = std::fs::read_to_string(&trace).unwrap();
    for (name, from, to, expected) in [
        (
            "moth.jsonl",
            r#"\"task\":\"docking\""#,
            r#"\"task\":\"moth\""#,
            "unknown task `moth`",
        ),
        (
            "mixed.jsonl",
            r#"\"task\":\"docking\""#,
            r#"\"task\":\"foraging\""#,
            "the trace names task `foraging`, but its experiment's `agent.task` is `docking`",
        ),
    ] {
        let bad = dir.path().join(name);
        assert!(recorded.contains(from), "{recorded:.300}");
        std::fs::write(&bad, recorded.replace(from, to)).unwrap();
        let o = brooks(&["replay", bad.to_str().unwrap(), "--episode", "0"]);
        assert_eq!(o.status.code(), Some(1));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(name) && err.contains(expected), "{err}");
        // The viewer still draws the trace, and says where the arena would be why it is not.
        let page = bad.with_extension("html");
        let o = brooks(&["view", bad.to_str().unwrap(), "--out", page.to_str().unwrap()]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let data = inline_data(&std::fs::read_to_string(&page).unwrap());
        let view = &data["episodes"]["0/0"];
        assert!(view["arena"].is_null());
        let why = view["arena_problem"].as_str().unwrap_or_default();
        assert!(why.contains(name) && why.contains(expected), "{why}");
    }
}
