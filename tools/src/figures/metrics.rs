//! The metrics figure: D_S, D_P, S_R = φ_nea/2π and the phase over time, in stacked
//! panels sharing the time axis (SPEC.md §6).

use std::f64::consts::PI;

use herding::world::StepRecord;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::Figure;

/// One metric panel: its label, its values per step, and its colour.
struct Panel<'a> {
    label: &'a str,
    values: &'a [f64],
    color: RGBColor,
    /// Fixed y range, or `None` for [0, max].
    range: Option<(f64, f64)>,
}

/// The series of the figure, one value per step.
#[derive(Clone, Debug)]
pub struct MetricsFigure {
    /// The heading drawn above the panels.
    pub title: String,
    /// Time of each step, s.
    pub times: Vec<f64>,
    /// D_S, m.
    pub distance_to_safe: Vec<f64>,
    /// D_P, m.
    pub distance_to_protected: Vec<f64>,
    /// S_R = φ_nea / 2π.
    pub safety_ratio: Vec<f64>,
    /// 0 defending, 1 guiding.
    pub phase: Vec<f64>,
}

impl MetricsFigure {
    /// The figure of a mission's step records; `dt` is the step, s.
    pub fn of(title: String, records: &[StepRecord], dt: f64) -> Self {
        Self {
            title,
            times: records.iter().map(|r| r.step as f64 * dt).collect(),
            distance_to_safe: records.iter().map(|r| r.distance_to_safe).collect(),
            distance_to_protected: records.iter().map(|r| r.distance_to_protected).collect(),
            safety_ratio: records.iter().map(|r| r.non_escape_angle / (2.0 * PI)).collect(),
            phase: records.iter().map(|r| f64::from(r.phase.code())).collect(),
        }
    }
}

fn text(e: impl std::fmt::Display) -> String {
    e.to_string()
}

impl Figure for MetricsFigure {
    fn size(&self) -> (u32, u32) {
        (1000, 900)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        root.fill(&WHITE).map_err(text)?;
        let area = root.titled(&self.title, ("sans-serif", 24)).map_err(text)?;
        let panels = [
            Panel { label: "D_S [m]", values: &self.distance_to_safe, color: RGBColor(40, 160, 70), range: None },
            Panel { label: "D_P [m]", values: &self.distance_to_protected, color: RGBColor(200, 40, 40), range: None },
            Panel { label: "S_R", values: &self.safety_ratio, color: RGBColor(31, 90, 180), range: Some((0.0, 1.05)) },
            Panel { label: "phase", values: &self.phase, color: RGBColor(90, 90, 90), range: Some((-0.1, 1.1)) },
        ];
        let t_end = self.times.last().copied().unwrap_or(0.0).max(0.1);
        let rows = area.split_evenly((panels.len(), 1));
        for (k, (panel, cell)) in panels.iter().zip(&rows).enumerate() {
            let bottom = k + 1 == panels.len();
            let (lo, hi) = panel.range.unwrap_or_else(|| {
                let max = panel.values.iter().copied().filter(|v| v.is_finite()).fold(0.0, f64::max);
                (0.0, (max * 1.05).max(1.0))
            });
            let mut chart = ChartBuilder::on(cell)
                .margin(10)
                .x_label_area_size(if bottom { 40 } else { 20 })
                .y_label_area_size(70)
                .build_cartesian_2d(0.0..t_end, lo..hi)
                .map_err(text)?;
            let mut mesh = chart.configure_mesh();
            mesh.y_desc(panel.label)
                .label_style(("sans-serif", 14))
                .light_line_style(WHITE.mix(0.0))
                .bold_line_style(BLACK.mix(0.08));
            if bottom {
                mesh.x_desc("time [s]");
            }
            if panel.label == "phase" {
                mesh.y_labels(2).y_label_formatter(&|v| if *v < 0.5 { "defending".into() } else { "guiding".into() });
            }
            mesh.draw().map_err(text)?;
            let points = self.times.iter().copied().zip(panel.values.iter().copied()).filter(|(_, v)| v.is_finite());
            chart.draw_series(LineSeries::new(points, panel.color.stroke_width(2))).map_err(text)?;
        }
        root.present().map_err(text)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::figures::tests::sample_record;

    #[test]
    fn series_take_one_value_per_record() {
        let figure = MetricsFigure::of("t".into(), &[sample_record(1), sample_record(2)], 0.1);
        assert_eq!(figure.times.len(), 2);
        assert!((figure.times[1] - 0.2).abs() < 1e-12);
        assert_eq!(figure.distance_to_safe, vec![8.0, 8.0]);
        assert_eq!(figure.safety_ratio, vec![0.5, 0.5]);
        assert_eq!(figure.phase, vec![1.0, 1.0]);
    }
}
