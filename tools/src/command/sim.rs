//! `herd sim`: one mission, written as summary.json, trajectory.csv and figures.

use std::path::PathBuf;

use anyhow::{Context, Result};
use herding::Outcome;
use herding::world::{MissionSummary, StepRecord};
use serde::Serialize;

use super::{Verdict, print};
use crate::cli::SimArgs;
use crate::figures::{self, metrics::MetricsFigure, trajectory::TrajectoryFigure};
use crate::mission::{MissionPlan, init_name};
use crate::trajectory_csv;

/// `summary.json`: the world's mission summary and what identifies the run.
#[derive(Debug, Serialize)]
pub struct SimSummary {
    pub scenario: String,
    pub strategy: String,
    pub seed: u64,
    /// The drawn start, "front" or "behind".
    pub init: String,
    #[serde(flatten)]
    pub mission: MissionSummary,
    /// Time to the first true surround, s (`null` if never).
    pub time_to_surround_s: Option<f64>,
    /// Mission duration, s.
    pub duration_s: f64,
    /// Mean compute time of one world step, µs (varies between runs).
    pub step_time_us: f64,
}

/// Runs `herd sim`.
pub fn run(args: &SimArgs) -> Result<Verdict> {
    let plan = MissionPlan::from_args(&args.mission)?;
    let seed = args.mission.seed;
    let dt = plan.scenario.model.dt;
    let mut records: Vec<StepRecord> = Vec::new();
    let run = plan.run(seed, |record| records.push(record.clone()))?;

    let summary = SimSummary {
        scenario: plan.scenario.name.clone(),
        strategy: plan.strategy.name().to_string(),
        seed,
        init: init_name(run.start.init).to_string(),
        mission: run.world.summary(),
        time_to_surround_s: run.world.first_surround_step.map(|k| k as f64 * dt),
        duration_s: run.world.step as f64 * dt,
        step_time_us: run.step_time_us(),
    };

    let out = &args.out;
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let mut written: Vec<PathBuf> = Vec::new();
    let path = out.join("summary.json");
    let json = serde_json::to_string_pretty(&summary).context("cannot encode summary.json")?;
    std::fs::write(&path, json + "\n").with_context(|| format!("cannot write {}", path.display()))?;
    written.push(path);
    let path = out.join("trajectory.csv");
    let csv = trajectory_csv::render(&records, run.start.defenders.len(), run.start.attackers.len(), dt);
    std::fs::write(&path, csv).with_context(|| format!("cannot write {}", path.display()))?;
    written.push(path);

    let title = format!(
        "{} ({} + {}, seed {seed}, {}): {} after {:.1} s",
        summary.scenario,
        summary.mission.defenders,
        summary.mission.attackers,
        summary.init,
        summary.mission.outcome,
        summary.duration_s
    );
    let barrier = plan.scenario.model.effective_barrier();
    let trajectory = TrajectoryFigure::of(title.clone(), plan.scenario.protected, &run.start, &records, dt, barrier);
    written.extend(figures::save(&trajectory, out, "trajectory")?);
    written.extend(figures::save(&MetricsFigure::of(title, &records, dt), out, "metrics")?);

    let surround =
        summary.time_to_surround_s.map_or("never surrounded".to_string(), |t| format!("surrounded at {t:.1} s"));
    let mut report = format!(
        "{}: {} after {} steps ({} defending), {surround}, {:.1} us per step\n",
        summary.scenario,
        summary.mission.outcome,
        summary.mission.steps,
        summary.mission.defending_steps,
        summary.step_time_us
    );
    for path in &written {
        report.push_str(&format!("wrote {}\n", path.display()));
    }
    print(&report)?;
    Ok(if run.outcome == Outcome::Delivered { Verdict::Success } else { Verdict::MissionFailed })
}
