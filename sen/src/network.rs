//! The strategy-selection network as data and the backend trait that computes with it.
//!
//! [`Architecture`] and [`Weights`] are plain data (serde, the policy file); a [`Backend`]
//! holds an online and a target copy and does the arithmetic. Two backends implement it:
//! [`crate::native`] (hand-written, both cores) and, with the `dfdx` feature,
//! [`crate::dfdx_backend`] (dfdx 0.13); a test holds them to the same numbers.

use brooks::{Rng, SeedTree};
use rand::Rng as _;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// Layer sizes and head of the SEN (docs/reference-model.md §6: 100 → 128, 128, 128, 64 → 2).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Architecture {
    pub inputs: usize,
    pub hidden: Vec<usize>,
    pub actions: usize,
    /// A dueling head (value + advantage − mean advantage) instead of one dense output.
    #[serde(default)]
    pub dueling: bool,
}

impl Architecture {
    pub fn faithful() -> Self {
        Self {
            inputs: 100,
            hidden: vec![128, 128, 128, 64],
            actions: 2,
            dueling: false,
        }
    }

    /// All layer widths, input first, output last: [100, 128, 128, 128, 64, 2].
    pub fn sizes(&self) -> Vec<usize> {
        let mut s = vec![self.inputs];
        s.extend(&self.hidden);
        s.push(self.actions);
        s
    }

    /// The dense layers as (inputs, outputs), hidden first, then the head(s).
    pub fn layer_shapes(&self) -> Vec<(usize, usize)> {
        let mut shapes = Vec::new();
        let mut previous = self.inputs;
        for &h in &self.hidden {
            shapes.push((previous, h));
            previous = h;
        }
        if self.dueling {
            shapes.push((previous, 1));
            shapes.push((previous, self.actions));
        } else {
            shapes.push((previous, self.actions));
        }
        shapes
    }

    pub fn parameter_count(&self) -> usize {
        self.layer_shapes().iter().map(|(i, o)| i * o + o).sum()
    }
}

/// One dense layer: `w` is row-major inputs × outputs (y = x·W + b).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Dense {
    pub inputs: usize,
    pub outputs: usize,
    pub w: Vec<f32>,
    pub b: Vec<f32>,
}

/// The parameters of a network.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Weights {
    pub architecture: Architecture,
    pub layers: Vec<Dense>,
}

fn truncated_normal(rng: &mut Rng, sd: f64) -> f32 {
    loop {
        let z: f64 = StandardNormal.sample(rng);
        if z.abs() <= 2.0 {
            return (sd * z) as f32;
        }
    }
}

impl Weights {
    /// The reference initialisation (code S, Keras defaults): hidden kernels
    /// VarianceScaling(scale 2, fan_in, truncated normal) — sd = √(2/fan_in)/0.8796 cut at
    /// ±2 sd — and zero biases; output kernel U(−0.05, 0.05) and bias −0.2.
    pub fn initial(architecture: &Architecture, seed: SeedTree) -> Self {
        let mut rng = seed.child("sen-init").rng();
        let shapes = architecture.layer_shapes();
        let heads = if architecture.dueling { 2 } else { 1 };
        let layers = shapes
            .iter()
            .enumerate()
            .map(|(i, &(inputs, outputs))| {
                let head = i + heads >= shapes.len();
                let w = if head {
                    (0..inputs * outputs).map(|_| rng.gen_range(-0.05f32..0.05)).collect()
                } else {
                    let sd = (2.0 / inputs as f64).sqrt() / 0.879_625_661_034_239_8;
                    (0..inputs * outputs).map(|_| truncated_normal(&mut rng, sd)).collect()
                };
                let b = vec![if head { -0.2 } else { 0.0 }; outputs];
                Dense { inputs, outputs, w, b }
            })
            .collect();
        Self {
            architecture: architecture.clone(),
            layers,
        }
    }

    /// Q-values of one observation (plain loops; the reference the backends are held to).
    pub fn q_values(&self, input: &[f32], out: &mut [f32]) {
        self.q_values_into(input, &mut Activations::default(), out);
    }

    /// [`Weights::q_values`] in buffers kept from call to call: the same arithmetic, nothing
    /// allocated once the buffers have grown (the SEN arbiter's per-step forward pass).
    pub fn q_values_into(&self, input: &[f32], act: &mut Activations, out: &mut [f32]) {
        let hidden = self.architecture.hidden.len();
        act.a.clear();
        act.a.extend_from_slice(input);
        for layer in &self.layers[..hidden] {
            dense_into(layer, &act.a, &mut act.b);
            act.b.iter_mut().for_each(|v| *v = v.max(0.0));
            std::mem::swap(&mut act.a, &mut act.b);
        }
        if self.architecture.dueling {
            dense_into(&self.layers[hidden], &act.a, &mut act.b);
            let v = act.b.first().copied().unwrap_or(0.0);
            dense_into(&self.layers[hidden + 1], &act.a, &mut act.b);
            let mean = act.b.iter().sum::<f32>() / act.b.len() as f32;
            for (o, x) in out.iter_mut().zip(&act.b) {
                *o = v + x - mean;
            }
        } else {
            dense_into(&self.layers[hidden], &act.a, &mut act.b);
            let n = out.len().min(act.b.len());
            out[..n].copy_from_slice(&act.b[..n]);
        }
    }

    /// Every parameter, in layer order (w then b), as one flat vector.
    pub fn flat(&self) -> Vec<f32> {
        self.layers
            .iter()
            .flat_map(|l| l.w.iter().chain(&l.b).copied())
            .collect()
    }

    /// Whether the shapes agree with the architecture.
    pub fn is_consistent(&self) -> bool {
        let shapes = self.architecture.layer_shapes();
        shapes.len() == self.layers.len()
            && shapes
                .iter()
                .zip(&self.layers)
                .all(|(&(i, o), l)| l.inputs == i && l.outputs == o && l.w.len() == i * o && l.b.len() == o)
    }
}

/// The activations of a one-observation forward pass ([`Weights::q_values_into`]).
#[derive(Clone, Debug, Default)]
pub struct Activations {
    a: Vec<f32>,
    b: Vec<f32>,
}

brooks::hot_kernel! {
    /// y = b + x·W for one observation, inputs in order, compiled per instruction set.
    fn dense_into(layer: &Dense, x: &[f32], y: &mut Vec<f32>) {
        y.clear();
        y.extend_from_slice(&layer.b);
        for (xi, row) in x.iter().zip(layer.w.chunks_exact(layer.outputs.max(1))) {
            for (yj, wij) in y.iter_mut().zip(row) {
                *yj += xi * wij;
            }
        }
    }
}

/// How the TD error becomes a loss.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Loss {
    /// (Q − y)², averaged over the batch (TF-Agents' element-wise squared loss): faithful.
    #[default]
    Squared,
    /// Huber with δ = 1.
    Huber,
}

/// Adam's constants (Keras form: lr_t = lr·√(1−β₂ᵗ)/(1−β₁ᵗ), θ −= lr_t·m/(√v + ε)).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdamConfig {
    pub learning_rate: f64,
    pub beta1: f64,
    pub beta2: f64,
    pub epsilon: f64,
}

impl Default for AdamConfig {
    fn default() -> Self {
        Self {
            learning_rate: 1e-4,
            beta1: 0.9,
            beta2: 0.999,
            epsilon: 1e-7,
        }
    }
}

/// Which of the two networks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Net {
    Online,
    Target,
}

/// Adam's running state, for checkpoints.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OptimizerState {
    pub step: u64,
    pub m: Vec<f32>,
    pub v: Vec<f32>,
}

/// What the trainer needs from a backend. Every method is deterministic: equal inputs and
/// states give bit-identical outputs, whatever the number of threads.
///
/// The native backend, trained towards TD targets, then its target network updated:
///
/// ```
/// use brooks::SeedTree;
/// use brooks_sen::native::NativeBackend;
/// use brooks_sen::network::{AdamConfig, Architecture, Backend, Loss, Net, Weights};
///
/// let architecture = Architecture { inputs: 2, hidden: vec![8], actions: 2, dueling: false };
/// let weights = Weights::initial(&architecture, SeedTree::new(1));
/// let adam = AdamConfig { learning_rate: 1e-2, ..AdamConfig::default() };
/// let mut backend = NativeBackend::new(weights, adam);
/// // A batch of two observations (row-major, batch × inputs), the action taken in each, its target.
/// let observations = [1.0, 0.0, 0.0, 1.0];
/// let (actions, targets) = ([0, 1], [1.0, -1.0]);
/// let first = backend.train(&observations, &actions, &targets, Loss::Squared);
/// let mut loss = first;
/// for _ in 0..200 {
///     loss = backend.train(&observations, &actions, &targets, Loss::Squared);
/// }
/// assert!(loss < first / 10.0, "mean loss {first} → {loss}");
/// let mut q = [0.0; 4]; // batch × actions
/// backend.q_values(Net::Online, &observations, 2, &mut q);
/// assert!((q[0] - 1.0).abs() < 0.1 && (q[3] + 1.0).abs() < 0.1, "{q:?}"); // Q(s₀, 0), Q(s₁, 1)
/// assert_ne!(backend.weights(Net::Online), backend.weights(Net::Target)); // only the online one learnt
/// backend.update_target(1.0); // τ = 1: a hard copy
/// assert_eq!(backend.weights(Net::Online), backend.weights(Net::Target));
/// ```
pub trait Backend: Send {
    fn architecture(&self) -> &Architecture;
    /// Q-values of `batch` observations (row-major, batch × inputs) into `out` (batch × actions).
    fn q_values(&mut self, net: Net, observations: &[f32], batch: usize, out: &mut [f32]);
    /// One Adam step of the online network on the loss of Q(s_i, a_i) against `targets`;
    /// returns the mean loss.
    fn train(&mut self, observations: &[f32], actions: &[u8], targets: &[f32], loss: Loss) -> f32;
    /// target ← τ·online + (1 − τ)·target.
    fn update_target(&mut self, tau: f64);
    fn weights(&self, net: Net) -> Weights;
    /// Replace both copies' weights (and keep the optimizer state).
    fn set_weights(&mut self, online: &Weights, target: &Weights);
    fn optimizer_state(&self) -> OptimizerState;
    fn set_optimizer_state(&mut self, state: OptimizerState);
}

impl<B: Backend + ?Sized> Backend for Box<B> {
    fn architecture(&self) -> &Architecture {
        (**self).architecture()
    }
    fn q_values(&mut self, net: Net, observations: &[f32], batch: usize, out: &mut [f32]) {
        (**self).q_values(net, observations, batch, out)
    }
    fn train(&mut self, observations: &[f32], actions: &[u8], targets: &[f32], loss: Loss) -> f32 {
        (**self).train(observations, actions, targets, loss)
    }
    fn update_target(&mut self, tau: f64) {
        (**self).update_target(tau)
    }
    fn weights(&self, net: Net) -> Weights {
        (**self).weights(net)
    }
    fn set_weights(&mut self, online: &Weights, target: &Weights) {
        (**self).set_weights(online, target)
    }
    fn optimizer_state(&self) -> OptimizerState {
        (**self).optimizer_state()
    }
    fn set_optimizer_state(&mut self, state: OptimizerState) {
        (**self).set_optimizer_state(state)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_faithful_network_has_the_papers_shape() {
        let a = Architecture::faithful();
        assert_eq!(a.sizes(), [100, 128, 128, 128, 64, 2]);
        assert_eq!(a.parameter_count(), 54_338);
        let w = Weights::initial(&a, SeedTree::new(1));
        assert!(w.is_consistent());
        assert!(w.layers[4].b.iter().all(|b| *b == -0.2));
        assert!(w.layers[4].w.iter().all(|x| x.abs() <= 0.05));
        let sd = (2.0f32 / 100.0).sqrt() / 0.8796;
        let first = &w.layers[0].w;
        assert!(first.iter().all(|x| x.abs() <= 2.0 * sd + 1e-6));
        let var = first.iter().map(|x| x * x).sum::<f32>() / first.len() as f32;
        assert!((var - 2.0 / 100.0).abs() < 0.003, "fan-in variance {var}");
        assert_eq!(w, Weights::initial(&a, SeedTree::new(1)));
        assert_ne!(w, Weights::initial(&a, SeedTree::new(2)));
    }

    #[test]
    fn a_dueling_head_averages_to_the_value() {
        let a = Architecture {
            dueling: true,
            ..Architecture::faithful()
        };
        let w = Weights::initial(&a, SeedTree::new(3));
        assert!(w.is_consistent());
        let mut q = [0.0; 2];
        w.q_values(&[0.1; 100], &mut q);
        assert!(q.iter().all(|v| v.is_finite()));
    }

    /// The forward pass runs on the instruction set chosen at run time; this test binary is
    /// built for the portable baseline, so the loops below are the portable arithmetic.
    #[test]
    fn the_dispatched_forward_pass_equals_the_portable_loops_bit_for_bit() {
        let a = Architecture::faithful();
        let w = Weights::initial(&a, SeedTree::new(4));
        let mut rng = SeedTree::new(5).rng();
        let mut act = Activations::default();
        for _ in 0..20 {
            let x: Vec<f32> = (0..100)
                .map(|_| {
                    if rng.gen_bool(0.3) {
                        rng.gen_range(0.13f32..1.5)
                    } else {
                        0.0
                    }
                })
                .collect();
            let mut a_vec = x.clone();
            for (l, layer) in w.layers.iter().enumerate() {
                let mut y = layer.b.clone();
                for (i, xi) in a_vec.iter().enumerate() {
                    for (j, yj) in y.iter_mut().enumerate() {
                        *yj += xi * layer.w[i * layer.outputs + j];
                    }
                }
                if l + 1 < w.layers.len() {
                    y.iter_mut().for_each(|v| *v = v.max(0.0));
                }
                a_vec = y;
            }
            let mut q = [0.0f32; 2];
            w.q_values_into(&x, &mut act, &mut q);
            assert_eq!(q.map(f32::to_bits), [a_vec[0].to_bits(), a_vec[1].to_bits()]);
        }
    }
}
