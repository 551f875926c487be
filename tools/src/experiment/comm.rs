//! Table III: herding success under lossy communication, communication radius
//! r_com ∈ {4, 5, 6} m × packet loss ∈ {0.2, 0.4, 0.6, 0.8}, 100 trials per cell,
//! in process, with the runtime's per-link loss model deciding every drop.
//!
//! Every cell uses the same seeds (trial t: seed S + t), so the cells compare the same
//! starts; success means delivered. Beside the paper's rows (only the estimates between
//! defenders are lost), rows where the radio loses the navigation broadcast too, per
//! defender and at the same rate: a defender that misses it predicts it from the last one
//! it heard (issue 19.2).

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::Result;
use herding::world::{LinkDelivery, WorldOptions};
use herding_policy::evaluation::{OutcomeCounts, run_trials};
use herding_policy::mission::{LinkModel, MissionPlan};
use herding_services::links::LossyLinks;
use serde::Serialize;

use super::{markdown_grid, percent_beside_paper, progress_bar, write};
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
    /// The loss of the navigation broadcast per defender (0 in the paper's rows).
    pub broadcast_loss: f64,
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
    /// Which row sets: `false` the paper's (estimates lost), `true` the broadcast lost
    /// too at the same rate.
    pub broadcast: Vec<bool>,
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

/// Bernoulli loss with probability `loss` on every link and `broadcast_loss` on the
/// navigation broadcast to each defender, seeded per mission by its seed (the
/// constellation's `--loss` and `--broadcast-loss` models); perfect links for 0 and 0.
pub fn lossy_links(loss: f64, broadcast_loss: f64) -> Option<LinkModel> {
    let links = move |seed: u64| -> Box<dyn LinkDelivery + Send> {
        Box::new(LossyLinks::bernoulli(loss, seed).with_broadcast_loss(broadcast_loss, seed))
    };
    (loss > 0.0 || broadcast_loss > 0.0).then(|| Arc::new(links) as LinkModel)
}

/// A row's label: the radius, and whether the broadcast is lost too.
fn row_label(radius: f64, broadcast: bool) -> String {
    if broadcast { format!("{radius} m, broadcast lost too") } else { format!("{radius} m") }
}

/// The rows of the table: every radius of each row set, in order.
fn rows(radii: &[f64], broadcast: &[bool]) -> Vec<(f64, bool)> {
    broadcast.iter().flat_map(|&b| radii.iter().map(move |&r| (r, b))).collect()
}

fn find(cells: &[CommCell], radius: f64, loss: f64, broadcast: bool) -> Option<&CommCell> {
    cells.iter().find(|c| c.comm_radius == radius && c.loss == loss && (c.broadcast_loss > 0.0) == broadcast)
}

pub fn paper_value(radius: f64, loss: f64) -> Option<f64> {
    let r = PAPER_RADII.iter().position(|&x| (x - radius).abs() < 1e-9)?;
    let l = PAPER_LOSSES.iter().position(|&x| (x - loss).abs() < 1e-9)?;
    Some(PAPER_SUCCESS[r][l])
}

/// Runs every cell.
pub fn run(plan: &CommPlan) -> Result<Vec<CommCell>> {
    let cells: Vec<(f64, f64, bool)> = rows(&plan.radii, &plan.broadcast)
        .into_iter()
        .flat_map(|(r, b)| plan.losses.iter().map(move |&l| (r, l, b)))
        .collect();
    let bar = progress_bar((cells.len() * plan.trials) as u64, "comm", plan.quiet);
    let mut out = Vec::with_capacity(cells.len());
    for &(radius, loss, broadcast) in &cells {
        let broadcast_loss = if broadcast { loss } else { 0.0 };
        let mut cell = plan.base.clone();
        cell.scenario.model.comm_radius = radius;
        cell.options =
            WorldOptions { perturb_estimates: (plan.perturb > 0.0).then_some(plan.perturb), ..plan.base.options };
        cell.links = lossy_links(loss, broadcast_loss);
        let results = run_trials(&cell, plan.seed, plan.trials, plan.threads, &|| bar.inc(1))?;
        let counts = OutcomeCounts::of(&results);
        out.push(CommCell {
            comm_radius: radius,
            loss,
            broadcast_loss,
            trials: counts.trials,
            delivered: counts.delivered,
            success_rate: counts.success_rate,
            success_ci95: counts.success_ci95,
            paper_percent: if broadcast { None } else { paper_value(radius, loss) },
        });
    }
    bar.finish_and_clear();
    Ok(out)
}

/// The Markdown table: rows r_com (and r_com with the broadcast lost too), columns loss,
/// "ours (paper)" in %.
pub fn markdown(cells: &[CommCell], radii: &[f64], losses: &[f64], broadcast: &[bool]) -> String {
    let columns: Vec<String> = losses.iter().map(f64::to_string).collect();
    let rows: Vec<(String, Vec<Option<String>>)> = rows(radii, broadcast)
        .into_iter()
        .map(|(r, b)| {
            let texts = losses
                .iter()
                .map(|&l| find(cells, r, l, b).map(|c| percent_beside_paper(c.success_rate, c.paper_percent)))
                .collect();
            (row_label(r, b), texts)
        })
        .collect();
    markdown_grid("r_com \\ loss", &columns, &rows)
}

/// The cells as CSV.
pub fn csv(cells: &[CommCell]) -> String {
    let mut s =
        String::from("comm_radius,loss,broadcast_loss,trials,delivered,success_rate,ci95_lo,ci95_hi,paper_percent\n");
    for c in cells {
        s += &format!(
            "{},{},{},{},{},{:.4},{:.4},{:.4},{}\n",
            c.comm_radius,
            c.loss,
            c.broadcast_loss,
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
    broadcast: &[bool],
    title: &str,
) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let rows = rows(radii, broadcast);
    let mut paths = vec![
        write(dir, "table.md", &format!("# {title}\n\n{}", markdown(cells, radii, losses, broadcast)))?,
        write(dir, "cells.csv", &csv(cells))?,
        write(dir, "cells.json", &serde_json::to_string_pretty(cells)?)?,
    ];
    let map = HeatMap {
        title: title.to_string(),
        rows: rows.iter().map(|&(r, b)| format!("r_com {r} m{}", if b { " + broadcast" } else { "" })).collect(),
        columns: losses.iter().map(|l| format!("loss {l}")).collect(),
        values: rows
            .iter()
            .map(|&(r, b)| losses.iter().map(|&l| find(cells, r, l, b).map(|c| c.success_rate)).collect())
            .collect(),
        annotations: rows
            .iter()
            .map(|&(r, b)| {
                losses
                    .iter()
                    .map(|&l| {
                        find(cells, r, l, b).map_or(String::new(), |c| match c.paper_percent {
                            Some(p) => format!("{:.0}% ({p:.0}%)", 100.0 * c.success_rate),
                            None => format!("{:.0}%", 100.0 * c.success_rate),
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
            broadcast_loss: 0.0,
            trials: 10,
            delivered: 8,
            success_rate: 0.8,
            success_ci95: [0.5, 0.9],
            paper_percent: Some(73.0),
        };
        let lossy = CommCell { broadcast_loss: 0.2, paper_percent: None, success_rate: 0.6, ..cell.clone() };
        let md = markdown(&[cell, lossy], &[4.0], &[0.2], &[false, true]);
        assert!(md.contains("| 4 m | 80 % (paper 73 %) |"), "{md}");
        assert!(md.contains("| 4 m, broadcast lost too | 60 % |"), "{md}");
    }
}
