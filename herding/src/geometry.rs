//! Plane geometry the model needs: disks, segment distances and intersections,
//! containment by winding number, and exact unions of circular intervals.
//!
//! Pure functions on [`Vec2`]; no tolerance is hidden except where SPEC.md asks for one
//! (the 1e-9 edge band of [`inside_polygon`], SPEC.md §6) or where rounding would
//! otherwise decide a collinear touch ([`segments_intersect`]).

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use crate::math::{Real, Vec2};

/// A disk: an area (protected, safe) or a circular obstacle.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Disk {
    /// m
    pub centre: Vec2,
    /// m
    pub radius: Real,
}

impl Disk {
    /// Whether `p` lies in the closed disk, |p − centre| <= radius.
    pub fn contains(&self, p: Vec2) -> bool {
        (p - self.centre).norm() <= self.radius
    }
}

/// Points of a polygon closer than this to an edge count as outside (SPEC.md §6), m.
pub const EDGE_BAND: Real = 1e-9;

/// The z component of the cross product a × b.
#[inline]
fn cross(a: Vec2, b: Vec2) -> Real {
    a.x * b.y - a.y * b.x
}

/// Distance from `p` to the segment [a, b], and the nearest point of the segment.
/// A degenerate segment (a = b) is the point a.
pub fn distance_point_segment(p: Vec2, a: Vec2, b: Vec2) -> (Real, Vec2) {
    let ab = b - a;
    let len2 = ab.norm_squared();
    let nearest = if len2 == 0.0 {
        a
    } else {
        let t = ((p - a).dot(&ab) / len2).clamp(0.0, 1.0);
        a + ab * t
    };
    ((p - nearest).norm(), nearest)
}

/// Orientation of c relative to the directed line a → b: +1 left, −1 right, 0 collinear.
/// "Collinear" allows rounding: |cross| <= 1e-12 |b − a| |c − a|.
fn orientation(a: Vec2, b: Vec2, c: Vec2) -> i8 {
    let ab = b - a;
    let ac = c - a;
    let z = cross(ab, ac);
    let tolerance = 1e-12 * ab.norm() * ac.norm();
    if z > tolerance {
        1
    } else if z < -tolerance {
        -1
    } else {
        0
    }
}

/// Whether c, known to be collinear with [a, b], lies within the segment's bounding box.
fn within_box(a: Vec2, b: Vec2, c: Vec2) -> bool {
    let slack = 1e-12 * (1.0 + (b - a).norm());
    c.x >= a.x.min(b.x) - slack
        && c.x <= a.x.max(b.x) + slack
        && c.y >= a.y.min(b.y) - slack
        && c.y <= a.y.max(b.y) + slack
}

/// Whether the closed segments [p1, p2] and [q1, q2] intersect (touching endpoints and
/// collinear overlaps count).
#[inline]
pub fn segments_intersect(p1: Vec2, p2: Vec2, q1: Vec2, q2: Vec2) -> bool {
    // Bounding boxes further apart than any slack of `within_box`: no intersection (the
    // common case, decided without the four orientations).
    let (dp, dq) = (p2 - p1, q2 - q1);
    let margin = 1e-9 * (1.0 + dp.x.abs() + dp.y.abs() + dq.x.abs() + dq.y.abs());
    if p1.x.max(p2.x) + margin < q1.x.min(q2.x)
        || q1.x.max(q2.x) + margin < p1.x.min(p2.x)
        || p1.y.max(p2.y) + margin < q1.y.min(q2.y)
        || q1.y.max(q2.y) + margin < p1.y.min(p2.y)
    {
        return false;
    }
    boxes_overlapping_segments_intersect(p1, p2, q1, q2)
}

/// [`segments_intersect`] past its bounding-box test, which most pairs do not pass (the
/// test is inlined into the callers' loops, this part need not be).
fn boxes_overlapping_segments_intersect(p1: Vec2, p2: Vec2, q1: Vec2, q2: Vec2) -> bool {
    let o1 = orientation(p1, p2, q1);
    let o2 = orientation(p1, p2, q2);
    let o3 = orientation(q1, q2, p1);
    let o4 = orientation(q1, q2, p2);
    if o1 * o2 < 0 && o3 * o4 < 0 {
        return true;
    }
    (o1 == 0 && within_box(p1, p2, q1))
        || (o2 == 0 && within_box(p1, p2, q2))
        || (o3 == 0 && within_box(q1, q2, p1))
        || (o4 == 0 && within_box(q1, q2, p2))
}

/// The squared distance from `p` to the bounding box of [a, b] grown by `margin` on every
/// side (0 inside it): a lower bound of the squared distance to the segment, less the
/// margin, for tests that must not be fooled by rounding.
#[inline]
pub fn box_gap_squared(p: Vec2, a: Vec2, b: Vec2, margin: Real) -> Real {
    gap_squared_to_box(p, Vec2::new(a.x.min(b.x), a.y.min(b.y)), Vec2::new(a.x.max(b.x), a.y.max(b.y)), margin)
}

/// The squared distance from `p` to the box [low, high] grown by `margin` on every side
/// (0 inside it).
#[inline]
pub fn gap_squared_to_box(p: Vec2, low: Vec2, high: Vec2, margin: Real) -> Real {
    let dx = ((low.x - p.x).max(p.x - high.x) - margin).max(0.0);
    let dy = ((low.y - p.y).max(p.y - high.y) - margin).max(0.0);
    dx * dx + dy * dy
}

/// The winding number of the closed polygon `vertices` around `p` (counter-clockwise
/// positive). `p` must not lie on an edge.
pub fn winding_number(p: Vec2, vertices: &[Vec2]) -> i32 {
    let n = vertices.len();
    let mut winding = 0;
    for i in 0..n {
        let a = vertices[i];
        let b = vertices[(i + 1) % n];
        let side = cross(b - a, p - a);
        if a.y <= p.y {
            if b.y > p.y && side > 0.0 {
                winding += 1;
            }
        } else if b.y <= p.y && side < 0.0 {
            winding -= 1;
        }
    }
    winding
}

/// Whether `p` is strictly inside the polygon `vertices` (in order): non-zero winding
/// number, and points within 1e-9 of an edge count as outside (SPEC.md §6).
/// Either orientation; fewer than three vertices enclose nothing.
pub fn inside_polygon(p: Vec2, vertices: &[Vec2]) -> bool {
    let n = vertices.len();
    if n < 3 {
        return false;
    }
    // The winding number first: a point it finds outside needs no distances. An edge whose
    // bounding box is clearly farther than the band cannot be within it (the margin, scaled
    // with the coordinates, is wider than any rounding of the distance).
    let margin = 2.0 * EDGE_BAND * (1.0 + p.x.abs() + p.y.abs());
    let near =
        |a: Vec2, b: Vec2| box_gap_squared(p, a, b, margin) == 0.0 && distance_point_segment(p, a, b).0 <= EDGE_BAND;
    winding_number(p, vertices) != 0 && !(0..n).any(|i| near(vertices[i], vertices[(i + 1) % n]))
}

/// The exact measure (rad, in [0, 2π]) of the union of circular intervals given
/// as (centre angle, half-width) pairs; a half-width >= π covers the circle.
/// Intervals with a non-positive (or NaN) half-width are empty.
///
/// Each interval [c − h, c + h] is moved to start in [0, 2π), cut at the seam 2π,
/// then the pieces are sorted by start and merged.
pub fn circular_union_measure(intervals: &[(Real, Real)]) -> Real {
    let full = 2.0 * PI;
    let mut pieces: Vec<(Real, Real)> = Vec::with_capacity(2 * intervals.len());
    for &(centre, half_width) in intervals {
        if half_width >= PI {
            return full;
        }
        if half_width.is_nan() || half_width <= 0.0 || !centre.is_finite() {
            continue;
        }
        let start = (centre - half_width).rem_euclid(full);
        let end = start + 2.0 * half_width;
        if end > full {
            pieces.push((start, full));
            pieces.push((0.0, end - full));
        } else {
            pieces.push((start, end));
        }
    }
    pieces.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut total = 0.0;
    let mut current: Option<(Real, Real)> = None;
    for (start, end) in pieces {
        current = match current {
            Some((s, e)) if start <= e => Some((s, e.max(end))),
            Some((s, e)) => {
                total += e - s;
                Some((start, end))
            }
            None => Some((start, end)),
        };
    }
    if let Some((s, e)) = current {
        total += e - s;
    }
    total.min(full)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::vec2;
    use proptest::prelude::*;

    #[test]
    fn point_segment_distance_projects_inside_and_clamps_at_ends() {
        let (d, q) = distance_point_segment(vec2(1.0, 2.0), vec2(0.0, 0.0), vec2(4.0, 0.0));
        assert!((d - 2.0).abs() < 1e-15);
        assert_eq!(q, vec2(1.0, 0.0));
        let (d, q) = distance_point_segment(vec2(7.0, 4.0), vec2(0.0, 0.0), vec2(4.0, 0.0));
        assert!((d - 5.0).abs() < 1e-15);
        assert_eq!(q, vec2(4.0, 0.0));
        let (d, q) = distance_point_segment(vec2(3.0, 4.0), vec2(0.0, 0.0), vec2(0.0, 0.0));
        assert!((d - 5.0).abs() < 1e-15);
        assert_eq!(q, vec2(0.0, 0.0));
    }

    #[test]
    fn crossing_segments_intersect_and_parallel_ones_do_not() {
        let o = vec2(0.0, 0.0);
        assert!(segments_intersect(o, vec2(2.0, 2.0), vec2(0.0, 2.0), vec2(2.0, 0.0)));
        assert!(!segments_intersect(o, vec2(2.0, 0.0), vec2(0.0, 1.0), vec2(2.0, 1.0)));
        // The lines cross, the segments do not.
        assert!(!segments_intersect(o, vec2(1.0, 1.0), vec2(3.0, 0.0), vec2(2.0, 1.5)));
    }

    #[test]
    fn touching_and_collinear_segments_intersect_only_when_they_share_a_point() {
        let o = vec2(0.0, 0.0);
        // T-junction: an endpoint on the other segment.
        assert!(segments_intersect(o, vec2(2.0, 0.0), vec2(1.0, 0.0), vec2(1.0, 3.0)));
        // Shared endpoint.
        assert!(segments_intersect(o, vec2(1.0, 1.0), vec2(1.0, 1.0), vec2(2.0, 0.0)));
        // Collinear, touching at one point, with non-representable coordinates.
        assert!(segments_intersect(vec2(0.1, 0.1), vec2(0.3, 0.3), vec2(0.3, 0.3), vec2(0.7, 0.7)));
        // Collinear overlap.
        assert!(segments_intersect(o, vec2(2.0, 0.0), vec2(1.0, 0.0), vec2(3.0, 0.0)));
        // Collinear, disjoint.
        assert!(!segments_intersect(o, vec2(1.0, 0.0), vec2(1.5, 0.0), vec2(3.0, 0.0)));
    }

    fn square() -> Vec<Vec2> {
        vec![vec2(0.0, 0.0), vec2(2.0, 0.0), vec2(2.0, 2.0), vec2(0.0, 2.0)]
    }

    #[test]
    fn square_contains_its_interior_only() {
        let sq = square();
        assert!(inside_polygon(vec2(1.0, 1.0), &sq));
        assert!(inside_polygon(vec2(1e-6, 1.0), &sq));
        assert!(!inside_polygon(vec2(3.0, 1.0), &sq));
        assert!(!inside_polygon(vec2(-0.5, -0.5), &sq));
    }

    #[test]
    fn points_on_or_within_the_edge_band_are_outside() {
        let sq = square();
        assert!(!inside_polygon(vec2(1.0, 0.0), &sq));
        assert!(!inside_polygon(vec2(2.0, 2.0), &sq));
        assert!(!inside_polygon(vec2(1.0, 5e-10), &sq));
        assert!(inside_polygon(vec2(1.0, 2e-9), &sq));
    }

    #[test]
    fn clockwise_polygon_contains_the_same_points() {
        let mut sq = square();
        sq.reverse();
        assert!(inside_polygon(vec2(1.0, 1.0), &sq));
        assert_eq!(winding_number(vec2(1.0, 1.0), &sq), -1);
        assert!(!inside_polygon(vec2(3.0, 1.0), &sq));
    }

    #[test]
    fn concave_polygon_excludes_its_notch() {
        // A "U": the notch (1.5, 2.5) is outside, both arms inside.
        let u = vec![
            vec2(0.0, 0.0),
            vec2(3.0, 0.0),
            vec2(3.0, 3.0),
            vec2(2.0, 3.0),
            vec2(2.0, 1.0),
            vec2(1.0, 1.0),
            vec2(1.0, 3.0),
            vec2(0.0, 3.0),
        ];
        assert!(!inside_polygon(vec2(1.5, 2.5), &u));
        assert!(inside_polygon(vec2(0.5, 2.5), &u));
        assert!(inside_polygon(vec2(2.5, 2.5), &u));
        assert!(inside_polygon(vec2(1.5, 0.5), &u));
    }

    #[test]
    fn degenerate_polygons_enclose_nothing() {
        assert!(!inside_polygon(vec2(0.0, 0.0), &[]));
        assert!(!inside_polygon(vec2(0.5, 0.0), &[vec2(0.0, 0.0), vec2(1.0, 0.0)]));
    }

    #[test]
    fn union_of_overlapping_intervals_counts_the_overlap_once() {
        // [0, 1] ∪ [0.5, 1.5] ∪ [3, 3.2]
        let m = circular_union_measure(&[(0.5, 0.5), (1.0, 0.5), (3.1, 0.1)]);
        assert!((m - 1.7).abs() < 1e-12, "{m}");
        // Nested.
        let m = circular_union_measure(&[(1.0, 0.5), (1.0, 0.1)]);
        assert!((m - 1.0).abs() < 1e-12);
    }

    #[test]
    fn union_handles_intervals_across_the_seam() {
        // [−0.2, 0.2] and [6.0, 6.2] (≡ [−0.283, −0.083]) overlap across 0.
        let m = circular_union_measure(&[(0.0, 0.2), (6.1, 0.1)]);
        let left = 2.0 * PI - 6.0;
        assert!((m - (0.2 + left)).abs() < 1e-12, "{m}");
        // Angles far outside [0, 2π).
        let m = circular_union_measure(&[(-7.0 * PI, 0.3), (11.0 * PI, 0.3)]);
        assert!((m - 0.6).abs() < 1e-12);
    }

    #[test]
    fn union_reaches_the_full_circle() {
        assert_eq!(circular_union_measure(&[(0.3, PI)]), 2.0 * PI);
        let quarters: Vec<_> = (0..4).map(|k| (k as Real * PI / 2.0, PI / 4.0 + 1e-3)).collect();
        assert!((circular_union_measure(&quarters) - 2.0 * PI).abs() < 1e-12);
        assert_eq!(circular_union_measure(&[]), 0.0);
        assert_eq!(circular_union_measure(&[(1.0, 0.0), (2.0, -1.0)]), 0.0);
    }

    proptest! {
        #[test]
        fn union_matches_dense_sampling(raw in proptest::collection::vec((-10.0f64..10.0, 0.0f64..1.2), 0..12)) {
            let exact = circular_union_measure(&raw);
            let samples = 20_000;
            let hits = (0..samples)
                .filter(|k| {
                    let a = (*k as Real + 0.5) * 2.0 * PI / samples as Real;
                    raw.iter().any(|&(c, h)| crate::math::wrap_angle(a - c).abs() <= h)
                })
                .count();
            let sampled = hits as Real * 2.0 * PI / samples as Real;
            let tolerance = (2 * raw.len() + 1) as Real * 2.0 * PI / samples as Real;
            prop_assert!((exact - sampled).abs() <= tolerance, "exact {} sampled {}", exact, sampled);
        }

        #[test]
        fn segment_distance_is_never_beaten_by_a_sampled_point(
            p in (-5.0f64..5.0, -5.0f64..5.0), a in (-5.0f64..5.0, -5.0f64..5.0), b in (-5.0f64..5.0, -5.0f64..5.0)
        ) {
            let (p, a, b) = (vec2(p.0, p.1), vec2(a.0, a.1), vec2(b.0, b.1));
            let (d, q) = distance_point_segment(p, a, b);
            prop_assert!(((p - q).norm() - d).abs() < 1e-12);
            for k in 0..=100 {
                let s = a + (b - a) * (k as Real / 100.0);
                prop_assert!((p - s).norm() >= d - 1e-12);
            }
        }
    }
}
