//! # herding-policy
//!
//! What the defenders decide (SPEC.md §7, §8): a learned formation policy.
//!
//! Generic reinforcement-learning core (independent of herding):
//! - [`network`]: the burn actor and critics, backend choice, soft updates;
//! - [`inference`]: a plain-`f32` copy of the actor for fast single-state calls;
//! - [`normalise`]: the fixed-bound feature map to [-1, 1];
//! - [`replay`]: the replay ring buffer;
//! - [`environment`]: the task interface the loop drives;
//! - [`exploration`]: Gaussian noise and warm-up actions;
//! - [`learner`]: DDPG, TD3 and TD3+BC updates;
//! - [`behaviour_cloning`]: demonstrations and supervised cloning;
//! - [`training`]: the training loop and deterministic evaluation;
//! - [`toy`]: a small task with a known optimum;
//! - [`checkpoint`]: saving and loading networks with their metadata.
//!
//! Herding-specific:
//! - [`state_encoding`]: the 12-value state of SPEC.md §8;
//! - [`action_map`]: normalised actions to formation rates and back;
//! - [`reward`]: the reward of SPEC.md §7 with its terms;
//! - [`strategy`]: the trained actor as a `herding::DefenderStrategy`;
//! - [`choice`]: building the scripted or the learned strategy by name;
//! - [`herding_env`]: the herding task as an [`environment::Environment`];
//! - [`pipeline`]: demonstrations, behaviour cloning and the RL pipelines;
//! - [`herding_eval`]: deterministic evaluation on the herding task.

pub mod action_map;
pub mod behaviour_cloning;
pub mod checkpoint;
pub mod choice;
pub mod environment;
pub mod exploration;
pub mod herding_env;
pub mod herding_eval;
pub mod inference;
pub mod learner;
pub mod network;
pub mod normalise;
pub mod pipeline;
pub mod replay;
pub mod reward;
pub mod state_encoding;
pub mod strategy;
pub mod toy;
pub mod training;
