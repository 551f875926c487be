//! Demonstrations: (state, action) pairs from a teacher (herding: the scripted strategy),
//! the data of behaviour cloning and of the TD3+BC regulariser's batches.
//!
//! A task with a teacher is a [`Demonstrator`]; [`collect_demonstrations`] runs its
//! teacher for some episodes, a share of them with Gaussian action noise for state
//! diversity. The demonstrated action is the teacher's *clean* action in [-1, 1]^A, even
//! when the executed one was perturbed; the transitions (with the executed action) can
//! also seed the replay buffer.

use rand::Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

use crate::environment::{Environment, StepOutcome};
use crate::replay::{ReplayBuffer, Transition};

/// What the teacher did on one step: the transition plus the clean label.
#[derive(Clone, Debug, PartialEq)]
pub struct TeacherStep<I> {
    /// s before the step (normalised).
    pub state: Vec<f32>,
    /// The teacher's action without noise, normalised (the demonstration label); `None`
    /// where the teacher was not consulted (herding: a guiding step).
    pub label: Option<Vec<f32>>,
    /// The normalised action executed (label + noise, projected).
    pub executed: Vec<f32>,
    /// The step's outcome.
    pub outcome: StepOutcome<I>,
}

/// A task whose teacher can act in it (the `bc` and `td3bc` pipelines need one).
pub trait Demonstrator: Environment {
    /// Starts teacher episode `index` of `count` from `seed`; returns s_0. (Herding: the
    /// first half sees the fixed attacker set, the second half drawn ones, without advancing
    /// the learner's curriculum.)
    fn teacher_reset(&mut self, seed: u64, index: usize, count: usize) -> Vec<f32>;

    /// One step with the teacher's action perturbed by `noise` (normalised units).
    fn teacher_step(&mut self, noise: &[f32]) -> TeacherStep<Self::Info>;

    /// Whether an episode that ended with `info` succeeded (counted in the statistics).
    fn succeeded(info: &Self::Info) -> bool;
}

/// What the demonstrations were.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct DemonstrationStats {
    /// Episodes run.
    pub episodes: usize,
    /// Episodes the teacher ended successfully.
    pub succeeded: usize,
    /// Labelled pairs.
    pub pairs: usize,
    /// Transitions pushed into the replay.
    pub transitions: usize,
}

/// How demonstrations are collected.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DemonstrationConfig {
    /// Teacher episodes (400).
    pub episodes: usize,
    /// Share of them run with action noise (0.5).
    pub noisy_fraction: f64,
    /// σ of that noise, normalised units (0.1).
    pub sigma: f64,
}

impl Default for DemonstrationConfig {
    fn default() -> Self {
        Self { episodes: 400, noisy_fraction: 0.5, sigma: 0.1 }
    }
}

/// Runs the teacher for `config.episodes` episodes (seeds from `rng`); the first
/// `noisy_fraction` of them add Gaussian noise σ to every executed action component.
/// Labelled pairs go into `demos`; transitions (executed action, reward times
/// `reward_scale`) into `replay` when given.
pub fn collect_demonstrations<E: Demonstrator, R: Rng + ?Sized>(
    env: &mut E,
    config: &DemonstrationConfig,
    reward_scale: f64,
    demos: &mut DemonstrationSet,
    mut replay: Option<&mut ReplayBuffer>,
    rng: &mut R,
) -> DemonstrationStats {
    let episodes = config.episodes;
    let noisy = (episodes as f64 * config.noisy_fraction.clamp(0.0, 1.0)).round() as usize;
    let normal = Normal::new(0.0f64, config.sigma.max(0.0)).ok();
    let mut stats = DemonstrationStats { episodes, ..DemonstrationStats::default() };
    let action_dim = env.action_dim();
    for episode in 0..episodes {
        env.teacher_reset(rng.random(), episode, episodes);
        loop {
            let noise: Vec<f32> = match (&normal, episode < noisy && config.sigma > 0.0) {
                (Some(n), true) => (0..action_dim).map(|_| n.sample(rng) as f32).collect(),
                _ => vec![0.0; action_dim],
            };
            let step = env.teacher_step(&noise);
            if let Some(label) = &step.label {
                demos.push(&step.state, label);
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
                stats.succeeded += usize::from(E::succeeded(&step.outcome.info));
                break;
            }
        }
    }
    stats
}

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

#[cfg(test)]
mod tests {
    use super::*;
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
}
