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
use herding::world::{StepRecord, without_negotiation};
use herding_policy::choice::Strategy;
use herding_policy::evaluation::{OutcomeCounts, run_trials};
use herding_policy::mission::MissionPlan;
use serde::Serialize;

use super::{progress_bar, write};
use crate::figures::panel_lines::PanelLines;
use crate::figures::trajectory::TrajectoryFigure;

/// One variant of the ablation: its name ("full", "no-negotiation", "no-velocity") and
/// the missions it runs.
pub struct Variant {
    /// The variant's name.
    pub name: &'static str,
    /// Its missions.
    pub plan: MissionPlan,
}

/// The three variants of `full` (the method as it is): without negotiation (the same
/// strategy, SPEC.md §9's "without negotiation"), and without velocity observation (the
/// strategy `no_velocity`).
pub fn variants(full: &MissionPlan, no_velocity: Strategy) -> Vec<Variant> {
    let mut silent = full.clone();
    without_negotiation(&mut silent.scenario, &mut silent.options);
    vec![
        Variant { name: "full", plan: full.clone() },
        Variant { name: "no-negotiation", plan: silent },
        Variant { name: "no-velocity", plan: MissionPlan { strategy: no_velocity, ..full.clone() } },
    ]
}

/// A variant's success over the trials.
#[derive(Clone, Debug, Serialize)]
pub struct VariantResult {
    /// The variant's name.
    pub variant: String,
    /// Trials.
    pub trials: u64,
    /// Delivered.
    pub delivered: u64,
    /// delivered / trials.
    pub success_rate: f64,
    /// Its Wilson interval.
    pub success_ci95: [f64; 2],
    /// Whether the shown run was surrounded (true state) at some step.
    pub shown_run_surrounded: bool,
    /// How the shown run ended.
    pub shown_run_outcome: String,
}

/// Runs the variants: the shown run with every record, then `trials` seeds each.
pub fn run(
    variants: &[Variant],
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
        let mut records = Vec::new();
        let shown = v.plan.run(shown_seed, |r| records.push(r.clone()))?;
        bar.inc(1);
        written.extend(shown_run_figures(v, shown_seed, &records, out)?);
        let runs = run_trials(&v.plan, first_seed, trials, threads, &|| bar.inc(1))?;
        for r in &runs {
            per_trial += &format!(
                "{},{},{},{},{}\n",
                v.name,
                r.seed,
                r.outcome.name(),
                r.first_surround_step.is_some(),
                r.steps
            );
        }
        let counts = OutcomeCounts::of(&runs);
        results.push(VariantResult {
            variant: v.name.to_string(),
            trials: counts.trials,
            delivered: counts.delivered,
            success_rate: counts.success_rate,
            success_ci95: counts.success_ci95,
            shown_run_surrounded: shown.world.totals.first_surround_step.is_some(),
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
fn shown_run_figures(v: &Variant, seed: u64, records: &[StepRecord], out: &Path) -> Result<Vec<PathBuf>> {
    let scenario = &v.plan.scenario;
    let dt = scenario.model.dt;
    let start = v.plan.start(seed);
    let outcome = if records.iter().any(|r| r.surrounded) { "surrounded" } else { "not surrounded" };
    let title = format!("{} (seed {seed}): {outcome}", v.name);
    let barrier = scenario.model.effective_barrier();
    let mut written = crate::figures::save(
        &TrajectoryFigure::of(title.clone(), scenario.protected, &start, records, dt, barrier),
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
        bands: Vec::new(),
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
        bands: Vec::new(),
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
