//! The raw binaural recording: what the two microphones of the sonar head record in one call
//! (docs/reference-model.md §1.1), the stimulus EchoVR hands to the bat's cochlea.

use serde::{Deserialize, Serialize};

/// Sample rate of the recordings, Hz.
pub const SAMPLE_RATE_HZ: f64 = 300_000.0;
/// Samples per recording and ear (23.3 ms).
pub const SAMPLES: usize = 7000;
/// Speed of sound used to convert time to range, m/s (code E).
pub const SPEED_OF_SOUND_M_S: f64 = 340.0;
/// One-way range per sample, m: c/(2·fs).
pub const METRES_PER_SAMPLE: f64 = SPEED_OF_SOUND_M_S / (2.0 * SAMPLE_RATE_HZ);

/// One-way range of sample `n`: `(n + 1)·c/(2·fs)` (code E's `d_axis`, with its +1).
pub fn range_of_sample_m(n: usize) -> f64 {
    (n as f64 + 1.0) * METRES_PER_SAMPLE
}

/// The sample whose range is nearest to `range_m` (code E's `argmin |d_axis − range|`),
/// clamped to the recording.
pub fn sample_at_range(range_m: f64) -> usize {
    let n = (range_m / METRES_PER_SAMPLE - 1.0).round();
    if n.is_nan() || n < 0.0 {
        0
    } else {
        (n as usize).min(SAMPLES - 1)
    }
}

/// Left and right microphone signals, [`SAMPLES`] each, in the recordings' units.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BinauralWaveform {
    pub left: Vec<f64>,
    pub right: Vec<f64>,
}

impl BinauralWaveform {
    pub fn zeros() -> Self {
        Self {
            left: vec![0.0; SAMPLES],
            right: vec![0.0; SAMPLES],
        }
    }

    pub fn clear(&mut self) {
        self.left.iter_mut().for_each(|v| *v = 0.0);
        self.right.iter_mut().for_each(|v| *v = 0.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn range_axis_matches_the_code() {
        assert!((range_of_sample_m(0) - 0.000566667).abs() < 1e-9);
        assert!((range_of_sample_m(1763) - 1.0).abs() < 1e-3);
        assert_eq!(sample_at_range(range_of_sample_m(1234)), 1234);
        assert_eq!(sample_at_range(-1.0), 0);
        assert_eq!(sample_at_range(100.0), SAMPLES - 1);
        // The emission leak peaks at sample 150, 0.086 m (docs/reference-model.md §1.1).
        assert!((range_of_sample_m(150) - 0.0856).abs() < 1e-3);
    }
}
