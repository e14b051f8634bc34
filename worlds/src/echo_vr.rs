//! EchoVR: the bat's world (docs/reference-model.md §5), an [`Environment`] whose action is a motor
//! command and whose observation is the binaural recording at the bat's pose.
//!
//! One step, in the reference order (§5.6): move the body (rotate, then translate); find the
//! single nearest object and test it against its radius (capture within the cone, or
//! collision); synthesise the echo at the new pose, with the food still where it was; pay
//! the reward and, on a capture, move the food to the next area; then test termination
//! (§5.7: a collision, more captures than `max_level`, a test boundary, or more steps since
//! the last capture than the time limit, which truncates).
//!
//! A world that changes while the agent flies (a moth on a random walk, a flower that opens)
//! is a [`WorldHook`]: called at reset and before each step's move, with the world to edit
//! (move the target, replace the arena) and a random stream of its own, `child("world-hook")`
//! of the episode seed, so that the world's other streams, and the runs of every world
//! without a hook, are what they were.

use crate::arena::Arena;
use crate::classes::ClassRegistry;
use crate::echo_bank::{BankError, EchoBank};
use crate::experiment::{Boundary, ExperimentSpec, Target, Task, World};
use crate::synthesis::{EchoSynth, Object};
use crate::task::ContactRole;
use crate::waveform::BinauralWaveform;
use brooks::nalgebra::Point2;
use brooks::pose::wrap_signed;
use brooks::spec::{StartSpec, Validate as _};
use brooks::{
    Body, BodyModel, EnvError, EnvInfo, Environment, Event, GroundTruth, MotorCommand, Pose, Rng, SeedTree, Transition,
};
use serde::{Deserialize, Serialize};
use std::borrow::Cow;
use std::sync::Arc;

/// The placed target seen from the bat's pose.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TargetView {
    pub target_x_m: f64,
    pub target_y_m: f64,
    pub target_distance_m: f64,
    /// Positive = on the left, degrees.
    pub target_azimuth_deg: f64,
}

/// A contact of this step (§5.5): the object touched, and how.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Contact {
    /// Index in the world's object list.
    pub object: usize,
    pub class: String,
    /// The object's azimuth from the bat, degrees, + = left.
    pub azimuth_deg: f64,
    /// The bat's bearing from the object's opening axis, degrees (0 for unoriented objects:
    /// 0 means "in front of the opening").
    pub aspect_deg: f64,
    /// The body's speed over this step, m/s.
    pub speed_m_s: f64,
}

/// What a step of EchoVR reports.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EchoInfo {
    /// The pose after the step.
    pub pose: Pose,
    pub event: Event,
    /// The task's placed target seen from `pose`, before any relocation of this step.
    #[serde(flatten, default, skip_serializing_if = "Option::is_none")]
    pub target: Option<TargetView>,
    /// The target's azimuth when the body touched it this step (captured or not).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub contact_azimuth_deg: Option<f64>,
    /// A contact with a goal this step (its side and speed, for the task's labeller).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub contact: Option<Contact>,
    /// Captures so far.
    pub level: u32,
    pub steps_since_capture: u64,
    /// Objects heard in this step's echo.
    pub objects_in_view: usize,
}

impl EchoInfo {
    /// The target's distance, m (infinite without a target).
    pub fn target_distance_m(&self) -> f64 {
        self.target.map_or(f64::INFINITY, |t| t.target_distance_m)
    }

    /// The target's azimuth, degrees (NaN without a target).
    pub fn target_azimuth_deg(&self) -> f64 {
        self.target.map_or(f64::NAN, |t| t.target_azimuth_deg)
    }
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
        let t = self.target?;
        match key {
            "target_distance_m" => Some(t.target_distance_m),
            "target_azimuth_deg" => Some(t.target_azimuth_deg),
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

/// What changes in the world while the agent flies, from a task's crate: it edits the world
/// through [`EchoVr`]'s own methods ([`EchoVr::move_target`], [`EchoVr::set_arena`]) between
/// steps. One hook per world (a battery's workers each build theirs from a [`HookFactory`]),
/// so it may keep the state of its episode; `reset` starts that afresh.
pub trait WorldHook: Send {
    /// At reset, after the target is placed and before the first echo.
    fn reset(&mut self, world: &mut EchoVr, rng: &mut Rng) -> Result<(), EnvError> {
        let _ = (world, rng);
        Ok(())
    }

    /// Before step `step` (0 for the episode's first) moves the body: the echo of that step
    /// hears the world as the hook left it.
    fn before_step(&mut self, world: &mut EchoVr, step: u64, rng: &mut Rng) -> Result<(), EnvError>;
}

/// Builds a fresh [`WorldHook`] for each world a task makes (batteries, training, replays).
pub type HookFactory = Arc<dyn Fn() -> Box<dyn WorldHook> + Send + Sync>;

pub struct EchoVr {
    arena: Arena,
    task: Task,
    start: StartSpec,
    boundaries: Vec<Boundary>,
    dt_s: f64,
    body: BodyModel,
    synth: EchoSynth,
    classes: Arc<ClassRegistry>,
    /// The arena's objects, then the target (last) when the task places one.
    objects: Vec<Object>,
    pose: Pose,
    level: u32,
    steps_since_capture: u64,
    observation: BinauralWaveform,
    reference: BinauralWaveform,
    streams: Streams,
    state: State,
    /// Steps flown since the reset.
    steps: u64,
    /// The world hook and its random stream, when the task has one.
    hook: Option<(Box<dyn WorldHook>, Rng)>,
}

fn world_error(e: BankError) -> EnvError {
    EnvError::World(Box::new(e))
}

impl EchoVr {
    /// EchoVR for `spec`, whose world (arena, task) was resolved against the bank's classes
    /// ([`ExperimentSpec::world`]).
    pub fn new(spec: &ExperimentSpec, world: &World, bank: Arc<EchoBank>) -> Self {
        let classes = bank.classes().clone();
        let mut objects = world.arena.objects.clone();
        if let Some(target) = &world.task.target {
            objects.push(Object {
                orientation_deg: target.orientation_deg,
                ..Object::new(0.0, 0.0, target.class)
            });
        }
        Self {
            arena: world.arena.clone(),
            task: world.task.clone(),
            start: spec.run.start,
            boundaries: spec.protocol.boundaries.clone(),
            dt_s: spec.run.dt_s(),
            body: BodyModel::from_spec(&spec.run.body),
            synth: EchoSynth::new(bank, spec.synthesis),
            classes,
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
            steps: 0,
            hook: None,
        }
    }

    /// This world with `hook`, called at every reset and before every step.
    pub fn with_hook(mut self, hook: Box<dyn WorldHook>) -> Self {
        self.hook = Some((hook, SeedTree::new(0).child("world-hook").rng()));
        self
    }

    /// Run the hook (if any) on this world: it is taken out while it edits the world.
    fn run_hook(
        &mut self,
        call: impl FnOnce(&mut dyn WorldHook, &mut Self, &mut Rng) -> Result<(), EnvError>,
    ) -> Result<(), EnvError> {
        let Some((mut hook, mut rng)) = self.hook.take() else {
            return Ok(());
        };
        let result = call(hook.as_mut(), self, &mut rng);
        self.hook = Some((hook, rng));
        result
    }

    pub fn pose(&self) -> Pose {
        self.pose
    }

    /// Seconds per step.
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// Where the placed target is, when the task places one.
    pub fn target_position(&self) -> Option<Point2<f64>> {
        self.target_index().map(|i| self.objects[i].position)
    }

    /// Move the placed target (a prey that flies): from this step on its echo comes from
    /// there, and the step's info, ground truth and oracle see it there. Refused without a
    /// placed target or at a position that is not finite.
    pub fn move_target(&mut self, x_m: f64, y_m: f64) -> Result<(), EnvError> {
        if !(x_m.is_finite() && y_m.is_finite()) {
            return Err(EnvError::World(
                format!("the target cannot move to ({x_m}, {y_m})").into(),
            ));
        }
        let i = self
            .target_index()
            .ok_or_else(|| EnvError::World("this world places no target to move".into()))?;
        self.objects[i].position = Point2::new(x_m, y_m);
        Ok(())
    }

    /// Change the task (target, food areas, levels, limits, rewards) and the start for later
    /// resets, in the middle of an episode if need be: a training curriculum does so without
    /// a reset (docs/reference-model.md §6). The current target stays where it is until it
    /// is caught; only its class (and facing) changes. A curriculum's phases share the arena and place a
    /// target in every phase or in none.
    pub fn set_task(&mut self, task: &Task, start: &StartSpec) {
        if let (Some(target), Some(i)) = (task.target.as_ref(), self.target_index()) {
            self.objects[i].class = target.class;
            self.objects[i].orientation_deg = target.orientation_deg;
        }
        self.task = task.clone();
        self.start = *start;
    }
    /// Replace the arena (its objects and food regions), at once: a world whose objects
    /// appear, vanish or move during a run (a flower opening, a moving obstacle) calls this
    /// between steps (a [`WorldHook`] does), and a crate adds objects by editing a clone of
    /// [`EchoVr::arena`]. The placed target stays where it is, still the last object
    /// ([`EchoVr::move_target`] moves it). An object of a class the echo
    /// bank does not know, or a malformed food region, is refused and nothing changes.
    pub fn set_arena(&mut self, arena: Arena) -> Result<(), EnvError> {
        let known = self.classes.len();
        if let Some((i, o)) = arena.objects.iter().enumerate().find(|(_, o)| o.class.index() >= known) {
            return Err(EnvError::World(
                format!(
                    "arena `{}`: object {i} has class {}, and the bank knows {known} classes",
                    arena.name,
                    o.class.index()
                )
                .into(),
            ));
        }
        let mut check = brooks::spec::Validator::new();
        for (i, region) in arena.food_regions.iter().enumerate() {
            check.nested(&format!("food_regions[{i}]"), |v| region.validate(v));
        }
        if let Some(p) = check.finish().first() {
            return Err(EnvError::World(
                format!("arena `{}`: {}: {}", arena.name, p.key, p.reason).into(),
            ));
        }
        let target = self.target_index().map(|i| self.objects[i]);
        self.objects.clear();
        self.objects.extend(arena.objects.iter().copied());
        self.objects.extend(target);
        self.arena = arena;
        Ok(())
    }
    pub fn objects(&self) -> &[Object] {
        &self.objects
    }
    pub fn arena(&self) -> &Arena {
        &self.arena
    }
    pub fn body(&self) -> &BodyModel {
        &self.body
    }
    pub fn synth(&self) -> &EchoSynth {
        &self.synth
    }

    fn target(&self) -> Option<&Target> {
        self.task.target.as_ref()
    }

    /// The index of the placed target: the last object, when the task places one.
    fn target_index(&self) -> Option<usize> {
        (self.target().is_some() && self.objects.len() > self.arena.objects.len()).then(|| self.objects.len() - 1)
    }

    fn place_target(&mut self) -> Result<(), EnvError> {
        let (Some(target), Some(i)) = (self.task.target.as_ref(), self.target_index()) else {
            return Ok(());
        };
        let (x, y) = target
            .placement
            .position(&self.arena, self.level, &mut self.streams.food)
            .ok_or_else(|| {
                EnvError::World(
                    format!(
                        "arena `{}`: no food region to place level {}'s target by {:?}",
                        self.arena.name, self.level, target.placement
                    )
                    .into(),
                )
            })?;
        self.objects[i].position = Point2::new(x, y);
        Ok(())
    }

    /// The target seen from the current pose.
    fn target_view(&self) -> Option<TargetView> {
        let t = self.objects[self.target_index()?];
        Some(TargetView {
            target_x_m: t.position.x,
            target_y_m: t.position.y,
            target_distance_m: self.pose.distance_to(&t.position),
            target_azimuth_deg: wrap_signed(self.pose.relative_bearing(&t.position)).to_degrees(),
        })
    }

    fn info(&self, event: Event, contact_azimuth_deg: Option<f64>, contact: Option<Contact>) -> EchoInfo {
        EchoInfo {
            pose: self.pose,
            event,
            target: self.target_view(),
            contact_azimuth_deg,
            contact,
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

    /// What touching object `i` does.
    fn role(&self, i: usize) -> ContactRole {
        match (self.target(), self.target_index()) {
            (Some(t), Some(target)) if i == target => t.role,
            _ => {
                let class = self.objects[i].class;
                self.task.roles.get(class.index()).copied().unwrap_or_default()
            }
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
        self.steps = 0;
        self.place_target()?;
        if let Some((_, rng)) = self.hook.as_mut() {
            *rng = tree.child("world-hook").rng();
        }
        self.run_hook(|hook, world, rng| hook.reset(world, rng))?;
        self.synth
            .artificial_background(&mut tree.child("background").rng(), &mut self.reference)
            .map_err(world_error)?;
        if self.task.spec.zero_first_observation {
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
        let info = self.info(Event::Nothing, None, None);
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
        // 0. The world moves on (a task's hook).
        let step = self.steps;
        self.run_hook(|hook, world, rng| hook.before_step(world, step, rng))?;
        self.steps += 1;
        // 1–2. Move.
        let before = self.pose;
        self.pose = self.body.apply(self.pose, *action, self.dt_s);
        self.steps_since_capture += 1;
        // 3. Contact with the single nearest object.
        let (mut event, mut reward, mut terminated, mut captured) = (Event::Nothing, 0.0, false, false);
        let (mut contact_azimuth, mut contact) = (None, None);
        let touched = self
            .nearest()
            .filter(|(i, d)| *d < self.classes.class(self.objects[*i].class).contact_radius_m);
        if let Some((i, _)) = touched {
            let object = self.objects[i];
            let azimuth_deg = wrap_signed(self.pose.relative_bearing(&object.position)).to_degrees();
            match self.role(i) {
                ContactRole::Food => {
                    contact_azimuth = Some(azimuth_deg);
                    if azimuth_deg.abs() <= self.task.spec.capture_cone_deg {
                        captured = true;
                        reward = self.task.spec.food_reward;
                        event = Event::Capture { object: i };
                    }
                    if self.task.spec.end_on_contact {
                        terminated = true;
                        event = Event::Capture { object: i };
                    }
                }
                ContactRole::Obstacle => {
                    reward = self.task.spec.collision_reward;
                    terminated = true;
                    event = Event::Collision { object: i };
                }
                ContactRole::Goal => {
                    reward = self.task.spec.goal_reward;
                    terminated = true;
                    event = Event::Contact { object: i };
                    contact = Some(Contact {
                        object: i,
                        class: self.classes.class(object.class).name.clone(),
                        azimuth_deg,
                        aspect_deg: object.aspect_deg(&self.pose.position),
                        speed_m_s: self.pose.distance_to(&before.position) / self.dt_s,
                    });
                }
            }
        }
        // 4. The echo at the new pose, with the food where it was.
        self.synth
            .synthesize(&self.pose, &self.objects, &mut self.streams.echo, &mut self.observation)
            .map_err(world_error)?;
        let mut info = self.info(event.clone(), contact_azimuth, contact);
        // 5. Capture bookkeeping.
        if captured {
            self.level += 1;
            self.steps_since_capture = 0;
            self.place_target()?;
            info.level = self.level;
        }
        // 6. Termination.
        let mut truncated = false;
        if !terminated {
            if self.level > self.task.spec.max_level {
                terminated = true;
            } else if let Some(b) = self.boundaries.iter().find(|b| b.crossed(&self.pose)) {
                terminated = true;
                info.event = Event::Boundary {
                    name: Cow::Owned(b.name.clone()),
                };
            } else if self.steps_since_capture > self.task.spec.time_limit_steps {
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
