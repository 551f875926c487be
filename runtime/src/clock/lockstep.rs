//! Lockstep: steps follow one another as fast as the inputs arrive.

use std::time::Duration;

use super::{Clock, MonotonicTime};
use crate::shutdown;

/// Hands out steps without waiting; the stage's blocking receive of its
/// step-k inputs is what paces the run. The input deadline is only a stall
/// guard (default 5 s): a peer that is dead or hung must not freeze the
/// stage forever.
#[derive(Debug, Clone)]
pub struct LockstepClock {
    next: u64,
    end: Option<u64>,
    stall_timeout: Duration,
    deadline: MonotonicTime,
}

impl LockstepClock {
    /// Default stall guard for inputs.
    pub const DEFAULT_STALL_TIMEOUT: Duration = Duration::from_secs(5);

    /// Steps `0..steps` (`None`: unbounded).
    pub fn new(steps: Option<u64>) -> Self {
        Self { next: 0, end: steps, stall_timeout: Self::DEFAULT_STALL_TIMEOUT, deadline: MonotonicTime::now() }
    }

    /// Starts at `first` instead of 0 (e.g. a restarted stage rejoining).
    pub fn starting_at(mut self, first: u64) -> Self {
        self.next = first;
        self
    }

    /// Sets how long a stage waits for an input before giving up on it.
    pub fn with_stall_timeout(mut self, timeout: Duration) -> Self {
        self.stall_timeout = timeout;
        self
    }
}

impl Clock for LockstepClock {
    fn next_step(&mut self) -> Option<u64> {
        if self.end.is_some_and(|end| self.next >= end) || shutdown::termination_requested() {
            return None;
        }
        let k = self.next;
        self.next += 1;
        self.deadline = MonotonicTime::now() + self.stall_timeout;
        Some(k)
    }

    fn input_deadline(&self) -> MonotonicTime {
        self.deadline
    }

    fn misses(&self) -> u64 {
        0
    }
}
