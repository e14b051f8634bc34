//! Rust errors as Python exceptions: Gymnasium's own for the environment contract
//! (`gymnasium.error.ResetNeeded`, `InvalidAction`), the built-in ones for files and values
//! (`FileNotFoundError`, `ValueError`), and `RuntimeError` for a Rust panic, which is caught
//! here so that it never unwinds into Python.

use brooks_bat::selection::SelectionError;
use brooks_bat::BatError;
use pyo3::exceptions::{PyFileNotFoundError, PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyType;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::{Mutex, MutexGuard, TryLockError};

/// An exception of `gymnasium.error` (the package depends on gymnasium).
pub fn gymnasium_error(name: &str, message: String) -> PyErr {
    Python::attach(|py| {
        let class = py
            .import("gymnasium.error")
            .and_then(|m| m.getattr(name))
            .and_then(|c| c.downcast_into::<PyType>().map_err(PyErr::from));
        match class {
            Ok(class) => PyErr::from_type(class, message),
            Err(e) => e,
        }
    })
}

/// `InvalidAction`, for an action that is not a loop index.
pub fn invalid_action(message: String) -> PyErr {
    gymnasium_error("InvalidAction", message)
}

pub fn selection(e: SelectionError) -> PyErr {
    match e {
        SelectionError::NotReset | SelectionError::EpisodeOver => gymnasium_error("ResetNeeded", e.to_string()),
        SelectionError::InvalidAction { .. } => invalid_action(e.to_string()),
        SelectionError::UnknownPhase(..) => PyValueError::new_err(e.to_string()),
        SelectionError::World(_) => PyRuntimeError::new_err(e.to_string()),
    }
}

/// A missing file anywhere in the error's causes is a `FileNotFoundError`, another I/O error
/// an `OSError`; everything else (a bad spec, key, policy or bank) a `ValueError`.
pub fn bat(e: BatError) -> PyErr {
    let mut cause: Option<&(dyn std::error::Error + 'static)> = Some(&e);
    while let Some(c) = cause {
        if let Some(io) = c.downcast_ref::<std::io::Error>() {
            return if io.kind() == std::io::ErrorKind::NotFound {
                PyFileNotFoundError::new_err(e.to_string())
            } else {
                PyOSError::new_err(e.to_string())
            };
        }
        cause = c.source();
    }
    PyValueError::new_err(e.to_string())
}

/// Run `f`, turning a panic into a `RuntimeError` that says it is a bug of Brooks.
pub fn guarded<T>(what: &str, f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(result) => result,
        Err(payload) => Err(PyRuntimeError::new_err(format!(
            "internal error in Brooks during {what} (a bug, please report it): {}",
            panic_reason(&*payload)
        ))),
    }
}

/// The state of an environment, for one caller at a time. It is never waited for: a
/// caller holding the GIL while waiting for a thread that waits for the GIL would deadlock.
pub fn lock<T>(state: &Mutex<T>) -> PyResult<MutexGuard<'_, T>> {
    state.try_lock().map_err(|e| match e {
        TryLockError::WouldBlock => PyRuntimeError::new_err(
            "this object is in use by another thread; a Brooks environment or policy serves one thread at a time",
        ),
        TryLockError::Poisoned(_) => broken(),
    })
}

/// What a panic said.
pub fn panic_reason(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into())
}

/// Run `f` on the state behind `state` ([`lock`]), under [`guarded`].
pub fn with_locked<S, T>(what: &str, state: &Mutex<S>, f: impl FnOnce(&mut S) -> PyResult<T>) -> PyResult<T> {
    guarded(what, || f(&mut *lock(state)?))
}

/// The error of an object (an environment, a policy) whose state an internal error left unknown.
pub fn broken() -> PyErr {
    PyRuntimeError::new_err("this object was left broken by an earlier internal error; make a new one")
}

/// A panic inside the guard, for the test that a panic reaches Python as a `RuntimeError`
/// (`python/tests/test_errors.py`): nothing else can make this crate panic on purpose.
#[pyfunction]
pub fn _panic_inside_brooks() -> PyResult<()> {
    guarded("a deliberate panic", || -> PyResult<()> {
        panic!("deliberate, for the test")
    })
}
