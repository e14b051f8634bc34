//! The episode runner: one agent, one world, one seed, one trace. The order of operations
//! is `specs/semantics.md`; each rule there names the test that holds this code to it.

use crate::agent::Agent;
use crate::arbiter::Arbiter;
use crate::cue::CueExtractor;
use crate::env::{EnvError, EnvInfo, Environment};
use crate::motor::MotorCommand;
use crate::seed::SeedTree;
use crate::sensor::Sensor;
use crate::trace::{loop_names, EpisodeEnd, EpisodeHeader, StepRecord, TraceError, TraceSink};
use thiserror::Error;

#[derive(Debug, Error)]
pub enum EpisodeError {
    #[error(transparent)]
    Env(#[from] EnvError),
    #[error(transparent)]
    Trace(#[from] TraceError),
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

/// Run one episode to its end (terminated or truncated by the world).
///
/// `max_steps` is a safety cap for worlds without their own limit; when it is hit the
/// episode is reported as truncated.
pub fn run_episode<E, S, X, A, T>(
    agent: &mut Agent<S, X, A>,
    env: &mut E,
    episode: u64,
    seed: SeedTree,
    max_steps: u64,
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
    let (world_seed, agent_seed) = episode_seeds(seed);
    sink.begin_episode(&EpisodeHeader {
        episode,
        seed: seed.value(),
        loops: loop_names(agent.loop_names()),
        arbiter: agent.arbiter().name().into_owned(),
        label: label.to_owned(),
    })?;
    // Rule 0: reset the world, then the agent with the world's reference stimulus.
    let (_, mut info) = env.reset(world_seed)?;
    sink.reset(episode, &info)?;
    agent.reset(agent_seed, env.reference_observation());
    agent.perceive(env.observation());

    let with_percepts = sink.wants_percepts();
    let mut total_reward = 0.0;
    let mut steps = 0;
    loop {
        let command = agent.decide(info.ground_truth());
        let transition = env.step(&command)?;
        let (reward, terminated, truncated) = (transition.reward, transition.terminated, transition.truncated);
        info = transition.info;
        total_reward += reward;
        steps += 1;
        let truncated = truncated || (!terminated && steps >= max_steps);
        sink.record(&StepRecord {
            episode,
            step: steps - 1,
            percept: with_percepts.then(|| agent.percept()),
            cues: agent.cues(),
            proposals: agent.proposals(),
            decision: agent.decision(),
            command,
            lifecycle: agent.lifecycle_events(),
            reward,
            terminated,
            truncated,
            info: &info,
        })?;
        if terminated || truncated {
            let lifecycle = agent.finish().to_vec();
            let end = EpisodeEnd {
                episode,
                steps,
                total_reward,
                terminated,
                truncated,
                lifecycle,
            };
            sink.end_episode(&end)?;
            return Ok(EpisodeSummary { end, last_info: info });
        }
        // Rule 7: the next percept is sensed from the stimulus at the new pose.
        agent.perceive(env.observation());
    }
}
