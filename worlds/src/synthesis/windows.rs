//! The windows ("masks") of the reference echoes (docs/reference-model.md §1.4, code E and W
//! `Setting.py`): which part of a recording at reference distance r_ref is the pole's main
//! packet, its second ("reverb") packet, or the plant's echo. Distances are one-way ranges in
//! metres; a window [start, end) becomes samples by the nearest sample of the range axis.
//! The classes that use them are `crate::classes::reference`.

use crate::waveform::sample_at_range;

/// (r_ref, main start, main end, reverb start, reverb end) of the pole, m. No reverb at 2.5 m.
const POLE: [(f64, f64, f64, f64, f64); 10] = [
    (0.25, 0.13, 0.47, 0.89, 1.13),
    (0.50, 0.38, 0.66, 0.79, 0.99),
    (0.75, 0.62, 0.88, 0.94, 1.15),
    (1.00, 0.88, 1.10, 1.13, 1.33),
    (1.25, 1.12, 1.31, 1.33, 1.51),
    (1.50, 1.36, 1.53, 1.55, 1.71),
    (1.75, 1.62, 1.76, 1.78, 1.92),
    (2.00, 1.87, 1.98, 2.01, 2.14),
    (2.25, 2.11, 2.22, 2.24, 2.35),
    (2.50, 2.35, 2.48, f64::NAN, f64::NAN),
];

/// (r_ref, start, end) of the plant, m.
const PLANT: [(f64, f64, f64); 9] = [
    (0.50, 0.26, 1.29),
    (0.75, 0.49, 1.35),
    (1.00, 0.76, 1.57),
    (1.25, 0.99, 1.71),
    (1.50, 1.24, 1.76),
    (1.75, 1.49, 1.88),
    (2.00, 1.74, 2.38),
    (2.25, 1.91, 2.47),
    (2.50, 2.24, 2.72),
];

/// A window of a recording, in metres of one-way range.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Window {
    pub start_m: f64,
    pub end_m: f64,
}

impl Window {
    /// The sample slice [start, end).
    pub fn samples(&self) -> (usize, usize) {
        (sample_at_range(self.start_m), sample_at_range(self.end_m))
    }
}

fn pole_row(r_ref: f64) -> Option<&'static (f64, f64, f64, f64, f64)> {
    POLE.iter().find(|row| (row.0 - r_ref).abs() < 1e-9)
}

/// The pole's main packet at a reference distance of the grid.
pub fn pole_main(r_ref: f64) -> Option<Window> {
    pole_row(r_ref).map(|r| Window {
        start_m: r.1,
        end_m: r.2,
    })
}

/// The pole's second packet at a reference distance (none at 2.5 m).
pub fn pole_reverb(r_ref: f64) -> Option<Window> {
    pole_row(r_ref).filter(|r| r.3.is_finite()).map(|r| Window {
        start_m: r.3,
        end_m: r.4,
    })
}

/// The plant's echo at a reference distance of the grid.
pub fn plant(r_ref: f64) -> Option<Window> {
    PLANT.iter().find(|row| (row.0 - r_ref).abs() < 1e-9).map(|r| Window {
        start_m: r.1,
        end_m: r.2,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tables_cover_the_grid() {
        for i in 1..=10 {
            assert!(pole_main(0.25 * i as f64).is_some());
        }
        for i in 2..=10 {
            assert!(plant(0.25 * i as f64).is_some());
        }
        assert!(pole_reverb(2.5).is_none() && pole_reverb(2.25).is_some());
        assert_eq!(
            plant(2.5).map(|w| w.samples()),
            Some((sample_at_range(2.24), sample_at_range(2.72)))
        );
    }
}
