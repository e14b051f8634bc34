//! A toy echo world: point plants and one food in the plane, heard through an idealised
//! "ear" that turns each object in view into an envelope bump.
//!
//! Not the reference model (that is EchoVR): no waveforms, no cochlea, no noise. An object
//! at range r and azimuth a (within 2.5 m and ±45°) adds, to both ears, a bump starting at
//! bin ⌊r/0.0708⌋ whose height falls as 1/r and is scaled by (1 ± 0.6·sin a) in the left
//! (+) and right (−) ear: positive azimuth is louder left, as in the bat. Food gives a
//! one-bin bump, a plant a three-bin bump. Every observation also carries the emission in
//! bins 1–5, which the reference observation repeats so that cues can subtract it.

use brooks::nalgebra::Point2;
use brooks::spec::{StartSpec, Validate, Validator};
use brooks::{
    BatchSensor, BinauralEnvelope, Body, BodyModel, BodySpec, EnvError, EnvInfo, Environment, Event, GroundTruth,
    MotorCommand, Pose, SeedTree, Sensor, Transition,
};
use serde::{Deserialize, Serialize};

/// Raw envelope of the emission, bins 1–5 (docs/reference-model.md §2), before the ÷5.73.
const EMISSION: [(usize, f64); 5] = [(1, 3.15), (2, 5.10), (3, 2.89), (4, 1.87), (5, 1.02)];
const GLOMAX: f64 = 5.73;
const BIN_M: f64 = 0.070_833;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ToySpec {
    pub plants: Vec<[f64; 2]>,
    pub food: [f64; 2],
    pub start: StartSpec,
    #[serde(default)]
    pub body: BodySpec,
    pub max_steps: u64,
    #[serde(default = "default_radius")]
    pub capture_radius_m: f64,
    #[serde(default = "default_radius")]
    pub collision_radius_m: f64,
}

fn default_radius() -> f64 {
    0.4
}

/// A spec's `[x, y]` as a point.
fn point([x, y]: [f64; 2]) -> Point2<f64> {
    Point2::new(x, y)
}

impl Validate for ToySpec {
    fn validate(&self, v: &mut Validator) {
        v.nested("start", |v| self.start.validate(v));
        v.nested("body", |v| self.body.validate(v));
        v.require("max_steps", self.max_steps > 0, || "must be at least 1".into());
        v.positive("capture_radius_m", self.capture_radius_m);
        v.positive("collision_radius_m", self.collision_radius_m);
        for (i, p) in self.plants.iter().enumerate() {
            v.require(&format!("plants[{i}]"), p.iter().all(|c| c.is_finite()), || {
                "must be finite".into()
            });
        }
        v.require("food", self.food.iter().all(|c| c.is_finite()), || {
            "must be finite".into()
        });
    }
}

impl ToySpec {
    /// Seconds per step: the bat's 50 Hz call rate.
    pub const STEP_S: f64 = 0.02;

    /// A straight corridor of plants along y = ±1.5 m with food 6 m ahead: the demo task.
    pub fn corridor() -> Self {
        let mut plants = Vec::new();
        for i in 0..=25 {
            let x = -1.0 + 0.4 * i as f64;
            plants.push([x, 1.5]);
            plants.push([x, -1.5]);
        }
        Self {
            plants,
            food: [6.0, 0.4],
            start: StartSpec {
                x_m: 0.0,
                y_m: 0.0,
                heading_deg: 0.0,
                jitter_xy_m: 0.1,
                jitter_heading_deg: 10.0,
            },
            body: BodySpec::Unicycle,
            max_steps: 400,
            capture_radius_m: 0.4,
            collision_radius_m: 0.4,
        }
    }
}

/// Step info of the toy world.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ToyInfo {
    pub pose: Pose,
    pub event: Event,
    pub food_distance_m: f64,
    pub food_azimuth_deg: f64,
}

impl EnvInfo for ToyInfo {
    fn pose(&self) -> Pose {
        self.pose
    }
    fn event(&self) -> &Event {
        &self.event
    }
    fn ground_truth(&self) -> Option<&dyn GroundTruth> {
        Some(self)
    }
}

impl GroundTruth for ToyInfo {
    fn truth(&self, key: &str) -> Option<f64> {
        match key {
            "target_distance_m" => Some(self.food_distance_m),
            "target_azimuth_deg" => Some(self.food_azimuth_deg),
            _ => None,
        }
    }
}

pub struct ToyWorld {
    spec: ToySpec,
    body: BodyModel,
    pose: Pose,
    observation: BinauralEnvelope,
    reference: BinauralEnvelope,
    steps: u64,
    state: State,
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum State {
    Fresh,
    Running,
    Over,
}

impl ToyWorld {
    pub fn new(spec: ToySpec) -> Self {
        let body = BodyModel::from_spec(&spec.body);
        let mut reference = BinauralEnvelope::zeros(50);
        add_emission(&mut reference);
        Self {
            spec,
            body,
            pose: Pose::new(0.0, 0.0, 0.0),
            observation: BinauralEnvelope::zeros(50),
            reference,
            steps: 0,
            state: State::Fresh,
        }
    }

    pub fn pose(&self) -> Pose {
        self.pose
    }

    fn info(&self, event: Event) -> ToyInfo {
        let food = point(self.spec.food);
        ToyInfo {
            pose: self.pose,
            event,
            food_distance_m: self.pose.distance_to(&food),
            food_azimuth_deg: self.pose.relative_bearing(&food).to_degrees(),
        }
    }

    fn render(&mut self) {
        let obs = &mut self.observation;
        obs.left.iter_mut().chain(obs.right.iter_mut()).for_each(|v| *v = 0.0);
        add_emission(obs);
        let pose = self.pose;
        let food = std::iter::once((self.spec.food, 1usize, 4.0));
        let plants = self.spec.plants.iter().map(|p| (*p, 3usize, 3.0));
        for (at, width, strength) in food.chain(plants) {
            let r = pose.distance_to(&point(at));
            let a = pose.relative_bearing(&point(at));
            if r > 2.5 || a.abs() > 45f64.to_radians() {
                continue;
            }
            let bin = (r / BIN_M) as usize;
            for k in 0..width {
                let i = bin + k;
                if i >= 50 {
                    break;
                }
                let level = strength / r.max(0.1) / (1.0 + k as f64);
                obs.left[i] += level * (1.0 + 0.6 * a.sin());
                obs.right[i] += level * (1.0 - 0.6 * a.sin());
            }
        }
        // The cochlea's quiet threshold (0.75 raw) and normaliser (5.73).
        for v in obs.left.iter_mut().chain(obs.right.iter_mut()) {
            *v = if *v < 0.75 { 0.0 } else { *v / GLOMAX };
        }
    }
}

fn add_emission(envelope: &mut BinauralEnvelope) {
    for (i, v) in EMISSION {
        envelope.left[i] = v / GLOMAX;
        envelope.right[i] = v / GLOMAX;
    }
}

impl Environment for ToyWorld {
    type Observation = BinauralEnvelope;
    type Action = MotorCommand;
    type Info = ToyInfo;

    fn reset(&mut self, seed: u64) -> Result<(&BinauralEnvelope, ToyInfo), EnvError> {
        let tree = SeedTree::new(seed);
        self.pose = self.spec.start.sample(&mut tree.child("start").rng());
        self.body.reset(&mut tree.child("body").rng());
        self.steps = 0;
        self.state = State::Running;
        self.render();
        let info = self.info(Event::Nothing);
        Ok((&self.observation, info))
    }

    fn step(&mut self, action: &MotorCommand) -> Result<Transition<'_, BinauralEnvelope, ToyInfo>, EnvError> {
        match self.state {
            State::Fresh => return Err(EnvError::NotReset),
            State::Over => return Err(EnvError::EpisodeOver),
            State::Running => {}
        }
        if !action.is_finite() {
            return Err(EnvError::InvalidAction(format!("{action:?}")));
        }
        self.pose = self.body.apply(self.pose, *action, ToySpec::STEP_S);
        self.steps += 1;
        let nearest_plant = self
            .spec
            .plants
            .iter()
            .enumerate()
            .map(|(i, p)| (i, self.pose.distance_to(&point(*p))))
            .min_by(|a, b| a.1.total_cmp(&b.1));
        let (event, reward) = if self.pose.distance_to(&point(self.spec.food)) < self.spec.capture_radius_m {
            (Event::Capture { object: 0 }, 2.0)
        } else if let Some((i, _)) = nearest_plant.filter(|(_, d)| *d < self.spec.collision_radius_m) {
            (Event::Collision { object: i + 1 }, -2.0)
        } else {
            (Event::Nothing, 0.0)
        };
        let terminated = event != Event::Nothing;
        let truncated = !terminated && self.steps >= self.spec.max_steps;
        let event = if truncated { Event::TimeLimit } else { event };
        if terminated || truncated {
            self.state = State::Over;
        }
        self.render();
        let info = self.info(event);
        Ok(Transition {
            observation: &self.observation,
            reward,
            terminated,
            truncated,
            info,
        })
    }

    fn observation(&self) -> &BinauralEnvelope {
        &self.observation
    }

    fn reference_observation(&self) -> Option<&BinauralEnvelope> {
        Some(&self.reference)
    }
}

/// The toy world's sensor: its stimulus already is an envelope, so sensing is a copy.
#[derive(Clone, Copy, Debug, Default)]
pub struct IdealEar;

impl Sensor for IdealEar {
    type Stimulus = BinauralEnvelope;
    type Percept = BinauralEnvelope;

    fn blank_percept(&self) -> BinauralEnvelope {
        BinauralEnvelope::zeros(50)
    }

    fn sense(&mut self, stimulus: &BinauralEnvelope, percept: &mut BinauralEnvelope) {
        percept.left.clone_from(&stimulus.left);
        percept.right.clone_from(&stimulus.right);
    }
}

/// A copy gains nothing from batching, but a batch of copies lets the toy world fly the
/// batched runners (`brooks::battery::run_battery_batched`, `BatchSelectionEnv`), so that
/// tests of those need no echo bank.
impl BatchSensor for IdealEar {
    fn batch_width(&self) -> usize {
        4
    }

    fn sense_batch(&mut self, stimuli: &[&BinauralEnvelope], percepts: &mut [&mut BinauralEnvelope]) {
        for (stimulus, percept) in stimuli.iter().zip(percepts.iter_mut()) {
            self.sense(stimulus, percept);
        }
    }
}
