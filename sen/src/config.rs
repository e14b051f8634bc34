//! The training schedule as data (`specs/experiments/foraging-train.toml`), validated on load.
//! Defaults are the faithful values of docs/reference-model.md §6; every improvement is a named
//! option, off by default.

use crate::network::{AdamConfig, Architecture, Loss};
use brooks::spec::{Validate, Validator};
use serde::{Deserialize, Serialize};

/// Which arithmetic runs the network.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BackendKind {
    /// Hand-written, both cores (the default: it meets the speed budget).
    #[default]
    Native,
    /// dfdx 0.13 (feature `dfdx`), the reference the native backend is tested against.
    Dfdx,
}

/// ε-greedy exploration: ε goes linearly from `start` to `end` over `decay_iterations`
/// (0 = constant `start`, the faithful 0.8).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Exploration {
    pub start: f64,
    pub end: f64,
    pub decay_iterations: u64,
}

impl Exploration {
    pub fn epsilon(&self, iteration: u64) -> f64 {
        if self.decay_iterations == 0 {
            return self.start;
        }
        let f = (iteration as f64 / self.decay_iterations as f64).min(1.0);
        self.start + f * (self.end - self.start)
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DqnConfig {
    pub replay_capacity: usize,
    /// Random-policy steps collected before the first iteration (1000).
    pub warmup_steps: u64,
    pub batch_size: usize,
    /// Discount γ (0.999).
    pub gamma: f64,
    pub adam: AdamConfig,
    #[serde(default)]
    pub loss: Loss,
    /// Target update every this many gradient steps (1: TF-Agents' default).
    pub target_period: u64,
    /// Soft-update factor τ (1: hard copy).
    pub target_tau: f64,
    pub exploration: Exploration,
    /// Double DQN targets (the online network picks a′, the target evaluates it).
    #[serde(default)]
    pub double_dqn: bool,
    /// A time-out ends the bootstrap like a terminal step (TF-Agents returns discount 0 on
    /// every LAST step): faithful true.
    #[serde(default = "yes")]
    pub timeouts_terminal: bool,
    /// After every episode end, one iteration is spent on the reset (TF-Agents' driver
    /// returns the FIRST step; the bat does not move, a gradient step still runs), so that
    /// iteration counts match the reference's 930k: faithful true.
    #[serde(default = "yes")]
    pub reset_iteration: bool,
    /// Environments collected from per iteration (1: faithful). With N, every iteration
    /// steps (or resets) each of N environments once, stepped together so that their echoes
    /// are sensed in one cochlea call, then takes one gradient step, as Stable-Baselines3's
    /// DQN with N environments and `train_freq = 1`. Iterations, phases, evaluations and
    /// ε stay counted in iterations, so a schedule for N environments gives its phases 1/N
    /// of the faithful iterations to see the same number of steps. Each environment keeps
    /// its own ring of `replay_capacity / N` (rounded up) transitions, and batches are
    /// drawn uniformly from all of them together.
    #[serde(default = "one")]
    pub envs: usize,
}

fn yes() -> bool {
    true
}

fn one() -> usize {
    1
}

impl DqnConfig {
    /// Transitions each environment's ring keeps: `replay_capacity` shared out over `envs`,
    /// rounded up (all of it with one environment).
    pub fn capacity_per_env(&self) -> usize {
        self.replay_capacity.max(1).div_ceil(self.envs.max(1))
    }
}

/// The most environments a run collects from (`dqn.envs`).
pub const MOST_ENVS: usize = 64;

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvaluationConfig {
    /// Iterations between evaluations (10,000).
    pub every: u64,
    /// Greedy episodes per evaluation (10).
    pub episodes: u64,
    /// Early stop when the average return exceeds this (15) …
    pub stop_above: f64,
    /// … and so does the average of this many more episodes (10).
    pub confirm_episodes: u64,
}

/// One phase of the curriculum: an experiment (the task and arena) for some iterations.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Phase {
    pub name: String,
    /// An experiment spec, relative to the training spec's folder.
    pub experiment: String,
    /// Iterations in this phase; the last phase may omit it (until the end).
    #[serde(default)]
    pub iterations: Option<u64>,
}

/// What a paper reports of the training run a spec reproduces, for the learning-curve figure
/// and the comparison of early stops.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainingFigures {
    /// Where in the paper (or its notebook) the figures are printed.
    #[serde(default)]
    pub source: String,
    /// The iteration at which the early stop fired.
    pub early_stop_iteration: u64,
    /// The average return that fired it.
    pub early_stop_return: f64,
    /// (iteration, greedy average return) anchors of the learning curve.
    #[serde(default)]
    pub learning_curve: Vec<(u64, f64)>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainingSpec {
    pub name: String,
    #[serde(default)]
    pub description: String,
    #[serde(default = "Architecture::faithful")]
    pub architecture: Architecture,
    #[serde(default)]
    pub backend: BackendKind,
    pub dqn: DqnConfig,
    pub evaluation: EvaluationConfig,
    /// The iteration budget (2,500,000).
    pub max_iterations: u64,
    /// Iterations between checkpoints.
    pub checkpoint_every: u64,
    #[serde(rename = "phase")]
    pub phases: Vec<Phase>,
    /// The reference run's figures, when the spec reproduces one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub paper: Option<TrainingFigures>,
}

impl TrainingSpec {
    /// The phase of an iteration.
    pub fn phase_of(&self, iteration: u64) -> usize {
        let mut end = 0u64;
        for (i, p) in self.phases.iter().enumerate() {
            match p.iterations {
                Some(n) => {
                    end = end.saturating_add(n);
                    if iteration < end {
                        return i;
                    }
                }
                None => return i,
            }
        }
        self.phases.len().saturating_sub(1)
    }
}

impl Validate for TrainingSpec {
    fn validate(&self, v: &mut Validator) {
        v.require("name", !self.name.trim().is_empty(), || "must not be empty".into());
        v.nested("architecture", |v| {
            let a = &self.architecture;
            v.require("inputs", a.inputs > 0, || "must be at least 1".into());
            v.require("actions", a.actions >= 2, || "must be at least 2".into());
            v.require("hidden", a.hidden.iter().all(|h| *h > 0), || {
                "every width must be at least 1".into()
            });
        });
        v.nested("dqn", |v| {
            let d = &self.dqn;
            v.require("replay_capacity", d.replay_capacity >= d.batch_size.max(1), || {
                "must hold at least one batch".into()
            });
            v.require("batch_size", d.batch_size > 0, || "must be at least 1".into());
            v.require("envs", (1..=MOST_ENVS).contains(&d.envs), || {
                format!("must be from 1 to {MOST_ENVS}")
            });
            v.within("gamma", d.gamma, 0.0, 1.0);
            v.nested("adam", |v| {
                v.within("learning_rate", d.adam.learning_rate, 1e-12, 1.0);
                v.within("beta1", d.adam.beta1, 0.0, 0.999_999);
                v.within("beta2", d.adam.beta2, 0.0, 0.999_999_999);
                v.within("epsilon", d.adam.epsilon, 1e-15, 1.0);
            });
            v.require("target_period", d.target_period > 0, || "must be at least 1".into());
            v.within("target_tau", d.target_tau, 1e-9, 1.0);
            v.nested("exploration", |v| {
                v.within("start", d.exploration.start, 0.0, 1.0);
                v.within("end", d.exploration.end, 0.0, 1.0);
            });
        });
        v.nested("evaluation", |v| {
            v.require("every", self.evaluation.every > 0, || "must be at least 1".into());
            v.require("episodes", self.evaluation.episodes > 0, || "must be at least 1".into());
            v.within("stop_above", self.evaluation.stop_above, -1e9, 1e9);
        });
        v.require("max_iterations", self.max_iterations > 0, || {
            "must be at least 1".into()
        });
        v.require("checkpoint_every", self.checkpoint_every > 0, || {
            "must be at least 1".into()
        });
        v.require("phase", !self.phases.is_empty(), || {
            "needs at least one [[phase]]".into()
        });
        for (i, p) in self.phases.iter().enumerate() {
            let last = i + 1 == self.phases.len();
            v.require(
                &format!("phase[{i}].iterations"),
                last || p.iterations.is_some_and(|n| n > 0),
                || "every phase but the last needs iterations ≥ 1".into(),
            );
            v.require(
                &format!("phase[{i}].experiment"),
                !p.experiment.trim().is_empty(),
                || "must name an experiment spec".into(),
            );
        }
        if self.architecture.dueling && self.backend == BackendKind::Dfdx {
            v.require("backend", false, || {
                "the dfdx backend implements the faithful (non-dueling) network only".into()
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phases_follow_their_iteration_counts() {
        let phase = |name: &str, n: Option<u64>| Phase {
            name: name.into(),
            experiment: "x.toml".into(),
            iterations: n,
        };
        let spec = TrainingSpec {
            name: "t".into(),
            description: String::new(),
            architecture: Architecture::faithful(),
            backend: BackendKind::Native,
            dqn: DqnConfig {
                replay_capacity: 10,
                warmup_steps: 0,
                batch_size: 2,
                gamma: 0.9,
                adam: AdamConfig::default(),
                loss: Loss::Squared,
                target_period: 1,
                target_tau: 1.0,
                exploration: Exploration {
                    start: 0.8,
                    end: 0.8,
                    decay_iterations: 0,
                },
                double_dqn: false,
                timeouts_terminal: true,
                reset_iteration: true,
                envs: 1,
            },
            evaluation: EvaluationConfig {
                every: 10,
                episodes: 1,
                stop_above: 15.0,
                confirm_episodes: 1,
            },
            max_iterations: 100,
            checkpoint_every: 10,
            phases: vec![phase("a", Some(3)), phase("b", Some(2)), phase("c", None)],
            paper: None,
        };
        let got: Vec<usize> = (0..8).map(|i| spec.phase_of(i)).collect();
        assert_eq!(got, [0, 0, 0, 1, 1, 2, 2, 2]);
        let mut v = Validator::new();
        spec.validate(&mut v);
        assert!(v.finish().is_empty());
        let e = Exploration {
            start: 0.8,
            end: 0.0,
            decay_iterations: 100,
        };
        assert_eq!((e.epsilon(0), e.epsilon(50), e.epsilon(1000)), (0.8, 0.4, 0.0));
    }
}
