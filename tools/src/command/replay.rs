//! `herd replay FILE`: re-runs the defenders' decisions and negotiations of a recording
//! (`herd run --record`) from its recorded inputs and reports the first step where a
//! decision differs (none, for a lockstep run). With `--from-step K --strategy S`, S
//! decides from step K on: the report says where its decisions first depart from the
//! recorded ones, and the mission is continued in process from the recorded run's state
//! at K (the in-process twin of the constellation, which a lockstep run equals bit for
//! bit), written as `herd sim` writes a mission.
//!
//! Exit code: 0 when the replay agrees with the recording (or, with `--strategy`, when the
//! continued mission delivered), 1 when a decision differs (or the continued mission
//! failed), 2 on an error.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use herding::Outcome;
use herding::world::{DefenderStrategy, StepRecord};
use herding_policy::choice::StrategyKind;
use herding_services::replay::{Recording, ReplayReport, replay};

use super::sim::write_mission;
use super::{Verdict, print, wrote};
use crate::mission::load_strategy;

/// `herd replay`.
#[derive(Debug, Clone, Args)]
pub struct ReplayArgs {
    /// The recording (`herd run --record` writes `run.mcap` in its output folder).
    #[arg(value_name = "FILE.mcap")]
    pub recording: PathBuf,
    /// The step from which `--strategy` decides.
    #[arg(long, value_name = "K", requires = "strategy")]
    pub from_step: Option<u64>,
    /// The strategy that decides from `--from-step` (default step 0) on: policy or scripted.
    #[arg(long, value_enum)]
    pub strategy: Option<StrategyKind>,
    /// Checkpoint folder of a `--strategy policy` (default: the shipped pair).
    #[arg(long, value_name = "DIR")]
    pub model: Option<PathBuf>,
    /// Output folder of the continued mission (with `--strategy`).
    #[arg(long, default_value = "out/replay", value_name = "DIR")]
    pub out: PathBuf,
    /// Print the replay report as JSON.
    #[arg(long)]
    pub json: bool,
}

fn difference_line(report: &ReplayReport) -> String {
    match &report.first_difference {
        None => format!(
            "no decision differs: {} decisions of {} steps replayed bit for bit\n",
            report.decisions, report.steps
        ),
        Some(d) => format!(
            "first difference at step {}: defender {}'s {} ({}): recorded {:?}, replayed {:?}\n",
            d.step, d.defender, d.message, d.field, d.recorded, d.replayed
        ),
    }
}

/// Runs `herd replay`.
pub fn run(args: &ReplayArgs) -> Result<Verdict> {
    let recording = Recording::read(&args.recording)?;
    let c = &recording.constellation;
    let mission = c.mission().with_context(|| format!("the mission recorded in {}", args.recording.display()))?;
    let mut text = format!(
        "{}: run {} of {} ({} + {}, {}, seed {}, {}): {} steps, {} channels\n",
        args.recording.display(),
        recording.run_id,
        c.name,
        mission.defenders(),
        mission.attackers(),
        c.timing.mode.name(),
        c.seed,
        c.strategy.name(),
        recording.steps.len(),
        recording.channels.len()
    );
    let Some(kind) = args.strategy else {
        let report = replay(&recording, None)?;
        if args.json {
            print(&(serde_json::to_string_pretty(&report)? + "\n"))?;
        } else {
            print(&(text + &difference_line(&report)))?;
        }
        return Ok(if report.first_difference.is_none() { Verdict::Success } else { Verdict::MissionFailed });
    };
    if kind.baseline().is_some() {
        anyhow::bail!(
            "--strategy {}: a baseline commands the defenders itself from the start; a replay hands over to policy \
             or scripted",
            kind.name()
        );
    }
    let from = args.from_step.unwrap_or(0);
    let next = load_strategy(kind, args.model.as_deref())?;
    let make = || -> Result<Box<dyn DefenderStrategy>, String> {
        let strategy = next.instance().ok_or_else(|| format!("the {} strategy decides no formation", kind.name()))?;
        Ok(strategy)
    };
    let report = replay(&recording, Some((from, kind.name(), &make)))?;

    // The mission continued in process from the recorded run's state at K.
    let recorded = load_strategy(c.strategy, c.model.as_deref())?;
    let mut plan = mission.in_process_plan(recorded);
    plan.hand_over = Some((u32::try_from(from).context("--from-step is beyond any mission")?, next.clone()));
    let mut records: Vec<StepRecord> = Vec::new();
    let run = plan.run(c.seed, |r| records.push(r.clone()))?;
    let departs = first_departure(&recording, &records, from);
    let note = format!(", {} from step {from}", kind.name());
    let written = write_mission(&plan, c.seed, &run, records, &args.out, &note)?;
    let path = args.out.join("replay.json");
    std::fs::write(&path, serde_json::to_string_pretty(&report)? + "\n")
        .with_context(|| format!("cannot write {}", path.display()))?;
    if args.json {
        print(&(serde_json::to_string_pretty(&report)? + "\n"))?;
        return Ok(verdict(run.outcome));
    }
    text += &format!("{} decides from step {from}: ", kind.name());
    text += &difference_line(&report);
    text += &match departs {
        None => format!("the in-process twin matches the recorded world up to step {from}\n"),
        Some(k) => format!(
            "warning: the in-process twin departs from the recorded world at step {k}, before step {from} (a \
             realtime run, or a fault the twin does not replay): the continued mission starts from the twin's state\n"
        ),
    };
    text += &format!("continued mission: {}", written.report);
    text += &wrote(written.files.iter().chain([&path]));
    print(&text)?;
    Ok(verdict(run.outcome))
}

fn verdict(outcome: Outcome) -> Verdict {
    if outcome == Outcome::Delivered { Verdict::Success } else { Verdict::MissionFailed }
}

/// The first step up to `until` whose recorded WorldState(k) differs from the in-process
/// `records` (a record's `step` counts the steps taken: its positions are WorldState(step)).
fn first_departure(recording: &Recording, records: &[StepRecord], until: u64) -> Option<u64> {
    for record in records.iter().take_while(|r| u64::from(r.step) <= until) {
        let k = u64::from(record.step);
        let Some(world) = recording.steps.get(&k).and_then(|s| s.world.as_ref()) else { continue };
        let Ok((defenders, attackers)) = world.robots() else { return Some(k) };
        let same = defenders.len() == record.defenders.len()
            && defenders.iter().zip(&record.defenders).all(|(a, b)| a.position == *b)
            && attackers.iter().zip(&record.attackers).all(|(a, b)| a.position == *b);
        if !same {
            return Some(k);
        }
    }
    None
}
