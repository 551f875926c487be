//! The herding training pipelines (notes/learnability.md):
//!
//! ```text
//! pure:   random warm-up, then DDPG/TD3 from scratch (the paper's route)
//! bc:     scripted demonstrations -> behaviour cloning -> critic warm-up with the actor
//!         frozen -> plain DDPG/TD3 fine-tuning (the naive route; it tends to collapse)
//! td3bc:  as bc, but the fine-tuning keeps the BC term on demonstration states
//!         (TD3+BC, α = 2.5)
//! ```
//! Demonstrations come from `herding::scripted::ScriptedStrategy` on the training
//! environment: a share of the episodes with Gaussian action noise, every pair labelled
//! with the clean scripted action. Their transitions also seed the replay (bc, td3bc).
//! Rewards are stored multiplied by `reward_scale` (1/100); reported returns are unscaled.
//!
//! During the frozen phase the learner runs with an infinite policy delay (critic
//! updates only) and the targets follow by the usual soft update.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

use crate::action_map::ACTION_COMPONENTS;
use crate::behaviour_cloning::{BehaviourCloningConfig, DemonstrationSet, behaviour_clone};
use crate::environment::Environment;
use crate::exploration::{add_gaussian_noise, uniform_action};
use crate::herding_env::{HerdingEnv, HerdingStepInfo};
use crate::inference::ActorInference;
use crate::learner::{Algorithm, Learner, LearnerConfig};
use crate::network::{Actor, ComputeBackend, CriticSet, NetworkShape};
use crate::replay::{HERDING_REPLAY_CAPACITY, ReplayBuffer, Transition};
use crate::state_encoding::STATE_FEATURES;

/// Which route the training takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Pipeline {
    /// RL from scratch, no demonstrations.
    Pure,
    /// Behaviour cloning, then plain RL fine-tuning.
    Bc,
    /// Behaviour cloning, then RL fine-tuning with the BC term kept (TD3+BC).
    Td3bc,
}

impl Pipeline {
    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Pipeline::Pure => "pure",
            Pipeline::Bc => "bc",
            Pipeline::Td3bc => "td3bc",
        }
    }

    /// Whether the pipeline starts from scripted demonstrations.
    pub fn uses_demonstrations(self) -> bool {
        self != Pipeline::Pure
    }
}

/// Settings of a pipeline run.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PipelineConfig {
    /// The route.
    pub pipeline: Pipeline,
    /// DDPG or TD3.
    pub algorithm: Algorithm,
    /// Seed of everything (networks, demonstrations, exploration, episode seeds).
    pub seed: u64,
    /// Scripted demonstration episodes (bc, td3bc).
    pub demo_episodes: usize,
    /// Share of the demonstration episodes run with action noise.
    pub demo_noisy_fraction: f64,
    /// σ of that noise, normalised units.
    pub demo_sigma: f64,
    /// Behaviour-cloning pre-training.
    pub behaviour_cloning: BehaviourCloningConfig,
    /// Environment steps of RL with the actor frozen while the critic warms up (bc, td3bc).
    pub actor_frozen_steps: u64,
    /// Uniform random warm-up steps (pure only).
    pub random_warmup_steps: u64,
    /// Exploration σ as a fraction of each action bound.
    pub exploration_sigma: f64,
    /// Rewards are stored multiplied by this (1/100).
    pub reward_scale: f64,
    /// Learner updates per environment step.
    pub updates_per_step: usize,
    /// Replay capacity.
    pub replay_capacity: usize,
    /// α of TD3+BC.
    pub behaviour_cloning_alpha: f64,
    /// Adam step of the actor in RL (SPEC.md §8: 1e-3).
    pub actor_learning_rate: f64,
}

impl PipelineConfig {
    /// The defaults of notes/learnability.md for `pipeline` with `algorithm`.
    pub fn new(pipeline: Pipeline, algorithm: Algorithm, seed: u64) -> Self {
        Self {
            pipeline,
            algorithm,
            seed,
            demo_episodes: 400,
            demo_noisy_fraction: 0.5,
            demo_sigma: 0.1,
            behaviour_cloning: BehaviourCloningConfig::default(),
            actor_frozen_steps: 30_000,
            random_warmup_steps: 5000,
            exploration_sigma: 0.1,
            reward_scale: 0.01,
            updates_per_step: 1,
            replay_capacity: HERDING_REPLAY_CAPACITY,
            behaviour_cloning_alpha: 2.5,
            actor_learning_rate: 1e-3,
        }
    }

    /// The learner settings of the fine-tuning (after the frozen phase).
    pub fn learner_config(&self) -> LearnerConfig {
        let base = match self.algorithm {
            Algorithm::Ddpg => LearnerConfig::ddpg(),
            Algorithm::Td3 => LearnerConfig::td3(),
        };
        let alpha = (self.pipeline == Pipeline::Td3bc).then_some(self.behaviour_cloning_alpha);
        LearnerConfig { behaviour_cloning_alpha: alpha, actor_learning_rate: self.actor_learning_rate, ..base }
    }
}

/// What the demonstrations were.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct DemonstrationStats {
    /// Episodes run.
    pub episodes: usize,
    /// Episodes that ended surrounded.
    pub surrounded: usize,
    /// Labelled pairs.
    pub pairs: usize,
    /// Transitions pushed into the replay.
    pub transitions: usize,
}

/// Runs the scripted teacher for `episodes` episodes (seeds from `rng`); the first
/// `noisy_fraction` of them add Gaussian noise σ to every executed action (one vector
/// for the team). Labelled pairs go into `demos`; transitions (executed action, scaled
/// reward) into `replay` when given.
pub fn collect_demonstrations<R: Rng + ?Sized>(
    env: &mut HerdingEnv,
    episodes: usize,
    noisy_fraction: f64,
    sigma: f64,
    reward_scale: f64,
    demos: &mut DemonstrationSet,
    mut replay: Option<&mut ReplayBuffer>,
    rng: &mut R,
) -> DemonstrationStats {
    let noisy = (episodes as f64 * noisy_fraction.clamp(0.0, 1.0)).round() as usize;
    let normal = Normal::new(0.0f64, sigma.max(0.0)).ok();
    let mut stats = DemonstrationStats { episodes, ..DemonstrationStats::default() };
    for episode in 0..episodes {
        env.reset(rng.random());
        loop {
            let noise: [f32; ACTION_COMPONENTS] = match (&normal, episode < noisy && sigma > 0.0) {
                (Some(n), true) => std::array::from_fn(|_| n.sample(rng) as f32),
                _ => [0.0; ACTION_COMPONENTS],
            };
            let step = env.step_teacher(noise);
            if let Some(label) = step.label {
                demos.push(&step.state, &label);
                stats.pairs += 1;
            }
            if let Some(replay) = replay.as_deref_mut() {
                replay.push(Transition {
                    state: &step.state,
                    action: &step.executed,
                    reward: (step.outcome.reward * reward_scale) as f32,
                    next_state: &step.outcome.state,
                    terminal: step.outcome.terminal,
                });
                stats.transitions += 1;
            }
            if step.outcome.terminal || step.outcome.truncated {
                stats.surrounded += usize::from(step.outcome.info.surrounded());
                break;
            }
        }
    }
    stats
}

/// One training episode, for the log.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpisodeLog {
    /// 0-based episode index (continuing across a resume).
    pub episode: usize,
    /// Steps.
    pub steps: u32,
    /// Undiscounted unscaled return.
    pub episode_return: f64,
    /// The last step's facts (outcome, start, hidden source).
    pub info: HerdingStepInfo,
    /// Mean critic loss of the episode's updates.
    pub critic_loss: Option<f32>,
    /// Mean BC term of the episode's actor updates.
    pub behaviour_cloning_loss: Option<f32>,
    /// Environment steps of RL so far (demonstrations not counted).
    pub total_steps: u64,
    /// Whether the actor was still frozen at the end of the episode.
    pub actor_frozen: bool,
}

/// A pipeline run: the environment, learner, replay and demonstrations.
pub struct PipelineRun {
    config: PipelineConfig,
    env: HerdingEnv,
    learner: Learner,
    replay: ReplayBuffer,
    demos: Option<DemonstrationSet>,
    rng: ChaCha8Rng,
    episode_seeds: ChaCha8Rng,
    policy: ActorInference,
    total_steps: u64,
    episodes_done: usize,
    frozen: bool,
    random_warmup: u64,
    /// What the demonstrations were, when collected.
    pub demonstration_stats: Option<DemonstrationStats>,
    /// BC losses (first and last 100-step means), when behaviour cloning ran.
    pub behaviour_cloning_loss: Option<(f32, f32)>,
}

fn frozen_config(config: LearnerConfig) -> LearnerConfig {
    LearnerConfig { policy_delay: usize::MAX, ..config }
}

fn mean(values: &[f32]) -> f32 {
    if values.is_empty() { 0.0 } else { values.iter().sum::<f32>() / values.len() as f32 }
}

impl PipelineRun {
    /// A fresh run: demonstrations and behaviour cloning happen here (bc, td3bc).
    pub fn new(config: PipelineConfig, env: HerdingEnv) -> Self {
        Self::build(config, env, None, 0)
    }

    /// A run that continues from trained networks after `episodes_done` episodes: no
    /// behaviour cloning, no frozen phase and no random warm-up; td3bc collects fresh
    /// demonstrations for its BC term.
    pub fn resume(
        config: PipelineConfig,
        env: HerdingEnv,
        actor: Actor,
        critics: Option<CriticSet>,
        episodes_done: usize,
    ) -> Self {
        Self::build(config, env, Some((actor, critics)), episodes_done)
    }

    fn build(
        config: PipelineConfig,
        mut env: HerdingEnv,
        networks: Option<(Actor, Option<CriticSet>)>,
        episodes_done: usize,
    ) -> Self {
        let backend = ComputeBackend::default();
        let shape = NetworkShape::default();
        let learner_config = config.learner_config();
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        let mut replay = ReplayBuffer::new(config.replay_capacity, STATE_FEATURES, ACTION_COMPONENTS);
        let resumed = networks.is_some();
        let mut learner = match networks {
            Some((actor, critics)) => {
                let critics = critics.unwrap_or_else(|| {
                    CriticSet::new(
                        shape,
                        learner_config.critic_count(),
                        config.seed.wrapping_add(1000),
                        &backend.device(),
                    )
                });
                Learner::from_networks(actor, critics, learner_config, backend, config.seed)
            }
            None => Learner::new(shape, learner_config, backend, config.seed),
        };
        let (mut demos, mut demonstration_stats, mut bc_loss) = (None, None, None);
        if config.pipeline.uses_demonstrations() {
            let mut set = DemonstrationSet::new(STATE_FEATURES, ACTION_COMPONENTS);
            let fixed = env.config().fixed_hidden_episodes;
            // Demonstrations see both attacker sets, without advancing the curriculum.
            let counter = env.episodes_started();
            env.set_episodes_started(if resumed { counter } else { fixed.saturating_sub(config.demo_episodes / 2) });
            let stats = collect_demonstrations(
                &mut env,
                config.demo_episodes,
                config.demo_noisy_fraction,
                config.demo_sigma,
                config.reward_scale,
                &mut set,
                (!resumed).then_some(&mut replay),
                &mut rng,
            );
            env.set_episodes_started(counter);
            demonstration_stats = Some(stats);
            if !resumed {
                let losses = behaviour_clone(&mut learner, &set, &config.behaviour_cloning, &mut rng);
                let k = losses.len().min(100);
                bc_loss = Some((mean(&losses[..k]), mean(&losses[losses.len() - k..])));
            }
            demos = Some(set);
        }
        let frozen = !resumed && config.pipeline.uses_demonstrations() && config.actor_frozen_steps > 0;
        // Fresh optimisers after cloning; an infinite policy delay while frozen.
        let config_now = if frozen { frozen_config(learner_config) } else { learner_config };
        learner = Learner::from_networks(learner.actor(), learner.critics(), config_now, backend, config.seed);
        env.set_episodes_started(episodes_done);
        let random_warmup =
            if resumed || config.pipeline.uses_demonstrations() { 0 } else { config.random_warmup_steps };
        let policy = ActorInference::from_actor(&learner.actor());
        Self {
            episode_seeds: ChaCha8Rng::seed_from_u64(config.seed ^ 0xe915_0de5 ^ episodes_done as u64),
            config,
            env,
            learner,
            replay,
            demos,
            rng,
            policy,
            total_steps: 0,
            episodes_done,
            frozen,
            random_warmup,
            demonstration_stats,
            behaviour_cloning_loss: bc_loss,
        }
    }

    /// The settings.
    pub fn config(&self) -> &PipelineConfig {
        &self.config
    }

    /// The learner.
    pub fn learner(&self) -> &Learner {
        &self.learner
    }

    /// The environment.
    pub fn env(&self) -> &HerdingEnv {
        &self.env
    }

    /// Episodes done (including those before a resume).
    pub fn episodes_done(&self) -> usize {
        self.episodes_done
    }

    /// Environment steps of RL so far.
    pub fn total_steps(&self) -> u64 {
        self.total_steps
    }

    /// The demonstrations, when the pipeline uses them.
    pub fn demonstrations(&self) -> Option<&DemonstrationSet> {
        self.demos.as_ref()
    }

    /// Ends the frozen phase once its steps are done: the learner continues with the
    /// fine-tuning settings from the current networks.
    fn maybe_unfreeze(&mut self) {
        if self.frozen && self.total_steps >= self.config.actor_frozen_steps {
            self.frozen = false;
            self.learner = Learner::from_networks(
                self.learner.actor(),
                self.learner.critics(),
                self.config.learner_config(),
                ComputeBackend::default(),
                self.config.seed.wrapping_add(self.total_steps),
            );
        }
    }

    /// One training episode.
    pub fn run_episode(&mut self) -> EpisodeLog {
        let seed = self.episode_seeds.random::<u64>();
        let mut state = self.env.reset(seed);
        self.env.set_team_actor(self.policy.clone());
        let batch_size = self.learner.config().batch_size;
        let (mut steps, mut episode_return) = (0u32, 0.0);
        let (mut loss_sum, mut loss_count, mut bc_sum, mut bc_count) = (0.0f32, 0usize, 0.0f32, 0usize);
        loop {
            let mut action = if self.total_steps < self.random_warmup {
                uniform_action(ACTION_COMPONENTS, &mut self.rng)
            } else {
                let mut a = self.policy.act(&state).to_vec();
                add_gaussian_noise(&mut a, self.config.exploration_sigma, &mut self.rng);
                a
            };
            self.env.project_action(&mut action);
            let outcome = self.env.step(&action);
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
            if self.total_steps >= self.random_warmup && self.replay.len() >= batch_size {
                let mut actor_changed = false;
                for _ in 0..self.config.updates_per_step {
                    let batch = self.replay.sample(batch_size, &mut self.rng);
                    let demo_batch = self.demos.as_ref().map(|d| d.sample(batch_size, &mut self.rng));
                    let stats = self.learner.update(&batch, demo_batch.as_ref());
                    if self.frozen {
                        self.learner.update_targets(self.learner.config().target_rate);
                    }
                    loss_sum += stats.critic_loss;
                    loss_count += 1;
                    if let Some(bc) = stats.behaviour_cloning_loss {
                        bc_sum += bc;
                        bc_count += 1;
                    }
                    actor_changed |= stats.actor_loss.is_some();
                }
                if actor_changed {
                    self.policy = ActorInference::from_actor(&self.learner.actor());
                }
            }
            self.maybe_unfreeze();
            if outcome.terminal || outcome.truncated {
                let log = EpisodeLog {
                    episode: self.episodes_done,
                    steps,
                    episode_return,
                    info: outcome.info,
                    critic_loss: (loss_count > 0).then(|| loss_sum / loss_count as f32),
                    behaviour_cloning_loss: (bc_count > 0).then(|| bc_sum / bc_count as f32),
                    total_steps: self.total_steps,
                    actor_frozen: self.frozen,
                };
                self.episodes_done += 1;
                return log;
            }
            state = outcome.state;
        }
    }
}
