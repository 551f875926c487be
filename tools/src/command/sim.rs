//! `herd sim`: one mission, written as summary.json and trajectory.csv (the schemas of
//! `herd run`: `herding_services::summary` and `herding_services::trajectory`) and figures.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use herding::Outcome;
use herding::world::StepRecord;
use herding_policy::mission::{MissionPlan, MissionRun};
use herding_services::constellation::Constellation;
use herding_services::summary::MissionReport;
use herding_services::trajectory;

use super::{Verdict, print, wrote};
use crate::cli::SimArgs;
use crate::figures::{self, metrics::MetricsFigure, scene_view::SceneView, trajectory::TrajectoryFigure};
use crate::mission::{load_strategy, plan_of, print_team_note};

/// The mission of a constellation file, replayed in process: its plan and seed.
fn constellation_plan(path: &Path) -> Result<(MissionPlan, u64)> {
    let c = Constellation::load(path)?;
    let strategy = load_strategy(c.strategy, c.model.as_deref())?;
    Ok((c.mission()?.in_process_plan(strategy), c.seed))
}

/// Runs `herd sim`.
pub fn run(args: &SimArgs) -> Result<Verdict> {
    let (plan, seed) = match &args.constellation {
        Some(path) => constellation_plan(path)?,
        None => (plan_of(&args.mission)?, args.mission.seed),
    };
    print_team_note(&plan.strategy, &plan.scenario);
    let mut records: Vec<StepRecord> = Vec::new();
    let run = plan.run(seed, |record| records.push(record.clone()))?;
    let written = write_mission(&plan, seed, &run, records, &args.out, "")?;
    print(&(written.report + &wrote(&written.files)))?;
    Ok(if run.outcome == Outcome::Delivered { Verdict::Success } else { Verdict::MissionFailed })
}

/// What [`write_mission`] wrote.
pub struct WrittenMission {
    /// The one-line report of the outcome.
    pub report: String,
    /// Every file written.
    pub files: Vec<PathBuf>,
}

/// Writes the outputs of `herd sim` for a finished mission `run` of `plan` with `seed`
/// (its step `records`) into `out`: summary.json, trajectory.csv and the trajectory and
/// metrics figures, whose titles end with `note`.
pub fn write_mission(
    plan: &MissionPlan,
    seed: u64,
    run: &MissionRun,
    records: Vec<StepRecord>,
    out: &Path,
    note: &str,
) -> Result<WrittenMission> {
    let dt = plan.scenario.model.dt;
    let mut summary =
        MissionReport::new(&plan.scenario.name, plan.strategy.kind(), seed, run.start.init, run.world.summary(), dt);
    summary.step_time_us = Some(run.step_time_us());

    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let mut written: Vec<PathBuf> = Vec::new();
    let path = out.join("summary.json");
    let json = serde_json::to_string_pretty(&summary).context("cannot encode summary.json")?;
    std::fs::write(&path, json + "\n").with_context(|| format!("cannot write {}", path.display()))?;
    written.push(path);
    let path = out.join("trajectory.csv");
    let csv = trajectory::render(&records, run.start.defenders.len(), run.start.attackers.len(), dt);
    std::fs::write(&path, csv).with_context(|| format!("cannot write {}", path.display()))?;
    written.push(path);

    let mission = &summary.mission;
    // A lab scene's figures are in the lab's metres and seconds (trajectory.csv stays at
    // simulation scale, what the policy saw).
    let view = SceneView::of(&plan.scenario, &run.start, records);
    let title = format!(
        "{} ({} + {}, seed {seed}, {}{}): {} after {:.1} s{note}",
        summary.scenario,
        mission.defenders,
        mission.attackers,
        summary.init,
        view.units,
        mission.outcome,
        view.seconds(run.world.step)
    );
    let trajectory =
        TrajectoryFigure::of(title.clone(), view.protected, &view.start, &view.records, view.dt, view.barrier);
    written.extend(figures::save(&trajectory, out, "trajectory")?);
    written.extend(figures::save(&MetricsFigure::of(title, &view.records, view.dt), out, "metrics")?);

    let surround =
        summary.time_to_surround_s.map_or("never surrounded".to_string(), |t| format!("surrounded at {t:.1} s"));
    let report = format!(
        "{}: {} after {} steps ({} defending), {surround}, {:.1} us per step\n",
        summary.scenario,
        mission.outcome,
        mission.steps,
        mission.defending_steps,
        run.step_time_us()
    );
    Ok(WrittenMission { report, files: written })
}
