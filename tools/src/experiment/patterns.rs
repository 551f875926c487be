//! The attack patterns and the lab scenes (paper §V-F and §VI, Figs. 10 and 11): each scene
//! (a split team's, pattern-two's, through `MissionPlan::run_split`; sequential swarms,
//! pattern-seq's, through `MissionPlan::run_sequential`)
//! 50 trials of the chosen strategy, the success rate with its 95 % interval against the
//! issue's target (0.90 for a pattern, 0.95 for a lab scene), and one shown run per scene,
//! a trajectory and a metrics figure; a lab scene's figures are drawn in the lab's metres
//! and seconds (SPEC.md §10), its table row in simulation steps.

use std::path::{Path, PathBuf};

use anyhow::Result;
use herding::scenario::SwarmArrival;
use herding_policy::choice::Strategy;
use herding_policy::evaluation::{OutcomeCounts, run_trials_of_any_arrival};
use herding_policy::mission::MissionPlan;
use serde::Serialize;

use super::{draw_shown_run, progress_bar, write};
use crate::figures;
use crate::mission::load_scenario;
use crate::several_swarms;

/// The scenes, in the paper's order: the attack patterns, then the lab scenes.
pub const PATTERN_SCENES: [&str; 5] = ["pattern-v", "pattern-two", "pattern-seq", "lab-6v2", "lab-7v3"];

/// The least success rate each kind of scene is held to (issue 15).
pub fn target_of(scene: &str) -> f64 {
    if scene.starts_with("lab-") { 0.95 } else { 0.90 }
}

/// One row of the table.
#[derive(Clone, Debug, Serialize)]
pub struct PatternRow {
    pub scene: String,
    pub defenders: usize,
    pub attackers: usize,
    /// "double-integrator" or "unicycle".
    pub plant: String,
    /// Trials, their outcomes and the success rate (flattened into the JSON row).
    #[serde(flatten)]
    pub outcomes: OutcomeCounts,
    /// Mean steps per mission (simulation steps: 0.1 s, or a lab's 1/15 s period).
    pub mean_steps: f64,
    /// Mean mission length in the scene's own seconds (lab seconds for a lab scene).
    pub mean_duration_s: f64,
    pub target: f64,
}

/// What to run.
pub struct PatternsPlan<'a> {
    pub scenes: Vec<String>,
    pub overrides: &'a [String],
    pub strategy: Strategy,
    pub trials: usize,
    pub seed: u64,
    pub threads: usize,
    pub quiet: bool,
    pub shown_seed: u64,
}

/// Runs every scene and draws its shown run into `dir`; returns the rows and the figures.
pub fn run(plan: &PatternsPlan<'_>, dir: &Path) -> Result<(Vec<PatternRow>, Vec<PathBuf>)> {
    std::fs::create_dir_all(dir)?;
    let bar = progress_bar((plan.scenes.len() * plan.trials) as u64, "patterns", plan.quiet);
    let mut rows = Vec::new();
    let mut written = Vec::new();
    for name in &plan.scenes {
        let scenario = load_scenario(name, plan.overrides)?;
        let missions = MissionPlan::new(scenario, plan.strategy.clone());
        let (n, m) = (missions.scenario.defender_count, missions.scenario.attacker_count);
        missions.strategy.check_team(n, m).map_err(|e| anyhow::anyhow!("{name}: {e}"))?;
        let results = run_trials_of_any_arrival(&missions, plan.seed, plan.trials, plan.threads, &|| bar.inc(1))?;
        let counts = OutcomeCounts::of(&results);
        let n = results.len().max(1) as f64;
        let mean_steps = results.iter().map(|r| f64::from(r.steps)).sum::<f64>() / n;
        let scenario = &missions.scenario;
        let seconds = mean_steps * scenario.model.dt;
        rows.push(PatternRow {
            scene: name.clone(),
            defenders: scenario.defender_count,
            attackers: scenario.attacker_count,
            plant: scenario.plant.name().to_string(),
            outcomes: counts,
            mean_steps,
            mean_duration_s: scenario.lab.map_or(seconds, |lab| lab.seconds_in_lab(seconds)),
            target: target_of(name),
        });
        // Fig. 10 for a pattern, Fig. 11 (in the lab's metres and seconds) for a lab scene.
        written.extend(match missions.scenario.start.arrival() {
            SwarmArrival::Single => draw_shown_run(&missions, name, plan.shown_seed, dir)?,
            SwarmArrival::OneAfterAnother | SwarmArrival::AtOnce => {
                draw_several_swarms_run(&missions, name, plan.shown_seed, dir)?
            }
        });
    }
    bar.finish_and_clear();
    Ok((rows, written))
}

/// The figures of the shown run of a scene of several swarms (Fig. 10 (b) and (c)).
fn draw_several_swarms_run(missions: &MissionPlan, name: &str, seed: u64, dir: &Path) -> Result<Vec<PathBuf>> {
    let run = several_swarms::run(missions, seed)?;
    let mut written = figures::save(&run.trajectory, dir, &format!("{name}-trajectory"))?;
    written.extend(figures::save(&run.metrics, dir, &format!("{name}-metrics"))?);
    Ok(written)
}

/// The Markdown table.
pub fn markdown(rows: &[PatternRow]) -> String {
    let mut s = String::from(
        "| scene | team | plant | delivered | success (95 % CI) | target | breach | timeout | mean steps | mean length |\n|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let met = if r.outcomes.success_rate >= r.target { "met" } else { "not met" };
        s += &format!(
            "| {} | {} + {} | {} | {}/{} | {:.0} % ({:.0}-{:.0} %) | ≥ {:.0} % ({met}) | {} | {} | {:.0} | {:.1} s |\n",
            r.scene,
            r.defenders,
            r.attackers,
            r.plant,
            r.outcomes.delivered,
            r.outcomes.trials,
            100.0 * r.outcomes.success_rate,
            100.0 * r.outcomes.success_ci95[0],
            100.0 * r.outcomes.success_ci95[1],
            100.0 * r.target,
            r.outcomes.breach,
            r.outcomes.timeout,
            r.mean_steps,
            r.mean_duration_s
        );
    }
    s
}

/// Writes table.md and rows.json into `dir`; returns the paths.
pub fn write_results(dir: &Path, rows: &[PatternRow], title: &str) -> Result<Vec<PathBuf>> {
    Ok(vec![
        write(dir, "table.md", &format!("# {title}\n\n{}", markdown(rows)))?,
        write(dir, "rows.json", &serde_json::to_string_pretty(rows)?)?,
    ])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_lab_scene_is_held_to_95_percent_and_a_pattern_to_90() {
        assert_eq!(target_of("lab-6v2"), 0.95);
        assert_eq!(target_of("pattern-v"), 0.90);
        let row = PatternRow {
            scene: "lab-7v3".into(),
            defenders: 7,
            attackers: 3,
            plant: "unicycle".into(),
            outcomes: OutcomeCounts {
                trials: 50,
                delivered: 43,
                surrounded: 0,
                breach: 6,
                timeout: 1,
                success_rate: 0.86,
                success_ci95: [0.74, 0.93],
            },
            mean_steps: 939.0,
            mean_duration_s: 62.6,
            target: 0.95,
        };
        let md = markdown(&[row]);
        assert!(
            md.contains(
                "| lab-7v3 | 7 + 3 | unicycle | 43/50 | 86 % (74-93 %) | ≥ 95 % (not met) | 6 | 1 | 939 | 62.6 s |"
            ),
            "{md}"
        );
    }
}
