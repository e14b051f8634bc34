//! A Gymnasium-shaped environment whose action is *which loop drives*: the world, the
//! agent's sensor, cues and loops, with the arbiter left to a learning algorithm.
//!
//! This is the strategy-selection problem of the reference model (docs/reference-model.md §6): the
//! learner sees the percept, picks a loop, and the loop's command moves the body.

use crate::agent::{Agent, AssemblyError, BoxedBehavior};
use crate::arbiter::{Arbiter, ArbiterInput, Decision, Reasons};
use crate::cue::CueExtractor;
use crate::env::{EnvError, Environment, Transition};
use crate::episode::{EndOnLoop, EpisodeError, EpisodeRules};
use crate::motor::MotorCommand;
use crate::seed::{Rng, SeedTree};
use crate::sensor::Sensor;
use std::borrow::Cow;

/// The arbiter slot of a selection environment: decisions come from outside.
#[derive(Clone, Copy, Debug, Default)]
pub struct ExternalChoice;

impl<P, F> Arbiter<P, F> for ExternalChoice {
    fn decide(&mut self, _input: &ArbiterInput<'_, P, F>, _rng: &mut Rng) -> Decision {
        // Never called: SelectionEnv passes every decision in with `Agent::apply`.
        Decision::select(0, Reasons::rule("external"))
    }
    fn name(&self) -> Cow<'static, str> {
        Cow::Borrowed("external")
    }
}

/// World + agent body parts, stepped by loop index.
pub struct SelectionEnv<E, S: Sensor, X: CueExtractor<S::Percept>> {
    world: E,
    agent: Agent<S, X, ExternalChoice>,
    /// Loop endings that terminate an episode, as in [`crate::run_episode`] (rule 8b).
    rules: EpisodeRules,
    state: State,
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
        })
    }

    /// End episodes on these loop endings too (names are checked against the loops).
    pub fn with_end_on(mut self, end_on: Vec<EndOnLoop>) -> Result<Self, EpisodeError> {
        let rules = EpisodeRules { max_steps: 0, end_on };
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
        let (world_seed, agent_seed) = crate::episode::episode_seeds(SeedTree::new(seed));
        let (_, info) = self.world.reset(world_seed)?;
        self.agent.reset(agent_seed, self.world.reference_observation());
        self.agent.perceive(self.world.observation());
        self.state = State::Running;
        Ok((self.agent.percept(), info))
    }

    fn step(&mut self, action: &usize) -> Result<Transition<'_, S::Percept, E::Info>, EnvError> {
        match self.state {
            State::Fresh => return Err(EnvError::NotReset),
            State::Over => return Err(EnvError::EpisodeOver),
            State::Running => {}
        }
        let loops = self.agent.loop_names().len();
        if *action >= loops {
            return Err(EnvError::InvalidAction(format!("loop {action} of {loops}")));
        }
        let command = self.agent.apply(Decision::select(*action, Reasons::rule("external")));
        let t = self.world.step(&command)?;
        let (reward, mut terminated, truncated, info) = (t.reward, t.terminated, t.truncated, t.info);
        if !terminated && !truncated {
            terminated = self
                .rules
                .loop_ending(self.agent.loop_names(), self.agent.lifecycle_events())
                .is_some();
        }
        if terminated || truncated {
            self.agent.finish();
            self.state = State::Over;
        }
        self.agent.perceive(self.world.observation());
        Ok(Transition {
            observation: self.agent.percept(),
            reward,
            terminated,
            truncated,
            info,
        })
    }

    fn observation(&self) -> &S::Percept {
        self.agent.percept()
    }
}
