//! # herding-policy
//!
//! What the defenders decide (SPEC.md §7, §8): a learned formation policy, and the one way
//! the project runs missions, evaluates them and trains.
//!
//! Generic reinforcement-learning core (independent of herding):
//! - [`network`]: the burn actor and critics, backend choice, soft updates;
//! - [`inference`]: the actor on burn's plain device, for one state or a batch;
//! - [`normalise`]: the fixed-bound feature map to [-1, 1];
//! - [`replay`]: the replay ring buffer;
//! - [`environment`]: the task interface the loop drives;
//! - [`exploration`]: Gaussian noise and warm-up actions;
//! - [`learner`]: DDPG, TD3 and TD3+BC updates;
//! - [`demonstrations`]: a task's teacher, its demonstrations and their batches;
//! - [`behaviour_cloning`]: supervised cloning of the actor onto demonstrations;
//! - [`training`]: the training loop (pure, bc, td3bc) and deterministic evaluation;
//! - [`toy`]: a small task with a known optimum, on which the loop is tested;
//! - [`checkpoint`]: saving and loading networks with their metadata; the embedded shipped model.
//!
//! Herding-specific:
//! - [`state_encoding`]: the 12-value state of SPEC.md §8;
//! - [`action_map`]: normalised actions to formation rates and back;
//! - [`reward`]: the reward of SPEC.md §7 with its terms;
//! - [`strategy`]: the trained actor as a `herding::DefenderStrategy` (batched for a team);
//! - [`choice`]: the scripted or the learned strategy by name, loaded once;
//! - [`mission`]: one mission in process (scenario, strategy, options, links);
//! - [`evaluation`]: many missions in parallel and their statistics;
//! - [`herding_env`]: the herding task as an [`environment::Environment`] with its teacher,
//!   and its multi-agent view (one state, action and reward per defender);
//! - [`vector_env`]: many herding missions stepped together across threads, auto-reset;
//! - [`herding_training`]: `herd train` as a library call (checkpoints, validation, evaluation).

pub mod action_map;
pub mod behaviour_cloning;
pub mod checkpoint;
pub mod choice;
pub mod demonstrations;
pub mod environment;
pub mod evaluation;
pub mod exploration;
pub mod herding_env;
pub mod herding_training;
pub mod inference;
pub mod learner;
pub mod mission;
pub mod network;
pub mod normalise;
pub mod replay;
pub mod reward;
pub mod state_encoding;
pub mod strategy;
pub mod toy;
pub mod training;
pub mod vector_env;
