//! `brooks._brooks`: the Rust half of the Python package. The Gymnasium classes in
//! `python/brooks/` hold these objects and keep Gymnasium's contract (spaces, seeding,
//! wrappers); everything that steps, labels or flies runs here, on `brooks-bat`'s public API.
//!
//! | module | holds |
//! | --- | --- |
//! | [`env`] | `Env`: one experiment (or the SEN's curriculum) stepped by loop choice |
//! | [`vector`] | `VectorEnv`: N of them stepped on every core with the GIL released |
//! | [`crew`] | the vector env's threads: each run of environments always on the same thread |
//! | [`battery`] | `run_battery`: a battery flown by a policy file, a named arbiter or a Python callable |
//! | [`policy`] | `Policy` (a policy file as a callable) and `save_policy` |
//! | [`errors`] | Rust errors as the Python exceptions Gymnasium users expect; no panic crosses |

mod battery;
mod crew;
mod env;
mod errors;
mod policy;
mod vector;

use pyo3::prelude::*;

#[pymodule]
fn _brooks(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<env::Env>()?;
    m.add_class::<vector::VectorEnv>()?;
    m.add_class::<policy::Policy>()?;
    m.add_function(wrap_pyfunction!(battery::run_battery, m)?)?;
    m.add_function(wrap_pyfunction!(policy::save_policy, m)?)?;
    m.add_function(wrap_pyfunction!(env::embedded_experiments, m)?)?;
    m.add_function(wrap_pyfunction!(errors::_panic_inside_brooks, m)?)?;
    m.add("OBSERVATION_LEN", env::OBSERVATION_LEN)?;
    Ok(())
}
