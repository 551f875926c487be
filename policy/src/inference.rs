//! Fast single-state actor inference without burn.
//!
//! burn stays the training and checkpoint format; for deployment the actor's weights
//! are copied once into plain `f32` arrays and the three small layers are evaluated
//! by hand: `h1 = relu(s W1 + b1)`, `h2 = relu(h1 W2 + b2)`, `a = tanh(h2 W3 + b3)`.
//! This avoids burn's per-op dispatch (about 4–13 µs per call measured, against
//! about 2.5 µs here) and allocates nothing per call.

use crate::network::{Actor, NetworkShape, tensor_values};

/// One dense layer: `W` row-major `[d_in][d_out]` (burn's row layout) and `b`.
#[derive(Clone, Debug, PartialEq)]
struct DenseLayer {
    d_in: usize,
    d_out: usize,
    weight: Vec<f32>,
    bias: Vec<f32>,
}

impl DenseLayer {
    fn of(layer: &burn::nn::Linear) -> Self {
        let [d_in, d_out] = layer.weight.val().dims();
        let weight = tensor_values(layer.weight.val());
        let bias = match &layer.bias {
            Some(b) => tensor_values(b.val()),
            None => vec![0.0; d_out],
        };
        Self { d_in, d_out, weight, bias }
    }

    /// `out = x W + b`, accumulated row by row so the inner loop runs over contiguous memory.
    fn apply(&self, x: &[f32], out: &mut [f32]) {
        out.copy_from_slice(&self.bias);
        for (xi, row) in x.iter().zip(self.weight.chunks_exact(self.d_out)) {
            for (o, w) in out.iter_mut().zip(row) {
                *o += xi * w;
            }
        }
    }
}

/// The actor π(s) as plain arrays, for one state at a time (no autodiff, no allocation).
#[derive(Clone, Debug)]
pub struct ActorInference {
    shape: NetworkShape,
    layers: [DenseLayer; 3],
    first: Vec<f32>,
    second: Vec<f32>,
    action: Vec<f32>,
}

impl ActorInference {
    /// A copy of `actor`'s current weights (on any device).
    pub fn from_actor(actor: &Actor) -> Self {
        let [l1, l2, l3] = actor.layers();
        let layers = [DenseLayer::of(l1), DenseLayer::of(l2), DenseLayer::of(l3)];
        let shape = NetworkShape { state_dim: layers[0].d_in, action_dim: layers[2].d_out, hidden: layers[0].d_out };
        Self {
            shape,
            first: vec![0.0; layers[0].d_out],
            second: vec![0.0; layers[1].d_out],
            action: vec![0.0; layers[2].d_out],
            layers,
        }
    }

    /// The network sizes.
    pub fn shape(&self) -> NetworkShape {
        self.shape
    }

    /// π(s) in [-1, 1]^action_dim for one normalised state.
    ///
    /// # Panics
    /// If `state.len()` differs from the actor's state dimension.
    pub fn act(&mut self, state: &[f32]) -> &[f32] {
        assert_eq!(state.len(), self.shape.state_dim, "state of the wrong dimension");
        self.layers[0].apply(state, &mut self.first);
        self.first.iter_mut().for_each(|v| *v = v.max(0.0));
        self.layers[1].apply(&self.first, &mut self.second);
        self.second.iter_mut().for_each(|v| *v = v.max(0.0));
        self.layers[2].apply(&self.second, &mut self.action);
        self.action.iter_mut().for_each(|v| *v = v.tanh());
        &self.action
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::network::{ComputeBackend, matrix};
    use burn::module::Module;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn matches_burn_forward_within_1e5_on_random_states() {
        for backend in [ComputeBackend::NdArray, ComputeBackend::Flex] {
            let dev = backend.device();
            let actor = Actor::new(NetworkShape::default(), 11, &dev);
            let mut fast = ActorInference::from_actor(&actor);
            let mut rng = ChaCha8Rng::seed_from_u64(4);
            let batch = 32;
            let states: Vec<f32> = (0..batch * 12).map(|_| rng.random_range(-1.5..1.5)).collect();
            let reference = tensor_values(actor.forward(matrix(states.clone(), batch, 12, &dev)));
            for (row, state) in states.chunks_exact(12).enumerate() {
                let a = fast.act(state);
                for (k, v) in a.iter().enumerate() {
                    assert!((v - reference[row * 5 + k]).abs() < 1e-5, "{backend:?} row {row} k {k}");
                }
            }
        }
    }

    #[test]
    fn matches_burn_on_a_trained_looking_actor_from_autodiff_device() {
        let plain = ComputeBackend::default().device();
        let dev = plain.clone().autodiff();
        let actor = Actor::new(NetworkShape { state_dim: 2, action_dim: 1, hidden: 4 }, 1, &dev);
        let mut fast = ActorInference::from_actor(&actor);
        let reference = tensor_values(actor.valid().forward(matrix(vec![0.3, -0.7], 1, 2, &plain)));
        assert!((fast.act(&[0.3, -0.7])[0] - reference[0]).abs() < 1e-6);
        assert_eq!(fast.shape().hidden, 4);
    }
}
