//! Percentiles of each stage and the verdict against the per-step budget.

use serde::{Deserialize, Serialize};

/// Latency of one stage, microseconds (3 significant digits).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StageSummary {
    /// Stage name.
    pub stage: String,
    /// Samples recorded.
    pub count: u64,
    /// Median, µs.
    pub p50_us: u64,
    /// 99th percentile, µs.
    pub p99_us: u64,
    /// 99.9th percentile, µs.
    pub p999_us: u64,
    /// Largest sample, µs.
    pub max_us: u64,
    /// Mean, µs.
    pub mean_us: f64,
    /// Samples above the budget.
    pub over_budget: u64,
    /// Deadline misses reported for this stage (inputs that never came in time).
    pub misses: u64,
}

/// How the judged stage (end to end if recorded, else the worst stage) did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// max <= budget and no misses.
    Pass,
    /// p99.9 <= budget, but the max exceeded it or a deadline was missed.
    Marginal,
    /// p99.9 > budget.
    Fail,
    /// Nothing was recorded.
    NoData,
}

/// The monitor's JSON summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LatencySummary {
    /// The per-step budget, µs (default 66 700).
    pub budget_us: u64,
    /// The stage the verdict is about.
    pub judged_stage: Option<String>,
    /// The verdict.
    pub verdict: Verdict,
    /// Misses over all stages.
    pub total_misses: u64,
    /// Every stage, in name order.
    pub stages: Vec<StageSummary>,
}

impl LatencySummary {
    /// The summary of `stage`, if recorded.
    pub fn stage(&self, stage: &str) -> Option<&StageSummary> {
        self.stages.iter().find(|s| s.stage == stage)
    }

    /// Pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("summary serialises")
    }
}

/// The verdict for one stage's numbers.
pub(super) fn judge(stage: &StageSummary, budget_us: u64, total_misses: u64) -> Verdict {
    if stage.count == 0 {
        Verdict::NoData
    } else if stage.p999_us > budget_us {
        Verdict::Fail
    } else if stage.max_us > budget_us || total_misses > 0 {
        Verdict::Marginal
    } else {
        Verdict::Pass
    }
}
