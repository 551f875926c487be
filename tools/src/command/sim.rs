//! `herd sim`: one mission, written as summary.json and trajectory.csv (the schemas of
//! `herd run`: `herding_services::summary` and `herding_services::trajectory`) and figures.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use herding::Outcome;
use herding::scenario::{InitKind, SwarmArrival};
use herding::world::{MissionSummary, StepRecord};
use herding_policy::mission::{MissionPlan, MissionRun};
use herding_services::constellation::Constellation;
use herding_services::summary::MissionReport;
use herding_services::trajectory;

use super::{Verdict, print, wrote};
use crate::cli::SimArgs;
use crate::figures::{self, metrics::MetricsFigure, scene_view::SceneView, trajectory::TrajectoryFigure};
use crate::mission::{load_strategy, plan_of, print_team_note};
use crate::several_swarms::{self, SeveralSwarmsRun};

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
    if plan.scenario.start.arrival() != SwarmArrival::Single {
        let run = several_swarms::run(&plan, seed)?;
        let written = write_several_swarms(&plan, seed, &run, &args.out)?;
        print(&(written.report + &wrote(&written.files)))?;
        return Ok(if run.summary.outcome == Outcome::Delivered.name() {
            Verdict::Success
        } else {
            Verdict::MissionFailed
        });
    }
    let mut records: Vec<StepRecord> = Vec::new();
    let run = plan.run(seed, |record| records.push(record.clone()))?;
    let written = write_mission(&plan, seed, &run, records, &args.out, "")?;
    print(&(written.report + &wrote(&written.files)))?;
    Ok(if run.outcome == Outcome::Delivered { Verdict::Success } else { Verdict::MissionFailed })
}

/// Writes what [`write_mission`] writes for a mission of several swarms (a split team, or
/// swarms one after the other): the whole team's summary, every attacker's columns in
/// trajectory.csv (empty before a later swarm appears), the figures of
/// [`several_swarms`].
fn write_several_swarms(plan: &MissionPlan, seed: u64, run: &SeveralSwarmsRun, out: &Path) -> Result<WrittenMission> {
    let mission = RunFacts { init: run.start.init, summary: run.summary.clone(), step_time_us: run.step_time_us() };
    let (summary, mut written) = write_summary_and_trajectory(plan, seed, mission, &run.records, out)?;
    written.extend(figures::save(&run.trajectory, out, "trajectory")?);
    written.extend(figures::save(&run.metrics, out, "metrics")?);
    Ok(WrittenMission { report: report_line(&summary, run.step_time_us()), files: written })
}

/// What summary.json says of a finished mission beside the plan and the seed.
struct RunFacts {
    init: InitKind,
    summary: MissionSummary,
    step_time_us: f64,
}

/// summary.json and trajectory.csv (every attacker of the scenario in its columns) in
/// `out`, created if missing; returns the report and the files.
fn write_summary_and_trajectory(
    plan: &MissionPlan,
    seed: u64,
    mission: RunFacts,
    records: &[StepRecord],
    out: &Path,
) -> Result<(MissionReport, Vec<PathBuf>)> {
    let dt = plan.scenario.model.dt;
    let mut summary =
        MissionReport::new(&plan.scenario.name, plan.strategy.kind(), seed, mission.init, mission.summary, dt);
    summary.step_time_us = Some(mission.step_time_us);
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let path = out.join("summary.json");
    let json = serde_json::to_string_pretty(&summary).context("cannot encode summary.json")?;
    std::fs::write(&path, json + "\n").with_context(|| format!("cannot write {}", path.display()))?;
    let csv_path = out.join("trajectory.csv");
    let csv = trajectory::render(records, plan.scenario.defender_count, plan.scenario.attacker_count, dt);
    std::fs::write(&csv_path, csv).with_context(|| format!("cannot write {}", csv_path.display()))?;
    Ok((summary, vec![path, csv_path]))
}

/// The one-line report of a mission.
fn report_line(summary: &MissionReport, step_time_us: f64) -> String {
    let mission = &summary.mission;
    let surround =
        summary.time_to_surround_s.map_or("never surrounded".to_string(), |t| format!("surrounded at {t:.1} s"));
    format!(
        "{}: {} after {} steps ({} defending), {surround}, {step_time_us:.1} us per step\n",
        summary.scenario, mission.outcome, mission.steps, mission.defending_steps
    )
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
    let mission = RunFacts { init: run.start.init, summary: run.world.summary(), step_time_us: run.step_time_us() };
    let (summary, mut written) = write_summary_and_trajectory(plan, seed, mission, &records, out)?;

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

    Ok(WrittenMission { report: report_line(&summary, run.step_time_us()), files: written })
}
