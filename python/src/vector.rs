//! `VectorEnv`: N environments stepped together on every core (rayon) with the GIL released,
//! autoresetting in Gymnasium's next-step mode: the step after an episode's last one resets
//! that environment (its action is ignored; reward 0, neither flag). Sub-environment `i` is
//! the single `Env` reset with the same seeds: `reset(seed=s)` gives it `s + i`, and later
//! resets continue its own seed stream ([`crate::env::stream_seed`]).

use crate::env::{self, action_of, InfoRow, Slot, OBSERVATION_LEN};
use crate::errors::{self, guarded};
use brooks_bat::selection::{SelectionError, StepResult};
use brooks_worlds::echo_vr::EchoInfo;
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rayon::prelude::*;
use std::sync::Mutex;

/// What one sub-environment did in a vector step.
enum Outcome {
    Reset(EchoInfo),
    Step(StepResult),
}

struct Inner {
    slots: Vec<Slot>,
    /// An error in the middle of a step left some environments stepped and some not.
    broken: bool,
    /// Whether every environment has been reset (a step before is refused before any moves).
    started: bool,
    /// Whether each sub-environment's episode ended at the last step (next step resets it).
    ended: Vec<bool>,
    /// The observations, row by row, written by the workers and copied out under the GIL.
    observations: Vec<f32>,
    outcomes: Vec<Option<Outcome>>,
}

#[pyclass(module = "brooks._brooks")]
pub struct VectorEnv {
    inner: Mutex<Inner>,
    loop_names: Vec<String>,
}

impl VectorEnv {
    fn with_inner<T>(&self, what: &str, f: impl FnOnce(&mut Inner) -> PyResult<T>) -> PyResult<T> {
        guarded(what, || {
            let mut inner = errors::lock(&self.inner)?;
            if inner.broken {
                return Err(errors::broken());
            }
            f(&mut inner)
        })
    }
}

#[pymethods]
impl VectorEnv {
    #[new]
    #[pyo3(signature = (num_envs, spec=None, *, schedule=None, phase=None, bank="procedural", bank_seed=1))]
    fn new(
        py: Python<'_>,
        num_envs: usize,
        spec: Option<String>,
        schedule: Option<String>,
        phase: Option<String>,
        bank: &str,
        bank_seed: u64,
    ) -> PyResult<Self> {
        if num_envs == 0 {
            return Err(PyValueError::new_err("num_envs must be at least 1"));
        }
        guarded("making a vector environment", || {
            let bank = bank.to_owned();
            let slots = py.detach(|| {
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
            Ok(Self {
                inner: Mutex::new(Inner {
                    broken: false,
                    started: false,
                    ended: vec![false; num_envs],
                    observations: vec![0.0; num_envs * OBSERVATION_LEN],
                    outcomes: (0..num_envs).map(|_| None).collect(),
                    slots,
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
            if seeds.len() != inner.slots.len() {
                return Err(PyValueError::new_err(format!(
                    "{} seeds for {} environments",
                    seeds.len(),
                    inner.slots.len()
                )));
            }
            if let Some(phase) = &phase {
                for slot in &mut inner.slots {
                    slot.env.set_phase(phase).map_err(errors::selection)?;
                }
            }
            let Inner {
                slots,
                observations,
                outcomes,
                ..
            } = inner;
            let reset = py.detach(|| {
                slots
                    .par_iter_mut()
                    .zip(observations.par_chunks_mut(OBSERVATION_LEN))
                    .zip(outcomes.par_iter_mut())
                    .zip(seeds.par_iter())
                    .try_for_each(|(((slot, row), outcome), seed)| {
                        let info = slot.reset(*seed)?;
                        slot.env.write_observation(row);
                        *outcome = Some(Outcome::Reset(info));
                        Ok::<(), SelectionError>(())
                    })
            });
            // A refused reset (a seedless first one) may have reset some environments.
            inner.broken = reset.is_err();
            reset.map_err(errors::selection)?;
            inner.started = true;
            inner.ended.iter_mut().for_each(|e| *e = false);
            copy_out(observations, out)?;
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
            let n = inner.slots.len();
            if actions.len() != n {
                return Err(errors::invalid_action(format!(
                    "{} actions for {n} environments",
                    actions.len()
                )));
            }
            // Checked with the GIL held, before any environment moves.
            let actions: Vec<usize> = actions
                .iter()
                .zip(&inner.ended)
                .map(|(a, ended)| if *ended { Ok(0) } else { action_of(a, &self.loop_names) })
                .collect::<PyResult<_>>()?;
            let Inner {
                slots,
                ended,
                observations,
                outcomes,
                ..
            } = inner;
            let stepped = py.detach(|| {
                slots
                    .par_iter_mut()
                    .zip(observations.par_chunks_mut(OBSERVATION_LEN))
                    .zip(outcomes.par_iter_mut())
                    .zip(ended.par_iter_mut())
                    .zip(actions.par_iter())
                    .try_for_each(|((((slot, row), outcome), ended), action)| {
                        *outcome = Some(if *ended {
                            *ended = false;
                            Outcome::Reset(slot.reset(None)?)
                        } else {
                            let r = slot.step(*action)?;
                            *ended = r.terminated || r.truncated;
                            Outcome::Step(r)
                        });
                        slot.env.write_observation(row);
                        Ok::<(), SelectionError>(())
                    })
            });
            // The actions were checked: an error here is the world's, after some stepped.
            inner.broken = stepped.is_err();
            stepped.map_err(errors::selection)?;
            copy_out(&inner.observations, out)?;
            let steps = || {
                inner
                    .outcomes
                    .iter()
                    .map(|o| match o {
                        Some(Outcome::Step(r)) => Some(r),
                        _ => None,
                    })
                    .collect::<Vec<_>>()
            };
            let rewards: Vec<f64> = steps().iter().map(|r| r.map_or(0.0, |r| r.reward)).collect();
            let terminated: Vec<bool> = steps().iter().map(|r| r.is_some_and(|r| r.terminated)).collect();
            let truncated: Vec<bool> = steps().iter().map(|r| r.is_some_and(|r| r.truncated)).collect();
            Ok((
                PyArray1::from_vec(py, rewards),
                PyArray1::from_vec(py, terminated),
                PyArray1::from_vec(py, truncated),
                infos(py, inner)?,
            ))
        })
    }
}

fn copy_out(observations: &[f32], out: &Bound<'_, PyArray2<f32>>) -> PyResult<()> {
    let mut out = out.try_readwrite()?;
    let slice = out.as_slice_mut()?;
    if slice.len() != observations.len() {
        return Err(PyValueError::new_err(format!(
            "the observation buffer holds {} values, the environments write {}",
            slice.len(),
            observations.len()
        )));
    }
    slice.copy_from_slice(observations);
    Ok(())
}

/// Gymnasium's vector infos: each key an array over the sub-environments, with a boolean
/// mask `_key` saying which hold a value. `pose` (x m, y m, heading rad), `event`, `captures`
/// and `phase` for all; `driver` where a step was taken; `outcome`, `episode_return` and
/// `episode_length` where an episode ended.
fn infos<'py>(py: Python<'py>, inner: &Inner) -> PyResult<Bound<'py, PyDict>> {
    let n = inner.slots.len();
    let mut pose = Vec::with_capacity(n * 3);
    let (event, phase, driver, outcome) = (
        PyList::empty(py),
        PyList::empty(py),
        PyList::empty(py),
        PyList::empty(py),
    );
    let (mut captures, mut returns, mut lengths) = (Vec::new(), Vec::new(), Vec::new());
    let (mut stepped, mut ended) = (Vec::new(), Vec::new());
    for (slot, o) in inner.slots.iter().zip(&inner.outcomes) {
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
