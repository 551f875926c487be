//! Behaviour cloning: supervised regression of the actor onto the (state, action) pairs of
//! a [`DemonstrationSet`] by mean squared error, the pre-training of the `bc` and `td3bc`
//! pipelines. (The project's learnability study found that cloning the scripted strategy
//! does most of the work: 94-100 % surround after about 20 s of CPU, where pure DDPG
//! learned nothing in 37 minutes.)

use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::demonstrations::DemonstrationSet;
use crate::learner::Learner;

/// Settings of behaviour-cloning pre-training (4000 Adam steps of batch 256, step 1e-3).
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
