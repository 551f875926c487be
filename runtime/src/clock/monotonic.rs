//! CLOCK_MONOTONIC time points in nanoseconds, shared by all processes of a host.
//!
//! `std::time::Instant` hides its value, but processes that agree on a step
//! schedule (and message headers that carry publish times) need the raw
//! CLOCK_MONOTONIC reading, so the runtime uses this small `u64` wrapper.

use std::ops::Add;
use std::time::Duration;

/// A CLOCK_MONOTONIC reading in nanoseconds (same origin in every process).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub struct MonotonicTime(u64);

impl MonotonicTime {
    /// The current CLOCK_MONOTONIC time.
    pub fn now() -> Self {
        let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
        // SAFETY: `ts` is a valid, writable timespec; CLOCK_MONOTONIC always exists on Linux.
        unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
        Self(ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64)
    }

    /// The time point `ns` nanoseconds after the CLOCK_MONOTONIC origin.
    pub const fn from_nanos(ns: u64) -> Self {
        Self(ns)
    }

    /// Nanoseconds since the CLOCK_MONOTONIC origin.
    pub const fn as_nanos(self) -> u64 {
        self.0
    }

    /// `self - earlier`, or zero when `earlier` is later.
    pub fn saturating_since(self, earlier: MonotonicTime) -> Duration {
        Duration::from_nanos(self.0.saturating_sub(earlier.0))
    }

    /// Time left from now until `self` (zero when past).
    pub fn remaining(self) -> Duration {
        self.saturating_since(Self::now())
    }

    /// Whether `self` lies in the past.
    pub fn has_passed(self) -> bool {
        Self::now() >= self
    }
}

impl Add<Duration> for MonotonicTime {
    type Output = MonotonicTime;
    fn add(self, d: Duration) -> MonotonicTime {
        MonotonicTime(self.0.saturating_add(u64::try_from(d.as_nanos()).unwrap_or(u64::MAX)))
    }
}

/// How a sleep until an absolute time point ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SleepEnd {
    /// The time point was reached.
    Reached,
    /// SIGINT or SIGTERM arrived first.
    Terminated,
}

/// Sleeps until the absolute CLOCK_MONOTONIC time `deadline`
/// (`clock_nanosleep` with `TIMER_ABSTIME`), returning early on SIGINT/SIGTERM.
pub fn sleep_until(deadline: MonotonicTime) -> SleepEnd {
    let ts = libc::timespec {
        tv_sec: (deadline.0 / 1_000_000_000) as libc::time_t,
        tv_nsec: (deadline.0 % 1_000_000_000) as libc::c_long,
    };
    loop {
        if crate::shutdown::termination_requested() {
            return SleepEnd::Terminated;
        }
        // SAFETY: `ts` is a valid timespec; the remainder pointer may be null with TIMER_ABSTIME.
        let rc =
            unsafe { libc::clock_nanosleep(libc::CLOCK_MONOTONIC, libc::TIMER_ABSTIME, &ts, std::ptr::null_mut()) };
        if rc != libc::EINTR {
            // 0: reached. Any other error (EINVAL) cannot improve by retrying.
            return SleepEnd::Reached;
        }
        // EINTR: a signal arrived; loop to check whether it asks us to stop.
    }
}
