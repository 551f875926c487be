//! Table IV: the barrier threshold assumption (paper §V-D, SPEC.md §9 Appendix E). The
//! effective barrier threshold is λ_str r_str with λ_str ∈ {1.0, 0.9, ..., 0.5}; the
//! policy learnt with λ_str = 1. Rows: no correction (C(z) = min(z, r_str)), the
//! correction, and the correction with 2, 4 or 6 defenders more than the scenario's.
//! 100 trials per cell, the same seeds in every cell; success means delivered.

use std::path::{Path, PathBuf};

use anyhow::Result;
use herding_policy::choice::Strategy;
use herding_policy::evaluation::{OutcomeCounts, run_trials};
use herding_policy::mission::MissionPlan;
use serde::Serialize;

use super::{markdown_grid, percent_beside_paper, progress_bar, write};
use crate::figures::heat_map::HeatMap;
use crate::mission::load_scenario;

/// The paper's threshold coefficients (columns).
pub const PAPER_LAMBDAS: [f64; 6] = [1.0, 0.9, 0.8, 0.7, 0.6, 0.5];

/// The paper's rows, in the order of [`Variant::paper_rows`].
pub const PAPER_SUCCESS: [[f64; 6]; 5] = [
    [100.0, 72.0, 64.0, 57.0, 55.0, 44.0],
    [100.0, 99.0, 92.0, 55.0, 22.0, 3.0],
    [100.0, 100.0, 100.0, 97.0, 87.0, 85.0],
    [100.0, 100.0, 100.0, 100.0, 100.0, 97.0],
    [100.0, 100.0, 100.0, 100.0, 100.0, 99.0],
];

/// One row of the table.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Variant {
    /// The barrier correction of Appendix E on.
    pub correction: bool,
    /// Defenders added to the scenario's team.
    pub extra_defenders: usize,
}

impl Variant {
    /// The paper's five rows: no correction, correction, correction + 2, + 4, + 6.
    pub fn paper_rows() -> Vec<Variant> {
        let mut rows = vec![Variant { correction: false, extra_defenders: 0 }];
        rows.extend([0, 2, 4, 6].map(|extra_defenders| Variant { correction: true, extra_defenders }));
        rows
    }

    /// "No correction", "Correction", "Correction + 2 defenders".
    pub fn label(&self) -> String {
        match (self.correction, self.extra_defenders) {
            (false, 0) => "No correction".into(),
            (false, k) => format!("No correction + {k} defenders"),
            (true, 0) => "Correction".into(),
            (true, k) => format!("Correction + {k} defenders"),
        }
    }

    /// The scenario overrides of this row at threshold coefficient `lambda` for a
    /// scenario of `defenders` defenders.
    pub fn overrides(&self, lambda: f64, defenders: usize) -> Vec<String> {
        vec![
            format!("model.barrier_coefficient={lambda:?}"),
            format!("model.transfer.barrier_correction={}", self.correction),
            format!("defenders.count={}", defenders + self.extra_defenders),
        ]
    }
}

/// The paper's value of a cell, %.
pub fn paper_value(variant: &Variant, lambda: f64) -> Option<f64> {
    let row = Variant::paper_rows().iter().position(|v| v == variant)?;
    let column = PAPER_LAMBDAS.iter().position(|&l| (l - lambda).abs() < 1e-9)?;
    Some(PAPER_SUCCESS[row][column])
}

/// One cell.
#[derive(Clone, Debug, Serialize)]
pub struct BarrierCell {
    /// The row.
    pub variant: Variant,
    /// λ_str.
    pub lambda: f64,
    /// N of the missions.
    pub defenders: usize,
    /// Trials, their outcomes and the success rate (flattened into the JSON row).
    #[serde(flatten)]
    pub outcomes: OutcomeCounts,
    /// The paper's success rate, % (None outside its grid).
    pub paper_percent: Option<f64>,
}

/// What to run.
pub struct BarrierPlan<'a> {
    /// The scenario (name or file) and the user's overrides, applied before each cell's.
    pub scenario: &'a str,
    pub overrides: &'a [String],
    /// The strategy of every cell.
    pub strategy: Strategy,
    /// Columns.
    pub lambdas: Vec<f64>,
    /// Rows.
    pub variants: Vec<Variant>,
    pub trials: usize,
    /// Seed of trial 0 in every cell.
    pub seed: u64,
    pub threads: usize,
    pub quiet: bool,
}

/// Runs every cell.
pub fn run(plan: &BarrierPlan<'_>) -> Result<Vec<BarrierCell>> {
    let base = load_scenario(plan.scenario, plan.overrides)?;
    let cells = plan.variants.len() * plan.lambdas.len();
    let bar = progress_bar((cells * plan.trials) as u64, "barrier", plan.quiet);
    let mut out = Vec::with_capacity(cells);
    for variant in &plan.variants {
        for &lambda in &plan.lambdas {
            let mut overrides = plan.overrides.to_vec();
            overrides.extend(variant.overrides(lambda, base.defender_count));
            let scenario = load_scenario(plan.scenario, &overrides)?;
            let defenders = scenario.defender_count;
            let missions = MissionPlan::new(scenario, plan.strategy.clone());
            let results = run_trials(&missions, plan.seed, plan.trials, plan.threads, &|| bar.inc(1))?;
            let counts = OutcomeCounts::of(&results);
            out.push(BarrierCell {
                variant: *variant,
                lambda,
                defenders,
                outcomes: counts,
                paper_percent: paper_value(variant, lambda),
            });
        }
    }
    bar.finish_and_clear();
    Ok(out)
}

fn find<'a>(cells: &'a [BarrierCell], variant: &Variant, lambda: f64) -> Option<&'a BarrierCell> {
    cells.iter().find(|c| c.variant == *variant && c.lambda == lambda)
}

fn annotation(c: &BarrierCell) -> String {
    percent_beside_paper(c.outcomes.success_rate, c.paper_percent)
}

/// The Markdown table: rows the variants, columns λ_str, "ours (paper)" in %.
pub fn markdown(cells: &[BarrierCell], variants: &[Variant], lambdas: &[f64]) -> String {
    let columns: Vec<String> = lambdas.iter().map(|l| format!("{l:.2}")).collect();
    let rows: Vec<(String, Vec<Option<String>>)> = variants
        .iter()
        .map(|v| (v.label(), lambdas.iter().map(|&l| find(cells, v, l).map(annotation)).collect()))
        .collect();
    markdown_grid("strategy \\ λ_str", &columns, &rows)
}

/// The cells as CSV.
pub fn csv(cells: &[BarrierCell]) -> String {
    let mut s = format!("correction,extra_defenders,defenders,lambda,{},paper_percent\n", OutcomeCounts::CSV_COLUMNS);
    for c in cells {
        s += &format!(
            "{},{},{},{},{},{}\n",
            c.variant.correction,
            c.variant.extra_defenders,
            c.defenders,
            c.lambda,
            c.outcomes.csv_fields(),
            c.paper_percent.map_or(String::new(), |p| p.to_string())
        );
    }
    s
}

/// Writes table.md, cells.csv, cells.json and the heat map into `dir`; returns the paths.
pub fn write_results(
    dir: &Path,
    cells: &[BarrierCell],
    variants: &[Variant],
    lambdas: &[f64],
    title: &str,
) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let mut paths = vec![
        write(dir, "table.md", &format!("# {title}\n\n{}", markdown(cells, variants, lambdas)))?,
        write(dir, "cells.csv", &csv(cells))?,
        write(dir, "cells.json", &serde_json::to_string_pretty(cells)?)?,
    ];
    let map = HeatMap {
        title: title.to_string(),
        rows: variants.iter().map(Variant::label).collect(),
        columns: lambdas.iter().map(|l| format!("λ_str {l:.1}")).collect(),
        values: variants
            .iter()
            .map(|v| lambdas.iter().map(|&l| find(cells, v, l).map(|c| c.outcomes.success_rate)).collect())
            .collect(),
        annotations: variants
            .iter()
            .map(|v| lambdas.iter().map(|&l| find(cells, v, l).map_or(String::new(), annotation)).collect())
            .collect(),
    };
    paths.extend(crate::figures::save(&map, dir, "heatmap")?);
    Ok(paths)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_rows_and_their_values_are_found_by_variant_and_lambda() {
        let rows = Variant::paper_rows();
        assert_eq!(rows.len(), 5);
        assert_eq!(paper_value(&rows[0], 0.5), Some(44.0));
        assert_eq!(paper_value(&rows[1], 0.7), Some(55.0));
        assert_eq!(paper_value(&rows[4], 0.5), Some(99.0));
        assert_eq!(paper_value(&rows[2], 0.55), None);
        assert_eq!(rows[3].label(), "Correction + 4 defenders");
        assert_eq!(
            rows[3].overrides(0.6, 8),
            vec!["model.barrier_coefficient=0.6", "model.transfer.barrier_correction=true", "defenders.count=12"]
        );
    }

    #[test]
    fn the_cells_of_a_row_change_the_scenario_as_they_say() {
        let variant = Variant { correction: false, extra_defenders: 2 };
        let scenario = load_scenario("train", &variant.overrides(0.7, 8)).unwrap();
        assert_eq!(scenario.defender_count, 10);
        assert!((scenario.model.barrier_coefficient - 0.7).abs() < 1e-12);
        assert!(!scenario.model.transfer.barrier_correction);
    }
}
