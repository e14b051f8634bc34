//! The paper's Results section as one run (docs/reference-model.md §5.8, §7): every battery
//! with one arbiter (the SEN by default), deterministically, shardable over machines, with
//! the paper's figures beside ours. What is computed lives here; the `brooks reproduce`
//! command writes it out and draws the figures.

use crate::assembly::{ArbiterChoice, Bat};
use crate::bank::BankSpec;
use crate::battery::ForagingReport;
use crate::experiments::{self, RunLabel, PAPER_BATTERIES};
use crate::BatError;
use brooks::battery::{EpisodeResult, TraceMode};
use brooks_worlds::echo_bank::EchoBank;
use brooks_worlds::experiment::PaperFigures;
use brooks_worlds::outcome::{ForagingEpisode, ForagingRates, Label, Rates};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;
use std::str::FromStr;
use std::sync::Arc;
use std::time::Instant;
use thiserror::Error;

/// `K/N`: shard K (0-based) of N.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub index: u64,
    pub count: u64,
}

impl Shard {
    /// The whole run.
    pub const WHOLE: Self = Self { index: 0, count: 1 };
}

#[derive(Clone, Debug, Error, PartialEq, Eq)]
#[error("shard '{given}': {reason}")]
pub struct ShardError {
    given: String,
    reason: &'static str,
}

impl FromStr for Shard {
    type Err = ShardError;
    fn from_str(s: &str) -> Result<Self, ShardError> {
        let error = |reason| ShardError {
            given: s.to_string(),
            reason,
        };
        let (k, n) = s.split_once('/').ok_or_else(|| error("expected K/N, e.g. 0/4"))?;
        let index: u64 = k.trim().parse().map_err(|_| error("K is not a number"))?;
        let count: u64 = n.trim().parse().map_err(|_| error("N is not a number"))?;
        if count == 0 || index >= count {
            return Err(error("need 0 ≤ K < N"));
        }
        Ok(Self { index, count })
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// Called before each battery with its name and episode count; returns the callback that
/// receives the battery's kept-episode count as it grows.
pub type Progress<'a> = dyn FnMut(&str, u64) -> Box<dyn Fn(u64) + Sync> + 'a;

/// What a reproduction runs.
#[derive(Clone, Debug)]
pub struct Reproduction {
    /// Seed of the whole reproduction; battery `b`, episode `k` runs with seed node
    /// `reproduce/b/episode/k`.
    pub seed: u64,
    /// Scale of every battery's episode count (0.1 for a quick run).
    pub episodes_scale: f64,
    pub bank: BankSpec,
    pub bank_seed: u64,
    /// Run only this part of every battery.
    pub shard: Shard,
    /// Only these batteries (all when empty).
    pub only: Vec<String>,
    pub trace: TraceMode,
}

/// A reproduction's (or a shard's) episodes, before any summary.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Partial {
    pub seed: u64,
    pub episodes_scale: f64,
    /// The policy flown (`builtin:sen-default`, a path), or `(arbiter NAME)`.
    pub policy: String,
    pub policy_hash: Option<String>,
    pub bank: String,
    pub shard: Shard,
    pub batteries: Vec<BatteryRun>,
}

/// One battery of a reproduction.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct BatteryRun {
    pub name: String,
    pub report: ForagingReport,
    /// JSON Lines of the traced episodes.
    pub traces: String,
    pub seconds: f64,
}

fn battery_seed(seed: u64, name: &str) -> u64 {
    brooks::SeedTree::new(seed).child("reproduce").child(name).value()
}

impl Reproduction {
    /// The batteries this run covers, in the paper's order.
    pub fn batteries(&self) -> impl Iterator<Item = &'static (&'static str, &'static str)> + '_ {
        PAPER_BATTERIES
            .iter()
            .filter(|(name, _)| self.only.is_empty() || self.only.iter().any(|o| o == name))
    }

    /// Episodes of a battery whose spec asks for `episodes`, at this run's scale.
    pub fn scaled(&self, episodes: u64) -> u64 {
        ((episodes as f64 * self.episodes_scale).round() as u64).max(1)
    }

    /// Run every battery. `progress(name, episodes)` is called before each battery and
    /// returns the callback that receives its kept-episode count as it grows.
    pub fn run(
        &self,
        bat: &Bat,
        bank: Arc<EchoBank>,
        choice: &ArbiterChoice,
        progress: &mut Progress<'_>,
    ) -> Result<Partial, BatError> {
        let policy = choice.policy();
        let mut batteries = Vec::new();
        for (name, text) in self.batteries() {
            let spec = experiments::parse(text, &format!("specs/experiments/{name}.toml"))?;
            let episodes = self.scaled(spec.run.episodes);
            let mut config = bat.battery_config(&spec, episodes, battery_seed(self.seed, name));
            config.shard = (self.shard.index, self.shard.count);
            config.trace = self.trace;
            // The echo figure (paper Fig. 5) reads the box maze's percepts.
            config.trace_percepts = *name == "box-maze";
            config.label = RunLabel {
                experiment: name.to_string(),
                task: Some(crate::task::TASK.to_string()),
                spec: text.to_string(),
                dir: None,
                arbiter: choice.name().to_string(),
                policy: policy.map(|p| p.source.to_string()),
                policy_hash: policy.map(|p| p.hash.clone()),
                bank: self.bank.to_string(),
                bank_seed: self.bank_seed,
            }
            .to_label();
            let on_progress = progress(name, episodes.div_ceil(self.shard.count));
            let started = Instant::now();
            let report = bat.battery_with_progress(&spec, bank.clone(), choice, &config, &*on_progress)?;
            let traces = String::from_utf8_lossy(&report.traces).into_owned();
            batteries.push(BatteryRun {
                name: name.to_string(),
                report,
                traces,
                seconds: started.elapsed().as_secs_f64(),
            });
        }
        Ok(Partial {
            seed: self.seed,
            episodes_scale: self.episodes_scale,
            policy: match policy {
                Some(p) => p.source.to_string(),
                None => format!("(arbiter {})", choice.name()),
            },
            policy_hash: policy.map(|p| p.hash.clone()),
            bank: self.bank.to_string(),
            shard: self.shard,
            batteries,
        })
    }
}

/// Combine the shards of one reproduction into what a single run gives.
pub fn merge(mut parts: Vec<Partial>) -> Result<Partial, BatError> {
    parts.sort_by_key(|p| p.shard.index);
    let first = parts
        .first()
        .cloned()
        .ok_or_else(|| BatError::Invalid("no partial-K-of-N.json found".into()))?;
    for p in &parts {
        if p.seed != first.seed
            || p.episodes_scale != first.episodes_scale
            || p.policy_hash != first.policy_hash
            || p.bank != first.bank
        {
            return Err(BatError::Invalid(format!(
                "shard {} was run with other settings (seed, scale, policy or bank) than shard {}",
                p.shard, first.shard
            )));
        }
    }
    let mut batteries = Vec::new();
    for b in &first.batteries {
        let runs: Vec<&BatteryRun> = parts
            .iter()
            .filter_map(|p| p.batteries.iter().find(|x| x.name == b.name))
            .collect();
        if runs.len() != parts.len() {
            return Err(BatError::Invalid(format!(
                "battery {} is missing from some shards",
                b.name
            )));
        }
        let report = ForagingReport::merge(runs.iter().map(|r| r.report.clone()).collect())?;
        batteries.push(BatteryRun {
            name: b.name.clone(),
            report,
            traces: runs.iter().map(|r| r.traces.as_str()).collect(),
            seconds: runs.iter().map(|r| r.seconds).fold(0.0, f64::max),
        });
    }
    Ok(Partial {
        shard: Shard::WHOLE,
        batteries,
        ..first
    })
}

/// The fraction of steps each loop drove over the first `first` and the last `last` steps of
/// successful episodes (the paper's approach-loop figures, §7), by loop name.
pub fn loop_shares(
    episodes: &[EpisodeResult<ForagingEpisode>],
    loops: &[String],
    first: usize,
    last: usize,
) -> (BTreeMap<String, f64>, BTreeMap<String, f64>) {
    let successes: Vec<&EpisodeResult<ForagingEpisode>> = episodes
        .iter()
        .filter(|e| e.outcome.outcome.label == Label::Success)
        .collect();
    let share = |window: &dyn Fn(&[u8]) -> Vec<u8>| -> BTreeMap<String, f64> {
        let mut counts = vec![0usize; loops.len()];
        let mut total = 0usize;
        for e in &successes {
            for s in window(&e.selections) {
                total += 1;
                if let Some(c) = counts.get_mut(s as usize) {
                    *c += 1;
                }
            }
        }
        loops
            .iter()
            .zip(counts)
            .map(|(name, c)| (name.clone(), c as f64 / total.max(1) as f64))
            .collect()
    };
    (
        share(&|s| s.iter().take(first).copied().collect()),
        share(&|s| s.iter().rev().take(last).copied().collect()),
    )
}

/// One battery's results: ours, strictly and as the paper counts, beside the paper's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BatteryResults {
    pub episodes: usize,
    pub attempts: u64,
    /// Strict counting (the test script's).
    pub rates: Rates,
    /// As the paper's notebook counts (relaxed successes are successes).
    pub as_reported: Rates,
    /// The paper's rates, where it gives them.
    pub paper: BTreeMap<String, f64>,
    /// As reported − paper, for the rates the paper gives.
    pub difference: BTreeMap<String, f64>,
    /// Loop shares of the first 100 and the last 20 steps of successful episodes.
    pub loop_share_first_100: BTreeMap<String, f64>,
    pub loop_share_last_20: BTreeMap<String, f64>,
    pub paper_loop_share_first_100: BTreeMap<String, f64>,
    pub paper_loop_share_last_20: BTreeMap<String, f64>,
    pub seconds: f64,
    pub episodes_per_s: f64,
}

impl BatteryRun {
    /// The paper's figures for this battery (from its embedded spec).
    pub fn paper(&self) -> PaperFigures {
        experiments::embedded(&self.name)
            .ok()
            .and_then(|s| s.paper)
            .unwrap_or_default()
    }

    /// This battery's results.
    pub fn results(&self) -> BatteryResults {
        let r = &self.report;
        let (rates, as_reported) = (r.rates(), r.reported_rates());
        let paper = self.paper();
        let difference = paper
            .rates
            .iter()
            .filter_map(|(k, p)| as_reported.get(k).map(|v| (k.clone(), v - p)))
            .collect();
        let (first, last) = loop_shares(&r.episodes, &r.loops, 100, 20);
        BatteryResults {
            episodes: r.episodes.len(),
            attempts: r.attempts,
            rates,
            as_reported,
            difference,
            loop_share_first_100: first,
            loop_share_last_20: last,
            paper: paper.rates,
            paper_loop_share_first_100: paper.loop_share_first_100,
            paper_loop_share_last_20: paper.loop_share_last_20,
            seconds: self.seconds,
            episodes_per_s: r.episodes.len() as f64 / self.seconds.max(1e-9),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_parse() {
        assert_eq!("1/4".parse::<Shard>(), Ok(Shard { index: 1, count: 4 }));
        for bad in ["4/4", "1", "a/2", "0/0"] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
    }

    #[test]
    fn loop_shares_count_successful_episodes_by_loop_name() {
        use brooks_worlds::outcome::{Ending, Outcome};
        let episode = |label, selections: Vec<u8>| EpisodeResult {
            index: 0,
            seed: 0,
            steps: selections.len() as u64,
            truncated: false,
            selections,
            scores: Vec::new(),
            scores_per_step: 0,
            outcome: ForagingEpisode {
                outcome: Outcome {
                    label,
                    relaxed_success: label == Label::Success,
                },
                ending: Ending::Other,
                timed_out: false,
                captures: 0,
                track: Vec::new(),
            },
        };
        let loops = vec!["avoid".to_string(), "approach".to_string(), "dock".to_string()];
        let episodes = [
            episode(Label::Success, vec![0, 0, 1, 2]),
            episode(Label::Miss, vec![2, 2, 2, 2]),
        ];
        let (first, last) = loop_shares(&episodes, &loops, 2, 1);
        assert_eq!(first["avoid"], 1.0);
        assert_eq!(first["dock"], 0.0);
        assert_eq!(last["dock"], 1.0);
        assert_eq!(last.len(), 3);
    }
}
