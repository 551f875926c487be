//! How late a subscriber's wait returns when nothing comes before its deadline: the
//! plant holding the last command at 0.9 T, a defender closing its negotiation window
//! at 0.5 T. Each wait sleeps on the topic's listener (the default event-driven mode)
//! for 2 to 22 ms, nothing is published, and the time from the deadline to the return
//! of `receive_step` is recorded (CLOCK_MONOTONIC, µs, HdrHistogram 3 significant
//! digits). A realtime step has 0.1 T = 6.7 ms between the plant's hold and its end.
//!
//! `cargo run --release -p herding-runtime --example wait_deadline [-- WAITS]`
//!
//! Default: 1,000 waits (about 12 s).

use std::process::ExitCode;
use std::time::Duration;

use hdrhistogram::Histogram;
use herding_runtime::ZeroCopySend;
use herding_runtime::clock::MonotonicTime;
use herding_runtime::node::{RunPrefix, RuntimeNode};
use herding_runtime::topic::{Receive, Topic, TopicQos};

const DEFAULT_WAITS: u64 = 1_000;

/// A one-word message (none is ever sent).
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("herd::bench::Silence")]
struct Silence {
    seq: u64,
}

fn run(waits: u64) -> Result<Histogram<u64>, String> {
    let prefix = RunPrefix::unique("waitdeadline");
    let node = RuntimeNode::create(&prefix, "waiter").map_err(|e| e.to_string())?;
    let topic = Topic::<Silence>::open_or_create(&node, "silence", &TopicQos::for_counts(1, 1, 4))
        .map_err(|e| e.to_string())?;
    // A publisher that never publishes, so that the subscriber has someone to wait for.
    let _quiet = topic.publisher(0).map_err(|e| e.to_string())?;
    let mut input = topic.subscriber().map_err(|e| e.to_string())?;
    let mut lateness = Histogram::<u64>::new_with_bounds(1, 60_000_000, 3).map_err(|e| e.to_string())?;
    for k in 0..waits {
        // Spread the waits over the kernel's tick (4 ms at HZ = 250) and beyond.
        let wait_us = 2_000 + (k * 1_237) % 20_000;
        let deadline = MonotonicTime::now() + Duration::from_micros(wait_us);
        match input.receive_step(k, deadline).map_err(|e| e.to_string())? {
            Receive::TimedOut => {}
            Receive::Terminated => return Err("interrupted".into()),
            Receive::Message(m) => return Err(format!("wait {k}: a message of step {} came", m.header.step)),
        }
        lateness.saturating_record((MonotonicTime::now().saturating_since(deadline).as_micros() as u64).max(1));
    }
    Ok(lateness)
}

fn waits_from_args() -> Result<u64, String> {
    match std::env::args().nth(1) {
        None => Ok(DEFAULT_WAITS),
        Some(text) => match text.parse() {
            Ok(waits) if waits > 0 => Ok(waits),
            _ => Err(format!("WAITS must be a whole number of at least 1, not {text:?}")),
        },
    }
}

fn main() -> ExitCode {
    let waits = match waits_from_args() {
        Ok(waits) => waits,
        Err(e) => {
            eprintln!("wait_deadline: {e}");
            return ExitCode::from(2);
        }
    };
    match run(waits) {
        Ok(h) => {
            println!(
                "{waits} timed-out waits of 2-22 ms, return after the deadline, us: p50 {}  p90 {}  p99 {}  max {}",
                h.value_at_quantile(0.5),
                h.value_at_quantile(0.9),
                h.value_at_quantile(0.99),
                h.max()
            );
            let over: u64 =
                h.iter_recorded().filter(|v| v.value_iterated_to() > 1_000).map(|v| v.count_at_value()).sum();
            println!("waits that returned more than 1 ms late: {over}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("wait_deadline: {e}");
            ExitCode::from(2)
        }
    }
}
