//! How late the realtime clock's ticks start on this machine: a process that does
//! nothing but wait for each tick of a [`RealtimeClock`] (`clock_nanosleep` to an
//! absolute deadline) and records how late it woke. This is the floor under a realtime
//! step, as the ping-pong is the floor under a hop (BENCHMARKS.md); it is what
//! `cyclictest` measures.
//!
//! `cargo run --release -p herding-runtime --example tick_latency [-- TICKS [RATE_HZ [PRIORITY]]]`
//!
//! Defaults: 10,000 ticks at 15 Hz, `SCHED_FIFO` 10 with memory locked (as
//! `herd run --realtime-priority 10`; priority 0 keeps normal scheduling). Prints the
//! lateness percentiles and the latest ticks with their wall-clock time, to line them
//! up with a run's slow steps.

use std::process::ExitCode;
use std::time::{SystemTime, UNIX_EPOCH};

use hdrhistogram::Histogram;
use herding_runtime::clock::{Clock, MonotonicTime, RealtimeClock};
use herding_runtime::scheduling;

fn parse<T: std::str::FromStr>(args: &[String], at: usize, what: &str, default: T) -> Result<T, String> {
    match args.get(at) {
        None => Ok(default),
        Some(text) => text.parse().map_err(|_| format!("{what} must be a number, not {text:?}")),
    }
}

fn run(args: &[String]) -> Result<(), String> {
    let ticks: u64 = parse(args, 0, "TICKS", 10_000)?;
    let rate: f64 = parse(args, 1, "RATE_HZ", 15.0)?;
    let priority: u8 = parse(args, 2, "PRIORITY", 10)?;
    if ticks == 0 || !(rate > 0.0 && rate <= 10_000.0) {
        return Err("TICKS must be at least 1 and RATE_HZ in (0, 10000]".into());
    }
    if priority > 0 {
        scheduling::set_fifo_priority(priority).map_err(|e| e.to_string())?;
        scheduling::lock_memory().map_err(|e| e.to_string())?;
    }
    println!("{ticks} ticks at {rate} Hz, {}", scheduling::current());
    let mut lateness = Histogram::<u64>::new_with_bounds(1, 60_000_000, 3).map_err(|e| e.to_string())?;
    let mut latest: Vec<(u64, u64, f64)> = Vec::new();
    let mut clock = RealtimeClock::new(rate, Some(ticks));
    while let Some(k) = clock.next_step() {
        let late_us = MonotonicTime::now().saturating_since(clock.step_start(k)).as_micros() as u64;
        lateness.saturating_record(late_us.max(1));
        let wall = SystemTime::now().duration_since(UNIX_EPOCH).map_or(0.0, |d| d.as_secs_f64());
        latest.push((late_us, k, wall));
        latest.sort_by_key(|a| std::cmp::Reverse(a.0));
        latest.truncate(10);
    }
    let period_us = 1e6 / rate;
    println!(
        "lateness us: p50 {}  p99 {}  p99.9 {}  max {}",
        lateness.value_at_quantile(0.5),
        lateness.value_at_quantile(0.99),
        lateness.value_at_quantile(0.999),
        lateness.max()
    );
    for limit_us in [1_000, 10_000, (0.1 * period_us) as u64] {
        let over: u64 =
            lateness.iter_recorded().filter(|v| v.value_iterated_to() > limit_us).map(|v| v.count_at_value()).sum();
        println!("ticks later than {limit_us} us: {over}");
    }
    println!("latest ticks (lateness us, tick, wall-clock s):");
    for (late_us, k, wall) in latest {
        println!("  {late_us:>8}  {k:>6}  {wall:.3}");
    }
    Ok(())
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("tick_latency: {e}");
            ExitCode::from(2)
        }
    }
}
