//! A Gymnasium-shaped environment whose action is *which loop drives*: the world, the
//! agent's sensor, cues and loops, with the arbiter left to a learning algorithm.
//!
//! This is the strategy-selection problem of the reference model (docs/reference-model.md §6): the
//! learner sees the percept, picks a loop, and the loop's command moves the body.
//!
//! An episode stepped here is the episode [`crate::run_episode`] flies for the same seed and
//! the same choices: the same seeds, the same order of operations (`specs/semantics.md`), the
//! same ends, and — through [`SelectionEnv::reset_traced`] and [`SelectionEnv::step_traced`] —
//! the same records to a trace sink or a labeller, so that a learner outside the runner (a
//! Python agent) gets the outcome labels and traces the battery runner gives.

use crate::agent::{Agent, AssemblyError, BoxedBehavior};
use crate::arbiter::{Arbiter, ArbiterInput, Decision, Reasons};
use crate::cue::CueExtractor;
use crate::env::{EnvError, Environment, Transition};
use crate::episode::{EndOnLoop, EpisodeError, EpisodeRules};
use crate::motor::MotorCommand;
use crate::seed::{Rng, SeedTree};
use crate::sensor::Sensor;
use crate::trace::{EpisodeEnd, EpisodeHeader, NoTrace, StepRecord, TraceSink};
use std::borrow::Cow;

/// How traces and decisions name the arbiter of a selection environment.
const EXTERNAL: &str = "external";

/// The arbiter slot of a selection environment: decisions come from outside.
#[derive(Clone, Copy, Debug, Default)]
pub struct ExternalChoice;

impl<P, F> Arbiter<P, F> for ExternalChoice {
    fn decide(&mut self, _input: &ArbiterInput<'_, P, F>, _rng: &mut Rng) -> Decision {
        // Never called: SelectionEnv passes every decision in with `Agent::apply`.
        Decision::select(0, Reasons::rule(EXTERNAL))
    }
    fn name(&self) -> Cow<'static, str> {
        Cow::Borrowed(EXTERNAL)
    }
}

/// World + agent body parts, stepped by loop index.
pub struct SelectionEnv<E, S: Sensor, X: CueExtractor<S::Percept>> {
    world: E,
    agent: Agent<S, X, ExternalChoice>,
    /// The step cap and the loop endings that end an episode, as in [`crate::run_episode`]
    /// (rule 8b). The default has no cap.
    rules: EpisodeRules,
    state: State,
    /// A step acted ([`SelectionEnv::act`]) and its stimulus not yet sensed: the next step
    /// waits for [`SelectionEnv::perceive`] or [`crate::batch_env::perceive_all`].
    awaiting_percept: bool,
    /// The running episode's index (for trace records), steps and return.
    episode: u64,
    steps: u64,
    total_reward: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum State {
    Fresh,
    Running,
    Over,
}

impl<E, S, X> SelectionEnv<E, S, X>
where
    S: Sensor,
    X: CueExtractor<S::Percept>,
    E: Environment<Action = MotorCommand, Observation = S::Stimulus>,
{
    pub fn new(
        world: E,
        sensor: S,
        cues: X,
        loops: Vec<BoxedBehavior<X::Frame>>,
        dt_s: f64,
    ) -> Result<Self, AssemblyError> {
        Ok(Self {
            world,
            agent: Agent::new(sensor, cues, loops, ExternalChoice, dt_s)?,
            rules: EpisodeRules::default(),
            state: State::Fresh,
            awaiting_percept: false,
            episode: 0,
            steps: 0,
            total_reward: 0.0,
        })
    }

    /// End episodes on these loop endings too (names are checked against the loops); no cap.
    pub fn with_end_on(self, end_on: Vec<EndOnLoop>) -> Result<Self, EpisodeError> {
        self.with_rules(EpisodeRules {
            end_on,
            ..EpisodeRules::default()
        })
    }

    /// End episodes as `rules` say: truncated at `rules.max_steps` steps, terminated on the
    /// loop endings they name — what [`crate::run_episode`] does with the same rules.
    pub fn with_rules(mut self, rules: EpisodeRules) -> Result<Self, EpisodeError> {
        rules.check(&crate::trace::loop_names(self.agent.loop_names()))?;
        self.rules = rules;
        Ok(self)
    }

    pub fn loop_names(&self) -> &[Cow<'static, str>] {
        self.agent.loop_names()
    }
    pub fn world(&self) -> &E {
        &self.world
    }
    pub fn world_mut(&mut self) -> &mut E {
        &mut self.world
    }
    pub fn agent(&self) -> &Agent<S, X, ExternalChoice> {
        &self.agent
    }
}

impl<E, S, X> SelectionEnv<E, S, X>
where
    S: Sensor,
    X: CueExtractor<S::Percept>,
    E: Environment<Action = MotorCommand, Observation = S::Stimulus>,
{
    /// [`Environment::reset`], telling `sink` what [`crate::run_episode`] tells it at the start
    /// of an episode: the header (`episode`, the seed, the loops, `label`), then the reset info.
    pub fn reset_traced<T>(
        &mut self,
        seed: u64,
        episode: u64,
        label: &str,
        sink: &mut T,
    ) -> Result<(&S::Percept, E::Info), EpisodeError>
    where
        T: TraceSink<S::Percept, X::Frame, E::Info>,
    {
        sink.begin_episode(&EpisodeHeader {
            episode,
            seed,
            loops: crate::trace::loop_names(self.agent.loop_names()),
            arbiter: EXTERNAL.to_owned(),
            label: label.to_owned(),
        })?;
        self.start(seed, episode, sink)
    }

    /// Rule 0: reset the world, then the agent with the world's reference stimulus (the
    /// header left to the caller, so that an untraced reset allocates nothing).
    fn start<T>(&mut self, seed: u64, episode: u64, sink: &mut T) -> Result<(&S::Percept, E::Info), EpisodeError>
    where
        T: TraceSink<S::Percept, X::Frame, E::Info>,
    {
        let (world_seed, agent_seed) = crate::episode::episode_seeds(SeedTree::new(seed));
        let (_, info) = self.world.reset(world_seed)?;
        sink.reset(episode, &info)?;
        self.agent.reset(agent_seed, self.world.reference_observation());
        self.agent.perceive(self.world.observation());
        self.state = State::Running;
        self.awaiting_percept = false;
        (self.episode, self.steps, self.total_reward) = (episode, 0, 0.0);
        Ok((self.agent.percept(), info))
    }

    /// [`Environment::step`], recording the step to `sink` as [`crate::run_episode`] records
    /// it (the percept the choice was made on, cues, proposals, decision, lifecycle, reward,
    /// flags, info) and, at the end, the episode's end.
    pub fn step_traced<T>(
        &mut self,
        action: usize,
        sink: &mut T,
    ) -> Result<Transition<'_, S::Percept, E::Info>, EpisodeError>
    where
        T: TraceSink<S::Percept, X::Frame, E::Info>,
    {
        self.advance(action, Some(sink))
    }

    /// One step; with no sink nothing is recorded, and nothing allocated (the training path).
    fn advance<T>(
        &mut self,
        action: usize,
        sink: Option<&mut T>,
    ) -> Result<Transition<'_, S::Percept, E::Info>, EpisodeError>
    where
        T: TraceSink<S::Percept, X::Frame, E::Info>,
    {
        let outcome = self.act_with(action, sink)?;
        self.perceive();
        Ok(outcome.with_observation(self.agent.percept()))
    }

    /// A step up to its perception: the loop drives, the world moves, the step is recorded
    /// and the episode's end decided. Sense the new stimulus next (rule 7), with
    /// [`SelectionEnv::perceive`] or, for many environments in one sensor call,
    /// [`crate::batch_env::perceive_all`]; both give the bits of [`Environment::step`],
    /// which is the two in a row. The next step is refused until then.
    pub fn act(&mut self, action: usize) -> Result<Stepped<E::Info>, EnvError> {
        self.act_with::<NoTrace>(action, None).map_err(env_error)
    }

    /// [`SelectionEnv::act`], recording the step to `sink` as [`SelectionEnv::step_traced`]
    /// does.
    pub fn act_traced<T>(&mut self, action: usize, sink: &mut T) -> Result<Stepped<E::Info>, EpisodeError>
    where
        T: TraceSink<S::Percept, X::Frame, E::Info>,
    {
        self.act_with(action, Some(sink))
    }

    /// Rule 7 by the agent's own sensor: the percept of the stimulus at the new pose.
    pub fn perceive(&mut self) {
        self.agent.perceive(self.world.observation());
        self.awaiting_percept = false;
    }

    fn act_with<T>(&mut self, action: usize, mut sink: Option<&mut T>) -> Result<Stepped<E::Info>, EpisodeError>
    where
        T: TraceSink<S::Percept, X::Frame, E::Info>,
    {
        if self.awaiting_percept {
            return Err(EnvError::NotPerceived.into());
        }
        match self.state {
            State::Fresh => return Err(EnvError::NotReset.into()),
            State::Over => return Err(EnvError::EpisodeOver.into()),
            State::Running => {}
        }
        let loops = self.agent.loop_names().len();
        if action >= loops {
            return Err(EnvError::InvalidAction(format!("loop {action} of {loops}")).into());
        }
        let command = self.agent.apply(Decision::select(action, Reasons::rule(EXTERNAL)));
        let t = self.world.step(&command)?;
        let (reward, terminated, truncated, info) = (t.reward, t.terminated, t.truncated, t.info);
        self.total_reward += reward;
        self.steps += 1;
        // Rule 8b, and the cap, exactly as the runner applies them.
        let loop_ending = (!terminated && !truncated)
            .then(|| {
                self.rules
                    .loop_ending(self.agent.loop_names(), self.agent.lifecycle_events())
                    .copied()
            })
            .flatten();
        let terminated = terminated || loop_ending.is_some();
        let truncated = truncated || (!terminated && self.steps >= self.rules.max_steps);
        if let Some(sink) = sink.as_mut() {
            sink.record(&StepRecord {
                episode: self.episode,
                step: self.steps - 1,
                percept: sink.wants_percepts().then(|| self.agent.percept()),
                cues: self.agent.cues(),
                proposals: self.agent.proposals(),
                decision: self.agent.decision(),
                command,
                lifecycle: self.agent.lifecycle_events(),
                reward,
                terminated,
                truncated,
                info: &info,
            })?;
        }
        if terminated || truncated {
            self.state = State::Over;
            let lifecycle = self.agent.finish();
            if let Some(sink) = sink {
                sink.end_episode(&EpisodeEnd {
                    episode: self.episode,
                    steps: self.steps,
                    total_reward: self.total_reward,
                    terminated,
                    truncated,
                    lifecycle: lifecycle.to_vec(),
                    loop_ending,
                })?;
            }
        }
        self.awaiting_percept = true;
        Ok(Stepped {
            reward,
            terminated,
            truncated,
            info,
        })
    }

    /// The world's stimulus and the agent's percept, for a batch's sensor to write.
    pub(crate) fn stimulus_and_percept(&mut self) -> (&S::Stimulus, &mut S::Percept) {
        (self.world.observation(), self.agent.percept_mut())
    }

    /// The cue frame of a percept a batch's sensor wrote (rule 2), ending rule 7.
    pub(crate) fn extract_cues(&mut self) {
        self.agent.extract_cues();
        self.awaiting_percept = false;
    }

    /// Whether the last step acted and still waits for its perception.
    pub fn awaits_percept(&self) -> bool {
        self.awaiting_percept
    }
}

/// A step's result before its perception: a [`Transition`] without the observation.
#[derive(Clone, Debug, PartialEq)]
pub struct Stepped<I> {
    pub reward: f64,
    pub terminated: bool,
    pub truncated: bool,
    pub info: I,
}

impl<I> Stepped<I> {
    fn with_observation<O: ?Sized>(self, observation: &O) -> Transition<'_, O, I> {
        Transition {
            observation,
            reward: self.reward,
            terminated: self.terminated,
            truncated: self.truncated,
            info: self.info,
        }
    }
}

/// An error of the untraced path: [`NoTrace`] never fails, so only the world's errors remain.
fn env_error(e: EpisodeError) -> EnvError {
    match e {
        EpisodeError::Env(e) => e,
        other => EnvError::World(Box::new(other)),
    }
}

impl<E, S, X> Environment for SelectionEnv<E, S, X>
where
    S: Sensor,
    X: CueExtractor<S::Percept>,
    E: Environment<Action = MotorCommand, Observation = S::Stimulus>,
{
    type Observation = S::Percept;
    type Action = usize;
    type Info = E::Info;

    fn reset(&mut self, seed: u64) -> Result<(&S::Percept, E::Info), EnvError> {
        self.start(seed, 0, &mut NoTrace).map_err(env_error)
    }

    fn step(&mut self, action: &usize) -> Result<Transition<'_, S::Percept, E::Info>, EnvError> {
        self.advance::<NoTrace>(*action, None).map_err(env_error)
    }

    fn observation(&self) -> &S::Percept {
        self.agent.percept()
    }
}
