//! Analytic arc geometry (SPEC.md §5): never from the (possibly zig-zagged) slots.
//!
//! With δ = β'/(N − 1):
//! ```text
//! R_arc = ζ' / (2 sin(δ/2))              (a straight line as δ -> 0)
//! S_N   = sin(Nδ/2) / (N sin(δ/2))
//! s     = p_c + R_arc S_N e(φ)           (arc centre)
//! b     = s − R_arc e(φ)                 (bottom: the middle of the arc)
//! ```
//! Worked number: N = 8, ζ' = 2 m, β' = π/4 gives R_arc = 17.835 m, S_N = 0.96727 and
//! s 17.251 m ahead of p_c; at the closed opening 2π(N − 1)/N, S_N = 0 and s = p_c;
//! beyond it S_N < 0.

use super::Deployment;
use super::slots::realised;
use crate::math::{Real, Vec2, heading_vector};

/// The smallest sin(δ/2) used for R_arc, so that a straight chain has a finite, huge radius.
const MIN_HALF_ANGLE_SINE: Real = 1e-12;
/// Below this δ/2 the bottom offset R_arc (S_N − 1) uses its series, to avoid cancellation.
const SERIES_HALF_ANGLE: Real = 1e-4;

/// R_arc, S_N, arc centre s and bottom b of a deployment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArcGeometry {
    /// R_arc = ζ'/(2 sin(δ/2)), m (very large, finite, as δ -> 0).
    pub radius: Real,
    /// S_N = sin(Nδ/2)/(N sin(δ/2)).
    pub shape_factor: Real,
    /// s = p_c + R_arc S_N e(φ).
    pub centre: Vec2,
    /// b = s − R_arc e(φ).
    pub bottom: Vec2,
}

impl ArcGeometry {
    /// The arc of deployment `d` for `n` defenders (δ = 0, a straight line, for n < 2).
    /// Uses `d.opening` as given; see [`ArcGeometry::of_slots`] for the two-layer cap.
    pub fn of(d: &Deployment, n: usize) -> Self {
        let nf = n.max(1) as Real;
        let half_angle = if n < 2 { 0.0 } else { d.opening / (2.0 * (nf - 1.0)) };
        let sine = half_angle.sin();
        let radius = d.chord / (2.0 * sine.max(MIN_HALF_ANGLE_SINE));
        let series = half_angle < SERIES_HALF_ANGLE;
        let shape_factor = if series {
            1.0 - (nf * nf - 1.0) * half_angle * half_angle / 6.0
        } else {
            (nf * half_angle).sin() / (nf * sine)
        };
        // R_arc (S_N − 1), the signed distance from p_c to b along e(φ).
        let bottom_offset =
            if series { -d.chord * (nf * nf - 1.0) * half_angle / 12.0 } else { radius * (shape_factor - 1.0) };
        let forward = heading_vector(d.heading);
        Self {
            radius,
            shape_factor,
            centre: d.centroid + forward * (radius * shape_factor),
            bottom: d.centroid + forward * bottom_offset,
        }
    }

    /// The arc of the chain the slots realise: [`ArcGeometry::of`] after the two-layer
    /// cap of β' ([`super::slots::realised`]); `slot_spacing` is r_d1.
    pub fn of_slots(d: &Deployment, n: usize, slot_spacing: Real) -> Self {
        Self::of(&realised(d, n, slot_spacing), n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formation::slots::{closed_opening, slots};
    use crate::math::vec2;
    use std::f64::consts::PI;

    fn deployment(chord: Real, opening: Real) -> Deployment {
        Deployment { centroid: vec2(-4.0, 1.0), heading: -0.6, chord, opening }
    }

    #[test]
    fn narrow_arc_centre_lies_seventeen_metres_ahead() {
        // N = 8, ζ' = 2, β' = π/4: δ/2 = π/56, R = 2/(2 sin(π/56)) = 17.8347,
        // S_N = sin(π/7)/(8 sin(π/56)) = 0.967274, R S_N = 17.2510.
        let d = deployment(2.0, PI / 4.0);
        let arc = ArcGeometry::of(&d, 8);
        assert!((arc.radius - 17.8347).abs() < 1e-4, "{}", arc.radius);
        assert!((arc.shape_factor - 0.967274).abs() < 1e-6);
        let ahead = arc.centre - d.centroid;
        assert!((ahead.norm() - 17.2510).abs() < 1e-4, "{}", ahead.norm());
        assert!((ahead.normalize() - heading_vector(d.heading)).norm() < 1e-12);
    }

    #[test]
    fn single_layer_slots_lie_on_the_arc_circle() {
        for n in [3, 8, 9, 50] {
            for opening in [PI / 4.0, 2.0, PI, closed_opening(n), 2.0 * PI * (n as Real - 0.5) / n as Real] {
                let d = deployment(1.3, opening);
                let arc = ArcGeometry::of(&d, n);
                for s in slots(&d, n, 1.0) {
                    assert!(((s - arc.centre).norm() - arc.radius).abs() < 1e-8, "n {n} β' {opening}");
                }
                assert!(((arc.centre - arc.bottom) - heading_vector(d.heading) * arc.radius).norm() < 1e-8);
            }
        }
    }

    #[test]
    fn middle_slot_of_an_odd_team_is_the_bottom() {
        let d = deployment(2.0, 2.0);
        let arc = ArcGeometry::of(&d, 9);
        assert!((slots(&d, 9, 1.0)[4] - arc.bottom).norm() < 1e-9);
    }

    #[test]
    fn closed_polygon_has_its_centre_at_the_centroid_and_beyond_it_behind() {
        let d = deployment(2.0, closed_opening(8));
        let arc = ArcGeometry::of(&d, 8);
        assert!((arc.centre - d.centroid).norm() < 1e-9);
        assert!(arc.shape_factor.abs() < 1e-12);
        let wider = ArcGeometry::of(&deployment(2.0, 2.0 * PI * 7.5 / 8.0), 8);
        assert!(wider.shape_factor < 0.0);
        assert!((wider.centre - d.centroid).dot(&heading_vector(d.heading)) < 0.0);
    }

    #[test]
    fn straight_chain_has_a_huge_finite_radius_and_its_bottom_at_the_centroid() {
        for opening in [0.0, 1e-9, 1e-5] {
            let d = deployment(1.5, opening);
            let arc = ArcGeometry::of(&d, 8);
            assert!(arc.radius.is_finite() && arc.radius > 1e4);
            assert!(arc.centre.x.is_finite() && arc.centre.y.is_finite());
            // Sagitta of a chain of length 10.5 m: below 1e-4 m for δ <= 1e-5.
            assert!((arc.bottom - d.centroid).norm() < 1e-4, "{:?}", arc.bottom - d.centroid);
        }
        // Series and direct forms both give R (S_N − 1) ≈ −ζ'(N² − 1)(δ/2)/12 near the switch
        // (the neglected term is O(N² (δ/2)²) relative, below 1e-6).
        for half_angle in [0.99e-4, 1.01e-4] {
            let d = deployment(1.5, 7.0 * 2.0 * half_angle);
            let offset = (ArcGeometry::of(&d, 8).bottom - d.centroid).dot(&heading_vector(d.heading));
            let leading = -1.5 * 63.0 * half_angle / 12.0;
            assert!((offset - leading).abs() < 1e-9, "{offset} vs {leading}");
        }
    }

    #[test]
    fn slot_arc_uses_the_capped_opening_with_two_layers() {
        let d = deployment(0.6, 2.0 * PI * 7.5 / 8.0);
        let arc = ArcGeometry::of_slots(&d, 8, 1.0);
        assert!((arc.centre - d.centroid).norm() < 1e-9);
        assert_eq!(ArcGeometry::of_slots(&deployment(1.2, 5.0), 8, 1.0), ArcGeometry::of(&deployment(1.2, 5.0), 8));
    }
}
