//! The learning curve of a training run, like the paper's Fig. 6: the episode return
//! (each episode, and its mean over the last 100) and the success rate over the last
//! 100 episodes, against the episode index.

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::figures::{Figure, thinned_indices};

/// Window of the running means.
pub const WINDOW: usize = 100;

/// The series of the figure, one value per training episode.
#[derive(Clone, Debug, Default)]
pub struct LearningCurve {
    pub title: String,
    /// Undiscounted return of each episode (unscaled).
    pub returns: Vec<f64>,
    /// Whether each episode ended surrounded.
    pub successes: Vec<bool>,
}

/// The mean of each trailing window of up to `window` values.
pub fn running_mean(values: &[f64], window: usize) -> Vec<f64> {
    let window = window.max(1);
    let mut sum = 0.0;
    values
        .iter()
        .enumerate()
        .map(|(k, v)| {
            sum += v;
            if k >= window {
                sum -= values[k - window];
            }
            sum / (k + 1).min(window) as f64
        })
        .collect()
}

fn text(e: impl std::fmt::Display) -> String {
    e.to_string()
}

impl LearningCurve {
    /// Success rate over the trailing window, per episode.
    pub fn success_rate(&self) -> Vec<f64> {
        let values: Vec<f64> = self.successes.iter().map(|&s| f64::from(u8::from(s))).collect();
        running_mean(&values, WINDOW)
    }
}

impl Figure for LearningCurve {
    fn size(&self) -> (u32, u32) {
        (1000, 700)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        root.fill(&WHITE).map_err(text)?;
        // A long title (the run's notes) gets a smaller font so that it fits the width.
        let font = if self.title.chars().count() > 70 { 15 } else { 24 };
        let area = root.titled(&self.title, ("sans-serif", font)).map_err(text)?;
        let rows = area.split_evenly((2, 1));
        let n = self.returns.len().max(1) as f64;
        let keep = thinned_indices(self.returns.len(), 2000);
        let mean = running_mean(&self.returns, WINDOW);
        let finite = self.returns.iter().copied().filter(|v| v.is_finite());
        let (lo, hi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
        let (lo, hi) = if lo.is_finite() && hi > lo { (lo, hi) } else { (-1.0, 1.0) };
        let pad = 0.05 * (hi - lo);

        let mut chart = ChartBuilder::on(&rows[0])
            .margin(10)
            .x_label_area_size(20)
            .y_label_area_size(80)
            .build_cartesian_2d(0.0..n, (lo - pad)..(hi + pad))
            .map_err(text)?;
        chart
            .configure_mesh()
            .y_desc("episode return")
            .label_style(("sans-serif", 14))
            .light_line_style(WHITE.mix(0.0))
            .bold_line_style(BLACK.mix(0.08))
            .draw()
            .map_err(text)?;
        let raw = keep.iter().map(|&k| (k as f64, self.returns[k]));
        chart
            .draw_series(raw.map(|p| Circle::new(p, 1, RGBColor(150, 150, 150).filled())))
            .map_err(text)?
            .label("each episode")
            .legend(|(x, y)| Circle::new((x + 10, y), 3, RGBColor(150, 150, 150).filled()));
        chart
            .draw_series(LineSeries::new(
                keep.iter().map(|&k| (k as f64, mean[k])),
                RGBColor(31, 90, 180).stroke_width(2),
            ))
            .map_err(text)?
            .label("mean of the last 100")
            .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], RGBColor(31, 90, 180).stroke_width(2)));
        crate::figures::draw_legend(&mut chart, SeriesLabelPosition::LowerRight)?;

        let rate = self.success_rate();
        let mut chart = ChartBuilder::on(&rows[1])
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(80)
            .build_cartesian_2d(0.0..n, 0.0..1.05)
            .map_err(text)?;
        chart
            .configure_mesh()
            .x_desc("episode")
            .y_desc("success rate (last 100)")
            .label_style(("sans-serif", 14))
            .light_line_style(WHITE.mix(0.0))
            .bold_line_style(BLACK.mix(0.08))
            .draw()
            .map_err(text)?;
        chart
            .draw_series(LineSeries::new(
                keep.iter().map(|&k| (k as f64, rate[k])),
                RGBColor(40, 160, 70).stroke_width(2),
            ))
            .map_err(text)?;
        root.present().map_err(text)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn running_mean_uses_the_trailing_window() {
        let m = running_mean(&[1.0, 2.0, 3.0, 4.0, 5.0], 2);
        assert_eq!(m, vec![1.0, 1.5, 2.5, 3.5, 4.5]);
        assert_eq!(running_mean(&[], 3), Vec::<f64>::new());
    }

    #[test]
    fn success_rate_counts_the_last_hundred() {
        let mut curve = LearningCurve::default();
        curve.successes = (0..200).map(|k| k >= 150).collect();
        curve.returns = vec![0.0; 200];
        let rate = curve.success_rate();
        assert_eq!(rate[149], 0.0);
        assert!((rate[199] - 0.5).abs() < 1e-12);
    }
}
