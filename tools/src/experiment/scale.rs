//! Table V: the policy beyond its training team (paper §V-E). The four scale scenarios,
//! 100 trials each, the policy with both transfers of SPEC.md §9 (`paper`,
//! `consistent`) and the scripted strategy beside it: mean steps per episode, runtime per
//! episode and per step (the whole `World::step`, and its decision part alone:
//! `World::decide`, i.e. the strategy, the negotiation, the transfer and the slots),
//! success rate with its 95 % interval, the paper's values beside; one trajectory and one
//! metrics figure per scale (the paper's Fig. 9), of the policy with the paper's transfer.
//!
//! Runtimes are compute time inside the World (no drawing, no I/O), summed over the
//! mission; trials run in parallel on the worker threads, one mission per thread.

use std::path::{Path, PathBuf};

use anyhow::Result;
use herding::formation::transfer::TransferMode;
use herding_policy::choice::Strategy;
use herding_policy::evaluation::{OutcomeCounts, TrialResult, run_trials};
use herding_policy::mission::MissionPlan;
use serde::Serialize;

use super::{draw_shown_run, progress_bar, write};
use crate::mission::load_scenario;

/// The four scale scenarios of Table V.
pub const SCALE_SCENARIOS: [&str; 4] = ["scale-15v10", "scale-30v15", "scale-40v15", "scale-50v20"];

/// One row of the paper's Table V.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PaperRow {
    pub mean_steps: f64,
    pub runtime_per_episode_s: f64,
    pub runtime_per_step_ms: f64,
    pub success_percent: f64,
}

/// The paper's row of `scenario`.
pub fn paper_row(scenario: &str) -> Option<PaperRow> {
    let row = |mean_steps, runtime_per_episode_s, runtime_per_step_ms, success_percent| PaperRow {
        mean_steps,
        runtime_per_episode_s,
        runtime_per_step_ms,
        success_percent,
    };
    match scenario {
        "scale-15v10" => Some(row(515.0, 0.760, 1.475, 99.0)),
        "scale-30v15" => Some(row(394.0, 0.892, 2.264, 97.0)),
        "scale-40v15" => Some(row(375.0, 0.447, 1.191, 99.0)),
        "scale-50v20" => Some(row(463.0, 0.501, 1.082, 97.0)),
        _ => None,
    }
}

/// Who decides, in a row.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Decider {
    /// The policy, with this transfer.
    Policy(TransferMode),
    /// The scripted strategy (with the paper's transfer).
    Scripted,
}

impl Decider {
    /// "policy (paper transfer)", "scripted".
    pub fn label(&self) -> String {
        match self {
            Decider::Policy(TransferMode::Paper) => "policy, paper transfer".into(),
            Decider::Policy(TransferMode::Consistent) => "policy, consistent transfer".into(),
            Decider::Scripted => "scripted".into(),
        }
    }

    fn transfer_override(&self) -> String {
        let mode = match self {
            Decider::Policy(TransferMode::Consistent) => "consistent",
            _ => "paper",
        };
        format!("model.transfer.mode=\"{mode}\"")
    }
}

/// One row of the table.
#[derive(Clone, Debug, Serialize)]
pub struct ScaleRow {
    pub scenario: String,
    pub defenders: usize,
    pub attackers: usize,
    pub decider: String,
    /// Trials, their outcomes and the success rate (flattened into the JSON row).
    #[serde(flatten)]
    pub outcomes: OutcomeCounts,
    /// Mean steps per episode.
    pub mean_steps: f64,
    /// Mean compute time of an episode, s.
    pub runtime_per_episode_s: f64,
    /// Mean runtime per episode / mean steps (the paper's definition), ms.
    pub runtime_per_step_ms: f64,
    /// The same for the decision part of the step alone, ms.
    pub decision_per_step_ms: f64,
    /// The paper's row (for the policy with the paper's transfer only).
    pub paper: Option<PaperRow>,
}

/// What to run.
pub struct ScalePlan<'a> {
    pub scenarios: Vec<String>,
    /// The user's overrides, applied to every scenario before the row's.
    pub overrides: &'a [String],
    /// The policy (its model) and whether the scripted rows are run too.
    pub policy: Strategy,
    pub deciders: Vec<Decider>,
    pub trials: usize,
    pub seed: u64,
    pub threads: usize,
    pub quiet: bool,
    /// The seed of the run drawn per scale.
    pub shown_seed: u64,
}

/// The row of `results`.
fn row_of(scenario: &str, defenders: usize, attackers: usize, decider: Decider, results: &[TrialResult]) -> ScaleRow {
    let counts = OutcomeCounts::of(results);
    let n = results.len().max(1) as f64;
    let mean_steps = results.iter().map(|r| f64::from(r.steps)).sum::<f64>() / n;
    let episode_s = results.iter().map(|r| r.stepping.as_secs_f64()).sum::<f64>() / n;
    let deciding_s = results.iter().map(|r| r.deciding.as_secs_f64()).sum::<f64>() / n;
    let per_step = |s: f64| if mean_steps > 0.0 { 1e3 * s / mean_steps } else { 0.0 };
    ScaleRow {
        scenario: scenario.to_string(),
        defenders,
        attackers,
        decider: decider.label(),
        outcomes: counts,
        mean_steps,
        runtime_per_episode_s: episode_s,
        runtime_per_step_ms: per_step(episode_s),
        decision_per_step_ms: per_step(deciding_s),
        paper: (decider == Decider::Policy(TransferMode::Paper)).then(|| paper_row(scenario)).flatten(),
    }
}

/// Runs every row and draws the shown run of each scale into `dir`; returns the rows and
/// the figures written.
pub fn run(plan: &ScalePlan<'_>, dir: &Path) -> Result<(Vec<ScaleRow>, Vec<PathBuf>)> {
    std::fs::create_dir_all(dir)?;
    let total = plan.scenarios.len() * plan.deciders.len() * plan.trials;
    let bar = progress_bar(total as u64, "scale", plan.quiet);
    let mut rows = Vec::new();
    let mut figures = Vec::new();
    for name in &plan.scenarios {
        for &decider in &plan.deciders {
            let mut overrides = plan.overrides.to_vec();
            overrides.push(decider.transfer_override());
            let scenario = load_scenario(name, &overrides)?;
            let (defenders, attackers) = (scenario.defender_count, scenario.attacker_count);
            let strategy = match decider {
                Decider::Policy(_) => plan.policy.clone(),
                Decider::Scripted => Strategy::Scripted,
            };
            let missions = MissionPlan::new(scenario, strategy);
            let results = run_trials(&missions, plan.seed, plan.trials, plan.threads, &|| bar.inc(1))?;
            rows.push(row_of(name, defenders, attackers, decider, &results));
            if decider == Decider::Policy(TransferMode::Paper) {
                // Fig. 9.
                figures.extend(draw_shown_run(&missions, name, plan.shown_seed, dir)?);
            }
        }
    }
    bar.finish_and_clear();
    Ok((rows, figures))
}

/// The Markdown table, the paper's row under each of ours with the paper's transfer.
pub fn markdown(rows: &[ScaleRow]) -> String {
    let mut s = String::from(
        "| scale | strategy | steps per episode | runtime per episode | runtime per step (decision part) | success (95 % CI) |\n|---|---|---|---|---|---|\n",
    );
    for r in rows {
        s += &format!(
            "| {} + {} | {} | {:.0} | {:.3} s | {:.3} ms ({:.3} ms) | {:.0} % ({:.0}-{:.0} %) |\n",
            r.defenders,
            r.attackers,
            r.decider,
            r.mean_steps,
            r.runtime_per_episode_s,
            r.runtime_per_step_ms,
            r.decision_per_step_ms,
            100.0 * r.outcomes.success_rate,
            100.0 * r.outcomes.success_ci95[0],
            100.0 * r.outcomes.success_ci95[1]
        );
        if let Some(p) = r.paper {
            s += &format!(
                "| {} + {} | paper | {:.0} | {:.3} s | {:.3} ms | {:.0} % |\n",
                r.defenders,
                r.attackers,
                p.mean_steps,
                p.runtime_per_episode_s,
                p.runtime_per_step_ms,
                p.success_percent
            );
        }
    }
    s
}

/// The rows as CSV.
pub fn csv(rows: &[ScaleRow]) -> String {
    let mut s = format!(
        "scenario,defenders,attackers,strategy,{},mean_steps,runtime_per_episode_s,runtime_per_step_ms,decision_per_step_ms,paper_success_percent\n",
        OutcomeCounts::CSV_COLUMNS
    );
    for r in rows {
        s += &format!(
            "{},{},{},{},{},{:.1},{:.5},{:.5},{:.5},{}\n",
            r.scenario,
            r.defenders,
            r.attackers,
            r.decider,
            r.outcomes.csv_fields(),
            r.mean_steps,
            r.runtime_per_episode_s,
            r.runtime_per_step_ms,
            r.decision_per_step_ms,
            r.paper.map_or(String::new(), |p| p.success_percent.to_string())
        );
    }
    s
}

/// Writes table.md, rows.csv and rows.json into `dir`; returns the paths.
pub fn write_results(dir: &Path, rows: &[ScaleRow], title: &str) -> Result<Vec<PathBuf>> {
    Ok(vec![
        write(dir, "table.md", &format!("# {title}\n\n{}", markdown(rows)))?,
        write(dir, "rows.csv", &csv(rows))?,
        write(dir, "rows.json", &serde_json::to_string_pretty(rows)?)?,
    ])
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    fn trial(seed: u64, outcome: herding::Outcome, steps: u32) -> TrialResult {
        TrialResult {
            seed,
            outcome,
            steps,
            defending_steps: steps,
            init: herding::InitKind::Front,
            first_surround_step: None,
            min_defender_distance: 1.0,
            barrier_crossings: 0,
            attacker_params: herding::attackers::AttackerParams::fixed(),
            stepping: Duration::from_micros(200 * u64::from(steps)),
            deciding: Duration::from_micros(50 * u64::from(steps)),
        }
    }

    #[test]
    fn a_row_takes_the_papers_definition_of_runtime_per_step() {
        let results = [trial(0, herding::Outcome::Delivered, 400), trial(1, herding::Outcome::Breach, 200)];
        let row = row_of("scale-50v20", 50, 20, Decider::Policy(TransferMode::Paper), &results);
        assert_eq!((row.outcomes.trials, row.outcomes.delivered, row.outcomes.breach), (2, 1, 1));
        assert!((row.mean_steps - 300.0).abs() < 1e-9);
        assert!((row.runtime_per_episode_s - 0.06).abs() < 1e-9);
        assert!((row.runtime_per_step_ms - 0.2).abs() < 1e-9);
        assert!((row.decision_per_step_ms - 0.05).abs() < 1e-9);
        assert_eq!(row.paper.map(|p| p.success_percent), Some(97.0));
        let md = markdown(&[row]);
        assert!(md.contains("| 50 + 20 | policy, paper transfer | 300 | 0.060 s | 0.200 ms (0.050 ms) | 50 %"), "{md}");
        assert!(md.contains("| 50 + 20 | paper | 463 | 0.501 s | 1.082 ms | 97 % |"), "{md}");
        let scripted = row_of("scale-50v20", 50, 20, Decider::Scripted, &results);
        assert!(scripted.paper.is_none(), "the paper's row goes beside the policy only");
    }
}
