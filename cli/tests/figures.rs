//! The figure module writes a PNG and an SVG for every figure, and never panics on
//! degenerate data.

use std::path::{Path, PathBuf};

use brooks_cli::figures::{
    episode, heat_map, learning_curve, outcome_bars, EpisodeFigure, FigureError, HeatMap, LearningCurve, OutcomeBars,
};

const PNG_SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a];

/// Both files exist; the PNG is a real picture, the SVG is SVG text.
fn assert_written(files: &[PathBuf], stem: &Path) {
    assert_eq!(files.len(), 2, "{files:?}");
    let png = &files[0];
    let svg = &files[1];
    assert_eq!(png, &PathBuf::from(format!("{}.png", stem.display())));
    assert_eq!(svg, &PathBuf::from(format!("{}.svg", stem.display())));
    let bytes = std::fs::read(png).expect("the PNG is written");
    assert!(bytes.starts_with(&PNG_SIGNATURE), "{} is not a PNG", png.display());
    assert!(bytes.len() > 4_000, "{} is only {} bytes", png.display(), bytes.len());
    let text = std::fs::read_to_string(svg).expect("the SVG is written as text");
    assert!(text.contains("<svg"), "{} has no <svg element", svg.display());
    assert!(text.contains("</svg>"), "{} is not closed", svg.display());
}

/// Degenerate data either writes both files or says which file it refused.
fn written_or_refused(result: Result<Vec<PathBuf>, FigureError>, stem: &Path) {
    match result {
        Ok(files) => assert_written(&files, stem),
        Err(e) => assert!(e.to_string().contains(&stem.display().to_string()), "{e}"),
    }
}

fn bars() -> OutcomeBars {
    OutcomeBars {
        title: "Outcomes (experiment 1)".into(),
        categories: vec![
            "reached food".into(),
            "collided with a plant".into(),
            "timed out".into(),
        ],
        ours: vec![0.62, 0.30, 0.08],
        paper: vec![Some(0.70), Some(0.25), None],
    }
}

fn map() -> HeatMap {
    let values = (0..20)
        .map(|j| {
            (0..30)
                .map(|i| {
                    if (i + j) % 7 == 0 {
                        None
                    } else {
                        Some(f64::from(i * j) / 600.0)
                    }
                })
                .collect()
        })
        .collect();
    HeatMap {
        title: "Fraction of steps the approach loop drove".into(),
        x_range_m: (0.0, 6.0),
        y_range_m: (0.0, 4.0),
        cell_m: 0.2,
        values,
        value_range: (0.0, 1.0),
        colour_label: "fraction of steps".into(),
        plants: vec![(1.0, 1.0), (2.5, 3.0), (4.0, 2.0)],
        marks: vec![(5.5, 3.5, "food".into()), (0.5, 0.5, "start".into())],
    }
}

fn episode_data(steps: usize) -> EpisodeFigure {
    let envelope = |s: usize, shift: usize| -> Vec<f64> {
        (0..50)
            .map(|b| {
                if b == (s + shift) % 50 {
                    1.0
                } else {
                    0.05 * (b % 3) as f64
                }
            })
            .collect()
    };
    EpisodeFigure {
        title: "Episode 3".into(),
        left: (0..steps).map(|s| envelope(s, 0)).collect(),
        right: (0..steps).map(|s| envelope(s, 2)).collect(),
        q_difference: (0..steps)
            .map(|s| {
                if s % 17 == 5 {
                    None
                } else {
                    Some((s as f64 / 10.0).sin())
                }
            })
            .collect(),
        loops: vec!["avoid".into(), "approach".into(), "cast".into()],
        // Runs of 12 steps: avoid, approach, cast, none (fused), avoid, …
        driver: (0..steps)
            .map(|s| [Some(0), Some(1), Some(2), None][(s / 12) % 4])
            .collect(),
    }
}

fn curve() -> LearningCurve {
    let iterations: Vec<u64> = (0..100).map(|i| i * 10).collect();
    LearningCurve {
        title: "Learning curve".into(),
        average_return: iterations.iter().map(|&i| -5.0 + (i as f64 / 200.0).min(4.0)).collect(),
        iterations,
        phase_starts: vec![(0, "phase 1".into()), (300, "phase 2".into()), (320, "phase 3".into())],
        paper: vec![(100, -4.0), (500, -1.5), (900, -1.0)],
    }
}

#[test]
fn outcome_bars_writes_both_files() {
    let dir = tempfile::tempdir().unwrap();
    let stem = dir.path().join("outcomes");
    let titled = OutcomeBars {
        title: "Outcomes <experiment 1> & more".into(),
        ..bars()
    };
    let files = outcome_bars(&stem, &titled).unwrap();
    assert_written(&files, &stem);
    let svg = std::fs::read_to_string(&files[1]).unwrap();
    assert!(
        svg.contains("&lt;experiment 1") && svg.contains("&amp; more"),
        "the title is escaped"
    );
}

#[test]
fn heat_map_writes_both_files() {
    let dir = tempfile::tempdir().unwrap();
    let stem = dir.path().join("nested/folder/heat");
    assert_written(&heat_map(&stem, &map()).unwrap(), &stem);
}

#[test]
fn episode_writes_both_files() {
    let dir = tempfile::tempdir().unwrap();
    let stem = dir.path().join("episode");
    assert_written(&episode(&stem, &episode_data(120)).unwrap(), &stem);
}

#[test]
fn learning_curve_writes_both_files() {
    let dir = tempfile::tempdir().unwrap();
    let stem = dir.path().join("curve");
    assert_written(&learning_curve(&stem, &curve()).unwrap(), &stem);
}

#[test]
fn stems_keep_their_dots() {
    let dir = tempfile::tempdir().unwrap();
    let stem = dir.path().join("fig7.exp1");
    let files = outcome_bars(&stem, &bars()).unwrap();
    assert_eq!(files[0].file_name().unwrap(), "fig7.exp1.png");
    assert!(matches!(
        outcome_bars(Path::new(""), &bars()),
        Err(FigureError::Stem { .. })
    ));
}

#[test]
fn degenerate_outcome_bars_do_not_panic() {
    let dir = tempfile::tempdir().unwrap();
    let stem = dir.path().join("empty");
    assert_written(&outcome_bars(&stem, &OutcomeBars::default()).unwrap(), &stem);
    let stem = dir.path().join("nan");
    let nan = OutcomeBars {
        title: String::new(),
        categories: vec!["a".into(), "b".into()],
        ours: vec![f64::NAN, f64::INFINITY],
        paper: vec![Some(f64::NAN), None],
    };
    assert_written(&outcome_bars(&stem, &nan).unwrap(), &stem);
    let stem = dir.path().join("odd");
    let odd = OutcomeBars {
        ours: vec![-0.5, 3.0, 0.0],
        paper: Vec::new(),
        ..bars()
    };
    assert_written(&outcome_bars(&stem, &odd).unwrap(), &stem);
    let stem = dir.path().join("huge");
    let huge = OutcomeBars {
        ours: vec![f64::MAX, -f64::MAX, 1e306],
        paper: Vec::new(),
        ..bars()
    };
    assert_written(&outcome_bars(&stem, &huge).unwrap(), &stem);
    let stem = dir.path().join("mismatch");
    let mismatch = OutcomeBars {
        ours: vec![0.5],
        ..bars()
    };
    let error = outcome_bars(&stem, &mismatch).unwrap_err();
    assert!(matches!(error, FigureError::Data { .. }), "{error}");
    assert!(error.to_string().contains("mismatch.png"), "{error}");
}

#[test]
fn degenerate_heat_maps_do_not_panic() {
    let dir = tempfile::tempdir().unwrap();
    let stem = dir.path().join("empty");
    written_or_refused(heat_map(&stem, &HeatMap::default()), &stem);
    let stem = dir.path().join("none");
    let none = HeatMap {
        values: vec![vec![None; 30]; 20],
        ..map()
    };
    assert_written(&heat_map(&stem, &none).unwrap(), &stem);
    let stem = dir.path().join("nan");
    let nan = HeatMap {
        x_range_m: (f64::NAN, 3.0),
        y_range_m: (2.0, 2.0),
        values: vec![vec![Some(f64::NAN), Some(f64::INFINITY), Some(0.5)]],
        value_range: (f64::NAN, f64::NAN),
        plants: vec![(f64::NAN, 1.0), (1e300, -1e300)],
        marks: vec![(f64::NAN, 0.0, "lost".into()), (2.0, 2.0, String::new())],
        ..map()
    };
    assert_written(&heat_map(&stem, &nan).unwrap(), &stem);
    let stem = dir.path().join("huge");
    let huge = HeatMap {
        x_range_m: (-f64::MAX, f64::MAX),
        y_range_m: (0.0, 1e300),
        value_range: (-f64::MAX, f64::MAX),
        values: vec![vec![Some(f64::MAX), Some(-f64::MAX)]],
        ..map()
    };
    assert_written(&heat_map(&stem, &huge).unwrap(), &stem);
    let stem = dir.path().join("single");
    let single = HeatMap {
        values: vec![vec![Some(0.3)]],
        value_range: (0.3, 0.3),
        ..map()
    };
    assert_written(&heat_map(&stem, &single).unwrap(), &stem);
    let stem = dir.path().join("zero-cell");
    let error = heat_map(&stem, &HeatMap { cell_m: 0.0, ..map() }).unwrap_err();
    assert!(error.to_string().contains("zero-cell.png"), "{error}");
}

#[test]
fn degenerate_episodes_do_not_panic() {
    let dir = tempfile::tempdir().unwrap();
    let stem = dir.path().join("empty");
    assert_written(&episode(&stem, &EpisodeFigure::default()).unwrap(), &stem);
    let stem = dir.path().join("single");
    assert_written(&episode(&stem, &episode_data(1)).unwrap(), &stem);
    let stem = dir.path().join("ragged");
    let ragged = EpisodeFigure {
        title: "ragged".into(),
        left: vec![vec![f64::NAN; 50], vec![], vec![0.0; 3]],
        right: vec![vec![f64::INFINITY, -1.0]],
        q_difference: vec![None, Some(f64::NAN), Some(1e12), Some(f64::MAX), Some(-f64::MAX)],
        // A driver index beyond the loops' names is shaded, not a panic.
        loops: vec!["avoid".into()],
        driver: vec![Some(7); 7],
    };
    assert_written(&episode(&stem, &ragged).unwrap(), &stem);
    let stem = dir.path().join("long");
    assert_written(&episode(&stem, &episode_data(1500)).unwrap(), &stem);
}

#[test]
fn degenerate_learning_curves_do_not_panic() {
    let dir = tempfile::tempdir().unwrap();
    let stem = dir.path().join("empty");
    assert_written(&learning_curve(&stem, &LearningCurve::default()).unwrap(), &stem);
    let stem = dir.path().join("single");
    let single = LearningCurve {
        title: "one point".into(),
        iterations: vec![7],
        average_return: vec![1.5],
        phase_starts: vec![(7, "only phase".into())],
        paper: Vec::new(),
    };
    assert_written(&learning_curve(&stem, &single).unwrap(), &stem);
    let stem = dir.path().join("nan");
    let nan = LearningCurve {
        average_return: vec![f64::NAN; 100],
        paper: vec![(5, f64::NEG_INFINITY)],
        phase_starts: vec![(u64::MAX, "far away".into())],
        ..curve()
    };
    assert_written(&learning_curve(&stem, &nan).unwrap(), &stem);
    let stem = dir.path().join("huge");
    let mut huge = curve();
    huge.average_return[3] = f64::MAX;
    huge.average_return[4] = -f64::MAX;
    assert_written(&learning_curve(&stem, &huge).unwrap(), &stem);
    let stem = dir.path().join("mismatch");
    let mismatch = LearningCurve {
        average_return: vec![1.0],
        ..curve()
    };
    let error = learning_curve(&stem, &mismatch).unwrap_err();
    assert!(error.to_string().contains("mismatch.png"), "{error}");
}
