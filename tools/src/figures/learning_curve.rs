//! The learning curve of a training run, like the paper's Fig. 6, with what a user needs to
//! watch the learner: per episode, the return (each episode, and its mean over the last
//! 100), the success rate over the last 100, the critic's Q estimate and the losses
//! (critic, actor, cloning term), each a mean over the episode's updates.

use herding_policy::herding_training::{TrainRow, WINDOW};
use plotters::coord::Shift;
use plotters::prelude::*;

use super::{Figure, draw_legend, thinned_indices};

/// The series of the figure, one value per training episode.
#[derive(Clone, Debug, Default)]
pub struct LearningCurve {
    /// The figure's title.
    pub title: String,
    /// Undiscounted return of each episode (unscaled).
    pub returns: Vec<f64>,
    /// Whether each episode ended surrounded.
    pub successes: Vec<bool>,
    /// Mean Q_1(s, a) of each episode's update batches (NaN without updates).
    pub mean_q: Vec<f64>,
    /// Q_1(s_0, a_0) before each episode.
    pub start_q: Vec<f64>,
    /// Each episode's discounted scaled return from s_0 (NaN for a truncated episode, whose
    /// tail is missing).
    pub discounted_return: Vec<f64>,
    /// Mean critic loss of each episode's updates (NaN without).
    pub critic_loss: Vec<f64>,
    /// Mean actor loss of each episode's actor updates (NaN without).
    pub actor_loss: Vec<f64>,
    /// Mean cloning term of each episode's TD3+BC updates (NaN without).
    pub cloning_loss: Vec<f64>,
}

/// The mean of each trailing window of up to `window` values; NaN values are skipped
/// (NaN where a window holds none).
pub fn running_mean(values: &[f64], window: usize) -> Vec<f64> {
    let window = window.max(1);
    let (mut sum, mut count) = (0.0, 0usize);
    values
        .iter()
        .enumerate()
        .map(|(k, &v)| {
            if v.is_finite() {
                sum += v;
                count += 1;
            }
            if k >= window && values[k - window].is_finite() {
                sum -= values[k - window];
                count -= 1;
            }
            if count == 0 { f64::NAN } else { sum / count as f64 }
        })
        .collect()
}

fn text(e: impl std::fmt::Display) -> String {
    e.to_string()
}

fn or_nan(v: Option<f32>) -> f64 {
    v.map_or(f64::NAN, f64::from)
}

impl LearningCurve {
    /// The curve of a run's `train.csv` rows.
    pub fn of(title: String, rows: &[TrainRow]) -> Self {
        Self {
            title,
            returns: rows.iter().map(|r| r.episode_return).collect(),
            successes: rows.iter().map(TrainRow::succeeded).collect(),
            mean_q: rows.iter().map(|r| or_nan(r.mean_q)).collect(),
            start_q: rows.iter().map(|r| or_nan(r.start_q)).collect(),
            discounted_return: rows
                .iter()
                .map(|r| match r.discounted_return {
                    Some(g) if r.outcome != "cut" && r.outcome != "timeout" => g,
                    _ => f64::NAN,
                })
                .collect(),
            critic_loss: rows.iter().map(|r| or_nan(r.critic_loss)).collect(),
            actor_loss: rows.iter().map(|r| or_nan(r.actor_loss)).collect(),
            cloning_loss: rows.iter().map(|r| or_nan(r.bc_loss)).collect(),
        }
    }

    /// Success rate over the trailing window, per episode.
    pub fn success_rate(&self) -> Vec<f64> {
        let values: Vec<f64> = self.successes.iter().map(|&s| f64::from(u8::from(s))).collect();
        running_mean(&values, WINDOW)
    }
}

/// (lo, hi) of the finite values, padded by 5 %; (-1, 1) when there are none.
fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) =
        values.filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    let (lo, hi) = if lo.is_finite() && hi > lo {
        (lo, hi)
    } else if lo.is_finite() {
        (lo - 1.0, lo + 1.0)
    } else {
        (-1.0, 1.0)
    };
    let pad = 0.05 * (hi - lo);
    (lo - pad, hi + pad)
}

/// One panel of lines (name, colour, values) against the episode.
fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    episodes: f64,
    y_desc: &str,
    x_desc: &str,
    lines: &[(&str, RGBColor, &[f64])],
    keep: &[usize],
) -> Result<(), String> {
    let (lo, hi) = range(lines.iter().flat_map(|(_, _, v)| v.iter().copied()));
    let mut chart = ChartBuilder::on(area)
        .margin(10)
        .x_label_area_size(if x_desc.is_empty() { 20 } else { 40 })
        .y_label_area_size(80)
        .build_cartesian_2d(0.0..episodes, lo..hi)
        .map_err(text)?;
    chart
        .configure_mesh()
        .y_desc(y_desc)
        .x_desc(x_desc)
        .label_style(("sans-serif", 14))
        .light_line_style(WHITE.mix(0.0))
        .bold_line_style(BLACK.mix(0.08))
        .draw()
        .map_err(text)?;
    for &(name, colour, values) in lines {
        let points = keep.iter().filter(|&&k| values[k].is_finite()).map(|&k| (k as f64, values[k]));
        chart
            .draw_series(LineSeries::new(points, colour.stroke_width(2)))
            .map_err(text)?
            .label(name)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], colour.stroke_width(2)));
    }
    draw_legend(&mut chart, SeriesLabelPosition::UpperRight)
}

impl Figure for LearningCurve {
    fn size(&self) -> (u32, u32) {
        (1000, 1100)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        root.fill(&WHITE).map_err(text)?;
        // A long title (the run's notes) gets a smaller font so that it fits the width.
        let font = if self.title.chars().count() > 70 { 15 } else { 24 };
        let area = root.titled(&self.title, ("sans-serif", font)).map_err(text)?;
        let rows = area.split_evenly((4, 1));
        let n = self.returns.len().max(1) as f64;
        let keep = thinned_indices(self.returns.len(), 2000);

        // Each episode's return as grey dots, and its running mean.
        let mean = running_mean(&self.returns, WINDOW);
        let (lo, hi) = range(self.returns.iter().copied());
        let mut chart = ChartBuilder::on(&rows[0])
            .margin(10)
            .x_label_area_size(20)
            .y_label_area_size(80)
            .build_cartesian_2d(0.0..n, lo..hi)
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
        draw_legend(&mut chart, SeriesLabelPosition::LowerRight)?;

        let rate = self.success_rate();
        panel(&rows[1], n, "success rate (last 100)", "", &[("success", RGBColor(40, 160, 70), &rate)], &keep)?;
        let q = running_mean(&self.mean_q, WINDOW);
        let start_q = running_mean(&self.start_q, WINDOW);
        let returned = running_mean(&self.discounted_return, WINDOW);
        panel(
            &rows[2],
            n,
            "Q (scaled reward, mean of 100)",
            "",
            &[
                ("Q of the update batches", RGBColor(150, 60, 160), &q),
                ("Q(s0, a0) before the episode", RGBColor(200, 80, 30), &start_q),
                ("discounted return from s0 (ended episodes)", RGBColor(90, 90, 90), &returned),
            ],
            &keep,
        )?;
        let critic = running_mean(&self.critic_loss, WINDOW);
        let actor = running_mean(&self.actor_loss, WINDOW);
        let cloning = running_mean(&self.cloning_loss, WINDOW);
        panel(
            &rows[3],
            n,
            "loss (mean of 100)",
            "episode",
            &[
                ("critic", RGBColor(200, 80, 30), &critic),
                ("actor", RGBColor(31, 90, 180), &actor),
                ("cloning term", RGBColor(40, 160, 70), &cloning),
            ],
            &keep,
        )?;
        root.present().map_err(text)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn running_mean_uses_the_trailing_window_and_skips_missing_values() {
        let m = running_mean(&[1.0, 2.0, 3.0, 4.0, 5.0], 2);
        assert_eq!(m, vec![1.0, 1.5, 2.5, 3.5, 4.5]);
        assert_eq!(running_mean(&[], 3), Vec::<f64>::new());
        let m = running_mean(&[f64::NAN, 2.0, f64::NAN, 4.0], 2);
        assert!(m[0].is_nan());
        assert_eq!(&m[1..], &[2.0, 2.0, 4.0]);
    }

    #[test]
    fn success_rate_counts_the_last_hundred() {
        let curve = LearningCurve { successes: (0..200).map(|k| k >= 150).collect(), ..LearningCurve::default() };
        let rate = curve.success_rate();
        assert_eq!(rate[149], 0.0);
        assert!((rate[199] - 0.5).abs() < 1e-12);
    }
}
