//! `Behavior`: a sensorimotor loop, cues → motor command.

use crate::lifecycle::LoopStatus;
use crate::motor::{CommandBounds, MotorCommand};
use crate::seed::Rng;
use std::borrow::Cow;

/// What the framework hands a loop each step. Time comes in as an argument (after bonsai):
/// a loop never reads a clock.
pub struct BehaviorContext<'a> {
    /// Steps since the episode began (0 for the first decision).
    pub step: u64,
    /// Seconds per step.
    pub dt_s: f64,
    /// Whether this loop drove the body at the previous step.
    pub status: LoopStatus,
    /// This loop's own random stream (derived from the episode seed and the loop's name).
    pub rng: &'a mut Rng,
}

/// A sensorimotor loop. The one required method computes a command from the cue frame; the
/// lifecycle hooks are called by the framework (never by the loop itself) and default to
/// doing nothing.
///
/// Contract (checked by `testkit::check_behavior`): commands are finite and inside
/// [`Behavior::bounds`]; equal cue sequences and equal random streams give equal commands.
pub trait Behavior<F> {
    fn propose(&mut self, cues: &F, ctx: &mut BehaviorContext<'_>) -> MotorCommand;

    /// The loop's name, used by arbiters (specs name loops), policy files and traces.
    fn name(&self) -> Cow<'static, str> {
        let full = std::any::type_name::<Self>();
        Cow::Borrowed(full.rsplit("::").next().unwrap_or(full))
    }

    /// The range its commands stay in.
    fn bounds(&self) -> CommandBounds {
        CommandBounds::UNBOUNDED
    }

    /// Start of an episode: drop all state.
    fn reset(&mut self) {}
    /// It starts driving this step: called after arbitration, before the body moves
    /// (`specs/semantics.md`, rule 5).
    fn on_activated(&mut self) {}
    /// Another loop took over.
    fn on_cancelled(&mut self) {}
    /// The episode ended while it drove.
    fn on_finished(&mut self) {}
}

impl<F, B: Behavior<F> + ?Sized> Behavior<F> for Box<B> {
    fn propose(&mut self, cues: &F, ctx: &mut BehaviorContext<'_>) -> MotorCommand {
        (**self).propose(cues, ctx)
    }
    fn name(&self) -> Cow<'static, str> {
        (**self).name()
    }
    fn bounds(&self) -> CommandBounds {
        (**self).bounds()
    }
    fn reset(&mut self) {
        (**self).reset()
    }
    fn on_activated(&mut self) {
        (**self).on_activated()
    }
    fn on_cancelled(&mut self) {
        (**self).on_cancelled()
    }
    fn on_finished(&mut self) {
        (**self).on_finished()
    }
}
