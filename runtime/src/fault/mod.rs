//! Fault injection: lossy links, kills, delays, sensor dropouts, and their log.
//!
//! - [`LinkLoss`]: seeded per-link loss decided at the receiver (Bernoulli
//!   or Gilbert-Elliott), identical whether one process or many ask; the same model
//!   decides which defender misses the navigation broadcast.
//! - [`LinkDelay`]: a seeded, fixed delay in steps per link.
//! - [`FaultSpec`] / [`FaultPlan`]: the faults of a constellation file
//!   (serde, unknown keys rejected) and the validated plan asked per step.
//! - [`FaultLog`]: every fault that happened, with its step, as JSON.

mod link_delay;
mod link_loss;
mod log;
mod spec;

pub use link_delay::LinkDelay;
pub use link_loss::{BROADCAST_SENDER, LinkLoss, LossModel, StepWindow};
pub use log::{FaultEvent, FaultLog, FaultRecord};
pub use spec::{
    DelaySpec, FaultPlan, FaultSpec, FaultSpecError, KillSpec, LinkDelaySpec, LossModelKind, MAX_LINK_DELAY_STEPS,
    PacketLossSpec, SensorDropoutSpec,
};

#[cfg(test)]
mod tests;
