//! The supervisor: spawn children, wait until all are ready, say start
//! ([`StartSignal`], which a child may wait for with a [`StartGate`]), watch them,
//! restart the dead, stop everything cleanly, and remove the run's shared memory.
//!
//! Watching combines three signals, checked in every [`Supervisor::poll`]:
//! - `waitpid(WNOHANG)` on each child (exit status or signal);
//! - iceoryx2 node liveness (`Node::list`): a dead node of the run has its
//!   resources removed at once (`DeadNodeView::try_remove_stale_resources`);
//! - heartbeats ([`HeartbeatPublisher`]): a ready child silent for longer
//!   than the heartbeat timeout is SIGKILLed and treated as dead.
//!
//! A child that exits with status 0 is finished. Any other end is restarted
//! under its [`RestartPolicy`] after its backoff, once the run's dead nodes
//! are cleaned up; every restart is logged with the run's step (the largest
//! step seen in any heartbeat). [`Supervisor::shutdown`] forwards SIGTERM,
//! waits the grace period, SIGKILLs stragglers, cleans up and sweeps the
//! run's remaining files; the caller turns the [`SupervisorReport`] into an
//! exit code.

mod child;
pub(crate) mod cleanup;
mod heartbeat;
mod run;
mod spec;
mod start;

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

pub use child::DeathCause;
pub use cleanup::{
    ABANDONED_SEGMENT_AGE, DeadNodeCleanup, ICEORYX2_ROOT, RunFootprint, SHM_DIR, dead_node_pids,
    remove_abandoned_segments, remove_dead_event_sockets, remove_dead_nodes, remove_interrupted_leftovers,
};
pub use heartbeat::{
    ChildContext, ChildContextError, ChildState, HEARTBEAT_TOPIC, Heartbeat, HeartbeatPublisher, env, heartbeat_qos,
};
pub use run::Supervisor;
pub use spec::{ChildSpec, RestartPolicy, SupervisorConfig};
pub use start::{START_TOPIC, StartGate, StartSignal, start_qos};

use crate::fault::FaultLog;

/// Where the supervised run stands after a poll.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum SupervisorStatus {
    /// Children are starting or running.
    Running,
    /// Every child exited with status 0.
    AllFinished,
    /// SIGINT or SIGTERM reached the supervisor.
    Terminated,
    /// A child died and its restart policy allows no further restart.
    GaveUp {
        /// The child.
        process: String,
        /// How it ended the last time.
        cause: DeathCause,
    },
}

/// One restart, as logged.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RestartRecord {
    /// The child.
    pub process: String,
    /// Its restart number, from 1.
    pub attempt: u32,
    /// The run's step when it was restarted (None before the first heartbeat step).
    pub step: Option<u64>,
    /// Why it had died.
    pub cause: DeathCause,
    /// Seconds since the supervisor started.
    pub at_s: f64,
    /// The new pid (None if the start failed).
    pub pid: Option<i32>,
}

/// The last known state of one child.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChildReport {
    /// The child's name.
    pub name: String,
    /// Restarts done.
    pub restarts: u32,
    /// The last step it reported.
    pub last_step: Option<u64>,
    /// Its last pid.
    pub pid: Option<i32>,
    /// How it ended (None if it was still running at shutdown).
    pub end: Option<DeathCause>,
}

/// Everything the supervisor did, for the run's summary and exit code.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SupervisorReport {
    /// The status at shutdown.
    pub status: SupervisorStatus,
    /// The largest step any child reported.
    pub last_step: Option<u64>,
    /// Every restart, in order.
    pub restarts: Vec<RestartRecord>,
    /// Every child.
    pub children: Vec<ChildReport>,
    /// Kills and restarts with their steps.
    pub fault_log: FaultLog,
    /// Dead nodes whose resources were removed during the run and at the end.
    pub dead_nodes_cleaned: DeadNodeCleanup,
    /// Children that ignored SIGTERM and were SIGKILLed at shutdown.
    pub stragglers_killed: Vec<String>,
    /// Files of the run that were still there at the end and were removed.
    pub files_removed: Vec<PathBuf>,
    /// Files of the run that remained after the sweep (should be empty).
    pub files_left: Vec<PathBuf>,
    /// Files that earlier herd runs, killed while they created or removed their iceoryx2
    /// resources, left behind, removed at the start ([`remove_interrupted_leftovers`]).
    #[serde(default)]
    pub interrupted_leftovers_removed: Vec<PathBuf>,
}

/// Errors that stop the supervisor from running the children at all.
#[derive(Debug, thiserror::Error)]
pub enum SupervisorError {
    /// Two children share a name.
    #[error("two children are named {0:?}; names must be unique")]
    DuplicateName(String),
    /// A child could not be started.
    #[error("cannot start {name:?} ({program}): {source}")]
    Spawn {
        /// The child.
        name: String,
        /// Its program.
        program: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// The supervisor's node could not be created.
    #[error(transparent)]
    Node(#[from] crate::node::NodeError),
    /// The heartbeat topic could not be opened.
    #[error(transparent)]
    Topic(#[from] crate::topic::TopicError),
    /// Not every child reported ready in time.
    #[error("not ready within the timeout: {}", missing.join(", "))]
    NotReady {
        /// The children that did not report ready.
        missing: Vec<String>,
    },
    /// A child died during start-up and may not be restarted.
    #[error("{process} died during start-up ({cause}) and may not be restarted")]
    GaveUpDuringStart {
        /// The child.
        process: String,
        /// How it ended.
        cause: DeathCause,
    },
    /// SIGINT or SIGTERM arrived during start-up.
    #[error("terminated during start-up")]
    Terminated,
}
