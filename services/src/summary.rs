//! `summary.json` of a constellation run: the outcome and metrics the plant saw, the
//! latency percentiles of the monitor, the restarts and faults, the measured link drop
//! rate and the deadline misses of every process.

use std::collections::BTreeMap;
use std::path::PathBuf;

use herding_runtime::supervisor::{RestartRecord, SupervisorStatus};
use herding_runtime::{AwakeReport, FaultLog, LatencySummary};
use serde::{Deserialize, Serialize};

use crate::constellation::Constellation;
use crate::launch::RunResult;
use crate::stage::plant::PlantSummary;
use crate::stats::LinkTally;

/// The estimates on all defender-to-defender links, as the receivers decided.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LinkSummary {
    pub delivered: u64,
    pub lost: u64,
    /// Not arrived within the negotiation window (counted apart from `lost`).
    pub late: u64,
    /// lost / (delivered + lost): the loss model's measured rate.
    pub drop_rate: f64,
    /// Per link, summed over the receiver's incarnations.
    pub per_link: Vec<LinkTally>,
}

impl LinkSummary {
    /// Sums the per-link tallies.
    pub fn of<'a>(tallies: impl IntoIterator<Item = &'a LinkTally>) -> Self {
        let mut per_link: BTreeMap<(usize, usize), LinkTally> = BTreeMap::new();
        for t in tallies {
            let e =
                per_link.entry((t.from, t.to)).or_insert(LinkTally { from: t.from, to: t.to, ..LinkTally::default() });
            e.delivered += t.delivered;
            e.lost += t.lost;
            e.late += t.late;
        }
        let per_link: Vec<LinkTally> = per_link.into_values().collect();
        let delivered = per_link.iter().map(|t| t.delivered).sum();
        let lost = per_link.iter().map(|t| t.lost).sum();
        let late = per_link.iter().map(|t| t.late).sum();
        let drop_rate = if delivered + lost == 0 { 0.0 } else { lost as f64 / (delivered + lost) as f64 };
        Self { delivered, lost, late, drop_rate, per_link }
    }
}

/// Deadline misses of one process (all incarnations).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Misses {
    pub count: u64,
    pub steps: Vec<u64>,
}

/// What the supervisor reports about shared memory and stragglers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cleanup {
    pub status: SupervisorStatus,
    pub files_removed: usize,
    /// Files of the run that remained (should be none).
    pub files_left: Vec<PathBuf>,
    pub stragglers_killed: Vec<String>,
}

/// `summary.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    pub constellation: String,
    pub scenario: String,
    pub seed: u64,
    pub strategy: String,
    pub mode: String,
    pub rate_hz: f64,
    pub run_id: String,
    /// "delivered", "breach", "timeout", "step-limit", "stopped" (or "error").
    pub outcome: String,
    pub steps: u32,
    pub mission: Option<PlantSummary>,
    pub latency: Option<LatencySummary>,
    pub restart_count: usize,
    pub restarts: Vec<RestartRecord>,
    /// Kills and restarts (supervisor), delays and sensor dropouts (processes), by step.
    pub faults: FaultLog,
    pub links: LinkSummary,
    /// Per process: steps whose input missed its deadline; `plant` counts held commands.
    pub misses: BTreeMap<String, Misses>,
    /// How the cores were kept awake (`timing.keep_cores_awake`), and what it cost.
    pub keep_cores_awake: AwakeReport,
    pub cleanup: Cleanup,
}

impl RunSummary {
    /// The summary of `result`, a run of `constellation`.
    pub fn of(constellation: &Constellation, result: &RunResult) -> Self {
        let plant: Option<&PlantSummary> = result.plant.as_ref();
        let mut faults = result.supervisor.fault_log.clone();
        for p in &result.processes {
            faults.extend(p.faults.clone());
        }
        faults.records.sort_by_key(|r| r.step);
        let mut misses: BTreeMap<String, Misses> = BTreeMap::new();
        for p in &result.processes {
            let m = misses.entry(p.name.clone()).or_default();
            m.count += p.misses;
            m.steps.extend(&p.missed_steps);
        }
        if let Some(plant) = plant {
            misses.insert(
                "plant".into(),
                Misses { count: plant.command_misses, steps: plant.command_missed_steps.clone() },
            );
        }
        let report = &result.supervisor;
        Self {
            constellation: constellation.name.clone(),
            scenario: constellation.scenario.clone(),
            seed: constellation.seed,
            strategy: format!("{:?}", constellation.strategy).to_lowercase(),
            mode: constellation.timing.mode.name().into(),
            rate_hz: constellation.timing.rate_hz,
            run_id: result.run_id.clone(),
            outcome: plant.map_or_else(|| "error".to_string(), |p| p.outcome.clone()),
            steps: plant.map_or(0, |p| p.steps),
            mission: plant.cloned(),
            latency: result.latency.clone(),
            restart_count: report.restarts.len(),
            restarts: report.restarts.clone(),
            faults,
            links: LinkSummary::of(result.processes.iter().flat_map(|p| &p.links)),
            misses,
            keep_cores_awake: result.awake.clone(),
            cleanup: Cleanup {
                status: report.status.clone(),
                files_removed: report.files_removed.len(),
                files_left: report.files_left.clone(),
                stragglers_killed: report.stragglers_killed.clone(),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn link_summary_sums_incarnations_and_rates_only_decided_packets() {
        let t = |from, to, delivered, lost, late| LinkTally { from, to, delivered, lost, late };
        let s = LinkSummary::of(&[t(0, 1, 3, 1, 0), t(0, 1, 3, 1, 2), t(2, 1, 0, 2, 0)]);
        assert_eq!(s.per_link.len(), 2);
        assert_eq!(s.per_link[0], t(0, 1, 6, 2, 2));
        assert_eq!((s.delivered, s.lost, s.late), (6, 4, 2));
        assert!((s.drop_rate - 0.4).abs() < 1e-12);
    }
}
