//! `Cue`: percept → one typed, unit-carrying value; and the frame that holds an agent's cues.

use crate::motor::MotorCommand;
use crate::seed::Rng;
use serde::Serialize;
use std::fmt::Debug;

/// One cue: a value extracted from an input (usually the percept). The unit belongs in the
/// value's type or in its field names (`_m`, `_db`).
///
/// A cue may keep per-episode state (a background to subtract) set in [`Cue::reset`]. It may
/// draw random numbers only from the stream it is handed.
///
/// The echo energy left once the episode's reference (the emission alone) is subtracted:
///
/// ```
/// use brooks::{BinauralEnvelope, Cue, Rng, SeedTree};
///
/// /// Percept units, both ears summed.
/// #[derive(Default)]
/// struct EchoEnergy {
///     background: f64,
/// }
///
/// fn energy(e: &BinauralEnvelope) -> f64 {
///     e.left.iter().chain(&e.right).sum()
/// }
///
/// impl Cue<BinauralEnvelope> for EchoEnergy {
///     type Value = f64;
///     fn reset(&mut self, reference: Option<&BinauralEnvelope>) {
///         self.background = reference.map_or(0.0, energy);
///     }
///     fn extract(&mut self, input: &BinauralEnvelope, _rng: &mut Rng) -> f64 {
///         (energy(input) - self.background).max(0.0)
///     }
/// }
///
/// let emission = BinauralEnvelope { left: vec![0.5, 0.0], right: vec![0.5, 0.0] };
/// let with_echo = BinauralEnvelope { left: vec![0.5, 0.25], right: vec![0.5, 0.75] };
/// let (mut cue, mut rng) = (EchoEnergy::default(), SeedTree::new(1).rng());
/// cue.reset(Some(&emission));
/// assert_eq!(cue.extract(&with_echo, &mut rng), 1.0);
/// assert_eq!(cue.extract(&emission, &mut rng), 0.0); // nothing in view: no echo
/// ```
pub trait Cue<I: ?Sized> {
    type Value;
    /// The reference stimulus percept of this episode (what the sensor gives with nothing in
    /// view), when the world provides one.
    fn reset(&mut self, _reference: Option<&I>) {}
    fn extract(&mut self, input: &I, rng: &mut Rng) -> Self::Value;
}

/// What kind of number a cue is, for tools that generate or display frames (the test kit
/// draws a flag as 0 or 1, not as a uniform float that is nearly never 0).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CueKind {
    /// Any real value.
    Continuous,
    /// A whole number (a bin index).
    Integer,
    /// 0 or 1.
    Flag,
}

/// The frame of all cues an agent computes in one step. Loops and arbiters read it typed;
/// rules written as data (thresholds in a spec) and traces read it by name.
///
/// A sonar's frame of two cues, read and written by name as a spec's threshold would:
///
/// ```
/// use brooks::CueFrame;
/// use serde::Serialize;
///
/// #[derive(Clone, Debug, Default, Serialize)]
/// struct SonarCues {
///     /// Range of the nearest echo, m.
///     range_m: f64,
///     /// Its bearing, degrees (> 0: on the left).
///     bearing_deg: f64,
/// }
///
/// impl CueFrame for SonarCues {
///     // The serde field names, so that traces and specs say the same.
///     const NAMES: &'static [&'static str] = &["range_m", "bearing_deg"];
///     fn value(&self, index: usize) -> f64 {
///         match index {
///             0 => self.range_m,
///             1 => self.bearing_deg,
///             _ => f64::NAN,
///         }
///     }
///     fn set(&mut self, index: usize, value: f64) {
///         match index {
///             0 => self.range_m = value,
///             1 => self.bearing_deg = value,
///             _ => {}
///         }
///     }
/// }
///
/// let mut cues = SonarCues::default();
/// let bearing = SonarCues::index_of("bearing_deg").unwrap();
/// cues.set(bearing, -12.5);
/// assert_eq!((cues.bearing_deg, cues.value(bearing)), (-12.5, -12.5));
/// assert_eq!(serde_json::to_value(&cues).unwrap()["bearing_deg"], -12.5); // as a trace writes it
/// assert_eq!(SonarCues::index_of("range_ft"), None);
/// ```
pub trait CueFrame: Clone + Debug + Default + Serialize {
    /// Names of the scalar cues, units in the names. Index `i` of [`CueFrame::value`].
    const NAMES: &'static [&'static str];
    fn value(&self, index: usize) -> f64;
    fn set(&mut self, index: usize, value: f64);

    fn index_of(name: &str) -> Option<usize> {
        Self::NAMES.iter().position(|n| *n == name)
    }

    /// The kind of cue `index` (continuous unless the frame says otherwise).
    fn kind(_index: usize) -> CueKind {
        CueKind::Continuous
    }
}

/// What the framework hands a cue extractor each step, besides the percept.
pub struct CueContext<'a> {
    /// Steps since the episode began (0 for the first extraction).
    pub step: u64,
    /// Seconds per step.
    pub dt_s: f64,
    /// The efference copy: the command the body executed at the previous step (`None` at the
    /// first step), for cues that predict or integrate self-motion (`specs/semantics.md`,
    /// rule 2b).
    pub executed: Option<MotorCommand>,
    /// The extractor's own random stream.
    pub rng: &'a mut Rng,
}

/// Computes an agent's whole cue frame from its percept. Cues that depend on other cues
/// (a window that starts at an onset) are composed here.
///
/// An extractor whose IID is measured in the two bins from the echo onset, bins of 0.1 m:
///
/// ```
/// use brooks::{BinauralEnvelope, CueContext, CueExtractor, CueFrame, SeedTree};
/// # use serde::Serialize;
/// # #[derive(Clone, Debug, Default, Serialize)]
/// # struct Echo {
/// #     onset_m: f64,
/// #     iid_db: f64,
/// # }
/// # impl CueFrame for Echo {
/// #     const NAMES: &'static [&'static str] = &["onset_m", "iid_db"];
/// #     fn value(&self, i: usize) -> f64 {
/// #         [self.onset_m, self.iid_db].get(i).copied().unwrap_or(f64::NAN)
/// #     }
/// #     fn set(&mut self, i: usize, v: f64) {
/// #         match i {
/// #             0 => self.onset_m = v,
/// #             1 => self.iid_db = v,
/// #             _ => {}
/// #         }
/// #     }
/// # }
///
/// /// Range per envelope bin, m.
/// const BIN_M: f64 = 0.1;
///
/// struct OnsetThenIid {
///     /// The level an onset bin exceeds, percept units.
///     threshold: f64,
/// }
///
/// impl CueExtractor<BinauralEnvelope> for OnsetThenIid {
///     type Frame = Echo; // `onset_m` and `iid_db`
///     fn extract(&mut self, p: &BinauralEnvelope, _ctx: &mut CueContext<'_>, frame: &mut Echo) {
///         let onset = (0..p.bins()).find(|&i| p.left[i].max(p.right[i]) > self.threshold);
///         let onset = onset.unwrap_or(p.bins());
///         let window = onset..(onset + 2).min(p.bins());
///         let (l, r): (f64, f64) = (p.left[window.clone()].iter().sum(), p.right[window].iter().sum());
///         frame.onset_m = onset as f64 * BIN_M;
///         frame.iid_db = if l > 0.0 && r > 0.0 { 20.0 * (l / r).log10() } else { 0.0 };
///     }
/// }
///
/// let echo = BinauralEnvelope {
///     left: vec![0.0, 0.0, 0.0, 1.0, 1.0, 0.0],
///     right: vec![0.0, 0.0, 0.0, 0.1, 0.1, 0.0],
/// };
/// let (mut frame, mut rng) = (Echo::default(), SeedTree::new(1).rng());
/// let mut ctx = CueContext { step: 0, dt_s: 0.02, executed: None, rng: &mut rng };
/// OnsetThenIid { threshold: 0.5 }.extract(&echo, &mut ctx, &mut frame);
/// assert!((frame.onset_m - 0.3).abs() < 1e-12);
/// assert!((frame.iid_db - 20.0).abs() < 1e-9); // the left ear hears ten times more
/// ```
pub trait CueExtractor<P> {
    type Frame: CueFrame;
    fn reset(&mut self, _reference: Option<&P>) {}
    fn extract(&mut self, percept: &P, ctx: &mut CueContext<'_>, frame: &mut Self::Frame);
}

impl<P, X: CueExtractor<P> + ?Sized> CueExtractor<P> for Box<X> {
    type Frame = X::Frame;
    fn reset(&mut self, reference: Option<&P>) {
        (**self).reset(reference)
    }
    fn extract(&mut self, percept: &P, ctx: &mut CueContext<'_>, frame: &mut Self::Frame) {
        (**self).extract(percept, ctx, frame)
    }
}
