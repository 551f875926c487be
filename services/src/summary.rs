//! `summary.json`, one schema for `herd sim` and `herd run` ([`MissionReport`]): what
//! identifies the mission, its outcome and metrics ([`MissionSummary`], measured the same
//! way in process and by the plant), and for a constellation run the latency percentiles
//! of the monitor, the restarts and faults, the measured link drop rate and the deadline
//! misses of every process ([`RunDetails`]; absent for a simulation).

use std::collections::BTreeMap;
use std::path::PathBuf;

use herding_runtime::supervisor::{RestartRecord, SupervisorStatus};
use herding_runtime::{AwakeReport, FaultLog, LatencySummary};
use serde::{Deserialize, Serialize};

use herding::scenario::InitKind;
use herding::world::{MissionSummary, MissionTally};
use herding_policy::choice::StrategyKind;

use crate::constellation::{Constellation, Mission};
use crate::launch::RunResult;
use crate::stage::plant::PlantSummary;
use crate::stats::LinkTally;

/// The estimates on all defender-to-defender links, as the receivers decided.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LinkSummary {
    /// Estimates in range and delivered.
    pub delivered: u64,
    /// Estimates in range and dropped by the loss model.
    pub lost: u64,
    /// Not arrived within the negotiation window (counted apart from `lost`).
    pub late: u64,
    /// lost / (delivered + lost): the loss model's measured rate.
    pub drop_rate: f64,
    /// Navigation broadcasts the defenders missed and predicted (`broadcast_loss`).
    #[serde(default)]
    pub broadcasts_missed: u64,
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
        Self { delivered, lost, late, drop_rate, broadcasts_missed: 0, per_link }
    }
}

/// Deadline misses of one process (all incarnations).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Misses {
    /// How many steps missed their input deadline (the plant: its command).
    pub count: u64,
    /// Those steps, in incarnation order.
    pub steps: Vec<u64>,
}

/// What the supervisor reports about shared memory and stragglers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cleanup {
    /// The supervisor's status at shutdown.
    pub status: SupervisorStatus,
    /// How many files of the run were still there at the end and were removed.
    pub files_removed: usize,
    /// Files of the run that remained (should be none).
    pub files_left: Vec<PathBuf>,
    /// Processes that ignored SIGTERM and were SIGKILLed at shutdown.
    pub stragglers_killed: Vec<String>,
}

/// What a constellation run adds to `summary.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunDetails {
    /// The constellation's name.
    pub constellation: String,
    /// "lockstep" or "realtime".
    pub mode: String,
    /// The realtime step rate, Hz.
    pub rate_hz: f64,
    /// The run's iceoryx2 prefix.
    pub run_id: String,
    /// The monitor's latency percentiles and verdict.
    pub latency: Option<LatencySummary>,
    /// Restarts of any process.
    pub restart_count: usize,
    /// Each restart.
    pub restarts: Vec<RestartRecord>,
    /// Kills and restarts (supervisor), delays and sensor dropouts (processes), by step.
    pub faults: FaultLog,
    /// The defender-to-defender links as the receivers decided.
    pub links: LinkSummary,
    /// Per process: steps whose input missed its deadline; `plant` counts held commands.
    pub misses: BTreeMap<String, Misses>,
    /// How the cores were kept awake (`timing.keep_cores_awake`), and what it cost.
    pub keep_cores_awake: AwakeReport,
    /// The clean-up of shared memory and stragglers.
    pub cleanup: Cleanup,
    /// How many of the plant's steps overran the realtime clock.
    pub clock_misses: u64,
    /// Which steps those were.
    pub clock_missed_steps: Vec<u64>,
    /// Whether the run was asked to meet its latency budget (`timing.require_budget`,
    /// `herd run --require-budget`: a miss then exits with status 3).
    pub budget_required: bool,
    /// Whether it met it: the monitor's verdict is "pass" (None: no latency summary).
    pub budget_met: Option<bool>,
}

/// `summary.json` of `herd sim` and `herd run`: one schema, so that a simulation and a run
/// of the same mission can be compared key by key.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MissionReport {
    /// The scenario's name.
    pub scenario: String,
    /// "policy" or "scripted".
    pub strategy: String,
    /// The mission seed (start and sensing noise).
    pub seed: u64,
    /// The drawn start, "front" or "behind".
    pub init: String,
    /// Outcome, steps and the mission's metrics (a run that never got a plant summary
    /// says "error" with no steps).
    #[serde(flatten)]
    pub mission: MissionSummary,
    /// Time to the first true surround, s (`null` if never).
    pub time_to_surround_s: Option<f64>,
    /// Mission duration, s.
    pub duration_s: f64,
    /// Mean compute time of one in-process world step, µs (`herd sim`; varies between runs).
    pub step_time_us: Option<f64>,
    /// What a constellation run adds (absent for `herd sim`).
    #[serde(flatten)]
    pub run: Option<RunDetails>,
}

impl MissionReport {
    /// The report of a mission summarised as `mission`, with `dt` s per step.
    pub fn new(
        scenario: &str,
        strategy: StrategyKind,
        seed: u64,
        init: InitKind,
        mission: MissionSummary,
        dt: f64,
    ) -> Self {
        Self {
            scenario: scenario.to_string(),
            strategy: strategy.name().to_string(),
            seed,
            init: init.name().to_string(),
            time_to_surround_s: mission.first_surround_step.map(|k| f64::from(k) * dt),
            duration_s: f64::from(mission.steps) * dt,
            mission,
            step_time_us: None,
            run: None,
        }
    }

    /// The report of `result`, a run of `constellation` (whose mission is `mission`).
    pub fn of_run(constellation: &Constellation, mission: &Mission, result: &RunResult) -> Self {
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
        let summary = plant.map(|p| p.mission.clone()).unwrap_or_else(|| {
            let start = &mission.start;
            // No plant summary: the steps are the largest the supervisor saw any process report.
            let steps = report.last_step.map_or(0, |s| u32::try_from(s).unwrap_or(u32::MAX));
            MissionSummary::new(
                "error",
                &MissionTally { steps, ..MissionTally::default() },
                0,
                0,
                start.defenders.len(),
                start.attackers.len(),
                start.attacker_params,
            )
        });
        let mut out = Self::new(
            &mission.scenario.name,
            constellation.strategy,
            constellation.seed,
            mission.start.init,
            summary,
            mission.context.model.dt,
        );
        out.run = Some(RunDetails {
            constellation: constellation.name.clone(),
            mode: constellation.timing.mode.name().into(),
            rate_hz: constellation.timing.rate_hz,
            run_id: result.run_id.clone(),
            latency: result.latency.clone(),
            restart_count: report.restarts.len(),
            restarts: report.restarts.clone(),
            faults,
            links: LinkSummary {
                broadcasts_missed: result.processes.iter().map(|p| p.broadcasts_missed).sum(),
                ..LinkSummary::of(result.processes.iter().flat_map(|p| &p.links))
            },
            misses,
            keep_cores_awake: result.awake.clone(),
            cleanup: Cleanup {
                status: report.status.clone(),
                files_removed: report.files_removed.len(),
                files_left: report.files_left.clone(),
                stragglers_killed: report.stragglers_killed.clone(),
            },
            clock_misses: plant.map_or(0, |p| p.clock_misses),
            clock_missed_steps: plant.map(|p| p.clock_missed_steps.clone()).unwrap_or_default(),
            budget_required: constellation.timing.require_budget,
            budget_met: result.latency.as_ref().map(|l| l.verdict == herding_runtime::monitor::Verdict::Pass),
        });
        out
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
