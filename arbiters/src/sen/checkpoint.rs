//! Checkpoints of a training run: everything the loop needs to continue bit-identically.
//!
//! A checkpoint is a folder with `state.json` (iteration counters, the trainer's random
//! stream, both networks, Adam's moments, the current episode) and `replay.bin` (the replay
//! buffer, sparse-encoded). Each file is written atomically: to a temporary name, fsync,
//! rename, fsync of the folder. The environment's mid-episode state is not serialised; the
//! checkpoint keeps the episode's seed index and the actions taken since its reset, and
//! resuming re-steps a fresh environment through them. The environment contract (equal seeds
//! and actions give bit-identical steps, `testkit::check_env`) makes that exact.

use super::network::{OptimizerState, Weights};
use super::replay::Replay;
use brooks::Rng;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::Path;

/// Write `bytes` to `path` atomically.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), String> {
    let tmp = path.with_extension("tmp");
    let fail = |what: &str, e: std::io::Error| format!("{what} {}: {e}", tmp.display());
    let mut f = std::fs::File::create(&tmp).map_err(|e| fail("cannot create", e))?;
    f.write_all(bytes).map_err(|e| fail("cannot write", e))?;
    f.sync_all().map_err(|e| fail("cannot sync", e))?;
    drop(f);
    std::fs::rename(&tmp, path).map_err(|e| format!("cannot rename {} to {}: {e}", tmp.display(), path.display()))?;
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
    /// `None` when the next iteration starts with a reset.
    pub current: Option<EpisodeProgress>,
    /// Iteration at which the early stop fired, if it did.
    pub stopped_at: Option<u64>,
    /// Loss summed since the last evaluation, and the number of gradient steps in it.
    pub loss_sum: f64,
    pub loss_count: u64,
    /// Wall time spent by earlier sessions, s.
    pub seconds: f64,
}

/// Write a checkpoint into `dir` (created if needed).
pub fn save(dir: &Path, state: &TrainerState, replay: &Replay) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    write_atomically(&dir.join("replay.bin"), &replay.encode())?;
    let json = serde_json::to_vec(state).map_err(|e| format!("cannot encode the trainer state: {e}"))?;
    write_atomically(&dir.join("state.json"), &json)
}

/// Read a checkpoint from `dir`.
pub fn load(dir: &Path) -> Result<(TrainerState, Replay), String> {
    let state_path = dir.join("state.json");
    let bytes = std::fs::read(&state_path).map_err(|e| format!("{}: {e}", state_path.display()))?;
    let state: TrainerState = serde_json::from_slice(&bytes).map_err(|e| format!("{}: {e}", state_path.display()))?;
    let replay_path = dir.join("replay.bin");
    let bytes = std::fs::read(&replay_path).map_err(|e| format!("{}: {e}", replay_path.display()))?;
    let replay = Replay::decode(&bytes)
        .ok_or_else(|| format!("{}: not a replay buffer written by Brooks", replay_path.display()))?;
    Ok((state, replay))
}
