//! The receiving side of a topic: wait (event-driven) for the message of step k.
//!
//! Samples are copied out of shared memory at once (iceoryx2 lends only a
//! few at a time) into a small queue in the order received (each
//! publisher's samples in order; across publishers the order is unspecified). Asking for step k
//! discards queued messages of earlier steps (counted in
//! [`TopicSubscriber::stale_discarded`]) and keeps those of later steps.

use std::collections::VecDeque;
use std::time::Duration;

use iceoryx2::port::listener::Listener;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use iceoryx2_bb_posix::file_descriptor::FileDescriptorBased;

use super::{Connect, Message, MessageHeader, Stamped, Topic, TopicError};
use crate::clock::MonotonicTime;
use crate::shutdown;

/// Messages of future steps kept at most; the oldest is dropped beyond it.
const PENDING_LIMIT: usize = 1024;
/// Busy-poll iterations between two checks for SIGINT/SIGTERM.
const POLLS_PER_SIGNAL_CHECK: u32 = 4096;
/// How long [`TopicSubscriber::collect_step`] blocks before it looks at the queue again
/// even without a notification.
pub const COLLECT_RECHECK: std::time::Duration = std::time::Duration::from_millis(2);

/// How a subscriber waits for data.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum WaitMode {
    /// Sleep on the topic's iceoryx2 listener until the publisher's notification
    /// (no CPU while waiting; ~40 µs wake-up per hop on a VM).
    #[default]
    Block,
    /// Poll for up to the given time, then sleep as in `Block`.
    SpinThenBlock(Duration),
    /// Poll until data or deadline (one core at 100 %; lowest latency).
    BusyPoll,
    /// Poll for up to the given time, giving the core to any other runnable process
    /// between two polls (`sched_yield`), then sleep as in `Block`. Where more
    /// processes than cores take turns within one step, the data often comes while
    /// the waiter is still runnable: no sleep, no wake-up, and the senders' notifications
    /// coalesce into none.
    YieldThenBlock(Duration),
}

/// The result of waiting for one message.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Receive<T> {
    /// The awaited message.
    Message(Stamped<T>),
    /// The deadline passed first.
    TimedOut,
    /// SIGINT or SIGTERM arrived; the caller should wind down.
    Terminated,
}

/// Why collecting the messages of one step ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CollectEnd {
    /// All expected sources delivered.
    Complete,
    /// The deadline passed with some sources missing.
    TimedOut,
    /// SIGINT or SIGTERM arrived.
    Terminated,
}

/// The messages of one step from several sources.
#[derive(Debug, Clone, PartialEq)]
pub struct Collected<T> {
    /// One message per source that delivered, in the order received (each
    /// publisher's messages in order; the order across publishers is unspecified).
    pub messages: Vec<Stamped<T>>,
    /// Why collection ended.
    pub end: CollectEnd,
}

enum Woken {
    Maybe,
    TimedOut,
    Terminated,
}

/// Receives `T` from one topic.
#[derive(Debug)]
pub struct TopicSubscriber<T: Message> {
    topic: String,
    subscriber: Subscriber<ipc::Service, T, MessageHeader>,
    listener: Listener<ipc::Service>,
    /// The listener's socket, owned by `listener` and open as long as it lives (read
    /// once: `file_descriptor()` takes the listener's lock on every call).
    listener_fd: i32,
    pending: VecDeque<Stamped<T>>,
    mode: WaitMode,
    stale_discarded: u64,
}

impl<T: Message> TopicSubscriber<T> {
    pub(super) fn create(topic: &Topic<T>) -> Result<Self, TopicError> {
        let port_err = |port: &'static str, e: &dyn std::fmt::Debug| TopicError::Port {
            topic: topic.name.clone(),
            port,
            reason: format!("{e:?}"),
        };
        let subscriber = topic.pubsub.subscriber_builder().create().map_err(|e| port_err("subscriber", &e))?;
        let listener = topic.event.listener_builder().create().map_err(|e| port_err("listener", &e))?;
        // SAFETY: the descriptor is only polled, never closed or read from here; the
        // listener keeps it open for as long as it, and so `Self`, lives.
        let listener_fd = unsafe { listener.file_descriptor().native_handle() };
        Ok(Self {
            topic: topic.name.clone(),
            subscriber,
            listener,
            listener_fd,
            pending: VecDeque::new(),
            mode: WaitMode::Block,
            stale_discarded: 0,
        })
    }

    /// Chooses how to wait (default [`WaitMode::Block`]).
    pub fn set_wait_mode(&mut self, mode: WaitMode) {
        self.mode = mode;
    }

    /// Messages discarded because a later step was asked for first.
    pub fn stale_discarded(&self) -> u64 {
        self.stale_discarded
    }

    /// The next message in arrival order, without waiting.
    pub fn try_receive(&mut self) -> Result<Option<Stamped<T>>, TopicError> {
        self.drain()?;
        Ok(self.pending.pop_front())
    }

    /// The newest message available now (older ones are dropped), without waiting.
    pub fn receive_latest(&mut self) -> Result<Option<Stamped<T>>, TopicError> {
        self.drain()?;
        let latest = self.pending.pop_back();
        self.pending.clear();
        Ok(latest)
    }

    /// Waits for the next message in arrival order, until `deadline`.
    pub fn receive_next(&mut self, deadline: MonotonicTime) -> Result<Receive<T>, TopicError> {
        loop {
            self.drain()?;
            if let Some(message) = self.pending.pop_front() {
                return Ok(Receive::Message(message));
            }
            match self.wait(deadline)? {
                Woken::Maybe => {}
                Woken::TimedOut => {
                    self.drain()?;
                    return Ok(self.pending.pop_front().map_or(Receive::TimedOut, Receive::Message));
                }
                Woken::Terminated => return Ok(Receive::Terminated),
            }
        }
    }

    /// Waits until the message of step `step` arrives or `deadline` passes.
    /// Messages of earlier steps are discarded, later ones kept.
    pub fn receive_step(&mut self, step: u64, deadline: MonotonicTime) -> Result<Receive<T>, TopicError> {
        loop {
            self.drain()?;
            self.discard_before(step);
            if let Some(i) = self.pending.iter().position(|m| m.header.step == step) {
                let message = self.pending.remove(i).expect("index from position");
                return Ok(Receive::Message(message));
            }
            match self.wait(deadline)? {
                Woken::Maybe => {}
                Woken::TimedOut => {
                    self.drain()?;
                    if let Some(i) = self.pending.iter().position(|m| m.header.step == step) {
                        let message = self.pending.remove(i).expect("index from position");
                        return Ok(Receive::Message(message));
                    }
                    return Ok(Receive::TimedOut);
                }
                Woken::Terminated => return Ok(Receive::Terminated),
            }
        }
    }

    /// [`receive_step`](Self::receive_step) with a relative timeout.
    pub fn receive_step_within(&mut self, step: u64, timeout: Duration) -> Result<Receive<T>, TopicError> {
        self.receive_step(step, MonotonicTime::now() + timeout)
    }

    /// Waits until every source in `sources` delivered its message of step
    /// `step`, or `deadline` passes; returns the first message per source.
    /// Duplicates and messages from other sources of that step are dropped.
    pub fn collect_step(
        &mut self,
        step: u64,
        sources: &[u32],
        deadline: MonotonicTime,
    ) -> Result<Collected<T>, TopicError> {
        let mut messages: Vec<Stamped<T>> = Vec::with_capacity(sources.len());
        loop {
            self.drain()?;
            self.discard_before(step);
            let mut i = 0;
            while i < self.pending.len() {
                let header = self.pending[i].header;
                if header.step == step {
                    let message = self.pending.remove(i).expect("index in range");
                    let wanted = sources.contains(&header.source);
                    if wanted && !messages.iter().any(|m| m.header.source == header.source) {
                        messages.push(message);
                    }
                } else {
                    i += 1;
                }
            }
            if sources.iter().all(|s| messages.iter().any(|m| m.header.source == *s)) {
                return Ok(Collected { messages, end: CollectEnd::Complete });
            }
            // Many senders notify one listener here; a wake-up lost under that load
            // (iceoryx2 events are not a queue) costs one re-check slice, not the
            // whole window.
            let slice_end = (MonotonicTime::now() + COLLECT_RECHECK).min(deadline);
            match self.wait(slice_end)? {
                Woken::Maybe => {}
                Woken::TimedOut if !deadline.has_passed() => {}
                Woken::TimedOut if self.subscriber_has_samples()? => {}
                Woken::TimedOut => {
                    return Ok(Collected { messages, end: CollectEnd::TimedOut });
                }
                Woken::Terminated => {
                    return Ok(Collected { messages, end: CollectEnd::Terminated });
                }
            }
        }
    }

    fn discard_before(&mut self, step: u64) {
        let before = self.pending.len();
        self.pending.retain(|m| m.header.step >= step);
        self.stale_discarded += (before - self.pending.len()) as u64;
    }

    fn io_err(&self, op: &'static str, e: &dyn std::fmt::Debug) -> TopicError {
        TopicError::Io { topic: self.topic.clone(), op, reason: format!("{e:?}") }
    }

    fn subscriber_has_samples(&self) -> Result<bool, TopicError> {
        self.subscriber.has_samples().map_err(|e| self.io_err("has_samples", &e))
    }

    /// Copies every available sample into the pending queue.
    fn drain(&mut self) -> Result<(), TopicError> {
        while let Some(sample) = self.subscriber.receive().map_err(|e| self.io_err("receive", &e))? {
            if self.pending.len() == PENDING_LIMIT {
                self.pending.pop_front();
                self.stale_discarded += 1;
            }
            self.pending.push_back(Stamped { header: *sample.user_header(), payload: *sample.payload() });
        }
        Ok(())
    }

    /// Waits until data may be there, the deadline passes, or termination.
    fn wait(&mut self, deadline: MonotonicTime) -> Result<Woken, TopicError> {
        match self.mode {
            WaitMode::Block => self.block(deadline),
            WaitMode::BusyPoll => self.spin(deadline, false),
            WaitMode::SpinThenBlock(spin) | WaitMode::YieldThenBlock(spin) => {
                let yielding = matches!(self.mode, WaitMode::YieldThenBlock(_));
                let spin_end = (MonotonicTime::now() + spin).min(deadline);
                match self.spin(spin_end, yielding)? {
                    Woken::TimedOut if !deadline.has_passed() => self.block(deadline),
                    other => Ok(other),
                }
            }
        }
    }

    /// Polls until data, `until`, or termination; `yielding`: `sched_yield` between polls.
    fn spin(&mut self, until: MonotonicTime, yielding: bool) -> Result<Woken, TopicError> {
        let mut polls_to_signal_check = POLLS_PER_SIGNAL_CHECK;
        loop {
            if self.subscriber_has_samples()? {
                return Ok(Woken::Maybe);
            }
            if until.has_passed() {
                return Ok(Woken::TimedOut);
            }
            polls_to_signal_check -= 1;
            if polls_to_signal_check == 0 {
                if shutdown::termination_requested() {
                    return Ok(Woken::Terminated);
                }
                polls_to_signal_check = POLLS_PER_SIGNAL_CHECK;
            }
            if yielding {
                std::thread::yield_now();
            } else {
                std::hint::spin_loop();
            }
        }
    }

    fn block(&mut self, deadline: MonotonicTime) -> Result<Woken, TopicError> {
        if shutdown::termination_requested() {
            return Ok(Woken::Terminated);
        }
        let remaining = deadline.remaining();
        if remaining.is_zero() {
            return Ok(Woken::TimedOut);
        }
        // Reset the listener before looking for data. iceoryx2 coalesces notifications:
        // a notifier that finds the listener `NOTIFIED` sends no datagram. A listener
        // that emptied its socket while another notifier was between its send and its
        // state change is left `NOTIFIED` with an empty socket, and would sleep through
        // every later notification; `try_wait` sets it back to idle. Data published
        // before the reset is found by the check below, data after it notifies anew.
        // (An error here is a signal interrupting the read: termination is checked above
        // and on the next round, so it is not fatal.)
        let _ = self.listener.try_wait(|_| {});
        if self.subscriber_has_samples()? {
            return Ok(Woken::Maybe);
        }
        // Sleep until the listener's socket has a notification, with `ppoll`. Not the
        // listener's own `timed_wait`: it sets the timeout as SO_RCVTIMEO, which the
        // kernel counts in whole jiffies and rounds up, so a wait that times out returns
        // 1 to 2 ticks late: 6.0 ms p50, 11.5 ms max at HZ = 250 (the wait_deadline
        // example, 2026-12-17), past the end of a realtime step whose plant held the
        // command at 0.9 T. `ppoll` sleeps on a high-resolution timer. Not a WaitSet
        // either: attaching to one for each sleep (the guard borrows both, so it cannot
        // be kept) cost two epoll_ctl calls and an open, read and close of
        // /proc/sys/fs/epoll/max_user_watches, 5 % of a 50 + 20 step's CPU (perf,
        // 2026-12-16). The notification is left in the socket: the next wait's
        // `try_wait` above takes it.
        match wait_readable(self.listener_fd, remaining) {
            Ok(true) => Ok(Woken::Maybe),
            Ok(false) if deadline.has_passed() => Ok(Woken::TimedOut),
            Ok(false) => Ok(Woken::Maybe),
            // SIGINT/SIGTERM (the recorded signal) or another signal cut the wait short.
            Err(_) if shutdown::termination_requested() => Ok(Woken::Terminated),
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => Ok(Woken::Maybe),
            Err(e) => Err(TopicError::Io { topic: self.topic.clone(), op: "wait", reason: e.to_string() }),
        }
    }
}

/// Sleeps until `fd` is readable (true) or `timeout` has passed (false), on a
/// high-resolution timer (`ppoll`). An error, `Interrupted` included, is the OS's; a
/// descriptor that polls as failed, hung up or not open is an error too (it would
/// otherwise wake every wait at once until the deadline).
fn wait_readable(fd: i32, timeout: Duration) -> std::io::Result<bool> {
    let mut poll_fd = libc::pollfd { fd, events: libc::POLLIN, revents: 0 };
    let timeout = libc::timespec {
        tv_sec: timeout.as_secs().min(libc::time_t::MAX as u64) as libc::time_t,
        tv_nsec: timeout.subsec_nanos() as libc::c_long,
    };
    // SAFETY: one valid pollfd and a valid timespec, both alive for the call; no
    // signal mask is changed (null).
    let ready = unsafe { libc::ppoll(&mut poll_fd, 1, &timeout, std::ptr::null()) };
    match ready {
        -1 => Err(std::io::Error::last_os_error()),
        0 => Ok(false),
        _ if poll_fd.revents & libc::POLLIN != 0 => Ok(true),
        _ => Err(std::io::Error::other(format!(
            "the listener's socket polls as {} (events {:#x})",
            if poll_fd.revents & libc::POLLNVAL != 0 { "not open" } else { "failed or hung up" },
            poll_fd.revents
        ))),
    }
}

impl<T: Message> Connect for TopicSubscriber<T> {
    /// Connects the subscriber to every publisher (maps their data segments).
    fn connect(&self) -> Result<(), TopicError> {
        self.subscriber.update_connections().map_err(|e| TopicError::Io {
            topic: self.topic.clone(),
            op: "connect",
            reason: format!("{e:?}"),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A pipe (read end, write end), closed on drop.
    struct Pipe(i32, i32);

    impl Pipe {
        fn new() -> Self {
            let mut fds = [0_i32; 2];
            // SAFETY: a valid array of two descriptors for the kernel to fill.
            assert_eq!(unsafe { libc::pipe(fds.as_mut_ptr()) }, 0, "pipe");
            Pipe(fds[0], fds[1])
        }

        fn close_write_end(&mut self) {
            // SAFETY: the write end is this pipe's own; -1 keeps Drop from closing it again.
            unsafe { libc::close(self.1) };
            self.1 = -1;
        }
    }

    impl Drop for Pipe {
        fn drop(&mut self) {
            // SAFETY: both descriptors are this pipe's own and closed only here (a
            // closed write end is -1, which close refuses).
            unsafe {
                libc::close(self.0);
                libc::close(self.1);
            }
        }
    }

    #[test]
    fn a_silent_descriptor_times_out_no_earlier_than_asked() {
        let pipe = Pipe::new();
        let start = MonotonicTime::now();
        assert!(!wait_readable(pipe.0, Duration::from_millis(5)).unwrap());
        assert!(MonotonicTime::now().saturating_since(start) >= Duration::from_millis(5));
    }

    #[test]
    fn a_readable_descriptor_wakes_the_wait_and_stays_readable() {
        let pipe = Pipe::new();
        // SAFETY: one byte from a live buffer into the pipe's write end.
        assert_eq!(unsafe { libc::write(pipe.1, [1_u8].as_ptr().cast(), 1) }, 1);
        assert!(wait_readable(pipe.0, Duration::from_secs(5)).unwrap());
        // The byte is not taken: the next wait sees it too (the next `try_wait` takes it).
        assert!(wait_readable(pipe.0, Duration::ZERO).unwrap());
    }

    #[test]
    fn a_hung_up_or_closed_descriptor_is_an_error_not_a_wake_up() {
        let mut pipe = Pipe::new();
        pipe.close_write_end();
        let hung_up = wait_readable(pipe.0, Duration::from_secs(5)).unwrap_err();
        assert!(hung_up.to_string().contains("hung up"), "{hung_up}");
        let closed = wait_readable(i32::MAX, Duration::from_secs(5)).unwrap_err();
        assert!(closed.to_string().contains("not open"), "{closed}");
    }
}
