//! DDPG (Lillicrap et al. 2016) and TD3 (Fujimoto et al. 2018) updates, with the
//! optional TD3+BC actor regulariser (Fujimoto & Gu 2021) and plain behaviour
//! cloning, on burn 0.22 (SPEC.md §8).
//!
//! One update on a replay batch (s, a, r, s', d):
//! ```text
//! a'  = π'(s')                                   (+ clip(N(0, σ̃), ±c), clipped to [-1, 1], TD3)
//! y   = r + γ (1 − d) Q'(s', a')                 (min over the twin targets, TD3)
//! critic: minimise mean (Q_k(s, a) − y)²  summed over the critics
//! actor (every `policy_delay` updates):
//!   DDPG/TD3:  minimise −mean Q_1(s, π(s))
//!   TD3+BC:    minimise −λ mean Q_1(s, π(s)) + mean (π(s_D) − a_D)²,  λ = α / mean|Q_1(s, π(s))|
//!   then the soft target updates θ' ← (1 − τ)θ' + τθ
//! ```
//! `d` is 1 only for breach and surround: a time-out is not terminal and is bootstrapped.
//! All actions are normalised to [-1, 1]^A (the bounds scale them outside).

use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::prelude::{Device, Tensor};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

use crate::demonstrations::DemoBatch;
use crate::network::{Actor, ComputeBackend, CriticSet, NetworkShape, matrix, tensor_values};
use crate::replay::Batch;

/// The learning algorithm.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Algorithm {
    /// One critic, actor updated every step, no target smoothing (the paper's method).
    Ddpg,
    /// Twin critics, delayed actor updates, target policy smoothing.
    Td3,
}

/// Hyper-parameters of [`Learner`] (defaults: SPEC.md §8; TD3's from Fujimoto et al. 2018).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LearnerConfig {
    /// DDPG or TD3.
    pub algorithm: Algorithm,
    /// Adam step of the actor (1e-3).
    pub actor_learning_rate: f64,
    /// Adam step of the critic(s) (1e-3).
    pub critic_learning_rate: f64,
    /// γ (0.99).
    pub discount: f64,
    /// τ of the soft target updates (0.005).
    pub target_rate: f64,
    /// Mini-batch size (64).
    pub batch_size: usize,
    /// Critic updates per actor and target update (DDPG 1, TD3 2).
    pub policy_delay: usize,
    /// TD3 target smoothing σ̃ in normalised action units (0.2); unused by DDPG.
    pub target_noise: f64,
    /// TD3 target noise clip c in normalised units (0.5); unused by DDPG.
    pub target_noise_clip: f64,
    /// TD3+BC: α of λ = α / mean|Q| (2.5), applied when demonstrations are given to
    /// [`Learner::update`]; `None` is the plain actor loss.
    pub behaviour_cloning_alpha: Option<f64>,
}

impl LearnerConfig {
    /// The paper's DDPG: Adam 1e-3 both, γ 0.99, τ 0.005, batch 64.
    pub fn ddpg() -> Self {
        Self {
            algorithm: Algorithm::Ddpg,
            actor_learning_rate: 1e-3,
            critic_learning_rate: 1e-3,
            discount: 0.99,
            target_rate: 0.005,
            batch_size: 64,
            policy_delay: 1,
            target_noise: 0.0,
            target_noise_clip: 0.0,
            behaviour_cloning_alpha: None,
        }
    }

    /// TD3 with the same rates: twin critics, policy delay 2, target noise 0.2 clipped at 0.5.
    pub fn td3() -> Self {
        Self { algorithm: Algorithm::Td3, policy_delay: 2, target_noise: 0.2, target_noise_clip: 0.5, ..Self::ddpg() }
    }

    /// TD3+BC (Fujimoto & Gu 2021) with α = 2.5.
    pub fn td3_bc() -> Self {
        Self { behaviour_cloning_alpha: Some(2.5), ..Self::td3() }
    }

    /// Number of critics: 1 for DDPG, 2 for TD3.
    pub fn critic_count(&self) -> usize {
        match self.algorithm {
            Algorithm::Ddpg => 1,
            Algorithm::Td3 => 2,
        }
    }
}

impl Default for LearnerConfig {
    fn default() -> Self {
        Self::ddpg()
    }
}

/// What one update measured.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct UpdateStats {
    /// Mean squared TD error (summed over the critics).
    pub critic_loss: f32,
    /// Mean Q_1(s, a) of the batch.
    pub mean_q: f32,
    /// The actor loss, when the actor was updated this time.
    pub actor_loss: Option<f32>,
    /// The behaviour-cloning term of the actor loss (TD3+BC), when it was computed.
    pub behaviour_cloning_loss: Option<f32>,
}

/// The TD target y = r + γ (1 − d) q' (all `[B, 1]`): terminal transitions (d = 1)
/// do not bootstrap, truncated ones (stored with d = 0) do.
pub fn td_target(rewards: Tensor<2>, terminals: Tensor<2>, next_q: Tensor<2>, discount: f64) -> Tensor<2> {
    let continuing = terminals.neg().add_scalar(1.0);
    rewards.add(next_q.mul(continuing).mul_scalar(discount))
}

/// The actor, critics, their targets and optimisers.
pub struct Learner {
    config: LearnerConfig,
    shape: NetworkShape,
    plain: Device,
    device: Device,
    actor: Actor,
    critics: CriticSet,
    target_actor: Actor,
    target_critics: CriticSet,
    actor_optimiser: ModuleOptimizer,
    critic_optimiser: ModuleOptimizer,
    rng: ChaCha8Rng,
    updates: u64,
    critic_updates_since_actor: usize,
}

impl Learner {
    /// Fresh networks fixed by `seed` on `backend`; the targets start as exact copies.
    pub fn new(shape: NetworkShape, config: LearnerConfig, backend: ComputeBackend, seed: u64) -> Self {
        let plain = backend.device();
        let device = plain.clone().autodiff();
        let actor = Actor::new(shape, seed, &device);
        let critics = CriticSet::new(shape, config.critic_count(), seed.wrapping_add(1000), &device);
        Self::from_networks(actor, critics, config, backend, seed)
    }

    /// A learner around given networks (from a checkpoint or behaviour cloning), moved to
    /// `backend` for training; the targets start as exact copies.
    pub fn from_networks(
        actor: Actor,
        critics: CriticSet,
        config: LearnerConfig,
        backend: ComputeBackend,
        seed: u64,
    ) -> Self {
        let plain = backend.device();
        let device = plain.clone().autodiff();
        let actor = actor.fork(&device).train();
        let critics = critics.fork(&device).train();
        let shape = actor.shape();
        Self {
            config,
            shape,
            target_actor: actor.valid(),
            target_critics: critics.valid(),
            actor,
            critics,
            plain,
            device,
            actor_optimiser: AdamConfig::new().init(),
            critic_optimiser: AdamConfig::new().init(),
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x7d3_5eed),
            updates: 0,
            critic_updates_since_actor: 0,
        }
    }

    /// The hyper-parameters.
    pub fn config(&self) -> &LearnerConfig {
        &self.config
    }

    /// The network sizes.
    pub fn shape(&self) -> NetworkShape {
        self.shape
    }

    /// Updates performed so far.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// A copy of the online actor on the plain device (for inference or saving).
    pub fn actor(&self) -> Actor {
        self.actor.valid()
    }

    /// A copy of the online critics on the plain device.
    pub fn critics(&self) -> CriticSet {
        self.critics.valid()
    }

    /// A copy of the target actor (plain device).
    pub fn target_actor(&self) -> Actor {
        self.target_actor.clone()
    }

    /// Q_1(s, a) of one normalised state and action (the first critic, plain device).
    pub fn q_value(&self, state: &[f32], action: &[f32]) -> f32 {
        let s = self.plain_matrix(state, self.shape.state_dim);
        let a = self.plain_matrix(action, self.shape.action_dim);
        tensor_values(self.critics.valid().forward_first(s, a))[0]
    }

    /// π(s) for a row-major batch of normalised states (plain device, no graph).
    pub fn act_batch(&self, states: &[f32]) -> Vec<f32> {
        let rows = states.len() / self.shape.state_dim;
        let x = matrix(states.to_vec(), rows, self.shape.state_dim, &self.plain);
        tensor_values(self.actor.valid().forward(x))
    }

    /// One DDPG/TD3 update on `batch`; `demos` feeds the TD3+BC term when
    /// [`LearnerConfig::behaviour_cloning_alpha`] is set. An empty batch does nothing.
    pub fn update(&mut self, batch: &Batch, demos: Option<&DemoBatch>) -> UpdateStats {
        if batch.size == 0 {
            return UpdateStats::default();
        }
        let mut stats = self.update_critics(batch);
        self.updates += 1;
        self.critic_updates_since_actor += 1;
        if self.critic_updates_since_actor >= self.config.policy_delay.max(1) {
            self.critic_updates_since_actor = 0;
            let (actor_loss, bc_loss) = self.update_actor(batch, demos);
            stats.actor_loss = Some(actor_loss);
            stats.behaviour_cloning_loss = bc_loss;
            self.update_targets(self.config.target_rate);
        }
        stats
    }

    /// The soft target updates with rate `tau` (1 copies the online networks, 0 keeps the targets).
    pub fn update_targets(&mut self, tau: f64) {
        let online_actor = self.actor.valid();
        let online_critics = self.critics.valid();
        self.target_actor = self.target_actor.clone().soft_update(&online_actor, tau);
        self.target_critics = self.target_critics.clone().soft_update(&online_critics, tau);
    }

    /// One supervised step of the actor towards demonstrated actions (behaviour
    /// cloning): minimise mean (π(s) − a)²; returns the loss. The targets follow exactly.
    pub fn behaviour_cloning_step(&mut self, demos: &DemoBatch, learning_rate: f64) -> f32 {
        if demos.size == 0 {
            return 0.0;
        }
        let loss = self.imitation_loss(demos);
        let value = loss.clone().into_scalar::<f32>();
        let grads = GradientsParams::from_grads(loss.backward(), &self.actor);
        self.actor = self.actor_optimiser.step(learning_rate, self.actor.clone(), grads);
        self.target_actor = self.actor.valid();
        value
    }

    /// A `[rows, cols]` tensor on the training (autodiff) device.
    fn training_matrix(&self, values: &[f32], cols: usize) -> Tensor<2> {
        matrix(values.to_vec(), values.len() / cols, cols, &self.device)
    }

    fn plain_matrix(&self, values: &[f32], cols: usize) -> Tensor<2> {
        matrix(values.to_vec(), values.len() / cols, cols, &self.plain)
    }

    /// a' = π'(s'), smoothed with clipped Gaussian noise for TD3.
    fn target_actions(&mut self, next_states: Tensor<2>) -> Tensor<2> {
        let actions = self.target_actor.forward(next_states);
        if self.config.algorithm != Algorithm::Td3 || self.config.target_noise <= 0.0 {
            return actions;
        }
        let [rows, cols] = actions.dims();
        let clip = self.config.target_noise_clip as f32;
        let normal = Normal::new(0.0f32, self.config.target_noise as f32).expect("finite positive σ");
        let noise: Vec<f32> = (0..rows * cols).map(|_| normal.sample(&mut self.rng).clamp(-clip, clip)).collect();
        actions.add(matrix(noise, rows, cols, &self.plain)).clamp(-1.0, 1.0)
    }

    fn update_critics(&mut self, batch: &Batch) -> UpdateStats {
        let (s_dim, a_dim) = (self.shape.state_dim, self.shape.action_dim);
        let next_states = self.plain_matrix(&batch.next_states, s_dim);
        let next_actions = self.target_actions(next_states.clone());
        let next_q = self.target_critics.forward_min(next_states, next_actions);
        let rewards = self.plain_matrix(&batch.rewards, 1);
        let terminals = self.plain_matrix(&batch.terminals, 1);
        let target = td_target(rewards, terminals, next_q, self.config.discount).autodiff();

        let states = self.training_matrix(&batch.states, s_dim);
        let actions = self.training_matrix(&batch.actions, a_dim);
        let q_all = self.critics.forward_all(states, actions);
        let mean_q = q_all[0].clone().mean().into_scalar::<f32>();
        let loss = q_all
            .into_iter()
            .map(|q| q.sub(target.clone()).square().mean())
            .reduce(|a, b| a.add(b))
            .expect("at least one critic");
        let critic_loss = loss.clone().into_scalar::<f32>();
        let grads = GradientsParams::from_grads(loss.backward(), &self.critics);
        self.critics = self.critic_optimiser.step(self.config.critic_learning_rate, self.critics.clone(), grads);
        UpdateStats { critic_loss, mean_q, ..UpdateStats::default() }
    }

    fn imitation_loss(&self, demos: &DemoBatch) -> Tensor<1> {
        let states = self.training_matrix(&demos.states, self.shape.state_dim);
        let actions = self.training_matrix(&demos.actions, self.shape.action_dim);
        self.actor.forward(states).sub(actions).square().mean()
    }

    fn update_actor(&mut self, batch: &Batch, demos: Option<&DemoBatch>) -> (f32, Option<f32>) {
        let states = self.training_matrix(&batch.states, self.shape.state_dim);
        let policy_actions = self.actor.forward(states.clone());
        let frozen_critics = self.critics.valid();
        let q = frozen_critics.forward_first(states, policy_actions);
        let demos = demos.filter(|d| d.size > 0);
        let (loss, bc_value) = match (self.config.behaviour_cloning_alpha, demos) {
            (Some(alpha), Some(demos)) => {
                let q_scale = q.clone().abs().mean().into_scalar::<f32>().max(1e-6);
                let lambda = alpha / q_scale as f64;
                let bc = self.imitation_loss(demos);
                let bc_value = bc.clone().into_scalar::<f32>();
                (q.mean().mul_scalar(-lambda).add(bc), Some(bc_value))
            }
            _ => (q.mean().neg(), None),
        };
        let value = loss.clone().into_scalar::<f32>();
        let grads = GradientsParams::from_grads(loss.backward(), &self.actor);
        self.actor = self.actor_optimiser.step(self.config.actor_learning_rate, self.actor.clone(), grads);
        (value, bc_value)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn terminal_transition_does_not_bootstrap_but_truncated_does() {
        let dev = ComputeBackend::default().device();
        // Row 0: terminal (breach), row 1: truncated (time-out, stored with d = 0), row 2: ordinary.
        let rewards = matrix(vec![-20.0, -1.0, 0.5], 3, 1, &dev);
        let terminals = matrix(vec![1.0, 0.0, 0.0], 3, 1, &dev);
        let next_q = matrix(vec![7.0, 10.0, -2.0], 3, 1, &dev);
        let y = tensor_values(td_target(rewards, terminals, next_q, 0.9));
        assert_eq!(y[0], -20.0);
        assert!((y[1] - (-1.0 + 9.0)).abs() < 1e-6);
        assert!((y[2] - (0.5 - 1.8)).abs() < 1e-6);
    }

    fn one_state_batch(reward: f32, terminal: f32) -> Batch {
        Batch {
            size: 1,
            states: vec![0.5],
            actions: vec![0.25],
            rewards: vec![reward],
            next_states: vec![-0.5],
            terminals: vec![terminal],
        }
    }

    #[test]
    fn critic_regresses_to_reward_on_terminal_transition() {
        let shape = NetworkShape { state_dim: 1, action_dim: 1, hidden: 16 };
        let mut learner = Learner::new(shape, LearnerConfig::ddpg(), ComputeBackend::default(), 3);
        let batch = one_state_batch(2.0, 1.0);
        let mut last = UpdateStats::default();
        for _ in 0..300 {
            last = learner.update(&batch, None);
        }
        assert!((last.mean_q - 2.0).abs() < 0.05, "Q(s, a) -> r when terminal: {last:?}");
        assert!(last.actor_loss.is_some());
    }

    #[test]
    fn td3_updates_actor_every_second_step() {
        let shape = NetworkShape { state_dim: 1, action_dim: 1, hidden: 8 };
        let mut learner = Learner::new(shape, LearnerConfig::td3(), ComputeBackend::default(), 3);
        let batch = one_state_batch(1.0, 0.0);
        let actor_updates: Vec<bool> = (0..4).map(|_| learner.update(&batch, None).actor_loss.is_some()).collect();
        assert_eq!(actor_updates, vec![false, true, false, true]);
        assert_eq!(learner.critics().len(), 2);
    }

    #[test]
    fn actor_ascends_the_critic() {
        // Reward +a on a terminal one-step task: the best action is +1.
        let shape = NetworkShape { state_dim: 1, action_dim: 1, hidden: 16 };
        let mut learner = Learner::new(shape, LearnerConfig::ddpg(), ComputeBackend::default(), 5);
        let batch = Batch {
            size: 4,
            states: vec![0.0; 4],
            actions: vec![-1.0, -0.5, 0.5, 1.0],
            rewards: vec![-1.0, -0.5, 0.5, 1.0],
            next_states: vec![0.0; 4],
            terminals: vec![1.0; 4],
        };
        for _ in 0..400 {
            learner.update(&batch, None);
        }
        assert!(learner.act_batch(&[0.0])[0] > 0.8);
    }

    #[test]
    fn learner_from_plain_networks_still_trains() {
        // Networks as a checkpoint loads them: on the plain device.
        let shape = NetworkShape { state_dim: 1, action_dim: 1, hidden: 16 };
        let plain = ComputeBackend::default().device();
        let actor = Actor::new(shape, 1, &plain);
        let critics = CriticSet::new(shape, 1, 2, &plain);
        let mut learner = Learner::from_networks(actor, critics, LearnerConfig::ddpg(), ComputeBackend::default(), 0);
        let demos = DemoBatch { size: 2, states: vec![-0.5, 0.5], actions: vec![0.7, -0.7] };
        let first = learner.behaviour_cloning_step(&demos, 1e-2);
        let last = (0..100).map(|_| learner.behaviour_cloning_step(&demos, 1e-2)).last().unwrap();
        assert!(last < 0.1 * first, "first {first} last {last}");
        // The critics came from the plain device too: they regress onto the terminal reward.
        let batch = one_state_batch(3.0, 1.0);
        let q0 = learner.update(&batch, None).mean_q;
        let q1 = (0..300).map(|_| learner.update(&batch, None).mean_q).last().unwrap();
        assert!((q0 - 3.0).abs() > 0.5, "the fresh critic does not know the reward yet: {q0}");
        assert!((q1 - 3.0).abs() < 0.05, "Q(s, a) -> r = 3 on a terminal transition: {q0} -> {q1}");
    }

    #[test]
    fn behaviour_cloning_fits_demonstrated_actions() {
        let shape = NetworkShape { state_dim: 1, action_dim: 1, hidden: 32 };
        let mut learner = Learner::new(shape, LearnerConfig::td3_bc(), ComputeBackend::default(), 9);
        let states: Vec<f32> = (0..16).map(|i| -1.0 + i as f32 / 7.5).collect();
        let actions: Vec<f32> = states.iter().map(|s| 0.8 * s).collect();
        let demos = DemoBatch { size: 16, states: states.clone(), actions: actions.clone() };
        let first = learner.behaviour_cloning_step(&demos, 1e-2);
        let mut last = first;
        for _ in 0..300 {
            last = learner.behaviour_cloning_step(&demos, 1e-2);
        }
        assert!(last < 1e-3 && last < first, "first {first} last {last}");
        let predicted = learner.act_batch(&states);
        for (p, a) in predicted.iter().zip(&actions) {
            assert!((p - a).abs() < 0.1);
        }
        // The target actor follows the cloned actor exactly.
        let target =
            tensor_values(learner.target_actor().forward(matrix(states, 16, 1, &ComputeBackend::default().device())));
        assert_eq!(target, predicted);
    }
}
