//! `Env`: one experiment, or the SEN's training curriculum, stepped by loop choice
//! ([`ExperimentEnv`]), with the seed stream of Gymnasium's `reset(seed=None)`.

use crate::errors::{self, guarded};
use brooks::{Event, SeedTree};
use brooks_bat::selection::{ExperimentEnv, SelectionError, StepResult};
use brooks_bat::training::Schedule;
use brooks_bat::{experiments, BankSpec, Bat, BatError};
use brooks_worlds::echo_vr::EchoInfo;
use brooks_worlds::experiment::ExperimentSpec;
use numpy::PyArray1;
use pyo3::exceptions::{PyFileNotFoundError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::Path;
use std::sync::Mutex;

/// The bat's observation: the SEN's 100 features (both ears' 50 envelope bins).
pub const OBSERVATION_LEN: usize = 100;

/// The names `spec=` accepts besides a path: the paper's batteries.
#[pyfunction]
pub fn embedded_experiments() -> Vec<&'static str> {
    experiments::PAPER_BATTERIES.iter().map(|(name, _)| *name).collect()
}

/// An experiment spec: a TOML file, or the name of an embedded experiment.
pub fn resolve_spec(spec: &str) -> PyResult<ExperimentSpec> {
    if Path::new(spec).is_file() {
        return experiments::load(Path::new(spec)).map_err(errors::bat);
    }
    if embedded_experiments().contains(&spec) {
        return experiments::embedded(spec).map_err(errors::bat);
    }
    Err(PyFileNotFoundError::new_err(format!(
        "{spec}: no such experiment spec file, and not an embedded experiment ({})",
        embedded_experiments().join(", ")
    )))
}

/// The procedural bank (shared by every env of the process) or a bank on disk.
pub fn open_bank(
    bat: &Bat,
    bank: &str,
    bank_seed: u64,
) -> PyResult<std::sync::Arc<brooks_worlds::echo_bank::EchoBank>> {
    let spec: BankSpec = bank
        .parse()
        .map_err(|e| PyValueError::new_err(format!("bank `{bank}`: {e}")))?;
    spec.open(&bat.catalog.classes, bank_seed).map_err(errors::bat)
}

/// The seed of episode `k` of the stream a `reset(seed=base)` started: `base` itself for the
/// seeded episode (so that it is the episode a trace header's seed names), then children of it.
pub fn stream_seed(base: u64, k: u64) -> u64 {
    if k == 0 {
        base
    } else {
        SeedTree::new(base).child("gymnasium-reset").index(k).value()
    }
}

/// One environment with its seed stream and its episode's running totals.
pub struct Slot {
    pub env: ExperimentEnv,
    base_seed: Option<u64>,
    episode_in_stream: u64,
    pub episode_return: f64,
    pub episode_length: u64,
}

impl Slot {
    pub fn new(env: ExperimentEnv) -> Self {
        Self {
            env,
            base_seed: None,
            episode_in_stream: 0,
            episode_return: 0.0,
            episode_length: 0,
        }
    }

    /// Start an episode: from `seed`, or from the stream's next seed.
    pub fn reset(&mut self, seed: Option<u64>) -> Result<EchoInfo, SelectionError> {
        let seed = match (seed, self.base_seed) {
            (Some(s), _) => {
                (self.base_seed, self.episode_in_stream) = (Some(s), 0);
                s
            }
            (None, Some(base)) => {
                self.episode_in_stream += 1;
                stream_seed(base, self.episode_in_stream)
            }
            (None, None) => {
                return Err(SelectionError::World(
                    "the first reset of an environment needs a seed (the Python classes draw one)".into(),
                ))
            }
        };
        (self.episode_return, self.episode_length) = (0.0, 0);
        self.env.reset(seed)
    }

    pub fn step(&mut self, action: usize) -> Result<StepResult, SelectionError> {
        let r = self.env.step(action)?;
        self.count(&r);
        Ok(r)
    }

    /// [`Slot::step`] up to its perception ([`ExperimentEnv::act`]): the vector env senses
    /// its slots' stimuli together ([`ExperimentEnv::perceive_all`]).
    pub fn act(&mut self, action: usize) -> Result<StepResult, SelectionError> {
        let r = self.env.act(action)?;
        self.count(&r);
        Ok(r)
    }

    fn count(&mut self, r: &StepResult) {
        self.episode_return += r.reward;
        self.episode_length += 1;
    }
}

/// Build the env of `gymnasium.make`: an experiment spec, or (no spec) the SEN's curriculum.
pub fn build(spec: Option<&str>, schedule: Option<&str>, bank: &str, bank_seed: u64) -> PyResult<ExperimentEnv> {
    let bat = Bat::reference().map_err(errors::bat)?;
    let bank = open_bank(&bat, bank, bank_seed)?;
    match spec {
        Some(spec) => ExperimentEnv::experiment(&bat, &resolve_spec(spec)?, bank),
        None => {
            let schedule = match schedule {
                Some(path) => Schedule::load(Path::new(path)),
                None => Schedule::embedded(),
            }
            .map_err(errors::bat)?;
            ExperimentEnv::curriculum(&bat, &schedule, bank)
        }
    }
    .and_then(|env| check_observation_len(&env).map(|()| env))
    .map_err(errors::bat)
}

/// A Gymnasium `Discrete` action as a loop index: what `Discrete.contains` accepts (Python
/// and numpy integers), checked against the loops. Refused with `InvalidAction`.
pub fn action_of(action: &Bound<'_, PyAny>, loop_names: &[String]) -> PyResult<usize> {
    let loops = format!("0..{} ({})", loop_names.len(), loop_names.join(", "));
    let value: i64 = action.extract().map_err(|_| {
        let kind = action
            .get_type()
            .name()
            .map(|n| n.to_string())
            .unwrap_or_else(|_| "?".into());
        errors::invalid_action(format!(
            "an action is a loop index, an integer in {loops}; got {kind} {}",
            action.repr().map(|r| r.to_string()).unwrap_or_default()
        ))
    })?;
    usize::try_from(value)
        .ok()
        .filter(|a| *a < loop_names.len())
        .ok_or_else(|| errors::invalid_action(format!("action {value} is not a loop: the actions are {loops}")))
}

pub fn event_name(event: &Event) -> &'static str {
    match event {
        Event::Nothing => "nothing",
        Event::Capture { .. } => "capture",
        Event::Collision { .. } => "collision",
        Event::Contact { .. } => "contact",
        Event::Boundary { .. } => "boundary",
        Event::TimeLimit => "time_limit",
    }
}

/// What `info` holds after a reset or a step — one place for the fields; the single env
/// makes a dict of it, the vector env stacks the rows.
pub struct InfoRow<'a> {
    /// x m, y m, heading rad.
    pub pose: (f64, f64, f64),
    pub event: &'static str,
    pub captures: u32,
    pub phase: &'a str,
    /// The loop that drove, after a step.
    pub driver: Option<&'a str>,
    /// At an episode's last step: the outcome label, the return and the length.
    pub end: Option<(&'static str, f64, u64)>,
}

impl<'a> InfoRow<'a> {
    pub fn of(slot: &'a Slot, info: &EchoInfo, step: Option<&StepResult>) -> Self {
        let pose = info.pose;
        Self {
            pose: (pose.position.x, pose.position.y, pose.heading_rad),
            event: event_name(&info.event),
            captures: info.level,
            phase: slot.env.phase(),
            driver: step.map(|r| slot.env.loop_names()[r.driver].as_str()),
            end: step
                .and_then(|r| r.label.as_ref())
                .map(|label| (label.name(), slot.episode_return, slot.episode_length)),
        }
    }

    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("pose", self.pose)?;
        d.set_item("event", self.event)?;
        d.set_item("captures", self.captures)?;
        d.set_item("phase", self.phase)?;
        if let Some(driver) = self.driver {
            d.set_item("driver", driver)?;
        }
        if let Some((outcome, episode_return, episode_length)) = self.end {
            d.set_item("outcome", outcome)?;
            d.set_item("episode_return", episode_return)?;
            d.set_item("episode_length", episode_length)?;
        }
        Ok(d)
    }
}

/// One environment. Observations are new float32 arrays of [`OBSERVATION_LEN`] values.
#[pyclass(module = "brooks._brooks")]
pub struct Env {
    slot: Mutex<Slot>,
    loop_names: Vec<String>,
    phase_names: Vec<String>,
}

impl Env {
    fn with_slot<T>(&self, what: &str, f: impl FnOnce(&mut Slot) -> PyResult<T>) -> PyResult<T> {
        errors::with_locked(what, &self.slot, f)
    }
}

#[pymethods]
impl Env {
    /// `spec`: an experiment TOML or an embedded experiment's name; without it, the SEN's
    /// curriculum (`schedule`, default the embedded faithful one) starting in `phase`.
    #[new]
    #[pyo3(signature = (spec=None, *, schedule=None, phase=None, bank="procedural", bank_seed=1))]
    fn new(
        py: Python<'_>,
        spec: Option<String>,
        schedule: Option<String>,
        phase: Option<String>,
        bank: &str,
        bank_seed: u64,
    ) -> PyResult<Self> {
        guarded("making an environment", || {
            let bank = bank.to_owned();
            let mut env = py.detach(|| build(spec.as_deref(), schedule.as_deref(), &bank, bank_seed))?;
            if let Some(phase) = &phase {
                env.set_phase(phase).map_err(errors::selection)?;
            }
            Ok(Self {
                loop_names: env.loop_names().to_vec(),
                phase_names: env.phase_names().iter().map(|s| s.to_string()).collect(),
                slot: Mutex::new(Slot::new(env)),
            })
        })
    }

    #[getter]
    fn loop_names(&self) -> Vec<String> {
        self.loop_names.clone()
    }

    #[getter]
    fn phase_names(&self) -> Vec<String> {
        self.phase_names.clone()
    }

    #[getter]
    fn phase(&self) -> PyResult<String> {
        self.with_slot("phase", |slot| Ok(slot.env.phase().to_owned()))
    }

    /// Move to `phase`: the next reset starts an episode of it.
    fn set_phase(&self, phase: &str) -> PyResult<()> {
        self.with_slot("set_phase", |slot| slot.env.set_phase(phase).map_err(errors::selection))
    }

    /// Start an episode (in `phase`, if given): `seed` is the episode's seed, as a trace
    /// header names it; `None` continues the stream of the last seeded reset.
    #[pyo3(signature = (seed=None, phase=None))]
    fn reset<'py>(
        &self,
        py: Python<'py>,
        seed: Option<u64>,
        phase: Option<String>,
    ) -> PyResult<(Bound<'py, PyArray1<f32>>, Bound<'py, PyDict>)> {
        self.with_slot("reset", |slot| {
            if let Some(phase) = &phase {
                slot.env.set_phase(phase).map_err(errors::selection)?;
            }
            let info = py.detach(|| slot.reset(seed)).map_err(errors::selection)?;
            let observation = observation(py, slot)?;
            Ok((observation, InfoRow::of(slot, &info, None).to_dict(py)?))
        })
    }

    /// One step with loop `action` driving: (observation, reward, terminated, truncated, info).
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &self,
        py: Python<'py>,
        action: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyArray1<f32>>, f64, bool, bool, Bound<'py, PyDict>)> {
        let action = action_of(action, &self.loop_names)?;
        self.with_slot("step", |slot| {
            let r = py.detach(|| slot.step(action)).map_err(errors::selection)?;
            let observation = observation(py, slot)?;
            let info = InfoRow::of(slot, &r.info, Some(&r)).to_dict(py)?;
            Ok((observation, r.reward, r.terminated, r.truncated, info))
        })
    }
}

fn observation<'py>(py: Python<'py>, slot: &Slot) -> PyResult<Bound<'py, PyArray1<f32>>> {
    let mut features = [0.0f32; OBSERVATION_LEN];
    slot.env.write_observation(&mut features).map_err(errors::selection)?;
    Ok(PyArray1::from_slice(py, &features))
}

/// Every environment's observation has the 100 features the spaces declare.
fn check_observation_len(env: &ExperimentEnv) -> Result<(), BatError> {
    match env.observation_len() {
        OBSERVATION_LEN => Ok(()),
        n => Err(BatError::Invalid(format!(
            "this agent's percept has {n} features; the Python environments read {OBSERVATION_LEN}"
        ))),
    }
}
