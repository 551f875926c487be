//! Realtime: steps on absolute CLOCK_MONOTONIC deadlines at a fixed rate.
//!
//! Step k starts at `s_k = epoch + k T` and is due by `s_(k+1)`. The clock
//! sleeps until `s_k` (`clock_nanosleep`, `TIMER_ABSTIME`, so errors do not
//! accumulate). If step k-1 overran, step k starts at once (late) and the
//! schedule stays on the absolute grid, so later steps catch up; every
//! overrun step counts one miss. With T = 66.7 ms and a 100 ms stall in
//! step 10:
//!
//! ```text
//! time (T):    10        11        12        13
//! deadlines:   |---------|---------|---------|
//! step 10:     [=====stall 100 ms=====]           -> misses its deadline 11T: miss 1
//! step 11:                            [.]         (starts late, ends before 12T)
//! step 12:                                 [.]    on the grid again
//! ```
//!
//! Steps are never skipped, so the step index remains the time index
//! (sim time = k T). A stall of d > 0 costs floor(d / T) misses when the
//! other steps take no time (d not a multiple of T).

use std::time::Duration;

use super::{Clock, MonotonicTime, SleepEnd, sleep_until};

/// The default step rate, 15 Hz (T = 66.7 ms).
pub const DEFAULT_RATE_HZ: f64 = 15.0;

/// A fixed-rate clock on absolute deadlines.
#[derive(Debug, Clone)]
pub struct RealtimeClock {
    epoch: MonotonicTime,
    period_ns: f64,
    next: u64,
    end: Option<u64>,
    misses: u64,
    missed_steps: Vec<u64>,
    /// `next` value for which the previous step's overrun was already checked.
    overrun_checked_for: Option<u64>,
}

impl RealtimeClock {
    /// Steps `0..steps` at `rate_hz` (> 0), step 0 starting now.
    pub fn new(rate_hz: f64, steps: Option<u64>) -> Self {
        Self::with_epoch(MonotonicTime::now(), rate_hz, steps)
    }

    /// Steps on a grid starting at `epoch`, so that several processes that
    /// were given the same epoch tick together.
    pub fn with_epoch(epoch: MonotonicTime, rate_hz: f64, steps: Option<u64>) -> Self {
        let rate = if rate_hz.is_finite() && rate_hz > 0.0 { rate_hz } else { DEFAULT_RATE_HZ };
        Self {
            epoch,
            period_ns: 1e9 / rate,
            next: 0,
            end: steps,
            misses: 0,
            missed_steps: Vec::new(),
            overrun_checked_for: None,
        }
    }

    /// Starts at step `first` of the same grid (a restarted stage rejoining).
    pub fn starting_at(mut self, first: u64) -> Self {
        self.next = first;
        self
    }

    /// The step period T.
    pub fn period(&self) -> Duration {
        Duration::from_nanos(self.period_ns.round() as u64)
    }

    /// The start time of step `k`, `epoch + k T`.
    pub fn step_start(&self, k: u64) -> MonotonicTime {
        MonotonicTime::from_nanos(self.epoch.as_nanos() + (k as f64 * self.period_ns).round() as u64)
    }

    /// A time inside the current step: `s_k + fraction T` (e.g. 0.5 for a
    /// negotiation window that closes half-way through the step).
    pub fn within_current_step(&self, fraction: f64) -> MonotonicTime {
        let k = self.next.saturating_sub(1);
        let offset = (fraction.clamp(0.0, 1.0) * self.period_ns).round() as u64;
        MonotonicTime::from_nanos(self.step_start(k).as_nanos() + offset)
    }

    /// The steps that overran their deadline, in order.
    pub fn missed_steps(&self) -> &[u64] {
        &self.missed_steps
    }

    fn check_overrun_of_previous(&mut self, now: MonotonicTime) {
        if self.next > 0 && now > self.step_start(self.next) {
            self.misses += 1;
            self.missed_steps.push(self.next - 1);
        }
    }
}

impl Clock for RealtimeClock {
    fn next_step(&mut self) -> Option<u64> {
        let now = MonotonicTime::now();
        if self.overrun_checked_for != Some(self.next) {
            self.check_overrun_of_previous(now);
            self.overrun_checked_for = Some(self.next);
        }
        if self.end.is_some_and(|end| self.next >= end) {
            return None;
        }
        let start = self.step_start(self.next);
        if now < start && sleep_until(start) == SleepEnd::Terminated {
            return None;
        }
        if crate::shutdown::termination_requested() {
            return None;
        }
        let k = self.next;
        self.next += 1;
        Some(k)
    }

    fn input_deadline(&self) -> MonotonicTime {
        self.step_start(self.next)
    }

    fn misses(&self) -> u64 {
        self.misses
    }
}
