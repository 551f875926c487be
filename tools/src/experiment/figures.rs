//! Figures of the experiments: a heat map of success rates (Table III), the evolution
//! of the five formation parameters per defender and the consensus error D_σ over time
//! (Fig. 7).

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::figures::Figure;

/// A grid of success rates in [0, 1], one row per r_com, one column per loss.
pub struct HeatMap {
    pub title: String,
    pub rows: Vec<String>,
    pub columns: Vec<String>,
    /// values[row][column]; None for a cell not run.
    pub values: Vec<Vec<Option<f64>>>,
    /// Text written in each cell.
    pub annotations: Vec<Vec<String>>,
}

/// White (0) to dark blue (1).
fn shade(value: f64) -> RGBColor {
    let v = value.clamp(0.0, 1.0);
    let mix = |a: f64, b: f64| (a + (b - a) * v).round() as u8;
    RGBColor(mix(247.0, 8.0), mix(251.0, 48.0), mix(255.0, 107.0))
}

impl Figure for HeatMap {
    fn size(&self) -> (u32, u32) {
        (200 + 190 * self.columns.len() as u32, 110 + 90 * self.rows.len() as u32)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE).map_err(e)?;
        let (nr, nc) = (self.rows.len(), self.columns.len());
        // Categorical axes drawn by hand: one label column on the left, one label row below.
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, ("sans-serif", 17))
            .margin(15)
            .build_cartesian_2d(-1.0..nc as f64, -0.4..nr as f64)
            .map_err(e)?;
        for (r, label) in self.rows.iter().enumerate() {
            chart
                .draw_series(std::iter::once(Text::new(label.clone(), (-0.95, r as f64 + 0.55), ("sans-serif", 15))))
                .map_err(e)?;
        }
        for (c, label) in self.columns.iter().enumerate() {
            chart
                .draw_series(std::iter::once(Text::new(label.clone(), (c as f64 + 0.3, -0.1), ("sans-serif", 15))))
                .map_err(e)?;
        }
        for (r, row) in self.values.iter().enumerate() {
            for (c, value) in row.iter().enumerate() {
                let colour = value.map_or(RGBColor(220, 220, 220), shade);
                let (x, y) = (c as f64, r as f64);
                chart
                    .draw_series(std::iter::once(Rectangle::new([(x, y), (x + 1.0, y + 1.0)], colour.filled())))
                    .map_err(e)?;
                chart
                    .draw_series(std::iter::once(Rectangle::new([(x, y), (x + 1.0, y + 1.0)], WHITE.stroke_width(2))))
                    .map_err(e)?;
                let text_colour = if value.unwrap_or(0.0) > 0.55 { WHITE } else { BLACK };
                let label = self.annotations.get(r).and_then(|a| a.get(c)).cloned().unwrap_or_default();
                chart
                    .draw_series(std::iter::once(Text::new(
                        label,
                        (x + 0.12, y + 0.6),
                        ("sans-serif", 16).into_font().color(&text_colour),
                    )))
                    .map_err(e)?;
            }
        }
        Ok(())
    }
}

/// `v` with three significant digits (scientific below 1e-3), for axis labels.
pub fn significant(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    if v.abs() < 1e-3 || v.abs() >= 1e5 {
        return format!("{v:.1e}");
    }
    let decimals = (2 - v.abs().log10().floor() as i32).max(0) as usize;
    format!("{v:.decimals$}")
}

/// Lines over time in stacked panels, one panel per series group.
pub struct PanelLines {
    pub title: String,
    /// The abscissa of each sample (time in s, or an episode index).
    pub times: Vec<f64>,
    /// (panel label, lines), each line one value per abscissa.
    pub panels: Vec<(String, Vec<Vec<f64>>)>,
    /// The name of each line, for a legend in every panel (empty: no legend).
    pub line_names: Vec<String>,
    /// The abscissa's label under the last panel.
    pub x_desc: String,
}

impl Figure for PanelLines {
    fn size(&self) -> (u32, u32) {
        (1000, 80 + 180 * self.panels.len() as u32)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE).map_err(e)?;
        let root = root.titled(&self.title, ("sans-serif", 22)).map_err(e)?;
        let areas = root.split_evenly((self.panels.len().max(1), 1));
        let t_end = self.times.last().copied().unwrap_or(1.0).max(1e-6);
        let last = self.panels.len().saturating_sub(1);
        for (k, (area, (label, lines))) in areas.iter().zip(&self.panels).enumerate() {
            let (lo, hi) = lines
                .iter()
                .flatten()
                .filter(|v| v.is_finite())
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| (lo.min(v), hi.max(v)));
            let (lo, hi) = if lo.is_finite() && hi > lo { (lo, hi) } else { (lo.min(0.0) - 1.0, hi.max(0.0) + 1.0) };
            // Rounding noise (a consensus error of 1e-16) is drawn as the flat zero it is.
            let hi = hi.max(lo + 1e-6);
            let pad = 0.05 * (hi - lo);
            let mut chart = ChartBuilder::on(area)
                .margin(8)
                .x_label_area_size(if k == last { 40 } else { 25 })
                .y_label_area_size(70)
                .build_cartesian_2d(0.0..t_end, (lo - pad)..(hi + pad))
                .map_err(e)?;
            let x_desc = if k == last { self.x_desc.as_str() } else { "" };
            chart
                .configure_mesh()
                .y_desc(label.as_str())
                .x_desc(x_desc)
                .y_label_formatter(&|v| significant(*v))
                .label_style(("sans-serif", 13))
                .draw()
                .map_err(e)?;
            for (i, line) in lines.iter().enumerate() {
                let colour = Palette99::pick(i).to_rgba();
                let series = chart
                    .draw_series(LineSeries::new(
                        self.times.iter().copied().zip(line.iter().copied()),
                        colour.stroke_width(2),
                    ))
                    .map_err(e)?;
                if let Some(name) = self.line_names.get(i) {
                    series
                        .label(name.as_str())
                        .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], colour.stroke_width(2)));
                }
            }
            if !self.line_names.is_empty() {
                crate::figures::draw_legend(&mut chart, SeriesLabelPosition::LowerRight)?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_keep_three_significant_digits() {
        assert_eq!(significant(0.0), "0");
        assert_eq!(significant(0.0123), "0.0123");
        assert_eq!(significant(2.5), "2.50");
        assert_eq!(significant(-4600.0), "-4600");
        assert_eq!(significant(0.0004), "4.0e-4");
    }

    #[test]
    fn shade_runs_from_white_to_dark_blue() {
        assert_eq!(shade(0.0), RGBColor(247, 251, 255));
        assert_eq!(shade(1.0), RGBColor(8, 48, 107));
        assert_eq!(shade(7.0), shade(1.0));
    }
}
