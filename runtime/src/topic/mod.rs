//! Typed publish-subscribe topics over iceoryx2 shared memory, with a message
//! header on every sample and event-driven waiting.
//!
//! A topic `t` of run `herd/<run-id>` is two iceoryx2 services:
//! `herd/<run-id>/t` (publish-subscribe, payload `T`, user header
//! [`MessageHeader`]) and `herd/<run-id>/t.event` (event), which the
//! publisher notifies after each send so that subscribers can sleep in a
//! `WaitSet` instead of polling. Payloads are `#[repr(C)]` plain data that
//! derive [`ZeroCopySend`].
//!
//! QoS ([`TopicQos`]) is sized from the configured counts; every process of
//! the run must open a topic with the same QoS (the creator's values are a
//! ceiling, the openers' are minimum requirements).

mod publisher;
mod subscriber;

use std::fmt::Debug;
use std::marker::PhantomData;

use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::{event, publish_subscribe};

use crate::node::RuntimeNode;

/// The largest event id of a topic's event service (a publisher notifies with the
/// default id, 0).
const EVENT_ID_MAX: usize = 1;

pub use publisher::TopicPublisher;
pub use subscriber::{CollectEnd, Collected, Receive, TopicSubscriber, WaitMode};

/// A port that can open its shared-memory connections to the peers that exist now.
///
/// iceoryx2 opens them lazily, on a publisher's first send to a new subscriber and a
/// subscriber's first receive from a new publisher: it maps the peer's segments then,
/// and where the process's memory is locked (`mlockall`) the kernel populates every
/// page of them at once. A stage calls [`Connect::connect`] on its ports when all its
/// peers are there, before it reports ready, so that the first step does not pay it.
pub trait Connect {
    /// Opens the connections to every peer of this port that exists now.
    fn connect(&self) -> Result<(), TopicError>;
}

/// What a topic can carry: `#[repr(C)]`, `#[derive(ZeroCopySend, Clone, Copy, Debug)]` data.
pub trait Message: ZeroCopySend + Copy + Debug + 'static {}
impl<T: ZeroCopySend + Copy + Debug + 'static> Message for T {}

/// The header of every message (iceoryx2 user header), 32 bytes.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend)]
#[type_name("herd::MessageHeader")]
pub struct MessageHeader {
    /// Run (constellation) id, [`RunPrefix::numeric_id`](crate::RunPrefix::numeric_id).
    pub run_id: u64,
    /// Episode number within the run.
    pub episode: u32,
    /// Index of the sender among the topic's publishers (e.g. defender i).
    pub source: u32,
    /// Step k the payload belongs to.
    pub step: u64,
    /// CLOCK_MONOTONIC time of publication, ns.
    pub publish_time_ns: u64,
}

/// A received message: its header and a copy of its payload.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stamped<T> {
    /// The header as published.
    pub header: MessageHeader,
    /// The payload.
    pub payload: T,
}

/// Limits a topic is created with (iceoryx2 QoS), sized for the constellation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TopicQos {
    /// Publishers at most (default 1; e.g. N for the defenders' estimates).
    pub max_publishers: usize,
    /// Subscribers at most (default 8).
    pub max_subscribers: usize,
    /// Samples each subscriber buffers; the oldest is overwritten when full
    /// (default 8). Make it at least `max_publishers` times the steps a
    /// subscriber may fall behind.
    pub buffer_size: usize,
    /// Nodes that may open the topic at once (default 16).
    pub max_nodes: usize,
    /// Samples a late subscriber receives on connecting (default 0).
    pub history_size: usize,
}

impl Default for TopicQos {
    fn default() -> Self {
        Self { max_publishers: 1, max_subscribers: 8, buffer_size: 8, max_nodes: 16, history_size: 0 }
    }
}

impl TopicQos {
    /// QoS for `publishers` senders and `subscribers` receivers, buffering
    /// `steps_behind` steps of every sender (buffer = publishers x steps_behind,
    /// at least 2), nodes = publishers + subscribers + 2 (spare for a restart and a monitor).
    pub fn for_counts(publishers: usize, subscribers: usize, steps_behind: usize) -> Self {
        let publishers = publishers.max(1);
        let subscribers = subscribers.max(1);
        Self {
            max_publishers: publishers,
            max_subscribers: subscribers,
            buffer_size: (publishers * steps_behind.max(1)).max(2),
            max_nodes: publishers + subscribers + 2,
            history_size: 0,
        }
    }
}

/// Errors of topics and their ports; `reason` is iceoryx2's error.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum TopicError {
    /// The service name is not acceptable to iceoryx2.
    #[error("topic name {0:?} is not a valid iceoryx2 service name")]
    BadName(String),
    /// Opening or creating a service failed (e.g. incompatible QoS or payload type).
    #[error("cannot open topic {topic:?}: {reason}")]
    Open {
        /// Full service name.
        topic: String,
        /// iceoryx2's reason.
        reason: String,
    },
    /// Creating a publisher, subscriber, notifier, listener or waitset failed
    /// (e.g. more ports than the QoS allows).
    #[error("cannot create {port} on topic {topic:?}: {reason}")]
    Port {
        /// Full service name.
        topic: String,
        /// Which port.
        port: &'static str,
        /// iceoryx2's reason.
        reason: String,
    },
    /// Sending, receiving or waiting failed.
    #[error("{op} on topic {topic:?} failed: {reason}")]
    Io {
        /// Full service name.
        topic: String,
        /// The operation.
        op: &'static str,
        /// iceoryx2's reason.
        reason: String,
    },
}

type PubSubFactory<T> = publish_subscribe::PortFactory<ipc::Service, T, MessageHeader>;

/// A typed topic of the run: open it, then make publishers and subscribers.
#[derive(Debug)]
pub struct Topic<T: Message> {
    name: String,
    run_id: u64,
    pubsub: PubSubFactory<T>,
    event: event::PortFactory<ipc::Service>,
    _payload: PhantomData<T>,
}

impl<T: Message> Topic<T> {
    /// Opens topic `herd/<run-id>/<topic>`, creating it if needed, with `qos`.
    pub fn open_or_create(node: &RuntimeNode, topic: &str, qos: &TopicQos) -> Result<Self, TopicError> {
        let name = node.prefix().service_name(topic);
        let open_err = |e: &dyn Debug| TopicError::Open { topic: name.clone(), reason: format!("{e:?}") };
        let service_name: ServiceName = name.as_str().try_into().map_err(|_| TopicError::BadName(name.clone()))?;
        let pubsub = node
            .iceoryx2()
            .service_builder(&service_name)
            .publish_subscribe::<T>()
            .user_header::<MessageHeader>()
            .max_publishers(qos.max_publishers)
            .max_subscribers(qos.max_subscribers)
            .subscriber_max_buffer_size(qos.buffer_size)
            .history_size(qos.history_size)
            .max_nodes(qos.max_nodes)
            .enable_safe_overflow(true)
            .open_or_create()
            .map_err(|e| open_err(&e))?;
        let event_name = format!("{name}.event");
        let event_service_name: ServiceName =
            event_name.as_str().try_into().map_err(|_| TopicError::BadName(event_name.clone()))?;
        let event = node
            .iceoryx2()
            .service_builder(&event_service_name)
            .event()
            // One event id is all a topic uses (new data). Every wait drains the listener's
            // per-id counters: iceoryx2's default of 256 ids made that 256 atomic swaps,
            // 4 % of a 50 + 20 step's CPU (perf, 2026-12-16).
            .event_id_max_value(EVENT_ID_MAX)
            .max_notifiers(qos.max_publishers)
            .max_listeners(qos.max_subscribers)
            .max_nodes(qos.max_nodes)
            .open_or_create()
            .map_err(|e| open_err(&e))?;
        Ok(Self { name, run_id: node.prefix().numeric_id(), pubsub, event, _payload: PhantomData })
    }

    /// The full service name, `herd/<run-id>/<topic>`.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Subscribers connected now (all processes).
    pub fn subscriber_count(&self) -> usize {
        self.pubsub.dynamic_config().number_of_subscribers()
    }

    /// Publishers connected now (all processes).
    pub fn publisher_count(&self) -> usize {
        self.pubsub.dynamic_config().number_of_publishers()
    }

    /// A publisher whose messages carry `source` in their header.
    pub fn publisher(&self, source: u32) -> Result<TopicPublisher<T>, TopicError> {
        TopicPublisher::create(self, source)
    }

    /// A subscriber that waits in `WaitMode::Block` (change with `set_wait_mode`).
    pub fn subscriber(&self) -> Result<TopicSubscriber<T>, TopicError> {
        TopicSubscriber::create(self)
    }
}
