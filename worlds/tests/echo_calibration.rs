//! Calibration of the procedural bank against the real echoes of `../shared/echoes`
//! (docs/reference-model.md §11.1). Prints the synthetic figures beside the real ones and checks them:
//! raw-signal figures (onset, peak, spread, noise floor) and the envelope after the cochlea,
//! at the fitted distances (0.5 and 1 m) and, against the measured bank (the real recordings
//! moved by the §1.4 rule), at distances the generator was not fitted on.
//!
//! Skips, with a message, where the measured echoes are absent.

use brooks_worlds::classes::{ClassId, ClassRegistry};
use brooks_worlds::cochlea::Cochlea;
use brooks_worlds::echo_bank::measured::MeasuredSource;
use brooks_worlds::echo_bank::procedural::{ProceduralConfig, ProceduralSource};
use brooks_worlds::echo_bank::{CellId, EchoSource};
use brooks_worlds::npy::{self, Matrix};
use std::path::PathBuf;

fn echoes_dir() -> Option<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/echoes/thinhdata");
    if dir.is_dir() {
        Some(dir)
    } else {
        eprintln!(
            "SKIPPED: the measured echoes are not at {} (CI always has them)",
            dir.display()
        );
        None
    }
}

/// Figures of a set of recordings of one class and distance.
#[derive(Debug)]
struct Figures {
    onset_sample: usize,
    peak: f64,
    spread_samples: usize,
    noise_sd: f64,
    envelope: Vec<f64>,
}

/// Mean over rows of the local amplitude max|x| over ±4 samples (about one carrier cycle).
fn amplitude(m: &Matrix) -> Vec<f64> {
    let mut a = vec![0.0; m.columns];
    for r in 0..m.rows {
        let row = m.row(r).unwrap();
        for (n, v) in a.iter_mut().enumerate() {
            let lo = n.saturating_sub(4);
            let hi = (n + 5).min(row.len());
            *v += row[lo..hi].iter().fold(0.0f64, |acc, x| acc.max(x.abs())) / m.rows as f64;
        }
    }
    a
}

/// Figures of `m`; `emission` is the amplitude of emission-only recordings, so that the
/// onset is searched after the emission's tail has fallen below the threshold for good.
fn figures(m: &Matrix, emission: Option<&[f64]>, cochlea: &mut Cochlea) -> Figures {
    let a = amplitude(m);
    let peak = a[600..].iter().cloned().fold(0.0, f64::max);
    let after_emission = emission.map_or(400, |e| {
        (400..1000).rev().find(|&n| e[n] >= 0.25 * peak).map_or(400, |n| n + 1)
    });
    let onset_sample = (after_emission..a.len()).find(|&n| a[n] >= 0.25 * peak).unwrap_or(0);
    let spread_samples = a[onset_sample..].iter().filter(|v| **v > 0.2 * peak).count();
    // Noise floor: the median over 250-sample blocks of 5500–7000 (after every echo has
    // decayed) of the blocks' sd, robust to the room's weak static echoes.
    let mut block_sd: Vec<f64> = (22..28)
        .map(|b| {
            let block: Vec<f64> = (0..m.rows)
                .flat_map(|r| m.row(r).unwrap()[b * 250..(b + 1) * 250].to_vec())
                .collect();
            let mean = block.iter().sum::<f64>() / block.len() as f64;
            (block.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / block.len() as f64).sqrt()
        })
        .collect();
    block_sd.sort_by(f64::total_cmp);
    let noise_sd = block_sd[block_sd.len() / 2];
    let mut envelope = vec![0.0; 50];
    for r in 0..m.rows {
        let e = cochlea.raw_envelope(m.row(r).unwrap());
        for (acc, v) in envelope.iter_mut().zip(e.iter()) {
            *acc += v / m.rows as f64;
        }
    }
    Figures {
        onset_sample,
        peak,
        spread_samples,
        noise_sd,
        envelope,
    }
}

/// First bin (≥ 4) whose mean envelope exceeds the emission-only envelope by 0.5.
fn onset_bin(envelope: &[f64], emission: &[f64]) -> Option<usize> {
    (4..envelope.len()).find(|&b| envelope[b] - emission[b] > 0.5)
}

fn left(m: &brooks_worlds::echo_bank::CellRecordings) -> Matrix {
    m.left.clone()
}

mod common;

/// The recordings of a cell, its class looked up in `classes`.
fn recordings(
    source: &dyn EchoSource,
    classes: &ClassRegistry,
    cell: CellId,
) -> brooks_worlds::echo_bank::CellRecordings {
    source.recordings(classes.class(cell.class), cell).unwrap()
}

fn cell(class: ClassId, distance_m: f64) -> CellId {
    CellId {
        class,
        distance_m,
        azimuth_deg: 0,
        aspect_deg: 0,
    }
}

fn synthetic(source: &ProceduralSource, classes: &ClassRegistry, class: ClassId, distance_m: f64) -> Matrix {
    left(&recordings(source, classes, cell(class, distance_m)))
}

#[test]
fn the_procedural_bank_matches_the_measured_echoes() {
    let Some(dir) = echoes_dir() else { return };
    let source = ProceduralSource::new(ProceduralConfig {
        repeats: 25,
        ..ProceduralConfig::default()
    });
    let classes = common::catalog().classes;
    let mut cochlea = Cochlea::default();
    let background = left(&recordings(&source, &classes, CellId::background(0)));
    let emission_amplitude = amplitude(&background);
    let emission = figures(&background, None, &mut cochlea).envelope;
    println!(
        "{:<14} {:>13} {:>13} {:>13} {:>11} {:>9} {:>11} {:>9}",
        "", "onset sample", "peak", "spread", "noise sd", "onset bin", "peak env", "env rms"
    );
    for (file, class, distance) in [
        ("pole-0.5m.npy", common::POLE, 0.5),
        ("pole-1m.npy", common::POLE, 1.0),
        ("planter-0.5m.npy", common::PLANT, 0.5),
        ("planter-1m.npy", common::PLANT, 1.0),
    ] {
        let real = npy::read(&dir.join(file)).unwrap();
        let fr = figures(&real, Some(&emission_amplitude), &mut cochlea);
        let fs = figures(
            &synthetic(&source, &classes, class, distance),
            Some(&emission_amplitude),
            &mut cochlea,
        );
        let (br, bs) = (onset_bin(&fr.envelope, &emission), onset_bin(&fs.envelope, &emission));
        let first = br.unwrap_or(4);
        let peak_env = |e: &[f64]| e[first..].iter().cloned().fold(0.0, f64::max);
        let rms = (fr.envelope[4..40]
            .iter()
            .zip(&fs.envelope[4..40])
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            / 36.0)
            .sqrt();
        println!(
            "{file:<14} {:>6} /{:>6} {:>6.0} /{:>6.0} {:>6} /{:>6} {:>5.2} /{:>5.2} {:>4?}/{:>4?} {:>5.2}/{:>5.2} {:>9.2}",
            fr.onset_sample, fs.onset_sample, fr.peak, fs.peak, fr.spread_samples, fs.spread_samples, fr.noise_sd, fs.noise_sd,
            br, bs, peak_env(&fr.envelope), peak_env(&fs.envelope), rms
        );
        println!(
            "    real  envelope {:?}",
            fr.envelope[..30]
                .iter()
                .map(|v| (v * 100.0).round() / 100.0)
                .collect::<Vec<_>>()
        );
        println!(
            "    synth envelope {:?}",
            fs.envelope[..30]
                .iter()
                .map(|v| (v * 100.0).round() / 100.0)
                .collect::<Vec<_>>()
        );
        assert!(fr.onset_sample.abs_diff(fs.onset_sample) <= 40, "{file}: onset");
        assert!((fs.peak / fr.peak - 1.0).abs() < 0.3, "{file}: peak");
        assert!(
            (fs.spread_samples as f64 / fr.spread_samples as f64 - 1.0).abs() < 0.4,
            "{file}: spread"
        );
        assert!((fs.noise_sd / fr.noise_sd - 1.0).abs() < 0.3, "{file}: noise floor");
        assert!(
            br.zip(bs).is_some_and(|(a, b)| a.abs_diff(b) <= 1),
            "{file}: onset bin {br:?} vs {bs:?}"
        );
        assert!(
            (peak_env(&fs.envelope) / peak_env(&fr.envelope) - 1.0).abs() < 0.2,
            "{file}: envelope peak"
        );
        assert!(rms < 0.35, "{file}: envelope rms difference {rms}");
    }
}

#[test]
fn the_procedural_bank_holds_at_distances_it_was_not_fitted_on() {
    let Some(dir) = echoes_dir() else { return };
    let procedural = ProceduralSource::new(ProceduralConfig {
        repeats: 25,
        ..ProceduralConfig::default()
    });
    let classes = common::catalog().classes;
    let measured = MeasuredSource::open(&dir, &classes).unwrap();
    let mut cochlea = Cochlea::default();
    let emission = figures(
        &left(&recordings(&procedural, &classes, CellId::background(0))),
        None,
        &mut cochlea,
    )
    .envelope;
    println!(
        "{:<8} {:>6} {:>22} {:>22}",
        "class", "r (m)", "onset bin meas/proc", "peak env meas/proc"
    );
    for class in [common::POLE, common::PLANT] {
        let name = &classes.class(class).name;
        for distance in [0.75, 1.25, 1.5, 2.0, 2.5] {
            let cell = cell(class, distance);
            let em = figures(&left(&recordings(&measured, &classes, cell)), None, &mut cochlea).envelope;
            let ep = figures(&left(&recordings(&procedural, &classes, cell)), None, &mut cochlea).envelope;
            let (bm, bp) = (onset_bin(&em, &emission), onset_bin(&ep, &emission));
            let from = bm.unwrap_or(4);
            let peak = |e: &[f64]| e[from..].iter().cloned().fold(0.0, f64::max);
            println!(
                "{:<8} {distance:>6} {:>10?} /{:>9?} {:>10.2} /{:>9.2}",
                name,
                bm,
                bp,
                peak(&em),
                peak(&ep)
            );
            // Where both banks put the echo above the onset level, they must agree within a
            // bin; near the level (one above, one below) only the peak check applies.
            if let (Some(a), Some(b)) = (bm, bp) {
                assert!(a.abs_diff(b) <= 1, "{name} at {distance}: onset bin {a} vs {b}");
            }
            assert!(
                (peak(&ep) / peak(&em) - 1.0).abs() < 0.3,
                "{name} at {distance}: envelope peak"
            );
        }
    }
}
