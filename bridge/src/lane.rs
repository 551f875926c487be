//! One topic across the link: the local subscriber whose messages go to the hosts that
//! read them, and the local publisher of the messages that come from the hosts that
//! write them. A message travels as its recorded form (`herding_services::record`:
//! JSON with its header), and is checked when it comes in (counts within the
//! capacities, every number finite) before it is published here.

use anyhow::{Context, Result};
use herding_runtime::clock::MonotonicTime;
use herding_runtime::{Connect, MessageHeader, Receive, Topic, TopicPublisher, TopicSubscriber};
use herding_services::record;

use crate::process::Ending;

/// A topic's traffic through the bridge, whatever its message type.
pub trait Lane {
    /// The topic's name.
    fn topic(&self) -> &'static str;
    /// The local messages waiting to be sent (already encoded), with their steps and the
    /// end of the mission they say. Only messages of the stages here: `sent_here` says, by
    /// the header's source, whether a message is one of theirs (the bridge's own
    /// publications come back to it too).
    fn outgoing(&mut self, sent_here: &dyn Fn(u32) -> bool) -> Result<Vec<Outgoing>>;
    /// Publishes a message that came in, under this run's id: its step and the end of
    /// the mission it says, or why it was refused.
    fn incoming(&self, bytes: &[u8], run_id: u64) -> Result<(u64, Option<u32>)>;
    /// Publishes here the message that ends the mission at `step` with `status`, where
    /// this lane publishes and its topic has one (the observation).
    fn publish_end(&self, step: u64, status: u32, run_id: u64) -> Result<()>;
    /// The local ports, to connect them before the run.
    fn ports(&self) -> Vec<&dyn Connect>;
}

/// A local message to send: its step, its encoded form, the end of the mission it says.
pub type Outgoing = (u64, Vec<u8>, Option<u32>);

/// A [`Lane`] of message type `T`.
pub struct TypedLane<T: Ending> {
    subscriber: Option<TopicSubscriber<T>>,
    publisher: Option<TopicPublisher<T>>,
}

impl<T: Ending> TypedLane<T> {
    /// The lane of `topic`: a subscriber where it `sends`, a publisher where it `receives`.
    pub fn open(topic: &Topic<T>, sends: bool, receives: bool) -> Result<Self> {
        let subscriber = sends.then(|| topic.subscriber()).transpose()?;
        // The source of the forwarded header is kept; this one is never written.
        let publisher = receives.then(|| topic.publisher(u32::MAX)).transpose()?;
        Ok(Self { subscriber, publisher })
    }
}

impl<T: Ending> Lane for TypedLane<T> {
    fn topic(&self) -> &'static str {
        T::TOPIC
    }

    fn outgoing(&mut self, sent_here: &dyn Fn(u32) -> bool) -> Result<Vec<Outgoing>> {
        let mut out = Vec::new();
        let Some(subscriber) = self.subscriber.as_mut() else { return Ok(out) };
        while let Receive::Message(m) =
            subscriber.receive_next(MonotonicTime::now()).with_context(|| format!("reading {}", T::TOPIC))?
        {
            if sent_here(m.header.source) {
                out.push((m.header.step, record::encode(m.header, &m.payload), m.payload.terminal_status()));
            }
        }
        Ok(out)
    }

    fn incoming(&self, bytes: &[u8], run_id: u64) -> Result<(u64, Option<u32>)> {
        let (h, payload) = record::decode::<T>(bytes)?;
        let header = MessageHeader {
            run_id,
            episode: h.episode,
            source: h.source,
            step: h.step,
            publish_time_ns: h.publish_time_ns,
        };
        if let Some(publisher) = &self.publisher {
            publisher.publish_with_header(header, &payload)?;
        }
        Ok((h.step, payload.terminal_status()))
    }

    fn publish_end(&self, step: u64, status: u32, run_id: u64) -> Result<()> {
        let (Some(publisher), Some(end)) = (&self.publisher, T::end_of_mission(step, status)) else { return Ok(()) };
        let header =
            MessageHeader { run_id, episode: 0, source: 0, step, publish_time_ns: MonotonicTime::now().as_nanos() };
        publisher.publish_with_header(header, &end)?;
        Ok(())
    }

    fn ports(&self) -> Vec<&dyn Connect> {
        let mut ports: Vec<&dyn Connect> = Vec::new();
        if let Some(s) = &self.subscriber {
            ports.push(s);
        }
        if let Some(p) = &self.publisher {
            ports.push(p);
        }
        ports
    }
}
