//! Breach, surrounded and delivered (SPEC.md §6).
//!
//! All three are tested on whichever state the caller passes (the true state for
//! outcomes, estimates for the navigation system's flag).

use crate::geometry::{Disk, inside_polygon};
use crate::math::Vec2;
use crate::strings::Strings;

/// Any attacker with |p_j − p_p| <= ρ_p.
pub fn breached(attackers: &[Vec2], protected: &Disk) -> bool {
    attackers.iter().any(|&p| protected.contains(p))
}

/// Closed loop, and every attacker inside the polygon of the defenders in index order
/// (non-zero winding, the 1e-9 edge band counts as outside). `strings` must be those of
/// `defenders`. With no attackers a closed loop surrounds vacuously.
pub fn surrounded(defenders: &[Vec2], strings: &Strings, attackers: &[Vec2]) -> bool {
    strings.closed_loop() && attackers.iter().all(|&p| inside_polygon(p, defenders))
}

/// Surrounded and the swarm centre within ρ_s of p_s.
pub fn delivered(is_surrounded: bool, swarm_centre: Vec2, safe: &Disk) -> bool {
    is_surrounded && safe.contains(swarm_centre)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{heading_vector, vec2};
    use std::f64::consts::PI;

    fn protected() -> Disk {
        Disk { centre: vec2(0.0, 0.0), radius: 2.0 }
    }

    #[test]
    fn breach_is_inclusive_at_the_protected_radius() {
        assert!(breached(&[vec2(10.0, 0.0), vec2(0.0, 2.0)], &protected()));
        assert!(!breached(&[vec2(10.0, 0.0), vec2(0.0, 2.0001)], &protected()));
        assert!(!breached(&[], &protected()));
    }

    fn ring(n: usize, radius: f64) -> Vec<Vec2> {
        (0..n).map(|i| heading_vector(2.0 * PI * i as f64 / n as f64) * radius).collect()
    }

    #[test]
    fn closed_ring_surrounds_attackers_inside_it() {
        let d = ring(8, 3.0); // side 2 · 3 sin(π/8) = 2.30 m
        let s = Strings::of(&d, 3.15);
        assert!(s.closed_loop());
        assert!(surrounded(&d, &s, &[vec2(0.5, 0.5), vec2(-1.0, 0.0)]));
        // Within 3 m of the centre but beyond the edge midpoint (apothem 3 cos(π/8) = 2.77 m).
        assert!(!surrounded(&d, &s, &[vec2(0.5, 0.5), heading_vector(PI / 8.0) * 2.85]));
        assert!(surrounded(&d, &s, &[heading_vector(PI / 8.0) * 2.7]));
    }

    #[test]
    fn open_ring_surrounds_nothing() {
        let mut d = ring(8, 3.0);
        d[3] *= 2.0;
        let s = Strings::of(&d, 3.15);
        assert!(!s.closed_loop());
        assert!(!surrounded(&d, &s, &[vec2(0.0, 0.0)]));
    }

    #[test]
    fn a_radius_test_would_differ_from_containment() {
        // A long thin loop: the point is within 3 m of the centroid but outside the polygon.
        let d =
            vec![vec2(-3.0, 0.0), vec2(-1.0, -0.5), vec2(1.0, -0.5), vec2(3.0, 0.0), vec2(1.0, 0.5), vec2(-1.0, 0.5)];
        let s = Strings::of(&d, 3.15);
        assert!(s.closed_loop());
        assert!(!surrounded(&d, &s, &[vec2(0.0, 1.0)]));
        assert!(surrounded(&d, &s, &[vec2(0.0, 0.2)]));
    }

    #[test]
    fn delivery_needs_both_surround_and_the_safe_area() {
        let safe = Disk { centre: vec2(30.0, 0.0), radius: 2.0 };
        assert!(delivered(true, vec2(31.5, 1.0), &safe));
        assert!(!delivered(false, vec2(31.5, 1.0), &safe));
        assert!(!delivered(true, vec2(33.0, 0.0), &safe));
    }
}
