//! Percepts shared between crates that produce them (worlds' sensors) and crates that read
//! them (cues, learned arbiters).

use serde::{Deserialize, Serialize};

/// A two-ear envelope: one value per time bin and ear, in the sensor's units.
///
/// Bin `i` of both ears covers the same time slice; the time origin is the start of the
/// recording. The flat feature order used by learned arbiters is `[left … | right …]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BinauralEnvelope {
    pub left: Vec<f64>,
    pub right: Vec<f64>,
}

impl BinauralEnvelope {
    pub fn zeros(bins: usize) -> Self {
        Self {
            left: vec![0.0; bins],
            right: vec![0.0; bins],
        }
    }

    pub fn bins(&self) -> usize {
        self.left.len()
    }

    /// The same envelope with the ears swapped (a mirror image of the scene).
    pub fn mirrored(&self) -> Self {
        Self {
            left: self.right.clone(),
            right: self.left.clone(),
        }
    }

    pub fn is_finite(&self) -> bool {
        self.left.iter().chain(&self.right).all(|v| v.is_finite())
    }
}

/// A percept that can be flattened into the f32 feature vector a network reads.
///
/// A robot's ring of three sonar beams, flattened as `[left, centre, right]` ranges in metres:
///
/// ```
/// use brooks::{BinauralEnvelope, Features};
///
/// struct SonarRing {
///     ranges_m: [f64; 3],
/// }
///
/// impl Features for SonarRing {
///     fn feature_len(&self) -> usize {
///         self.ranges_m.len()
///     }
///     fn write_features(&self, out: &mut [f32]) {
///         for (o, r) in out.iter_mut().zip(&self.ranges_m) {
///             *o = *r as f32;
///         }
///     }
/// }
///
/// let ring = SonarRing { ranges_m: [0.5, 2.0, 1.25] };
/// let mut features = vec![0.0; ring.feature_len()];
/// ring.write_features(&mut features);
/// assert_eq!(features, [0.5, 2.0, 1.25]);
///
/// // A bat's envelope reads left ear first, then right ear.
/// let echo = BinauralEnvelope { left: vec![0.5, 0.25], right: vec![1.0, 0.0] };
/// let mut features = vec![0.0; echo.feature_len()];
/// echo.write_features(&mut features);
/// assert_eq!(features, [0.5, 0.25, 1.0, 0.0]);
/// ```
pub trait Features {
    /// Length of the feature vector.
    fn feature_len(&self) -> usize;
    /// Write the features into `out` (`out.len() == feature_len()`).
    fn write_features(&self, out: &mut [f32]);
}

impl Features for BinauralEnvelope {
    fn feature_len(&self) -> usize {
        self.left.len() + self.right.len()
    }

    fn write_features(&self, out: &mut [f32]) {
        let (l, r) = out.split_at_mut(self.left.len());
        for (o, v) in l.iter_mut().zip(&self.left) {
            *o = *v as f32;
        }
        for (o, v) in r.iter_mut().zip(&self.right) {
            *o = *v as f32;
        }
    }
}
