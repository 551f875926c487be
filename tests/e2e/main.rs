//! Every integration test of the workspace, in one test binary (one link step of the
//! whole dependency tree, burn and iceoryx2 included, instead of sixteen). The `mod`
//! list is the table of contents.
//!
//! The tests share one process, so each takes a guard first ([`support::exclusive`] or
//! [`support::shared`]): a test that starts processes, uses iceoryx2, reads the wall clock
//! against deadlines or keeps the cores busy runs alone; light in-process tests run beside
//! each other.

mod support;

// The world model, whole missions in process; the contracts of every clock and strategy.
mod contracts;
mod world;

// The runtime with real processes: clocks, topics, the supervisor, shared memory.
mod runtime;

// The `herd` command line: bad input, `sim`, `eval`, `train`, an installed copy.
mod cli;
mod installed;
mod train;

// Whole constellations under `herd run`.
mod chaos;
mod cleanup;
mod discovery;
mod equivalence;
mod errors;
mod faults;
mod hardening;
mod hosts;
mod isolation;
mod observer;
mod realtime;
