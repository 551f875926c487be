//! Data exports of the monitor: the HdrHistogram interval log and the
//! percentile curve as CSV (the tools crate draws the figure from it).

use std::io::Write;
use std::time::Duration;

use hdrhistogram::serialization::V2Serializer;
use hdrhistogram::serialization::interval_log::{IntervalLogWriterBuilder, Tag};
use serde::{Deserialize, Serialize};

use super::{Interval, LatencyMonitor};
use crate::clock::MonotonicTime;

/// Quantile steps per halving of the remaining distance to 100 %
/// (HdrHistogram's usual "ticks per half distance").
const TICKS_PER_HALF_DISTANCE: u32 = 5;

/// One point of a percentile curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PercentilePoint {
    /// Percentile in [0, 100].
    pub percentile: f64,
    /// Latency at that percentile, µs.
    pub value_us: u64,
}

/// A tag as HdrHistogram accepts it (no spaces, commas or colons).
fn tag_text(stage: &str) -> String {
    stage.chars().map(|c| if c.is_whitespace() || matches!(c, ',' | ':') { '_' } else { c }).collect()
}

impl LatencyMonitor {
    /// The percentile curve of `stage` (empty if not recorded): value at
    /// 0 %, 10 %, 20 %, ... refining towards 100 %, ending at the max.
    pub fn percentile_curve(&self, stage: &str) -> Vec<PercentilePoint> {
        let Some(record) = self.stages.get(stage) else {
            return vec![];
        };
        if record.total.is_empty() {
            return vec![];
        }
        let mut points: Vec<PercentilePoint> = record
            .total
            .iter_quantiles(TICKS_PER_HALF_DISTANCE)
            .map(|v| PercentilePoint { percentile: v.quantile_iterated_to() * 100.0, value_us: v.value_iterated_to() })
            .collect();
        points.dedup_by(|b, a| a.percentile == b.percentile);
        points
    }

    /// Writes `stage,percentile,value_us` rows for every stage.
    pub fn write_percentile_csv(&self, out: &mut impl Write) -> std::io::Result<()> {
        writeln!(out, "stage,percentile,value_us")?;
        for stage in self.stages.keys() {
            for p in self.percentile_curve(stage) {
                writeln!(out, "{stage},{:.6},{}", p.percentile, p.value_us)?;
            }
        }
        Ok(())
    }

    /// Writes the HdrHistogram interval log: every closed interval, plus the
    /// open one up to now, one histogram per stage tagged with its name.
    pub fn write_interval_log(&self, out: &mut impl Write) -> std::io::Result<()> {
        let now = MonotonicTime::now();
        let open = self.stages.iter().filter(|(_, r)| !r.interval.is_empty()).map(|(name, r)| Interval {
            stage: name.clone(),
            start: self.interval_start,
            end: now,
            histogram: r.interval.clone(),
        });
        let intervals: Vec<Interval> = self.intervals.iter().cloned().chain(open).collect();
        let mut serializer = V2Serializer::new();
        let mut writer = IntervalLogWriterBuilder::new()
            .add_comment("herding-runtime latency monitor, values in microseconds")
            .with_start_time(self.run_start_wall)
            .begin_log_with(out, &mut serializer)?;
        for interval in &intervals {
            let tag_string = tag_text(&interval.stage);
            let start: Duration = interval.start.saturating_since(self.run_start);
            let length: Duration = interval.end.saturating_since(interval.start);
            writer
                .write_histogram(&interval.histogram, start, length, Tag::new(&tag_string))
                .map_err(|e| std::io::Error::other(format!("{e:?}")))?;
        }
        Ok(())
    }
}
