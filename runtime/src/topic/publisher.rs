//! The sending side of a topic: stamp the header, send, wake the subscribers.

use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;

use super::{Connect, Message, MessageHeader, Topic, TopicError};
use crate::clock::MonotonicTime;

/// Publishes `T` on one topic; every sample gets a [`MessageHeader`].
#[derive(Debug)]
pub struct TopicPublisher<T: Message> {
    topic: String,
    publisher: Publisher<ipc::Service, T, MessageHeader>,
    notifier: Notifier<ipc::Service>,
    run_id: u64,
    source: u32,
    episode: u32,
}

impl<T: Message> TopicPublisher<T> {
    pub(super) fn create(topic: &Topic<T>, source: u32) -> Result<Self, TopicError> {
        let port_err = |port: &'static str, e: &dyn std::fmt::Debug| TopicError::Port {
            topic: topic.name.clone(),
            port,
            reason: format!("{e:?}"),
        };
        let publisher = topic.pubsub.publisher_builder().create().map_err(|e| port_err("publisher", &e))?;
        let notifier = topic.event.notifier_builder().create().map_err(|e| port_err("notifier", &e))?;
        Ok(Self { topic: topic.name.clone(), publisher, notifier, run_id: topic.run_id, source, episode: 0 })
    }

    /// Sets the episode written into the following headers (default 0).
    pub fn set_episode(&mut self, episode: u32) {
        self.episode = episode;
    }

    /// Publishes `payload` as step `step`, stamped with the current
    /// CLOCK_MONOTONIC time, and notifies waiting subscribers.
    /// Returns the header that was sent.
    pub fn publish(&self, step: u64, payload: &T) -> Result<MessageHeader, TopicError> {
        let header = MessageHeader {
            run_id: self.run_id,
            episode: self.episode,
            source: self.source,
            step,
            publish_time_ns: MonotonicTime::now().as_nanos(),
        };
        self.publish_with_header(header, payload)?;
        Ok(header)
    }

    /// Publishes `payload` with an explicit header (e.g. to forward a message).
    pub fn publish_with_header(&self, header: MessageHeader, payload: &T) -> Result<(), TopicError> {
        let io_err = |op: &'static str, e: &dyn std::fmt::Debug| TopicError::Io {
            topic: self.topic.clone(),
            op,
            reason: format!("{e:?}"),
        };
        let mut sample = self.publisher.loan_uninit().map_err(|e| io_err("loan", &e))?;
        *sample.user_header_mut() = header;
        sample.write_payload(*payload).send().map_err(|e| io_err("send", &e))?;
        self.notifier.notify().map_err(|e| io_err("notify", &e))?;
        Ok(())
    }

    /// The `source` index this publisher writes into its headers.
    pub fn source(&self) -> u32 {
        self.source
    }
}

impl<T: Message> Connect for TopicPublisher<T> {
    /// Connects the publisher to every subscriber and the notifier to every listener.
    fn connect(&self) -> Result<(), TopicError> {
        let io_err = |e: &dyn std::fmt::Debug| TopicError::Io {
            topic: self.topic.clone(),
            op: "connect",
            reason: format!("{e:?}"),
        };
        self.publisher.update_connections().map_err(|e| io_err(&e))?;
        self.notifier.update_connections().map_err(|e| io_err(&e))
    }
}
