//! The non-escape angle φ_nea (SPEC.md §6): how much of the swarm's escape
//! directions the formation blocks, with its validity cases.
//!
//! With c, r_att the swarm centre and radius, e_1, e_N the actual positions of the first
//! and last defender, and s, b, R_arc the analytic arc of the deployment ([`ArcGeometry`]):
//! 1. validity ([`is_valid`]): valid if |s − c| <= R_arc; else valid if the direction of
//!    −(c − b) lies on the shorter arc between the directions of (c − e_1) and (c − e_N);
//!    else, if the direction of (c − b) lies on that arc, valid iff e(φ)·(c − b) > 0;
//!    otherwise the swarm flanked or passed the formation and φ_nea = 0;
//! 2. viewpoint ([`viewpoint`]): o = c when β' R_arc >= π (r_da + r_att), β' >= π and
//!    |s − c| <= R_arc (r_da = |p_c − c|); otherwise the point r_att beyond c on the ray
//!    p_c → c (direction e(φ) when r_da < 1e-6);
//! 3. every defender is a disk of radius ρ_d = 1.05 r_str/2, seen from o under the
//!    half-angle asin(min(1, ρ_d/|p_i − o|)); φ_nea is the exact measure of the union
//!    ([`blocked_angle`]), set to 2π when >= 1.99π.
//!
//! The arc is taken from the deployment as given: pass
//! [`crate::formation::slots::realised`] of it so that the arc is the one the slots realise.

use std::f64::consts::PI;

use crate::formation::{ArcGeometry, Deployment};
use crate::geometry::circular_union_measure;
use crate::math::{Real, Vec2, bearing, heading_vector, unit, wrap_angle};

/// The string tolerance in ρ_d = 1.05 r_str/2: touching disks close a string.
pub const DISK_TOLERANCE: Real = 1.05;
/// φ_nea at or above this fraction of 2π counts as the full circle.
pub const FULL_COVER_FRACTION: Real = 0.995;
/// Below this r_da the ray p_c → c is replaced by e(φ), m.
const MIN_RAY_LENGTH: Real = 1e-6;

/// Inputs of φ_nea.
#[derive(Clone, Copy, Debug)]
pub struct NonEscapeInputs<'a> {
    /// c: swarm centre, m.
    pub swarm_centre: Vec2,
    /// r_att: swarm radius, m.
    pub swarm_radius: Real,
    /// Actual defender positions in index order.
    pub defenders: &'a [Vec2],
    /// The deployed formation (p_c, φ, ζ', β') whose analytic arc is used.
    pub deployment: &'a Deployment,
    /// Nominal barrier threshold r_str, m (disks of radius 1.05 r_str/2).
    pub barrier_threshold: Real,
}

/// ρ_d = 1.05 r_str/2, the radius of each defender's blocking disk, m.
pub fn defender_disk_radius(barrier_threshold: Real) -> Real {
    DISK_TOLERANCE * barrier_threshold / 2.0
}

/// Whether the direction `test` lies on the shorter arc between directions `from` and
/// `to` (all in rad; the end points belong to the arc).
fn on_shorter_arc(test: Real, from: Real, to: Real) -> bool {
    let span = wrap_angle(to - from);
    let offset = wrap_angle(test - from);
    if span >= 0.0 { (0.0..=span).contains(&offset) } else { (span..=0.0).contains(&offset) }
}

/// The direction of `v` (of (1, 0) when |v| < 1e-9, as SPEC `unit`).
fn direction(v: Vec2) -> Real {
    bearing(unit(v))
}

/// Validity (SPEC.md §6 step 1) of a swarm centred at `swarm_centre` for the arc `arc`
/// facing `heading`, with `first` and `last` the actual positions of defenders 1 and N.
pub fn is_valid(swarm_centre: Vec2, first: Vec2, last: Vec2, arc: &ArcGeometry, heading: Real) -> bool {
    let c = swarm_centre;
    if (arc.centre - c).norm() <= arc.radius {
        return true;
    }
    let from = direction(c - first);
    let to = direction(c - last);
    if on_shorter_arc(direction(arc.bottom - c), from, to) {
        return true;
    }
    on_shorter_arc(direction(c - arc.bottom), from, to) && heading_vector(heading).dot(&(c - arc.bottom)) > 0.0
}

/// The viewpoint o (SPEC.md §6 step 2).
pub fn viewpoint(swarm_centre: Vec2, swarm_radius: Real, deployment: &Deployment, arc: &ArcGeometry) -> Vec2 {
    let c = swarm_centre;
    let to_swarm = c - deployment.centroid;
    let r_da = to_swarm.norm();
    let opening = deployment.opening;
    let enclosing =
        opening * arc.radius >= PI * (r_da + swarm_radius) && opening >= PI && (arc.centre - c).norm() <= arc.radius;
    if enclosing {
        return c;
    }
    let ray = if r_da < MIN_RAY_LENGTH { heading_vector(deployment.heading) } else { to_swarm / r_da };
    c + ray * swarm_radius
}

/// The exact measure (rad, in [0, 2π]) of the directions from `viewpoint` blocked by
/// disks of radius `disk_radius` at `defenders`, each seen under the half-angle
/// asin(min(1, ρ_d/|p_i − o|)) (a disk containing o blocks a half-plane). No snapping.
pub fn blocked_angle(viewpoint: Vec2, defenders: &[Vec2], disk_radius: Real) -> Real {
    let intervals: Vec<(Real, Real)> = defenders
        .iter()
        .map(|&p| {
            let rel = p - viewpoint;
            let distance = rel.norm();
            let ratio = if distance > 0.0 { (disk_radius / distance).min(1.0) } else { 1.0 };
            (direction(rel), ratio.asin())
        })
        .collect();
    circular_union_measure(&intervals)
}

/// φ_nea in [0, 2π]: 0 when invalid, 2π when >= 1.99π.
pub fn non_escape_angle(inputs: &NonEscapeInputs<'_>) -> Real {
    let defenders = inputs.defenders;
    let (Some(&first), Some(&last)) = (defenders.first(), defenders.last()) else {
        return 0.0;
    };
    let d = inputs.deployment;
    let arc = ArcGeometry::of(d, defenders.len());
    if !is_valid(inputs.swarm_centre, first, last, &arc, d.heading) {
        return 0.0;
    }
    let o = viewpoint(inputs.swarm_centre, inputs.swarm_radius, d, &arc);
    let angle = blocked_angle(o, defenders, defender_disk_radius(inputs.barrier_threshold));
    if angle >= FULL_COVER_FRACTION * 2.0 * PI { 2.0 * PI } else { angle }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formation::slots::{closed_opening, slots};
    use crate::math::vec2;
    use proptest::prelude::*;

    const R_STR: Real = 3.0;

    fn arc_deployment(chord: Real, opening: Real) -> Deployment {
        Deployment { centroid: vec2(0.0, 0.0), heading: 0.0, chord, opening }
    }

    fn angle_for(c: Vec2, r_att: Real, d: &Deployment, n: usize) -> Real {
        let defenders = slots(d, n, 1.0);
        non_escape_angle(&NonEscapeInputs {
            swarm_centre: c,
            swarm_radius: r_att,
            defenders: &defenders,
            deployment: d,
            barrier_threshold: R_STR,
        })
    }

    /// Fraction of `samples` directions from `o` whose ray meets a disk (a disk containing
    /// `o` blocks the half-plane toward its centre), times 2π.
    fn sampled_blocked_angle(o: Vec2, defenders: &[Vec2], radius: Real, samples: usize) -> Real {
        let hits = (0..samples)
            .filter(|k| {
                let u = heading_vector((*k as Real + 0.5) * 2.0 * PI / samples as Real);
                defenders.iter().any(|&p| {
                    let rel = p - o;
                    let along = u.dot(&rel);
                    if rel.norm() <= radius { along >= 0.0 } else { along >= 0.0 && (rel - u * along).norm() <= radius }
                })
            })
            .count();
        hits as Real * 2.0 * PI / samples as Real
    }

    #[test]
    fn disk_radius_is_the_tolerant_half_threshold() {
        assert!((defender_disk_radius(3.0) - 1.575).abs() < 1e-15);
    }

    #[test]
    fn shorter_arc_test_handles_the_seam() {
        assert!(on_shorter_arc(0.1, -0.2, 0.3));
        assert!(on_shorter_arc(0.1, 0.3, -0.2));
        assert!(!on_shorter_arc(1.0, -0.2, 0.3));
        assert!(on_shorter_arc(PI, 3.0, -3.0));
        assert!(!on_shorter_arc(0.0, 3.0, -3.0));
    }

    #[test]
    fn validity_follows_the_three_cases() {
        // A hand-made arc: bottom at the origin, centre (10, 0), R = 10, facing +x.
        let arc = ArcGeometry { radius: 10.0, shape_factor: 0.5, centre: vec2(10.0, 0.0), bottom: vec2(0.0, 0.0) };
        // Case 1: inside the arc circle, whatever the ends.
        assert!(is_valid(vec2(15.0, 3.0), vec2(100.0, 0.0), vec2(100.0, 1.0), &arc, 0.0));
        // Case 2: c = (−12, 0); c − e_1 = (8, −5), c − e_N = (8, 5) span direction 0,
        // which is the direction of −(c − b) = (12, 0).
        assert!(is_valid(vec2(-12.0, 0.0), vec2(-20.0, 5.0), vec2(-20.0, -5.0), &arc, 0.0));
        // Case 3: c = (25, 0), ends behind it: the arc spans direction 0 = direction of c − b,
        // valid since e(φ)·(c − b) = 25 > 0; facing the other way it is not.
        assert!(is_valid(vec2(25.0, 0.0), vec2(5.0, 8.0), vec2(5.0, -8.0), &arc, 0.0));
        assert!(!is_valid(vec2(25.0, 0.0), vec2(5.0, 8.0), vec2(5.0, -8.0), &arc, PI));
        // Neither: c = (0, −25), c − e_1 = (5, −5) and c − e_N = (5, 5) span direction 0,
        // while −(c − b) points at π/2 and c − b at −π/2.
        assert!(!is_valid(vec2(0.0, -25.0), vec2(-5.0, -20.0), vec2(-5.0, -30.0), &arc, 0.0));
    }

    #[test]
    fn swarm_behind_the_formation_gives_zero() {
        let d = arc_deployment(2.0, PI / 2.0);
        assert_eq!(angle_for(vec2(-20.0, 0.0), 2.0, &d, 8), 0.0);
        assert_eq!(angle_for(vec2(-6.0, 3.0), 2.0, &d, 8), 0.0);
    }

    #[test]
    fn swarm_flanking_beside_the_formation_gives_zero() {
        let d = arc_deployment(2.0, PI / 2.0);
        assert_eq!(angle_for(vec2(0.0, 30.0), 2.0, &d, 8), 0.0);
        assert_eq!(angle_for(vec2(-2.0, -25.0), 2.0, &d, 8), 0.0);
    }

    #[test]
    fn swarm_in_front_of_an_arc_is_seen_from_beyond_its_centre() {
        let d = arc_deployment(2.0, PI / 2.0);
        let n = 8;
        let c = vec2(20.0, 1.0);
        let r_att = 2.0;
        let defenders = slots(&d, n, 1.0);
        let arc = ArcGeometry::of(&d, n);
        assert!(is_valid(c, defenders[0], defenders[n - 1], &arc, d.heading));
        let o = viewpoint(c, r_att, &d, &arc);
        assert!((o - (c + c.normalize() * r_att)).norm() < 1e-12);
        let phi = angle_for(c, r_att, &d, n);
        assert!(phi > 0.3 && phi < PI, "{phi}");
        assert!((phi - blocked_angle(o, &defenders, 1.575)).abs() < 1e-12);
        assert!((phi - sampled_blocked_angle(o, &defenders, 1.575, 20_000)).abs() < 0.01);
    }

    #[test]
    fn swarm_inside_the_arc_circle_is_valid() {
        // A narrow arc whose circle (centre 7.79 m ahead, R 8.93 m) contains c.
        let d = arc_deployment(2.0, PI / 2.0);
        let arc = ArcGeometry::of(&d, 8);
        assert!(angle_for(arc.centre, 1.0, &d, 8) > 0.0);
    }

    #[test]
    fn closed_ring_around_the_swarm_gives_the_full_circle() {
        let n = 8;
        let d = arc_deployment(2.0, closed_opening(n));
        let arc = ArcGeometry::of(&d, n);
        assert_eq!(viewpoint(vec2(0.3, 0.0), 1.0, &d, &arc), vec2(0.3, 0.0));
        assert_eq!(angle_for(vec2(0.3, 0.0), 1.0, &d, n), 2.0 * PI);
    }

    #[test]
    fn ring_with_gaps_blocks_the_sum_of_its_disk_angles() {
        // ζ' = 3.3: R = 3.3/(2 sin(π/8)) = 4.3117 m, each disk seen under 2 asin(1.575/R),
        // 8 · 2 · 0.37405 = 5.985 rad < 1.99π, no overlaps.
        let n = 8;
        let d = arc_deployment(3.3, closed_opening(n));
        let radius = 3.3 / (2.0 * (PI / 8.0).sin());
        let expected = 16.0 * (1.575 / radius).asin();
        let phi = angle_for(vec2(0.0, 0.0), 1.0, &d, n);
        assert!((phi - expected).abs() < 1e-9, "{phi} vs {expected}");
        assert!(phi < 1.99 * PI);
    }

    #[test]
    fn nearly_full_cover_snaps_to_the_full_circle() {
        // ζ' chosen so that the gaps total less than 0.01π: 16 asin(ρ_d/R) = 1.995π.
        let n = 8;
        let half = 1.995 * PI / 16.0;
        let radius = 1.575 / half.sin();
        let chord = radius * 2.0 * (PI / 8.0).sin();
        let d = arc_deployment(chord, closed_opening(n));
        let defenders = slots(&d, n, 1.0);
        assert!(blocked_angle(vec2(0.0, 0.0), &defenders, 1.575) < 2.0 * PI - 1e-3);
        assert_eq!(angle_for(vec2(0.0, 0.0), 1.0, &d, n), 2.0 * PI);
    }

    #[test]
    fn no_defenders_block_nothing() {
        let d = arc_deployment(2.0, 2.0);
        let inputs = NonEscapeInputs {
            swarm_centre: vec2(5.0, 0.0),
            swarm_radius: 1.0,
            defenders: &[],
            deployment: &d,
            barrier_threshold: R_STR,
        };
        assert_eq!(non_escape_angle(&inputs), 0.0);
    }

    proptest! {
        #[test]
        fn blocked_angle_matches_ray_sampling(
            o in (-3.0f64..3.0, -3.0f64..3.0),
            raw in proptest::collection::vec((-12.0f64..12.0, -12.0f64..12.0), 1..10),
        ) {
            let o = vec2(o.0, o.1);
            let defenders: Vec<Vec2> = raw.iter().map(|&(x, y)| vec2(x, y)).collect();
            let exact = blocked_angle(o, &defenders, 1.575);
            let samples = 20_000;
            let sampled = sampled_blocked_angle(o, &defenders, 1.575, samples);
            let tolerance = (2 * defenders.len() + 1) as Real * 2.0 * PI / samples as Real;
            prop_assert!((exact - sampled).abs() <= tolerance, "exact {} sampled {}", exact, sampled);
        }

        #[test]
        fn phi_nea_stays_in_range(
            cx in -30.0f64..30.0, cy in -30.0f64..30.0, r_att in 0.5f64..5.0,
            chord in 0.5f64..3.0, opening in (PI / 4.0)..(2.0 * PI * 7.5 / 8.0), heading in -PI..PI,
        ) {
            let d = Deployment { centroid: vec2(1.0, -1.0), heading, chord, opening };
            let phi = angle_for(vec2(cx, cy), r_att, &d, 8);
            prop_assert!((0.0..=2.0 * PI).contains(&phi));
            prop_assert!(phi == 2.0 * PI || phi < 1.99 * PI);
        }
    }
}
