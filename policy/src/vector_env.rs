//! Many herding missions stepped together across threads: the vectorised environment of
//! Gymnasium and Stable-Baselines3, at Rust speed.
//!
//! ```text
//! reset(seed):  environment k starts the mission of seed + k (its episode 0)
//! step(a):      environment k takes row k of a ([num_envs, 5], normalised, projected here);
//!               one that ends (terminal or truncated) keeps s' in `final_states` and starts
//!               its next episode e at once, seed + k + num_envs · e: `states` holds the new s_0
//! ```
//! The seeds depend only on the environment's index and its episode count, never on which
//! thread stepped it, so a run is the same on any number of threads.

use rayon::prelude::*;
use thiserror::Error;

use crate::action_map::ACTION_COMPONENTS;
use crate::environment::Environment;
use crate::herding_env::HerdingEnv;
use crate::inference::ActorInference;
use crate::state_encoding::STATE_FEATURES;

/// Why a vectorised environment cannot be built or stepped.
#[derive(Debug, Error)]
pub enum VectorEnvError {
    /// No environments, or more threads than a pool can have.
    #[error("a vectorised environment needs at least one environment (num_envs is 0)")]
    Empty,
    /// The thread pool could not be built.
    #[error("cannot start {threads} stepping threads: {reason}")]
    Threads {
        /// The threads asked for.
        threads: usize,
        /// What failed.
        reason: String,
    },
    /// The action buffer has the wrong length.
    #[error("actions hold {found} values, expected num_envs × {ACTION_COMPONENTS} = {expected}")]
    ActionShape {
        /// num_envs × 5.
        expected: usize,
        /// What was given.
        found: usize,
    },
}

/// The outputs of one [`VectorHerdingEnv::step`], row-major, one row per environment.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct VectorStep {
    /// `[num_envs, 12]`: the state each environment's policy sees next (after an automatic
    /// reset, the new episode's s_0).
    pub states: Vec<f32>,
    /// `[num_envs, 12]`: s' of the step (for an environment that finished, its last state).
    pub final_states: Vec<f32>,
    /// The reward of the step (SPEC.md §7, unscaled).
    pub rewards: Vec<f64>,
    /// Breach or surround ended the episode (not bootstrapped).
    pub terminal: Vec<bool>,
    /// The step cap or the World's time-out cut it (bootstrapped).
    pub truncated: Vec<bool>,
    /// The episode ended with every attacker surrounded.
    pub surrounded: Vec<bool>,
    /// The steps of the episode so far (of the one that ended, where one did).
    pub episode_steps: Vec<u32>,
}

/// `num_envs` [`HerdingEnv`]s with automatic reset, stepped on a pool of threads.
pub struct VectorHerdingEnv {
    envs: Vec<HerdingEnv>,
    episodes: Vec<u64>,
    seed: u64,
    pool: rayon::ThreadPool,
    threads: usize,
}

impl VectorHerdingEnv {
    /// Wraps `envs` (made alike by the caller) with `threads` stepping threads (0: one per
    /// core).
    pub fn new(envs: Vec<HerdingEnv>, threads: usize) -> Result<Self, VectorEnvError> {
        if envs.is_empty() {
            return Err(VectorEnvError::Empty);
        }
        let threads = if threads == 0 { std::thread::available_parallelism().map_or(1, |n| n.get()) } else { threads };
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .thread_name(|k| format!("herding-vector-{k}"))
            .build()
            .map_err(|e| VectorEnvError::Threads { threads, reason: e.to_string() })?;
        let episodes = vec![0; envs.len()];
        Ok(Self { envs, episodes, seed: 0, pool, threads })
    }

    /// How many environments.
    pub fn num_envs(&self) -> usize {
        self.envs.len()
    }

    /// How many threads step them.
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// The environments (e.g. to read a running World).
    pub fn envs(&self) -> &[HerdingEnv] {
        &self.envs
    }

    /// The actor every environment's team uses (with [`crate::herding_env::TeamRule::PolicyOffset`]).
    pub fn set_team_actor(&mut self, actor: &ActorInference) {
        for env in &mut self.envs {
            env.set_team_actor(actor.clone());
        }
    }

    /// The seed of environment `k`'s episode `episode` after a reset with `seed`.
    pub fn episode_seed(&self, k: usize, episode: u64) -> u64 {
        episode_seed(self.seed, k, self.envs.len(), episode)
    }

    /// Starts every environment's episode 0; returns the states, `[num_envs, 12]`.
    pub fn reset(&mut self, seed: u64) -> Vec<f32> {
        self.seed = seed;
        self.episodes.iter_mut().for_each(|e| *e = 0);
        let seeds: Vec<u64> = (0..self.envs.len()).map(|k| self.episode_seed(k, 0)).collect();
        let envs = &mut self.envs;
        let starts: Vec<Vec<f32>> =
            self.pool.install(|| envs.par_iter_mut().zip(seeds).map(|(env, seed)| env.reset(seed)).collect());
        starts.concat()
    }

    /// Steps every environment with its row of `actions` (`[num_envs, 5]`, normalised);
    /// those that finish start their next episode (see the module documentation).
    pub fn step(&mut self, actions: &[f32]) -> Result<VectorStep, VectorEnvError> {
        let n = self.envs.len();
        if actions.len() != n * ACTION_COMPONENTS {
            return Err(VectorEnvError::ActionShape { expected: n * ACTION_COMPONENTS, found: actions.len() });
        }
        let (seed, episodes, envs) = (self.seed, &mut self.episodes, &mut self.envs);
        let min_len = (n / (self.threads * 4)).max(1);
        let rows: Vec<StepRow> = self.pool.install(|| {
            envs.par_iter_mut()
                .zip(episodes.par_iter_mut())
                .zip(actions.par_chunks_exact(ACTION_COMPONENTS))
                .enumerate()
                .with_min_len(min_len)
                .map(|(k, ((env, episode), action))| {
                    let mut action: [f32; ACTION_COMPONENTS] = std::array::from_fn(|i| action[i]);
                    env.project_action(&mut action);
                    let outcome = env.step(&action);
                    let mut row = StepRow {
                        state: [0.0; STATE_FEATURES],
                        final_state: [0.0; STATE_FEATURES],
                        reward: outcome.reward,
                        terminal: outcome.terminal,
                        truncated: outcome.truncated,
                        surrounded: outcome.info.surrounded(),
                        steps: outcome.info.step,
                    };
                    row.final_state.copy_from_slice(&outcome.state[..STATE_FEATURES]);
                    row.state = row.final_state;
                    if outcome.terminal || outcome.truncated {
                        *episode += 1;
                        row.state.copy_from_slice(&env.reset(episode_seed(seed, k, n, *episode))[..STATE_FEATURES]);
                    }
                    row
                })
                .collect()
        });
        let mut out = VectorStep {
            states: Vec::with_capacity(n * STATE_FEATURES),
            final_states: Vec::with_capacity(n * STATE_FEATURES),
            rewards: Vec::with_capacity(n),
            terminal: Vec::with_capacity(n),
            truncated: Vec::with_capacity(n),
            surrounded: Vec::with_capacity(n),
            episode_steps: Vec::with_capacity(n),
        };
        for row in rows {
            out.states.extend_from_slice(&row.state);
            out.final_states.extend_from_slice(&row.final_state);
            out.rewards.push(row.reward);
            out.terminal.push(row.terminal);
            out.truncated.push(row.truncated);
            out.surrounded.push(row.surrounded);
            out.episode_steps.push(row.steps);
        }
        Ok(out)
    }
}

/// seed + k + num_envs · episode: environment `k`'s episode after a reset with `seed`.
fn episode_seed(seed: u64, k: usize, num_envs: usize, episode: u64) -> u64 {
    seed.wrapping_add(k as u64).wrapping_add((num_envs as u64).wrapping_mul(episode))
}

/// One environment's part of a [`VectorStep`].
struct StepRow {
    state: [f32; STATE_FEATURES],
    final_state: [f32; STATE_FEATURES],
    reward: f64,
    terminal: bool,
    truncated: bool,
    surrounded: bool,
    steps: u32,
}

#[cfg(test)]
mod tests {
    use herding::scenario::Scenario;

    use super::*;
    use crate::herding_env::{HerdingEnvConfig, TeamRule};

    fn vector(num_envs: usize, threads: usize, step_cap: u32) -> VectorHerdingEnv {
        let scenario = Scenario::builtin("train").unwrap();
        let config = HerdingEnvConfig { step_cap, team: TeamRule::SameAction, ..HerdingEnvConfig::default() };
        let envs = (0..num_envs).map(|_| HerdingEnv::new(scenario.clone(), config)).collect();
        VectorHerdingEnv::new(envs, threads).unwrap()
    }

    /// A fixed, state-dependent action sequence (so trajectories differ between envs).
    fn actions_for(states: &[f32]) -> Vec<f32> {
        states.chunks_exact(STATE_FEATURES).flat_map(|s| [s[0], -s[1], 0.3 * s[2], 0.0, 0.5]).collect()
    }

    fn run(env: &mut VectorHerdingEnv, steps: usize) -> Vec<VectorStep> {
        let mut states = env.reset(17);
        (0..steps)
            .map(|_| {
                let step = env.step(&actions_for(&states)).unwrap();
                states = step.states.clone();
                step
            })
            .collect()
    }

    #[test]
    fn the_same_seed_gives_the_same_run_on_any_number_of_threads() {
        let one = run(&mut vector(5, 1, 30), 70);
        let two = run(&mut vector(5, 2, 30), 70);
        assert_eq!(one, two);
        assert!(one.iter().any(|s| s.truncated.iter().any(|&t| t)), "the cap of 30 steps resets episodes");
    }

    #[test]
    fn a_finished_environment_restarts_with_its_next_seed() {
        let mut env = vector(3, 2, 10);
        let steps = run(&mut env, 10);
        let last = &steps[9];
        assert!(last.truncated.iter().all(|&t| t), "every episode is cut at step 10");
        assert!(last.episode_steps.iter().all(|&s| s == 10));
        // The new s_0 of environment 1 is the s_0 of its episode 1, seed 17 + 1 + 3.
        let mut alone = HerdingEnv::new(
            Scenario::builtin("train").unwrap(),
            HerdingEnvConfig { step_cap: 10, team: TeamRule::SameAction, ..HerdingEnvConfig::default() },
        );
        assert_eq!(alone.reset(21), last.states[STATE_FEATURES..2 * STATE_FEATURES].to_vec());
        assert_ne!(last.states, last.final_states, "s' of the ended episodes is kept apart");
    }

    #[test]
    fn a_wrong_action_buffer_is_an_error_not_a_panic() {
        let mut env = vector(2, 1, 10);
        env.reset(0);
        assert!(matches!(env.step(&[0.0; 9]), Err(VectorEnvError::ActionShape { expected: 10, found: 9 })));
        assert!(matches!(VectorHerdingEnv::new(Vec::new(), 1), Err(VectorEnvError::Empty)));
    }
}
