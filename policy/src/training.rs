//! The off-policy training loop over any [`Environment`] (SPEC.md §8):
//!
//! ```text
//! per step: a = uniform in [-1,1]^A during the warm-up, else clip(π(s) + N(0, σ²)) ;
//!           project a onto what the task executes; step; store (s, a, r·scale, s', terminal);
//!           after the warm-up, `updates_per_step` learner updates on uniform batches
//! an episode ends on terminal or truncated; only terminal stops the bootstrap.
//! ```
//!
//! Plus deterministic evaluation of a policy over a list of seeds.

use std::ops::ControlFlow;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::behaviour_cloning::DemonstrationSet;
use crate::environment::Environment;
use crate::exploration::{add_gaussian_noise, uniform_action};
use crate::inference::ActorInference;
use crate::learner::Learner;
use crate::replay::{HERDING_REPLAY_CAPACITY, ReplayBuffer, Transition};

/// Settings of the loop (the learner's own are in [`crate::learner::LearnerConfig`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainingConfig {
    /// Episodes to run in [`Trainer::train`].
    pub episodes: usize,
    /// Steps of uniform random actions before the actor acts and updates begin (5000).
    pub warmup_steps: u64,
    /// Exploration σ as a fraction of each action bound (0.1).
    pub exploration_sigma: f64,
    /// Learner updates per environment step after the warm-up (1).
    pub updates_per_step: usize,
    /// Replay capacity (250k).
    pub replay_capacity: usize,
    /// Rewards are multiplied by this before they are stored (1; the reported returns are unscaled).
    pub reward_scale: f64,
    /// Demonstration pairs per TD3+BC actor update (the replay batch size when 0).
    pub demo_batch_size: usize,
    /// A guard: an episode longer than this is cut as truncated.
    pub max_episode_steps: u32,
    /// Seed of exploration, warm-up, sampling and episode seeds.
    pub seed: u64,
}

impl Default for TrainingConfig {
    fn default() -> Self {
        Self {
            episodes: 10_000,
            warmup_steps: 5000,
            exploration_sigma: 0.1,
            updates_per_step: 1,
            replay_capacity: HERDING_REPLAY_CAPACITY,
            reward_scale: 1.0,
            demo_batch_size: 0,
            max_episode_steps: u32::MAX,
            seed: 0,
        }
    }
}

/// What one episode did.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeReport<I> {
    /// 0-based index of the episode in this trainer (or in the evaluation).
    pub episode: usize,
    /// The seed given to `reset`.
    pub seed: u64,
    /// Steps taken.
    pub steps: u32,
    /// Undiscounted sum of the unscaled rewards.
    pub episode_return: f64,
    /// Ended by a terminal event.
    pub terminal: bool,
    /// Ended by truncation (a time-out or the loop's guard).
    pub truncated: bool,
    /// Environment steps so far in this trainer, this episode included.
    pub total_steps: u64,
    /// Mean critic loss over this episode's updates, if any.
    pub mean_critic_loss: Option<f32>,
    /// Mean behaviour-cloning term of this episode's TD3+BC actor updates, if any.
    pub mean_behaviour_cloning_loss: Option<f32>,
    /// The info of the last step.
    pub last_info: Option<I>,
}

/// The loop's state: learner, replay, demonstrations and generators.
pub struct Trainer {
    config: TrainingConfig,
    learner: Learner,
    replay: ReplayBuffer,
    demonstrations: Option<DemonstrationSet>,
    rng: ChaCha8Rng,
    episode_seeds: ChaCha8Rng,
    total_steps: u64,
    episodes_done: usize,
}

impl Trainer {
    /// A trainer with an empty replay buffer sized for the learner's networks.
    pub fn new(learner: Learner, config: TrainingConfig) -> Self {
        let shape = learner.shape();
        Self {
            replay: ReplayBuffer::new(config.replay_capacity, shape.state_dim, shape.action_dim),
            learner,
            demonstrations: None,
            rng: ChaCha8Rng::seed_from_u64(config.seed),
            episode_seeds: ChaCha8Rng::seed_from_u64(config.seed ^ 0xe915_0de5),
            total_steps: 0,
            episodes_done: 0,
            config,
        }
    }

    /// Uses `demos` for the TD3+BC term (when the learner has an α).
    pub fn with_demonstrations(mut self, demos: DemonstrationSet) -> Self {
        self.demonstrations = Some(demos);
        self
    }

    /// The loop settings.
    pub fn config(&self) -> &TrainingConfig {
        &self.config
    }

    /// The learner.
    pub fn learner(&self) -> &Learner {
        &self.learner
    }

    /// The learner, mutably (e.g. for behaviour-cloning pre-training).
    pub fn learner_mut(&mut self) -> &mut Learner {
        &mut self.learner
    }

    /// The learner, consuming the trainer.
    pub fn into_learner(self) -> Learner {
        self.learner
    }

    /// The replay buffer.
    pub fn replay(&self) -> &ReplayBuffer {
        &self.replay
    }

    /// The replay buffer, mutably, e.g. to seed it with demonstration transitions.
    pub fn replay_mut(&mut self) -> &mut ReplayBuffer {
        &mut self.replay
    }

    /// Environment steps taken so far.
    pub fn total_steps(&self) -> u64 {
        self.total_steps
    }

    /// Episodes run so far.
    pub fn episodes_done(&self) -> usize {
        self.episodes_done
    }

    /// Runs `config.episodes` episodes, calling `on_episode` after each; it may stop early.
    pub fn train<E, F>(&mut self, env: &mut E, mut on_episode: F)
    where
        E: Environment,
        F: FnMut(&EpisodeReport<E::Info>, &Learner) -> ControlFlow<()>,
    {
        for _ in 0..self.config.episodes {
            let report = self.run_episode(env);
            if on_episode(&report, &self.learner).is_break() {
                break;
            }
        }
    }

    /// One training episode from the next episode seed.
    pub fn run_episode<E: Environment>(&mut self, env: &mut E) -> EpisodeReport<E::Info> {
        let seed = self.episode_seeds.random::<u64>();
        let mut state = env.reset(seed);
        let mut policy = ActorInference::from_actor(&self.learner.actor());
        let (mut steps, mut episode_return) = (0u32, 0.0);
        let (mut loss_sum, mut loss_count) = (0.0f32, 0usize);
        let (mut bc_sum, mut bc_count) = (0.0f32, 0usize);
        let batch_size = self.learner.config().batch_size;
        let demo_batch = if self.config.demo_batch_size == 0 { batch_size } else { self.config.demo_batch_size };
        loop {
            let mut action = if self.total_steps < self.config.warmup_steps {
                uniform_action(env.action_dim(), &mut self.rng)
            } else {
                let mut a = policy.act(&state).to_vec();
                add_gaussian_noise(&mut a, self.config.exploration_sigma, &mut self.rng);
                a
            };
            env.project_action(&mut action);
            let outcome = env.step(&action);
            steps += 1;
            self.total_steps += 1;
            episode_return += outcome.reward;
            self.replay.push(Transition {
                state: &state,
                action: &action,
                reward: (outcome.reward * self.config.reward_scale) as f32,
                next_state: &outcome.state,
                terminal: outcome.terminal,
            });
            if self.total_steps >= self.config.warmup_steps && self.replay.len() >= batch_size {
                for _ in 0..self.config.updates_per_step {
                    let batch = self.replay.sample(batch_size, &mut self.rng);
                    let demos = self.demonstrations.as_ref().map(|d| d.sample(demo_batch, &mut self.rng));
                    let stats = self.learner.update(&batch, demos.as_ref());
                    loss_sum += stats.critic_loss;
                    loss_count += 1;
                    if let Some(bc) = stats.behaviour_cloning_loss {
                        bc_sum += bc;
                        bc_count += 1;
                    }
                    if stats.actor_loss.is_some() {
                        policy = ActorInference::from_actor(&self.learner.actor());
                    }
                }
            }
            let cut = steps >= self.config.max_episode_steps;
            if outcome.terminal || outcome.truncated || cut {
                let report = EpisodeReport {
                    episode: self.episodes_done,
                    seed,
                    steps,
                    episode_return,
                    terminal: outcome.terminal,
                    truncated: !outcome.terminal,
                    total_steps: self.total_steps,
                    mean_critic_loss: (loss_count > 0).then(|| loss_sum / loss_count as f32),
                    mean_behaviour_cloning_loss: (bc_count > 0).then(|| bc_sum / bc_count as f32),
                    last_info: Some(outcome.info),
                };
                self.episodes_done += 1;
                return report;
            }
            state = outcome.state;
        }
    }
}

/// Runs the deterministic policy (no noise) for one episode per seed, each cut at
/// `max_steps` if the task does not end it.
pub fn evaluate<E: Environment>(
    env: &mut E,
    policy: &mut ActorInference,
    seeds: &[u64],
    max_steps: u32,
) -> Vec<EpisodeReport<E::Info>> {
    let mut total_steps = 0;
    seeds
        .iter()
        .enumerate()
        .map(|(episode, &seed)| {
            let mut state = env.reset(seed);
            let (mut steps, mut episode_return) = (0u32, 0.0);
            loop {
                let mut action = policy.act(&state).to_vec();
                env.project_action(&mut action);
                let outcome = env.step(&action);
                steps += 1;
                total_steps += 1;
                episode_return += outcome.reward;
                if outcome.terminal || outcome.truncated || steps >= max_steps {
                    return EpisodeReport {
                        episode,
                        seed,
                        steps,
                        episode_return,
                        terminal: outcome.terminal,
                        truncated: !outcome.terminal,
                        total_steps,
                        mean_critic_loss: None,
                        mean_behaviour_cloning_loss: None,
                        last_info: Some(outcome.info),
                    };
                }
                state = outcome.state;
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::environment::StepOutcome;
    use crate::learner::LearnerConfig;
    use crate::network::{ComputeBackend, NetworkShape};

    /// Episodes of 3 steps: the last one is terminal for even seeds and a time-out for
    /// odd ones; the task executes at most half the proposed action; reward = step index.
    struct ThreeSteps {
        seed: u64,
        steps: u32,
    }

    impl Environment for ThreeSteps {
        type Info = u32;
        fn state_dim(&self) -> usize {
            1
        }
        fn action_dim(&self) -> usize {
            1
        }
        fn reset(&mut self, seed: u64) -> Vec<f32> {
            self.seed = seed;
            self.steps = 0;
            vec![0.0]
        }
        fn step(&mut self, _action: &[f32]) -> StepOutcome<u32> {
            self.steps += 1;
            let last = self.steps == 3;
            StepOutcome {
                state: vec![self.steps as f32],
                reward: self.steps as f64,
                terminal: last && self.seed % 2 != 1,
                truncated: last && self.seed % 2 == 1,
                info: self.steps,
            }
        }
        fn project_action(&self, action: &mut [f32]) {
            action[0] = action[0].clamp(-0.5, 0.5);
        }
    }

    #[test]
    fn stores_executed_actions_scaled_rewards_and_only_true_terminals() {
        let shape = NetworkShape { state_dim: 1, action_dim: 1, hidden: 4 };
        let learner = Learner::new(shape, LearnerConfig::ddpg(), ComputeBackend::default(), 0);
        let config =
            TrainingConfig { episodes: 8, warmup_steps: 1000, reward_scale: 0.5, seed: 3, ..TrainingConfig::default() };
        let mut trainer = Trainer::new(learner, config);
        let mut env = ThreeSteps { seed: 0, steps: 0 };
        let mut reports = Vec::new();
        trainer.train(&mut env, |r, _| {
            reports.push(r.clone());
            ControlFlow::Continue(())
        });
        assert_eq!(reports.len(), 8);
        assert_eq!(trainer.total_steps(), 24);
        let replay = trainer.replay();
        assert_eq!(replay.len(), 24);
        let mut saw_terminal = false;
        for (i, report) in reports.iter().enumerate() {
            assert_eq!((report.steps, report.episode_return, report.last_info), (3, 6.0, Some(3)));
            assert_eq!(report.terminal, report.seed % 2 == 0);
            assert_eq!(report.truncated, !report.terminal);
            for k in 0..3 {
                let t = replay.get(3 * i + k).unwrap();
                assert!(t.action[0].abs() <= 0.5, "the executed action is stored");
                assert_eq!(t.reward, 0.5 * (k + 1) as f32);
                assert_eq!(t.terminal, k == 2 && report.terminal, "time-outs are not terminal");
                saw_terminal |= t.terminal;
            }
        }
        assert!(saw_terminal && reports.iter().any(|r| r.truncated));
        assert!(reports.iter().all(|r| r.mean_critic_loss.is_none()), "no updates during the warm-up");
    }

    #[test]
    fn updates_start_after_the_warm_up() {
        let shape = NetworkShape { state_dim: 1, action_dim: 1, hidden: 4 };
        let learner =
            Learner::new(shape, LearnerConfig { batch_size: 4, ..LearnerConfig::ddpg() }, ComputeBackend::default(), 0);
        let config = TrainingConfig { episodes: 4, warmup_steps: 6, seed: 1, ..TrainingConfig::default() };
        let mut trainer = Trainer::new(learner, config);
        let mut env = ThreeSteps { seed: 0, steps: 0 };
        trainer.train(&mut env, |_, _| ControlFlow::Continue(()));
        // Steps 6..=12 update once each.
        assert_eq!(trainer.learner().updates(), 7);
    }
}
