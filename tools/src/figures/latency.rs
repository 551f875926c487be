//! The latency percentiles of a constellation run (`latency.png|svg` of `herd run`), from
//! the monitor's `latency_percentiles.csv`.

use std::path::Path;

use anyhow::{Context, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use serde::Deserialize;

use super::{Figure, draw_legend};

/// One stage's percentile curve: (percentile, µs).
pub type Curve = (String, Vec<(f64, f64)>);

/// One row of `latency_percentiles.csv` (written by the monitor).
#[derive(Debug, Deserialize)]
struct PercentileRow {
    stage: String,
    percentile: f64,
    value_us: f64,
}

/// The stages' curves of a `latency_percentiles.csv`; a bad row is an error naming the
/// file and its line.
pub fn read_percentiles(path: &Path) -> Result<Vec<Curve>> {
    let mut reader = csv::Reader::from_path(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut curves: Vec<Curve> = Vec::new();
    for row in reader.deserialize() {
        let row: PercentileRow = row.with_context(|| format!("{} is not a percentile table", path.display()))?;
        match curves.last_mut() {
            Some((s, points)) if *s == row.stage => points.push((row.percentile, row.value_us)),
            _ => curves.push((row.stage, vec![(row.percentile, row.value_us)])),
        }
    }
    Ok(curves)
}

/// The percentile plot: latency (log µs) over the percentile on the usual
/// "number of nines" axis, x = log10(1 / (1 − p)).
pub struct LatencyFigure {
    /// The figure's title.
    pub title: String,
    /// One curve per stage.
    pub curves: Vec<Curve>,
    /// The per-step budget, drawn as a line, µs.
    pub budget_us: f64,
}

/// x = log10(1/(1 − p/100)), capped at 5 nines.
fn nines(percentile: f64) -> f64 {
    let rest = (1.0 - percentile / 100.0).max(1e-5);
    -rest.log10()
}

const PALETTE: [RGBColor; 7] = [
    RGBColor(31, 90, 180),
    RGBColor(200, 40, 40),
    RGBColor(40, 160, 70),
    RGBColor(230, 140, 20),
    RGBColor(120, 60, 170),
    RGBColor(90, 90, 90),
    RGBColor(20, 160, 170),
];

impl Figure for LatencyFigure {
    fn size(&self) -> (u32, u32) {
        (1000, 650)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let text = |e: &dyn std::fmt::Display| e.to_string();
        root.fill(&WHITE).map_err(|e| text(&e))?;
        let max_us =
            self.curves.iter().flat_map(|(_, c)| c.iter().map(|p| p.1)).fold(self.budget_us, f64::max).max(10.0);
        let x_max = self.curves.iter().flat_map(|(_, c)| c.iter().map(|p| nines(p.0))).fold(3.0, f64::max);
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, ("sans-serif", 22))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(80)
            .build_cartesian_2d(0.0..x_max, (1.0..max_us * 2.0).log_scale())
            .map_err(|e| text(&e))?;
        chart
            .configure_mesh()
            .x_desc("percentile")
            .y_desc("latency [us]")
            .label_style(("sans-serif", 14))
            .x_labels(6)
            .x_label_formatter(&|x| format!("{:.3}%", 100.0 * (1.0 - 10f64.powf(-x))))
            .light_line_style(WHITE.mix(0.0))
            .bold_line_style(BLACK.mix(0.08))
            .draw()
            .map_err(|e| text(&e))?;
        for (k, (stage, curve)) in self.curves.iter().enumerate() {
            let color = PALETTE[k % PALETTE.len()];
            let points: Vec<(f64, f64)> = curve.iter().map(|(p, v)| (nines(*p), v.max(1.0))).collect();
            chart
                .draw_series(LineSeries::new(points, color.stroke_width(2)))
                .map_err(|e| text(&e))?
                .label(stage.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
        }
        let budget = self.budget_us;
        chart
            .draw_series(LineSeries::new([(0.0, budget), (x_max, budget)], BLACK.mix(0.5).stroke_width(1)))
            .map_err(|e| text(&e))?
            .label("budget")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.mix(0.5)));
        draw_legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
        root.present().map_err(|e| text(&e))?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nines_axis_maps_percentiles_to_their_number_of_nines() {
        assert!((nines(90.0) - 1.0).abs() < 1e-9);
        assert!((nines(99.9) - 3.0).abs() < 1e-9);
        assert!(nines(0.0).abs() < 1e-12);
        assert!((nines(100.0) - 5.0).abs() < 1e-9);
    }

    #[test]
    fn percentiles_are_read_per_stage_and_a_bad_row_is_an_error() {
        let dir = std::env::temp_dir().join(format!("herd-latency-csv-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("latency_percentiles.csv");
        std::fs::write(&path, "stage,percentile,value_us\nsensing,50.0,12\nsensing,99.0,40\nplant,50.0,7\n").unwrap();
        let curves = read_percentiles(&path).unwrap();
        assert_eq!(
            curves,
            vec![("sensing".into(), vec![(50.0, 12.0), (99.0, 40.0)]), ("plant".into(), vec![(50.0, 7.0)])]
        );
        std::fs::write(&path, "stage,percentile,value_us\nsensing,fifty,12\n").unwrap();
        let err = format!("{:#}", read_percentiles(&path).unwrap_err());
        assert!(err.contains("latency_percentiles.csv") && err.contains("line: 2"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
