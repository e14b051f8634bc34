//! The policy file: a safetensors file whose metadata describes everything needed to use
//! the weights — observation, action (loop) names, architecture, the training spec and seed
//! — and a content hash over metadata and tensors. Loading checks all of it and refuses a
//! file that is truncated, altered, or for another shape, saying which.

use crate::network::{Architecture, Dense, Weights};
use safetensors::tensor::{Dtype, SafeTensors, TensorView};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::Path;
use thiserror::Error;

/// Format tag of version 1.
pub const FORMAT: &str = "brooks-sen/1";
/// The one safetensors metadata key; its value is a JSON object of all the fields below.
pub const METADATA_KEY: &str = "brooks";

#[derive(Debug, Error)]
pub enum PolicyError {
    #[error("{path}: {reason}")]
    Io { path: String, reason: String },
    #[error("not a readable safetensors file (truncated or not safetensors): {0}")]
    Container(String),
    #[error("metadata key `{0}` is missing")]
    Missing(&'static str),
    #[error("metadata key `{key}`: {reason}")]
    Metadata { key: &'static str, reason: String },
    #[error("tensor `{name}`: expected shape {expected:?} f32, found {found}")]
    Tensor {
        name: String,
        expected: Vec<usize>,
        found: String,
    },
    #[error("tensor `{name}` holds a non-finite value (NaN or infinite Q-values would follow)")]
    NonFinite { name: String },
    #[error("content hash mismatch: the file says {stored}, its content gives {computed} (altered file)")]
    Hash { stored: String, computed: String },
}

/// What a policy file says about itself.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PolicyMeta {
    pub architecture: Architecture,
    /// Loop names, in action order.
    pub actions: Vec<String>,
    /// How observations are formed (free text and numbers, JSON).
    pub observation: serde_json::Value,
    /// The training spec the weights came from (TOML text).
    pub training_spec: String,
    pub seed: u64,
    pub iterations: u64,
    /// Free-form notes (early-stop iteration, final average return, …).
    #[serde(default)]
    pub notes: BTreeMap<String, String>,
}

fn tensor_names(layer: usize) -> (String, String) {
    (format!("layer{layer}.weight"), format!("layer{layer}.bias"))
}

fn f32_bytes(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// sha256 over the metadata (sorted, without the hash) and every tensor (sorted by name:
/// name, shape, little-endian bytes).
fn content_hash(metadata: &BTreeMap<String, String>, tensors: &BTreeMap<String, (Vec<usize>, Vec<u8>)>) -> String {
    let mut h = Sha256::new();
    for (k, v) in metadata.iter().filter(|(k, _)| k.as_str() != "content_hash") {
        h.update((k.len() as u64).to_le_bytes());
        h.update(k.as_bytes());
        h.update((v.len() as u64).to_le_bytes());
        h.update(v.as_bytes());
    }
    for (name, (shape, bytes)) in tensors {
        h.update((name.len() as u64).to_le_bytes());
        h.update(name.as_bytes());
        for d in shape {
            h.update((*d as u64).to_le_bytes());
        }
        h.update(bytes);
    }
    let digest = h.finalize();
    format!(
        "sha256:{}",
        digest.iter().map(|b| format!("{b:02x}")).collect::<String>()
    )
}

fn metadata_of(meta: &PolicyMeta) -> Result<BTreeMap<String, String>, PolicyError> {
    let json =
        |key: &'static str, v: &dyn erased::Json| v.json().map_err(|reason| PolicyError::Metadata { key, reason });
    let mut m = BTreeMap::new();
    m.insert("format".to_string(), FORMAT.to_string());
    m.insert("architecture".to_string(), json("architecture", &meta.architecture)?);
    m.insert("actions".to_string(), json("actions", &meta.actions)?);
    m.insert("observation".to_string(), json("observation", &meta.observation)?);
    m.insert("training_spec".to_string(), meta.training_spec.clone());
    m.insert("seed".to_string(), meta.seed.to_string());
    m.insert("iterations".to_string(), meta.iterations.to_string());
    m.insert("notes".to_string(), json("notes", &meta.notes)?);
    Ok(m)
}

/// serde_json behind a small object-safe trait, so metadata entries can be listed uniformly.
mod erased {
    pub trait Json {
        fn json(&self) -> Result<String, String>;
    }
    impl<T: serde::Serialize> Json for T {
        fn json(&self) -> Result<String, String> {
            serde_json::to_string(self).map_err(|e| e.to_string())
        }
    }
}

/// The bytes of a policy file.
pub fn to_bytes(weights: &Weights, meta: &PolicyMeta) -> Result<Vec<u8>, PolicyError> {
    let mut tensors: BTreeMap<String, (Vec<usize>, Vec<u8>)> = BTreeMap::new();
    for (l, layer) in weights.layers.iter().enumerate() {
        let (w, b) = tensor_names(l);
        tensors.insert(w, (vec![layer.inputs, layer.outputs], f32_bytes(&layer.w)));
        tensors.insert(b, (vec![layer.outputs], f32_bytes(&layer.b)));
    }
    let mut metadata = metadata_of(meta)?;
    metadata.insert("content_hash".to_string(), content_hash(&metadata, &tensors));
    let views: Vec<(String, TensorView<'_>)> = tensors
        .iter()
        .map(|(name, (shape, bytes))| {
            TensorView::new(Dtype::F32, shape.clone(), bytes)
                .map(|v| (name.clone(), v))
                .map_err(|e| PolicyError::Container(e.to_string()))
        })
        .collect::<Result<_, _>>()?;
    // safetensors keeps user metadata in a HashMap, whose order changes from process to
    // process; one key holding a sorted JSON object keeps the file's bytes reproducible.
    let sorted = serde_json::to_string(&metadata).map_err(|e| PolicyError::Container(e.to_string()))?;
    let outer = std::collections::HashMap::from([(METADATA_KEY.to_string(), sorted)]);
    safetensors::serialize(views, &Some(outer)).map_err(|e| PolicyError::Container(e.to_string()))
}

/// A tensor as read: its shape, its bytes (for the hash) and its values.
type ReadTensor = (Vec<usize>, Vec<u8>, Vec<f32>);

/// Parse and check a policy file's bytes.
pub fn from_bytes(bytes: &[u8]) -> Result<(Weights, PolicyMeta), PolicyError> {
    from_bytes_checked(bytes).map(|(weights, meta, _)| (weights, meta))
}

/// The content hash of a policy file's bytes, once the whole file has been checked: what
/// results and shards name a policy by.
pub fn checked_hash(bytes: &[u8]) -> Result<String, PolicyError> {
    from_bytes_checked(bytes).map(|(_, _, hash)| hash)
}

/// Parse and check a policy file's bytes; the third value is its verified content hash.
pub fn from_bytes_checked(bytes: &[u8]) -> Result<(Weights, PolicyMeta, String), PolicyError> {
    let (_, header) = SafeTensors::read_metadata(bytes).map_err(|e| PolicyError::Container(e.to_string()))?;
    let file = SafeTensors::deserialize(bytes).map_err(|e| PolicyError::Container(e.to_string()))?;
    let outer = header.metadata().clone().unwrap_or_default();
    let inner = outer.get(METADATA_KEY).ok_or(PolicyError::Missing(METADATA_KEY))?;
    let metadata: BTreeMap<String, String> = serde_json::from_str(inner).map_err(|e| PolicyError::Metadata {
        key: METADATA_KEY,
        reason: e.to_string(),
    })?;
    let get = |key: &'static str| metadata.get(key).ok_or(PolicyError::Missing(key));
    let parse = |key: &'static str| -> Result<serde_json::Value, PolicyError> {
        serde_json::from_str(get(key)?).map_err(|e| PolicyError::Metadata {
            key,
            reason: e.to_string(),
        })
    };
    if get("format")? != FORMAT {
        return Err(PolicyError::Metadata {
            key: "format",
            reason: format!("`{}` is not {FORMAT}", get("format")?),
        });
    }
    let architecture: Architecture =
        serde_json::from_value(parse("architecture")?).map_err(|e| PolicyError::Metadata {
            key: "architecture",
            reason: e.to_string(),
        })?;
    let actions: Vec<String> = serde_json::from_value(parse("actions")?).map_err(|e| PolicyError::Metadata {
        key: "actions",
        reason: e.to_string(),
    })?;
    if actions.len() != architecture.actions {
        return Err(PolicyError::Metadata {
            key: "actions",
            reason: format!("{} names for {} outputs", actions.len(), architecture.actions),
        });
    }
    let number = |key: &'static str| -> Result<u64, PolicyError> {
        get(key)?.parse().map_err(|_| PolicyError::Metadata {
            key,
            reason: "not an unsigned integer".into(),
        })
    };
    let notes: BTreeMap<String, String> =
        serde_json::from_value(parse("notes")?).map_err(|e| PolicyError::Metadata {
            key: "notes",
            reason: e.to_string(),
        })?;
    let meta = PolicyMeta {
        architecture: architecture.clone(),
        actions,
        observation: parse("observation")?,
        training_spec: get("training_spec")?.clone(),
        seed: number("seed")?,
        iterations: number("iterations")?,
        notes,
    };
    let mut tensors: BTreeMap<String, (Vec<usize>, Vec<u8>)> = BTreeMap::new();
    let mut layers = Vec::new();
    let read = |name: &str, shape: Vec<usize>| -> Result<ReadTensor, PolicyError> {
        let t = file.tensor(name).map_err(|_| PolicyError::Tensor {
            name: name.to_string(),
            expected: shape.clone(),
            found: "nothing".into(),
        })?;
        if t.dtype() != Dtype::F32 || t.shape() != shape.as_slice() {
            return Err(PolicyError::Tensor {
                name: name.to_string(),
                expected: shape,
                found: format!("{:?} {:?}", t.shape(), t.dtype()),
            });
        }
        let bytes = t.data().to_vec();
        let values = bytes
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        Ok((shape, bytes, values))
    };
    for (l, (inputs, outputs)) in architecture.layer_shapes().into_iter().enumerate() {
        let (wn, bn) = tensor_names(l);
        let (ws, wb, w) = read(&wn, vec![inputs, outputs])?;
        let (bs, bb, b) = read(&bn, vec![outputs])?;
        for (name, values) in [(&wn, &w), (&bn, &b)] {
            if !values.iter().all(|v| v.is_finite()) {
                return Err(PolicyError::NonFinite { name: name.clone() });
            }
        }
        tensors.insert(wn, (ws, wb));
        tensors.insert(bn, (bs, bb));
        layers.push(Dense { inputs, outputs, w, b });
    }
    if file.len() != tensors.len() {
        return Err(PolicyError::Tensor {
            name: "(file)".into(),
            expected: vec![tensors.len()],
            found: format!("{} tensors", file.len()),
        });
    }
    let stored = get("content_hash")?.clone();
    let computed = content_hash(&metadata, &tensors);
    if stored != computed {
        return Err(PolicyError::Hash { stored, computed });
    }
    Ok((Weights { architecture, layers }, meta, stored))
}

/// Write a policy file atomically (temporary file, fsync, rename).
pub fn save(path: &Path, weights: &Weights, meta: &PolicyMeta) -> Result<(), PolicyError> {
    let bytes = to_bytes(weights, meta)?;
    crate::checkpoint::write_atomically(path, &bytes).map_err(|e| PolicyError::Io {
        path: path.display().to_string(),
        reason: e.to_string(),
    })
}

/// Read and check a policy file.
pub fn load(path: &Path) -> Result<(Weights, PolicyMeta), PolicyError> {
    let bytes = std::fs::read(path).map_err(|e| PolicyError::Io {
        path: path.display().to_string(),
        reason: e.to_string(),
    })?;
    from_bytes(&bytes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use brooks::SeedTree;

    fn sample() -> (Weights, PolicyMeta) {
        let architecture = Architecture::faithful();
        let weights = Weights::initial(&architecture, SeedTree::new(1));
        let meta = PolicyMeta {
            architecture,
            actions: vec!["avoid".into(), "approach".into()],
            observation: serde_json::json!({ "features": 100 }),
            training_spec: "name = \"t\"\n".into(),
            seed: 1,
            iterations: 20_000,
            notes: BTreeMap::new(),
        };
        (weights, meta)
    }

    #[test]
    fn a_policy_round_trips() {
        let (w, m) = sample();
        let bytes = to_bytes(&w, &m).unwrap();
        let (w2, m2) = from_bytes(&bytes).unwrap();
        assert_eq!((&w, &m), (&w2, &m2));
        let hash = checked_hash(&bytes).unwrap();
        assert!(hash.starts_with("sha256:") && hash.len() == 71, "{hash}");
        let mut w3 = w2.clone();
        w3.layers[0].b[0] += 1.0;
        assert_ne!(checked_hash(&to_bytes(&w3, &m2).unwrap()).unwrap(), hash);
        // A non-finite weight is refused even when the hash is consistent with it.
        w3.layers[1].w[0] = f32::NAN;
        assert!(matches!(
            from_bytes(&to_bytes(&w3, &m2).unwrap()),
            Err(PolicyError::NonFinite { .. })
        ));
    }

    #[test]
    fn truncated_altered_and_reshaped_files_are_refused() {
        let (w, m) = sample();
        let bytes = to_bytes(&w, &m).unwrap();
        assert!(matches!(
            from_bytes(&bytes[..bytes.len() - 10]),
            Err(PolicyError::Container(_))
        ));
        assert!(matches!(from_bytes(b"not a policy"), Err(PolicyError::Container(_))));
        // Flip one weight bit: the hash catches it.
        let mut altered = bytes.clone();
        let last = altered.len() - 1;
        altered[last] ^= 0x01;
        assert!(
            matches!(from_bytes(&altered), Err(PolicyError::Hash { .. })),
            "{:?}",
            from_bytes(&altered).err()
        );
        // Another architecture with the same tensors: refused on shape.
        let mut other = m.clone();
        other.architecture.hidden[0] = 64;
        let bytes = to_bytes(&w, &other).unwrap();
        let err = from_bytes(&bytes).unwrap_err().to_string();
        assert!(err.contains("layer0.weight") && err.contains("[100, 64]"), "{err}");
    }
}
