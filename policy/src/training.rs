//! The training loop of the project: off-policy RL over any [`Environment`] that has a
//! teacher ([`Demonstrator`]), along one of three pipelines (SPEC.md §8):
//!
//! ```text
//! pure:   uniform random warm-up, then DDPG/TD3 from scratch (the paper's route)
//! bc:     teacher demonstrations -> behaviour cloning -> critic warm-up with the actor
//!         frozen -> plain DDPG/TD3 fine-tuning (it tends to collapse)
//! td3bc:  as bc, but the fine-tuning keeps the cloning term on demonstration states
//!         (TD3+BC, α = 2.5)
//! ```
//!
//! Per step:
//! ```text
//! a = uniform in [-1,1]^A during the warm-up, else clip(π(s) + N(0, σ²))
//! project a onto what the task executes; step; store (s, a, r·scale, s', terminal)
//! after the warm-up, `updates_per_step` learner updates on uniform batches (TD3+BC: each
//! with a demonstration batch); while the actor is frozen, critic updates only
//! ```
//! An episode ends on terminal or truncated; only terminal stops the bootstrap. The
//! demonstrations' transitions also seed the replay (bc, td3bc). Rewards are stored times
//! `reward_scale`; the reported returns are unscaled.
//!
//! `herd train` runs this loop through [`crate::herding_training`]; the learning tests
//! ([`crate::toy`]) run the same loop on a task with a known optimum.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::behaviour_cloning::{BehaviourCloningConfig, behaviour_clone};
use crate::demonstrations::{
    DemonstrationConfig, DemonstrationSet, DemonstrationStats, Demonstrator, collect_demonstrations,
};
use crate::environment::Environment;
use crate::exploration::{add_gaussian_noise, uniform_action};
use crate::inference::ActorInference;
use crate::learner::{Algorithm, Learner, LearnerConfig};
use crate::network::{Actor, ComputeBackend, CriticSet, NetworkShape};
use crate::replay::{HERDING_REPLAY_CAPACITY, ReplayBuffer, Transition};

/// Which route the training takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Pipeline {
    /// RL from scratch, no demonstrations.
    Pure,
    /// Behaviour cloning, then plain RL fine-tuning.
    Bc,
    /// Behaviour cloning, then RL fine-tuning with the cloning term kept (TD3+BC).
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

    /// Whether the pipeline starts from the teacher's demonstrations.
    pub fn uses_demonstrations(self) -> bool {
        self != Pipeline::Pure
    }
}

/// α of the td3bc fine-tuning (TD3+BC's own default is 2.5; see [`TrainingConfig::new`]).
pub const FINE_TUNING_ALPHA: f64 = 0.5;
/// The actor's Adam step in the td3bc fine-tuning (SPEC.md §8's learner: 1e-3).
pub const FINE_TUNING_ACTOR_LEARNING_RATE: f64 = 1e-4;

/// Settings of a training run.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainingConfig {
    /// The route.
    pub pipeline: Pipeline,
    /// The learner of the RL phase (its α is set for td3bc by [`TrainingConfig::new`]).
    pub learner: LearnerConfig,
    /// Width of both hidden layers (128).
    pub hidden: usize,
    /// Seed of everything (networks, demonstrations, exploration, episode seeds).
    pub seed: u64,
    /// The teacher's demonstrations (bc, td3bc).
    pub demonstrations: DemonstrationConfig,
    /// Behaviour-cloning pre-training (bc, td3bc).
    pub behaviour_cloning: BehaviourCloningConfig,
    /// Environment steps of RL with the actor frozen while the critic warms up (bc, td3bc).
    pub actor_frozen_steps: u64,
    /// Uniform random warm-up steps (pure only).
    pub random_warmup_steps: u64,
    /// Exploration σ as a fraction of each action bound (0.1).
    pub exploration_sigma: f64,
    /// Rewards are stored multiplied by this (herding: 1/100).
    pub reward_scale: f64,
    /// Learner updates per environment step (1).
    pub updates_per_step: usize,
    /// Replay capacity (250k).
    pub replay_capacity: usize,
}

impl TrainingConfig {
    /// The herding defaults for `pipeline` with `algorithm` (the project's learnability study:
    /// 400 demonstration episodes, half of them noisy, 4000 cloning steps, 30k frozen steps,
    /// rewards times 1/100; a pure run warms up on 5000 random steps).
    ///
    /// The td3bc fine-tuning takes smaller, more anchored actor steps than SPEC.md §8's
    /// learner: Adam 1e-4 instead of 1e-3 and α = [`FINE_TUNING_ALPHA`] instead of TD3+BC's
    /// 2.5. With either one alone, runs from behind still collapsed after the frozen phase
    /// (success over 100 episodes 1.00 → 0.13 with 1e-4 and α 2.5, 1.00 → 0.55 with 1e-3 and
    /// α 1). With 1e-4 and α 1, 19 of 20 runs of `herd experiment rewards --seeds 5` held
    /// and one fell 12 points in its last episodes, its critic overestimating the start
    /// (Q 4.5 against a return of 2.3); with α 0.5 that run held (RESULTS.md §3).
    pub fn new(pipeline: Pipeline, algorithm: Algorithm, seed: u64) -> Self {
        let base = match algorithm {
            Algorithm::Ddpg => LearnerConfig::ddpg(),
            Algorithm::Td3 => LearnerConfig::td3(),
        };
        let (alpha, actor_learning_rate) = match pipeline {
            Pipeline::Td3bc => (Some(FINE_TUNING_ALPHA), FINE_TUNING_ACTOR_LEARNING_RATE),
            Pipeline::Pure | Pipeline::Bc => (None, base.actor_learning_rate),
        };
        Self {
            pipeline,
            learner: LearnerConfig { behaviour_cloning_alpha: alpha, actor_learning_rate, ..base },
            hidden: NetworkShape::default().hidden,
            seed,
            demonstrations: DemonstrationConfig::default(),
            behaviour_cloning: BehaviourCloningConfig::default(),
            actor_frozen_steps: 30_000,
            random_warmup_steps: 5000,
            exploration_sigma: 0.1,
            reward_scale: 0.01,
            updates_per_step: 1,
            replay_capacity: HERDING_REPLAY_CAPACITY,
        }
    }
}

/// What one training episode did.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeReport<I> {
    /// 0-based episode index (continuing across a resume).
    pub episode: usize,
    /// The seed given to `reset`.
    pub seed: u64,
    /// Steps taken.
    pub steps: u32,
    /// Undiscounted sum of the unscaled rewards.
    pub episode_return: f64,
    /// Ended by a terminal event.
    pub terminal: bool,
    /// Ended by truncation (a time-out).
    pub truncated: bool,
    /// Environment steps of RL so far, this episode included (demonstrations not counted).
    pub total_steps: u64,
    /// Mean critic loss of the episode's updates, if any.
    pub critic_loss: Option<f32>,
    /// Mean Q_1(s, a) over the episode's update batches, if any (scaled reward units).
    pub mean_q: Option<f32>,
    /// Mean actor loss of the episode's actor updates, if any.
    pub actor_loss: Option<f32>,
    /// Mean cloning term of the episode's TD3+BC actor updates, if any.
    pub behaviour_cloning_loss: Option<f32>,
    /// Q_1(s_0, a_0): what the critic expected of the episode's first state and action,
    /// before the episode (scaled reward units).
    pub start_q: f32,
    /// Σ γ^t r_t·scale: what the episode returned from s_0, discounted and scaled as the
    /// critic's targets are. For a terminal episode this is what `start_q` estimated, so
    /// their difference is the critic's error (positive: overestimation); a truncated
    /// episode's tail is missing.
    pub discounted_return: f64,
    /// Whether the actor was still frozen at the end of the episode.
    pub actor_frozen: bool,
    /// The task's facts of the last step.
    pub info: I,
}

/// Running means of the update statistics of one episode.
#[derive(Clone, Copy, Debug, Default)]
struct EpisodeMeans {
    critic: (f32, usize),
    q: (f32, usize),
    actor: (f32, usize),
    cloning: (f32, usize),
}

impl EpisodeMeans {
    fn add(slot: &mut (f32, usize), value: Option<f32>) {
        if let Some(v) = value {
            slot.0 += v;
            slot.1 += 1;
        }
    }

    fn mean(slot: (f32, usize)) -> Option<f32> {
        (slot.1 > 0).then(|| slot.0 / slot.1 as f32)
    }
}

/// A training run: the environment, the learner, the replay and the demonstrations.
pub struct TrainingRun<E: Environment> {
    config: TrainingConfig,
    env: E,
    learner: Learner,
    replay: ReplayBuffer,
    demonstrations: Option<DemonstrationSet>,
    rng: ChaCha8Rng,
    episode_seeds: ChaCha8Rng,
    policy: ActorInference,
    total_steps: u64,
    episodes_done: usize,
    frozen: bool,
    random_warmup: u64,
    /// What the demonstrations were, when collected.
    pub demonstration_stats: Option<DemonstrationStats>,
    /// Behaviour-cloning losses (means of the first and last 100 steps), when it ran.
    pub behaviour_cloning_loss: Option<(f32, f32)>,
}

fn mean(values: &[f32]) -> f32 {
    if values.is_empty() { 0.0 } else { values.iter().sum::<f32>() / values.len() as f32 }
}

impl<E: Demonstrator> TrainingRun<E> {
    /// A fresh run: demonstrations, behaviour cloning and the frozen phase as the pipeline says.
    pub fn new(config: TrainingConfig, env: E) -> Self {
        Self::build(config, env, None, 0)
    }

    /// A run that continues from trained networks after `episodes_done` episodes: no
    /// behaviour cloning and no random warm-up; td3bc collects fresh demonstrations for its
    /// cloning term (without seeding the replay). Without `critics` (an actor-only model,
    /// such as the shipped one) the critics start fresh and the actor stays frozen for the
    /// first `actor_frozen_steps` while they warm up, whatever the pipeline: an untrained
    /// critic's gradient would otherwise undo the actor from its first update.
    pub fn resume(
        config: TrainingConfig,
        env: E,
        actor: Actor,
        critics: Option<CriticSet>,
        episodes_done: usize,
    ) -> Self {
        Self::build(config, env, Some((actor, critics)), episodes_done)
    }

    fn build(
        config: TrainingConfig,
        mut env: E,
        networks: Option<(Actor, Option<CriticSet>)>,
        episodes_done: usize,
    ) -> Self {
        let backend = ComputeBackend::default();
        let shape = NetworkShape { state_dim: env.state_dim(), action_dim: env.action_dim(), hidden: config.hidden };
        let learner_config = config.learner;
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        let mut replay = ReplayBuffer::new(config.replay_capacity, shape.state_dim, shape.action_dim);
        let resumed = networks.is_some();
        let fresh_critics = matches!(networks, Some((_, None)));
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
        let (mut demonstrations, mut demonstration_stats, mut behaviour_cloning_loss) = (None, None, None);
        if config.pipeline.uses_demonstrations() {
            let mut set = DemonstrationSet::new(shape.state_dim, shape.action_dim);
            let seed_replay = (!resumed).then_some(&mut replay);
            let stats = collect_demonstrations(
                &mut env,
                &config.demonstrations,
                config.reward_scale,
                &mut set,
                seed_replay,
                &mut rng,
            );
            demonstration_stats = Some(stats);
            if !resumed {
                let losses = behaviour_clone(&mut learner, &set, &config.behaviour_cloning, &mut rng);
                let k = losses.len().min(100);
                behaviour_cloning_loss = Some((mean(&losses[..k]), mean(&losses[losses.len() - k..])));
            }
            demonstrations = Some(set);
        }
        let frozen =
            config.actor_frozen_steps > 0 && ((!resumed && config.pipeline.uses_demonstrations()) || fresh_critics);
        // Fresh optimisers after cloning; an infinite policy delay while frozen.
        let config_now = if frozen { frozen_config(learner_config) } else { learner_config };
        learner = Learner::from_networks(learner.actor(), learner.critics(), config_now, backend, config.seed);
        let random_warmup =
            if resumed || config.pipeline.uses_demonstrations() { 0 } else { config.random_warmup_steps };
        let policy = ActorInference::from_actor(&learner.actor());
        env.policy_changed(&policy);
        Self {
            episode_seeds: ChaCha8Rng::seed_from_u64(config.seed ^ 0xe915_0de5 ^ episodes_done as u64),
            config,
            env,
            learner,
            replay,
            demonstrations,
            rng,
            policy,
            total_steps: 0,
            episodes_done,
            frozen,
            random_warmup,
            demonstration_stats,
            behaviour_cloning_loss,
        }
    }
}

/// The learner settings while the actor is frozen: critic updates only.
fn frozen_config(config: LearnerConfig) -> LearnerConfig {
    LearnerConfig { policy_delay: usize::MAX, ..config }
}

impl<E: Environment> TrainingRun<E> {
    /// The settings.
    pub fn config(&self) -> &TrainingConfig {
        &self.config
    }

    /// The learner.
    pub fn learner(&self) -> &Learner {
        &self.learner
    }

    /// The current actor, ready for inference.
    pub fn policy(&self) -> &ActorInference {
        &self.policy
    }

    /// The environment.
    pub fn env(&self) -> &E {
        &self.env
    }

    /// The replay buffer.
    pub fn replay(&self) -> &ReplayBuffer {
        &self.replay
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
        self.demonstrations.as_ref()
    }

    /// Ends the frozen phase once its steps are done: the learner continues with the
    /// fine-tuning settings from the current networks.
    fn maybe_unfreeze(&mut self) {
        if self.frozen && self.total_steps >= self.config.actor_frozen_steps {
            self.frozen = false;
            self.learner = Learner::from_networks(
                self.learner.actor(),
                self.learner.critics(),
                self.config.learner,
                ComputeBackend::default(),
                self.config.seed.wrapping_add(self.total_steps),
            );
        }
    }

    /// The action of state `state`: uniform during the warm-up, else the actor's with noise.
    fn explore(&mut self, state: &[f32]) -> Vec<f32> {
        if self.total_steps < self.random_warmup {
            uniform_action(self.env.action_dim(), &mut self.rng)
        } else {
            let mut a = self.policy.act(state);
            add_gaussian_noise(&mut a, self.config.exploration_sigma, &mut self.rng);
            a
        }
    }

    /// One training episode.
    pub fn run_episode(&mut self) -> EpisodeReport<E::Info> {
        let seed = self.episode_seeds.random::<u64>();
        let mut state = self.env.reset(seed);
        let batch_size = self.learner.config().batch_size;
        let (mut steps, mut episode_return) = (0u32, 0.0);
        let (mut discounted_return, mut discount) = (0.0, 1.0);
        let discount_factor = self.learner.config().discount;
        let mut start_q = None;
        let mut means = EpisodeMeans::default();
        loop {
            let mut action = self.explore(&state);
            self.env.project_action(&mut action);
            start_q.get_or_insert_with(|| self.learner.q_value(&state, &action));
            let outcome = self.env.step(&action);
            steps += 1;
            self.total_steps += 1;
            episode_return += outcome.reward;
            discounted_return += discount * outcome.reward * self.config.reward_scale;
            discount *= discount_factor;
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
                    let demos = self.demonstrations.as_ref().map(|d| d.sample(batch_size, &mut self.rng));
                    let stats = self.learner.update(&batch, demos.as_ref());
                    if self.frozen {
                        self.learner.update_targets(self.learner.config().target_rate);
                    }
                    EpisodeMeans::add(&mut means.critic, Some(stats.critic_loss));
                    EpisodeMeans::add(&mut means.q, Some(stats.mean_q));
                    EpisodeMeans::add(&mut means.actor, stats.actor_loss);
                    EpisodeMeans::add(&mut means.cloning, stats.behaviour_cloning_loss);
                    actor_changed |= stats.actor_loss.is_some();
                }
                if actor_changed {
                    self.policy = ActorInference::from_actor(&self.learner.actor());
                    self.env.policy_changed(&self.policy);
                }
            }
            self.maybe_unfreeze();
            if outcome.terminal || outcome.truncated {
                let report = EpisodeReport {
                    episode: self.episodes_done,
                    seed,
                    steps,
                    episode_return,
                    terminal: outcome.terminal,
                    truncated: !outcome.terminal,
                    total_steps: self.total_steps,
                    critic_loss: EpisodeMeans::mean(means.critic),
                    mean_q: EpisodeMeans::mean(means.q),
                    actor_loss: EpisodeMeans::mean(means.actor),
                    behaviour_cloning_loss: EpisodeMeans::mean(means.cloning),
                    start_q: start_q.unwrap_or_default(),
                    discounted_return,
                    actor_frozen: self.frozen,
                    info: outcome.info,
                };
                self.episodes_done += 1;
                return report;
            }
            state = outcome.state;
        }
    }
}

/// Runs the deterministic `policy` (no noise) for one episode per seed, each cut at
/// `max_steps` if the task does not end it; returns (steps, undiscounted return, terminal,
/// the last step's info) per episode.
pub fn evaluate<E: Environment>(
    env: &mut E,
    policy: &ActorInference,
    seeds: &[u64],
    max_steps: u32,
) -> Vec<(u32, f64, bool, E::Info)> {
    env.policy_changed(policy);
    seeds
        .iter()
        .map(|&seed| {
            let mut state = env.reset(seed);
            let (mut steps, mut episode_return) = (0u32, 0.0);
            loop {
                let mut action = policy.act(&state);
                env.project_action(&mut action);
                let outcome = env.step(&action);
                steps += 1;
                episode_return += outcome.reward;
                if outcome.terminal || outcome.truncated || steps >= max_steps {
                    return (steps, episode_return, outcome.terminal, outcome.info);
                }
                state = outcome.state;
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::demonstrations::TeacherStep;
    use crate::environment::StepOutcome;

    /// Episodes of 3 steps: the last one is terminal for even seeds and a time-out for
    /// odd ones; the task executes at most half the proposed action; reward = step index.
    /// Its teacher always proposes 0.25.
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

    impl Demonstrator for ThreeSteps {
        fn teacher_reset(&mut self, seed: u64, _index: usize, _count: usize) -> Vec<f32> {
            self.reset(seed)
        }
        fn teacher_step(&mut self, noise: &[f32]) -> TeacherStep<u32> {
            let state = vec![self.steps as f32];
            let mut executed = vec![0.25 + noise[0]];
            self.project_action(&mut executed);
            let outcome = self.step(&executed);
            TeacherStep { state, label: Some(vec![0.25]), executed, outcome }
        }
        fn succeeded(info: &u32) -> bool {
            *info == 3
        }
    }

    fn tiny(pipeline: Pipeline, warmup: u64) -> TrainingConfig {
        TrainingConfig {
            hidden: 4,
            random_warmup_steps: warmup,
            reward_scale: 0.5,
            seed: 3,
            demonstrations: DemonstrationConfig { episodes: 2, ..DemonstrationConfig::default() },
            behaviour_cloning: BehaviourCloningConfig { steps: 5, batch_size: 4, learning_rate: 1e-3 },
            actor_frozen_steps: 4,
            ..TrainingConfig::new(pipeline, Algorithm::Ddpg, 3)
        }
    }

    #[test]
    fn stores_executed_actions_scaled_rewards_and_only_true_terminals() {
        let mut run = TrainingRun::new(tiny(Pipeline::Pure, 1000), ThreeSteps { seed: 0, steps: 0 });
        let reports: Vec<EpisodeReport<u32>> = (0..8).map(|_| run.run_episode()).collect();
        assert_eq!(run.total_steps(), 24);
        let replay = run.replay();
        assert_eq!(replay.len(), 24);
        let mut saw_terminal = false;
        for (i, report) in reports.iter().enumerate() {
            assert_eq!((report.episode, report.steps, report.episode_return, report.info), (i, 3, 6.0, 3));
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
        assert!(reports.iter().all(|r| r.critic_loss.is_none()), "no updates during the warm-up");
    }

    #[test]
    fn updates_start_after_the_warm_up() {
        let config = TrainingConfig {
            learner: LearnerConfig { batch_size: 4, ..LearnerConfig::ddpg() },
            ..tiny(Pipeline::Pure, 6)
        };
        let mut run = TrainingRun::new(config, ThreeSteps { seed: 0, steps: 0 });
        let reports: Vec<_> = (0..4).map(|_| run.run_episode()).collect();
        // Steps 6..=12 update once each.
        assert_eq!(run.learner().updates(), 7);
        assert!(reports[3].critic_loss.is_some() && reports[3].mean_q.is_some() && reports[3].actor_loss.is_some());
        assert!(reports[0].critic_loss.is_none());
    }

    #[test]
    fn a_cloning_pipeline_seeds_the_replay_and_freezes_the_actor_first() {
        let config = TrainingConfig {
            learner: LearnerConfig { batch_size: 2, ..LearnerConfig::ddpg() },
            ..tiny(Pipeline::Bc, 0)
        };
        let mut run = TrainingRun::new(config, ThreeSteps { seed: 0, steps: 0 });
        let stats = run.demonstration_stats.unwrap();
        assert_eq!((stats.episodes, stats.pairs, stats.transitions), (2, 6, 6));
        assert!(run.behaviour_cloning_loss.is_some());
        assert_eq!(run.replay().len(), 6, "the demonstrations' transitions seed the replay");
        let first = run.run_episode();
        assert!(first.actor_frozen && first.actor_loss.is_none(), "4 frozen steps: critic only");
        let second = run.run_episode();
        assert!(!second.actor_frozen && second.actor_loss.is_some());
    }

    #[test]
    fn resuming_an_actor_without_critics_freezes_it_while_fresh_critics_warm_up() {
        let config = TrainingConfig {
            learner: LearnerConfig { batch_size: 2, ..LearnerConfig::ddpg() },
            ..tiny(Pipeline::Pure, 0)
        };
        let trained = TrainingRun::new(config, ThreeSteps { seed: 0, steps: 0 });
        let (actor, critics) = (trained.learner().actor(), trained.learner().critics());
        let mut with_critics =
            TrainingRun::resume(config, ThreeSteps { seed: 0, steps: 0 }, actor.clone(), Some(critics), 5);
        let first = with_critics.run_episode();
        assert!(!first.actor_frozen && first.actor_loss.is_some(), "trained critics: the actor learns at once");
        let mut actor_only = TrainingRun::resume(config, ThreeSteps { seed: 0, steps: 0 }, actor, None, 5);
        let first = actor_only.run_episode();
        assert!(first.actor_frozen && first.actor_loss.is_none(), "fresh critics: 4 frozen steps, critic only");
        assert!(first.critic_loss.is_some(), "the critics warm up");
        let second = actor_only.run_episode();
        assert!(!second.actor_frozen && second.actor_loss.is_some());
    }
}
