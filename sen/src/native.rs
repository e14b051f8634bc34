//! The hand-written backend: the SEN's forward and backward passes on `matrixmultiply`'s
//! sgemm, data-parallel over both cores.
//!
//! Why by hand: dfdx 0.13 takes 6.1 ms per batch-1024 gradient step on this machine (one or
//! two threads alike), above the 4 ms budget of the training loop; this backend takes 2.2 ms
//! (with the target network's forward pass) when called from a thread of rayon's pool, as
//! the trainer does. A batch is always cut into the same two halves, each half's gradient is
//! computed on its own (by whichever thread), and the halves' gradients are added in a fixed
//! order, so the result does not depend on the number of threads.

use crate::network::{AdamConfig, Architecture, Backend, Dense, Loss, Net, OptimizerState, Weights};

/// Scratch of one half-batch: activations per layer and their gradients.
#[derive(Clone, Debug, Default)]
struct Work {
    /// activations[0] = input, activations[l] = output of hidden layer l (after ReLU).
    activations: Vec<Vec<f32>>,
    /// Head outputs: (value, advantage) for dueling, else the Q-values in `q`.
    value: Vec<f32>,
    advantage: Vec<f32>,
    q: Vec<f32>,
    /// dL/d(output) of the head(s) and of each hidden layer.
    dq: Vec<f32>,
    dvalue: Vec<f32>,
    dadvantage: Vec<f32>,
    delta: Vec<Vec<f32>>,
    /// Gradients, one per layer, same layout as the weights.
    grad_w: Vec<Vec<f32>>,
    grad_b: Vec<Vec<f32>>,
    loss: f64,
}

pub struct NativeBackend {
    architecture: Architecture,
    online: Weights,
    target: Weights,
    adam: AdamConfig,
    m: Vec<Vec<f32>>,
    v: Vec<Vec<f32>>,
    step: u64,
    halves: [Work; 2],
    single: Single,
}

/// Scratch of a one-observation forward pass (allocation-free after the first call).
#[derive(Clone, Debug, Default)]
struct Single {
    a: Vec<f32>,
    b: Vec<f32>,
}

impl Single {
    fn q_values(&mut self, weights: &Weights, x: &[f32], out: &mut [f32]) {
        let hidden = weights.architecture.hidden.len();
        self.a.clear();
        self.a.extend_from_slice(x);
        let layer = |l: &Dense, input: &[f32], output: &mut Vec<f32>| {
            output.clear();
            output.extend_from_slice(&l.b);
            for (i, xi) in input.iter().enumerate() {
                if *xi != 0.0 {
                    for (o, w) in output.iter_mut().zip(&l.w[i * l.outputs..(i + 1) * l.outputs]) {
                        *o += xi * w;
                    }
                }
            }
        };
        for l in &weights.layers[..hidden] {
            layer(l, &self.a, &mut self.b);
            self.b.iter_mut().for_each(|v| *v = v.max(0.0));
            std::mem::swap(&mut self.a, &mut self.b);
        }
        if weights.architecture.dueling {
            layer(&weights.layers[hidden], &self.a, &mut self.b);
            let value = self.b[0];
            layer(&weights.layers[hidden + 1], &self.a, &mut self.b);
            let mean = self.b.iter().sum::<f32>() / self.b.len() as f32;
            for (o, adv) in out.iter_mut().zip(&self.b) {
                *o = value + adv - mean;
            }
        } else {
            layer(&weights.layers[hidden], &self.a, &mut self.b);
            out.copy_from_slice(&self.b[..out.len()]);
        }
    }
}

/// C (m × n) = alpha·A·B + beta·C, with strides (row, column) for A and B.
#[allow(clippy::too_many_arguments)]
fn gemm(
    m: usize,
    k: usize,
    n: usize,
    a: &[f32],
    a_strides: (isize, isize),
    b: &[f32],
    b_strides: (isize, isize),
    beta: f32,
    c: &mut [f32],
) {
    debug_assert!(a.len() >= m * k && b.len() >= k * n && c.len() >= m * n);
    if m == 0 || n == 0 {
        return;
    }
    // Safety: the slices hold at least m·k, k·n and m·n elements (asserted above in debug
    // builds and guaranteed by the callers, which size every buffer from the architecture),
    // and the strides describe exactly those layouts.
    unsafe {
        matrixmultiply::sgemm(
            m,
            k,
            n,
            1.0,
            a.as_ptr(),
            a_strides.0,
            a_strides.1,
            b.as_ptr(),
            b_strides.0,
            b_strides.1,
            beta,
            c.as_mut_ptr(),
            n as isize,
            1,
        );
    }
}

/// out (batch × outputs) = x (batch × inputs) · W + b.
fn dense_forward(layer: &Dense, x: &[f32], batch: usize, out: &mut Vec<f32>) {
    out.resize(batch * layer.outputs, 0.0);
    for row in out.chunks_exact_mut(layer.outputs) {
        row.copy_from_slice(&layer.b);
    }
    gemm(
        batch,
        layer.inputs,
        layer.outputs,
        x,
        (layer.inputs as isize, 1),
        &layer.w,
        (layer.outputs as isize, 1),
        1.0,
        out,
    );
}

fn forward(weights: &Weights, x: &[f32], batch: usize, work: &mut Work) {
    let hidden = weights.architecture.hidden.len();
    work.activations.resize(hidden + 1, Vec::new());
    let n = batch * weights.architecture.inputs;
    work.activations[0].resize(n, 0.0);
    work.activations[0].copy_from_slice(&x[..n]);
    for l in 0..hidden {
        let (before, after) = work.activations.split_at_mut(l + 1);
        dense_forward(&weights.layers[l], &before[l], batch, &mut after[0]);
        after[0].iter_mut().for_each(|v| *v = v.max(0.0));
    }
    let top = &work.activations[hidden];
    let actions = weights.architecture.actions;
    if weights.architecture.dueling {
        dense_forward(&weights.layers[hidden], top, batch, &mut work.value);
        dense_forward(&weights.layers[hidden + 1], top, batch, &mut work.advantage);
        work.q.resize(batch * actions, 0.0);
        for i in 0..batch {
            let adv = &work.advantage[i * actions..(i + 1) * actions];
            let mean = adv.iter().sum::<f32>() / actions as f32;
            for (q, a) in work.q[i * actions..(i + 1) * actions].iter_mut().zip(adv) {
                *q = work.value[i] + a - mean;
            }
        }
    } else {
        dense_forward(&weights.layers[hidden], top, batch, &mut work.q);
    }
}

/// Loss and dL/dQ of a half batch (the mean is over the FULL batch, `total`).
fn loss_gradient(work: &mut Work, actions: &[u8], targets: &[f32], n_actions: usize, total: usize, loss: Loss) {
    let batch = actions.len();
    work.dq.clear();
    work.dq.resize(batch * n_actions, 0.0);
    let mut sum = 0.0f64;
    for i in 0..batch {
        let a = (actions[i] as usize).min(n_actions - 1);
        let delta = work.q[i * n_actions + a] - targets[i];
        let (l, g) = match loss {
            Loss::Squared => (delta * delta, 2.0 * delta),
            Loss::Huber if delta.abs() <= 1.0 => (0.5 * delta * delta, delta),
            Loss::Huber => (delta.abs() - 0.5, delta.signum()),
        };
        sum += l as f64;
        work.dq[i * n_actions + a] = g / total as f32;
    }
    work.loss = sum / total as f64;
}

/// grad_w (inputs × outputs) = xᵀ·delta; grad_b = column sums of delta.
fn dense_gradient(layer: &Dense, x: &[f32], delta: &[f32], batch: usize, grad_w: &mut Vec<f32>, grad_b: &mut Vec<f32>) {
    grad_w.resize(layer.inputs * layer.outputs, 0.0);
    gemm(
        layer.inputs,
        batch,
        layer.outputs,
        x,
        (1, layer.inputs as isize),
        delta,
        (layer.outputs as isize, 1),
        0.0,
        grad_w,
    );
    grad_b.clear();
    grad_b.resize(layer.outputs, 0.0);
    for row in delta.chunks_exact(layer.outputs) {
        for (g, d) in grad_b.iter_mut().zip(row) {
            *g += d;
        }
    }
}

/// dx (batch × inputs) (+)= delta · Wᵀ.
fn dense_backward_input(layer: &Dense, delta: &[f32], batch: usize, beta: f32, dx: &mut [f32]) {
    gemm(
        batch,
        layer.outputs,
        layer.inputs,
        delta,
        (layer.outputs as isize, 1),
        &layer.w,
        (1, layer.outputs as isize),
        beta,
        dx,
    );
}

fn backward(weights: &Weights, batch: usize, work: &mut Work) {
    let arch = &weights.architecture;
    let hidden = arch.hidden.len();
    let n_layers = weights.layers.len();
    work.grad_w.resize(n_layers, Vec::new());
    work.grad_b.resize(n_layers, Vec::new());
    work.delta.resize(hidden + 1, Vec::new());
    let top_width = arch.hidden.last().copied().unwrap_or(arch.inputs);
    // Head.
    let mut dtop = std::mem::take(&mut work.delta[hidden]);
    dtop.clear();
    dtop.resize(batch * top_width, 0.0);
    if arch.dueling {
        let actions = arch.actions;
        work.dvalue.clear();
        work.dadvantage.clear();
        for i in 0..batch {
            let dq = &work.dq[i * actions..(i + 1) * actions];
            let total: f32 = dq.iter().sum();
            work.dvalue.push(total);
            let mean = total / actions as f32;
            work.dadvantage.extend(dq.iter().map(|d| d - mean));
        }
        let (gw, gb) = (&mut work.grad_w, &mut work.grad_b);
        dense_gradient(
            &weights.layers[hidden],
            &work.activations[hidden],
            &work.dvalue,
            batch,
            &mut gw[hidden],
            &mut gb[hidden],
        );
        dense_gradient(
            &weights.layers[hidden + 1],
            &work.activations[hidden],
            &work.dadvantage,
            batch,
            &mut gw[hidden + 1],
            &mut gb[hidden + 1],
        );
        dense_backward_input(&weights.layers[hidden], &work.dvalue, batch, 0.0, &mut dtop);
        dense_backward_input(&weights.layers[hidden + 1], &work.dadvantage, batch, 1.0, &mut dtop);
    } else {
        let (gw, gb) = (&mut work.grad_w, &mut work.grad_b);
        dense_gradient(
            &weights.layers[hidden],
            &work.activations[hidden],
            &work.dq,
            batch,
            &mut gw[hidden],
            &mut gb[hidden],
        );
        dense_backward_input(&weights.layers[hidden], &work.dq, batch, 0.0, &mut dtop);
    }
    work.delta[hidden] = dtop;
    // Hidden layers, top down: delta_l = dA_l ⊙ [A_l > 0].
    for l in (0..hidden).rev() {
        let mut d = std::mem::take(&mut work.delta[l + 1]);
        // A select, not a branch: whether a unit is active is a coin flip per element, and
        // mispredicting it made this pass a sixth of the gradient step.
        for (g, a) in d.iter_mut().zip(&work.activations[l + 1]) {
            *g = if *a <= 0.0 { 0.0 } else { *g };
        }
        let (gw, gb) = (&mut work.grad_w, &mut work.grad_b);
        dense_gradient(
            &weights.layers[l],
            &work.activations[l],
            &d,
            batch,
            &mut gw[l],
            &mut gb[l],
        );
        if l > 0 {
            let mut below = std::mem::take(&mut work.delta[l]);
            below.resize(batch * weights.layers[l].inputs, 0.0);
            dense_backward_input(&weights.layers[l], &d, batch, 0.0, &mut below);
            work.delta[l] = below;
        }
        work.delta[l + 1] = d;
    }
}

impl NativeBackend {
    pub fn new(weights: Weights, adam: AdamConfig) -> Self {
        let zeros = |w: &Weights| {
            w.layers
                .iter()
                .map(|l| vec![0.0; l.w.len() + l.b.len()])
                .collect::<Vec<_>>()
        };
        let (m, v) = (zeros(&weights), zeros(&weights));
        Self {
            architecture: weights.architecture.clone(),
            target: weights.clone(),
            online: weights,
            adam,
            m,
            v,
            step: 0,
            halves: [Work::default(), Work::default()],
            single: Single::default(),
        }
    }

    fn net(&self, net: Net) -> &Weights {
        match net {
            Net::Online => &self.online,
            Net::Target => &self.target,
        }
    }

    /// The batch's two halves: [0, h) and [h, batch).
    fn split(batch: usize) -> usize {
        batch.div_ceil(2)
    }

    fn adam_step(&mut self) {
        self.step += 1;
        let c = self.adam;
        let t = self.step as f64;
        let lr_t = (c.learning_rate * (1.0 - c.beta2.powf(t)).sqrt() / (1.0 - c.beta1.powf(t))) as f32;
        let rule = AdamRule {
            lr_t,
            beta1: c.beta1 as f32,
            beta2: c.beta2 as f32,
            epsilon: c.epsilon as f32,
        };
        let [h0, h1] = &self.halves;
        for (l, layer) in self.online.layers.iter_mut().enumerate() {
            let (m_w, m_b) = self.m[l].split_at_mut(layer.w.len());
            let (v_w, v_b) = self.v[l].split_at_mut(layer.w.len());
            rule.apply(&mut layer.w, &h0.grad_w[l], &h1.grad_w[l], m_w, v_w);
            rule.apply(&mut layer.b, &h0.grad_b[l], &h1.grad_b[l], m_b, v_b);
        }
    }
}

/// One Adam update (Kingma & Ba, with TF's ε outside the square root and the bias
/// correction folded into the step size), written as plain loops over equal-length slices
/// so that they vectorise: as an iterator chain over all parameters it took 0.46 ms per
/// gradient step, a seventh of a training iteration. The arithmetic of each element is the
/// same either way, so results are bit-identical.
#[derive(Clone, Copy, Debug)]
struct AdamRule {
    lr_t: f32,
    beta1: f32,
    beta2: f32,
    epsilon: f32,
}

impl AdamRule {
    /// Update `params` with the gradient `g0 + g1` (the two half-batches, added in this order).
    fn apply(self, params: &mut [f32], g0: &[f32], g1: &[f32], m: &mut [f32], v: &mut [f32]) {
        let n = params.len();
        let (g0, g1, m, v) = (&g0[..n], &g1[..n], &mut m[..n], &mut v[..n]);
        let (b1, b2, eps, lr_t) = (self.beta1, self.beta2, self.epsilon, self.lr_t);
        for k in 0..n {
            let g = g0[k] + g1[k];
            m[k] = b1 * m[k] + (1.0 - b1) * g;
            v[k] = b2 * v[k] + (1.0 - b2) * g * g;
            params[k] -= lr_t * m[k] / (v[k].sqrt() + eps);
        }
    }
}

impl Backend for NativeBackend {
    fn architecture(&self) -> &Architecture {
        &self.architecture
    }

    fn q_values(&mut self, net: Net, observations: &[f32], batch: usize, out: &mut [f32]) {
        let (inputs, actions) = (self.architecture.inputs, self.architecture.actions);
        if batch == 1 {
            // One observation (an action choice): plain loops beat packing matrices.
            let weights = match net {
                Net::Online => &self.online,
                Net::Target => &self.target,
            };
            self.single
                .q_values(weights, &observations[..inputs], &mut out[..actions]);
            return;
        }
        let h = Self::split(batch);
        let weights = match net {
            Net::Online => &self.online,
            Net::Target => &self.target,
        };
        let [w0, w1] = &mut self.halves;
        let (x0, x1) = observations[..batch * inputs].split_at(h * inputs);
        if batch >= 64 {
            rayon::join(|| forward(weights, x0, h, w0), || forward(weights, x1, batch - h, w1));
        } else {
            forward(weights, x0, h, w0);
            forward(weights, x1, batch - h, w1);
        }
        out[..h * actions].copy_from_slice(&w0.q[..h * actions]);
        out[h * actions..batch * actions].copy_from_slice(&w1.q[..(batch - h) * actions]);
    }

    fn train(&mut self, observations: &[f32], actions: &[u8], targets: &[f32], loss: Loss) -> f32 {
        let batch = actions.len();
        let (inputs, n_actions) = (self.architecture.inputs, self.architecture.actions);
        let h = Self::split(batch);
        let weights = &self.online;
        let [w0, w1] = &mut self.halves;
        let (x0, x1) = observations[..batch * inputs].split_at(h * inputs);
        let half = |x: &[f32], a: &[u8], y: &[f32], work: &mut Work| {
            forward(weights, x, a.len(), work);
            loss_gradient(work, a, y, n_actions, batch, loss);
            backward(weights, a.len(), work);
        };
        rayon::join(
            || half(x0, &actions[..h], &targets[..h], w0),
            || half(x1, &actions[h..], &targets[h..], w1),
        );
        let mean_loss = (w0.loss + w1.loss) as f32;
        self.adam_step();
        mean_loss
    }

    fn update_target(&mut self, tau: f64) {
        if tau >= 1.0 {
            self.target.clone_from(&self.online);
            return;
        }
        let tau = tau as f32;
        for (t, o) in self.target.layers.iter_mut().zip(&self.online.layers) {
            for (a, b) in t.w.iter_mut().zip(&o.w).chain(t.b.iter_mut().zip(&o.b)) {
                *a = tau * b + (1.0 - tau) * *a;
            }
        }
    }

    fn weights(&self, net: Net) -> Weights {
        self.net(net).clone()
    }

    fn set_weights(&mut self, online: &Weights, target: &Weights) {
        self.online = online.clone();
        self.target = target.clone();
    }

    fn optimizer_state(&self) -> OptimizerState {
        OptimizerState {
            step: self.step,
            m: self.m.concat(),
            v: self.v.concat(),
        }
    }

    fn set_optimizer_state(&mut self, state: OptimizerState) {
        self.step = state.step;
        let mut offset = 0;
        for (m, v) in self.m.iter_mut().zip(self.v.iter_mut()) {
            let n = m.len();
            if state.m.len() >= offset + n && state.v.len() >= offset + n {
                m.copy_from_slice(&state.m[offset..offset + n]);
                v.copy_from_slice(&state.v[offset..offset + n]);
            }
            offset += n;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use brooks::SeedTree;
    use rand::Rng as _;

    fn batch(n: usize, seed: u64) -> (Vec<f32>, Vec<u8>, Vec<f32>) {
        let mut rng = SeedTree::new(seed).rng();
        let obs = (0..n * 100)
            .map(|_| {
                if rng.gen_bool(0.3) {
                    rng.gen_range(0.1..1.5)
                } else {
                    0.0
                }
            })
            .collect();
        let actions = (0..n).map(|_| rng.gen_range(0..2u8)).collect();
        let targets = (0..n).map(|_| rng.gen_range(-2.0..2.0)).collect();
        (obs, actions, targets)
    }

    #[test]
    fn batched_q_values_equal_the_plain_forward() {
        for dueling in [false, true] {
            let arch = Architecture {
                dueling,
                ..Architecture::faithful()
            };
            let w = Weights::initial(&arch, SeedTree::new(1));
            let mut b = NativeBackend::new(w.clone(), AdamConfig::default());
            let (obs, _, _) = batch(100, 2);
            let mut q = vec![0.0; 200];
            b.q_values(Net::Online, &obs, 100, &mut q);
            for i in [0, 49, 50, 99] {
                let mut one = [0.0; 2];
                w.q_values(&obs[i * 100..(i + 1) * 100], &mut one);
                assert!((one[0] - q[2 * i]).abs() < 1e-5 && (one[1] - q[2 * i + 1]).abs() < 1e-5);
            }
        }
    }

    /// Finite differences of the loss agree with the backward pass.
    #[test]
    fn gradients_match_finite_differences() {
        for dueling in [false, true] {
            let arch = Architecture {
                inputs: 6,
                hidden: vec![5, 4],
                actions: 2,
                dueling,
            };
            let w = Weights::initial(&arch, SeedTree::new(4));
            let mut rng = SeedTree::new(5).rng();
            let obs: Vec<f32> = (0..8 * 6).map(|_| rng.gen_range(-1.0..1.0)).collect();
            let actions: Vec<u8> = (0..8).map(|i| (i % 2) as u8).collect();
            let targets: Vec<f32> = (0..8).map(|_| rng.gen_range(-1.0..1.0)).collect();
            let loss_of = |w: &Weights| -> f64 {
                (0..8)
                    .map(|i| {
                        let mut q = [0.0; 2];
                        w.q_values(&obs[i * 6..(i + 1) * 6], &mut q);
                        let d = (q[actions[i] as usize] - targets[i]) as f64;
                        d * d
                    })
                    .sum::<f64>()
                    / 8.0
            };
            let mut work = Work::default();
            forward(&w, &obs, 8, &mut work);
            loss_gradient(&mut work, &actions, &targets, 2, 8, Loss::Squared);
            backward(&w, 8, &mut work);
            for l in 0..w.layers.len() {
                for k in [0, w.layers[l].w.len() - 1] {
                    let mut plus = w.clone();
                    plus.layers[l].w[k] += 1e-3;
                    let mut minus = w.clone();
                    minus.layers[l].w[k] -= 1e-3;
                    let numeric = (loss_of(&plus) - loss_of(&minus)) / 2e-3;
                    let analytic = work.grad_w[l][k] as f64;
                    assert!(
                        (numeric - analytic).abs() < 2e-3 * (1.0 + numeric.abs()),
                        "layer {l} w[{k}]: {numeric} vs {analytic}"
                    );
                }
                let mut plus = w.clone();
                plus.layers[l].b[0] += 1e-3;
                let mut minus = w.clone();
                minus.layers[l].b[0] -= 1e-3;
                let numeric = (loss_of(&plus) - loss_of(&minus)) / 2e-3;
                assert!(
                    (numeric - work.grad_b[l][0] as f64).abs() < 2e-3 * (1.0 + numeric.abs()),
                    "layer {l} b[0]"
                );
            }
        }
    }

    #[test]
    fn training_is_deterministic_and_independent_of_the_thread_count() {
        let w = Weights::initial(&Architecture::faithful(), SeedTree::new(1));
        let (obs, actions, targets) = batch(256, 9);
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| {
                let mut b = NativeBackend::new(w.clone(), AdamConfig::default());
                for _ in 0..3 {
                    b.train(&obs, &actions, &targets, Loss::Squared);
                }
                b.weights(Net::Online)
            })
        };
        assert_eq!(run(1), run(2));
    }

    #[test]
    fn a_few_steps_fit_fixed_targets() {
        let w = Weights::initial(&Architecture::faithful(), SeedTree::new(1));
        let (obs, actions, targets) = batch(256, 3);
        let mut b = NativeBackend::new(
            w,
            AdamConfig {
                learning_rate: 1e-3,
                ..AdamConfig::default()
            },
        );
        let first = b.train(&obs, &actions, &targets, Loss::Squared);
        let mut last = first;
        for _ in 0..200 {
            last = b.train(&obs, &actions, &targets, Loss::Squared);
        }
        assert!(last < 0.2 * first, "loss {first} → {last}");
    }
}
