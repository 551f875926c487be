//! One Table III cell through the real constellation (`herd experiment comm
//! --constellation`): every trial is a lockstep `herd run` of separate processes over
//! shared memory, with the same seed, scenario, start estimates and per-link loss as the
//! in-process trial of [`super::comm`], so the two can be compared trial by trial.
//!
//! In lockstep the constellation runs the same stage code in the same order as the
//! World and the drop of a packet is a pure function of (seed, step, sender, receiver),
//! so agreement is expected to be exact, not only statistical.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use herding::world::WorldOptions;
use herding_policy::evaluation::{OutcomeCounts, Z_95, run_trials, wilson_interval};
use herding_policy::mission::MissionPlan;
use herding_runtime::FaultSpec;
use herding_runtime::fault::PacketLossSpec;
use herding_services::constellation::{Constellation, TimingMode};
use herding_services::launch::{launch, programs_next_to_current_exe};
use herding_services::summary::MissionReport;
use serde::Serialize;

use super::comm::lossy_links;
use super::progress_bar;

/// What to run: one cell, `trials` seeds from `seed`.
pub struct CellPlan<'a> {
    /// The scenario's name or file, as `herd run` takes it.
    pub scenario_name: &'a str,
    /// Its `--set` overrides.
    pub overrides: &'a [String],
    /// The in-process twin's missions (resolved scenario and the loaded strategy).
    pub base: &'a MissionPlan,
    /// The policy's checkpoint folder for the constellation (`None`: the shipped model).
    pub model: Option<&'a Path>,
    /// The cell's communication radius, m.
    pub comm_radius: f64,
    pub loss: f64,
    pub perturb: f64,
    pub trials: usize,
    pub seed: u64,
    /// The results folder; each trial writes its run into `trial-NNN/`.
    pub out: &'a Path,
    pub quiet: bool,
}

/// One seed, both ways.
#[derive(Clone, Debug, Serialize)]
pub struct TrialPair {
    /// The seed.
    pub seed: u64,
    /// The constellation's outcome.
    pub constellation: String,
    /// The in-process outcome.
    pub in_process: String,
    /// The constellation's steps.
    pub constellation_steps: u32,
    /// The in-process steps.
    pub in_process_steps: u32,
    /// The constellation's measured link drop rate.
    pub measured_drop_rate: f64,
    /// Restarts in the constellation.
    pub restarts: usize,
}

/// The cell, both ways.
#[derive(Clone, Debug, Serialize)]
pub struct CellComparison {
    /// The cell's r_com, m.
    pub comm_radius: f64,
    /// The cell's loss rate.
    pub loss: f64,
    /// Trials.
    pub trials: usize,
    /// Delivered by the constellation.
    pub constellation_delivered: usize,
    /// Its Wilson interval.
    pub constellation_ci95: [f64; 2],
    /// Delivered in process.
    pub in_process_delivered: usize,
    /// Trials whose outcome is the same both ways.
    pub agreeing: usize,
    /// Trials with the same outcome after the same number of steps.
    pub identical: usize,
    /// Every link decision of every trial: lost / all.
    pub measured_drop_rate: f64,
    pub pairs: Vec<TrialPair>,
}

/// The constellation of trial `seed`: the embedded default with this cell's radius,
/// loss, start-estimate perturbation and strategy.
pub fn trial_constellation(plan: &CellPlan<'_>, seed: u64) -> Result<Constellation> {
    let mut c = Constellation::default_embedded();
    c.name = format!("comm-r{}-loss{}-seed{seed}", plan.comm_radius, plan.loss);
    c.scenario = plan.scenario_name.to_string();
    c.overrides = plan.overrides.to_vec();
    c.overrides.push(format!("model.comm_radius={}", plan.comm_radius));
    c.seed = seed;
    c.strategy = plan.base.strategy.kind();
    c.model = plan.model.map(Path::to_path_buf);
    c.perturb_estimates = (plan.perturb > 0.0).then_some(plan.perturb);
    c.timing.mode = TimingMode::Lockstep;
    c.faults = vec![FaultSpec::PacketLoss(PacketLossSpec::bernoulli(plan.loss, seed))];
    c.validate("herd experiment comm --constellation")?;
    Ok(c)
}

/// Runs the cell through the constellation (one trial at a time: a constellation uses
/// every core) and in process, and compares them.
pub fn run(plan: &CellPlan<'_>) -> Result<CellComparison> {
    let mut twin = plan.base.clone();
    twin.scenario.model.comm_radius = plan.comm_radius;
    twin.options = WorldOptions { perturb_estimates: (plan.perturb > 0.0).then_some(plan.perturb), ..twin.options };
    twin.links = lossy_links(plan.loss, 0.0);
    let reference = run_trials(&twin, plan.seed, plan.trials, 1, &|| {})?;

    let bar = progress_bar(plan.trials as u64, "constellation", plan.quiet);
    let programs = programs_next_to_current_exe();
    let mut pairs = Vec::with_capacity(plan.trials);
    let (mut delivered_links, mut lost_links) = (0_u64, 0_u64);
    for (t, twin) in reference.iter().enumerate() {
        let seed = plan.seed + t as u64;
        let c = trial_constellation(plan, seed)?;
        let dir: PathBuf = plan.out.join(format!("trial-{t:03}"));
        std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let result = launch(&c, &dir, &programs).with_context(|| format!("the constellation of seed {seed} failed"))?;
        let summary = MissionReport::of_run(&c, &c.mission()?, &result);
        std::fs::write(dir.join("summary.json"), serde_json::to_string_pretty(&summary)? + "\n")
            .with_context(|| format!("cannot write {}", dir.join("summary.json").display()))?;
        let run = summary.run.as_ref().context("a run's report has its run details")?;
        delivered_links += run.links.delivered;
        lost_links += run.links.lost;
        pairs.push(TrialPair {
            seed,
            constellation: summary.mission.outcome.clone(),
            in_process: twin.outcome.name().to_string(),
            constellation_steps: summary.mission.steps,
            in_process_steps: twin.steps,
            measured_drop_rate: run.links.drop_rate,
            restarts: run.restart_count,
        });
        bar.inc(1);
    }
    bar.finish_and_clear();
    let constellation_delivered = pairs.iter().filter(|p| p.constellation == "delivered").count();
    Ok(CellComparison {
        comm_radius: plan.comm_radius,
        loss: plan.loss,
        trials: pairs.len(),
        constellation_delivered,
        constellation_ci95: wilson_interval(constellation_delivered as u64, pairs.len() as u64, Z_95),
        in_process_delivered: OutcomeCounts::of(&reference).delivered as usize,
        agreeing: pairs.iter().filter(|p| p.constellation == p.in_process).count(),
        identical: pairs
            .iter()
            .filter(|p| p.constellation == p.in_process && p.constellation_steps == p.in_process_steps)
            .count(),
        measured_drop_rate: lost_links as f64 / (delivered_links + lost_links).max(1) as f64,
        pairs,
    })
}

/// The comparison as Markdown.
pub fn markdown(c: &CellComparison, paper_percent: Option<f64>) -> String {
    let pct = |k: usize| 100.0 * k as f64 / c.trials.max(1) as f64;
    let mut s = format!(
        "| r_com {} m, loss {} | delivered | success |\n|---|---|---|\n\
         | constellation (lockstep processes) | {}/{} | {:.0} % (95 % CI {:.0}-{:.0} %) |\n\
         | in process (same seeds) | {}/{} | {:.0} % |\n",
        c.comm_radius,
        c.loss,
        c.constellation_delivered,
        c.trials,
        pct(c.constellation_delivered),
        100.0 * c.constellation_ci95[0],
        100.0 * c.constellation_ci95[1],
        c.in_process_delivered,
        c.trials,
        pct(c.in_process_delivered),
    );
    if let Some(p) = paper_percent {
        s += &format!("| paper (Table III) | | {p:.0} % |\n");
    }
    s += &format!(
        "\nSame outcome in {}/{} trials, and after the same number of steps in {}; measured drop \
         rate over every link decision {:.3}.\n",
        c.agreeing, c.trials, c.identical, c.measured_drop_rate
    );
    for p in c.pairs.iter().filter(|p| p.constellation != p.in_process || p.constellation_steps != p.in_process_steps) {
        s += &format!(
            "- seed {}: constellation {} after {} steps, in process {} after {}\n",
            p.seed, p.constellation, p.constellation_steps, p.in_process, p.in_process_steps
        );
    }
    s
}
