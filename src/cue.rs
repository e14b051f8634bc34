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
