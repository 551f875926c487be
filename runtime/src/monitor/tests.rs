//! The monitor on data whose percentiles are known by hand.

use std::time::Duration;

use base64::Engine;

use super::*;

/// 1..=1000 µs once each: p50 = 500, p99 = 990, p99.9 = 999, max = 1000.
fn one_to_thousand(budget: Duration) -> LatencyMonitor {
    let mut m = LatencyMonitor::new(budget);
    for us in 1..=1000 {
        m.record(END_TO_END, Duration::from_micros(us));
    }
    m
}

#[test]
fn percentiles_of_one_to_thousand_microseconds() {
    let s = one_to_thousand(DEFAULT_BUDGET).stage_summary(END_TO_END).unwrap();
    assert_eq!(s.count, 1000);
    assert_eq!(s.p50_us, 500);
    assert_eq!(s.p99_us, 990);
    assert_eq!(s.p999_us, 999);
    assert_eq!(s.max_us, 1000);
    assert!((s.mean_us - 500.5).abs() < 0.5, "{}", s.mean_us);
    assert_eq!(s.over_budget, 0);
}

#[test]
fn values_keep_three_significant_digits() {
    let mut m = LatencyMonitor::default();
    m.record("control", Duration::from_micros(123_456));
    let s = m.stage_summary("control").unwrap();
    assert!((s.max_us as f64 - 123_456.0).abs() / 123_456.0 < 1e-3, "{}", s.max_us);
}

#[test]
fn verdict_follows_the_budget() {
    // budget 995 µs: p99.9 = 999 > 995 -> fail
    assert_eq!(one_to_thousand(Duration::from_micros(995)).summary().verdict, Verdict::Fail);
    // budget 999 µs: p99.9 <= budget < max -> marginal, one sample over
    let m = one_to_thousand(Duration::from_micros(999));
    assert_eq!(m.summary().verdict, Verdict::Marginal);
    assert_eq!(m.stage_summary(END_TO_END).unwrap().over_budget, 1);
    // budget 66.7 ms: pass; one miss makes it marginal
    let mut m = one_to_thousand(DEFAULT_BUDGET);
    assert_eq!(m.summary().verdict, Verdict::Pass);
    m.record_miss("sensing");
    let summary = m.summary();
    assert_eq!(summary.verdict, Verdict::Marginal);
    assert_eq!(summary.total_misses, 1);
    assert_eq!(summary.judged_stage.as_deref(), Some(END_TO_END));
    assert_eq!(LatencyMonitor::default().summary().verdict, Verdict::NoData);
}

#[test]
fn without_end_to_end_the_worst_stage_is_judged() {
    let mut m = LatencyMonitor::new(Duration::from_millis(10));
    m.record("sensing", Duration::from_millis(1));
    m.record("decision", Duration::from_millis(20));
    let s = m.summary();
    assert_eq!(s.judged_stage.as_deref(), Some("decision"));
    assert_eq!(s.verdict, Verdict::Fail);
}

#[test]
fn summary_round_trips_through_json() {
    let s = one_to_thousand(DEFAULT_BUDGET).summary();
    let back: LatencySummary = serde_json::from_str(&s.to_json()).unwrap();
    assert_eq!(back, s);
    assert!(s.to_json().contains("\"p999_us\": 999"));
}

#[test]
fn percentile_curve_is_monotone_and_ends_at_the_max() {
    let m = one_to_thousand(DEFAULT_BUDGET);
    let curve = m.percentile_curve(END_TO_END);
    assert!(curve.len() > 20);
    assert!(curve.windows(2).all(|w| w[0].percentile < w[1].percentile && w[0].value_us <= w[1].value_us));
    let last = curve.last().unwrap();
    assert_eq!(last.percentile, 100.0);
    assert_eq!(last.value_us, 1000);
    let mid = curve.iter().find(|p| p.percentile == 50.0).unwrap();
    assert_eq!(mid.value_us, 500);
    let mut csv = Vec::new();
    m.write_percentile_csv(&mut csv).unwrap();
    let csv = String::from_utf8(csv).unwrap();
    assert!(csv.starts_with("stage,percentile,value_us\n"));
    assert!(csv.contains("end_to_end,50.000000,500\n"), "{csv}");
}

#[test]
fn interval_log_reads_back_with_tags_and_counts() {
    use hdrhistogram::serialization::interval_log::{IntervalLogIterator, LogEntry};
    let mut m = LatencyMonitor::default();
    for us in 1..=10 {
        m.record("sensing", Duration::from_micros(us));
    }
    m.end_interval(MonotonicTime::now());
    for us in 1..=5 {
        m.record("sensing", Duration::from_micros(us));
        m.record(END_TO_END, Duration::from_micros(100 * us));
    }
    let mut log = Vec::new();
    m.write_interval_log(&mut log).unwrap();
    let entries: Vec<(String, u64)> = IntervalLogIterator::new(&log)
        .filter_map(|e| match e.unwrap() {
            LogEntry::Interval(h) => {
                let mut deserializer = hdrhistogram::serialization::Deserializer::new();
                let bytes = base64::engine::general_purpose::STANDARD.decode(h.encoded_histogram()).unwrap();
                let hist: hdrhistogram::Histogram<u64> = deserializer.deserialize(&mut bytes.as_slice()).unwrap();
                Some((h.tag().map(|t| t.as_str().to_owned()).unwrap_or_default(), hist.len()))
            }
            _ => None,
        })
        .collect();
    assert_eq!(entries, vec![("sensing".into(), 10), ("end_to_end".into(), 5), ("sensing".into(), 5)],);
}
