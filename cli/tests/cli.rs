//! End-to-end tests of the `brooks` binary.

mod common;

use common::brooks;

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

#[test]
fn run_prints_the_rates_of_a_short_battery() {
    let spec = concat!(env!("CARGO_MANIFEST_DIR"), "/../specs/experiments/box-maze.toml");
    let out = brooks()
        .args([
            "run",
            spec,
            "--arbiter",
            "oracle",
            "--episodes",
            "3",
            "--seed",
            "2",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json = last_json_line(&out.stdout);
    assert_eq!(json["experiment"], "box-maze");
    assert_eq!(json["episodes"], 3);
    let rates = &json["rates"];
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
        assert!(rates[key].is_number(), "missing {key}: {rates}");
    }
    let labels: f64 = [
        "success",
        "miss",
        "bail",
        "wrong_way",
        "collision_accidental",
        "collision_intentional",
    ]
    .iter()
    .map(|k| rates[*k].as_f64().unwrap())
    .sum();
    assert!((labels - 1.0).abs() < 1e-9);
}

#[test]
fn run_writes_a_trace_and_refuses_unknown_arbiters() {
    let dir = tempfile::tempdir().unwrap();
    let trace = dir.path().join("t.jsonl");
    let spec = concat!(env!("CARGO_MANIFEST_DIR"), "/../specs/experiments/box-maze.toml");
    let out = brooks()
        .args([
            "run",
            spec,
            "--arbiter",
            "rule",
            "--episodes",
            "2",
            "--trace",
            trace.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(&trace).unwrap();
    assert_eq!(
        text.lines().filter(|l| l.starts_with("{\"type\":\"episode\"")).count(),
        2
    );
    assert_eq!(text.lines().filter(|l| l.starts_with("{\"type\":\"end\"")).count(), 2);
    // An unknown arbiter is refused before any episode runs, naming the registered ones.
    let bad = brooks().args(["run", spec, "--arbiter", "sne"]).output().unwrap();
    assert_eq!(bad.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&bad.stderr);
    assert!(
        stderr.contains("unknown arbiter `sne`") && stderr.contains("fixed, oracle, priority, random, rule, sen"),
        "{stderr}"
    );
    let missing = brooks().args(["run", "nope.toml"]).output().unwrap();
    assert_eq!(missing.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("nope.toml"));
}

#[test]
fn bench_env_prints_its_speed() {
    let spec = concat!(env!("CARGO_MANIFEST_DIR"), "/../specs/experiments/foraging.toml");
    let out = brooks()
        .args([
            "bench", "env", "--steps", "50", "--warmup", "10", "--spec", spec, "--json",
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json = last_json_line(&out.stdout);
    assert!(json["steps_per_s"].as_f64().unwrap() > 0.0 && json["us_per_step"].as_f64().unwrap() > 0.0);
}

/// Relaxed success is what the environment rewarded: in the box maze (one capture ends the
/// episode), an episode is a relaxed success exactly when its return is the food reward,
/// i.e. a food contact within the env's 80° capture cone — the paper's "unregistered
/// successes" (worlds/src/outcome.rs). With the committed policy and seed 1, some of the first
/// 60 episodes touch the food wider than 45°, so the two successes differ.
#[test]
fn relaxed_success_counts_the_contacts_the_environment_rewarded() {
    let dir = tempfile::tempdir().unwrap();
    let trace = dir.path().join("t.jsonl");
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    let out = brooks()
        .current_dir(root)
        .args([
            "run",
            "specs/experiments/box-maze.toml",
            "--policy",
            "models/sen-default.safetensors",
            "--episodes",
            "60",
            "--seed",
            "1",
            "--json",
            "--trace",
            trace.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let rates = last_json_line(&out.stdout)["rates"].clone();
    let text = std::fs::read_to_string(&trace).unwrap();
    let (mut ends, mut rewarded, mut wide, mut contacts) = (0, 0, 0, 0);
    for line in text.lines() {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        match v["type"].as_str() {
            Some("end") => {
                ends += 1;
                rewarded += usize::from(v["total_reward"].as_f64() == Some(2.0));
            }
            Some("step") => {
                if let Some(az) = v["info"]["contact_azimuth_deg"].as_f64() {
                    contacts += 1;
                    wide += usize::from(az.abs() > 45.0 && az.abs() <= 80.0);
                }
            }
            _ => {}
        }
    }
    assert_eq!(ends, 60);
    let relaxed = rates["relaxed_success"].as_f64().unwrap();
    let strict = rates["success"].as_f64().unwrap();
    assert!(
        (relaxed - rewarded as f64 / 60.0).abs() < 1e-12,
        "{rates}, {rewarded} rewarded"
    );
    assert!(
        wide > 0,
        "no wide contact in these episodes: the test would not tell the two apart"
    );
    assert!(
        (relaxed - strict - wide as f64 / 60.0).abs() < 1e-12,
        "{rates}, {wide} wide contacts"
    );
    // Every contact ends a test episode; those wider than 80° are not relaxed successes.
    assert!(
        relaxed <= contacts as f64 / 60.0 + 1e-12,
        "{rates}, {contacts} contacts"
    );
}

/// The box-maze spec with `edit` applied, written as `name` in `dir`.
fn edited_spec(dir: &std::path::Path, name: &str, edit: impl Fn(String) -> String) -> std::path::PathBuf {
    let spec = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../specs/experiments/box-maze.toml");
    let text = edit(std::fs::read_to_string(spec).unwrap());
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// An inline arena in place of the named box.
fn inline_arena(objects: &str) -> impl Fn(String) -> String + '_ {
    move |text| {
        let text = text.replace("arena = \"box\"\n", "");
        format!("{text}\n[arena]\nname = \"mine\"\n{objects}")
    }
}

#[test]
fn bad_experiments_name_the_file_key_and_reason_and_never_panic() {
    let dir = tempfile::tempdir().unwrap();
    let point =
        |class: &str, at: &str| format!("[[arena.objects]]\nkind = \"point\"\nclass = \"{class}\"\nat = {at}\n");
    // (what, spec, arbiter, what stderr must say)
    let cases: Vec<(&str, std::path::PathBuf, &str, Vec<&str>)> = vec![
        (
            "unknown class",
            edited_spec(dir.path(), "flower.toml", inline_arena(&point("flower", "[1.0, 2.0]"))),
            "rule",
            vec![
                "flower.toml",
                "arena.objects[0].class",
                "unknown object class `flower`",
                "pole, plant",
            ],
        ),
        (
            "malformed object",
            edited_spec(
                dir.path(),
                "malformed.toml",
                inline_arena("[[arena.objects]]\nkind = \"line\"\nclass = \"plant\"\nfrom = [1.0]\n"),
            ),
            "rule",
            vec!["malformed.toml", "arena.objects"],
        ),
        (
            "no objects",
            edited_spec(dir.path(), "empty.toml", inline_arena("objects = []\n")),
            "rule",
            vec!["empty.toml", "arena.objects", "at least one object"],
        ),
        (
            "objects inside one another",
            edited_spec(
                dir.path(),
                "overlap.toml",
                inline_arena(&(point("plant", "[1.0, 2.0]") + &point("plant", "[1.05, 2.0]"))),
            ),
            "rule",
            vec!["overlap.toml", "arena.objects", "object 1", "stands inside object 0"],
        ),
        (
            "unknown arena",
            edited_spec(dir.path(), "arena.toml", |t| {
                t.replace("arena = \"box\"", "arena = \"boxx\"")
            }),
            "rule",
            vec!["arena.toml", "`arena`", "unknown arena `boxx`", "box, donut"],
        ),
        (
            "unknown target class",
            edited_spec(dir.path(), "target.toml", |t| {
                t.replace("class = \"pole\"", "class = \"flower\"")
            }),
            "rule",
            vec!["target.toml", "task.target.class", "unknown object class `flower`"],
        ),
        (
            "unknown loop",
            edited_spec(dir.path(), "loop.toml", |t| {
                t.replace("loops = [\"avoid\", \"approach\"]", "loops = [\"avoid\", \"dock\"]")
            }),
            "rule",
            vec!["loop.toml", "agent.loops", "unknown loop `dock`", "approach, avoid"],
        ),
        (
            "a call rate the loops cannot run at",
            edited_spec(dir.path(), "rate.toml", |t| {
                t.replace("call_rate_hz = 50.0", "call_rate_hz = 25.0")
            }),
            "rule",
            vec![
                "rate.toml",
                "run.call_rate_hz",
                "loop `avoid` cannot run at steps of 0.04 s",
            ],
        ),
        (
            "an episode ending on a loop the agent does not have",
            edited_spec(dir.path(), "end-on.toml", |t| {
                t.replace("episodes = 1000\n", "episodes = 1000\nend_on = [{ loop = \"dock\" }]\n")
            }),
            "rule",
            vec![
                "end-on.toml",
                "run.end_on[0].loop",
                "names loop `dock`",
                "avoid, approach",
            ],
        ),
        (
            "a policy for other loops (the same loops, reordered)",
            edited_spec(dir.path(), "swapped.toml", |t| {
                t.replace("loops = [\"avoid\", \"approach\"]", "loops = [\"approach\", \"avoid\"]")
            }),
            "sen",
            vec![
                "swapped.toml",
                "agent.loops",
                "builtin:sen-default",
                "[\"avoid\", \"approach\"]",
            ],
        ),
    ];
    for (what, path, arbiter, expected) in cases {
        let out = brooks()
            .args(["run", path.to_str().unwrap(), "--arbiter", arbiter, "--episodes", "1"])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{what}: {stderr}");
        assert!(!stderr.contains("panicked"), "{what}: {stderr}");
        for needle in expected {
            assert!(stderr.contains(needle), "{what}: `{needle}` not in {stderr}");
        }
    }
}

#[test]
fn a_run_over_arena_and_coordinate_files_replays_from_anywhere() {
    let dir = tempfile::tempdir().unwrap();
    let experiment = dir.path().join("experiment");
    std::fs::create_dir(&experiment).unwrap();
    // The box as a file of its own, with three more plants inside its inner square, read
    // from a CSV beside it.
    std::fs::write(
        experiment.join("inner.csv"),
        "# plants in the middle\nx_m,y_m\n0,0\n1,1\n-1,1\n",
    )
    .unwrap();
    let arena = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../specs/arenas/box.toml"))
        .unwrap()
        .replace("name = \"box\"", "name = \"box-from-files\"")
        + "\n[[objects]]\nkind = \"file\"\nclass = \"plant\"\npath = \"inner.csv\"\n";
    std::fs::write(experiment.join("arena.toml"), arena).unwrap();
    let spec = edited_spec(&experiment, "maze.toml", |t| {
        t.replace("arena = \"box\"", "arena = { file = \"arena.toml\" }")
    });
    let trace = dir.path().join("t.jsonl");
    let elsewhere = tempfile::tempdir().unwrap();
    let out = brooks()
        .current_dir(elsewhere.path())
        .args(["run", spec.to_str().unwrap(), "--arbiter", "rule", "--episodes", "2"])
        .args(["--trace", trace.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    // Replayed from a third folder, the files are found where the run read them.
    let third = tempfile::tempdir().unwrap();
    let out = brooks()
        .current_dir(third.path())
        .args(["replay", trace.to_str().unwrap(), "--episode", "1"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The procedural bank's disk cache changes speed, not results: a run that writes the
/// snapshot, one that reads it and one without the cache give the same trace, byte for byte.
#[test]
fn the_bank_cache_gives_the_same_traces_as_no_cache() {
    let dir = tempfile::tempdir().unwrap();
    let spec = concat!(env!("CARGO_MANIFEST_DIR"), "/../specs/experiments/box-maze.toml");
    let run = |name: &str, cache: Option<&std::path::Path>| -> (Vec<u8>, String) {
        let trace = dir.path().join(format!("{name}.jsonl"));
        let mut cmd = brooks();
        cmd.args([
            "run",
            spec,
            "--arbiter",
            "rule",
            "--episodes",
            "3",
            "--seed",
            "4",
            "--trace",
        ])
        .arg(&trace);
        match cache {
            Some(folder) => cmd.env("BROOKS_CACHE_DIR", folder).env_remove("BROOKS_BANK_CACHE"),
            None => cmd.env("BROOKS_BANK_CACHE", "off"),
        };
        // The cache says at `info` what it did.
        let out = cmd.env("BROOKS_LOG", "brooks_bat=info").output().unwrap();
        let log = String::from_utf8_lossy(&out.stderr).into_owned();
        assert!(out.status.success(), "{log}");
        (std::fs::read(trace).unwrap(), log)
    };
    let folder = dir.path().join("cache");
    let (uncached, log) = run("uncached", None);
    assert!(!log.contains("echo bank"), "{log}");
    let (writing, log) = run("writing", Some(&folder));
    assert!(log.contains("echo bank built and written"), "{log}");
    let snapshots: Vec<_> = std::fs::read_dir(&folder)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .collect();
    assert_eq!(snapshots.len(), 1, "{snapshots:?}");
    let (reading, log) = run("reading", Some(&folder));
    assert!(log.contains("echo bank read from"), "{log}");
    assert!(uncached == writing && writing == reading, "the traces differ");
    // A damaged snapshot is rebuilt, with the same result.
    let mut bytes = std::fs::read(&snapshots[0]).unwrap();
    let middle = bytes.len() / 2;
    bytes[middle] ^= 0xff;
    std::fs::write(&snapshots[0], &bytes).unwrap();
    let (damaged, log) = run("damaged", Some(&folder));
    assert!(
        log.contains("checksum") && log.contains("echo bank built and written"),
        "{log}"
    );
    assert!(damaged == uncached);
    assert!(
        std::fs::read(&snapshots[0]).unwrap() != bytes,
        "the damaged snapshot was not replaced"
    );
}

#[test]
fn tasks_lists_every_task_with_its_registries() {
    let o = brooks().arg("tasks").output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = String::from_utf8_lossy(&o.stdout);
    let (foraging, docking) = out.split_once("\ndocking: ").unwrap_or_else(|| panic!("{out}"));
    assert!(foraging.starts_with("foraging (default): "), "{out}");
    for line in [
        "loops     approach, avoid",
        "cues      echo",
        "arenas    box, donut",
        "labellers foraging",
        "outcomes  success (success), miss, bail, wrong_way",
    ] {
        assert!(foraging.contains(line), "no `{line}` in:\n{foraging}");
    }
    for line in [
        "loops     approach, avoid, dock, search",
        "cues      spectral",
        "labellers docking",
        "docked (success)",
    ] {
        assert!(docking.contains(line), "no `{line}` in:\n{docking}");
    }
}
