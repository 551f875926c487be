//! Table III: herding success under lossy communication, communication radius
//! r_com ∈ {4, 5, 6} m × packet loss ∈ {0.2, 0.4, 0.6, 0.8}, 100 trials per cell,
//! in process, with the runtime's per-link loss model deciding every drop.
//!
//! Every cell uses the same seeds (trial t: seed S + t), so the cells compare the same
//! starts; success means delivered.

use std::path::PathBuf;

use anyhow::Result;
use herding::scenario::Scenario;
use herding::world::WorldOptions;
use serde::Serialize;

use super::{MissionSpec, figures::HeatMap, parallel_map, progress_bar, run_mission, write};
use crate::stats::{Z_95, wilson_interval};

/// The paper's Table III, success rate in %, rows r_com = 4, 5, 6 m, columns loss 0.2..0.8.
pub const PAPER_RADII: [f64; 3] = [4.0, 5.0, 6.0];
pub const PAPER_LOSSES: [f64; 4] = [0.2, 0.4, 0.6, 0.8];
pub const PAPER_SUCCESS: [[f64; 4]; 3] = [[73.0, 59.0, 45.0, 43.0], [86.0, 68.0, 67.0, 56.0], [99.0, 90.0, 82.0, 61.0]];

/// One cell of the table.
#[derive(Clone, Debug, Serialize)]
pub struct CommCell {
    pub comm_radius: f64,
    pub loss: f64,
    pub trials: u64,
    pub delivered: u64,
    pub success_rate: f64,
    pub success_ci95: [f64; 2],
    /// The paper's success rate, % (None outside its grid).
    pub paper_percent: Option<f64>,
}

/// What to run.
pub struct CommPlan<'a> {
    pub scenario: &'a Scenario,
    pub radii: Vec<f64>,
    pub losses: Vec<f64>,
    pub trials: usize,
    pub seed: u64,
    pub threads: usize,
    pub strategy: &'a (dyn Fn() -> anyhow::Result<Box<dyn herding::world::DefenderStrategy + Send>> + Sync),
    pub quiet: bool,
    /// θ_i(0) perturbed by ± this fraction of each parameter's range (p_c equal), so that
    /// the defenders start disagreeing and negotiation has work to do; 0: all equal.
    pub perturb: f64,
}

pub fn paper_value(radius: f64, loss: f64) -> Option<f64> {
    let r = PAPER_RADII.iter().position(|&x| (x - radius).abs() < 1e-9)?;
    let l = PAPER_LOSSES.iter().position(|&x| (x - loss).abs() < 1e-9)?;
    Some(PAPER_SUCCESS[r][l])
}

/// Runs every cell.
pub fn run(plan: &CommPlan<'_>) -> Result<Vec<CommCell>> {
    let cells: Vec<(f64, f64)> = plan.radii.iter().flat_map(|&r| plan.losses.iter().map(move |&l| (r, l))).collect();
    let bar = progress_bar((cells.len() * plan.trials) as u64, "comm", plan.quiet);
    let mut out = Vec::with_capacity(cells.len());
    for &(radius, loss) in &cells {
        let mut scenario = plan.scenario.clone();
        scenario.model.comm_radius = radius;
        let options =
            WorldOptions { perturb_estimates: (plan.perturb > 0.0).then_some(plan.perturb), ..WorldOptions::default() };
        let spec = MissionSpec { scenario: &scenario, init: None, options, loss, strategy: plan.strategy };
        let results =
            parallel_map(plan.trials, plan.threads, &bar, |t| run_mission(&spec, plan.seed + t as u64, false))?;
        let delivered = results.iter().filter(|r| r.delivered()).count() as u64;
        let trials = results.len() as u64;
        out.push(CommCell {
            comm_radius: radius,
            loss,
            trials,
            delivered,
            success_rate: delivered as f64 / trials.max(1) as f64,
            success_ci95: wilson_interval(delivered, trials, Z_95),
            paper_percent: paper_value(radius, loss),
        });
    }
    bar.finish_and_clear();
    Ok(out)
}

/// The Markdown table: rows r_com, columns loss, "ours (paper)" in %.
pub fn markdown(cells: &[CommCell], radii: &[f64], losses: &[f64]) -> String {
    let mut s = String::from("| r_com \\ loss |");
    for l in losses {
        s += &format!(" {l} |");
    }
    s += "\n|---|";
    s += &"---|".repeat(losses.len());
    s += "\n";
    for &r in radii {
        s += &format!("| {r} m |");
        for &l in losses {
            let cell = cells.iter().find(|c| c.comm_radius == r && c.loss == l);
            s += &match cell {
                Some(c) => match c.paper_percent {
                    Some(p) => format!(" {:.0} % (paper {p:.0} %) |", 100.0 * c.success_rate),
                    None => format!(" {:.0} % |", 100.0 * c.success_rate),
                },
                None => " – |".to_string(),
            };
        }
        s += "\n";
    }
    s
}

/// The cells as CSV.
pub fn csv(cells: &[CommCell]) -> String {
    let mut s = String::from("comm_radius,loss,trials,delivered,success_rate,ci95_lo,ci95_hi,paper_percent\n");
    for c in cells {
        s += &format!(
            "{},{},{},{},{:.4},{:.4},{:.4},{}\n",
            c.comm_radius,
            c.loss,
            c.trials,
            c.delivered,
            c.success_rate,
            c.success_ci95[0],
            c.success_ci95[1],
            c.paper_percent.map_or(String::new(), |p| p.to_string())
        );
    }
    s
}

/// Writes table.md, cells.csv, cells.json and the heat map into `dir`; returns the paths.
pub fn write_results(
    dir: &std::path::Path,
    cells: &[CommCell],
    radii: &[f64],
    losses: &[f64],
    title: &str,
) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let mut paths = vec![
        write(dir, "table.md", &format!("# {title}\n\n{}", markdown(cells, radii, losses)))?,
        write(dir, "cells.csv", &csv(cells))?,
        write(dir, "cells.json", &serde_json::to_string_pretty(cells)?)?,
    ];
    let map = HeatMap {
        title: title.to_string(),
        rows: radii.iter().map(|r| format!("r_com {r} m")).collect(),
        columns: losses.iter().map(|l| format!("loss {l}")).collect(),
        values: radii
            .iter()
            .map(|&r| {
                losses
                    .iter()
                    .map(|&l| cells.iter().find(|c| c.comm_radius == r && c.loss == l).map(|c| c.success_rate))
                    .collect()
            })
            .collect(),
        annotations: radii
            .iter()
            .map(|&r| {
                losses
                    .iter()
                    .map(|&l| {
                        cells.iter().find(|c| c.comm_radius == r && c.loss == l).map_or(String::new(), |c| {
                            match c.paper_percent {
                                Some(p) => format!("{:.0}% ({p:.0}%)", 100.0 * c.success_rate),
                                None => format!("{:.0}%", 100.0 * c.success_rate),
                            }
                        })
                    })
                    .collect()
            })
            .collect(),
    };
    paths.extend(crate::figures::save(&map, dir, "heatmap")?);
    Ok(paths)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_values_are_found_on_the_grid_only() {
        assert_eq!(paper_value(5.0, 0.4), Some(68.0));
        assert_eq!(paper_value(6.0, 0.8), Some(61.0));
        assert_eq!(paper_value(5.5, 0.4), None);
    }

    #[test]
    fn markdown_puts_the_paper_beside_ours() {
        let cell = CommCell {
            comm_radius: 4.0,
            loss: 0.2,
            trials: 10,
            delivered: 8,
            success_rate: 0.8,
            success_ci95: [0.5, 0.9],
            paper_percent: Some(73.0),
        };
        let md = markdown(&[cell], &[4.0], &[0.2]);
        assert!(md.contains("| 4 m | 80 % (paper 73 %) |"), "{md}");
    }
}
