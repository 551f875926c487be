//! # herding
//!
//! The world model of `SPEC.md`: a team of slower defenders herds a faster attacking
//! swarm away from a protected area and into a safe area, by deciding the five
//! parameters of an open arc that closes into a loop.
//!
//! Pure and deterministic: no I/O, no threads, no clocks; every random draw comes from
//! a seeded generator passed in.
//!
//! - [`math`], [`geometry`]: vectors, angles, segments, polygons, circular intervals;
//! - [`dynamics`], [`plant`]: the double integrator (SPEC §2) and the unicycle (§10);
//! - [`attackers`]: the swarm's strategy and hidden parameters (§3);
//! - [`sensing`]: noise, the Kalman filter, swarm descriptors (§4);
//! - [`formation`]: θ, bounds, slots, arc, scale transfer (§5, §9);
//! - [`strings`], [`outcome`], [`non_escape`], [`metrics`]: barriers, outcomes, φ_nea and metrics (§5, §6);
//! - [`negotiation`], [`connectivity`], [`control`], [`guiding`]: distributed deployment (§9);
//! - [`params`], [`scenario`], [`lab`]: model constants, scenarios and the lab's units (§1, §10, §11);
//! - [`world`]: one step in the order of §9, driven by a [`world::DefenderStrategy`];
//! - [`scripted`]: a hand-written formation strategy, the non-learned reference.

pub mod attackers;
pub mod connectivity;
pub mod control;
pub mod dynamics;
pub mod formation;
pub mod geometry;
pub mod guiding;
pub mod lab;
pub mod math;
pub mod metrics;
pub mod negotiation;
pub mod non_escape;
pub mod outcome;
pub mod params;
pub mod plant;
pub mod scenario;
pub mod scripted;
pub mod sensing;
pub mod strings;
pub mod world;

pub use math::{Real, Vec2};
pub use scenario::{InitKind, InitialState, Scenario, ScenarioError};
pub use world::{DefenderStrategy, Observation, Outcome, Phase, World};
