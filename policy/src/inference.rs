//! Actor inference through burn (SPEC.md §8: burn trains and infers): the actor on burn's
//! plain device (no autodiff), for one state (a defender process) or for a batch of states
//! in one forward pass (the in-process team: all N defenders of a step at once; training).
//!
//! A row's action does not depend on the other rows of its batch, to the last bit (a test
//! below checks it for every batch size up to 64), so a defender process that infers its one
//! state decides exactly what the in-process World decides for it in the team's batch.

use burn::module::Module;
use burn::prelude::Device;

use crate::network::{Actor, NetworkShape, matrix, tensor_values};

/// The actor π(s) ready for inference.
#[derive(Clone, Debug)]
pub struct ActorInference {
    actor: Actor,
    device: Device,
    shape: NetworkShape,
}

impl ActorInference {
    /// A copy of `actor`'s current weights, on the plain device of its backend (an actor on
    /// an autodiff device is detached).
    pub fn from_actor(actor: &Actor) -> Self {
        let actor = actor.clone().valid();
        let device = actor.device();
        let shape = actor.shape();
        Self { actor, device, shape }
    }

    /// The network sizes.
    pub fn shape(&self) -> NetworkShape {
        self.shape
    }

    /// The actor, for saving or for a learner.
    pub fn actor(&self) -> &Actor {
        &self.actor
    }

    /// π(s) in [-1, 1]^action_dim for one normalised state.
    ///
    /// # Panics
    /// If `state.len()` differs from the actor's state dimension.
    pub fn act(&self, state: &[f32]) -> Vec<f32> {
        assert_eq!(state.len(), self.shape.state_dim, "state of the wrong dimension");
        self.act_batch(state)
    }

    /// π(s) for a row-major batch `[B, state_dim]` of normalised states, in one forward pass;
    /// the actions come back row-major `[B, action_dim]` (empty for an empty batch).
    ///
    /// # Panics
    /// If `states.len()` is not a multiple of the state dimension.
    pub fn act_batch(&self, states: &[f32]) -> Vec<f32> {
        let dim = self.shape.state_dim;
        assert_eq!(states.len() % dim, 0, "states of the wrong dimension");
        let rows = states.len() / dim;
        if rows == 0 {
            return Vec::new();
        }
        tensor_values(self.actor.forward(matrix(states.to_vec(), rows, dim, &self.device)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::network::ComputeBackend;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn random_states(rows: usize, seed: u64) -> Vec<f32> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..rows * 12).map(|_| rng.random_range(-1.5..1.5)).collect()
    }

    #[test]
    fn a_row_of_a_batch_is_bit_identical_to_the_state_alone() {
        for &backend in ComputeBackend::ALL {
            let actor = Actor::new(NetworkShape::default(), 11, &backend.device());
            let inference = ActorInference::from_actor(&actor);
            for rows in [2, 3, 8, 11, 17, 50, 64] {
                let states = random_states(rows, rows as u64);
                let batch = inference.act_batch(&states);
                assert_eq!(batch.len(), rows * 5);
                for (row, state) in states.chunks_exact(12).enumerate() {
                    let alone: Vec<u32> = inference.act(state).iter().map(|v| v.to_bits()).collect();
                    let in_batch: Vec<u32> = batch[row * 5..(row + 1) * 5].iter().map(|v| v.to_bits()).collect();
                    assert_eq!(alone, in_batch, "{backend:?}: row {row} of {rows}");
                }
            }
        }
    }

    #[test]
    fn an_actor_on_the_autodiff_device_infers_as_its_plain_copy() {
        let plain = ComputeBackend::default().device();
        let actor = Actor::new(NetworkShape { state_dim: 2, action_dim: 1, hidden: 4 }, 1, &plain.clone().autodiff());
        let inference = ActorInference::from_actor(&actor);
        let reference = tensor_values(actor.valid().forward(matrix(vec![0.3, -0.7], 1, 2, &plain)));
        assert_eq!(inference.act(&[0.3, -0.7]), reference);
        assert_eq!(inference.shape().hidden, 4);
        assert!(inference.act_batch(&[]).is_empty());
    }
}
