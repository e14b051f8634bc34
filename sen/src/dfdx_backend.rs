//! The SEN on dfdx 0.13 (feature `dfdx`): forward and backward by dfdx's autodiff, the Adam
//! step shared with the native backend (Keras form), so that the two backends differ only
//! in their arithmetic and a test can hold them to the same numbers. dfdx fixes the layer
//! sizes at compile time: this backend runs the faithful network (100 → 128, 128, 128, 64 → 2).
//! It is the reference, not the default: 6.1 ms per batch-1024 step here against the native
//! backend's ~2–3 ms.

use crate::network::{AdamConfig, Architecture, Backend, Dense, Loss, Net, OptimizerState, Weights};
use dfdx::losses::huber_loss;
use dfdx::prelude::*;

type Mlp = (
    (Linear<100, 128>, ReLU),
    (Linear<128, 128>, ReLU),
    (Linear<128, 128>, ReLU),
    (Linear<128, 64>, ReLU),
    Linear<64, 2>,
);
type Model = <Mlp as BuildOnDevice<Cpu, f32>>::Built;

/// The five dense layers of a model, as (weight, bias) tensors, in order.
macro_rules! each_layer {
    ($model:expr, $f:ident) => {{
        $f(0, &$model.0 .0.weight, &$model.0 .0.bias);
        $f(1, &$model.1 .0.weight, &$model.1 .0.bias);
        $f(2, &$model.2 .0.weight, &$model.2 .0.bias);
        $f(3, &$model.3 .0.weight, &$model.3 .0.bias);
        $f(4, &$model.4.weight, &$model.4.bias);
    }};
}

/// dfdx stores W as outputs × inputs; Brooks as inputs × outputs.
fn transpose(w: &[f32], rows: usize, columns: usize) -> Vec<f32> {
    let mut out = vec![0.0; w.len()];
    for r in 0..rows {
        for c in 0..columns {
            out[c * rows + r] = w[r * columns + c];
        }
    }
    out
}

pub struct DfdxBackend {
    dev: Cpu,
    online: Model,
    target: Model,
    architecture: Architecture,
    adam: AdamConfig,
    m: Vec<f32>,
    v: Vec<f32>,
    step: u64,
}

fn load(model: &mut Model, weights: &Weights) {
    let l = &weights.layers;
    model
        .0
         .0
        .weight
        .copy_from(&transpose(&l[0].w, l[0].inputs, l[0].outputs));
    model.0 .0.bias.copy_from(&l[0].b);
    model
        .1
         .0
        .weight
        .copy_from(&transpose(&l[1].w, l[1].inputs, l[1].outputs));
    model.1 .0.bias.copy_from(&l[1].b);
    model
        .2
         .0
        .weight
        .copy_from(&transpose(&l[2].w, l[2].inputs, l[2].outputs));
    model.2 .0.bias.copy_from(&l[2].b);
    model
        .3
         .0
        .weight
        .copy_from(&transpose(&l[3].w, l[3].inputs, l[3].outputs));
    model.3 .0.bias.copy_from(&l[3].b);
    model.4.weight.copy_from(&transpose(&l[4].w, l[4].inputs, l[4].outputs));
    model.4.bias.copy_from(&l[4].b);
}

fn read(model: &Model, architecture: &Architecture) -> Weights {
    let shapes = architecture.layer_shapes();
    let mut layers = Vec::new();
    let mut push = |i: usize, w: &dyn TensorVec, b: &dyn TensorVec| {
        let (inputs, outputs) = shapes[i];
        layers.push(Dense {
            inputs,
            outputs,
            w: transpose(&w.values(), outputs, inputs),
            b: b.values(),
        });
    };
    each_layer!(model, push);
    Weights {
        architecture: architecture.clone(),
        layers,
    }
}

/// Any parameter tensor as a flat vector.
trait TensorVec {
    fn values(&self) -> Vec<f32>;
}

impl<S: Shape> TensorVec for Tensor<S, f32, Cpu> {
    fn values(&self) -> Vec<f32> {
        self.as_vec()
    }
}

impl DfdxBackend {
    /// `None` unless `weights` are of the faithful architecture.
    pub fn new(weights: Weights, adam: AdamConfig) -> Option<Self> {
        if weights.architecture != Architecture::faithful() || !weights.is_consistent() {
            return None;
        }
        let dev = Cpu::default();
        let mut online = dev.build_module::<Mlp, f32>();
        load(&mut online, &weights);
        let target = online.clone();
        let n = weights.architecture.parameter_count();
        Some(Self {
            dev,
            online,
            target,
            architecture: weights.architecture,
            adam,
            m: vec![0.0; n],
            v: vec![0.0; n],
            step: 0,
        })
    }

    fn model(&self, net: Net) -> &Model {
        match net {
            Net::Online => &self.online,
            Net::Target => &self.target,
        }
    }
}

impl Backend for DfdxBackend {
    fn architecture(&self) -> &Architecture {
        &self.architecture
    }

    fn q_values(&mut self, net: Net, observations: &[f32], batch: usize, out: &mut [f32]) {
        let x = self
            .dev
            .tensor_from_vec(observations[..batch * 100].to_vec(), (batch, Const::<100>));
        let q = self.model(net).forward(x);
        out[..batch * 2].copy_from_slice(&q.as_vec());
    }

    fn train(&mut self, observations: &[f32], actions: &[u8], targets: &[f32], loss: Loss) -> f32 {
        let batch = actions.len();
        let x = self
            .dev
            .tensor_from_vec(observations[..batch * 100].to_vec(), (batch, Const::<100>));
        let grads = self.online.alloc_grads();
        let q = self.online.forward_mut(x.traced(grads));
        let chosen = self
            .dev
            .tensor_from_vec(actions.iter().map(|a| *a as usize).collect(), (batch,));
        let y = self.dev.tensor_from_vec(targets.to_vec(), (batch,));
        let selected = q.select(chosen);
        let loss_tensor = match loss {
            Loss::Squared => (selected - y).square().mean(),
            Loss::Huber => huber_loss(selected, y, 1.0),
        };
        let value = loss_tensor.array();
        let grads = loss_tensor.backward();
        // Gradients in Brooks' layout (layer by layer: W as inputs × outputs, then b).
        let shapes = self.architecture.layer_shapes();
        let mut g = Vec::with_capacity(self.m.len());
        let mut collect = |i: usize, w: &dyn GradOf, b: &dyn GradOf| {
            let (inputs, outputs) = shapes[i];
            g.extend(transpose(&w.grad(&grads), outputs, inputs));
            g.extend(b.grad(&grads));
        };
        each_layer!(self.online, collect);
        // Adam, Keras form (the native backend's).
        self.step += 1;
        let c = self.adam;
        let t = self.step as f64;
        let lr_t = (c.learning_rate * (1.0 - c.beta2.powf(t)).sqrt() / (1.0 - c.beta1.powf(t))) as f32;
        let (b1, b2, eps) = (c.beta1 as f32, c.beta2 as f32, c.epsilon as f32);
        let mut params = read(&self.online, &self.architecture).flat();
        for k in 0..params.len() {
            self.m[k] = b1 * self.m[k] + (1.0 - b1) * g[k];
            self.v[k] = b2 * self.v[k] + (1.0 - b2) * g[k] * g[k];
            params[k] -= lr_t * self.m[k] / (self.v[k].sqrt() + eps);
        }
        let mut offset = 0;
        let mut layers = Vec::new();
        for (inputs, outputs) in shapes {
            let w = params[offset..offset + inputs * outputs].to_vec();
            offset += inputs * outputs;
            let b = params[offset..offset + outputs].to_vec();
            offset += outputs;
            layers.push(Dense { inputs, outputs, w, b });
        }
        load(
            &mut self.online,
            &Weights {
                architecture: self.architecture.clone(),
                layers,
            },
        );
        value
    }

    fn update_target(&mut self, tau: f64) {
        if tau >= 1.0 {
            self.target = self.online.clone();
        } else {
            let (o, t) = (
                read(&self.online, &self.architecture),
                read(&self.target, &self.architecture),
            );
            let mut mixed = t.clone();
            for (m, (a, b)) in mixed.layers.iter_mut().zip(o.layers.iter().zip(&t.layers)) {
                for (k, x) in m.w.iter_mut().enumerate() {
                    *x = tau as f32 * a.w[k] + (1.0 - tau as f32) * b.w[k];
                }
                for (k, x) in m.b.iter_mut().enumerate() {
                    *x = tau as f32 * a.b[k] + (1.0 - tau as f32) * b.b[k];
                }
            }
            load(&mut self.target, &mixed);
        }
    }

    fn weights(&self, net: Net) -> Weights {
        read(self.model(net), &self.architecture)
    }

    fn set_weights(&mut self, online: &Weights, target: &Weights) {
        load(&mut self.online, online);
        load(&mut self.target, target);
    }

    fn optimizer_state(&self) -> OptimizerState {
        OptimizerState {
            step: self.step,
            m: self.m.clone(),
            v: self.v.clone(),
        }
    }

    fn set_optimizer_state(&mut self, state: OptimizerState) {
        if state.m.len() == self.m.len() && state.v.len() == self.v.len() {
            self.step = state.step;
            self.m = state.m;
            self.v = state.v;
        }
    }
}

/// The gradient of a parameter tensor, flat.
trait GradOf {
    fn grad(&self, grads: &Gradients<f32, Cpu>) -> Vec<f32>;
}

impl<S: Shape> GradOf for Tensor<S, f32, Cpu> {
    fn grad(&self, grads: &Gradients<f32, Cpu>) -> Vec<f32> {
        grads.get(self).as_vec()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::native::NativeBackend;
    use brooks::SeedTree;
    use rand::Rng as _;

    #[test]
    fn dfdx_and_native_compute_the_same_q_values_and_steps() {
        let arch = Architecture::faithful();
        let w = Weights::initial(&arch, SeedTree::new(11));
        let mut rng = SeedTree::new(12).rng();
        let n = 64;
        let obs: Vec<f32> = (0..n * 100)
            .map(|_| {
                if rng.gen_bool(0.3) {
                    rng.gen_range(0.13..1.5)
                } else {
                    0.0
                }
            })
            .collect();
        let actions: Vec<u8> = (0..n).map(|_| rng.gen_range(0..2)).collect();
        let targets: Vec<f32> = (0..n).map(|_| rng.gen_range(-2.0..2.0)).collect();
        let mut d = DfdxBackend::new(w.clone(), AdamConfig::default()).unwrap();
        let mut native = NativeBackend::new(w.clone(), AdamConfig::default());
        let (mut qd, mut qn) = (vec![0.0; 2 * n], vec![0.0; 2 * n]);
        d.q_values(Net::Online, &obs, n, &mut qd);
        native.q_values(Net::Online, &obs, n, &mut qn);
        let worst = qd.iter().zip(&qn).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
        assert!(worst < 1e-5, "Q-values differ by {worst}");
        for loss in [Loss::Squared, Loss::Huber] {
            let ld = d.train(&obs, &actions, &targets, loss);
            let ln = native.train(&obs, &actions, &targets, loss);
            assert!((ld - ln).abs() < 1e-5 * (1.0 + ln.abs()), "{loss:?} loss {ld} vs {ln}");
        }
        let (wd, wn) = (d.weights(Net::Online).flat(), native.weights(Net::Online).flat());
        let worst = wd.iter().zip(&wn).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
        assert!(worst < 1e-6, "weights after two steps differ by {worst}");
    }
}
