//! A small continuous-control task whose best action is known, to check that the
//! learning machinery learns independently of herding.
//!
//! [`PointToTarget`]: a point x on [-1, 1] must reach a target g drawn per episode
//! from [-0.5, 0.5]. State (x, g); action a in [-1, 1]; x' = clip(x + v a, -1, 1);
//! reward −|x' − g|; the episode is truncated (never terminal) after `horizon` steps.
//! The optimal policy is a = clip((g − x)/v, −1, 1).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::environment::{Environment, StepOutcome};

/// The 1-D point-to-target task.
#[derive(Clone, Debug)]
pub struct PointToTarget {
    /// Largest move per step (v).
    pub speed: f32,
    /// Steps per episode.
    pub horizon: u32,
    position: f32,
    target: f32,
    steps: u32,
}

impl PointToTarget {
    /// The task with v = 0.2 and 20 steps.
    pub fn new() -> Self {
        Self { speed: 0.2, horizon: 20, position: 0.0, target: 0.0, steps: 0 }
    }

    /// The optimal action for a state (x, g).
    pub fn optimal_action(&self, state: &[f32]) -> f32 {
        ((state[1] - state[0]) / self.speed).clamp(-1.0, 1.0)
    }
}

impl Default for PointToTarget {
    fn default() -> Self {
        Self::new()
    }
}

impl Environment for PointToTarget {
    type Info = ();

    fn state_dim(&self) -> usize {
        2
    }

    fn action_dim(&self) -> usize {
        1
    }

    fn reset(&mut self, seed: u64) -> Vec<f32> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        self.position = rng.random_range(-1.0..1.0);
        self.target = rng.random_range(-0.5..0.5);
        self.steps = 0;
        vec![self.position, self.target]
    }

    fn step(&mut self, action: &[f32]) -> StepOutcome<()> {
        self.position = (self.position + self.speed * action[0].clamp(-1.0, 1.0)).clamp(-1.0, 1.0);
        self.steps += 1;
        StepOutcome {
            state: vec![self.position, self.target],
            reward: -((self.position - self.target).abs() as f64),
            terminal: false,
            truncated: self.steps >= self.horizon,
            info: (),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learner::{Learner, LearnerConfig};
    use crate::network::{ComputeBackend, NetworkShape};
    use crate::training::{Trainer, TrainingConfig, evaluate};
    use std::ops::ControlFlow;

    fn mean_return_of(policy: impl Fn(&[f32]) -> f32, seeds: &[u64]) -> f64 {
        let mut env = PointToTarget::new();
        let mut total = 0.0;
        for &seed in seeds {
            let mut s = env.reset(seed);
            loop {
                let out = env.step(&[policy(&s)]);
                total += out.reward;
                if out.truncated {
                    break;
                }
                s = out.state;
            }
        }
        total / seeds.len() as f64
    }

    #[test]
    fn optimal_policy_beats_standing_still() {
        let env = PointToTarget::new();
        let seeds: Vec<u64> = (0..50).collect();
        let best = mean_return_of(|s| env.optimal_action(s), &seeds);
        let still = mean_return_of(|_| 0.0, &seeds);
        assert!(best > still + 4.0, "best {best} still {still}");
    }

    fn learns(config: LearnerConfig) -> (f64, f64) {
        let shape = NetworkShape { state_dim: 2, action_dim: 1, hidden: 64 };
        let learner = Learner::new(shape, LearnerConfig { discount: 0.9, ..config }, ComputeBackend::default(), 1);
        let training = TrainingConfig { episodes: 150, warmup_steps: 400, seed: 2, ..TrainingConfig::default() };
        let mut trainer = Trainer::new(learner, training);
        let mut env = PointToTarget::new();
        trainer.train(&mut env, |_, _| ControlFlow::Continue(()));
        let mut policy = crate::inference::ActorInference::from_actor(&trainer.learner().actor());
        let seeds: Vec<u64> = (1000..1040).collect();
        let reports = evaluate(&mut env, &mut policy, &seeds, 100);
        let learned = reports.iter().map(|r| r.episode_return).sum::<f64>() / seeds.len() as f64;
        let best = mean_return_of(|s| env.optimal_action(s), &seeds);
        assert!(reports.iter().all(|r| r.truncated && !r.terminal && r.steps == 20));
        (learned, best)
    }

    #[test]
    fn ddpg_learns_point_to_target() {
        let (learned, best) = learns(LearnerConfig::ddpg());
        assert!(learned > best - 0.3, "learned {learned} best {best}");
    }

    #[test]
    fn td3_learns_point_to_target() {
        let (learned, best) = learns(LearnerConfig::td3());
        assert!(learned > best - 0.3, "learned {learned} best {best}");
    }

    #[test]
    fn td3_bc_from_demonstrations_stays_near_optimal() {
        use crate::behaviour_cloning::{BehaviourCloningConfig, DemonstrationSet, behaviour_clone};
        let env = PointToTarget::new();
        let mut demos = DemonstrationSet::new(2, 1);
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for _ in 0..2000 {
            let s = [rng.random_range(-1.0..1.0), rng.random_range(-0.5..0.5)];
            demos.push(&s, &[env.optimal_action(&s)]);
        }
        let shape = NetworkShape { state_dim: 2, action_dim: 1, hidden: 64 };
        let config = LearnerConfig { discount: 0.9, ..LearnerConfig::td3_bc() };
        let mut learner = Learner::new(shape, config, ComputeBackend::default(), 1);
        let bc = BehaviourCloningConfig { steps: 300, batch_size: 64, learning_rate: 3e-3 };
        behaviour_clone(&mut learner, &demos, &bc, &mut rng);
        let training = TrainingConfig { episodes: 40, warmup_steps: 0, seed: 2, ..TrainingConfig::default() };
        let mut trainer = Trainer::new(learner, training).with_demonstrations(demos);
        let mut env = PointToTarget::new();
        let mut bc_losses = Vec::new();
        trainer.train(&mut env, |report, _| {
            bc_losses.push(report.mean_behaviour_cloning_loss);
            ControlFlow::Continue(())
        });
        let mut policy = crate::inference::ActorInference::from_actor(&trainer.learner().actor());
        let seeds: Vec<u64> = (1000..1040).collect();
        let learned = evaluate(&mut env, &mut policy, &seeds, 100).iter().map(|r| r.episode_return).sum::<f64>() / 40.0;
        let best = mean_return_of(|s| env.optimal_action(s), &seeds);
        assert!(learned > best - 0.3, "learned {learned} best {best}");
        let late = &bc_losses[bc_losses.len() - 10..];
        assert!(late.iter().all(|l| l.is_some_and(|l| l < 0.01)), "the BC term is used and small: {bc_losses:?}");
    }
}
