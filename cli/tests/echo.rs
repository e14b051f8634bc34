//! End-to-end tests of `brooks echo`: the built binary, run in a temporary folder.
//!
//! `brooks echo bank export` is not run here: every bank it can export has the full reference
//! grid (3640 files, ≈ 200 MB even at one repeat). Its parts are tested elsewhere: the bank
//! specs in `cli/src/echo.rs`, `write_layout` in `brooks-worlds`.

use brooks_worlds::npy::{self, Matrix};
use std::path::{Path, PathBuf};
use std::process::Output;

mod common;

fn brooks(args: &[&str]) -> Output {
    common::brooks().args(args).output().expect("the brooks binary runs")
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn ok(args: &[&str]) -> Output {
    let out = brooks(args);
    assert!(out.status.success(), "brooks {args:?} failed: {}", stderr(&out));
    out
}

/// The command fails with exit code 1 (not a usage error) and says something containing `want`.
fn fails(args: &[&str], want: &str) -> String {
    let out = brooks(args);
    let message = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "brooks {args:?}: {message}");
    assert!(message.starts_with("brooks: "), "{message}");
    assert!(
        message.contains(want),
        "brooks {args:?}: expected {want:?} in {message}"
    );
    message
}

fn path_str(p: &Path) -> &str {
    p.to_str().expect("temporary paths are UTF-8")
}

/// `brooks echo synth` of a procedural pole into `dir/name`, with extra flags.
fn synth_pole(dir: &Path, name: &str, extra: &[&str]) -> PathBuf {
    let out = dir.join(name);
    let mut args = vec!["echo", "synth", "--bank", "procedural", "--class", "pole"];
    args.extend_from_slice(extra);
    args.extend_from_slice(&["--out", path_str(&out)]);
    ok(&args);
    out
}

struct Row {
    envelope: Vec<f64>,
    observation: Vec<f64>,
}

/// `brooks echo envelope FILE --json`: exactly one JSON line.
fn envelopes(file: &Path) -> Vec<Row> {
    let out = ok(&["echo", "envelope", path_str(file), "--json"]);
    let text = String::from_utf8_lossy(&out.stdout);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 1, "{text}");
    let json: serde_json::Value = serde_json::from_str(lines[0]).unwrap_or_else(|e| panic!("{e}: {text}"));
    let numbers = |v: &serde_json::Value| -> Vec<f64> {
        v.as_array()
            .unwrap_or_else(|| panic!("not an array: {v}"))
            .iter()
            .map(|x| x.as_f64().unwrap_or_else(|| panic!("not a number: {x}")))
            .collect()
    };
    json["rows"]
        .as_array()
        .unwrap_or_else(|| panic!("no rows: {json}"))
        .iter()
        .map(|r| Row {
            envelope: numbers(&r["envelope"]),
            observation: numbers(&r["observation"]),
        })
        .collect()
}

#[test]
fn synth_writes_seeded_raw_recordings_with_the_emission_leak() {
    let tmp = tempfile::tempdir().unwrap();
    let flags = ["--distance", "1", "--azimuth", "0", "--repeats", "3"];
    let a = synth_pole(tmp.path(), "a.npy", &flags);
    let m = npy::read(&a).unwrap();
    assert_eq!((m.rows, m.columns), (3, 7000));
    for r in 0..3 {
        let row = m.row(r).unwrap();
        let peak = row[100..200].iter().fold(0.0f64, |p, v| p.max(v.abs()));
        assert!((800.0..=1300.0).contains(&peak), "row {r}: emission peak {peak}");
    }
    let again = synth_pole(tmp.path(), "b.npy", &flags);
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&again).unwrap());
    let other = synth_pole(tmp.path(), "c.npy", &[&flags[..], &["--seed", "2"]].concat());
    assert_ne!(std::fs::read(&a).unwrap(), std::fs::read(&other).unwrap());
}

#[test]
fn envelope_json_holds_the_raw_bins_and_the_thresholded_observation() {
    let tmp = tempfile::tempdir().unwrap();
    let file = synth_pole(tmp.path(), "pole.npy", &["--distance", "1", "--repeats", "3"]);
    let rows = envelopes(&file);
    assert_eq!(rows.len(), 3);
    for (r, row) in rows.iter().enumerate() {
        assert_eq!(row.envelope.len(), 56, "row {r}");
        assert_eq!(row.observation.len(), 50, "row {r}");
        for (k, (raw, obs)) in row.envelope.iter().zip(&row.observation).enumerate() {
            if *raw < 0.75 {
                assert_eq!(*obs, 0.0, "row {r}, bin {k}: raw {raw}");
            } else {
                // JSON numbers parse back to within an ulp or so.
                assert!(
                    (obs - raw / 5.73).abs() <= 1e-12 * obs.abs(),
                    "row {r}, bin {k}: {raw} → {obs}"
                );
            }
        }
        // The pole's packet at 1 m (docs/reference-model.md §2: bins 13–18 on the measured echoes).
        assert!(
            row.observation[12..=16].iter().any(|v| *v > 0.0),
            "row {r}: {:?}",
            &row.observation[10..20]
        );
    }
    // The human-readable form: a header and one line per row.
    let out = ok(&["echo", "envelope", path_str(&file)]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(text.lines().count(), 2 + 3, "{text}");
    assert!(text.contains("pole.npy"), "{text}");
}

#[test]
fn a_pole_on_the_left_is_louder_in_the_left_ear() {
    let tmp = tempfile::tempdir().unwrap();
    let echo_energy = |ear: &str| -> f64 {
        let name = format!("{ear}.npy");
        let flags = ["--distance", "1", "--azimuth", "20", "--repeats", "2", "--ear", ear];
        let rows = envelopes(&synth_pole(tmp.path(), &name, &flags));
        rows.iter().map(|r| r.envelope[10..=20].iter().sum::<f64>()).sum()
    };
    let (left, right) = (echo_energy("left"), echo_energy("right"));
    assert!(left > right, "left {left}, right {right}");
}

#[test]
fn envelope_refuses_files_of_the_wrong_shape_or_with_nan() {
    let tmp = tempfile::tempdir().unwrap();
    let short = tmp.path().join("short-rows.npy");
    let m = Matrix {
        rows: 2,
        columns: 100,
        data: vec![0.0; 200],
    };
    npy::write(&short, &m).unwrap();
    let message = fails(&["echo", "envelope", path_str(&short)], "short-rows.npy");
    assert!(message.contains("(2, 100)"), "{message}");

    let nan = tmp.path().join("with-nan.npy");
    let mut m = Matrix {
        rows: 2,
        columns: 7000,
        data: vec![0.0; 14000],
    };
    m.data[7003] = f64::NAN;
    npy::write(&nan, &m).unwrap();
    let message = fails(&["echo", "envelope", path_str(&nan), "--json"], "with-nan.npy");
    assert!(message.contains("row 1, column 3 is NaN"), "{message}");

    fails(
        &["echo", "envelope", path_str(&tmp.path().join("absent.npy"))],
        "absent.npy",
    );
}

#[test]
fn synth_refuses_cells_off_the_field_and_banks_that_are_not_there() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("x.npy");
    let out = path_str(&out);
    let pole = ["echo", "synth", "--class", "pole", "--distance", "1"];
    let message = fails(
        &[&pole[..], &["--azimuth", "50", "--out", out]].concat(),
        "--azimuth 50",
    );
    assert!(message.contains("-45…45"), "{message}");
    fails(
        &[&pole[..], &["--azimuth", "2.5", "--out", out]].concat(),
        "whole number",
    );
    fails(
        &["echo", "synth", "--class", "pole", "--distance", "-1", "--out", out],
        "≥ 0",
    );
    fails(&[&pole[..], &["--repeats", "0", "--out", out]].concat(), "--repeats");
    let message = fails(
        &[&pole[..], &["--bank", "layout:/nonexistent", "--out", out]].concat(),
        "/nonexistent",
    );
    assert!(message.contains("missing folder"), "{message}");
    // Usage errors (exit 2): an unknown bank, a pole without a distance.
    let usage = |args: &[&str]| assert_eq!(brooks(args).status.code(), Some(2), "{args:?}");
    usage(&[
        "echo",
        "synth",
        "--bank",
        "disk:/x",
        "--class",
        "pole",
        "--distance",
        "1",
        "--out",
        out,
    ]);
    assert!(!Path::new(out).exists());
    // A pole without a distance, and a class nobody registered.
    fails(
        &["echo", "synth", "--class", "pole", "--out", out],
        "--distance is required",
    );
    fails(
        &["echo", "synth", "--class", "flowr", "--distance", "1", "--out", out],
        "unknown object class `flowr`; registered: pole, plant",
    );
    // A background needs no distance; a negative azimuth is a number, not a flag.
    ok(&[
        "echo",
        "synth",
        "--class",
        "background",
        "--azimuth",
        "-3",
        "--repeats",
        "1",
        "--out",
        out,
    ]);
    assert_eq!(npy::read(Path::new(out)).unwrap().rows, 1);
}

#[test]
fn synth_reads_the_measured_echoes_on_the_grid_only() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/echoes/thinhdata");
    if !dir.is_dir() {
        println!("SKIPPED: the measured echoes are not at {}", dir.display());
        return;
    }
    let bank = format!("measured:{}", path_str(&dir));
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("plant.npy");
    let plant = |distance: &str, repeats: &str| {
        vec![
            "echo",
            "synth",
            "--bank",
            &bank,
            "--class",
            "plant",
            "--distance",
            distance,
            "--repeats",
            repeats,
            "--seed",
            "99",
            "--out",
            path_str(&out),
        ]
        .into_iter()
        .map(str::to_string)
        .collect::<Vec<_>>()
    };
    let run = |args: Vec<String>| brooks(&args.iter().map(String::as_str).collect::<Vec<_>>());
    let first = run(plant("1.0", "2"));
    assert!(first.status.success(), "{}", stderr(&first));
    let m = npy::read(&out).unwrap();
    assert_eq!((m.rows, m.columns), (2, 7000));
    assert!(m.require_finite().is_ok());

    let off_grid = run(plant("1.1", "2"));
    assert_eq!(off_grid.status.code(), Some(1));
    assert!(
        stderr(&off_grid).contains("0.5, 0.75, 1, 1.25, 1.5, 1.75, 2, 2.25, 2.5 m"),
        "{}",
        stderr(&off_grid)
    );
    // Every cell has as many repeats as the furthest pole's file has rows (25 in thinhdata).
    let repeats = npy::read(&dir.join("pole-1m.npy")).unwrap().rows;
    let too_many = run(plant("1.0", "1000"));
    assert_eq!(too_many.status.code(), Some(1));
    let want = format!("has {repeats} repeats per cell");
    assert!(stderr(&too_many).contains(&want), "{}", stderr(&too_many));
}
