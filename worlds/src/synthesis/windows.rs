//! The windows ("masks") of the reference echoes (docs/reference-model.md §1.4, code E and W
//! `Setting.py`): which part of a recording at reference distance r_ref is the pole's main
//! packet, its second ("reverb") packet, or the plant's echo. Distances are one-way ranges in
//! metres; a window [start, end) becomes samples by the nearest sample of the range axis.

use crate::echo_bank::EchoClass;
use crate::waveform::{sample_at_range, SAMPLES};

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

/// The samples synthesis may read from a cell: the union of every window cut from a
/// recording at `r_ref` (for the pole at 0.5 and 0.75 m this includes the reverb windows of
/// 0.75 and 1.0 m, which the reference code cuts from them); the whole recording for a
/// background.
pub fn span_of(class: EchoClass, r_ref: f64) -> (usize, usize) {
    let windows: Vec<Window> = match class {
        EchoClass::Background => return (0, SAMPLES),
        EchoClass::Plant => plant(r_ref).into_iter().collect(),
        EchoClass::Pole => {
            let mut w: Vec<Window> = pole_main(r_ref).into_iter().chain(pole_reverb(r_ref)).collect();
            let borrowed = if (r_ref - 0.5).abs() < 1e-9 {
                pole_reverb(0.75)
            } else if (r_ref - 0.75).abs() < 1e-9 {
                pole_reverb(1.0)
            } else {
                None
            };
            w.extend(borrowed);
            w
        }
    };
    let start = windows.iter().map(|w| w.samples().0).min().unwrap_or(0);
    let end = windows.iter().map(|w| w.samples().1).max().unwrap_or(0);
    (start, end.max(start))
}

/// The reference distance of an object at `r` (§1.4): the grid distance just below it
/// (⌊4r⌋/4, 2.5 at and beyond 2.5 m), clamped up to the class's nearest recording (0.25 m for
/// the pole, 0.5 m for the plant). The clamp breaks the "just below" rule at close range.
pub fn reference_distance(class: EchoClass, r: f64) -> f64 {
    let r_ref = if 4.0 * r < 10.0 { (4.0 * r).floor() / 4.0 } else { 2.5 };
    match class {
        EchoClass::Plant => r_ref.max(0.5),
        EchoClass::Pole => r_ref.max(0.25),
        EchoClass::Background => 0.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_distance_rounds_down_with_the_clamps() {
        assert_eq!(reference_distance(EchoClass::Pole, 1.37), 1.25);
        assert_eq!(reference_distance(EchoClass::Pole, 2.5), 2.5);
        assert_eq!(reference_distance(EchoClass::Pole, 0.1), 0.25);
        assert_eq!(reference_distance(EchoClass::Plant, 0.3), 0.5);
        assert_eq!(reference_distance(EchoClass::Plant, 0.99), 0.75);
    }

    #[test]
    fn spans_cover_the_windows() {
        let (s, e) = span_of(EchoClass::Pole, 0.5);
        assert_eq!(s, sample_at_range(0.38));
        assert_eq!(e, sample_at_range(1.15));
        assert_eq!(
            span_of(EchoClass::Plant, 2.5),
            (sample_at_range(2.24), sample_at_range(2.72))
        );
        assert_eq!(span_of(EchoClass::Background, 0.0), (0, SAMPLES));
        assert!(pole_reverb(2.5).is_none());
    }
}
