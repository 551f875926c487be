//! herding-runtime: a domain-agnostic real-time runtime on iceoryx2 (it knows
//! nothing about herding).
//!
//! # Brief overview
//!
//! - [`node`]: [`RunPrefix`] (`herd/<run-id>`, every name of a run lives under
//!   it) and [`RuntimeNode`], a process's iceoryx2 node (quiet logs,
//!   SIGINT/SIGTERM handled, `wait(period) -> bool`).
//! - [`topic`]: typed publish-subscribe of `#[repr(C)]` [`ZeroCopySend`]
//!   payloads with a [`MessageHeader`] (run id, episode, source, step,
//!   CLOCK_MONOTONIC publish time); [`TopicSubscriber::receive_step`] waits
//!   event-driven (or spin-then-block, or busy-poll) for the message of step k
//!   until a deadline; [`TopicSubscriber::collect_step`] gathers step k from
//!   several sources.
//! - [`clock`]: [`Clock`] with [`LockstepClock`], [`RealtimeClock`] (absolute
//!   deadlines, default 15 Hz, counts misses) and [`ManualClock`];
//!   [`HoldLast`] is the late-input policy; [`MonotonicTime`] the time base.
//! - [`monitor`]: [`LatencyMonitor`], HdrHistogram per stage in µs, summary
//!   JSON with a verdict against the step budget, interval log, percentile CSV.
//! - [`supervisor`]: [`Supervisor`] spawns [`ChildSpec`]s, waits until all are
//!   ready, signals start, watches (waitpid, node liveness, heartbeats), restarts under a
//!   [`RestartPolicy`], shuts down cleanly and removes the run's shared memory;
//!   children use [`ChildContext`] and [`HeartbeatPublisher`].
//! - [`fault`]: [`LinkLoss`] (seeded per-link Bernoulli or Gilbert-Elliott loss,
//!   the same decisions in one process or many), [`FaultSpec`] / [`FaultPlan`]
//!   and the [`FaultLog`].
//! - [`shutdown`]: the sticky, process-wide termination flag.
//! - [`scheduling`]: `SCHED_FIFO` for a stage process (where the OS allows it).
//! - [`keep_awake`]: [`AwakeCores`] keeps the cores from halting during a run
//!   ([`KeepAwake`]: a 0 µs wake-up latency request, or `SCHED_IDLE` spinners).
//!
//! # Example
//!
//! A stage loop in lockstep (in a real constellation publisher and
//! subscriber live in different processes):
//!
//! ```
//! use herding_runtime::{Clock, LockstepClock, Receive, RunPrefix, RuntimeNode, Topic, TopicQos, ZeroCopySend};
//!
//! #[repr(C)]
//! #[derive(Debug, Clone, Copy, ZeroCopySend)]
//! #[type_name("doc::Reading")]
//! struct Reading { value: f64 }
//!
//! let prefix = RunPrefix::unique("doc");
//! let node = RuntimeNode::create(&prefix, "stage").unwrap();
//! let topic = Topic::<Reading>::open_or_create(&node, "reading", &TopicQos::default()).unwrap();
//! let publisher = topic.publisher(0).unwrap();
//! let mut subscriber = topic.subscriber().unwrap();
//! let mut clock = LockstepClock::new(Some(3));
//! while let Some(k) = clock.next_step() {
//!     publisher.publish(k, &Reading { value: k as f64 }).unwrap();
//!     let Receive::Message(m) = subscriber.receive_step(k, clock.input_deadline()).unwrap() else { panic!() };
//!     assert_eq!(m.header.step, k);
//!     assert_eq!(m.payload.value, k as f64);
//! }
//! ```
#![warn(missing_docs)]

pub mod clock;
pub mod fault;
pub mod keep_awake;
pub mod monitor;
pub mod node;
pub mod scheduling;
pub mod shutdown;
pub mod supervisor;
pub mod topic;

pub use clock::{Clock, HoldLast, LockstepClock, ManualClock, MonotonicTime, RealtimeClock};
pub use fault::{
    BROADCAST_SENDER, FaultEvent, FaultLog, FaultPlan, FaultSpec, LinkDelay, LinkLoss, LossModel, StepWindow,
};
/// Derive macro and trait for payloads that may travel through shared memory.
pub use iceoryx2::prelude::ZeroCopySend;
pub use keep_awake::{AwakeCores, AwakeReport, KeepAwake};
pub use monitor::{LatencyMonitor, LatencySummary, Verdict};
pub use node::{RunPrefix, RuntimeNode};
pub use supervisor::{
    ChildContext, ChildSpec, HeartbeatPublisher, RestartPolicy, Supervisor, SupervisorConfig, SupervisorReport,
    SupervisorStatus,
};
pub use topic::{Connect, MessageHeader, Receive, Stamped, Topic, TopicPublisher, TopicQos, TopicSubscriber, WaitMode};
