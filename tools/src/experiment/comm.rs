//! Table III: herding success under lossy communication, communication radius
//! r_com ∈ {4, 5, 6} m × packet loss ∈ {0.2, 0.4, 0.6, 0.8}, 100 trials per cell,
//! in process, with the runtime's per-link loss model deciding every drop.
//!
//! Every cell uses the same seeds (trial t: seed S + t), so the cells compare the same
//! starts; success means delivered.

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::Result;
use herding::world::{LinkDelivery, WorldOptions};
use herding_policy::evaluation::{OutcomeCounts, run_trials};
use herding_policy::mission::{LinkModel, MissionPlan};
use herding_services::links::LossyLinks;
use serde::Serialize;

use super::{progress_bar, write};
use crate::figures::heat_map::HeatMap;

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
pub struct CommPlan {
    /// The missions' scenario and strategy (each cell changes r_com, the loss and the start
    /// estimates).
    pub base: MissionPlan,
    /// The communication radii, m (rows).
    pub radii: Vec<f64>,
    /// The packet loss rates (columns).
    pub losses: Vec<f64>,
    /// Trials per cell.
    pub trials: usize,
    /// Seed of trial 0 in every cell.
    pub seed: u64,
    /// Worker threads.
    pub threads: usize,
    /// No progress bar.
    pub quiet: bool,
    /// θ_i(0) perturbed by ± this fraction of each parameter's range (p_c equal), so that
    /// the defenders start disagreeing and negotiation has work to do; 0: all equal.
    pub perturb: f64,
}

/// Bernoulli loss with probability `loss` on every link, seeded per mission by its seed
/// (the constellation's `--loss` model); perfect links for 0.
pub fn lossy_links(loss: f64) -> Option<LinkModel> {
    let links = move |seed: u64| -> Box<dyn LinkDelivery + Send> { Box::new(LossyLinks::bernoulli(loss, seed)) };
    (loss > 0.0).then(|| Arc::new(links) as LinkModel)
}

pub fn paper_value(radius: f64, loss: f64) -> Option<f64> {
    let r = PAPER_RADII.iter().position(|&x| (x - radius).abs() < 1e-9)?;
    let l = PAPER_LOSSES.iter().position(|&x| (x - loss).abs() < 1e-9)?;
    Some(PAPER_SUCCESS[r][l])
}

/// Runs every cell.
pub fn run(plan: &CommPlan) -> Result<Vec<CommCell>> {
    let cells: Vec<(f64, f64)> = plan.radii.iter().flat_map(|&r| plan.losses.iter().map(move |&l| (r, l))).collect();
    let bar = progress_bar((cells.len() * plan.trials) as u64, "comm", plan.quiet);
    let mut out = Vec::with_capacity(cells.len());
    for &(radius, loss) in &cells {
        let mut cell = plan.base.clone();
        cell.scenario.model.comm_radius = radius;
        cell.options =
            WorldOptions { perturb_estimates: (plan.perturb > 0.0).then_some(plan.perturb), ..plan.base.options };
        cell.links = lossy_links(loss);
        let results = run_trials(&cell, plan.seed, plan.trials, plan.threads, &|| bar.inc(1))?;
        let counts = OutcomeCounts::of(&results);
        out.push(CommCell {
            comm_radius: radius,
            loss,
            trials: counts.trials,
            delivered: counts.delivered,
            success_rate: counts.success_rate,
            success_ci95: counts.success_ci95,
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
