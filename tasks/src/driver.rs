//! What every task's implementation of [`crate::Task`] shares: an episode flown again into
//! trace lines, and the timing of a training environment.

use crate::request::{BenchFigures, BenchRequest, ReplayRequest};
use brooks::trace::JsonlTrace;
use brooks::{
    run_episode, Agent, Arbiter, CueExtractor, EnvError, EnvInfo, Environment, EpisodeError, EpisodeRules,
    MotorCommand, SeedTree, Sensor,
};
use rand::Rng as _;
use serde::Serialize;
use std::time::Instant;

/// Fly the episode of `request` with `agent` in `world` under `rules`, and give its trace
/// lines (percepts included when the request says so): what `brooks replay` compares with
/// the recorded ones.
pub fn replay_episode<E, S, X, A>(
    agent: &mut Agent<S, X, A>,
    world: &mut E,
    rules: &EpisodeRules,
    request: &ReplayRequest,
) -> Result<Vec<u8>, EpisodeError>
where
    S: Sensor,
    S::Percept: Serialize,
    X: CueExtractor<S::Percept>,
    X::Frame: Serialize,
    A: Arbiter<S::Percept, X::Frame>,
    E: Environment<Action = MotorCommand, Observation = S::Stimulus>,
    E::Info: EnvInfo + Serialize,
{
    let mut trace = JsonlTrace::new(Vec::new()).with_percepts(request.percepts);
    run_episode(
        agent,
        world,
        request.episode,
        SeedTree::new(request.seed),
        rules,
        &request.label,
        &mut trace,
    )?;
    Ok(trace.into_inner())
}

/// Step `env` (a training environment: actions are loop indices below `loops`) with random
/// loop choices, resetting at each episode's end: `request.warmup` steps untimed, then
/// `request.steps` timed. The choices come from the seed tree's child `bench-actions`.
pub fn time_env<E>(env: &mut E, loops: usize, request: &BenchRequest) -> Result<(f64, f64), EnvError>
where
    E: Environment<Action = usize>,
{
    let mut rng = SeedTree::new(request.seed).child("bench-actions").rng();
    let mut episode = 0u64;
    env.reset(episode)?;
    let mut step = |env: &mut E| -> Result<(), EnvError> {
        let action = rng.gen_range(0..loops.max(1));
        let t = env.step(&action)?;
        if t.terminated || t.truncated {
            episode += 1;
            env.reset(episode)?;
        }
        Ok(())
    };
    for _ in 0..request.warmup {
        step(env)?;
    }
    let started = Instant::now();
    for _ in 0..request.steps {
        step(env)?;
    }
    let seconds = started.elapsed().as_secs_f64();
    Ok((seconds, 1e6 * seconds / request.steps.max(1) as f64))
}

/// [`BenchFigures`] of a timing and the bank's cache.
pub fn bench_figures((seconds, us_per_step): (f64, f64), cached_bytes: usize) -> BenchFigures {
    BenchFigures {
        seconds,
        us_per_step,
        cached_bytes,
    }
}
