//! `Cue`: percept → one typed, unit-carrying value; and the frame that holds an agent's cues.

use crate::seed::Rng;
use serde::Serialize;
use std::fmt::Debug;

/// One cue: a value extracted from an input (usually the percept). The unit belongs in the
/// value's type or in its field names (`_m`, `_db`).
///
/// A cue may keep per-episode state (a background to subtract) set in [`Cue::reset`]. It may
/// draw random numbers only from the stream it is handed.
pub trait Cue<I: ?Sized> {
    type Value;
    /// The reference stimulus percept of this episode (what the sensor gives with nothing in
    /// view), when the world provides one.
    fn reset(&mut self, _reference: Option<&I>) {}
    fn extract(&mut self, input: &I, rng: &mut Rng) -> Self::Value;
}

/// The frame of all cues an agent computes in one step. Loops and arbiters read it typed;
/// rules written as data (thresholds in a spec) and traces read it by name.
pub trait CueFrame: Clone + Debug + Default + Serialize {
    /// Names of the scalar cues, units in the names. Index `i` of [`CueFrame::value`].
    const NAMES: &'static [&'static str];
    fn value(&self, index: usize) -> f64;
    fn set(&mut self, index: usize, value: f64);

    fn index_of(name: &str) -> Option<usize> {
        Self::NAMES.iter().position(|n| *n == name)
    }
}

/// Computes an agent's whole cue frame from its percept. Cues that depend on other cues
/// (a window that starts at an onset) are composed here.
pub trait CueExtractor<P> {
    type Frame: CueFrame;
    fn reset(&mut self, _reference: Option<&P>) {}
    fn extract(&mut self, percept: &P, rng: &mut Rng, frame: &mut Self::Frame);
}
