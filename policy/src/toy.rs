//! A small continuous-control task whose best action is known, to check that the
//! learning machinery learns independently of herding.
//!
//! [`PointToTarget`]: a point x on [-1, 1] must reach a target g drawn per episode
//! from [-0.5, 0.5]. State (x, g); action a in [-1, 1]; x' = clip(x + v a, -1, 1);
//! reward −|x' − g|; the episode is truncated (never terminal) after `horizon` steps.
//! The optimal policy is a = clip((g − x)/v, −1, 1); it is also the task's teacher, so
//! that every pipeline of [`crate::training`] can be checked on it.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::demonstrations::{Demonstrator, TeacherStep};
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

impl Demonstrator for PointToTarget {
    fn teacher_reset(&mut self, seed: u64, _index: usize, _count: usize) -> Vec<f32> {
        self.reset(seed)
    }

    fn teacher_step(&mut self, noise: &[f32]) -> TeacherStep<()> {
        let state = vec![self.position, self.target];
        let label = self.optimal_action(&state);
        let mut executed = vec![label + noise.first().copied().unwrap_or(0.0)];
        self.project_action(&mut executed);
        let outcome = self.step(&executed);
        TeacherStep { state, label: Some(vec![label]), executed, outcome }
    }

    fn succeeded(_info: &()) -> bool {
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::behaviour_cloning::BehaviourCloningConfig;
    use crate::demonstrations::DemonstrationConfig;
    use crate::learner::{Algorithm, LearnerConfig};
    use crate::training::{Pipeline, TrainingConfig, TrainingRun, evaluate};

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

    /// The loop `herd train` runs, on the toy task: `episodes` episodes of `config`, then the
    /// mean return of the deterministic actor on 40 fresh seeds against the optimum's.
    fn learns(config: TrainingConfig, episodes: usize) -> (f64, f64, Vec<Option<f32>>) {
        let mut run = TrainingRun::new(config, PointToTarget::new());
        let cloning: Vec<Option<f32>> = (0..episodes).map(|_| run.run_episode().behaviour_cloning_loss).collect();
        let seeds: Vec<u64> = (1000..1040).collect();
        let mut env = PointToTarget::new();
        let reports = evaluate(&mut env, run.policy(), &seeds, 100);
        assert!(reports.iter().all(|r| r.0 == 20 && !r.2), "20 steps, truncated, never terminal");
        let learned = reports.iter().map(|r| r.1).sum::<f64>() / seeds.len() as f64;
        let best = mean_return_of(|s| PointToTarget::new().optimal_action(s), &seeds);
        (learned, best, cloning)
    }

    fn toy(pipeline: Pipeline, algorithm: Algorithm) -> TrainingConfig {
        let base = TrainingConfig::new(pipeline, algorithm, 2);
        TrainingConfig {
            learner: LearnerConfig { discount: 0.9, ..base.learner },
            hidden: 64,
            random_warmup_steps: 400,
            reward_scale: 1.0,
            ..base
        }
    }

    #[test]
    fn ddpg_learns_point_to_target() {
        let (learned, best, _) = learns(toy(Pipeline::Pure, Algorithm::Ddpg), 150);
        assert!(learned > best - 0.3, "learned {learned} best {best}");
    }

    #[test]
    fn td3_learns_point_to_target() {
        let (learned, best, _) = learns(toy(Pipeline::Pure, Algorithm::Td3), 150);
        assert!(learned > best - 0.3, "learned {learned} best {best}");
    }

    /// The `td3bc` pipeline as `herd train` runs it: teacher demonstrations seed the replay,
    /// behaviour cloning, the critics warm up with the actor frozen, then TD3+BC. (Without
    /// the warm-up, 40 episodes of fine-tuning against fresh critics took this actor from
    /// near the optimum to a mean return of −4.9 against −0.72: the collapse the frozen
    /// phase is there to prevent.)
    #[test]
    fn td3_bc_from_the_teacher_with_a_critic_warm_up_stays_near_optimal() {
        let config = TrainingConfig {
            demonstrations: DemonstrationConfig { episodes: 100, ..DemonstrationConfig::default() },
            behaviour_cloning: BehaviourCloningConfig { steps: 300, batch_size: 64, learning_rate: 3e-3 },
            actor_frozen_steps: 800,
            ..toy(Pipeline::Td3bc, Algorithm::Td3)
        };
        let (learned, best, cloning) = learns(config, 60);
        assert!(learned > best - 0.3, "learned {learned} best {best}");
        assert!(cloning[..39].iter().all(Option::is_none), "no actor update while frozen: {cloning:?}");
        let late = &cloning[cloning.len() - 10..];
        assert!(late.iter().all(|l| l.is_some_and(|l| l < 0.01)), "the cloning term is used and small: {cloning:?}");
    }
}
