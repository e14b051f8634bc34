//! The agent: a sensor, a cue extractor, loops and an arbiter, composed, with the step
//! order of `specs/semantics.md` (rules 1–6) in one place.

use crate::arbiter::{Arbiter, ArbiterInput, Choice, Decision, GroundTruth, Reasons};
use crate::behavior::{Behavior, BehaviorContext};
use crate::cue::{CueContext, CueExtractor};
use crate::lifecycle::{Lifecycle, LifecycleEvent, LifecycleKind, LoopEnding, LoopStatus};
use crate::motor::MotorCommand;
use crate::seed::{Rng, SeedTree};
use crate::sensor::Sensor;
use std::borrow::Cow;
use thiserror::Error;

/// A loop as the agent stores it.
pub type BoxedBehavior<F> = Box<dyn Behavior<F> + Send>;

/// Why an agent could not be assembled.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum AssemblyError {
    #[error("an agent needs at least one loop")]
    NoLoops,
    #[error("a batch of environments needs at least one environment")]
    EmptyBatch,
    #[error("two loops are called `{0}`; loop names must be unique")]
    DuplicateLoop(String),
    #[error("arbiter `{arbiter}` cannot drive loops {loops:?}: {reason}")]
    Rejected {
        arbiter: String,
        loops: Vec<String>,
        reason: String,
    },
    #[error("the step length must be positive and finite, got {0} s")]
    BadStep(f64),
    #[error("loop `{name}` cannot run at steps of {dt_s} s: {reason}")]
    Step { name: String, dt_s: f64, reason: String },
    #[error(transparent)]
    Registry(#[from] crate::registry::RegistryError),
}

/// The random streams of one episode, derived from the agent's seed by name.
struct Streams {
    cues: Rng,
    loops: Vec<Rng>,
    arbiter: Rng,
}

impl Streams {
    fn derive(seed: SeedTree, names: &[Cow<'static, str>]) -> Self {
        Self {
            cues: seed.child("cues").rng(),
            loops: names.iter().map(|n| Self::loop_stream(&seed, n)).collect(),
            arbiter: seed.child("arbiter").rng(),
        }
    }

    /// The same streams as [`Streams::derive`], written over these (an episode's reset
    /// allocates nothing).
    fn rederive(&mut self, seed: SeedTree, names: &[Cow<'static, str>]) {
        if self.loops.len() != names.len() {
            *self = Self::derive(seed, names);
            return;
        }
        self.cues = seed.child("cues").rng();
        for (stream, name) in self.loops.iter_mut().zip(names) {
            *stream = Self::loop_stream(&seed, name);
        }
        self.arbiter = seed.child("arbiter").rng();
    }

    fn loop_stream(seed: &SeedTree, name: &str) -> Rng {
        seed.child("loop").child(name).rng()
    }
}

/// A behavior-based agent.
pub struct Agent<S: Sensor, X: CueExtractor<S::Percept>, A> {
    sensor: S,
    cue_extractor: X,
    loops: Vec<BoxedBehavior<X::Frame>>,
    names: Vec<Cow<'static, str>>,
    arbiter: A,
    dt_s: f64,
    // Running state (bonsai's split: the parts above describe, these run).
    percept: S::Percept,
    reference: Option<S::Percept>,
    cues: X::Frame,
    proposals: Vec<MotorCommand>,
    decision: Decision,
    command: MotorCommand,
    lifecycle: Lifecycle,
    /// Endings the loops reported at this step's proposals.
    endings: Vec<(usize, LoopEnding)>,
    /// The loop that drove at the previous step (`None` at the first step or after fusion).
    driver: Option<usize>,
    /// The command the body executed at the previous step (the efference copy).
    executed: Option<MotorCommand>,
    streams: Streams,
    step: u64,
}

impl<S, X, A> Agent<S, X, A>
where
    S: Sensor,
    X: CueExtractor<S::Percept>,
    A: Arbiter<S::Percept, X::Frame>,
{
    /// Assemble an agent. Loop names must be unique and the arbiter must accept them.
    pub fn new(
        sensor: S,
        cue_extractor: X,
        loops: Vec<BoxedBehavior<X::Frame>>,
        arbiter: A,
        dt_s: f64,
    ) -> Result<Self, AssemblyError> {
        if loops.is_empty() {
            return Err(AssemblyError::NoLoops);
        }
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(AssemblyError::BadStep(dt_s));
        }
        let names: Vec<Cow<'static, str>> = loops.iter().map(|b| b.name()).collect();
        for (i, n) in names.iter().enumerate() {
            if names[..i].contains(n) {
                return Err(AssemblyError::DuplicateLoop(n.to_string()));
            }
        }
        for (behavior, name) in loops.iter().zip(&names) {
            behavior.check_step(dt_s).map_err(|reason| AssemblyError::Step {
                name: name.to_string(),
                dt_s,
                reason,
            })?;
        }
        arbiter.accepts(&names).map_err(|reason| AssemblyError::Rejected {
            arbiter: arbiter.name().into_owned(),
            loops: names.iter().map(|n| n.to_string()).collect(),
            reason,
        })?;
        let percept = sensor.blank_percept();
        let streams = Streams::derive(SeedTree::new(0), &names);
        let n = loops.len();
        Ok(Self {
            sensor,
            cue_extractor,
            loops,
            names,
            arbiter,
            dt_s,
            percept,
            reference: None,
            cues: X::Frame::default(),
            proposals: vec![MotorCommand::STOP; n],
            decision: Decision::select(0, Reasons::default()),
            command: MotorCommand::STOP,
            lifecycle: Lifecycle::new(n),
            endings: Vec::with_capacity(n),
            driver: None,
            executed: None,
            streams,
            step: 0,
        })
    }

    /// Start an episode: derive every stream from `seed`, reset all parts, and hand the cue
    /// extractor the sensor's view of the world's reference stimulus (rule 0).
    pub fn reset(&mut self, seed: SeedTree, reference: Option<&S::Stimulus>) {
        self.streams.rederive(seed, &self.names);
        self.sensor.reset();
        match reference {
            // The previous episode's reference percept is reused: a reset allocates nothing.
            Some(stimulus) => {
                let percept = self.reference.get_or_insert_with(|| self.sensor.blank_percept());
                self.sensor.sense(stimulus, percept);
            }
            None => self.reference = None,
        }
        self.sensor.reset();
        self.cue_extractor.reset(self.reference.as_ref());
        self.loops.iter_mut().for_each(|b| b.reset());
        self.arbiter.reset();
        self.lifecycle.reset();
        self.endings.clear();
        self.driver = None;
        self.executed = None;
        self.step = 0;
    }

    /// Rules 1–2: sense the stimulus, then extract the cue frame from the new percept (with
    /// the efference copy of the previous step, rule 2b).
    pub fn perceive(&mut self, stimulus: &S::Stimulus) {
        self.sensor.sense(stimulus, &mut self.percept);
        self.extract_cues();
    }

    /// The percept to be written by a sensor outside the agent: a batch's
    /// [`crate::BatchSensor`], which senses many agents' stimuli in one call. Follow it with
    /// [`Agent::extract_cues`]; the two are [`Agent::perceive`].
    pub(crate) fn percept_mut(&mut self) -> &mut S::Percept {
        &mut self.percept
    }

    /// The agent's sensor, for a batch that senses other agents' stimuli with it (a
    /// [`crate::BatchSensor`] keeps no state between calls, so any copy gives the same bits).
    pub(crate) fn into_sensor(self) -> S {
        self.sensor
    }

    /// Rule 2 alone: the cue frame of the percept as it stands.
    pub(crate) fn extract_cues(&mut self) {
        let mut ctx = CueContext {
            step: self.step,
            dt_s: self.dt_s,
            executed: self.executed,
            rng: &mut self.streams.cues,
        };
        self.cue_extractor.extract(&self.percept, &mut ctx, &mut self.cues);
    }

    /// Rules 3–5: every loop proposes, the arbiter decides, the lifecycle moves. Returns the
    /// command for the body.
    pub fn decide(&mut self, truth: Option<&dyn GroundTruth>) -> MotorCommand {
        self.propose_all();
        let input = ArbiterInput {
            step: self.step,
            percept: &self.percept,
            cues: &self.cues,
            proposals: &self.proposals,
            loop_names: &self.names,
            previous: self.previous(),
            truth,
        };
        let decision = self.arbiter.decide(&input, &mut self.streams.arbiter);
        self.commit(decision)
    }

    /// Rules 3–5 with the decision made outside (a learning algorithm's action).
    pub fn apply(&mut self, decision: Decision) -> MotorCommand {
        self.propose_all();
        self.commit(decision)
    }

    /// End of episode: the driving loop finishes (rule 9).
    pub fn finish(&mut self) -> &[LifecycleEvent] {
        let events = self.lifecycle.finish();
        for e in events {
            self.loops[e.loop_index].on_finished();
        }
        events
    }

    /// The loop that drove at the previous step (rule 4).
    fn previous(&self) -> Option<usize> {
        self.driver
    }

    fn propose_all(&mut self) {
        let status = self.lifecycle.status();
        self.endings.clear();
        for (i, (b, rng)) in self.loops.iter_mut().zip(self.streams.loops.iter_mut()).enumerate() {
            let mut ctx = BehaviorContext::new(self.step, self.dt_s, status[i], self.executed, rng);
            self.proposals[i] = b.propose(&self.cues, &mut ctx);
            if let Some(ending) = ctx.ending() {
                self.endings.push((i, ending));
            }
        }
    }

    fn commit(&mut self, decision: Decision) -> MotorCommand {
        // An out-of-range selection is an arbiter bug; never index out of bounds on it.
        let decision = match decision.choice {
            Choice::Select(i) if i >= self.loops.len() => {
                tracing::error!(
                    selected = i,
                    loops = self.loops.len(),
                    "arbiter selected a loop that does not exist; stopping"
                );
                Decision::fuse(MotorCommand::STOP, Reasons::rule("invalid selection"))
            }
            _ => decision,
        };
        let command = match decision.choice {
            Choice::Select(i) => self.proposals[i],
            Choice::Fuse(c) => c,
        };
        let events = match decision.choice {
            Choice::Select(k) => self.lifecycle.transition(|i| i == k),
            Choice::Fuse(_) => self.lifecycle.transition(|_| true),
        };
        for e in events {
            match e.kind {
                LifecycleKind::Activated => self.loops[e.loop_index].on_activated(),
                LifecycleKind::Cancelled => self.loops[e.loop_index].on_cancelled(),
                LifecycleKind::Finished => self.loops[e.loop_index].on_finished(),
                LifecycleKind::Succeeded | LifecycleKind::Failed => {}
            }
        }
        // Rule 5b: a loop that drives at this step and reported an ending ends its work; a
        // resting loop's report is ignored.
        for &(i, ending) in &self.endings {
            if self.lifecycle.end(i, ending) {
                self.loops[i].on_ended(ending);
            }
        }
        self.driver = decision.selected();
        self.executed = Some(command);
        self.decision = decision;
        self.command = command;
        self.step += 1;
        command
    }

    /// The ending a driving loop reported at this step, if any (rule 5b).
    pub fn ending(&self) -> Option<(usize, LoopEnding)> {
        self.lifecycle
            .events()
            .iter()
            .find_map(|e| e.kind.ending().map(|ending| (e.loop_index, ending)))
    }

    pub fn percept(&self) -> &S::Percept {
        &self.percept
    }
    /// The sensor's view of this episode's reference stimulus.
    pub fn reference_percept(&self) -> Option<&S::Percept> {
        self.reference.as_ref()
    }
    pub fn cues(&self) -> &X::Frame {
        &self.cues
    }
    pub fn proposals(&self) -> &[MotorCommand] {
        &self.proposals
    }
    pub fn decision(&self) -> &Decision {
        &self.decision
    }
    pub fn command(&self) -> MotorCommand {
        self.command
    }
    /// The command executed at the previous step, as the loops and cue extractor see it.
    pub fn executed(&self) -> Option<MotorCommand> {
        self.executed
    }
    pub fn lifecycle_events(&self) -> &[LifecycleEvent] {
        self.lifecycle.events()
    }
    pub fn loop_status(&self) -> &[LoopStatus] {
        self.lifecycle.status()
    }
    pub fn loop_names(&self) -> &[Cow<'static, str>] {
        &self.names
    }
    pub fn arbiter(&self) -> &A {
        &self.arbiter
    }
    pub fn arbiter_mut(&mut self) -> &mut A {
        &mut self.arbiter
    }
    pub fn sensor(&self) -> &S {
        &self.sensor
    }
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }
    /// Decisions taken so far in this episode.
    pub fn steps(&self) -> u64 {
        self.step
    }
}
