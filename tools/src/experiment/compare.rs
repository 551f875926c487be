//! Fig. 8: the formation method against the three baselines (`herding-baselines`) under
//! condition 1 (inferior attackers, `compare-c1`) and condition 2 (superior attackers,
//! `compare-c2`), 9 + 3, the paper's protocol: the baselines read the true attacker states,
//! ours the noisy estimates (notes/baselines.md §1).
//!
//! Success: a baseline succeeds when the swarm centre reaches the safe area (D_S = 0)
//! while it guides, without a breach (the paper's criterion); ours must also hold the
//! swarm surrounded by its one closed loop when it gets there (our `delivered`, stricter).
//!
//! For each condition and method: the success rate with its Wilson interval over the
//! trials, the mean and 10-90 % band of D_S and D_P over time (a finished mission holds
//! its last value), the decision time per step, and one shown run's trajectory and
//! metrics (the panels of Fig. 8).

use std::path::{Path, PathBuf};

use anyhow::Result;
use herding::world::StepRecord;
use herding_policy::evaluation::{OutcomeCounts, parallel_map};
use herding_policy::mission::MissionPlan;
use serde::Serialize;

use super::{progress_bar, write};
use crate::figures::metrics::MetricsFigure;
use crate::figures::panel_lines::PanelLines;
use crate::figures::trajectory::TrajectoryFigure;

/// The two conditions: (label, scenario).
pub const CONDITIONS: [(&str, &str); 2] = [("condition 1", "compare-c1"), ("condition 2", "compare-c2")];

/// One method's missions under one condition.
pub struct Cell {
    /// The condition's label ("condition 1").
    pub condition: String,
    /// The method's name ("policy", "voronoi", ...).
    pub method: String,
    /// Its missions.
    pub plan: MissionPlan,
}

/// One mission, reduced to what the comparison shows.
struct Trial {
    seed: u64,
    outcome: herding::Outcome,
    steps: u32,
    deciding_us: f64,
    distance_to_safe: Vec<f64>,
    distance_to_protected: Vec<f64>,
}

/// A cell's results.
#[derive(Clone, Debug, Serialize)]
pub struct CellResult {
    /// The condition's label.
    pub condition: String,
    /// The scenario it ran.
    pub scenario: String,
    /// The method.
    pub method: String,
    /// How its trials ended, the success rate (delivered / trials) and its Wilson interval.
    #[serde(flatten)]
    pub counts: OutcomeCounts,
    /// Mean steps per mission.
    pub mean_steps: f64,
    /// Mean decision time per step, µs (the strategy's part of a step).
    pub decision_us_per_step: f64,
    /// How the shown run ended.
    pub shown_run_outcome: String,
    /// D_S and D_P over time: mean, 10 % and 90 % per step (metres), for the figure.
    #[serde(skip)]
    pub distances: [[Vec<f64>; 3]; 2],
}

/// Runs every cell: the shown run (figures), then `trials` seeds.
pub fn run(
    cells: &[Cell],
    shown_seed: u64,
    first_seed: u64,
    trials: usize,
    threads: usize,
    out: &Path,
    quiet: bool,
) -> Result<(Vec<CellResult>, Vec<PathBuf>)> {
    std::fs::create_dir_all(out)?;
    let bar = progress_bar((cells.len() * (trials + 1)) as u64, "compare", quiet);
    let mut results = Vec::new();
    let mut written = Vec::new();
    let mut per_trial = String::from("condition,method,seed,outcome,steps,decision_us_per_step\n");
    for cell in cells {
        let mut records = Vec::new();
        let shown = cell.plan.run(shown_seed, |r| records.push(r.clone()))?;
        bar.inc(1);
        written.extend(shown_run_figures(cell, shown_seed, &records, shown.outcome.name(), out)?);
        let runs = parallel_map(trials, threads, |index| {
            let seed = first_seed.wrapping_add(index as u64);
            let (mut ds, mut dp) = (Vec::new(), Vec::new());
            let run = cell.plan.run(seed, |r: &StepRecord| {
                ds.push(r.distance_to_safe);
                dp.push(r.distance_to_protected);
            })?;
            bar.inc(1);
            let steps = run.world.step;
            Ok(Trial {
                seed,
                outcome: run.outcome,
                steps,
                deciding_us: run.deciding.as_secs_f64() * 1e6 / f64::from(steps.max(1)),
                distance_to_safe: ds,
                distance_to_protected: dp,
            })
        })?;
        for t in &runs {
            per_trial += &format!(
                "{},{},{},{},{},{:.1}\n",
                cell.condition,
                cell.method,
                t.seed,
                t.outcome.name(),
                t.steps,
                t.deciding_us
            );
        }
        results.push(summarise(cell, &runs, shown.outcome.name()));
    }
    bar.finish_and_clear();
    let dt = cells.first().map_or(0.1, |c| c.plan.scenario.model.dt);
    written.extend(distance_figures(&results, dt, out)?);
    written.push(write(out, "table.md", &markdown(&results))?);
    written.push(write(out, "cells.json", &serde_json::to_string_pretty(&results)?)?);
    let mut csv = format!("condition,scenario,method,{},mean_steps,decision_us_per_step\n", OutcomeCounts::CSV_COLUMNS);
    for r in &results {
        csv += &format!(
            "{},{},{},{},{:.1},{:.1}\n",
            r.condition,
            r.scenario,
            r.method,
            r.counts.csv_fields(),
            r.mean_steps,
            r.decision_us_per_step
        );
    }
    written.push(write(out, "cells.csv", &csv)?);
    written.push(write(out, "trials.csv", &per_trial)?);
    Ok((results, written))
}

/// The counts, interval, mean steps, decision time and distance bands of a cell.
fn summarise(cell: &Cell, runs: &[Trial], shown_outcome: &str) -> CellResult {
    let n = runs.len() as u64;
    let total_steps: u64 = runs.iter().map(|t| u64::from(t.steps)).sum();
    let decision = if total_steps == 0 {
        0.0
    } else {
        runs.iter().map(|t| t.deciding_us * f64::from(t.steps)).sum::<f64>() / total_steps as f64
    };
    let bands = |series: &dyn Fn(&Trial) -> &Vec<f64>| held_bands(&runs.iter().map(series).collect::<Vec<_>>());
    CellResult {
        condition: cell.condition.clone(),
        scenario: cell.plan.scenario.name.clone(),
        method: cell.method.clone(),
        counts: OutcomeCounts::of_outcomes(runs.iter().map(|t| t.outcome)),
        mean_steps: if n == 0 { 0.0 } else { total_steps as f64 / n as f64 },
        decision_us_per_step: decision,
        shown_run_outcome: shown_outcome.to_string(),
        distances: [bands(&|t| &t.distance_to_safe), bands(&|t| &t.distance_to_protected)],
    }
}

/// Mean, 10 % and 90 % of the series at every step up to the longest; a series that ended
/// holds its last value.
pub fn held_bands(series: &[&Vec<f64>]) -> [Vec<f64>; 3] {
    let len = series.iter().map(|s| s.len()).max().unwrap_or(0);
    let mut bands = [Vec::with_capacity(len), Vec::with_capacity(len), Vec::with_capacity(len)];
    for k in 0..len {
        let mut values: Vec<f64> = series.iter().filter_map(|s| s.get(k).or_else(|| s.last()).copied()).collect();
        values.sort_by(f64::total_cmp);
        let quantile = |q: f64| values[((values.len() - 1) as f64 * q).round() as usize];
        bands[0].push(values.iter().sum::<f64>() / values.len() as f64);
        bands[1].push(quantile(0.1));
        bands[2].push(quantile(0.9));
    }
    bands
}

/// The trajectory and metrics panels of a cell's shown run (Fig. 8 (a)-(d)).
fn shown_run_figures(cell: &Cell, seed: u64, records: &[StepRecord], ended: &str, out: &Path) -> Result<Vec<PathBuf>> {
    let scenario = &cell.plan.scenario;
    let dt = scenario.model.dt;
    let start = cell.plan.start(seed);
    let title = format!("{} {}, {} (seed {seed}): {ended}", cell.method, scenario.name, cell.condition);
    let stem = format!("{}-{}", scenario.name, cell.method);
    let barrier = scenario.model.effective_barrier();
    let mut written = crate::figures::save(
        &TrajectoryFigure::of(title.clone(), scenario.protected, &start, records, dt, barrier),
        out,
        &format!("trajectory-{stem}"),
    )?;
    written.extend(crate::figures::save(&MetricsFigure::of(title, records, dt), out, &format!("metrics-{stem}"))?);
    Ok(written)
}

/// D_S and D_P over time per condition, one line per method with its 10-90 % band.
fn distance_figures(results: &[CellResult], dt: f64, out: &Path) -> Result<Vec<PathBuf>> {
    let mut written = Vec::new();
    let mut conditions: Vec<&str> = results.iter().map(|r| r.condition.as_str()).collect();
    conditions.dedup();
    for condition in conditions {
        let cells: Vec<&CellResult> = results.iter().filter(|r| r.condition == condition).collect();
        let len = cells.iter().map(|c| c.distances[0][0].len()).max().unwrap_or(0);
        let pad = |v: &Vec<f64>| {
            let mut v = v.clone();
            let last = v.last().copied().unwrap_or(0.0);
            v.resize(len, last);
            v
        };
        let panel = |p: usize, name: &str| (name.to_string(), cells.iter().map(|c| pad(&c.distances[p][0])).collect());
        let band = |p: usize| cells.iter().map(|c| Some((pad(&c.distances[p][1]), pad(&c.distances[p][2])))).collect();
        let figure = PanelLines {
            title: format!("{condition}: D_S and D_P over time (mean, 10-90 % band over the trials)"),
            times: (0..len).map(|k| (k + 1) as f64 * dt).collect(),
            panels: vec![panel(0, "D_S [m]"), panel(1, "D_P [m]")],
            bands: vec![band(0), band(1)],
            line_names: cells.iter().map(|c| c.method.clone()).collect(),
            x_desc: "time [s]".into(),
        };
        let stem = format!("distances-{}", cells.first().map_or("none", |c| c.scenario.as_str()));
        written.extend(crate::figures::save(&figure, out, &stem)?);
    }
    Ok(written)
}

/// The Markdown table: one row per method, one column per condition.
pub fn markdown(results: &[CellResult]) -> String {
    let mut methods: Vec<&str> = Vec::new();
    for r in results {
        if !methods.contains(&r.method.as_str()) {
            methods.push(&r.method);
        }
    }
    let mut s = String::from(
        "| method | condition 1 (v_a 1.5 m/s, u_a 10 m/s²) | condition 2 (v_a 2.5 m/s, u_a 20 m/s²) | decision µs/step (c1, c2) |\n|---|---|---|---|\n",
    );
    for method in methods {
        let cell = |c: &str| results.iter().find(|r| r.method == method && r.condition == c);
        let rate = |r: Option<&CellResult>| {
            r.map_or("–".to_string(), |r| {
                format!(
                    "{}/{} = {:.0} % [{:.0}, {:.0}] (breach {}, time-out {})",
                    r.counts.delivered,
                    r.counts.trials,
                    100.0 * r.counts.success_rate,
                    100.0 * r.counts.success_ci95[0],
                    100.0 * r.counts.success_ci95[1],
                    r.counts.breach,
                    r.counts.timeout
                )
            })
        };
        let (c1, c2) = (cell(CONDITIONS[0].0), cell(CONDITIONS[1].0));
        let time = |r: Option<&CellResult>| r.map_or("–".to_string(), |r| format!("{:.0}", r.decision_us_per_step));
        s += &format!("| {method} | {} | {} | {}, {} |\n", rate(c1), rate(c2), time(c1), time(c2));
    }
    s += "\nPaper (Fig. 8 (e), 15 trials per condition): every method succeeds often in condition 1, the MPC best \
          of the baselines; in condition 2 every baseline fails and the formation method succeeds.\n";
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bands_hold_a_finished_series_at_its_last_value() {
        let (short, long) = (vec![4.0, 2.0], vec![8.0, 6.0, 4.0, 2.0]);
        let [mean, low, high] = held_bands(&[&short, &long]);
        assert_eq!(mean, vec![6.0, 4.0, 3.0, 2.0], "the short one holds 2 after its end");
        assert_eq!(low.len(), 4);
        assert!(low.iter().zip(&high).all(|(l, h)| l <= h));
        assert_eq!((low[0], high[0]), (4.0, 8.0));
    }
}
