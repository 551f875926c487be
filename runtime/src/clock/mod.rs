//! Step clocks: when step k may start, and until when its inputs may arrive.
//!
//! - [`LockstepClock`]: step k starts as soon as it is asked for; a stage
//!   then waits (event-driven) for its inputs of step k, so the whole
//!   constellation advances when the inputs arrive. Deterministic.
//! - [`RealtimeClock`]: step k starts at the absolute CLOCK_MONOTONIC time
//!   `epoch + k T` (default T = 1/15 s) and its inputs are due by
//!   `epoch + (k+1) T`; a step that overruns its deadline counts a miss.
//! - [`ManualClock`]: steps are released by the test.
//!
//! Late inputs are handled by [`HoldLast`] (hold the last good value, count a miss).

mod held;
mod lockstep;
mod manual;
mod monotonic;
mod realtime;

pub use held::HoldLast;
pub use lockstep::LockstepClock;
pub use manual::ManualClock;
pub use monotonic::{MonotonicTime, SleepEnd, sleep_until};
pub use realtime::{DEFAULT_RATE_HZ, RealtimeClock};

/// A source of steps for one stage's main loop:
/// `while let Some(k) = clock.next_step() { ... }`.
pub trait Clock {
    /// Waits until step k may start and returns k (0, 1, 2, ...), or `None`
    /// when the clock has no more steps or SIGINT/SIGTERM arrived.
    fn next_step(&mut self) -> Option<u64>;

    /// The time by which the inputs of the current step are due.
    fn input_deadline(&self) -> MonotonicTime;

    /// Steps that overran their deadline so far.
    fn misses(&self) -> u64;
}
