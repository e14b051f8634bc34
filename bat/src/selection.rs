//! The bat's experiments as environments for a learner outside the battery runner (Python's
//! Gymnasium, `python/`): the action is which loop drives, the observation the SEN's 100
//! features, and every episode ends with the label the battery runner would give it.
//!
//! An [`ExperimentEnv`] is the [`TrainingEnv`] of one experiment — or of the training
//! curriculum's phases — with the experiment's own episode rules (its step cap and loop
//! endings) and its protocol's labeller fed the same records as in a battery
//! ([`brooks::SelectionEnv::act_traced`]). So `reset(seed)` and a sequence of choices give
//! the episode `brooks run` flies for a trace header's seed with the same choices, value for
//! value (`bat/tests/selection_env.rs`).

use crate::assembly::{Bat, TrainingEnv};
use crate::labeller::ForagingLabeller;
use crate::training::Schedule;
use crate::BatError;
use brooks::battery::{Labeller, Verdict};
use brooks::spec::StartSpec;
use brooks::trace::{EpisodeEnd, EpisodeHeader, StepRecord, TraceError, TraceSink};
use brooks::{BinauralEnvelope, EnvError, EpisodeError, EpisodeRules, EpisodeSummary, Features};
use brooks_behaviors::EchoCues;
use brooks_worlds::cochlea::Cochlea;
use brooks_worlds::echo_bank::EchoBank;
use brooks_worlds::echo_vr::EchoInfo;
use brooks_worlds::experiment::{ExperimentSpec, Task};
use brooks_worlds::outcome::ForagingEpisode;
use std::sync::Arc;
use thiserror::Error;

/// Why a reset or a step was refused, in the terms of Gymnasium's errors.
#[derive(Debug, Error)]
pub enum SelectionError {
    #[error("step() called before reset()")]
    NotReset,
    #[error("step() called after the episode ended (terminated or truncated); call reset()")]
    EpisodeOver,
    #[error("action {action} is not a loop: the actions are 0..{loops} ({names})")]
    InvalidAction { action: usize, loops: usize, names: String },
    #[error("no phase `{0}`; the phases are {1}")]
    UnknownPhase(String, String),
    #[error("{0}")]
    World(String),
}

impl From<EpisodeError> for SelectionError {
    fn from(e: EpisodeError) -> Self {
        match e {
            EpisodeError::Env(EnvError::NotReset) => Self::NotReset,
            EpisodeError::Env(EnvError::EpisodeOver) => Self::EpisodeOver,
            other => Self::World(other.to_string()),
        }
    }
}

/// How an episode ended under its protocol: the label a battery keeps, or a discard (a
/// battery that redraws timeouts, or keeps successes only, flies another episode instead).
#[derive(Clone, Debug, PartialEq)]
pub enum EpisodeLabel {
    Kept(ForagingEpisode),
    Discarded,
}

impl EpisodeLabel {
    /// The label's name, as `brooks run` counts it (`discarded` for a discard).
    pub fn name(&self) -> &'static str {
        match self {
            Self::Kept(episode) => episode.outcome.label.name(),
            Self::Discarded => "discarded",
        }
    }
}

/// One step's result. The observation is read with [`ExperimentEnv::write_observation`].
#[derive(Clone, Debug)]
pub struct StepResult {
    pub reward: f64,
    pub terminated: bool,
    pub truncated: bool,
    pub info: EchoInfo,
    /// The loop that drove (the action).
    pub driver: usize,
    /// The episode's label, at its last step.
    pub label: Option<EpisodeLabel>,
}

/// One phase: its name, task, start and labeller.
struct Phase {
    name: String,
    task: Task,
    start: StartSpec,
    labeller: ForagingLabeller,
}

/// An experiment (or the curriculum's phases) stepped by loop choice, with its labels.
pub struct ExperimentEnv {
    env: TrainingEnv,
    phases: Vec<Phase>,
    phase: usize,
    /// The phase the running episode started in: its labeller saw the reset.
    episode_phase: usize,
    loop_names: Vec<String>,
    /// What ended the episode, handed over by the recorder.
    end: Option<EpisodeEnd>,
    episodes: u64,
}

impl ExperimentEnv {
    /// One experiment, with its own step cap and loop endings (as `brooks run` flies it).
    pub fn experiment(bat: &Bat, spec: &ExperimentSpec, bank: Arc<EchoBank>) -> Result<Self, BatError> {
        Self::new(bat, std::slice::from_ref(spec), spec.run.rules(), bank)
    }

    /// The SEN's training task: the schedule's phases in the training environment, with no
    /// cap beyond the world's own limits (as the trainer steps it). Starts in the first phase.
    pub fn curriculum(bat: &Bat, schedule: &Schedule, bank: Arc<EchoBank>) -> Result<Self, BatError> {
        let mut env = Self::new(bat, &schedule.phases, EpisodeRules::default(), bank)?;
        for (phase, spec) in env.phases.iter_mut().zip(&schedule.spec.phases) {
            phase.name.clone_from(&spec.name);
        }
        Ok(env)
    }

    fn new(
        bat: &Bat,
        specs: &[ExperimentSpec],
        mut rules: EpisodeRules,
        bank: Arc<EchoBank>,
    ) -> Result<Self, BatError> {
        let first = specs
            .first()
            .ok_or_else(|| BatError::Invalid("an environment needs at least one experiment".into()))?;
        let phases = specs
            .iter()
            .map(|spec| {
                Ok(Phase {
                    name: spec.name.clone(),
                    task: bat.world_of(spec)?.task,
                    start: spec.run.start,
                    labeller: bat.labeller(spec)?,
                })
            })
            .collect::<Result<Vec<_>, BatError>>()?;
        rules.end_on.clone_from(&first.run.end_on);
        let env = bat
            .training_env(first, bank)?
            .with_rules(rules)
            .map_err(|e| BatError::Invalid(format!("{}: key `run.end_on`: {e}", first.origin)))?;
        let loop_names = env.loop_names().iter().map(|n| n.to_string()).collect();
        Ok(Self {
            env,
            phases,
            phase: 0,
            episode_phase: 0,
            loop_names,
            end: None,
            episodes: 0,
        })
    }

    /// The loops, in action order.
    pub fn loop_names(&self) -> &[String] {
        &self.loop_names
    }

    /// The length of an observation (the SEN's features: 100 for the bat).
    pub fn observation_len(&self) -> usize {
        brooks::Environment::observation(&self.env).feature_len()
    }

    /// The current observation, as the SEN reads it, into `out` of
    /// [`ExperimentEnv::observation_len`] values.
    pub fn write_observation(&self, out: &mut [f32]) -> Result<(), SelectionError> {
        let percept = brooks::Environment::observation(&self.env);
        if out.len() != percept.feature_len() {
            return Err(SelectionError::World(format!(
                "an observation has {} values; the buffer holds {}",
                percept.feature_len(),
                out.len()
            )));
        }
        percept.write_features(out);
        Ok(())
    }

    /// The phases' names, in order (one, the experiment's, outside a curriculum).
    pub fn phase_names(&self) -> Vec<&str> {
        self.phases.iter().map(|p| p.name.as_str()).collect()
    }

    /// The current phase.
    pub fn phase(&self) -> &str {
        &self.phases[self.phase].name
    }

    /// Move to the phase named `name`, at once, as the trainer moves through its curriculum
    /// ([`brooks_worlds::echo_vr::EchoVr::set_task`]: the task's rules now, its start at the
    /// next reset). An episode keeps the labels of the phase it started in.
    pub fn set_phase(&mut self, name: &str) -> Result<(), SelectionError> {
        let Some(index) = self.phases.iter().position(|p| p.name == name) else {
            return Err(SelectionError::UnknownPhase(
                name.to_owned(),
                self.phase_names().join(", "),
            ));
        };
        self.set_phase_index(index)
    }

    /// Move to phase `index` of the curriculum, as the trainer does.
    pub fn set_phase_index(&mut self, index: usize) -> Result<(), SelectionError> {
        let Some(phase) = self.phases.get(index) else {
            return Err(SelectionError::UnknownPhase(
                index.to_string(),
                self.phase_names().join(", "),
            ));
        };
        self.env.world_mut().set_task(&phase.task, &phase.start);
        self.phase = index;
        Ok(())
    }

    /// Start an episode from `seed` (the seed a trace header names). Returns the reset info.
    pub fn reset(&mut self, seed: u64) -> Result<EchoInfo, SelectionError> {
        let episode = self.episodes;
        self.episodes += 1;
        self.end = None;
        self.episode_phase = self.phase;
        let mut recorder = Recorder {
            labeller: &mut self.phases[self.phase].labeller,
            end: &mut self.end,
        };
        let (_, info) = self.env.reset_traced(seed, episode, "", &mut recorder)?;
        Ok(info)
    }

    /// Let loop `action` drive for one step.
    pub fn step(&mut self, action: usize) -> Result<StepResult, SelectionError> {
        let result = self.act(action)?;
        self.env.perceive();
        Ok(result)
    }

    /// [`ExperimentEnv::step`] up to its perception: the next observation is sensed by
    /// [`ExperimentEnv::perceive_all`], for many environments in one call of the cochlea
    /// (the same bits as [`ExperimentEnv::step`]). The next step is refused until then.
    pub fn act(&mut self, action: usize) -> Result<StepResult, SelectionError> {
        let loops = self.loop_names.len();
        if action >= loops {
            return Err(SelectionError::InvalidAction {
                action,
                loops,
                names: self.loop_names.join(", "),
            });
        }
        let phase = &mut self.phases[self.episode_phase];
        let mut recorder = Recorder {
            labeller: &mut phase.labeller,
            end: &mut self.end,
        };
        let t = self.env.act_traced(action, &mut recorder)?;
        let (reward, terminated, truncated, info) = (t.reward, t.terminated, t.truncated, t.info);
        let label = match self.end.take() {
            Some(end) => {
                let summary = EpisodeSummary {
                    end,
                    last_info: info.clone(),
                };
                Some(
                    match <ForagingLabeller as Labeller<BinauralEnvelope, EchoCues, EchoInfo>>::outcome(
                        &mut phase.labeller,
                        &summary,
                    ) {
                        Verdict::Keep(episode) => EpisodeLabel::Kept(episode),
                        Verdict::Discard => EpisodeLabel::Discarded,
                    },
                )
            }
            None => None,
        };
        Ok(StepResult {
            reward,
            terminated,
            truncated,
            info,
            driver: action,
            label,
        })
    }
}

impl ExperimentEnv {
    /// Sense the new stimuli of every environment that has acted ([`ExperimentEnv::act`]), up
    /// to four recordings per call of `cochlea`, side by side in its SIMD lanes
    /// ([`brooks::perceive_all`]).
    pub fn perceive_all<'a>(cochlea: &mut Cochlea, envs: impl IntoIterator<Item = &'a mut ExperimentEnv>) {
        brooks::perceive_all(cochlea, envs.into_iter().map(|e| &mut e.env));
    }
}

/// The sink of an environment's steps: the phase's labeller, and the episode's end.
struct Recorder<'a> {
    labeller: &'a mut ForagingLabeller,
    end: &'a mut Option<EpisodeEnd>,
}

impl TraceSink<BinauralEnvelope, EchoCues, EchoInfo> for Recorder<'_> {
    fn begin_episode(&mut self, header: &EpisodeHeader) -> Result<(), TraceError> {
        TraceSink::<BinauralEnvelope, EchoCues, EchoInfo>::begin_episode(self.labeller, header)
    }
    fn reset(&mut self, episode: u64, info: &EchoInfo) -> Result<(), TraceError> {
        TraceSink::<BinauralEnvelope, EchoCues, EchoInfo>::reset(self.labeller, episode, info)
    }
    fn record(&mut self, record: &StepRecord<'_, BinauralEnvelope, EchoCues, EchoInfo>) -> Result<(), TraceError> {
        self.labeller.record(record)
    }
    fn end_episode(&mut self, end: &EpisodeEnd) -> Result<(), TraceError> {
        TraceSink::<BinauralEnvelope, EchoCues, EchoInfo>::end_episode(self.labeller, end)?;
        *self.end = Some(end.clone());
        Ok(())
    }
}
