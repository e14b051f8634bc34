//! `run_battery`: a battery of an experiment flown in Rust on every core, by a Brooks policy
//! file, an arbiter of the registry, or a Python callable (observation → loop index), with
//! the rates `brooks run --json` prints ([`brooks_bat::battery::summary`]).

use crate::env::{action_of, open_bank, resolve_spec, OBSERVATION_LEN};
use crate::errors::{self, guarded};
use brooks::{Arbiter, ArbiterInput, BinauralEnvelope, Decision, Features, Reasons, Rng};
use brooks_bat::{ArbiterChoice, Bat, BatError, PolicySource};
use brooks_behaviors::EchoCues;
use numpy::PyArray1;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use std::borrow::Cow;
use std::panic::{catch_unwind, resume_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// The name a Python callable flies under, in traces and in the results.
const PYTHON_ARBITER: &str = "python";

/// The first error a callable raised, shared by the battery's workers.
type FirstError = Arc<Mutex<Option<PyErr>>>;

/// A Python callable as an arbiter: it gets the SEN's 100 features as a float32 array and
/// returns the loop that drives. Its first error is kept and cancels the battery (the decision
/// of that step, loop 0, belongs to an episode that is not reported).
struct CallableArbiter {
    callable: Py<PyAny>,
    features: Vec<f32>,
    /// The agent's loop names, for messages (filled at the first decision; fixed per agent).
    loop_names: Vec<String>,
    error: FirstError,
    cancel: Arc<AtomicBool>,
}

impl CallableArbiter {
    fn choose(&mut self, input: &ArbiterInput<'_, BinauralEnvelope, EchoCues>) -> PyResult<usize> {
        if input.percept.feature_len() != self.features.len() {
            return Err(PyValueError::new_err(format!(
                "the agent's percept has {} features; a Python policy reads {OBSERVATION_LEN}",
                input.percept.feature_len()
            )));
        }
        input.percept.write_features(&mut self.features);
        if self.loop_names.len() != input.loop_names.len() {
            self.loop_names = input.loop_names.iter().map(|n| n.to_string()).collect();
        }
        Python::attach(|py| {
            let observation = PyArray1::from_slice(py, &self.features);
            let action = self.callable.call1(py, (observation,))?;
            action_of(action.bind(py), &self.loop_names)
        })
    }
}

impl Arbiter<BinauralEnvelope, EchoCues> for CallableArbiter {
    fn decide(&mut self, input: &ArbiterInput<'_, BinauralEnvelope, EchoCues>, _rng: &mut Rng) -> Decision {
        if !self.cancel.load(Ordering::Relaxed) {
            match self.choose(input) {
                Ok(action) => return Decision::select(action, Reasons::rule(PYTHON_ARBITER)),
                Err(e) => {
                    if let Ok(mut first) = self.error.lock() {
                        first.get_or_insert(e);
                    }
                    self.cancel.store(true, Ordering::Relaxed);
                }
            }
        }
        Decision::select(0, Reasons::rule(PYTHON_ARBITER))
    }

    fn name(&self) -> Cow<'static, str> {
        Cow::Borrowed(PYTHON_ARBITER)
    }
}

/// Fly `spec` for `episodes` kept episodes from `seed`; returns `brooks run --json`'s object
/// as JSON text. One of `callable`, `policy` (a file or `builtin:sen-default`) or `arbiter`
/// (a registered name) chooses the arbiter; none means the spec's, else `rule`.
#[pyfunction]
#[pyo3(signature = (spec, *, episodes=None, seed=1, callable=None, policy=None, arbiter=None, bank="procedural", bank_seed=1))]
#[allow(clippy::too_many_arguments)]
pub fn run_battery(
    py: Python<'_>,
    spec: &str,
    episodes: Option<u64>,
    seed: u64,
    callable: Option<Py<PyAny>>,
    policy: Option<String>,
    arbiter: Option<String>,
    bank: &str,
    bank_seed: u64,
) -> PyResult<String> {
    guarded("a battery", || {
        let spec = resolve_spec(spec)?;
        let mut bat = Bat::reference().map_err(errors::bat)?;
        let error: FirstError = Arc::default();
        let cancel = Arc::new(AtomicBool::new(false));
        let name = if let Some(callable) = callable {
            if policy.is_some() || arbiter.is_some() {
                return Err(PyValueError::new_err(
                    "give one of a callable, a policy file or an arbiter name",
                ));
            }
            let shared = Arc::new(callable);
            let (first, cancel) = (error.clone(), cancel.clone());
            bat.arbiters
                .register(
                    PYTHON_ARBITER,
                    "a Python callable: observation → loop index",
                    move |_, _| {
                        let callable = Python::attach(|py| shared.clone_ref(py));
                        Ok(Box::new(CallableArbiter {
                            callable,
                            features: vec![0.0; OBSERVATION_LEN],
                            loop_names: Vec::new(),
                            error: first.clone(),
                            cancel: cancel.clone(),
                        }))
                    },
                )
                .map_err(|e| PyValueError::new_err(e.to_string()))?;
            Some(PYTHON_ARBITER.to_owned())
        } else {
            arbiter.or_else(|| spec.agent.arbiter.clone())
        };
        let policy = policy.map(|p| p.parse::<PolicySource>().unwrap_or_else(|never| match never {}));
        let choice = ArbiterChoice::new(&bat.arbiters, name.as_deref(), policy.as_ref()).map_err(errors::bat)?;
        let bank = open_bank(&bat, bank, bank_seed)?;
        let mut config = bat.battery_config(&spec, episodes.unwrap_or(spec.run.episodes), seed);
        config.cancel = Some(cancel.clone());
        let (report, interrupted) = py.detach(|| {
            // The battery runs on its own thread while this one answers Ctrl-C (Python's signal
            // handlers run on the main thread only), cancelling the battery on an interrupt.
            std::thread::scope(|scope| {
                let (done, finished) = mpsc::channel();
                let (bat, spec, choice, config) = (&bat, &spec, &choice, &config);
                scope.spawn(move || {
                    let result = catch_unwind(AssertUnwindSafe(|| bat.battery(spec, bank, choice, config)));
                    let _ = done.send(result);
                });
                let mut interrupted = None;
                loop {
                    match finished.recv_timeout(Duration::from_millis(100)) {
                        Ok(result) => break (result, interrupted),
                        Err(RecvTimeoutError::Timeout) if interrupted.is_none() => {
                            if let Err(e) = Python::attach(|py| py.check_signals()) {
                                interrupted = Some(e);
                                cancel.store(true, Ordering::Relaxed);
                            }
                        }
                        Err(RecvTimeoutError::Timeout) => {}
                        Err(RecvTimeoutError::Disconnected) => {
                            break (
                                Ok(Err(BatError::Invalid(
                                    "the battery's thread ended without a result".into(),
                                ))),
                                interrupted,
                            )
                        }
                    }
                }
            })
        });
        let report = report.unwrap_or_else(|panic| resume_unwind(panic));
        if let Some(e) = interrupted {
            return Err(e);
        }
        if let Some(e) = error.lock().ok().and_then(|mut e| e.take()) {
            return Err(e);
        }
        Ok(brooks_bat::battery::summary(&spec, &report.map_err(errors::bat)?).to_string())
    })
}
