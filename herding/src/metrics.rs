//! Per-step metrics (SPEC.md §6): D_P, D_S, consensus error, minimum inter-defender
//! distance, formation tracking error.

use crate::formation::Formation;
use crate::geometry::Disk;
use crate::math::{Real, Vec2, vec2, wrap_angle};

/// D_P = min_j max(|p_j − p_p| − ρ_p, 0); +∞ with no attackers.
pub fn distance_to_protected(attackers: &[Vec2], protected: &Disk) -> Real {
    attackers
        .iter()
        .map(|&p| ((p - protected.centre).norm() - protected.radius).max(0.0))
        .fold(Real::INFINITY, Real::min)
}

/// D_S = max(|c_att − p_s| − ρ_s, 0) with c_att the true swarm centre.
pub fn distance_to_safe(swarm_centre: Vec2, safe: &Disk) -> Real {
    ((swarm_centre - safe.centre).norm() - safe.radius).max(0.0)
}

/// The circular mean of angles, wrapped to [−π, π); 0 when the resultant vanishes.
fn circular_mean(angles: impl Iterator<Item = Real>) -> Real {
    let (s, c) = angles.fold((0.0, 0.0), |(s, c), a| (s + a.sin(), c + a.cos()));
    wrap_angle(s.atan2(c))
}

/// D_σ per parameter (x, y, φ, ζ, β): the mean over defenders of |θ_i − mean θ| (angles wrapped
/// about their circular mean). All zeros for no defenders.
pub fn consensus_error(estimates: &[Formation]) -> [Real; 5] {
    consensus_error_about(estimates, &mean_formation(estimates))
}

/// [`consensus_error`] with the estimates' [`mean_formation`] already computed (`mean`).
pub fn consensus_error_about(estimates: &[Formation], mean: &Formation) -> [Real; 5] {
    if estimates.is_empty() {
        return [0.0; 5];
    }
    let mean = mean.to_array();
    let mut sum = [0.0; 5];
    for theta in estimates {
        let t = theta.to_array();
        for k in 0..5 {
            let diff = if k == 2 { wrap_angle(t[k] - mean[k]) } else { t[k] - mean[k] };
            sum[k] += diff.abs();
        }
    }
    sum.map(|s| s / estimates.len() as Real)
}

/// The mean θ (circular mean for φ); the default θ for no estimates.
pub fn mean_formation(estimates: &[Formation]) -> Formation {
    if estimates.is_empty() {
        return Formation::default();
    }
    let n = estimates.len() as Real;
    let centroid = estimates.iter().fold(vec2(0.0, 0.0), |acc, t| acc + t.centroid) / n;
    Formation {
        centroid,
        heading: circular_mean(estimates.iter().map(|t| t.heading)),
        chord: estimates.iter().map(|t| t.chord).sum::<Real>() / n,
        opening: estimates.iter().map(|t| t.opening).sum::<Real>() / n,
    }
}

/// Minimum distance between any two defenders, m (+∞ for fewer than two).
pub fn min_pairwise_distance(positions: &[Vec2]) -> Real {
    // The square root is monotone and correctly rounded: the root of the least square is
    // the least root, to the last bit, with one root instead of N(N − 1)/2.
    let mut best = Real::INFINITY;
    for (i, a) in positions.iter().enumerate() {
        for b in &positions[i + 1..] {
            best = best.min((a - b).norm_squared());
        }
    }
    best.sqrt()
}

/// Mean |p_i − p_i*|, m, over the pairs present in both slices (0 for none).
pub fn tracking_error(positions: &[Vec2], slots: &[Vec2]) -> Real {
    let n = positions.len().min(slots.len());
    if n == 0 {
        return 0.0;
    }
    positions.iter().zip(slots).map(|(p, s)| (p - s).norm()).sum::<Real>() / n as Real
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn theta(x: Real, y: Real, phi: Real, zeta: Real, beta: Real) -> Formation {
        Formation::from_array([x, y, phi, zeta, beta])
    }

    #[test]
    fn protected_distance_is_the_nearest_attacker_outside_the_disk() {
        let area = Disk { centre: vec2(1.0, 0.0), radius: 2.0 };
        assert_eq!(distance_to_protected(&[vec2(11.0, 0.0), vec2(1.0, 5.0)], &area), 3.0);
        assert_eq!(distance_to_protected(&[vec2(11.0, 0.0), vec2(1.5, 0.0)], &area), 0.0);
        assert_eq!(distance_to_protected(&[], &area), Real::INFINITY);
    }

    #[test]
    fn safe_distance_is_zero_inside_the_safe_area() {
        let safe = Disk { centre: vec2(30.0, 0.0), radius: 2.0 };
        assert_eq!(distance_to_safe(vec2(30.0, 1.0), &safe), 0.0);
        assert!((distance_to_safe(vec2(33.0, 4.0), &safe) - 3.0).abs() < 1e-12);
    }

    #[test]
    fn consensus_error_is_mean_absolute_deviation_per_component() {
        let e = [theta(0.0, 0.0, 0.1, 1.0, 1.0), theta(2.0, 4.0, -0.1, 2.0, 1.0), theta(4.0, 2.0, 0.0, 3.0, 1.0)];
        let d = consensus_error(&e);
        // x: mean 2, deviations 2,0,2 → 4/3; y: mean 2 → 2,2,0 → 4/3; φ: mean 0 → 0.2/3;
        // ζ: mean 2 → 2/3; β: 0.
        let expected = [4.0 / 3.0, 4.0 / 3.0, 0.2 / 3.0, 2.0 / 3.0, 0.0];
        for k in 0..5 {
            assert!((d[k] - expected[k]).abs() < 1e-12, "component {k}: {} vs {}", d[k], expected[k]);
        }
    }

    #[test]
    fn heading_consensus_wraps_across_pi() {
        // Headings ±(π − 0.1): circular mean π, deviations 0.1 each (not π − 0.1).
        let e = [theta(0.0, 0.0, PI - 0.1, 1.0, 1.0), theta(0.0, 0.0, -PI + 0.1, 1.0, 1.0)];
        let m = mean_formation(&e);
        assert!((wrap_angle(m.heading - PI)).abs() < 1e-12, "{}", m.heading);
        assert!((consensus_error(&e)[2] - 0.1).abs() < 1e-12);
    }

    #[test]
    fn mean_formation_averages_linear_components() {
        let m = mean_formation(&[theta(1.0, 2.0, 0.2, 1.0, 2.0), theta(3.0, 0.0, 0.4, 2.0, 3.0)]);
        assert!((m.centroid - vec2(2.0, 1.0)).norm() < 1e-12);
        assert!((m.heading - 0.3).abs() < 1e-12);
        assert!((m.chord - 1.5).abs() < 1e-12);
        assert!((m.opening - 2.5).abs() < 1e-12);
    }

    #[test]
    fn min_pairwise_distance_finds_the_closest_pair() {
        let p = [vec2(0.0, 0.0), vec2(5.0, 0.0), vec2(5.0, 0.7), vec2(-3.0, 0.0)];
        assert!((min_pairwise_distance(&p) - 0.7).abs() < 1e-12);
        assert_eq!(min_pairwise_distance(&p[..1]), Real::INFINITY);
    }

    #[test]
    fn tracking_error_is_the_mean_slot_distance() {
        let p = [vec2(0.0, 0.0), vec2(1.0, 1.0)];
        let s = [vec2(3.0, 4.0), vec2(1.0, 1.0)];
        assert!((tracking_error(&p, &s) - 2.5).abs() < 1e-12);
        assert_eq!(tracking_error(&[], &[]), 0.0);
    }
}
