//! The actor and critic networks of SPEC.md §8 (paper Appendix C), on burn 0.22.
//!
//! - actor `12-128-128-5`: ReLU, ReLU, tanh; its outputs lie in [-1, 1] and are scaled
//!   to the action bounds outside the network ([`crate::action_map`]);
//! - critic `17-128-128-1`: ReLU, ReLU, linear, on the normalised state and action
//!   concatenated;
//! - [`CriticSet`]: one critic (DDPG) or twin critics (TD3) trained by one optimiser.
//!
//! Weights are initialised from a seeded generator (not burn's global one), so a
//! seed fixes a network exactly. Linear layers store `W` as `[d_in, d_out]` and
//! compute `y = x W + b` (burn's row layout).

use burn::module::{Module, Param};
use burn::nn::Linear;
use burn::prelude::{Device, Tensor, TensorData};
use burn::tensor::activation::relu;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Dimension of the herding state (SPEC.md §8).
pub const HERDING_STATE_DIM: usize = 12;
/// Dimension of the herding action a = dθ/dt (SPEC.md §5).
pub const HERDING_ACTION_DIM: usize = 5;
/// Width of both hidden layers (SPEC.md §8).
pub const HERDING_HIDDEN: usize = 128;

/// The sizes of the two networks: actor `state-hidden-hidden-action`, critic
/// `(state+action)-hidden-hidden-1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct NetworkShape {
    /// Input size of the actor (12 for herding).
    pub state_dim: usize,
    /// Output size of the actor (5 for herding).
    pub action_dim: usize,
    /// Width of both hidden layers (128 for herding).
    pub hidden: usize,
}

impl Default for NetworkShape {
    /// The herding shape of SPEC.md §8: 12-128-128-5 and 17-128-128-1.
    fn default() -> Self {
        Self { state_dim: HERDING_STATE_DIM, action_dim: HERDING_ACTION_DIM, hidden: HERDING_HIDDEN }
    }
}

/// Which burn CPU backend runs the networks. Both are single-threaded in this
/// build (burn without its `rayon` feature).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ComputeBackend {
    /// burn-ndarray (deprecated upstream since 0.22, kept as the reference backend; built
    /// with this crate's `ndarray` feature).
    #[cfg(feature = "ndarray")]
    NdArray,
    /// burn-flex, burn's pure-Rust CPU backend; measured faster here (see the
    /// `policy` bench), hence the default.
    #[default]
    Flex,
}

impl ComputeBackend {
    /// Every backend of this build, the default first.
    pub const ALL: &'static [ComputeBackend] = &[
        ComputeBackend::Flex,
        #[cfg(feature = "ndarray")]
        ComputeBackend::NdArray,
    ];

    /// The plain (no autodiff) device of this backend; `.autodiff()` it for training.
    pub fn device(self) -> Device {
        match self {
            #[cfg(feature = "ndarray")]
            #[allow(deprecated)]
            ComputeBackend::NdArray => Device::ndarray(),
            ComputeBackend::Flex => Device::flex(),
        }
    }
}

/// A linear layer with weights and bias drawn from U(-k, k), k = 1/sqrt(d_in)
/// (what burn's default initialiser draws), from `rng`.
fn seeded_linear(d_in: usize, d_out: usize, rng: &mut ChaCha8Rng, device: &Device) -> Linear {
    let k = 1.0 / (d_in as f32).sqrt();
    let weight: Vec<f32> = (0..d_in * d_out).map(|_| rng.random_range(-k..k)).collect();
    let bias: Vec<f32> = (0..d_out).map(|_| rng.random_range(-k..k)).collect();
    Linear {
        weight: Param::from_data(TensorData::new(weight, [d_in, d_out]), device),
        bias: Some(Param::from_data(TensorData::new(bias, [d_out]), device)),
    }
}

/// `(1 − τ) target + τ online`, parameter by parameter, keeping the target's ids.
fn soft_update_linear(target: Linear, online: &Linear, tau: f64) -> Linear {
    let keep = 1.0 - tau;
    let online_weight = online.weight.val().without_autodiff();
    let weight = target.weight.map(|t| t.mul_scalar(keep).add(online_weight.mul_scalar(tau)));
    let bias = match (target.bias, &online.bias) {
        (Some(t), Some(o)) => {
            let online_bias = o.val().without_autodiff();
            Some(t.map(|t| t.mul_scalar(keep).add(online_bias.mul_scalar(tau))))
        }
        (t, _) => t,
    };
    Linear { weight, bias }
}

/// One dense layer as plain numbers, for exchange with other frameworks (the Python
/// package): `weight` row-major `[d_in, d_out]` so that y = x W + b, `bias` `[d_out]`.
/// (A torch `nn.Linear` stores the transpose: its `weight` is `[d_out, d_in]`.)
#[derive(Clone, Debug, PartialEq)]
pub struct LayerValues {
    /// Inputs of the layer.
    pub d_in: usize,
    /// Outputs of the layer.
    pub d_out: usize,
    /// W, `d_in × d_out` values, row-major.
    pub weight: Vec<f32>,
    /// b, `d_out` values.
    pub bias: Vec<f32>,
}

impl LayerValues {
    fn of(layer: &Linear) -> Self {
        let [d_in, d_out] = layer.weight.val().dims();
        let weight = tensor_values(layer.weight.val());
        let bias = layer.bias.as_ref().map_or_else(|| vec![0.0; d_out], |b| tensor_values(b.val()));
        Self { d_in, d_out, weight, bias }
    }

    fn linear(&self, device: &Device) -> Linear {
        Linear {
            weight: Param::from_data(TensorData::new(self.weight.clone(), [self.d_in, self.d_out]), device),
            bias: Some(Param::from_data(TensorData::new(self.bias.clone(), [self.d_out]), device)),
        }
    }
}

/// The deterministic policy π(s): `state-hidden-hidden-action`, ReLU, ReLU, tanh.
#[derive(Module, Debug)]
pub struct Actor {
    input: Linear,
    hidden: Linear,
    output: Linear,
}

impl Actor {
    /// A freshly initialised actor of `shape`, its weights fixed by `seed`, on `device`
    /// (give an autodiff device to train it).
    pub fn new(shape: NetworkShape, seed: u64, device: &Device) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        Self {
            input: seeded_linear(shape.state_dim, shape.hidden, &mut rng, device),
            hidden: seeded_linear(shape.hidden, shape.hidden, &mut rng, device),
            output: seeded_linear(shape.hidden, shape.action_dim, &mut rng, device),
        }
    }

    /// π(s) in [-1, 1]^action_dim for a batch `[B, state_dim]` of normalised states.
    pub fn forward(&self, states: Tensor<2>) -> Tensor<2> {
        let x = relu(self.input.forward(states));
        let x = relu(self.hidden.forward(x));
        self.output.forward(x).tanh()
    }

    /// An actor of three given layers, input first (their sizes must chain).
    pub fn from_layers(input: Linear, hidden: Linear, output: Linear) -> Self {
        Self { input, hidden, output }
    }

    /// The target update θ' ← (1 − τ)θ' + τθ with `self` the target and `online` θ.
    pub fn soft_update(self, online: &Actor, tau: f64) -> Self {
        Self {
            input: soft_update_linear(self.input, &online.input, tau),
            hidden: soft_update_linear(self.hidden, &online.hidden, tau),
            output: soft_update_linear(self.output, &online.output, tau),
        }
    }

    /// The sizes, read from the weights.
    pub fn shape(&self) -> NetworkShape {
        let [state_dim, hidden] = self.input.weight.val().dims();
        let [_, action_dim] = self.output.weight.val().dims();
        NetworkShape { state_dim, action_dim, hidden }
    }

    /// The three layers, input first.
    pub fn layers(&self) -> [&Linear; 3] {
        [&self.input, &self.hidden, &self.output]
    }

    /// The device its weights live on.
    pub fn device(&self) -> Device {
        self.input.weight.val().device()
    }

    /// The weights and biases of the three layers, input first, as plain numbers.
    pub fn layer_values(&self) -> [LayerValues; 3] {
        self.layers().map(LayerValues::of)
    }

    /// An actor of three layers given as plain numbers, input first, on `device`. Says what
    /// is wrong when a layer's sizes disagree with its values, the layers do not chain, or a
    /// value is not finite.
    pub fn from_layer_values(layers: &[LayerValues; 3], device: &Device) -> Result<Self, String> {
        for (k, layer) in layers.iter().enumerate() {
            if layer.weight.len() != layer.d_in * layer.d_out || layer.bias.len() != layer.d_out {
                return Err(format!(
                    "layer {k}: a [{}, {}] layer needs {} weights and {} biases, got {} and {}",
                    layer.d_in,
                    layer.d_out,
                    layer.d_in * layer.d_out,
                    layer.d_out,
                    layer.weight.len(),
                    layer.bias.len()
                ));
            }
            if layer.weight.iter().chain(&layer.bias).any(|v| !v.is_finite()) {
                return Err(format!("layer {k} holds a value that is not finite"));
            }
        }
        for k in 0..2 {
            if layers[k].d_out != layers[k + 1].d_in {
                return Err(format!(
                    "layer {k} gives {} outputs but layer {} takes {} inputs",
                    layers[k].d_out,
                    k + 1,
                    layers[k + 1].d_in
                ));
            }
        }
        if layers[0].d_out != layers[1].d_out {
            return Err(format!(
                "both hidden layers must have one width, got {} and {}",
                layers[0].d_out, layers[1].d_out
            ));
        }
        Ok(Self::from_layers(layers[0].linear(device), layers[1].linear(device), layers[2].linear(device)))
    }
}

/// The action-value Q(s, a): `(state+action)-hidden-hidden-1`, ReLU, ReLU, linear.
#[derive(Module, Debug)]
pub struct Critic {
    input: Linear,
    hidden: Linear,
    output: Linear,
}

impl Critic {
    /// A freshly initialised critic of `shape`, its weights fixed by `seed`, on `device`.
    pub fn new(shape: NetworkShape, seed: u64, device: &Device) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        Self {
            input: seeded_linear(shape.state_dim + shape.action_dim, shape.hidden, &mut rng, device),
            hidden: seeded_linear(shape.hidden, shape.hidden, &mut rng, device),
            output: seeded_linear(shape.hidden, 1, &mut rng, device),
        }
    }

    /// Q(s, a) as `[B, 1]` for normalised states `[B, state_dim]` and actions `[B, action_dim]`.
    pub fn forward(&self, states: Tensor<2>, actions: Tensor<2>) -> Tensor<2> {
        let x = Tensor::cat(vec![states, actions], 1);
        let x = relu(self.input.forward(x));
        let x = relu(self.hidden.forward(x));
        self.output.forward(x)
    }

    /// The target update with `self` the target and `online` the online critic.
    pub fn soft_update(self, online: &Critic, tau: f64) -> Self {
        Self {
            input: soft_update_linear(self.input, &online.input, tau),
            hidden: soft_update_linear(self.hidden, &online.hidden, tau),
            output: soft_update_linear(self.output, &online.output, tau),
        }
    }
}

/// One critic (DDPG) or twin critics (TD3, Fujimoto et al. 2018), updated together.
#[derive(Module, Debug)]
pub struct CriticSet {
    members: Vec<Critic>,
}

impl CriticSet {
    /// `count` critics of `shape`; member `i` is seeded with `seed + i`.
    pub fn new(shape: NetworkShape, count: usize, seed: u64, device: &Device) -> Self {
        let members = (0..count.max(1) as u64).map(|i| Critic::new(shape, seed.wrapping_add(i), device)).collect();
        Self { members }
    }

    /// The number of critics (1 or 2).
    pub fn len(&self) -> usize {
        self.members.len()
    }

    /// Always false: a set has at least one critic.
    pub fn is_empty(&self) -> bool {
        self.members.is_empty()
    }

    /// Every member's Q(s, a), each `[B, 1]`.
    pub fn forward_all(&self, states: Tensor<2>, actions: Tensor<2>) -> Vec<Tensor<2>> {
        self.members.iter().map(|c| c.forward(states.clone(), actions.clone())).collect()
    }

    /// The first critic's Q(s, a) (the one the actor ascends).
    pub fn forward_first(&self, states: Tensor<2>, actions: Tensor<2>) -> Tensor<2> {
        self.members[0].forward(states, actions)
    }

    /// The element-wise minimum over members (the TD3 clipped double-Q target).
    pub fn forward_min(&self, states: Tensor<2>, actions: Tensor<2>) -> Tensor<2> {
        let mut all = self.forward_all(states, actions).into_iter();
        let first = all.next().expect("a critic set has at least one member");
        all.fold(first, |acc, q| acc.min_pair(q))
    }

    /// The target update, member by member.
    pub fn soft_update(self, online: &CriticSet, tau: f64) -> Self {
        let members = self.members.into_iter().zip(&online.members).map(|(t, o)| t.soft_update(o, tau)).collect();
        Self { members }
    }
}

/// The values of a tensor as `f32`, row-major.
pub fn tensor_values<const D: usize>(tensor: Tensor<D>) -> Vec<f32> {
    tensor.into_data().try_into_vec::<f32>().expect("network tensors are f32")
}

/// A `[rows, cols]` tensor from row-major values.
pub fn matrix(values: Vec<f32>, rows: usize, cols: usize, device: &Device) -> Tensor<2> {
    Tensor::from_data(TensorData::new(values, [rows, cols]), device)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_actor_rebuilt_from_its_layer_values_acts_identically() {
        let device = ComputeBackend::default().device();
        let actor = Actor::new(NetworkShape::default(), 5, &device);
        let values = actor.layer_values();
        assert_eq!((values[0].d_in, values[0].d_out, values[2].d_out), (12, 128, 5));
        let copy = Actor::from_layer_values(&values, &device).unwrap();
        let states = matrix((0..24).map(|k| k as f32 / 24.0 - 0.5).collect(), 2, 12, &device);
        assert_eq!(tensor_values(actor.forward(states.clone())), tensor_values(copy.forward(states)));
        let mut broken = values.clone();
        broken[1].d_in = 64;
        assert!(Actor::from_layer_values(&broken, &device).unwrap_err().contains("layer 1"));
        let mut nan = values;
        nan[2].bias[0] = f32::NAN;
        assert!(Actor::from_layer_values(&nan, &device).unwrap_err().contains("not finite"));
    }

    fn small() -> NetworkShape {
        NetworkShape { state_dim: 3, action_dim: 2, hidden: 8 }
    }

    fn all_weights(actor: &Actor) -> Vec<f32> {
        actor
            .layers()
            .iter()
            .flat_map(|l| {
                let mut v = tensor_values(l.weight.val());
                v.extend(tensor_values(l.bias.as_ref().unwrap().val()));
                v
            })
            .collect()
    }

    #[test]
    fn actor_outputs_lie_in_unit_box() {
        let dev = ComputeBackend::default().device();
        let actor = Actor::new(small(), 3, &dev);
        let x = matrix(vec![100.0, -50.0, 3.0, 0.0, 0.0, 0.0], 2, 3, &dev);
        let y = tensor_values(actor.forward(x));
        assert_eq!(y.len(), 4);
        assert!(y.iter().all(|v| (-1.0..=1.0).contains(v)));
    }

    #[test]
    fn same_seed_gives_same_weights_and_different_seed_differs() {
        let dev = ComputeBackend::default().device();
        let a = all_weights(&Actor::new(small(), 7, &dev));
        let b = all_weights(&Actor::new(small(), 7, &dev));
        let c = all_weights(&Actor::new(small(), 8, &dev));
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert_eq!(Actor::new(small(), 7, &dev).shape(), small());
    }

    #[test]
    fn soft_update_with_tau_one_copies_exactly() {
        let dev = ComputeBackend::default().device();
        let online = Actor::new(small(), 1, &dev);
        let target = Actor::new(small(), 2, &dev).soft_update(&online, 1.0);
        assert_eq!(all_weights(&target), all_weights(&online));
    }

    #[test]
    fn soft_update_with_tau_zero_keeps_target() {
        let dev = ComputeBackend::default().device();
        let online = Actor::new(small(), 1, &dev);
        let before = all_weights(&Actor::new(small(), 2, &dev));
        let target = Actor::new(small(), 2, &dev).soft_update(&online, 0.0);
        assert_eq!(all_weights(&target), before);
    }

    #[test]
    fn soft_update_interpolates_weights() {
        let dev = ComputeBackend::default().device();
        let online = Actor::new(small(), 1, &dev);
        let target = Actor::new(small(), 2, &dev);
        let (o, t) = (all_weights(&online), all_weights(&target));
        let mixed = all_weights(&target.soft_update(&online, 0.25));
        for ((m, o), t) in mixed.iter().zip(&o).zip(&t) {
            assert!((m - (0.75 * t + 0.25 * o)).abs() < 1e-6);
        }
    }

    #[test]
    fn twin_critic_minimum_is_elementwise() {
        let dev = ComputeBackend::default().device();
        let set = CriticSet::new(small(), 2, 5, &dev);
        let s = matrix(vec![0.1, 0.2, 0.3, -0.4, 0.5, -0.6], 2, 3, &dev);
        let a = matrix(vec![0.5, -0.5, 1.0, 0.0], 2, 2, &dev);
        let all: Vec<Vec<f32>> = set.forward_all(s.clone(), a.clone()).into_iter().map(tensor_values).collect();
        let min = tensor_values(set.forward_min(s, a));
        for row in 0..2 {
            assert_eq!(min[row], all[0][row].min(all[1][row]));
        }
        assert_ne!(all[0], all[1]);
    }
}
