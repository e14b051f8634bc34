//! The episode runner: one agent, one world, one seed, one trace. The order of operations
//! is `specs/semantics.md`; each rule there names the test that holds this code to it.

use crate::agent::Agent;
use crate::arbiter::Arbiter;
use crate::cue::CueExtractor;
use crate::env::{EnvError, EnvInfo, Environment};
use crate::lifecycle::{LifecycleEvent, LoopEnding};
use crate::motor::MotorCommand;
use crate::seed::SeedTree;
use crate::sensor::Sensor;
use crate::trace::{loop_names, EpisodeEnd, EpisodeHeader, StepRecord, TraceError, TraceSink};
use serde::{Deserialize, Serialize};
use thiserror::Error;

#[derive(Debug, Error)]
pub enum EpisodeError {
    #[error(transparent)]
    Env(#[from] EnvError),
    #[error(transparent)]
    Trace(#[from] TraceError),
    #[error("the task ends episodes on loop `{0}`, which the agent does not have (it has {1:?})")]
    UnknownLoop(String, Vec<String>),
}

/// "End the episode when loop `loop` ends its work (with `ending`, or either)": how a task
/// ends an episode on a loop's own verdict, e.g. a docking loop that says it docked
/// (`specs/semantics.md`, rule 8b). Specs write it `{ loop = "dock", ending = "succeeded" }`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EndOnLoop {
    #[serde(rename = "loop")]
    pub loop_name: String,
    /// `None`: either ending.
    #[serde(default)]
    pub ending: Option<LoopEnding>,
}

impl EndOnLoop {
    fn matches(&self, loop_name: &str, ending: LoopEnding) -> bool {
        self.loop_name == loop_name && self.ending.is_none_or(|e| e == ending)
    }
}

/// How the runner ends an episode besides the world's own flags. The default has no cap
/// (`u64::MAX` steps) and no loop endings.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct EpisodeRules {
    /// Safety cap for worlds without their own limit; hitting it truncates the episode.
    pub max_steps: u64,
    /// Loop endings that terminate the episode.
    pub end_on: Vec<EndOnLoop>,
}

impl Default for EpisodeRules {
    fn default() -> Self {
        Self::capped(u64::MAX)
    }
}

impl EpisodeRules {
    /// At most `max_steps` steps, no loop endings.
    pub fn capped(max_steps: u64) -> Self {
        Self {
            max_steps,
            end_on: Vec::new(),
        }
    }

    /// Refuse rules that name a loop the agent does not have.
    pub fn check(&self, loop_names: &[String]) -> Result<(), EpisodeError> {
        match self.end_on.iter().find(|r| !loop_names.contains(&r.loop_name)) {
            Some(r) => Err(EpisodeError::UnknownLoop(r.loop_name.clone(), loop_names.to_vec())),
            None => Ok(()),
        }
    }

    /// The ending at this step that terminates the episode, if any.
    pub fn loop_ending<'a>(
        &self,
        names: &[std::borrow::Cow<'static, str>],
        events: &'a [LifecycleEvent],
    ) -> Option<&'a LifecycleEvent> {
        events.iter().find(|e| {
            e.kind
                .ending()
                .zip(names.get(e.loop_index))
                .is_some_and(|(ending, name)| self.end_on.iter().any(|r| r.matches(name, ending)))
        })
    }
}

/// The summary of an episode, with the world's last info.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeSummary<I> {
    pub end: EpisodeEnd,
    pub last_info: I,
}

/// Seeds of one episode: the world's and the agent's streams are separate children, so
/// changing an arbiter never changes the echoes a world draws.
pub fn episode_seeds(episode_seed: SeedTree) -> (u64, SeedTree) {
    (episode_seed.child("world").value(), episode_seed.child("agent"))
}

/// Run one episode to its end: terminated or truncated by the world, truncated at
/// `rules.max_steps`, or terminated by a loop ending the rules name.
pub fn run_episode<E, S, X, A, T>(
    agent: &mut Agent<S, X, A>,
    env: &mut E,
    episode: u64,
    seed: SeedTree,
    rules: &EpisodeRules,
    label: &str,
    sink: &mut T,
) -> Result<EpisodeSummary<E::Info>, EpisodeError>
where
    S: Sensor,
    X: CueExtractor<S::Percept>,
    A: Arbiter<S::Percept, X::Frame>,
    E: Environment<Action = MotorCommand, Observation = S::Stimulus>,
    E::Info: EnvInfo,
    T: TraceSink<S::Percept, X::Frame, E::Info>,
{
    let mut run = EpisodeRun::start(agent, env, episode, seed, rules, label, sink)?;
    loop {
        if let Some(summary) = run.advance(agent, env, rules, sink)? {
            return Ok(summary);
        }
        // Rule 7: the next percept is sensed from the stimulus at the new pose.
        agent.perceive(env.observation());
    }
}

/// One episode a step at a time: [`run_episode`] cut at rule 7, so that a battery can sense
/// the new stimuli of many episodes in one sensor call (`battery::run_battery_batched`).
/// After [`EpisodeRun::advance`] returns `None`, the agent must perceive the world's new
/// stimulus (alone, or with others in a batch) before the next `advance`; after it returns
/// the summary, the run is over.
pub(crate) struct EpisodeRun<I> {
    episode: u64,
    /// The world's info after the last step (or the reset), whose ground truth the arbiter
    /// may read.
    info: I,
    with_percepts: bool,
    total_reward: f64,
    steps: u64,
}

impl<I: EnvInfo> EpisodeRun<I> {
    /// Rule 0 and the first percept: the trace's header, the world's reset, then the
    /// agent's with the world's reference stimulus.
    pub(crate) fn start<E, S, X, A, T>(
        agent: &mut Agent<S, X, A>,
        env: &mut E,
        episode: u64,
        seed: SeedTree,
        rules: &EpisodeRules,
        label: &str,
        sink: &mut T,
    ) -> Result<Self, EpisodeError>
    where
        S: Sensor,
        X: CueExtractor<S::Percept>,
        A: Arbiter<S::Percept, X::Frame>,
        E: Environment<Action = MotorCommand, Observation = S::Stimulus, Info = I>,
        T: TraceSink<S::Percept, X::Frame, I>,
    {
        let (world_seed, agent_seed) = episode_seeds(seed);
        let names = loop_names(agent.loop_names());
        rules.check(&names)?;
        sink.begin_episode(&EpisodeHeader {
            episode,
            seed: seed.value(),
            loops: names,
            arbiter: agent.arbiter().name().into_owned(),
            label: label.to_owned(),
        })?;
        // Rule 0: reset the world, then the agent with the world's reference stimulus.
        let (_, info) = env.reset(world_seed)?;
        sink.reset(episode, &info)?;
        agent.reset(agent_seed, env.reference_observation());
        agent.perceive(env.observation());
        Ok(Self {
            episode,
            info,
            with_percepts: sink.wants_percepts(),
            total_reward: 0.0,
            steps: 0,
        })
    }

    /// Rules 3–8 of one step: the agent decides, the world steps, the sink records. The
    /// summary when the episode ended with this step.
    pub(crate) fn advance<E, S, X, A, T>(
        &mut self,
        agent: &mut Agent<S, X, A>,
        env: &mut E,
        rules: &EpisodeRules,
        sink: &mut T,
    ) -> Result<Option<EpisodeSummary<I>>, EpisodeError>
    where
        S: Sensor,
        X: CueExtractor<S::Percept>,
        A: Arbiter<S::Percept, X::Frame>,
        E: Environment<Action = MotorCommand, Observation = S::Stimulus, Info = I>,
        T: TraceSink<S::Percept, X::Frame, I>,
    {
        let command = agent.decide(self.info.ground_truth());
        let transition = env.step(&command)?;
        let (reward, terminated, truncated) = (transition.reward, transition.terminated, transition.truncated);
        self.total_reward += reward;
        self.steps += 1;
        let steps = self.steps;
        // Rule 8b: a loop ending the task names terminates the episode (unless the world
        // already ended it).
        let loop_ending = (!terminated && !truncated)
            .then(|| rules.loop_ending(agent.loop_names(), agent.lifecycle_events()).copied())
            .flatten();
        let terminated = terminated || loop_ending.is_some();
        let truncated = truncated || (!terminated && steps >= rules.max_steps);
        sink.record(&StepRecord {
            episode: self.episode,
            step: steps - 1,
            percept: self.with_percepts.then(|| agent.percept()),
            cues: agent.cues(),
            proposals: agent.proposals(),
            decision: agent.decision(),
            command,
            lifecycle: agent.lifecycle_events(),
            reward,
            terminated,
            truncated,
            info: &transition.info,
        })?;
        if terminated || truncated {
            let lifecycle = agent.finish().to_vec();
            let end = EpisodeEnd {
                episode: self.episode,
                steps,
                total_reward: self.total_reward,
                terminated,
                truncated,
                lifecycle,
                loop_ending,
            };
            sink.end_episode(&end)?;
            return Ok(Some(EpisodeSummary {
                end,
                last_info: transition.info,
            }));
        }
        self.info = transition.info;
        Ok(None)
    }
}
