//! Every figure `herd` draws, one file each, drawn once for any plotters backend and
//! saved as PNG and SVG:
//!
//! - [`trajectory`]: one mission's robots, strings and areas, like the paper's;
//! - [`metrics`]: one mission's metrics over time;
//! - [`learning_curve`]: a training run's return, success, Q estimate and losses (Fig. 6);
//! - [`panel_lines`]: lines in stacked panels (Fig. 7's parameters, Fig. 6's four runs);
//! - [`heat_map`]: success rates on a grid (Table III);
//! - [`latency`]: a constellation run's latency percentiles;
//! - [`scene_view`]: a mission in the units its figures show (a lab scene's in lab metres).

pub mod heat_map;
pub mod latency;
pub mod learning_curve;
pub mod metrics;
pub mod panel_lines;
pub mod scene_view;
pub mod trajectory;

use std::path::{Path, PathBuf};

use anyhow::{Result, anyhow};
use plotters::coord::{CoordTranslate, Shift};
use plotters::prelude::*;
use plotters::style::FontStyle;

/// DejaVu Sans (Bitstream Vera licence, `assets/DejaVuSans-LICENSE.txt`), the font of every figure.
const FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// Registers the embedded font as plotters' "sans-serif" (call once at start-up;
/// text in figures needs it, no system font library is used).
pub fn register_font() -> Result<()> {
    plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
        .map_err(|_| anyhow!("the embedded DejaVu Sans font is not a valid TrueType font"))
}

/// Something drawable on any backend.
pub trait Figure {
    /// Size in pixels (PNG) or user units (SVG).
    fn size(&self) -> (u32, u32);
    /// Draws the figure on `root`; errors are rendered as text.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String>;
}

/// Saves `figure` as `dir/stem.png` and `dir/stem.svg`; returns both paths.
pub fn save(figure: &impl Figure, dir: &Path, stem: &str) -> Result<Vec<PathBuf>> {
    let png = dir.join(format!("{stem}.png"));
    let svg = dir.join(format!("{stem}.svg"));
    {
        let root = BitMapBackend::new(&png, figure.size()).into_drawing_area();
        figure.draw(&root).map_err(|e| anyhow!("cannot draw {}: {e}", png.display()))?;
        root.present().map_err(|e| anyhow!("cannot write {}: {e}", png.display()))?;
    }
    {
        let root = SVGBackend::new(&svg, figure.size()).into_drawing_area();
        figure.draw(&root).map_err(|e| anyhow!("cannot draw {}: {e}", svg.display()))?;
        root.present().map_err(|e| anyhow!("cannot write {}: {e}", svg.display()))?;
    }
    Ok(vec![png, svg])
}

/// `figure` drawn into memory: (width, height, RGB bytes row by row, 3 per pixel), what a
/// Gymnasium `render()` returns.
pub fn rgb_pixels(figure: &impl Figure) -> Result<(u32, u32, Vec<u8>)> {
    let (width, height) = figure.size();
    let mut pixels = vec![0u8; width as usize * height as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (width, height)).into_drawing_area();
        figure.draw(&root).map_err(|e| anyhow!("cannot draw the figure: {e}"))?;
        root.present().map_err(|e| anyhow!("cannot finish the figure: {e}"))?;
    }
    Ok((width, height, pixels))
}

/// Draws the legend of `chart`'s labelled series at `position`, in the one style of
/// every figure (a light box with a thin border).
pub fn draw_legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
    position: SeriesLabelPosition,
) -> Result<(), String> {
    chart
        .configure_series_labels()
        .position(position)
        .label_font(("sans-serif", 14))
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK.mix(0.3))
        .draw()
        .map_err(|e| e.to_string())
}

/// Every `stride`-th index of `0..len`, always with the last one, so that at most about
/// `max_points` remain (trails of thousands of steps stay light in SVG).
pub fn thinned_indices(len: usize, max_points: usize) -> Vec<usize> {
    if len == 0 {
        return Vec::new();
    }
    let stride = len.div_ceil(max_points.max(1)).max(1);
    let mut indices: Vec<usize> = (0..len).step_by(stride).collect();
    if indices.last() != Some(&(len - 1)) {
        indices.push(len - 1);
    }
    indices
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    #[test]
    fn thinned_indices_keep_first_and_last_and_bound_the_count() {
        let idx = thinned_indices(1001, 100);
        assert_eq!(idx.first(), Some(&0));
        assert_eq!(idx.last(), Some(&1000));
        assert!(idx.len() <= 102, "{}", idx.len());
        assert!(idx.windows(2).all(|w| w[0] < w[1]));
        assert_eq!(thinned_indices(3, 100), vec![0, 1, 2]);
        assert!(thinned_indices(0, 10).is_empty());
    }

    #[test]
    fn embedded_font_registers() {
        register_font().unwrap();
    }

    /// A record of 2 defenders and 1 attacker with distinct, hand-chosen values.
    pub(crate) fn sample_record(step: u32) -> herding::world::StepRecord {
        use herding::Vec2;
        use herding::formation::{Formation, FormationRate};
        let theta = Formation { centroid: Vec2::new(1.5, -2.0), heading: 0.25, chord: 2.0, opening: 1.5 };
        herding::world::StepRecord {
            step,
            phase: herding::world::Phase::Guiding,
            defenders: vec![Vec2::new(1.0, 2.0), Vec2::new(3.0, 4.0)],
            defender_velocities: vec![Vec2::zeros(); 2],
            attackers: vec![Vec2::new(10.0, 11.0)],
            attacker_velocities: vec![Vec2::zeros()],
            estimated_attackers: vec![Vec2::new(10.5, 11.5)],
            estimates: vec![theta, theta],
            rates: vec![FormationRate::default(); 2],
            slots: vec![Vec2::new(1.0, 2.0), Vec2::new(3.0, 4.0)],
            strings: vec![true, false],
            true_swarm_centre: Vec2::new(10.0, 11.0),
            true_swarm_radius: 0.0,
            estimated_swarm: herding::sensing::SwarmEstimate::default(),
            non_escape_angle: std::f64::consts::PI,
            distance_to_protected: 7.0,
            distance_to_safe: 8.0,
            consensus_error: [0.1, 0.2, 0.3, 0.4, 0.5],
            min_defender_distance: 2.5,
            tracking_error: 0.75,
            surrounded_flag: false,
            surrounded: false,
            breach: false,
            barrier_crossings: 0,
        }
    }

    /// A synthetic mission: 6 defenders closing a ring around 3 attackers that drift right.
    fn synthetic_trajectory() -> trajectory::TrajectoryFigure {
        use herding::Vec2;
        use herding::geometry::Disk;
        let frames = 120;
        let mut defenders = Vec::new();
        let mut attackers = Vec::new();
        let mut strings = Vec::new();
        for k in 0..frames {
            let s = k as f64 / (frames - 1) as f64;
            let centre = Vec2::new(10.0 + 15.0 * s, 5.0);
            let spread = std::f64::consts::PI * (0.5 + 1.5 * s.min(0.6) / 0.6);
            defenders.push(
                (0..6)
                    .map(|i| {
                        let a = std::f64::consts::PI + spread * (i as f64 / 5.0 - 0.5);
                        centre + 3.0 * Vec2::new(a.cos(), a.sin())
                    })
                    .collect::<Vec<_>>(),
            );
            attackers.push((0..3).map(|j| centre + Vec2::new(0.5 * j as f64, 0.3)).collect::<Vec<_>>());
            strings.push((0..6).map(|i| i < 5 || s >= 0.6).collect());
        }
        trajectory::TrajectoryFigure {
            title: "synthetic".into(),
            protected: Disk { centre: Vec2::new(0.0, 0.0), radius: 2.0 },
            safe: Disk { centre: Vec2::new(30.0, 5.0), radius: 5.0 },
            obstacles: vec![Disk { centre: Vec2::new(18.0, 12.0), radius: 2.0 }],
            times: (0..frames).map(|k| k as f64 * 0.1).collect(),
            snapshots: trajectory::snapshot_frames(frames, Some(72)),
            closed_loop: Some(72),
            rings: vec![defenders[0].len()],
            more_safe: Vec::new(),
            defenders,
            attackers,
            strings,
        }
    }

    #[test]
    fn figures_are_saved_as_png_and_svg() {
        register_font().unwrap();
        let dir = std::env::temp_dir().join(format!("herd-figures-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let written = save(&synthetic_trajectory(), &dir, "trajectory").unwrap();
        let records: Vec<_> = (1..50).map(sample_record).collect();
        let written_metrics =
            save(&metrics::MetricsFigure::of("synthetic".into(), &records, 0.1), &dir, "metrics").unwrap();
        for path in written.iter().chain(&written_metrics) {
            let bytes = std::fs::read(path).unwrap();
            assert!(bytes.len() > 1000, "{} is {} bytes", path.display(), bytes.len());
        }
        let png = std::fs::read(dir.join("trajectory.png")).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        let svg = std::fs::read_to_string(dir.join("trajectory.svg")).unwrap();
        assert!(svg.contains("<svg") && svg.contains("closed loop"));
    }
}
