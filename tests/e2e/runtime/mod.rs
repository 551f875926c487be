//! The runtime crate with real processes (its test node, `herd-runtime-testnode`).

mod common;

mod clock;
mod connect;
mod leftovers;
mod supervisor;
mod topic;
mod wakeup;
