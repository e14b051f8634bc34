//! EchoVR: the bat's world (docs/reference-model.md §5), an [`Environment`] whose action is a motor
//! command and whose observation is the binaural recording at the bat's pose.
//!
//! One step, in the reference order (§5.6): move the body (rotate, then translate); find the
//! single nearest object and test it against its radius (capture within the cone, or
//! collision); synthesise the echo at the new pose, with the food still where it was; pay
//! the reward and, on a capture, move the food to the next area; then test termination
//! (§5.7: a collision, more captures than `max_level`, a test boundary, or more steps since
//! the last capture than the time limit, which truncates).

use crate::arena::ArenaKind;
use crate::echo_bank::{BankError, EchoBank, EchoClass};
use crate::experiment::{Boundary, ExperimentSpec};
use crate::synthesis::{EchoSynth, Object};
use crate::task::{TargetKind, TaskSpec};
use crate::waveform::BinauralWaveform;
use brooks::nalgebra::Point2;
use brooks::pose::wrap_signed;
use brooks::spec::StartSpec;
use brooks::{
    Body, BodyModel, EnvError, EnvInfo, Environment, Event, GroundTruth, MotorCommand, Pose, Rng, SeedTree, Transition,
};
use serde::{Deserialize, Serialize};
use std::borrow::Cow;
use std::sync::Arc;

/// What a step of EchoVR reports.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EchoInfo {
    /// The pose after the step.
    pub pose: Pose,
    pub event: Event,
    /// The target (food or trap) seen from `pose`, before any relocation of this step.
    pub target_x_m: f64,
    pub target_y_m: f64,
    pub target_distance_m: f64,
    /// Positive = on the left, degrees.
    pub target_azimuth_deg: f64,
    /// The target's azimuth when the body touched it this step (captured or not).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub contact_azimuth_deg: Option<f64>,
    /// Captures so far.
    pub level: u32,
    pub steps_since_capture: u64,
    /// Objects heard in this step's echo.
    pub objects_in_view: usize,
}

impl EnvInfo for EchoInfo {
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

impl GroundTruth for EchoInfo {
    fn truth(&self, key: &str) -> Option<f64> {
        match key {
            "target_distance_m" => Some(self.target_distance_m),
            "target_azimuth_deg" => Some(self.target_azimuth_deg),
            _ => None,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum State {
    Fresh,
    Running,
    Over,
}

/// The random streams of an episode, children of the world seed.
struct Streams {
    echo: Rng,
    food: Rng,
}

pub struct EchoVr {
    arena: ArenaKind,
    task: TaskSpec,
    start: StartSpec,
    boundaries: Vec<Boundary>,
    dt_s: f64,
    body: BodyModel,
    synth: EchoSynth,
    /// Plants, then the target (last).
    objects: Vec<Object>,
    pose: Pose,
    level: u32,
    steps_since_capture: u64,
    observation: BinauralWaveform,
    reference: BinauralWaveform,
    streams: Streams,
    state: State,
}

fn world_error(e: BankError) -> EnvError {
    EnvError::World(Box::new(e))
}

impl EchoVr {
    pub fn new(spec: &ExperimentSpec, bank: Arc<EchoBank>) -> Self {
        let mut objects = spec.arena.plants();
        let target_class = match spec.task.target {
            TargetKind::Food => EchoClass::Pole,
            TargetKind::Trap => EchoClass::Plant,
        };
        objects.push(Object::new(0.0, 0.0, target_class));
        Self {
            arena: spec.arena,
            task: spec.task.clone(),
            start: spec.run.start,
            boundaries: spec.protocol.boundaries.clone(),
            dt_s: spec.run.dt_s(),
            body: BodyModel::from_spec(&spec.run.body),
            synth: EchoSynth::new(bank, spec.synthesis),
            objects,
            pose: Pose::new(0.0, 0.0, 0.0),
            level: 0,
            steps_since_capture: 0,
            observation: BinauralWaveform::zeros(),
            reference: BinauralWaveform::zeros(),
            streams: Streams {
                echo: SeedTree::new(0).rng(),
                food: SeedTree::new(0).rng(),
            },
            state: State::Fresh,
        }
    }

    pub fn pose(&self) -> Pose {
        self.pose
    }

    /// Change the task (food areas, levels, limits, rewards) and the start for later resets,
    /// in the middle of an episode if need be: a training curriculum does so without a
    /// reset (docs/reference-model.md §6). The current food stays where it is until it is caught.
    pub fn set_task(&mut self, task: &TaskSpec, start: &StartSpec) {
        self.task = task.clone();
        self.start = *start;
        let target_class = match task.target {
            TargetKind::Food => EchoClass::Pole,
            TargetKind::Trap => EchoClass::Plant,
        };
        let i = self.target_index();
        self.objects[i].class = target_class;
    }
    pub fn objects(&self) -> &[Object] {
        &self.objects
    }
    pub fn body(&self) -> &BodyModel {
        &self.body
    }
    pub fn synth(&self) -> &EchoSynth {
        &self.synth
    }

    fn target_index(&self) -> usize {
        self.objects.len() - 1
    }

    fn place_target(&mut self) {
        let (x, y) = self
            .task
            .placement
            .position(self.arena, self.level, &mut self.streams.food);
        let i = self.target_index();
        self.objects[i].position = Point2::new(x, y);
    }

    /// Distance and azimuth (+ left, degrees) of the target from the current pose.
    fn target_view(&self) -> (f64, f64, f64, f64) {
        let t = self.objects[self.target_index()];
        (
            t.position.x,
            t.position.y,
            self.pose.distance_to(&t.position),
            wrap_signed(self.pose.relative_bearing(&t.position)).to_degrees(),
        )
    }

    fn info(&self, event: Event, contact_azimuth_deg: Option<f64>) -> EchoInfo {
        let (target_x_m, target_y_m, target_distance_m, target_azimuth_deg) = self.target_view();
        EchoInfo {
            pose: self.pose,
            event,
            target_x_m,
            target_y_m,
            target_distance_m,
            target_azimuth_deg,
            contact_azimuth_deg,
            level: self.level,
            steps_since_capture: self.steps_since_capture,
            objects_in_view: self.synth.in_view().len(),
        }
    }

    /// The single nearest object and its distance (code S `BatStatus`).
    fn nearest(&self) -> Option<(usize, f64)> {
        self.objects
            .iter()
            .enumerate()
            .map(|(i, o)| (i, self.pose.distance_to(&o.position)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
    }

    fn radius(&self, class: EchoClass) -> f64 {
        match class {
            EchoClass::Pole => self.task.capture_radius_m,
            _ => self.task.collision_radius_m,
        }
    }
}

impl Environment for EchoVr {
    type Observation = BinauralWaveform;
    type Action = MotorCommand;
    type Info = EchoInfo;

    fn reset(&mut self, seed: u64) -> Result<(&BinauralWaveform, EchoInfo), EnvError> {
        let tree = SeedTree::new(seed);
        self.pose = self.start.sample(&mut tree.child("start").rng());
        self.body.reset(&mut tree.child("body").rng());
        self.streams = Streams {
            echo: tree.child("echo").rng(),
            food: tree.child("food").rng(),
        };
        self.level = 0;
        self.steps_since_capture = 0;
        self.place_target();
        self.synth
            .artificial_background(&mut tree.child("background").rng(), &mut self.reference)
            .map_err(world_error)?;
        if self.task.zero_first_observation {
            self.observation.clear();
            // Otherwise the reset's info would report the previous episode's last view, which
            // depends on which episodes this env ran before (in a battery, on the scheduling).
            self.synth.forget_view();
        } else {
            self.synth
                .synthesize(&self.pose, &self.objects, &mut self.streams.echo, &mut self.observation)
                .map_err(world_error)?;
        }
        self.state = State::Running;
        let info = self.info(Event::Nothing, None);
        Ok((&self.observation, info))
    }

    fn step(&mut self, action: &MotorCommand) -> Result<Transition<'_, BinauralWaveform, EchoInfo>, EnvError> {
        match self.state {
            State::Fresh => return Err(EnvError::NotReset),
            State::Over => return Err(EnvError::EpisodeOver),
            State::Running => {}
        }
        if !action.is_finite() {
            return Err(EnvError::InvalidAction(format!("{action:?}")));
        }
        // 1–2. Move.
        self.pose = self.body.apply(self.pose, *action, self.dt_s);
        self.steps_since_capture += 1;
        // 3. Contact with the single nearest object.
        let target = self.target_index();
        let (mut event, mut reward, mut terminated, mut captured, mut contact) =
            (Event::Nothing, 0.0, false, false, None);
        if let Some((i, d)) = self.nearest().filter(|(i, d)| *d < self.radius(self.objects[*i].class)) {
            if i == target && self.task.target == TargetKind::Food {
                let az = self.target_view().3;
                contact = Some(az);
                if az.abs() <= self.task.capture_cone_deg {
                    captured = true;
                    reward = self.task.food_reward;
                    event = Event::Capture { object: i };
                }
                if self.task.end_on_contact {
                    terminated = true;
                    event = Event::Capture { object: i };
                }
            } else {
                let _ = d;
                reward = self.task.collision_reward;
                terminated = true;
                event = Event::Collision { object: i };
            }
        }
        // 4. The echo at the new pose, with the food where it was.
        self.synth
            .synthesize(&self.pose, &self.objects, &mut self.streams.echo, &mut self.observation)
            .map_err(world_error)?;
        let mut info = self.info(event.clone(), contact);
        // 5. Capture bookkeeping.
        if captured {
            self.level += 1;
            self.steps_since_capture = 0;
            self.place_target();
            info.level = self.level;
        }
        // 6. Termination.
        let mut truncated = false;
        if !terminated {
            if self.level > self.task.max_level {
                terminated = true;
            } else if let Some(b) = self.boundaries.iter().find(|b| b.crossed(&self.pose)) {
                terminated = true;
                info.event = Event::Boundary {
                    name: Cow::Owned(b.name.clone()),
                };
            } else if self.steps_since_capture > self.task.time_limit_steps {
                truncated = true;
                info.event = Event::TimeLimit;
            }
        }
        if terminated || truncated {
            self.state = State::Over;
        }
        info.steps_since_capture = self.steps_since_capture;
        Ok(Transition {
            observation: &self.observation,
            reward,
            terminated,
            truncated,
            info,
        })
    }

    fn observation(&self) -> &BinauralWaveform {
        &self.observation
    }

    fn reference_observation(&self) -> Option<&BinauralWaveform> {
        Some(&self.reference)
    }
}
