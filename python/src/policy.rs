//! Brooks policy files from Python: `Policy` flies one as a callable (the SEN's Q-values and
//! its greedy choice), `save_policy` writes weights trained in Python (Stable-Baselines3, any
//! framework) in the format `brooks run --policy` flies ([`brooks_sen::policy`]).

use crate::env::OBSERVATION_LEN;
use crate::errors::{self, guarded};
use brooks_bat::PolicySource;
use brooks_sen::network::{Architecture, Dense, Weights};
use brooks_sen::policy::PolicyMeta;
use brooks_sen::Sen;
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::{PyFileNotFoundError, PyValueError};
use pyo3::prelude::*;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Mutex;

/// A dense layer as Python sees it: (weight inputs × outputs, bias).
type PyLayer<'py> = (Bound<'py, PyArray2<f32>>, Bound<'py, PyArray1<f32>>);

/// A checked policy file (or `builtin:sen-default`, the committed default).
#[pyclass(module = "brooks._brooks")]
pub struct Policy {
    sen: Mutex<Sen>,
    #[pyo3(get)]
    source: String,
    #[pyo3(get)]
    hash: String,
    #[pyo3(get)]
    actions: Vec<String>,
}

#[pymethods]
impl Policy {
    #[new]
    fn new(source: String) -> PyResult<Self> {
        guarded("loading a policy", || {
            let parsed: PolicySource = source.parse().unwrap_or_else(|never| match never {});
            let policy = brooks_bat::Policy::load(&parsed).map_err(errors::bat)?;
            let inputs = policy.meta.architecture.inputs;
            if inputs != OBSERVATION_LEN {
                return Err(PyValueError::new_err(format!(
                    "{parsed}: the network takes {inputs} inputs; the bat's observation has {OBSERVATION_LEN}"
                )));
            }
            Ok(Self {
                actions: policy.meta.actions.clone(),
                hash: policy.hash,
                source: parsed.to_string(),
                sen: Mutex::new(policy.sen),
            })
        })
    }

    /// The network's layers as (weight inputs × outputs, bias) float32 arrays, the form
    /// `save_policy` takes.
    fn layers<'py>(&self, py: Python<'py>) -> PyResult<Vec<PyLayer<'py>>> {
        errors::with_locked("reading a policy's layers", &self.sen, |sen| {
            sen.weights()
                .layers
                .iter()
                .map(|l| {
                    let w = PyArray1::from_slice(py, &l.w).reshape([l.inputs, l.outputs])?;
                    Ok((w, PyArray1::from_slice(py, &l.b)))
                })
                .collect()
        })
    }

    /// The Q-value of each loop for one observation (100 float32 features).
    fn q_values<'py>(
        &self,
        py: Python<'py>,
        observation: PyReadonlyArray1<'py, f32>,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let features = observation.as_slice()?;
        if features.len() != OBSERVATION_LEN {
            return Err(PyValueError::new_err(format!(
                "an observation has {OBSERVATION_LEN} features, this one {}",
                features.len()
            )));
        }
        errors::with_locked("a policy's Q-values", &self.sen, |sen| {
            Ok(PyArray1::from_slice(py, sen.q_values(features)))
        })
    }
}

/// Write a policy file: `layers` are (weight, bias) pairs, weight inputs × outputs (y = x·W +
/// b), ReLU between the layers, the last layer one Q-value per loop in `actions`.
#[pyfunction]
#[pyo3(signature = (path, layers, actions, *, seed=0, iterations=0, training_spec=String::new(), notes=BTreeMap::new()))]
#[allow(clippy::too_many_arguments)]
pub fn save_policy(
    path: PathBuf,
    layers: Vec<(PyReadonlyArray2<'_, f32>, PyReadonlyArray1<'_, f32>)>,
    actions: Vec<String>,
    seed: u64,
    iterations: u64,
    training_spec: String,
    notes: BTreeMap<String, String>,
) -> PyResult<String> {
    let mut dense = Vec::with_capacity(layers.len());
    for (i, (w, b)) in layers.iter().enumerate() {
        let &[inputs, outputs] = w.shape() else {
            return Err(PyValueError::new_err(format!("layer {i}: the weight must be 2-D")));
        };
        let previous = dense.last().map_or(OBSERVATION_LEN, |d: &Dense| d.outputs);
        if inputs != previous {
            return Err(PyValueError::new_err(format!(
                "layer {i}: weight of shape ({inputs}, {outputs}) takes {inputs} inputs, but {previous} come in (weights are inputs × outputs; the observation has {OBSERVATION_LEN} features)"
            )));
        }
        if b.shape() != [outputs] {
            return Err(PyValueError::new_err(format!(
                "layer {i}: bias of shape {:?}, expected ({outputs},)",
                b.shape()
            )));
        }
        dense.push(Dense {
            inputs,
            outputs,
            w: w.as_array().iter().copied().collect(),
            b: b.as_array().iter().copied().collect(),
        });
    }
    let Some(head) = dense.last() else {
        return Err(PyValueError::new_err("a policy needs at least one layer"));
    };
    if head.outputs != actions.len() {
        return Err(PyValueError::new_err(format!(
            "the last layer gives {} Q-values, but there are {} actions ({})",
            head.outputs,
            actions.len(),
            actions.join(", ")
        )));
    }
    let architecture = Architecture {
        inputs: OBSERVATION_LEN,
        hidden: dense[..dense.len() - 1].iter().map(|d| d.outputs).collect(),
        actions: actions.len(),
        dueling: false,
    };
    let weights = Weights {
        architecture: architecture.clone(),
        layers: dense,
    };
    let meta = PolicyMeta {
        architecture,
        actions,
        observation: brooks_bat::policy::observation(),
        training_spec,
        seed,
        iterations,
        notes,
    };
    if let Some(folder) = path.parent().filter(|p| !p.as_os_str().is_empty() && !p.is_dir()) {
        return Err(PyFileNotFoundError::new_err(format!(
            "{}: no folder {} to write the policy into",
            path.display(),
            folder.display()
        )));
    }
    guarded("saving a policy", || {
        brooks_sen::policy::save(&path, &weights, &meta).map_err(|e| PyValueError::new_err(e.to_string()))?;
        // Read back through the loader `brooks run --policy` uses: its verified hash.
        let saved = brooks_bat::Policy::load(&PolicySource::File(path.clone())).map_err(errors::bat)?;
        Ok(saved.hash)
    })
}
