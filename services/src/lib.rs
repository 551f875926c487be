//! # herding-services
//!
//! The constellation's processes, each a thin loop around the pure stages of
//! `herding::world::stages`, and the fixed-size messages they exchange:
//!
//! ```text
//! plant --WorldState(k)--> sensing --Observation(k)--> defender i (x N)
//! defender i --Estimate_i(k)--> defenders within r_com (negotiation)
//! defender i --Decision_i(k)--> controller --Command(k)--> plant
//! ```

pub mod messages;
