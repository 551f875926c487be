//! A clock driven by hand, for tests.

use std::time::Duration;

use super::{Clock, MonotonicTime};

/// Gives out only the steps a test has released; `misses` are counted by
/// the test through [`ManualClock::count_miss`].
#[derive(Debug, Clone)]
pub struct ManualClock {
    next: u64,
    released: u64,
    input_window: Duration,
    deadline: MonotonicTime,
    misses: u64,
}

impl ManualClock {
    /// No step released yet; inputs are due `input_window` after a step starts.
    pub fn new(input_window: Duration) -> Self {
        Self { next: 0, released: 0, input_window, deadline: MonotonicTime::now(), misses: 0 }
    }

    /// Allows `count` more steps to be handed out.
    pub fn release(&mut self, count: u64) {
        self.released += count;
    }

    /// Counts one miss.
    pub fn count_miss(&mut self) {
        self.misses += 1;
    }
}

impl Clock for ManualClock {
    fn next_step(&mut self) -> Option<u64> {
        if self.next >= self.released {
            return None;
        }
        let k = self.next;
        self.next += 1;
        self.deadline = MonotonicTime::now() + self.input_window;
        Some(k)
    }

    fn input_deadline(&self) -> MonotonicTime {
        self.deadline
    }

    fn misses(&self) -> u64 {
        self.misses
    }
}
