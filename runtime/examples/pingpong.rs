//! Round-trip latency between two processes over runtime topics: the floor
//! under every stage-to-stage hop of a constellation (BENCHMARKS.md).
//!
//! `cargo run --release -p herding-runtime --example pingpong [-- ROUND_TRIPS]`
//!
//! The ping process starts itself again as the pong process, then for each
//! mode (busy-poll on both sides, then event-driven WaitSet blocking on both
//! sides) sends a 2 KiB message stamped with step k, waits for the echo of
//! step k, and records the round trip (CLOCK_MONOTONIC, ns, HdrHistogram 3
//! significant digits) after 1,000 warm-up round trips.

use std::process::{Command, ExitCode};
use std::time::Duration;

use hdrhistogram::Histogram;
use herding_runtime::ZeroCopySend;
use herding_runtime::clock::MonotonicTime;
use herding_runtime::node::{RunPrefix, RuntimeNode};
use herding_runtime::topic::{Receive, Topic, TopicQos, WaitMode};

const WARM_UP: u64 = 1_000;
const DEFAULT_ROUND_TRIPS: u64 = 20_000;

/// A 2,256-byte message, like a WorldState of 70 robots.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("herd::bench::Payload")]
struct Payload {
    seq: u64,
    data: [f64; 280],
}

fn mode_by_name(name: &str) -> WaitMode {
    if name == "busy" { WaitMode::BusyPoll } else { WaitMode::Block }
}

fn qos() -> TopicQos {
    TopicQos::for_counts(1, 1, 4)
}

fn pong(run_id: &str, mode: &str) -> Result<(), String> {
    let prefix = RunPrefix::new(run_id).map_err(|e| e.to_string())?;
    let node = RuntimeNode::create(&prefix, "pong").map_err(|e| e.to_string())?;
    let ping = Topic::<Payload>::open_or_create(&node, "ping", &qos()).map_err(|e| e.to_string())?;
    let pong = Topic::<Payload>::open_or_create(&node, "pong", &qos()).map_err(|e| e.to_string())?;
    let mut input = ping.subscriber().map_err(|e| e.to_string())?;
    input.set_wait_mode(mode_by_name(mode));
    let output = pong.publisher(1).map_err(|e| e.to_string())?;
    loop {
        match input.receive_next(MonotonicTime::now() + Duration::from_secs(10)).map_err(|e| e.to_string())? {
            Receive::Message(m) if m.payload.seq == u64::MAX => return Ok(()),
            Receive::Message(m) => output.publish(m.header.step, &m.payload).map_err(|e| e.to_string())?,
            Receive::TimedOut | Receive::Terminated => return Ok(()),
        };
    }
}

fn ping(mode: &str, round_trips: u64) -> Result<Histogram<u64>, String> {
    let prefix = RunPrefix::unique("pingpong");
    let node = RuntimeNode::create(&prefix, "ping").map_err(|e| e.to_string())?;
    let ping = Topic::<Payload>::open_or_create(&node, "ping", &qos()).map_err(|e| e.to_string())?;
    let pong = Topic::<Payload>::open_or_create(&node, "pong", &qos()).map_err(|e| e.to_string())?;
    let output = ping.publisher(0).map_err(|e| e.to_string())?;
    let mut input = pong.subscriber().map_err(|e| e.to_string())?;
    input.set_wait_mode(mode_by_name(mode));
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let mut child = Command::new(exe).args(["pong", prefix.run_id(), mode]).spawn().map_err(|e| e.to_string())?;
    while ping.subscriber_count() == 0 {
        std::thread::sleep(Duration::from_millis(5));
    }
    let mut histogram = Histogram::<u64>::new_with_bounds(1, 10_000_000_000, 3).map_err(|e| e.to_string())?;
    let mut payload = Payload { seq: 0, data: [0.5; 280] };
    for k in 0..WARM_UP + round_trips {
        payload.seq = k;
        let start = MonotonicTime::now();
        output.publish(k, &payload).map_err(|e| e.to_string())?;
        match input.receive_step(k, start + Duration::from_secs(5)).map_err(|e| e.to_string())? {
            Receive::Message(_) => {}
            other => return Err(format!("round trip {k}: {other:?}")),
        }
        if k >= WARM_UP {
            histogram.saturating_record(MonotonicTime::now().saturating_since(start).as_nanos() as u64);
        }
    }
    payload.seq = u64::MAX;
    output.publish(u64::MAX, &payload).map_err(|e| e.to_string())?;
    child.wait().map_err(|e| e.to_string())?;
    Ok(histogram)
}

fn us(ns: u64) -> f64 {
    ns as f64 / 1000.0
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("pong") {
        return match pong(&args[1], &args[2]) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("pong: {e}");
                ExitCode::from(2)
            }
        };
    }
    let round_trips = args.first().and_then(|a| a.parse().ok()).unwrap_or(DEFAULT_ROUND_TRIPS);
    println!("pingpong: {round_trips} round trips of a 2,256 B message per mode (after {WARM_UP} warm-up), µs");
    println!("{:<8} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9}", "mode", "p50", "p90", "p99", "p99.9", "max", "mean");
    for mode in ["busy", "event"] {
        match ping(mode, round_trips) {
            Ok(h) => println!(
                "{:<8} {:>9.2} {:>9.2} {:>9.2} {:>9.2} {:>9.2} {:>9.2}",
                mode,
                us(h.value_at_quantile(0.5)),
                us(h.value_at_quantile(0.9)),
                us(h.value_at_quantile(0.99)),
                us(h.value_at_quantile(0.999)),
                us(h.max()),
                h.mean() / 1000.0
            ),
            Err(e) => {
                eprintln!("pingpong ({mode}): {e}");
                return ExitCode::from(2);
            }
        }
    }
    ExitCode::SUCCESS
}
