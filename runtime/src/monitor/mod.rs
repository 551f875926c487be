//! The latency monitor: one HdrHistogram per stage (and end to end), in
//! microseconds with 3 significant digits, judged against the per-step budget.
//!
//! Outputs for the run folder (drawing is left to the tools crate):
//! - [`LatencySummary`] (JSON): count, p50, p99, p99.9, max, mean, samples
//!   over budget and deadline misses per stage, and a [`Verdict`];
//! - an HdrHistogram interval log (`write_interval_log`), one tagged
//!   histogram per stage and interval, readable by HdrHistogram's tools;
//! - the percentile curve as CSV `stage,percentile,value_us`
//!   (`write_percentile_csv`), the data of the usual percentile plot.

mod export;
mod summary;

use std::collections::BTreeMap;
use std::time::Duration;

use hdrhistogram::Histogram;

use crate::clock::MonotonicTime;
use crate::topic::MessageHeader;

pub use export::PercentilePoint;
pub use summary::{LatencySummary, StageSummary, Verdict};

/// The stage name for end-to-end latency.
pub const END_TO_END: &str = "end_to_end";
/// The default per-step budget, one step at 15 Hz: 66.7 ms.
pub const DEFAULT_BUDGET: Duration = Duration::from_micros(66_700);
/// Largest recordable latency (1 h, µs); larger values are clamped.
const MAX_TRACKABLE_US: u64 = 3_600_000_000;
const SIGNIFICANT_DIGITS: u8 = 3;

#[derive(Debug, Clone)]
struct StageRecord {
    total: Histogram<u64>,
    interval: Histogram<u64>,
    misses: u64,
}

impl StageRecord {
    fn new() -> Self {
        let h = Histogram::new_with_bounds(1, MAX_TRACKABLE_US, SIGNIFICANT_DIGITS).expect("valid bounds");
        Self { total: h.clone(), interval: h, misses: 0 }
    }
}

/// One closed interval of the interval log.
#[derive(Debug, Clone)]
struct Interval {
    stage: String,
    start: MonotonicTime,
    end: MonotonicTime,
    histogram: Histogram<u64>,
}

/// Records latencies per stage and summarises them.
#[derive(Debug, Clone)]
pub struct LatencyMonitor {
    budget: Duration,
    stages: BTreeMap<String, StageRecord>,
    run_start: MonotonicTime,
    run_start_wall: std::time::SystemTime,
    interval_start: MonotonicTime,
    intervals: Vec<Interval>,
}

impl Default for LatencyMonitor {
    fn default() -> Self {
        Self::new(DEFAULT_BUDGET)
    }
}

impl LatencyMonitor {
    /// A monitor judging against `budget` per step.
    pub fn new(budget: Duration) -> Self {
        let now = MonotonicTime::now();
        Self {
            budget,
            stages: BTreeMap::new(),
            run_start: now,
            run_start_wall: std::time::SystemTime::now(),
            interval_start: now,
            intervals: Vec::new(),
        }
    }

    /// The per-step budget.
    pub fn budget(&self) -> Duration {
        self.budget
    }

    fn stage_mut(&mut self, stage: &str) -> &mut StageRecord {
        self.stages.entry(stage.to_owned()).or_insert_with(StageRecord::new)
    }

    /// Records one latency of `stage` (rounded to whole µs).
    pub fn record(&mut self, stage: &str, latency: Duration) {
        let us = u64::try_from((latency.as_nanos() + 500) / 1000).unwrap_or(u64::MAX).min(MAX_TRACKABLE_US);
        let record = self.stage_mut(stage);
        record.total.saturating_record(us);
        record.interval.saturating_record(us);
    }

    /// Records `to - from` for `stage`.
    pub fn record_between(&mut self, stage: &str, from: MonotonicTime, to: MonotonicTime) {
        self.record(stage, to.saturating_since(from));
    }

    /// Records the time from a message's publication to `received`.
    pub fn record_message(&mut self, stage: &str, header: &MessageHeader, received: MonotonicTime) {
        self.record_between(stage, MonotonicTime::from_nanos(header.publish_time_ns), received);
    }

    /// Counts one deadline miss of `stage`.
    pub fn record_miss(&mut self, stage: &str) {
        self.stage_mut(stage).misses += 1;
    }

    /// Closes the current interval of the interval log at `now` (e.g. once
    /// a second); stages without samples in it are left out.
    pub fn end_interval(&mut self, now: MonotonicTime) {
        let start = self.interval_start;
        for (name, record) in &mut self.stages {
            if !record.interval.is_empty() {
                self.intervals.push(Interval {
                    stage: name.clone(),
                    start,
                    end: now,
                    histogram: record.interval.clone(),
                });
                record.interval.reset();
            }
        }
        self.interval_start = now;
    }

    /// The summary of `stage`, if it was recorded or missed.
    pub fn stage_summary(&self, stage: &str) -> Option<StageSummary> {
        let record = self.stages.get(stage)?;
        let h = &record.total;
        let budget_us = self.budget_us();
        let (p50, p99, p999, max, mean) = if h.is_empty() {
            (0, 0, 0, 0, 0.0)
        } else {
            (h.value_at_quantile(0.5), h.value_at_quantile(0.99), h.value_at_quantile(0.999), h.max(), h.mean())
        };
        Some(StageSummary {
            stage: stage.to_owned(),
            count: h.len(),
            p50_us: p50,
            p99_us: p99,
            p999_us: p999,
            max_us: max,
            mean_us: mean,
            over_budget: h.count_between(budget_us.saturating_add(1), MAX_TRACKABLE_US),
            misses: record.misses,
        })
    }

    fn budget_us(&self) -> u64 {
        u64::try_from(self.budget.as_micros()).unwrap_or(u64::MAX)
    }

    /// Every stage's numbers and the verdict (on end to end if recorded,
    /// else on the stage with the largest p99.9).
    pub fn summary(&self) -> LatencySummary {
        let stages: Vec<StageSummary> = self.stages.keys().filter_map(|s| self.stage_summary(s)).collect();
        let total_misses = stages.iter().map(|s| s.misses).sum();
        let judged = stages
            .iter()
            .find(|s| s.stage == END_TO_END)
            .or_else(|| stages.iter().filter(|s| s.count > 0).max_by_key(|s| s.p999_us));
        let budget_us = self.budget_us();
        let verdict = judged.map_or(Verdict::NoData, |s| summary::judge(s, budget_us, total_misses));
        LatencySummary { budget_us, judged_stage: judged.map(|s| s.stage.clone()), verdict, total_misses, stages }
    }

    /// The stage names recorded so far.
    pub fn stages(&self) -> impl Iterator<Item = &str> {
        self.stages.keys().map(String::as_str)
    }
}

#[cfg(test)]
mod tests;
