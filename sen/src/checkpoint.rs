//! Checkpoints of a training run: everything the loop needs to continue bit-identically.
//!
//! A checkpoint is a folder with `state.json` (iteration counters, the trainer's random
//! stream, both networks, Adam's moments, the current episode) and `replay.bin` (the replay
//! buffer, sparse-encoded). Each file is written atomically: to a temporary name, fsync,
//! rename, fsync of the folder. The environment's mid-episode state is not serialised; the
//! checkpoint keeps the episode's seed index and the actions taken since its reset, and
//! resuming re-steps a fresh environment through them. The environment contract (equal seeds
//! and actions give bit-identical steps, `testkit::check_env`) makes that exact.

use crate::network::{Architecture, OptimizerState, Weights};
use crate::replay::Replay;
use brooks::Rng;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Why a checkpoint could not be written, read or resumed. A checkpoint folder is outside
/// input (a user may point `--resume` at anything), so every inconsistency is an error here,
/// before any of it reaches the networks or the replay buffer.
#[derive(Debug, Error)]
pub enum CheckpointError {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: {source}", path.display())]
    State {
        path: PathBuf,
        #[source]
        source: serde_json::Error,
    },
    #[error("{}: not a replay buffer written by Brooks (truncated or altered)", path.display())]
    Replay { path: PathBuf },
    #[error("{}: {reason}", path.display())]
    Inconsistent { path: PathBuf, reason: String },
}

/// Write `bytes` to `path` atomically.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), CheckpointError> {
    let tmp = path.with_extension("tmp");
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| CheckpointError::Io { path, source }
    };
    let mut f = std::fs::File::create(&tmp).map_err(io(&tmp))?;
    f.write_all(bytes).map_err(io(&tmp))?;
    f.sync_all().map_err(io(&tmp))?;
    drop(f);
    std::fs::rename(&tmp, path).map_err(io(path))?;
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        // Make the rename durable; some filesystems refuse to sync a folder, which is harmless.
        if let Ok(d) = std::fs::File::open(dir) {
            let _ = d.sync_all();
        }
    }
    Ok(())
}

/// The episode under way when the checkpoint was taken.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeProgress {
    /// Index of the episode (its seed is the run's `train`/index child).
    pub episode: u64,
    /// The curriculum phase at the reset (the start pose and task come from it). Absent in
    /// older checkpoints, where the phase of the first step stands in.
    #[serde(default)]
    pub reset_phase: Option<u8>,
    /// Every step since the reset: (action, curriculum phase at that step).
    pub steps: Vec<(u8, u8)>,
}

/// The trainer's state (everything but the replay buffer).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainerState {
    /// The training spec's text, so that a resume with another spec is refused.
    pub spec: String,
    pub seed: u64,
    pub iteration: u64,
    pub gradient_steps: u64,
    /// Episodes started so far (the next one's index).
    pub episodes: u64,
    pub evaluations: u64,
    pub rng: Rng,
    pub online: Weights,
    pub target: Weights,
    pub optimizer: OptimizerState,
    /// `None` when the next iteration starts with a reset. Of the first environment a run
    /// collects from (the only one of a faithful run).
    pub current: Option<EpisodeProgress>,
    /// The same for the run's other environments (`dqn.envs` above 1), in order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub other_envs: Vec<Option<EpisodeProgress>>,
    /// Iteration at which the early stop fired, if it did.
    pub stopped_at: Option<u64>,
    /// Loss summed since the last evaluation, and the number of gradient steps in it.
    pub loss_sum: f64,
    pub loss_count: u64,
    /// Wall time spent by earlier sessions, s.
    pub seconds: f64,
}

/// The file of environment `env`'s replay ring: `replay.bin` for the first (the whole buffer
/// of a faithful run), `replay-1.bin`, `replay-2.bin`, … for the others.
pub fn replay_file(env: usize) -> String {
    match env {
        0 => "replay.bin".to_owned(),
        _ => format!("replay-{env}.bin"),
    }
}

/// Write a checkpoint into `dir` (created if needed): `state` and one ring per environment.
pub fn save(dir: &Path, state: &TrainerState, replays: &[Replay]) -> Result<(), CheckpointError> {
    std::fs::create_dir_all(dir).map_err(|source| CheckpointError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    for (env, replay) in replays.iter().enumerate() {
        write_atomically(&dir.join(replay_file(env)), &replay.encode())?;
    }
    let path = dir.join("state.json");
    let json = serde_json::to_vec(state).map_err(|source| CheckpointError::State {
        path: path.clone(),
        source,
    })?;
    write_atomically(&path, &json)
}

/// Read a checkpoint from `dir`: the state and the rings of as many environments as it
/// records (its files must decode; [`check`] says whether it fits a run).
pub fn load(dir: &Path) -> Result<(TrainerState, Vec<Replay>), CheckpointError> {
    let read = |path: PathBuf| std::fs::read(&path).map_err(|source| CheckpointError::Io { path, source });
    let state_path = dir.join("state.json");
    let bytes = read(state_path.clone())?;
    let state: TrainerState = serde_json::from_slice(&bytes).map_err(|source| CheckpointError::State {
        path: state_path,
        source,
    })?;
    let replays = (0..=state.other_envs.len())
        .map(|env| {
            let path = dir.join(replay_file(env));
            Replay::decode(&read(path.clone())?).ok_or(CheckpointError::Replay { path })
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok((state, replays))
}

/// What a run expects of a checkpoint it resumes.
#[derive(Clone, Copy, Debug)]
pub struct Expected<'a> {
    pub architecture: &'a Architecture,
    pub replay_capacity: usize,
    /// Phases of the curriculum.
    pub phases: usize,
    /// Environments the run collects from (`dqn.envs`); `replay_capacity` is each one's.
    pub envs: usize,
}

/// Refuse a checkpoint that decodes but does not fit the run: networks of another shape,
/// Adam moments of another length, a replay buffer of another width or capacity, an episode
/// under way with an action or a phase the run does not have, another number of environments.
pub fn check(
    dir: &Path,
    state: &TrainerState,
    replays: &[Replay],
    expected: Expected<'_>,
) -> Result<(), CheckpointError> {
    let fail = |file: &str, reason: String| {
        Err(CheckpointError::Inconsistent {
            path: dir.join(file),
            reason,
        })
    };
    let architecture = expected.architecture;
    for (name, w) in [("online", &state.online), ("target", &state.target)] {
        if &w.architecture != architecture || !w.is_consistent() {
            let sizes = architecture.sizes();
            return fail(
                "state.json",
                format!("the {name} network's layers are not the spec's {sizes:?}"),
            );
        }
    }
    let (parameters, m, v) = (
        architecture.parameter_count(),
        state.optimizer.m.len(),
        state.optimizer.v.len(),
    );
    if m != parameters || v != parameters {
        return fail(
            "state.json",
            format!("Adam's moments have {m} and {v} values for {parameters} parameters"),
        );
    }
    if replays.len() != expected.envs {
        return fail(
            "state.json",
            format!(
                "written by a run of {} environments, the spec asks {}",
                replays.len(),
                expected.envs
            ),
        );
    }
    for (env, replay) in replays.iter().enumerate() {
        let (capacity, width) = (replay.capacity(), replay.width());
        if width != architecture.inputs || capacity != expected.replay_capacity {
            let (wanted_capacity, wanted_width) = (expected.replay_capacity, architecture.inputs);
            return fail(
                &replay_file(env),
                format!("a buffer of {capacity} transitions of {width} values, the spec asks {wanted_capacity} of {wanted_width}"),
            );
        }
    }
    let under_way = std::iter::once(&state.current).chain(&state.other_envs).flatten();
    for progress in under_way {
        let (actions, phases) = (architecture.actions, expected.phases);
        let bad_phase = |p: u8| usize::from(p) >= phases;
        if progress.reset_phase.is_some_and(bad_phase)
            || progress
                .steps
                .iter()
                .any(|&(a, p)| usize::from(a) >= actions || bad_phase(p))
        {
            return fail(
                "state.json",
                format!("the episode under way has an action ≥ {actions} or a phase ≥ {phases}"),
            );
        }
    }
    Ok(())
}
