//! A heat map of success rates in [0, 1] with a label per cell (Table III).

use plotters::coord::Shift;
use plotters::prelude::*;

use super::Figure;

/// A grid of success rates in [0, 1], one row per r_com, one column per loss.
pub struct HeatMap {
    /// The heading drawn above the grid.
    pub title: String,
    /// The label of each row.
    pub rows: Vec<String>,
    /// The label of each column.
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shade_runs_from_white_to_dark_blue() {
        assert_eq!(shade(0.0), RGBColor(247, 251, 255));
        assert_eq!(shade(1.0), RGBColor(8, 48, 107));
        assert_eq!(shade(7.0), shade(1.0));
    }
}
