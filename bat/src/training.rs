//! The SEN's training for the bat (docs/reference-model.md §6): the schedule and the
//! experiments of its phases, the training environment moved through the curriculum, and the
//! backend a schedule asks for.

use crate::assembly::{Bat, TrainingEnv};
use crate::experiments;
use crate::BatError;
use brooks::spec::StartSpec;
use brooks::{BinauralEnvelope, EnvError, Environment, Transition};
use brooks_sen::config::{BackendKind, TrainingSpec};
use brooks_sen::native::NativeBackend;
use brooks_sen::network::{Backend, Weights};
use brooks_sen::train::Curriculum;
use brooks_worlds::echo_bank::EchoBank;
use brooks_worlds::echo_vr::EchoInfo;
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
