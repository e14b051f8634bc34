//! `VectorEnv`: N environments stepped together on every core with the GIL released,
//! autoresetting in Gymnasium's next-step mode: the step after an episode's last one resets
//! that environment (its action is ignored; reward 0, neither flag). Sub-environment `i` is
//! the single `Env` reset with the same seeds: `reset(seed=s)` gives it `s + i`, and later
//! resets continue its own seed stream ([`crate::env::stream_seed`]).
//!
//! The environments are split into one run per thread ([`crate::crew`]): the caller steps the
//! first run, a worker each of the others, always the same one. Within a run, the
//! environments act, then one cochlea senses all their stimuli, side by side in its SIMD lanes
//! ([`brooks_bat::selection::ExperimentEnv::perceive_all`]): the observations of single
//! environments, sooner.

use crate::crew::{Crew, Job};
use crate::env::{self, action_of, InfoRow, Slot, OBSERVATION_LEN};
use crate::errors::{self, guarded};
use brooks_bat::selection::{ExperimentEnv, SelectionError, StepResult};
use brooks_worlds::cochlea::Cochlea;
use brooks_worlds::echo_vr::EchoInfo;
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::ops::Range;
use std::sync::{Arc, Mutex, MutexGuard};

/// What one sub-environment did in a vector step.
enum Outcome {
    Reset(EchoInfo),
    Step(StepResult),
}

/// The environments one thread (the caller or a worker) owns, with their state between steps.
struct Chunk {
    slots: Vec<Slot>,
    /// Whether each episode ended at the last step (the next step resets it).
    ended: Vec<bool>,
    /// The observations, row by row, copied out under the GIL.
    observations: Vec<f32>,
    outcomes: Vec<Option<Outcome>>,
    /// Senses the run's new stimuli together, side by side in its SIMD lanes: the
    /// same observations as each environment's own cochlea (`worlds/tests/batch_env.rs`).
    cochlea: Cochlea,
}

impl Chunk {
    fn new(slots: Vec<Slot>) -> Self {
        let n = slots.len();
        Self {
            ended: vec![false; n],
            observations: vec![0.0; n * OBSERVATION_LEN],
            outcomes: (0..n).map(|_| None).collect(),
            cochlea: Cochlea::default(),
            slots,
        }
    }

    fn reset(&mut self, seeds: &[Option<u64>]) -> Result<(), SelectionError> {
        let rows = self.observations.chunks_mut(OBSERVATION_LEN);
        for (((slot, row), outcome), seed) in self.slots.iter_mut().zip(rows).zip(&mut self.outcomes).zip(seeds) {
            *outcome = Some(Outcome::Reset(slot.reset(*seed)?));
            slot.env.write_observation(row)?;
        }
        self.ended.iter_mut().for_each(|e| *e = false);
        Ok(())
    }

    fn step(&mut self, actions: &[usize]) -> Result<(), SelectionError> {
        // Each environment acts (or resets, after an end); then the stimuli of those that
        // acted are sensed together; then the observations are copied out.
        let each = self.slots.iter_mut().zip(&mut self.outcomes).zip(&mut self.ended);
        for (((slot, outcome), ended), action) in each.zip(actions) {
            *outcome = Some(if *ended {
                *ended = false;
                Outcome::Reset(slot.reset(None)?)
            } else {
                let r = slot.act(*action)?;
                *ended = r.terminated || r.truncated;
                Outcome::Step(r)
            });
        }
        ExperimentEnv::perceive_all(&mut self.cochlea, self.slots.iter_mut().map(|s| &mut s.env));
        let rows = self.observations.chunks_mut(OBSERVATION_LEN);
        for (slot, row) in self.slots.iter().zip(rows) {
            slot.env.write_observation(row)?;
        }
        Ok(())
    }
}

/// Reset each environment of a run with its seed.
struct ResetJob(Vec<Option<u64>>);

impl Job<Chunk> for ResetJob {
    fn run(&self, chunk: &mut Chunk, range: Range<usize>) -> Result<(), String> {
        chunk.reset(&self.0[range]).map_err(|e| e.to_string())
    }
}

/// Step each environment of a run with its action (checked), or reset it after an end.
struct StepJob(Vec<usize>);

impl Job<Chunk> for StepJob {
    fn run(&self, chunk: &mut Chunk, range: Range<usize>) -> Result<(), String> {
        chunk.step(&self.0[range]).map_err(|e| e.to_string())
    }
}

struct Inner {
    crew: Crew<Chunk>,
    num_envs: usize,
    /// An error in the middle of a step left some environments stepped and some not.
    broken: bool,
    /// Whether every environment has been reset (a step before is refused before any moves).
    started: bool,
}

impl Inner {
    /// Run `job` on every run of environments, the GIL released. An error may come after
    /// some environments moved: a step's leaves the vector env broken; a reset's leaves it
    /// needing a reset (which restores every environment).
    fn run(&mut self, py: Python<'_>, job: Arc<dyn Job<Chunk>>, resetting: bool) -> PyResult<()> {
        let result = py.detach(|| self.crew.run(job));
        if result.is_err() {
            if resetting {
                self.started = false;
            } else {
                self.broken = true;
            }
        }
        result.map_err(PyRuntimeError::new_err)
    }

    fn chunks(&self) -> PyResult<Vec<MutexGuard<'_, Chunk>>> {
        self.crew.members().map_err(|_| errors::broken())
    }
}

#[pyclass(module = "brooks._brooks")]
pub struct VectorEnv {
    inner: Mutex<Inner>,
    loop_names: Vec<String>,
}

impl VectorEnv {
    fn with_inner<T>(&self, what: &str, f: impl FnOnce(&mut Inner) -> PyResult<T>) -> PyResult<T> {
        errors::with_locked(what, &self.inner, |inner| {
            if inner.broken {
                return Err(errors::broken());
            }
            f(inner)
        })
    }
}

#[pymethods]
impl VectorEnv {
    /// `threads`: the threads that step, the caller's included (default: one per core, at
    /// most one per environment).
    #[new]
    #[pyo3(signature = (num_envs, spec=None, *, schedule=None, phase=None, bank="procedural", bank_seed=1, threads=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        num_envs: usize,
        spec: Option<String>,
        schedule: Option<String>,
        phase: Option<String>,
        bank: &str,
        bank_seed: u64,
        threads: Option<usize>,
    ) -> PyResult<Self> {
        if num_envs == 0 {
            return Err(PyValueError::new_err("num_envs must be at least 1"));
        }
        if threads == Some(0) {
            return Err(PyValueError::new_err("threads must be at least 1"));
        }
        guarded("making a vector environment", || {
            let bank = bank.to_owned();
            let mut slots = py.detach(|| {
                (0..num_envs)
                    .map(|_| {
                        let mut env = env::build(spec.as_deref(), schedule.as_deref(), &bank, bank_seed)?;
                        if let Some(phase) = &phase {
                            env.set_phase(phase).map_err(errors::selection)?;
                        }
                        Ok(Slot::new(env))
                    })
                    .collect::<PyResult<Vec<_>>>()
            })?;
            let loop_names = slots[0].env.loop_names().to_vec();
            let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
            let workers = threads.unwrap_or(cores).min(num_envs);
            // As even runs as can be: the first `num_envs % workers` get one more.
            let (base, extra) = (num_envs / workers, num_envs % workers);
            let mut runs = Vec::with_capacity(workers);
            let mut start = 0;
            for w in 0..workers {
                let len = base + usize::from(w < extra);
                runs.push((Chunk::new(slots.drain(..len).collect()), start..start + len));
                start += len;
            }
            let crew = Crew::new(runs)
                .map_err(|e| PyRuntimeError::new_err(format!("cannot start the vector env's threads: {e}")))?;
            Ok(Self {
                inner: Mutex::new(Inner {
                    crew,
                    num_envs,
                    broken: false,
                    started: false,
                }),
                loop_names,
            })
        })
    }

    #[getter]
    fn loop_names(&self) -> Vec<String> {
        self.loop_names.clone()
    }

    /// Reset every sub-environment (`seeds[i]`, `None` to continue its stream) and write the
    /// observations into `out` (float32, num_envs × 100). Returns the infos.
    #[pyo3(signature = (seeds, out, phase=None))]
    fn reset<'py>(
        &self,
        py: Python<'py>,
        seeds: Vec<Option<u64>>,
        out: &Bound<'py, PyArray2<f32>>,
        phase: Option<String>,
    ) -> PyResult<Bound<'py, PyDict>> {
        self.with_inner("reset", |inner| {
            if seeds.len() != inner.num_envs {
                return Err(PyValueError::new_err(format!(
                    "{} seeds for {} environments",
                    seeds.len(),
                    inner.num_envs
                )));
            }
            if let Some(phase) = &phase {
                for chunk in inner.chunks()?.iter_mut() {
                    for slot in &mut chunk.slots {
                        slot.env.set_phase(phase).map_err(errors::selection)?;
                    }
                }
            }
            check_out(inner, out)?;
            inner.run(py, Arc::new(ResetJob(seeds)), true)?;
            inner.started = true;
            copy_out(inner, out)?;
            infos(py, inner)
        })
    }

    /// One step of every sub-environment with `actions[i]` (ignored where the last step
    /// ended an episode: that one resets). Observations go into `out`; returns
    /// (rewards, terminations, truncations, infos).
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
        out: &Bound<'py, PyArray2<f32>>,
    ) -> PyResult<(
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyDict>,
    )> {
        let actions: Vec<Bound<'py, PyAny>> = actions
            .try_iter()
            .map_err(|_| {
                errors::invalid_action("the actions of a vector step are a sequence, one per environment".into())
            })?
            .collect::<PyResult<_>>()?;
        self.with_inner("step", |inner| {
            if !inner.started {
                return Err(errors::selection(SelectionError::NotReset));
            }
            let n = inner.num_envs;
            if actions.len() != n {
                return Err(errors::invalid_action(format!(
                    "{} actions for {n} environments",
                    actions.len()
                )));
            }
            // Checked with the GIL held, before any environment moves.
            let ended: Vec<bool> = inner.chunks()?.iter().flat_map(|c| c.ended.clone()).collect();
            let actions: Vec<usize> = actions
                .iter()
                .zip(&ended)
                .map(|(a, ended)| if *ended { Ok(0) } else { action_of(a, &self.loop_names) })
                .collect::<PyResult<_>>()?;
            check_out(inner, out)?;
            inner.run(py, Arc::new(StepJob(actions)), false)?;
            copy_out(inner, out)?;
            let (mut rewards, mut terminated, mut truncated) = (Vec::new(), Vec::new(), Vec::new());
            for chunk in inner.chunks()?.iter() {
                for outcome in &chunk.outcomes {
                    let step = match outcome {
                        Some(Outcome::Step(r)) => Some(r),
                        _ => None,
                    };
                    rewards.push(step.map_or(0.0, |r| r.reward));
                    terminated.push(step.is_some_and(|r| r.terminated));
                    truncated.push(step.is_some_and(|r| r.truncated));
                }
            }
            Ok((
                PyArray1::from_vec(py, rewards),
                PyArray1::from_vec(py, terminated),
                PyArray1::from_vec(py, truncated),
                infos(py, inner)?,
            ))
        })
    }
}

/// Refuse an observation buffer that cannot take every observation, before anything moves.
fn check_out(inner: &Inner, out: &Bound<'_, PyArray2<f32>>) -> PyResult<()> {
    let mut out = out.try_readwrite()?;
    let slice = out.as_slice_mut()?;
    if slice.len() != inner.num_envs * OBSERVATION_LEN {
        return Err(PyValueError::new_err(format!(
            "the observation buffer holds {} values, the environments write {}",
            slice.len(),
            inner.num_envs * OBSERVATION_LEN
        )));
    }
    Ok(())
}

/// Copy the observations into `out`, which [`check_out`] accepted before the run.
fn copy_out(inner: &Inner, out: &Bound<'_, PyArray2<f32>>) -> PyResult<()> {
    let mut out = out.try_readwrite()?;
    let slice = out.as_slice_mut()?;
    let mut rows = slice.chunks_mut(OBSERVATION_LEN);
    for chunk in inner.chunks()?.iter() {
        // The chunk's rows first: `zip` stops on them without taking a row of `out` too much.
        for (source, row) in chunk.observations.chunks(OBSERVATION_LEN).zip(rows.by_ref()) {
            row.copy_from_slice(source);
        }
    }
    Ok(())
}

/// Gymnasium's vector infos: each key an array over the sub-environments, with a boolean
/// mask `_key` saying which hold a value. `pose` (x m, y m, heading rad), `event`, `captures`
/// and `phase` for all; `driver` where a step was taken; `outcome`, `episode_return` and
/// `episode_length` where an episode ended.
fn infos<'py>(py: Python<'py>, inner: &Inner) -> PyResult<Bound<'py, PyDict>> {
    let n = inner.num_envs;
    let mut pose = Vec::with_capacity(n * 3);
    let (event, phase, driver, outcome) = (
        PyList::empty(py),
        PyList::empty(py),
        PyList::empty(py),
        PyList::empty(py),
    );
    let (mut captures, mut returns, mut lengths) = (Vec::new(), Vec::new(), Vec::new());
    let (mut stepped, mut ended) = (Vec::new(), Vec::new());
    let chunks = inner.chunks()?;
    for (slot, o) in chunks.iter().flat_map(|c| c.slots.iter().zip(&c.outcomes)) {
        let row = match o {
            Some(Outcome::Reset(info)) => InfoRow::of(slot, info, None),
            Some(Outcome::Step(r)) => InfoRow::of(slot, &r.info, Some(r)),
            None => {
                return Err(errors::gymnasium_error(
                    "ResetNeeded",
                    "step() called before reset()".into(),
                ))
            }
        };
        pose.extend([row.pose.0, row.pose.1, row.pose.2]);
        event.append(row.event)?;
        phase.append(row.phase)?;
        captures.push(row.captures);
        stepped.push(row.driver.is_some());
        driver.append(row.driver)?;
        ended.push(row.end.is_some());
        outcome.append(row.end.map(|(label, _, _)| label))?;
        returns.push(row.end.map_or(0.0, |(_, r, _)| r));
        lengths.push(row.end.map_or(0, |(_, _, l)| l));
    }
    let d = PyDict::new(py);
    let all = PyArray1::from_vec(py, vec![true; n]);
    let pose = PyArray1::from_vec(py, pose).reshape([n, 3])?;
    d.set_item("pose", pose)?;
    d.set_item("_pose", all.clone())?;
    d.set_item("event", event)?;
    d.set_item("_event", all.clone())?;
    d.set_item("captures", PyArray1::from_vec(py, captures))?;
    d.set_item("_captures", all.clone())?;
    d.set_item("phase", phase)?;
    d.set_item("_phase", all)?;
    d.set_item("driver", driver)?;
    d.set_item("_driver", PyArray1::from_vec(py, stepped))?;
    let ended = PyArray1::from_vec(py, ended);
    d.set_item("outcome", outcome)?;
    d.set_item("_outcome", ended.clone())?;
    d.set_item("episode_return", PyArray1::from_vec(py, returns))?;
    d.set_item("_episode_return", ended.clone())?;
    d.set_item("episode_length", PyArray1::from_vec(py, lengths))?;
    d.set_item("_episode_length", ended)?;
    Ok(d)
}
