//! The three-loop SEN's training environment: the nectar bat's world stepped by loop choice,
//! moved through a schedule's phases (`brooks train docking/specs/dock-train.toml`), with the
//! trainer of `brooks-sen` unchanged.
//!
//! **Reward**: EchoVR pays `goal_reward` for any contact with a flower; the docking task pays it
//! only for a docking (from inside the cone, at hover speed, as the labeller judges) and
//! `collision_reward` for a contact from the wrong side or too fast, so that the network learns
//! what the task counts.

use crate::assembly::NectarBat;
use crate::cues::DockingCueExtractor;
use crate::ear::{DockingEar, DockingPercept};
use crate::labeller::{DockingLabeller, DockingRules, DOCKED};
use crate::DockingError;
use brooks::spec::StartSpec;
use brooks::{EnvError, Environment, Event, Features as _, SelectionEnv, Transition};
use brooks_sen::train::Curriculum;
use brooks_worlds::echo_bank::EchoBank;
use brooks_worlds::echo_vr::{EchoInfo, EchoVr};
use brooks_worlds::experiment::{ExperimentSpec, Task};
use std::sync::Arc;

/// The nectar bat's world stepped by loop choice.
pub type DockingSelectionEnv = SelectionEnv<EchoVr, DockingEar, DockingCueExtractor>;

/// How the SEN's policy files describe the nectar bat's observation.
pub fn observation(percept: &DockingPercept) -> serde_json::Value {
    let (bins, band) = (percept.envelope.bins(), percept.spectrum.power.len());
    serde_json::json!({
        "features": percept.feature_len(),
        "layout": format!("left ear bins 0-{last}, right ear bins 0-{last}, then {band} spectral band bins", last = bins.saturating_sub(1)),
        "percept": "the foraging bat's cochlear envelope, then the first echo's power spectrum in dB re its peak, -30..0 dB mapped to 0..1 (brooks-docking ear.rs)",
    })
}

/// One phase as the environment applies it: its task and start, its labelling rules and the
/// rewards its judgement pays.
struct Phase {
    task: Task,
    start: StartSpec,
    rules: DockingRules,
    goal_reward: f64,
    collision_reward: f64,
}

/// The training environment moved through the curriculum's phases.
pub struct DockingCurriculumEnv {
    env: DockingSelectionEnv,
    phases: Vec<Phase>,
    phase: usize,
}

impl DockingCurriculumEnv {
    /// The environment of `phases` (docking experiments sharing one arena and agent, as the
    /// schedule checked), each checked as a docking experiment; an error names the file and key.
    pub fn new(nectar: &NectarBat, phases: &[ExperimentSpec], bank: Arc<EchoBank>) -> Result<Self, DockingError> {
        let first = phases
            .first()
            .ok_or_else(|| DockingError::Invalid("a training spec needs at least one phase".into()))?;
        let resolved = phases
            .iter()
            .map(|p| {
                Ok(Phase {
                    rules: nectar.check(p)?,
                    task: nectar.world_of(p)?.task,
                    start: p.run.start,
                    goal_reward: p.task.goal_reward,
                    collision_reward: p.task.collision_reward,
                })
            })
            .collect::<Result<Vec<_>, DockingError>>()?;
        let world = nectar.world_of(first)?;
        let at = |key: &'static str| {
            move |source: brooks::AssemblyError| DockingError::Agent {
                origin: first.origin.clone(),
                key,
                source,
            }
        };
        let loops = nectar.loops_of(first).map_err(at("agent.loops"))?;
        let env = SelectionEnv::new(
            nectar.echo_vr(first, &world, bank),
            DockingEar::default(),
            nectar.cue_extractor(),
            loops,
            first.run.dt_s(),
        )
        .map_err(at("agent.loops"))?
        .with_end_on(first.run.end_on.clone())
        .map_err(|e| DockingError::Key {
            origin: first.origin.clone(),
            key: "run.end_on".into(),
            reason: e.to_string(),
        })?;
        Ok(Self {
            env,
            phases: resolved,
            phase: 0,
        })
    }
}

impl Environment for DockingCurriculumEnv {
    type Observation = DockingPercept;
    type Action = usize;
    type Info = EchoInfo;

    fn reset(&mut self, seed: u64) -> Result<(&DockingPercept, EchoInfo), EnvError> {
        self.env.reset(seed)
    }

    fn step(&mut self, action: &usize) -> Result<Transition<'_, DockingPercept, EchoInfo>, EnvError> {
        let Some(phase) = self.phases.get(self.phase) else {
            return Err(EnvError::InvalidAction(format!("no phase {}", self.phase)));
        };
        let judge = DockingLabeller::new(phase.rules);
        let (goal, collision) = (phase.goal_reward, phase.collision_reward);
        let mut t = self.env.step(action)?;
        if matches!(t.info.event, Event::Contact { .. }) {
            t.reward = if judge.judge(&t.info).label == DOCKED {
                goal
            } else {
                collision
            };
        }
        Ok(t)
    }

    fn observation(&self) -> &DockingPercept {
        self.env.observation()
    }
}

impl Curriculum for DockingCurriculumEnv {
    fn set_phase(&mut self, phase: usize) {
        if let Some(p) = self.phases.get(phase) {
            self.env.world_mut().set_task(&p.task, &p.start);
            self.phase = phase;
        }
    }
}
