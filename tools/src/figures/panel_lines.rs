//! Lines in stacked panels over a shared abscissa: the formation parameters per defender
//! and the consensus error over time (Fig. 7), the learning curves of several runs (Fig. 6).

use plotters::coord::Shift;
use plotters::prelude::*;

use super::Figure;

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

/// A shaded range around a line: (lower, upper), one value per abscissa each.
pub type Band = (Vec<f64>, Vec<f64>);

/// Lines over time in stacked panels, one panel per series group.
pub struct PanelLines {
    /// The heading drawn above the panels.
    pub title: String,
    /// The abscissa of each sample (time in s, or an episode index).
    pub times: Vec<f64>,
    /// (panel label, lines), each line one value per abscissa.
    pub panels: Vec<(String, Vec<Vec<f64>>)>,
    /// Per panel, per line, an optional band (lower, upper; one value per abscissa each)
    /// drawn shaded under the line, e.g. the range over seeds (empty: no bands).
    pub bands: Vec<Vec<Option<Band>>>,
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
            let bands: &[Option<Band>] = self.bands.get(k).map_or(&[], Vec::as_slice);
            let band_values = bands.iter().flatten().flat_map(|(lo, hi)| lo.iter().chain(hi));
            let (lo, hi) = lines
                .iter()
                .flatten()
                .chain(band_values)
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
            for (i, band) in bands.iter().enumerate() {
                let Some((lower, upper)) = band else { continue };
                let colour = Palette99::pick(i).to_rgba();
                let ring: Vec<(f64, f64)> = self
                    .times
                    .iter()
                    .copied()
                    .zip(upper.iter().copied())
                    .chain(self.times.iter().copied().zip(lower.iter().copied()).rev())
                    .filter(|(_, v)| v.is_finite())
                    .collect();
                chart.draw_series(std::iter::once(Polygon::new(ring, colour.mix(0.18).filled()))).map_err(e)?;
            }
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
                super::draw_legend(&mut chart, SeriesLabelPosition::LowerRight)?;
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
}
