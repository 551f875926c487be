//! The start signal: the supervisor publishes it once, when every child has reported
//! ready; a child that must not begin before the whole run has set up (the one that
//! paces the others) waits for it with a [`StartGate`].
//!
//! Ready means more than "ports open" where children prepare after opening them
//! (connecting to their peers, a throwaway first pass of their work): without the
//! signal the pacing child could begin while the others still prepare, and its first
//! step would wait for them.

use crate::ZeroCopySend;
use crate::clock::MonotonicTime;
use crate::node::RuntimeNode;
use crate::shutdown;
use crate::topic::{Receive, Topic, TopicError, TopicPublisher, TopicQos, TopicSubscriber};

use super::heartbeat::ChildContext;

/// Service name (under the run prefix) of the start topic.
pub const START_TOPIC: &str = "supervisor/start";

/// The one message of the start topic.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[type_name("herd::StartSignal")]
pub struct StartSignal {
    /// How many children had reported ready.
    pub children_ready: u32,
}

/// The start topic's QoS for `children` children (any of them may wait for it);
/// every process must open it with the same value.
pub fn start_qos(children: usize) -> TopicQos {
    let children = children.max(1);
    TopicQos { max_publishers: 1, max_subscribers: children, buffer_size: 2, max_nodes: children + 3, history_size: 0 }
}

/// The supervisor's side: publishes the signal once.
#[derive(Debug)]
pub(super) struct StartAnnouncer {
    _topic: Topic<StartSignal>,
    publisher: TopicPublisher<StartSignal>,
    sent: bool,
}

impl StartAnnouncer {
    pub(super) fn open(node: &RuntimeNode, children: usize) -> Result<Self, TopicError> {
        let topic = Topic::<StartSignal>::open_or_create(node, START_TOPIC, &start_qos(children))?;
        let publisher = topic.publisher(0)?;
        Ok(Self { _topic: topic, publisher, sent: false })
    }

    /// Publishes the signal, the first time it is called.
    pub(super) fn announce(&mut self, children_ready: usize) -> Result<(), TopicError> {
        if !self.sent {
            self.publisher.publish(0, &StartSignal { children_ready: children_ready as u32 })?;
            self.sent = true;
        }
        Ok(())
    }
}

/// A child's wait for the start signal. Open it before reporting ready (a signal sent
/// before the gate exists is not received).
#[derive(Debug)]
pub struct StartGate {
    _topic: Topic<StartSignal>,
    subscriber: TopicSubscriber<StartSignal>,
    /// A restarted child joins a run that has started already.
    started: bool,
}

impl StartGate {
    /// Waits until the supervisor says start; `false` if SIGINT or SIGTERM came first.
    /// Returns at once in a restarted child.
    pub fn wait(&mut self) -> Result<bool, TopicError> {
        while !self.started {
            let deadline = MonotonicTime::now() + std::time::Duration::from_millis(500);
            match self.subscriber.receive_next(deadline)? {
                Receive::Message(_) => self.started = true,
                Receive::Terminated => return Ok(false),
                Receive::TimedOut if shutdown::termination_requested() => return Ok(false),
                Receive::TimedOut => {}
            }
        }
        Ok(true)
    }
}

impl ChildContext {
    /// Opens this child's [`StartGate`].
    pub fn start_gate(&self, node: &RuntimeNode) -> Result<StartGate, TopicError> {
        let topic = Topic::<StartSignal>::open_or_create(node, START_TOPIC, &start_qos(self.child_count as usize))?;
        let subscriber = topic.subscriber()?;
        Ok(StartGate { _topic: topic, subscriber, started: self.restarts > 0 })
    }
}
