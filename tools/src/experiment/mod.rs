//! `herd experiment`: the paper's experiments on one harness. Every experiment runs
//! independent missions in parallel with `herding_policy::evaluation` (one seed per trial,
//! results gathered by trial index so that the same seed gives the same numbers), shows a
//! progress bar, and writes a results folder: a Markdown table with the paper's numbers
//! beside ours, a CSV and figures.
//!
//! - [`comm`]: Table III, communication radius × packet loss;
//! - [`comm_constellation`]: one Table III cell through the real constellation;
//! - [`ablation`]: Fig. 7, full method, without negotiation, without velocity observation;
//! - [`rewards`]: Fig. 6, state-dependent against static reward (four training runs);
//! - [`scale`]: Table V, the four scale scenarios, runtimes and success;
//! - [`barrier`]: Table IV, the barrier threshold coefficient × correction and extra defenders;
//! - [`compare`]: Fig. 8, the formation method against the three baselines, conditions 1 and 2;
//! - [`patterns`]: Figs. 10 and 11, the attack patterns and the lab scenes.

pub mod ablation;
pub mod barrier;
pub mod comm;
pub mod comm_constellation;
pub mod compare;
pub mod patterns;
pub mod rewards;
pub mod scale;

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use herding::world::StepRecord;
use herding_policy::mission::MissionPlan;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::figures::{self, metrics::MetricsFigure, scene_view::SceneView, trajectory::TrajectoryFigure};

/// A progress bar on stderr for `total` missions (hidden when `quiet`).
pub fn progress_bar(total: u64, label: &str, quiet: bool) -> ProgressBar {
    let bar = ProgressBar::with_draw_target(
        Some(total),
        if quiet { ProgressDrawTarget::hidden() } else { ProgressDrawTarget::stderr() },
    );
    if let Ok(style) =
        ProgressStyle::with_template("{prefix} [{elapsed_precise}] {wide_bar} {pos}/{len} missions ({eta} left)")
    {
        bar.set_style(style);
    }
    bar.set_prefix(label.to_string());
    bar
}

/// The trajectory and metrics figures of one mission of `missions` (seed `seed`), saved
/// in `dir` as `{name}-trajectory` and `{name}-metrics`; a lab scene's in the lab's metres
/// and seconds.
pub fn draw_shown_run(missions: &MissionPlan, name: &str, seed: u64, dir: &Path) -> Result<Vec<PathBuf>> {
    let mut records: Vec<StepRecord> = Vec::new();
    let run = missions.run(seed, |r| records.push(r.clone()))?;
    let scenario = &missions.scenario;
    let view = SceneView::of(scenario, &run.start, records);
    let title = format!(
        "{name} ({} + {}, seed {seed}{}): {} after {:.1} s",
        scenario.defender_count,
        scenario.attacker_count,
        view.units,
        run.outcome.name(),
        view.seconds(run.world.step)
    );
    let trajectory =
        TrajectoryFigure::of(title.clone(), view.protected, &view.start, &view.records, view.dt, view.barrier);
    let mut written = figures::save(&trajectory, dir, &format!("{name}-trajectory"))?;
    let metrics = MetricsFigure::of(title, &view.records, view.dt);
    written.extend(figures::save(&metrics, dir, &format!("{name}-metrics"))?);
    Ok(written)
}

/// Writes `text` to `dir/name`, naming the file in the error.
pub fn write(dir: &Path, name: &str, text: &str) -> Result<PathBuf> {
    let path = dir.join(name);
    std::fs::write(&path, text).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(path)
}

/// A success rate in %, with the paper's beside it where it has one: "80 % (paper 73 %)".
pub fn percent_beside_paper(success_rate: f64, paper_percent: Option<f64>) -> String {
    match paper_percent {
        Some(p) => format!("{:.0} % (paper {p:.0} %)", 100.0 * success_rate),
        None => format!("{:.0} %", 100.0 * success_rate),
    }
}

/// A Markdown table of a grid of cells: the corner and column headers, then one row per
/// label with its cells' texts ("–" where a cell is missing).
pub fn markdown_grid(corner: &str, columns: &[String], rows: &[(String, Vec<Option<String>>)]) -> String {
    let mut s = format!("| {corner} |");
    for c in columns {
        s += &format!(" {c} |");
    }
    s += "\n|---|";
    s += &"---|".repeat(columns.len());
    s += "\n";
    for (label, cells) in rows {
        s += &format!("| {label} |");
        for cell in cells {
            s += &format!(" {} |", cell.as_deref().unwrap_or("–"));
        }
        s += "\n";
    }
    s
}
