//! Step clocks: when step k may start, and until when its inputs may arrive.
mod monotonic;
pub use monotonic::{MonotonicTime, SleepEnd, sleep_until};
