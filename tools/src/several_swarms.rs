//! One mission of a scenario whose swarms are several (SPEC.md §11: a split team,
//! pattern-two; swarms one after the other, pattern-seq), run once with its step records
//! and drawn: what `herd sim` writes for such a scene, and the run `herd experiment
//! patterns` shows of it (Fig. 10 (b) and (c)).

use std::time::Duration;

use anyhow::{Result, bail};
use herding::InitialState;
use herding::scenario::SwarmArrival;
use herding::strings::Strings;
use herding::world::split::SplitWorld;
use herding::world::{MissionSummary, StepRecord};
use herding_policy::mission::MissionPlan;

use crate::figures::{metrics::MetricsFigure, trajectory::TrajectoryFigure};

/// A finished mission of several swarms, its records and its figures.
pub struct SeveralSwarmsRun {
    /// The whole mission's summary (the whole team's, every attacker's).
    pub summary: MissionSummary,
    /// The start, its robots in the order of the records.
    pub start: InitialState,
    /// Every step's record of the whole team (`combined_record`).
    pub records: Vec<StepRecord>,
    /// Compute time inside the world's steps, summed over the mission.
    pub stepping: Duration,
    /// The trajectory figure.
    pub trajectory: TrajectoryFigure,
    /// The metrics figure.
    pub metrics: MetricsFigure,
}

impl SeveralSwarmsRun {
    /// Mean compute time of one world step, µs.
    pub fn step_time_us(&self) -> f64 {
        let steps = self.summary.steps;
        if steps == 0 { 0.0 } else { self.stepping.as_secs_f64() * 1e6 / f64::from(steps) }
    }
}

/// Runs the mission of `missions` with `seed`, whose scenario has several swarms; a
/// scenario of one swarm is an error (it runs as `MissionPlan::run`).
pub fn run(missions: &MissionPlan, seed: u64) -> Result<SeveralSwarmsRun> {
    match missions.scenario.start.arrival() {
        SwarmArrival::AtOnce => split_run(missions, seed),
        SwarmArrival::OneAfterAnother => sequential_run(missions, seed),
        SwarmArrival::Single => bail!("scenario {} has one swarm", missions.scenario.name),
    }
}

/// A split team's mission (Fig. 10 (b)): every sub-group's ring and its safe area in one
/// trajectory, the whole team's metrics (D_P the least, D_S the largest).
fn split_run(missions: &MissionPlan, seed: u64) -> Result<SeveralSwarmsRun> {
    let mut records: Vec<StepRecord> = Vec::new();
    let run = missions.run_split(seed, |world| records.extend(world.combined_record()))?;
    let scenario = &missions.scenario;
    let dt = scenario.model.dt;
    let start = SplitWorld::combined_start(&run.start);
    let sizes: Vec<String> = run.start.groups.iter().map(|g| g.defenders.len().to_string()).collect();
    let title = format!(
        "{} ({} + {}, sub-groups {}, seed {seed}): {} after {:.1} s",
        scenario.name,
        scenario.defender_count,
        scenario.attacker_count,
        sizes.join(" + "),
        run.outcome.name(),
        f64::from(run.world.step) * dt
    );
    let mut trajectory = TrajectoryFigure::of(
        title.clone(),
        scenario.protected,
        &start,
        &records,
        dt,
        scenario.model.effective_barrier(),
    );
    trajectory.rings = run.start.groups.iter().map(|g| g.defenders.len()).collect();
    trajectory.safe = run.start.groups[0].safe;
    trajectory.more_safe = run.start.groups[1..].iter().map(|g| g.safe).collect();
    trajectory.strings[0] = start_strings(&run.start, scenario.model.effective_barrier());
    let metrics = MetricsFigure::of(title, &records, dt);
    Ok(SeveralSwarmsRun { summary: run.world.summary(), start, records, stepping: run.stepping, trajectory, metrics })
}

/// A mission of swarms one after the other (Fig. 10 (c)): the later swarm's trail from
/// where it appeared, the team's metrics against the swarm it holds.
fn sequential_run(missions: &MissionPlan, seed: u64) -> Result<SeveralSwarmsRun> {
    let mut records: Vec<StepRecord> = Vec::new();
    // The steps the first later swarm appeared and merged, for the title.
    let (mut appeared, mut merged) = (None, None);
    let run = missions.run_sequential(seed, |world| {
        records.extend(world.combined_record());
        appeared = appeared.or(world.arriving.as_ref().map(|a| a.appeared_at));
        merged = merged.or((world.merges > 0).then(|| world.step_count()));
    })?;
    let scenario = &missions.scenario;
    let dt = scenario.model.dt;
    let at = |step: Option<u32>| step.map_or("never".to_string(), |k| format!("at {:.1} s", f64::from(k) * dt));
    let title = format!(
        "{} ({} + {}, seed {seed}): swarm 2 appears {}, merges {}; {} after {:.1} s",
        scenario.name,
        scenario.defender_count,
        scenario.attacker_count,
        at(appeared),
        at(merged),
        run.outcome.name(),
        f64::from(run.world.step_count()) * dt
    );
    let trajectory = TrajectoryFigure::of(
        title.clone(),
        scenario.protected,
        &run.start,
        &records,
        dt,
        scenario.model.effective_barrier(),
    );
    let metrics = MetricsFigure::of(title, &records, dt);
    Ok(SeveralSwarmsRun {
        summary: run.world.summary(),
        start: run.start,
        records,
        stepping: run.stepping,
        trajectory,
        metrics,
    })
}

/// The strings of every sub-group at the start, in the combined order.
fn start_strings(start: &InitialState, barrier: f64) -> Vec<bool> {
    start
        .groups
        .iter()
        .flat_map(|g| {
            let ring: Vec<herding::Vec2> = g.defenders.iter().map(|&i| start.defenders[i].position).collect();
            Strings::of(&ring, barrier).present
        })
        .collect()
}
