//! `Behavior`: a sensorimotor loop, cues → motor command.

use crate::lifecycle::{LoopEnding, LoopStatus};
use crate::motor::{CommandBounds, MotorCommand};
use crate::seed::Rng;
use std::borrow::Cow;

/// What the framework hands a loop each step. Time comes in as an argument (after bonsai):
/// a loop never reads a clock.
pub struct BehaviorContext<'a> {
    /// Steps since the episode began (0 for the first decision).
    pub step: u64,
    /// Seconds per step: the experiment's, the one the world moves the body by.
    pub dt_s: f64,
    /// Whether this loop drove the body at the previous step.
    pub status: LoopStatus,
    /// The efference copy: the command the body executed at the previous step (the driving
    /// loop's proposal or the fused command; `None` at the first step). A loop that integrates
    /// its own motion (dead reckoning) reads this, not its own last proposal, which another
    /// loop may have overridden (`specs/semantics.md`, rule 2b).
    pub executed: Option<MotorCommand>,
    /// This loop's own random stream (derived from the episode seed and the loop's name).
    pub rng: &'a mut Rng,
    ending: Option<LoopEnding>,
}

impl<'a> BehaviorContext<'a> {
    pub fn new(step: u64, dt_s: f64, status: LoopStatus, executed: Option<MotorCommand>, rng: &'a mut Rng) -> Self {
        Self {
            step,
            dt_s,
            status,
            executed,
            rng,
            ending: None,
        }
    }

    /// Say that this loop reached its goal. Takes effect if the loop drives at this step:
    /// the trace records `succeeded`, the loop rests afterwards, and a task may end the
    /// episode on it (`specs/semantics.md`, rule 5b).
    pub fn succeed(&mut self) {
        self.ending = Some(LoopEnding::Succeeded);
    }

    /// Say that this loop cannot reach its goal (as [`BehaviorContext::succeed`]).
    pub fn fail(&mut self) {
        self.ending = Some(LoopEnding::Failed);
    }

    /// The ending the loop reported at this step, if any.
    pub fn ending(&self) -> Option<LoopEnding> {
        self.ending
    }
}

/// A sensorimotor loop. The one required method computes a command from the cue frame; the
/// lifecycle hooks are called by the framework (never by the loop itself) and default to
/// doing nothing. A loop that can finish its work says so through its context
/// ([`BehaviorContext::succeed`], [`BehaviorContext::fail`]).
///
/// Contract (checked by `testkit::check_behavior`): commands are finite and inside
/// [`Behavior::bounds`]; equal cue sequences and equal random streams give equal commands.
///
/// A bat's approach loop: fly at 2 m/s and turn towards the louder ear, at most 1 rad/s:
///
/// ```
/// use brooks::{Behavior, BehaviorContext, CommandBounds, LoopStatus, MotorCommand, SeedTree};
/// use std::borrow::Cow;
///
/// /// The cue it reads: the interaural intensity difference, dB (> 0: the left ear is louder).
/// struct Iid {
///     iid_db: f64,
/// }
///
/// struct Approach;
///
/// impl Behavior<Iid> for Approach {
///     fn propose(&mut self, cues: &Iid, _ctx: &mut BehaviorContext<'_>) -> MotorCommand {
///         MotorCommand::new(2.0, (0.1 * cues.iid_db).clamp(-1.0, 1.0))
///     }
///     fn name(&self) -> Cow<'static, str> {
///         Cow::Borrowed("approach")
///     }
///     fn bounds(&self) -> CommandBounds {
///         CommandBounds { linear_m_s: (2.0, 2.0), angular_rad_s: (-1.0, 1.0) }
///     }
/// }
///
/// let mut rng = SeedTree::new(1).rng();
/// let mut ctx = BehaviorContext::new(0, 0.02, LoopStatus::Inactive, None, &mut rng); // step 0, 20 ms
/// let mut approach = Approach;
/// let command = approach.propose(&Iid { iid_db: 25.0 }, &mut ctx);
/// assert_eq!(command, MotorCommand::new(2.0, 1.0)); // louder left: turn left, saturated
/// assert!(approach.bounds().contains(&command));
/// let command = approach.propose(&Iid { iid_db: -5.0 }, &mut ctx);
/// assert_eq!(command, MotorCommand::new(2.0, -0.5));
/// ```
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

    /// Checked when an agent is assembled: can this loop run at steps of `dt_s` seconds? A
    /// loop whose laws are written per step (the reference bat's, at 50 Hz) refuses others.
    fn check_step(&self, _dt_s: f64) -> Result<(), String> {
        Ok(())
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
    /// Its ending (`succeed` or `fail` while it drove) took effect: it rests from now on,
    /// and is not also finished if this ending ends the episode (rules 5b, 9).
    fn on_ended(&mut self, _ending: LoopEnding) {}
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
    fn check_step(&self, dt_s: f64) -> Result<(), String> {
        (**self).check_step(dt_s)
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
    fn on_ended(&mut self, ending: LoopEnding) {
        (**self).on_ended(ending)
    }
}
