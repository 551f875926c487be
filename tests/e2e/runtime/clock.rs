//! The realtime clock against the wall: misses only when a step overruns.

use crate::support::exclusive;
use std::time::Duration;

use herding_runtime::clock::{Clock, ManualClock, MonotonicTime, RealtimeClock};

/// Runs 30 steps at 15 Hz, stalling `stall` in step 10; returns the clock.
fn run_30_steps(stall: Duration) -> (RealtimeClock, Vec<(u64, MonotonicTime)>) {
    let mut clock = RealtimeClock::new(15.0, Some(30));
    let mut starts = vec![];
    while let Some(k) = clock.next_step() {
        starts.push((k, MonotonicTime::now()));
        if k == 10 {
            std::thread::sleep(stall);
        }
    }
    (clock, starts)
}

#[test]
fn fifteen_hertz_for_thirty_steps_has_no_misses_and_keeps_the_grid() {
    let _guard = exclusive();
    let (clock, starts) = run_30_steps(Duration::ZERO);
    assert_eq!(clock.misses(), 0, "missed {:?}", clock.missed_steps());
    assert_eq!(starts.len(), 30);
    for (k, t) in &starts {
        let late = t.saturating_since(clock.step_start(*k));
        assert!(late < Duration::from_millis(30), "step {k} started {late:?} late");
        assert!(*t >= clock.step_start(*k), "step {k} started early");
    }
    let span = starts[29].1.saturating_since(starts[0].1);
    assert!(span >= Duration::from_micros(29 * 66_666), "{span:?}");
}

#[test]
fn a_100_ms_stall_costs_exactly_one_miss() {
    let _guard = exclusive();
    // 100 ms = 1.5 T: step 10 overruns its deadline 11T; step 11 starts late
    // but ends before 12T, so the grid is regained.
    let (clock, starts) = run_30_steps(Duration::from_millis(100));
    assert_eq!(clock.misses(), 1);
    assert_eq!(clock.missed_steps(), &[10]);
    assert_eq!(starts.len(), 30, "no step is skipped");
}

#[test]
fn a_150_ms_stall_costs_two_misses() {
    let _guard = exclusive();
    // 150 ms = 2.25 T: step 10 ends after 12T, so step 11 misses 12T too.
    let (clock, _) = run_30_steps(Duration::from_millis(150));
    assert_eq!(clock.missed_steps(), &[10, 11]);
}

#[test]
fn shared_epoch_puts_two_clocks_on_one_grid() {
    let _guard = exclusive();
    let epoch = MonotonicTime::now() + Duration::from_millis(20);
    let a = RealtimeClock::with_epoch(epoch, 15.0, None);
    let b = RealtimeClock::with_epoch(epoch, 15.0, None).starting_at(5);
    assert_eq!(a.step_start(5), b.step_start(5));
    assert_eq!(a.step_start(3).saturating_since(epoch), Duration::from_nanos(200_000_000));
}

#[test]
fn manual_clock_gives_only_released_steps() {
    let _guard = exclusive();
    let mut clock = ManualClock::new(Duration::from_millis(5));
    assert_eq!(clock.next_step(), None);
    clock.release(2);
    assert_eq!(clock.next_step(), Some(0));
    assert_eq!(clock.next_step(), Some(1));
    assert_eq!(clock.next_step(), None);
    clock.count_miss();
    assert_eq!(clock.misses(), 1);
}
