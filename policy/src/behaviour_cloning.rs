//! Demonstrations and behaviour cloning: supervised regression of the actor onto
//! (state, action) pairs from a teacher (herding: the scripted strategy), and the
//! demonstration batches of the TD3+BC regulariser (notes/learnability.md).
//!
//! The demonstrated action is the teacher's *clean* action in [-1, 1]^A, even when
//! the executed one was perturbed for state diversity.

use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::learner::Learner;

/// A mini-batch of demonstrations, row-major.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DemoBatch {
    /// Number of pairs.
    pub size: usize,
    /// `[size, state_dim]`, normalised.
    pub states: Vec<f32>,
    /// `[size, action_dim]`, in [-1, 1].
    pub actions: Vec<f32>,
}

/// A growable set of (state, action) demonstrations, sampled uniformly.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DemonstrationSet {
    state_dim: usize,
    action_dim: usize,
    states: Vec<f32>,
    actions: Vec<f32>,
}

impl DemonstrationSet {
    /// An empty set for the given dimensions.
    pub fn new(state_dim: usize, action_dim: usize) -> Self {
        Self { state_dim, action_dim, states: Vec::new(), actions: Vec::new() }
    }

    /// The number of pairs.
    pub fn len(&self) -> usize {
        self.states.len().checked_div(self.state_dim).unwrap_or(0)
    }

    /// Whether the set is empty.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Adds one pair.
    ///
    /// # Panics
    /// If a dimension is wrong.
    pub fn push(&mut self, state: &[f32], action: &[f32]) {
        assert_eq!(state.len(), self.state_dim, "state of the wrong dimension");
        assert_eq!(action.len(), self.action_dim, "action of the wrong dimension");
        self.states.extend_from_slice(state);
        self.actions.extend_from_slice(action);
    }

    /// `size` pairs drawn uniformly with replacement (empty if the set is).
    pub fn sample<R: Rng + ?Sized>(&self, size: usize, rng: &mut R) -> DemoBatch {
        let n = self.len();
        let mut batch = DemoBatch::default();
        if n == 0 {
            return batch;
        }
        let (s, a) = (self.state_dim, self.action_dim);
        batch.size = size;
        for _ in 0..size {
            let i = rng.random_range(0..n);
            batch.states.extend_from_slice(&self.states[i * s..(i + 1) * s]);
            batch.actions.extend_from_slice(&self.actions[i * a..(i + 1) * a]);
        }
        batch
    }
}

/// Settings of behaviour-cloning pre-training (notes/learnability.md: 4000 Adam steps of batch 256).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BehaviourCloningConfig {
    /// Adam steps.
    pub steps: usize,
    /// Pairs per step.
    pub batch_size: usize,
    /// Adam step size.
    pub learning_rate: f64,
}

impl Default for BehaviourCloningConfig {
    fn default() -> Self {
        Self { steps: 4000, batch_size: 256, learning_rate: 1e-3 }
    }
}

/// Fits the learner's actor to `demos` by MSE; returns the loss of every step.
pub fn behaviour_clone<R: Rng + ?Sized>(
    learner: &mut Learner,
    demos: &DemonstrationSet,
    config: &BehaviourCloningConfig,
    rng: &mut R,
) -> Vec<f32> {
    (0..config.steps)
        .map(|_| {
            let batch = demos.sample(config.batch_size, rng);
            learner.behaviour_cloning_step(&batch, config.learning_rate)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learner::LearnerConfig;
    use crate::network::{ComputeBackend, NetworkShape};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn samples_pairs_together() {
        let mut set = DemonstrationSet::new(2, 1);
        for k in 0..5 {
            let x = k as f32;
            set.push(&[x, 2.0 * x], &[-x]);
        }
        assert_eq!(set.len(), 5);
        let b = set.sample(50, &mut ChaCha8Rng::seed_from_u64(2));
        for i in 0..50 {
            assert_eq!(b.states[2 * i + 1], 2.0 * b.states[2 * i]);
            assert_eq!(b.actions[i], -b.states[2 * i]);
        }
        assert_eq!(DemonstrationSet::new(2, 1).sample(4, &mut ChaCha8Rng::seed_from_u64(2)).size, 0);
    }

    #[test]
    fn cloning_a_nonlinear_teacher_lowers_the_loss() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut set = DemonstrationSet::new(1, 1);
        for _ in 0..500 {
            let s: f32 = rng.random_range(-1.0..1.0);
            set.push(&[s], &[(3.0 * s).sin() * 0.9]);
        }
        let shape = NetworkShape { state_dim: 1, action_dim: 1, hidden: 32 };
        let mut learner = Learner::new(shape, LearnerConfig::ddpg(), ComputeBackend::default(), 4);
        let config = BehaviourCloningConfig { steps: 600, batch_size: 64, learning_rate: 3e-3 };
        let losses = behaviour_clone(&mut learner, &set, &config, &mut rng);
        let early: f32 = losses[..20].iter().sum::<f32>() / 20.0;
        let late: f32 = losses[losses.len() - 20..].iter().sum::<f32>() / 20.0;
        assert!(late < 0.01 && late < 0.2 * early, "early {early} late {late}");
    }
}
