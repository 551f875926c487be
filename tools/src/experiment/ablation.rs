//! Fig. 7: the full method against two ablations from identical starts (paper §V-C):
//! - full: the policy with negotiation (c_θ = 1);
//! - without negotiation: c_θ = 0, p_c estimates equal at the start and the other
//!   components perturbed by ±10 % of their ranges (SPEC.md §9);
//! - without velocity observation: the policy with (|v_rel|, cos, sin) fixed to
//!   (v_a + v_d, 1, 0) (SPEC.md §8).
//!
//! For one shown seed each variant's trajectory, the five parameters per defender and
//! the consensus error D_σ over time; over `trials` seeds each variant's success rate.

use std::path::{Path, PathBuf};

use anyhow::Result;
use herding::scenario::{InitKind, Scenario};
use herding::world::{DefenderStrategy, START_STREAM, StepRecord, WorldOptions, mission_rng};
use serde::Serialize;

use super::figures::PanelLines;
use super::{MissionSpec, parallel_map, progress_bar, run_mission, write};
use crate::figures::trajectory::TrajectoryFigure;
use crate::stats::{Z_95, wilson_interval};

/// A strategy factory.
pub type StrategyFactory<'a> = &'a (dyn Fn() -> Result<Box<dyn DefenderStrategy + Send>> + Sync);

/// One variant of the ablation.
pub struct Variant<'a> {
    /// "full", "no-negotiation", "no-velocity".
    pub name: &'static str,
    pub scenario: Scenario,
    pub options: WorldOptions,
    pub strategy: StrategyFactory<'a>,
}

/// The three variants of a scenario: `full` and `no_velocity` are the strategy factories
/// of the policy with and without velocity observation.
pub fn variants<'a>(
    scenario: &Scenario,
    full: StrategyFactory<'a>,
    no_velocity: StrategyFactory<'a>,
) -> Vec<Variant<'a>> {
    let mut silent = scenario.clone();
    silent.model.negotiation.gain = 0.0;
    vec![
        Variant { name: "full", scenario: scenario.clone(), options: WorldOptions::default(), strategy: full },
        Variant {
            name: "no-negotiation",
            scenario: silent,
            options: WorldOptions { perturb_estimates: Some(0.1), ..WorldOptions::default() },
            strategy: full,
        },
        Variant {
            name: "no-velocity",
            scenario: scenario.clone(),
            options: WorldOptions::default(),
            strategy: no_velocity,
        },
    ]
}

/// A variant's success over the trials.
#[derive(Clone, Debug, Serialize)]
pub struct VariantResult {
    pub variant: String,
    pub trials: u64,
    pub delivered: u64,
    pub success_rate: f64,
    pub success_ci95: [f64; 2],
    /// Whether the shown run was surrounded (true state) at some step.
    pub shown_run_surrounded: bool,
    pub shown_run_outcome: String,
}

/// Runs the variants: the shown run with every record, then `trials` seeds each.
pub fn run(
    variants: &[Variant<'_>],
    init: Option<InitKind>,
    shown_seed: u64,
    first_seed: u64,
    trials: usize,
    threads: usize,
    out: &Path,
    quiet: bool,
) -> Result<(Vec<VariantResult>, Vec<PathBuf>)> {
    std::fs::create_dir_all(out)?;
    let bar = progress_bar((variants.len() * (trials + 1)) as u64, "ablation", quiet);
    let mut results = Vec::new();
    let mut written = Vec::new();
    let mut per_trial = String::from("variant,seed,outcome,surrounded,steps\n");
    for v in variants {
        let spec = MissionSpec { scenario: &v.scenario, init, options: v.options, loss: 0.0, strategy: v.strategy };
        let shown = run_mission(&spec, shown_seed, true)?;
        bar.inc(1);
        written.extend(shown_run_figures(v, init, shown_seed, &shown.records, out)?);
        let runs = parallel_map(trials, threads, &bar, |t| run_mission(&spec, first_seed + t as u64, false))?;
        for (t, r) in runs.iter().enumerate() {
            per_trial += &format!(
                "{},{},{},{},{}\n",
                v.name,
                first_seed + t as u64,
                r.outcome.name(),
                r.first_surround_step.is_some(),
                r.steps
            );
        }
        let delivered = runs.iter().filter(|r| r.delivered()).count() as u64;
        let n = runs.len() as u64;
        results.push(VariantResult {
            variant: v.name.to_string(),
            trials: n,
            delivered,
            success_rate: delivered as f64 / n.max(1) as f64,
            success_ci95: wilson_interval(delivered, n, Z_95),
            shown_run_surrounded: shown.first_surround_step.is_some(),
            shown_run_outcome: shown.outcome.name().to_string(),
        });
    }
    bar.finish_and_clear();
    written.push(write(out, "table.md", &markdown(&results, shown_seed))?);
    written.push(write(out, "variants.json", &serde_json::to_string_pretty(&results)?)?);
    let mut csv = String::from("variant,trials,delivered,success_rate,ci95_lo,ci95_hi,shown_run_outcome\n");
    for r in &results {
        csv += &format!(
            "{},{},{},{:.4},{:.4},{:.4},{}\n",
            r.variant, r.trials, r.delivered, r.success_rate, r.success_ci95[0], r.success_ci95[1], r.shown_run_outcome
        );
    }
    written.push(write(out, "variants.csv", &csv)?);
    written.push(write(out, "trials.csv", &per_trial)?);
    Ok((results, written))
}

/// The trajectory, parameter-evolution and consensus-error figures of the shown run.
fn shown_run_figures(
    v: &Variant<'_>,
    init: Option<InitKind>,
    seed: u64,
    records: &[StepRecord],
    out: &Path,
) -> Result<Vec<PathBuf>> {
    let dt = v.scenario.model.dt;
    let start = v.scenario.sample_start(&mut mission_rng(seed, START_STREAM), init, None);
    let outcome = if records.iter().any(|r| r.surrounded) { "surrounded" } else { "not surrounded" };
    let title = format!("{} (seed {seed}): {outcome}", v.name);
    let barrier = v.scenario.model.effective_barrier();
    let mut written = crate::figures::save(
        &TrajectoryFigure::of(title.clone(), v.scenario.protected, &start, records, dt, barrier),
        out,
        &format!("trajectory-{}", v.name),
    )?;
    let times: Vec<f64> = records.iter().map(|r| r.step as f64 * dt).collect();
    let n = start.defenders.len();
    let names = ["p_c x [m]", "p_c y [m]", "phi [rad]", "zeta [m]", "beta [rad]"];
    let parameters = PanelLines {
        title: format!("{}: formation parameters per defender", v.name),
        times: times.clone(),
        panels: (0..5)
            .map(|p| {
                (
                    names[p].to_string(),
                    (0..n).map(|i| records.iter().map(|r| r.estimates[i].to_array()[p]).collect()).collect(),
                )
            })
            .collect(),
        line_names: Vec::new(),
        x_desc: "time [s]".into(),
    };
    written.extend(crate::figures::save(&parameters, out, &format!("parameters-{}", v.name))?);
    let consensus = PanelLines {
        title: format!("{}: consensus error D_sigma", v.name),
        times,
        panels: (0..5)
            .map(|p| (format!("D_sigma {}", names[p]), vec![records.iter().map(|r| r.consensus_error[p]).collect()]))
            .collect(),
        line_names: Vec::new(),
        x_desc: "time [s]".into(),
    };
    written.extend(crate::figures::save(&consensus, out, &format!("consensus-{}", v.name))?);
    Ok(written)
}

/// The Markdown table of the variants.
pub fn markdown(results: &[VariantResult], shown_seed: u64) -> String {
    let mut s = format!(
        "| variant | success over trials | 95 % interval | shown run (seed {shown_seed}) |\n|---|---|---|---|\n"
    );
    for r in results {
        s += &format!(
            "| {} | {}/{} = {:.0} % | [{:.0} %, {:.0} %] | {} |\n",
            r.variant,
            r.delivered,
            r.trials,
            100.0 * r.success_rate,
            100.0 * r.success_ci95[0],
            100.0 * r.success_ci95[1],
            if r.shown_run_surrounded {
                format!("surrounded, {}", r.shown_run_outcome)
            } else {
                format!("not surrounded, {}", r.shown_run_outcome)
            }
        );
    }
    s
}
