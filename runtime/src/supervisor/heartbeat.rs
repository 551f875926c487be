//! The readiness and heartbeat topic between the supervisor and its children.
//!
//! Each child publishes [`Heartbeat`]s on `herd/<run-id>/supervisor/heartbeat`:
//! `Ready` once its ports are open, `Alive` with its step (once per step),
//! and `Done` before a normal exit. The supervisor starts the episode when
//! every child is ready (the start signal of `supervisor::start`), and treats a ready child that has not beaten for
//! the heartbeat timeout as hung.
//!
//! A child learns who it is from the environment the supervisor sets
//! ([`ChildContext::from_env`]).

use crate::ZeroCopySend;
use crate::node::{NameError, RunPrefix, RuntimeNode};
use crate::topic::{Topic, TopicError, TopicPublisher, TopicQos};

/// Service name (under the run prefix) of the heartbeat topic.
pub const HEARTBEAT_TOPIC: &str = "supervisor/heartbeat";

/// Environment variables the supervisor gives each child.
pub mod env {
    /// The run id (the prefix is `herd/<run-id>`).
    pub const RUN_ID: &str = "HERD_RUN_ID";
    /// The child's process name.
    pub const PROCESS_NAME: &str = "HERD_PROCESS_NAME";
    /// The child's index among the supervised children.
    pub const CHILD_INDEX: &str = "HERD_CHILD_INDEX";
    /// How many children the supervisor runs (sizes the heartbeat topic).
    pub const CHILD_COUNT: &str = "HERD_CHILD_COUNT";
    /// How often this child was restarted before (0 at first start).
    pub const RESTARTS: &str = "HERD_RESTARTS";
    /// The run's step when the child was (re)started, if known.
    pub const START_STEP: &str = "HERD_START_STEP";
}

/// What a heartbeat says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum ChildState {
    /// Ports are open; the child can take part in the episode.
    Ready = 1,
    /// Working on the given step.
    Alive = 2,
    /// Finished normally; about to exit with status 0.
    Done = 3,
}

impl ChildState {
    fn from_raw(raw: u32) -> Option<Self> {
        match raw {
            1 => Some(Self::Ready),
            2 => Some(Self::Alive),
            3 => Some(Self::Done),
            _ => None,
        }
    }
}

/// One heartbeat message.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[type_name("herd::Heartbeat")]
pub struct Heartbeat {
    /// The child's index.
    pub child: u32,
    /// [`ChildState`] as u32.
    pub state: u32,
    /// The child's pid.
    pub pid: u32,
    /// The child's restart count.
    pub restarts: u32,
    /// The step it works on (0 before the first step).
    pub step: u64,
}

impl Heartbeat {
    /// The decoded state, if valid.
    pub fn child_state(&self) -> Option<ChildState> {
        ChildState::from_raw(self.state)
    }
}

/// The heartbeat topic's QoS for `children` children: every process must
/// open it with the same value.
pub fn heartbeat_qos(children: usize) -> TopicQos {
    let publishers = children.max(1);
    TopicQos {
        max_publishers: publishers,
        max_subscribers: 2,
        buffer_size: (publishers * 8).max(16),
        max_nodes: publishers + 3,
        history_size: 0,
    }
}

/// Who a supervised child is, read from its environment.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChildContext {
    /// The run prefix.
    pub prefix: RunPrefix,
    /// The process name.
    pub name: String,
    /// The child's index.
    pub index: u32,
    /// The number of children.
    pub child_count: u32,
    /// Restarts before this start (0 at first start).
    pub restarts: u32,
    /// The run's step at (re)start, if the supervisor knew it.
    pub start_step: Option<u64>,
}

/// Why the child's environment is incomplete.
#[derive(Debug, thiserror::Error)]
pub enum ChildContextError {
    /// A variable is missing or not a number.
    #[error("environment variable {name} is missing or invalid (set by the supervisor)")]
    Missing {
        /// The variable.
        name: &'static str,
    },
    /// The run id is not acceptable.
    #[error(transparent)]
    Name(#[from] NameError),
}

impl ChildContext {
    /// Reads `HERD_RUN_ID`, `HERD_PROCESS_NAME`, `HERD_CHILD_INDEX`,
    /// `HERD_CHILD_COUNT`, `HERD_RESTARTS` and `HERD_START_STEP`.
    pub fn from_env() -> Result<Self, ChildContextError> {
        fn var(name: &'static str) -> Result<String, ChildContextError> {
            std::env::var(name).map_err(|_| ChildContextError::Missing { name })
        }
        fn number<T: std::str::FromStr>(name: &'static str) -> Result<T, ChildContextError> {
            var(name)?.parse().map_err(|_| ChildContextError::Missing { name })
        }
        Ok(Self {
            prefix: RunPrefix::new(&var(env::RUN_ID)?)?,
            name: var(env::PROCESS_NAME)?,
            index: number(env::CHILD_INDEX)?,
            child_count: number(env::CHILD_COUNT)?,
            restarts: number(env::RESTARTS).unwrap_or(0),
            start_step: number(env::START_STEP).ok(),
        })
    }

    /// Opens the heartbeat topic and a publisher for this child.
    pub fn heartbeat(&self, node: &RuntimeNode) -> Result<HeartbeatPublisher, TopicError> {
        let topic =
            Topic::<Heartbeat>::open_or_create(node, HEARTBEAT_TOPIC, &heartbeat_qos(self.child_count as usize))?;
        let publisher = topic.publisher(self.index)?;
        Ok(HeartbeatPublisher { _topic: topic, publisher, child: self.index, restarts: self.restarts })
    }
}

/// A child's sending side of the heartbeat topic.
#[derive(Debug)]
pub struct HeartbeatPublisher {
    _topic: Topic<Heartbeat>,
    publisher: TopicPublisher<Heartbeat>,
    child: u32,
    restarts: u32,
}

impl HeartbeatPublisher {
    fn send(&self, state: ChildState, step: u64) -> Result<(), TopicError> {
        let beat = Heartbeat {
            child: self.child,
            state: state as u32,
            pid: std::process::id(),
            restarts: self.restarts,
            step,
        };
        self.publisher.publish(step, &beat).map(|_| ())
    }

    /// Reports that the child is ready.
    pub fn ready(&self) -> Result<(), TopicError> {
        self.send(ChildState::Ready, 0)
    }

    /// Reports that the child works on `step`.
    pub fn beat(&self, step: u64) -> Result<(), TopicError> {
        self.send(ChildState::Alive, step)
    }

    /// Reports a normal end after `step`.
    pub fn done(&self, step: u64) -> Result<(), TopicError> {
        self.send(ChildState::Done, step)
    }
}
