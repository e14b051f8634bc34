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
use crate::labeller::{DockingLabeller, DockingRules};
use crate::DockingError;
use brooks::spec::StartSpec;
use brooks::{EnvError, Environment, Event, SelectionEnv, Transition};
use brooks_sen::train::Curriculum;
use brooks_worlds::echo_bank::EchoBank;
use brooks_worlds::echo_vr::{EchoInfo, EchoVr};
use brooks_worlds::experiment::{ExperimentSpec, Task};
use std::sync::Arc;

/// The nectar bat's world stepped by loop choice.
pub type DockingSelectionEnv = SelectionEnv<EchoVr, DockingEar, DockingCueExtractor>;

/// How the SEN's policy files describe the nectar bat's observation.
pub fn observation(band_bins: usize) -> serde_json::Value {
    serde_json::json!({
        "features": 100 + band_bins,
        "layout": format!("left ear bins 0-49, right ear bins 0-49, then {band_bins} spectral band bins"),
        "percept": "the foraging bat's cochlear envelope, then the first echo's power spectrum in dB re its peak, -30..0 dB mapped to 0..1 (brooks-docking ear.rs)",
    })
}

/// The training environment moved through the curriculum's phases.
pub struct DockingCurriculumEnv {
    env: DockingSelectionEnv,
    phases: Vec<(Task, StartSpec)>,
    rules: DockingRules,
    goal_reward: f64,
    collision_reward: f64,
}

impl DockingCurriculumEnv {
    /// The environment of `phases` (docking experiments sharing one arena and agent).
    pub fn new(nectar: &NectarBat, phases: &[ExperimentSpec], bank: Arc<EchoBank>) -> Result<Self, DockingError> {
        let first = phases
            .first()
            .ok_or_else(|| DockingError::Invalid("a training spec needs at least one phase".into()))?;
        let rules = nectar.check(first)?;
        let resolved = phases
            .iter()
            .map(|p| Ok((nectar.world_of(p)?.task, p.run.start)))
            .collect::<Result<Vec<_>, DockingError>>()?;
        let world = nectar.world_of(first)?;
        let loops = first
            .agent
            .loops
            .iter()
            .map(|name| nectar.loops.make(name, &()))
            .collect::<Result<Vec<_>, _>>()
            .map_err(brooks::AssemblyError::from)?;
        let env = SelectionEnv::new(
            nectar.echo_vr(first, &world, bank),
            DockingEar::default(),
            nectar.cue_extractor(),
            loops,
            first.run.dt_s(),
        )?
        .with_end_on(first.run.end_on.clone())
        .map_err(|e| DockingError::Invalid(e.to_string()))?;
        Ok(Self {
            env,
            phases: resolved,
            rules,
            goal_reward: first.task.goal_reward,
            collision_reward: first.task.collision_reward,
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
        let judge = DockingLabeller::new(self.rules);
        let (goal, collision) = (self.goal_reward, self.collision_reward);
        let mut t = self.env.step(action)?;
        if matches!(t.info.event, Event::Contact { .. }) {
            t.reward = if judge.judge(&t.info).label == "docked" {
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
        if let Some((task, start)) = self.phases.get(phase) {
            self.env.world_mut().set_task(task, start);
        }
    }
}
