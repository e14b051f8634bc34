//! What a tool asks of a task, as plain data: the arbiter by name, a battery, a replay, a
//! training run, a timing. A task resolves the names against its own registries.

use crate::run_label::RunLabel;
use brooks::battery::{BatteryConfig, TraceMode};
use std::path::PathBuf;

/// An arbiter chosen by its registered name, with the policy file a learned one flies
/// (`builtin:NAME` or a path). No name: the experiment's `agent.arbiter`, else the task's
/// default; a policy with no name selects the task's learned arbiter.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ArbiterRequest {
    pub name: Option<String>,
    pub policy: Option<String>,
}

/// Where echoes come from: `procedural` (embedded), `measured:DIR` or `layout:DIR`, and the
/// seed of the procedural bank.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BankRequest {
    pub bank: String,
    pub seed: u64,
}

impl Default for BankRequest {
    fn default() -> Self {
        Self {
            bank: "procedural".into(),
            seed: 1,
        }
    }
}

/// A battery: `episodes` episodes from `seed` (episode k flies with the seed tree's child
/// `episode`/k), with the arbiter of `arbiter`.
#[derive(Clone, Debug)]
pub struct BatteryRequest {
    pub arbiter: ArbiterRequest,
    /// Arbiters asked on every step what they would have chosen (the episodes stay the
    /// driver's); the report gives how often each chose otherwise.
    pub shadows: Vec<ArbiterRequest>,
    pub episodes: u64,
    pub seed: u64,
    pub bank: BankRequest,
    pub trace: TraceMode,
    /// Record each step's percept in the traces.
    pub trace_percepts: bool,
    /// The run label the traces' headers carry; the task fills in its own name, the arbiter
    /// and the policy it resolved. `None`: the headers carry the experiment's name.
    pub label: Option<RunLabel>,
}

impl BatteryRequest {
    /// `episodes` episodes from `seed` with the arbiter of `arbiter`, on the procedural bank,
    /// untraced.
    pub fn new(arbiter: ArbiterRequest, episodes: u64, seed: u64) -> Self {
        Self {
            arbiter,
            shadows: Vec::new(),
            episodes,
            seed,
            bank: BankRequest::default(),
            trace: TraceMode::None,
            trace_percepts: false,
            label: None,
        }
    }
}

/// One episode flown again: its index and seed and the label of its header, as recorded.
#[derive(Clone, Debug)]
pub struct ReplayRequest {
    pub arbiter: ArbiterRequest,
    pub bank: BankRequest,
    pub episode: u64,
    pub seed: u64,
    /// The header's label, written again verbatim.
    pub label: String,
    pub percepts: bool,
}

/// The trace lines of a replayed episode, and the content hash of the policy it flew.
#[derive(Clone, Debug)]
pub struct Replayed {
    pub lines: Vec<u8>,
    pub policy_hash: Option<String>,
}

/// A training run of a schedule (a training spec whose phases are the task's experiments).
#[derive(Clone, Debug)]
pub struct TrainRequest {
    pub schedule: PathBuf,
    pub seed: u64,
    /// Output folder: `checkpoint/`, `metrics.jsonl`, `policy.safetensors`.
    pub out: PathBuf,
    /// Total iterations over all sessions (default: the schedule's budget).
    pub iterations: Option<u64>,
    /// Continue the run whose output folder this is.
    pub resume: Option<PathBuf>,
    pub bank: BankRequest,
}

/// What a training run did.
#[derive(Clone, Debug)]
pub struct Trained {
    pub iterations: u64,
    pub episodes: u64,
    pub seconds: f64,
    pub stopped_at: Option<u64>,
    pub policy: PathBuf,
}

/// A timing of the task's training environment, stepped with random loop choices.
#[derive(Clone, Debug)]
pub struct BenchRequest {
    pub steps: u64,
    pub warmup: u64,
    pub seed: u64,
    pub bank: BankRequest,
}

/// What a timing measured.
#[derive(Clone, Copy, Debug)]
pub struct BenchFigures {
    pub seconds: f64,
    pub us_per_step: f64,
    /// Bytes of echoes the bank holds after the run.
    pub cached_bytes: usize,
}

impl BatteryRequest {
    /// What the request asks of the traces, into `config`: the trace mode, and percepts only
    /// when anything is traced.
    pub fn trace_into(&self, config: &mut BatteryConfig) {
        config.trace = self.trace;
        config.trace_percepts = self.trace_percepts && self.trace != TraceMode::None;
    }

    /// Refuse a battery that cannot give a rate: one of no episodes.
    pub fn check(&self) -> Result<(), crate::TaskError> {
        if self.episodes == 0 {
            return Err(crate::TaskError::Invalid(
                "a battery needs at least one episode (episodes = 0)".into(),
            ));
        }
        Ok(())
    }
}
