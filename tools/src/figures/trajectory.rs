//! The trajectory figure, like the paper's: the protected and safe areas as disks,
//! obstacles, every robot's trail fading from light (start) to dark (end), the
//! strings at a few snapshot times, and the closed loop at the first surround.

use herding::Vec2;
use herding::geometry::Disk;
use herding::scenario::InitialState;
use herding::strings::Strings;
use herding::world::StepRecord;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::{Figure, thinned_indices};

const DEFENDER: RGBColor = RGBColor(31, 90, 180);
const ATTACKER: RGBColor = RGBColor(200, 40, 40);
const PROTECTED: RGBColor = RGBColor(220, 60, 60);
const SAFE: RGBColor = RGBColor(40, 160, 70);
const OBSTACLE: RGBColor = RGBColor(110, 110, 110);
const LOOP: RGBColor = RGBColor(0, 130, 60);
const STRING: RGBColor = RGBColor(40, 40, 40);

/// The data of the figure; frame 0 is the start, frame k the state after step k.
#[derive(Clone, Debug)]
pub struct TrajectoryFigure {
    /// The heading drawn above the scene.
    pub title: String,
    /// The protected area.
    pub protected: Disk,
    /// The safe area.
    pub safe: Disk,
    /// The obstacles of the scene.
    pub obstacles: Vec<Disk>,
    /// `defenders[k][i]`: defender i at frame k.
    pub defenders: Vec<Vec<Vec2>>,
    /// `attackers[k][j]`: attacker j at frame k.
    pub attackers: Vec<Vec<Vec2>>,
    /// `strings[k][i]`: the string (i, i+1 mod N) exists at frame k.
    pub strings: Vec<Vec<bool>>,
    /// Time of each frame, s.
    pub times: Vec<f64>,
    /// Frames drawn with their strings.
    pub snapshots: Vec<usize>,
    /// The first frame with the true state surrounded.
    pub closed_loop: Option<usize>,
    /// The sizes of the rings the defenders form, in index order (one ring of all N; a
    /// team split over several swarms has one per sub-group): `strings[k][i]` joins i and
    /// the next defender of i's ring.
    pub rings: Vec<usize>,
    /// The other sub-groups' safe areas (none for one team).
    pub more_safe: Vec<Disk>,
}

/// The defenders (a, b) that string `i` joins, the rings being `rings` long in turn.
fn ring_pair(rings: &[usize], i: usize) -> (usize, usize) {
    let mut first = 0;
    for &n in rings {
        if i < first + n {
            return (i, first + (i - first + 1) % n);
        }
        first += n;
    }
    (i, i)
}

impl TrajectoryFigure {
    /// The figure of a mission from its start and its step records; `barrier` is the
    /// effective string threshold (for the start frame's strings), `dt` the step, s.
    pub fn of(
        title: String,
        protected: Disk,
        start: &InitialState,
        records: &[StepRecord],
        dt: f64,
        barrier: f64,
    ) -> Self {
        let start_defenders: Vec<Vec2> = start.defenders.iter().map(|d| d.position).collect();
        let start_attackers: Vec<Vec2> = start.attackers.iter().map(|a| a.position).collect();
        let start_strings = Strings::of(&start_defenders, barrier).present;
        let mut defenders = vec![start_defenders];
        let mut attackers = vec![start_attackers];
        let mut strings = vec![start_strings];
        let mut times = vec![0.0];
        for r in records {
            defenders.push(r.defenders.clone());
            attackers.push(r.attackers.clone());
            strings.push(r.strings.clone());
            times.push(r.step as f64 * dt);
        }
        let closed_loop = records.iter().position(|r| r.surrounded).map(|k| k + 1);
        let snapshots = snapshot_frames(defenders.len(), closed_loop);
        Self {
            title,
            protected,
            safe: start.safe,
            obstacles: start.obstacles.clone(),
            defenders,
            attackers,
            strings,
            times,
            snapshots,
            closed_loop,
            rings: vec![start.defenders.len()],
            more_safe: Vec::new(),
        }
    }

    /// The drawn region [x0, x1] × [y0, y1], m: every position and disk, padded.
    fn bounds(&self) -> (f64, f64, f64, f64) {
        let mut bounds = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
        let mut include = |p: Vec2, r: f64| {
            bounds.0 = bounds.0.min(p.x - r);
            bounds.1 = bounds.1.max(p.x + r);
            bounds.2 = bounds.2.min(p.y - r);
            bounds.3 = bounds.3.max(p.y + r);
        };
        for disk in [&self.protected, &self.safe].into_iter().chain(&self.obstacles).chain(&self.more_safe) {
            include(disk.centre, disk.radius);
        }
        for p in self.defenders.iter().chain(&self.attackers).flatten() {
            include(*p, 0.0);
        }
        let pad = 2.0;
        (bounds.0 - pad, bounds.1 + pad, bounds.2 - pad, bounds.3 + pad)
    }
}

/// Frames to draw with strings: three spread over the approach (start to the closed
/// loop, or to the end), the closed loop itself, and the last frame.
pub fn snapshot_frames(frames: usize, closed_loop: Option<usize>) -> Vec<usize> {
    if frames == 0 {
        return Vec::new();
    }
    let last = frames - 1;
    let approach_end = closed_loop.unwrap_or(last);
    let mut picked = vec![0, approach_end / 3, 2 * approach_end / 3];
    picked.extend(closed_loop);
    picked.push(last);
    picked.sort_unstable();
    picked.dedup();
    picked
}

/// Widens the shorter side of the region so that one metre has the same length on both
/// axes of a plotting area of `width` × `height` pixels.
pub fn equal_aspect(region: (f64, f64, f64, f64), width: f64, height: f64) -> (f64, f64, f64, f64) {
    let (x0, x1, y0, y1) = region;
    let (w, h) = (x1 - x0, y1 - y0);
    let scale = (w / width).max(h / height);
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let (hw, hh) = (0.5 * scale * width, 0.5 * scale * height);
    (cx - hw, cx + hw, cy - hh, cy + hh)
}

fn circle(disk: &Disk) -> Vec<(f64, f64)> {
    (0..=96)
        .map(|k| {
            let a = k as f64 / 96.0 * std::f64::consts::TAU;
            (disk.centre.x + disk.radius * a.cos(), disk.centre.y + disk.radius * a.sin())
        })
        .collect()
}

fn text(e: impl std::fmt::Display) -> String {
    e.to_string()
}

const WIDTH: u32 = 1000;
const HEIGHT: u32 = 900;
const MARGIN: u32 = 15;
const X_LABELS: u32 = 45;
const Y_LABELS: u32 = 55;
const CAPTION: u32 = 40;

impl Figure for TrajectoryFigure {
    fn size(&self) -> (u32, u32) {
        (WIDTH, HEIGHT)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        root.fill(&WHITE).map_err(text)?;
        let plot_w = (WIDTH - 2 * MARGIN - Y_LABELS) as f64;
        let plot_h = (HEIGHT - 2 * MARGIN - X_LABELS - CAPTION) as f64;
        let (x0, x1, y0, y1) = equal_aspect(self.bounds(), plot_w, plot_h);
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, ("sans-serif", 24))
            .margin(MARGIN)
            .x_label_area_size(X_LABELS)
            .y_label_area_size(Y_LABELS)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(text)?;
        chart
            .configure_mesh()
            .x_desc("x [m]")
            .y_desc("y [m]")
            .light_line_style(WHITE.mix(0.0))
            .bold_line_style(BLACK.mix(0.08))
            .label_style(("sans-serif", 16))
            .draw()
            .map_err(text)?;

        for (disk, color, name) in [(&self.protected, PROTECTED, "protected area"), (&self.safe, SAFE, "safe area")] {
            chart
                .draw_series([Polygon::new(circle(disk), color.mix(0.18).filled())])
                .map_err(text)?
                .label(name)
                .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 16, y + 6)], color.mix(0.4).filled()));
            chart.draw_series([PathElement::new(circle(disk), color.stroke_width(2))]).map_err(text)?;
        }
        for disk in &self.more_safe {
            chart.draw_series([Polygon::new(circle(disk), SAFE.mix(0.18).filled())]).map_err(text)?;
            chart.draw_series([PathElement::new(circle(disk), SAFE.stroke_width(2))]).map_err(text)?;
        }
        for (k, disk) in self.obstacles.iter().enumerate() {
            let series = chart.draw_series([Polygon::new(circle(disk), OBSTACLE.mix(0.6).filled())]).map_err(text)?;
            if k == 0 {
                series
                    .label("obstacle")
                    .legend(|(x, y)| Rectangle::new([(x, y - 6), (x + 16, y + 6)], OBSTACLE.mix(0.6).filled()));
            }
        }

        self.draw_trails(&mut chart, &self.defenders, DEFENDER, "defender trails")?;
        self.draw_trails(&mut chart, &self.attackers, ATTACKER, "attacker trails")?;

        for (s, &frame) in self.snapshots.iter().enumerate() {
            let positions = &self.defenders[frame];
            let segments: Vec<_> = self.strings[frame]
                .iter()
                .enumerate()
                .filter(|&(i, &present)| present && i < positions.len())
                .map(|(i, _)| {
                    let (i, j) = ring_pair(&self.rings, i);
                    let (a, b) = (positions[i], positions[j]);
                    PathElement::new(vec![(a.x, a.y), (b.x, b.y)], STRING.mix(0.7).stroke_width(1))
                })
                .collect();
            let series = chart.draw_series(segments).map_err(text)?;
            if s == 0 {
                series
                    .label("strings (snapshots)")
                    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], STRING.stroke_width(1)));
            }
            let hollow = frame == 0;
            chart
                .draw_series(positions.iter().map(|p| {
                    let style = if hollow { DEFENDER.stroke_width(2) } else { DEFENDER.filled() };
                    Circle::new((p.x, p.y), 4, style)
                }))
                .map_err(text)?;
            chart
                .draw_series(self.attackers[frame].iter().map(|p| {
                    let style = if hollow { ATTACKER.stroke_width(2) } else { ATTACKER.filled() };
                    TriangleMarker::new((p.x, p.y), 6, style)
                }))
                .map_err(text)?;
            if let Some(anchor) = positions.first() {
                chart
                    .draw_series([EmptyElement::at((anchor.x, anchor.y))
                        + Text::new(
                            format!("{:.1} s", self.times[frame]),
                            (6, -18),
                            ("sans-serif", 14).into_font().color(&BLACK.mix(0.8)),
                        )])
                    .map_err(text)?;
            }
        }

        if let Some(frame) = self.closed_loop {
            let mut first = 0;
            for (r, &n) in self.rings.iter().enumerate() {
                let mut ring: Vec<(f64, f64)> =
                    self.defenders[frame].iter().skip(first).take(n).map(|p| (p.x, p.y)).collect();
                first += n;
                if let Some(&start) = ring.first() {
                    ring.push(start);
                }
                let series = chart.draw_series([PathElement::new(ring, LOOP.stroke_width(3))]).map_err(text)?;
                if r == 0 {
                    let label = format!("closed loop ({:.1} s)", self.times[frame]);
                    series
                        .label(label)
                        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], LOOP.stroke_width(3)));
                }
            }
        }

        chart
            .draw_series([Circle::new((self.protected.centre.x, self.protected.centre.y), 3, PROTECTED.filled())])
            .map_err(text)?;
        super::draw_legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
        root.present().map_err(text)?;
        Ok(())
    }
}

type Chart<'a, DB> =
    ChartContext<'a, DB, Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>>;

impl TrajectoryFigure {
    /// One trail per robot, its segments' opacity ramping from 0.12 at the start to 1 at the end.
    fn draw_trails<DB: DrawingBackend>(
        &self,
        chart: &mut Chart<'_, DB>,
        frames: &[Vec<Vec2>],
        color: RGBColor,
        label: &str,
    ) -> Result<(), String> {
        let indices = thinned_indices(frames.len(), 400);
        // A robot missing from some frames (a swarm that appears later, pattern-seq) has
        // its trail where it is present.
        let robots = frames.iter().map(Vec::len).max().unwrap_or(0);
        let span = indices.len().saturating_sub(1).max(1) as f64;
        (0..robots).try_for_each(|robot| {
            let segments: Vec<_> = indices
                .windows(2)
                .enumerate()
                .filter_map(|(s, w)| {
                    let (a, b) = (frames[w[0]].get(robot)?, frames[w[1]].get(robot)?);
                    let alpha = 0.12 + 0.88 * (s as f64 + 1.0) / span;
                    Some(PathElement::new(vec![(a.x, a.y), (b.x, b.y)], color.mix(alpha).stroke_width(2)))
                })
                .collect();
            let series = chart.draw_series(segments).map_err(text)?;
            if robot == 0 {
                series
                    .label(label)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], color.stroke_width(2)));
            }
            Ok(())
        })
    }
}

#[cfg(test)]
mod ring_tests {
    use super::ring_pair;

    #[test]
    fn a_string_joins_the_next_defender_of_its_own_ring() {
        assert_eq!(ring_pair(&[8], 7), (7, 0));
        assert_eq!(ring_pair(&[8, 8], 7), (7, 0), "the first ring closes on itself");
        assert_eq!(ring_pair(&[8, 8], 8), (8, 9));
        assert_eq!(ring_pair(&[8, 8], 15), (15, 8), "the second ring closes on its first");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn snapshots_spread_over_the_approach_and_include_loop_and_end() {
        assert_eq!(snapshot_frames(101, Some(60)), vec![0, 20, 40, 60, 100]);
        assert_eq!(snapshot_frames(31, None), vec![0, 10, 20, 30]);
        assert_eq!(snapshot_frames(2, Some(1)), vec![0, 1]);
        assert!(snapshot_frames(0, None).is_empty());
    }

    #[test]
    fn equal_aspect_gives_both_axes_the_same_metres_per_pixel() {
        let (x0, x1, y0, y1) = equal_aspect((0.0, 10.0, 0.0, 40.0), 800.0, 400.0);
        assert!(((x1 - x0) / 800.0 - (y1 - y0) / 400.0).abs() < 1e-12);
        // The taller side is kept, the other widened about its centre.
        assert!((y1 - y0 - 40.0).abs() < 1e-12);
        assert!((0.5 * (x0 + x1) - 5.0).abs() < 1e-12);
        assert!(x0 <= 0.0 && x1 >= 10.0);
    }
}
