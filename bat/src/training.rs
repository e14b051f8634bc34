//! The SEN's training for the bat (docs/reference-model.md §6): the schedule and the
//! experiments of its phases, the training environment moved through the curriculum (alone,
//! or `dqn.envs` of them stepped together), and the backend a schedule asks for.

use crate::assembly::{Bat, TrainingEnv};
use crate::experiments;
use crate::BatError;
use brooks::spec::StartSpec;
use brooks::{BatchSelectionEnv, BinauralEnvelope, EnvError, Environment, Transition};
use brooks_sen::config::{BackendKind, TrainingSpec};
use brooks_sen::native::NativeBackend;
use brooks_sen::network::{Backend, Weights};
use brooks_sen::train::{Curriculum, Outcome, VecCurriculum};
use brooks_worlds::cochlea::Cochlea;
use brooks_worlds::echo_bank::EchoBank;
use brooks_worlds::echo_vr::EchoInfo;
use brooks_worlds::echo_vr::EchoVr;
use brooks_worlds::experiment::{ExperimentSpec, Task};
use std::path::Path;
use std::sync::Arc;

/// A training spec and the experiments of its phases, validated.
#[derive(Clone, Debug)]
pub struct Schedule {
    pub spec: TrainingSpec,
    /// The spec's TOML, as checkpoints and policy files record it.
    pub text: String,
    pub phases: Vec<ExperimentSpec>,
}

impl Schedule {
    /// Load a training spec and every experiment it names (relative to its folder). All
    /// phases must share one arena: a curriculum switches tasks, not worlds.
    pub fn load(path: &Path) -> Result<Self, BatError> {
        let text = std::fs::read_to_string(path).map_err(|e| BatError::io(path, e))?;
        let dir = path.parent().unwrap_or(Path::new("."));
        Self::from_text(text, &path.display().to_string(), |file| {
            experiments::load(&dir.join(file))
        })
    }

    /// The faithful schedule and its phases, embedded ([`experiments::TRAINING_SCHEDULE`]):
    /// the SEN's task from anywhere, without the repository's files.
    pub fn embedded() -> Result<Self, BatError> {
        let origin = "specs/experiments/foraging-train.toml";
        Self::from_text(experiments::TRAINING_SCHEDULE.to_owned(), origin, |file| {
            let (_, text) = experiments::TRAINING_PHASES
                .iter()
                .find(|(name, _)| *name == file)
                .ok_or_else(|| BatError::Invalid(format!("{origin}: no embedded phase experiment `{file}`")))?;
            experiments::parse(text, &format!("specs/experiments/{file}"))
        })
    }

    /// A training spec's text (`origin` names it in errors) and its phases' experiments, each
    /// read by `phase` from the file name the spec gives it.
    fn from_text(
        text: String,
        origin: &str,
        phase: impl Fn(&str) -> Result<ExperimentSpec, BatError>,
    ) -> Result<Self, BatError> {
        let spec: TrainingSpec = brooks::spec::parse(&text, origin)?;
        let phases = spec
            .phases
            .iter()
            .map(|p| phase(&p.experiment))
            .collect::<Result<Vec<_>, _>>()?;
        if let Some(first) = phases.first() {
            let fail = |what: &str, other: &ExperimentSpec| {
                Err(BatError::Invalid(format!(
                    "{origin}: phase `{}` changes {what}; a curriculum switches tasks, not worlds or agents",
                    other.name
                )))
            };
            for other in &phases {
                if other.arena != first.arena {
                    return fail("the arena", other);
                }
                if other.agent.loops != first.agent.loops || other.agent.cues != first.agent.cues {
                    return fail("the agent", other);
                }
                if other.task.target.is_some() != first.task.target.is_some() {
                    return fail("whether a target is placed", other);
                }
                // Only the task and the start move with the phase (EchoVr::set_task); the rest
                // of the world and the run stay the first phase's, so they must not differ.
                let (a, b) = (&other.run, &first.run);
                if a.call_rate_hz != b.call_rate_hz || a.body != b.body || a.end_on != b.end_on {
                    return fail("the run (call rate, body or end_on)", other);
                }
                if other.protocol.boundaries != first.protocol.boundaries {
                    return fail("the boundaries", other);
                }
                if other.synthesis != first.synthesis {
                    return fail("the echo synthesis", other);
                }
            }
            // The network chooses between the agent's loops: one action per loop, in order.
            let loops = first.agent.loops.len();
            if spec.architecture.actions != loops {
                return Err(BatError::Invalid(format!(
                    "{origin}: key `architecture.actions`: {} actions, but the agent of its phases has {loops} loops ({})",
                    spec.architecture.actions,
                    first.agent.loops.join(", ")
                )));
            }
        }
        Ok(Self { spec, text, phases })
    }

    /// The loops the network chooses between (its action names, in order).
    pub fn actions(&self) -> Vec<String> {
        self.phases.first().map(|p| p.agent.loops.clone()).unwrap_or_default()
    }

    /// The backend the spec asks for, holding `weights`.
    pub fn backend(&self, weights: Weights) -> Result<Box<dyn Backend>, BatError> {
        let spec = &self.spec;
        match spec.backend {
            BackendKind::Native => Ok(Box::new(NativeBackend::new(weights, spec.dqn.adam))),
            BackendKind::Dfdx => {
                #[cfg(feature = "dfdx")]
                {
                    brooks_sen::dfdx_backend::DfdxBackend::new(weights, spec.dqn.adam)
                        .map(|b| Box::new(b) as Box<dyn Backend>)
                        .ok_or_else(|| BatError::Invalid("the dfdx backend runs the faithful architecture only".into()))
                }
                #[cfg(not(feature = "dfdx"))]
                {
                    let _ = weights;
                    Err(BatError::Invalid(
                        "this build has no dfdx backend (feature `dfdx` of brooks-bat)".into(),
                    ))
                }
            }
        }
    }
}

/// The training environment moved through the curriculum's phases.
pub struct CurriculumEnv {
    env: TrainingEnv,
    /// Each phase's task, resolved, and its start.
    phases: Vec<(Task, StartSpec)>,
}

impl CurriculumEnv {
    /// The environment of `phases` (resolved against `bat`'s catalog up front, so that a bad
    /// phase fails here, not when the curriculum reaches it).
    pub fn new(bat: &Bat, phases: &[ExperimentSpec], bank: Arc<EchoBank>) -> Result<Self, BatError> {
        let first = phases
            .first()
            .ok_or_else(|| BatError::Invalid("a training spec needs at least one phase".into()))?;
        let resolved = phases
            .iter()
            .map(|p| Ok((bat.world_of(p)?.task, p.run.start)))
            .collect::<Result<Vec<_>, BatError>>()?;
        Ok(Self {
            env: bat.training_env(first, bank)?,
            phases: resolved,
        })
    }
}

impl Environment for CurriculumEnv {
    type Observation = BinauralEnvelope;
    type Action = usize;
    type Info = EchoInfo;

    fn reset(&mut self, seed: u64) -> Result<(&BinauralEnvelope, EchoInfo), EnvError> {
        self.env.reset(seed)
    }
    fn step(&mut self, action: &usize) -> Result<Transition<'_, BinauralEnvelope, EchoInfo>, EnvError> {
        self.env.step(action)
    }
    fn observation(&self) -> &BinauralEnvelope {
        self.env.observation()
    }
}

impl Curriculum for CurriculumEnv {
    fn set_phase(&mut self, phase: usize) {
        if let Some((task, start)) = self.phases.get(phase) {
            self.env.world_mut().set_task(task, start);
        }
    }
}

/// `n` training environments moved through the curriculum and stepped together
/// ([`BatchSelectionEnv`]): each step's echoes are sensed by one cochlea call per four,
/// side by side in its SIMD lanes. Environment `i` gives the bits a [`CurriculumEnv`] gives for
/// the same phases, seeds and actions (`bat/tests/selection_env.rs`).
pub struct BatchCurriculumEnv {
    batch: BatchSelectionEnv<EchoVr, Cochlea, crate::assembly::BatCues>,
    phases: Vec<(Task, StartSpec)>,
}

impl BatchCurriculumEnv {
    /// `n` environments of `phases` (resolved up front, as [`CurriculumEnv::new`]).
    pub fn new(bat: &Bat, phases: &[ExperimentSpec], bank: Arc<EchoBank>, n: usize) -> Result<Self, BatError> {
        let envs = (0..n)
            .map(|_| CurriculumEnv::new(bat, phases, bank.clone()))
            .collect::<Result<Vec<_>, _>>()?;
        let resolved = envs.first().map(|e| e.phases.clone()).unwrap_or_default();
        let envs = envs.into_iter().map(|e| e.env).collect();
        let batch = BatchSelectionEnv::new(envs, Cochlea::default()).map_err(BatError::from)?;
        Ok(Self {
            batch,
            phases: resolved,
        })
    }
}

impl VecCurriculum for BatchCurriculumEnv {
    type Observation = BinauralEnvelope;

    fn num_envs(&self) -> usize {
        self.batch.len()
    }

    fn set_phase_of(&mut self, env: usize, phase: usize) {
        if let (Some((task, start)), Some(e)) = (self.phases.get(phase), self.batch.env_mut(env)) {
            e.world_mut().set_task(task, start);
        }
    }

    fn reset_env(&mut self, env: usize, seed: u64) -> Result<&BinauralEnvelope, EnvError> {
        self.batch.reset(env, seed).map_err(|e| e.source)?;
        Ok(self.observation_of(env))
    }

    fn step_envs(&mut self, actions: &[Option<usize>], outcomes: &mut [Outcome]) -> Result<(), EnvError> {
        let stepped = self.batch.step_some(actions).map_err(|e| e.source)?;
        for (outcome, stepped) in outcomes.iter_mut().zip(stepped) {
            if let Some(s) = stepped {
                *outcome = Outcome {
                    reward: s.reward,
                    terminated: s.terminated,
                    truncated: s.truncated,
                };
            }
        }
        Ok(())
    }

    fn observation_of(&self, env: usize) -> &BinauralEnvelope {
        // The batch is never empty (`BatchSelectionEnv::new`); past its end, the last one's.
        let envs = self.batch.envs();
        envs[env.min(envs.len().saturating_sub(1))].observation()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The four-environment schedule is the faithful one with four environments: every count
    /// of iterations divided by four (so every phase and evaluation sees as many environment
    /// steps), every other field the same.
    #[test]
    fn the_four_environment_schedule_is_the_faithful_one_over_four() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../specs/experiments");
        let faithful = Schedule::load(&root.join("foraging-train.toml")).unwrap().spec;
        let four = Schedule::load(&root.join("foraging-train-4envs.toml")).unwrap().spec;
        assert_eq!((faithful.dqn.envs, four.dqn.envs), (1, 4));
        let mut scaled = four.clone();
        scaled.dqn.envs = 1;
        scaled.max_iterations *= 4;
        scaled.checkpoint_every *= 4;
        scaled.evaluation.every *= 4;
        for phase in &mut scaled.phases {
            phase.iterations = phase.iterations.map(|n| n * 4);
        }
        scaled.name = faithful.name.clone();
        scaled.description = faithful.description.clone();
        scaled.paper = faithful.paper.clone();
        assert_eq!(scaled, faithful);
        assert_eq!(four.dqn.capacity_per_env(), 125_000);
    }
}
