//! Slot positions: where each defender stands for a deployment (p_c, φ, ζ', β')
//! (SPEC.md §5, paper Appendix A as settled there).
//!
//! With δ = β'/(N − 1) and i = 1..N (0-based k = i − 1 in code):
//! ```text
//! ψ_i  = φ + π/2 + (2i − N − 2) β' / (2(N − 1))
//! q_1  = 0,   q_i = q_(i−1) − ζ' e(ψ_i)
//! two layers when ζ' < r_d1:
//!   q_i += (−1)^(i+1) D_r e(ψ_i + δ/2 + π/2),   D_r = sqrt(r_d1² − ζ'²) / (2 cos(δ/2))
//!   and β' is capped at the closed value 2π(N − 1)/N
//! p_i* = p_c + q_i − mean_k q_k
//! ```
//! The chain turns by δ at every vertex, so its vertices lie on a circle of radius
//! R_arc = ζ'/(2 sin(δ/2)) whose centre is on the +φ side (the concave side faces φ);
//! it closes into a regular N-gon at β' = 2π(N − 1)/N. Odd slots (1-based) move out
//! along their vertex bisector, even ones in, which keeps consecutive slots exactly
//! r_d1 apart: |Δ|² = ζ'² + 4 D_r² cos²(δ/2) = r_d1².
//!
//! [`slots`] evaluates the chain as written (O(N)); [`slot`] gives one slot in O(1)
//! from the circle form ([`SlotFrame`] shares a deployment's part between its slots), and
//! the tests check they agree.
//!
//! ```
//! use herding::formation::{slots::slots, Deployment};
//! use herding::math::vec2;
//! use std::f64::consts::PI;
//! let n = 8;
//! let closed = Deployment { centroid: vec2(1.0, 2.0), heading: 0.3, chord: 2.0, opening: 2.0 * PI * 7.0 / 8.0 };
//! let p = slots(&closed, n, 1.0);
//! let radius = 2.0 / (2.0 * (PI / 8.0).sin()); // 2.613 m
//! assert!(p.iter().all(|s| ((s - closed.centroid).norm() - radius).abs() < 1e-9));
//! ```
//! Pure: no I/O, no clock, no randomness.

use std::f64::consts::PI;

use super::Deployment;
use crate::math::{Real, Vec2, heading_vector, rotate, vec2};

/// Below this half-angle δ/2 the circle form switches to its straight-line series.
const STRAIGHT_HALF_ANGLE: Real = 1e-6;

/// The opening 2π(N − 1)/N at which the chain closes into a regular polygon.
pub fn closed_opening(n: usize) -> Real {
    let n = n as Real;
    2.0 * PI * (n - 1.0) / n
}

/// Whether the deployment uses two layers: ζ' < r_d1.
pub fn is_two_layer(chord: Real, slot_spacing: Real) -> bool {
    chord < slot_spacing
}

/// β' as the slots realise it: capped at [`closed_opening`] while two layers are active.
pub fn layered_opening(chord: Real, opening: Real, n: usize, slot_spacing: Real) -> Real {
    if is_two_layer(chord, slot_spacing) { opening.min(closed_opening(n)) } else { opening }
}

/// The deployment with β' replaced by [`layered_opening`]: what the slots realise. Pass
/// this one to [`super::ArcGeometry::of`] and the non-escape angle so that they describe
/// the same chain as the slots.
pub fn realised(d: &Deployment, n: usize, slot_spacing: Real) -> Deployment {
    Deployment { opening: layered_opening(d.chord, d.opening, n, slot_spacing), ..*d }
}

/// The angle between consecutive chords, δ = β'/(N − 1) (0 for N < 2).
fn turn_angle(opening: Real, n: usize) -> Real {
    if n < 2 { 0.0 } else { opening / (n - 1) as Real }
}

/// The two-layer offset D_r = sqrt(r_d1² − ζ'²)/(2 cos(δ/2)), 0 when ζ' >= r_d1;
/// δ uses the capped opening of [`layered_opening`].
pub fn layer_offset(chord: Real, opening: Real, n: usize, slot_spacing: Real) -> Real {
    if !is_two_layer(chord, slot_spacing) {
        return 0.0;
    }
    let delta = turn_angle(layered_opening(chord, opening, n, slot_spacing), n);
    (slot_spacing * slot_spacing - chord * chord).sqrt() / (2.0 * (delta / 2.0).cos())
}

/// (−1)^(i+1) for the 1-based i = k + 1: +1 on the convex (outer) layer.
fn alternating_sign(k: usize) -> Real {
    if k % 2 == 1 { -1.0 } else { 1.0 }
}

/// ψ_k (0-based k = i − 1): the direction whose opposite the chain steps along into slot k.
fn chord_direction(heading: Real, delta: Real, n: usize, k: usize) -> Real {
    heading + PI / 2.0 + (k as Real - n as Real / 2.0) * delta
}

/// p_i* for i = 1..N (0-based here) of the deployment `d` for `n` defenders;
/// `slot_spacing` is r_d1 (two layers when ζ' < r_d1). Evaluates the chain of SPEC.md §5.
pub fn slots(d: &Deployment, n: usize, slot_spacing: Real) -> Vec<Vec2> {
    if n < 2 {
        return vec![d.centroid; n];
    }
    let opening = layered_opening(d.chord, d.opening, n, slot_spacing);
    let delta = turn_angle(opening, n);
    let offset = layer_offset(d.chord, opening, n, slot_spacing);
    let mut chain = Vec::with_capacity(n);
    let mut q = vec2(0.0, 0.0);
    for k in 0..n {
        let psi = chord_direction(d.heading, delta, n, k);
        if k > 0 {
            q -= heading_vector(psi) * d.chord;
        }
        let sign = alternating_sign(k);
        chain.push(q + heading_vector(psi + delta / 2.0 + PI / 2.0) * (sign * offset));
    }
    let mean = chain.iter().fold(vec2(0.0, 0.0), |acc, q| acc + q) / n as Real;
    chain.into_iter().map(|q| d.centroid + q - mean).collect()
}

/// p_i* of one defender (0-based `i` < `n`) in O(1), equal to `slots(d, n, slot_spacing)[i]`
/// up to rounding; [`SlotFrame::slot`] of [`SlotFrame::of`] (which see).
pub fn slot(d: &Deployment, n: usize, i: usize, slot_spacing: Real) -> Vec2 {
    SlotFrame::of(d, n, slot_spacing).slot(i)
}

/// What every slot of one deployment shares, computed once: [`slot`] for many `i`
/// without repeating the deployment's sines and cosines (the same numbers to the last
/// bit as [`slot`], which is this).
///
/// Circle form: with x = δ/2, u = i − (N − 1)/2, S_N = sin(Nx)/(N sin x) and
/// R = ζ'/(2 sin x), the single-layer slot is
/// `p_c + R (S_N − cos 2ux) e(φ) − R sin(2ux) e(φ + π/2)`; the layer offset adds
/// `±D_r e(φ + π + 2ux)` minus its mean, the alternating geometric sum
/// `(D_r/N) R(φ + π) (cos(Nx)/cos x, 0)` for odd N and `(0, −sin(Nx)/cos x)` for even N.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SlotFrame {
    /// The deployment (p_c, φ, ζ', β').
    deployment: Deployment,
    /// N.
    n: usize,
    /// x = δ/2.
    half_turn: Real,
    /// ζ' x (the straight-line series) or the circle's R, and S_N (the circle form).
    scale: Real,
    /// S_N (circle form only).
    shape: Real,
    /// e(φ) and e(φ + π/2).
    along_axis: Vec2,
    lateral_axis: Vec2,
    /// D_r (0: one layer) and the mean of the alternating offsets.
    offset: Real,
    offset_mean: Vec2,
    /// The defender on the chain's first slot ([`with_chain_start`](Self::with_chain_start)).
    chain_start: usize,
}

impl SlotFrame {
    /// The frame of deployment `d` for `n` defenders, `slot_spacing` r_d1.
    pub fn of(d: &Deployment, n: usize, slot_spacing: Real) -> Self {
        let opening = layered_opening(d.chord, d.opening, n, slot_spacing);
        let x = turn_angle(opening, n) / 2.0;
        let nf = n as Real;
        let (scale, shape) = if n < 2 {
            (0.0, 0.0)
        } else if x < STRAIGHT_HALF_ANGLE {
            (d.chord * x, 0.0)
        } else {
            (d.chord / (2.0 * x.sin()), (nf * x).sin() / (nf * x.sin()))
        };
        let offset = if n < 2 { 0.0 } else { layer_offset(d.chord, opening, n, slot_spacing) };
        let offset_mean = if offset == 0.0 {
            Vec2::zeros()
        } else {
            let alternating_sum =
                if n % 2 == 1 { vec2((nf * x).cos() / x.cos(), 0.0) } else { vec2(0.0, -(nf * x).sin() / x.cos()) };
            rotate(alternating_sum, d.heading + PI) * (offset / nf)
        };
        Self {
            deployment: *d,
            n,
            half_turn: x,
            scale,
            shape,
            along_axis: heading_vector(d.heading),
            lateral_axis: heading_vector(d.heading + PI / 2.0),
            offset,
            offset_mean,
            chain_start: 0,
        }
    }

    /// The same frame with defender `first` on the chain's first slot: defender i takes
    /// chain slot (i − first) mod N, so the chain runs first, first + 1, …, N − 1, 0, …,
    /// first − 1, and its two ends (the gap of an open chain) are defenders first − 1 and
    /// first. 0 is SPEC.md §5's chain (defender i on slot i); a team renumbers its chain
    /// to re-open a closed loop where two defenders already stand apart, instead of
    /// turning the whole loop ([`crate::world::MissionContext::chain_start`]).
    pub fn with_chain_start(self, first: usize) -> Self {
        Self { chain_start: if self.n == 0 { 0 } else { first % self.n }, ..self }
    }

    /// The defender on the chain's first slot.
    pub fn chain_start(&self) -> usize {
        self.chain_start
    }

    /// The deployment the frame was made for.
    pub fn deployment(&self) -> &Deployment {
        &self.deployment
    }

    /// p_i* of defender `i` (0-based, < N).
    pub fn slot(&self, i: usize) -> Vec2 {
        let (d, n, x) = (&self.deployment, self.n, self.half_turn);
        debug_assert!(i < n.max(1), "slot index {i} out of range for {n} defenders");
        if n < 2 {
            return d.centroid;
        }
        let i = (i + n - self.chain_start) % n;
        let nf = n as Real;
        let u = i as Real - (nf - 1.0) / 2.0;
        let (along, lateral) = if x < STRAIGHT_HALF_ANGLE {
            (self.scale * (u * u - (nf * nf - 1.0) / 12.0), d.chord * u)
        } else {
            (self.scale * (self.shape - (2.0 * u * x).cos()), self.scale * (2.0 * u * x).sin())
        };
        let single = d.centroid + self.along_axis * along - self.lateral_axis * lateral;
        if self.offset == 0.0 {
            return single;
        }
        let sign = alternating_sign(i);
        let own = heading_vector(d.heading + PI + 2.0 * u * x) * (sign * self.offset);
        single + own - self.offset_mean
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn deployment(chord: Real, opening: Real) -> Deployment {
        Deployment { centroid: vec2(3.0, -2.0), heading: 0.9, chord, opening }
    }

    fn mean(points: &[Vec2]) -> Vec2 {
        points.iter().fold(vec2(0.0, 0.0), |a, p| a + p) / points.len() as Real
    }

    #[test]
    fn three_slots_match_hand_computed_chain() {
        // N = 3, ζ' = 2, β' = π/2, φ = 0, p_c = 0: δ = π/4, ψ_2 = 3π/8, ψ_3 = 5π/8;
        // q = 0, (−0.765367, −1.847759), (0, −3.695518); mean (−0.255122, −1.847759).
        let d = Deployment { centroid: vec2(0.0, 0.0), heading: 0.0, chord: 2.0, opening: PI / 2.0 };
        let p = slots(&d, 3, 1.0);
        let expected = [vec2(0.255122, 1.847759), vec2(-0.510245, 0.0), vec2(0.255122, -1.847759)];
        for (got, want) in p.iter().zip(expected) {
            assert!((got - want).norm() < 1e-6, "{got:?} vs {want:?}");
        }
    }

    #[test]
    fn single_layer_chords_equal_the_deployment_chord() {
        for n in [3, 8, 9, 50] {
            for opening in [PI / 4.0, 1.3, PI, closed_opening(n), 2.0 * PI * (n as Real - 0.5) / n as Real] {
                let d = deployment(1.7, opening);
                let p = slots(&d, n, 1.0);
                for k in 1..n {
                    assert!(((p[k] - p[k - 1]).norm() - 1.7).abs() < 1e-9, "n {n} β' {opening} k {k}");
                }
                assert!((mean(&p) - d.centroid).norm() < 1e-9);
            }
        }
    }

    #[test]
    fn closed_opening_gives_a_regular_polygon_about_the_centroid() {
        for n in [3, 7, 8, 30] {
            let d = deployment(2.0, closed_opening(n));
            let p = slots(&d, n, 1.0);
            assert!(((p[n - 1] - p[0]).norm() - 2.0).abs() < 1e-9, "closing chord, n {n}");
            let circumradius = 2.0 / (2.0 * (PI / n as Real).sin());
            for s in &p {
                assert!(((s - d.centroid).norm() - circumradius).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn opening_faces_the_heading() {
        // The ends are further along e(φ) than the middle (concave side toward φ).
        let d = deployment(2.0, PI / 2.0);
        let p = slots(&d, 9, 1.0);
        let ahead = |s: &Vec2| (s - d.centroid).dot(&heading_vector(d.heading));
        assert!(ahead(&p[0]) > ahead(&p[4]) + 1.0);
        assert!(ahead(&p[8]) > ahead(&p[4]) + 1.0);
    }

    #[test]
    fn two_layer_slots_are_exactly_the_slot_spacing_apart() {
        for n in [3, 8, 9, 50] {
            for opening in [PI / 4.0, 1.0, PI, 5.0, closed_opening(n)] {
                let d = deployment(0.6, opening);
                let p = slots(&d, n, 1.0);
                for k in 1..n {
                    assert!(((p[k] - p[k - 1]).norm() - 1.0).abs() < 1e-9, "n {n} β' {opening} k {k}");
                }
                assert!((mean(&p) - d.centroid).norm() < 1e-9);
            }
        }
    }

    #[test]
    fn two_layer_offset_matches_formula_and_vanishes_for_wide_chords() {
        // ζ' = 0.6, N = 8, β' = 7π/4 (closed): δ = π/4, D_r = 0.8/(2 cos(π/8)) = 0.432956.
        assert!((layer_offset(0.6, 7.0 * PI / 4.0, 8, 1.0) - 0.432956).abs() < 1e-6);
        assert_eq!(layer_offset(1.0, 2.0, 8, 1.0), 0.0);
        assert_eq!(layer_offset(2.5, 2.0, 8, 1.0), 0.0);
    }

    #[test]
    fn two_layers_put_odd_slots_on_the_convex_side() {
        let n = 8;
        let d = deployment(0.6, closed_opening(n));
        let p = slots(&d, n, 1.0);
        let offset = layer_offset(0.6, d.opening, n, 1.0);
        let circumradius = 0.6 / (2.0 * (PI / n as Real).sin());
        for (k, s) in p.iter().enumerate() {
            let r = (s - d.centroid).norm();
            let expected = if k % 2 == 0 { circumradius + offset } else { circumradius - offset };
            assert!((r - expected).abs() < 1e-9, "slot {k}: {r} vs {expected}");
        }
    }

    #[test]
    fn two_layers_cap_the_opening_at_the_closed_value() {
        let n = 8;
        let wide = slots(&deployment(0.6, 2.0 * PI * 7.5 / 8.0), n, 1.0);
        let closed = slots(&deployment(0.6, closed_opening(n)), n, 1.0);
        for (a, b) in wide.iter().zip(&closed) {
            assert!((a - b).norm() < 1e-12);
        }
        assert_eq!(realised(&deployment(0.6, 6.0), n, 1.0).opening, closed_opening(n));
        assert_eq!(realised(&deployment(1.5, 6.0), n, 1.0).opening, 6.0);
    }

    #[test]
    fn zero_opening_is_a_straight_line_across_the_heading() {
        let d = Deployment { centroid: vec2(0.0, 0.0), heading: 0.0, chord: 1.5, opening: 0.0 };
        let p = slots(&d, 4, 1.0);
        for (k, s) in p.iter().enumerate() {
            let expected = vec2(0.0, -1.5 * (k as Real - 1.5));
            assert!((s - expected).norm() < 1e-12, "{s:?}");
            assert!((slot(&d, 4, k, 1.0) - expected).norm() < 1e-12);
        }
    }

    #[test]
    fn a_chain_started_at_another_defender_gives_each_the_slot_that_many_places_back() {
        // 12 defenders on an open chain (a gap of π/3): with defender 5 first, defender i
        // stands on chain slot (i − 5) mod 12, and the chain's ends (the gap) are 4 and 5.
        let (n, first) = (12, 5);
        let d = deployment(1.9, 2.0 * PI - PI / 3.0);
        let chain = slots(&d, n, 1.0);
        let frame = SlotFrame::of(&d, n, 1.0).with_chain_start(first);
        let near = |a: Vec2, b: Vec2| (a - b).norm() < 1e-12;
        for i in 0..n {
            assert!(near(frame.slot(i), chain[(i + n - first) % n]), "defender {i}");
        }
        assert!(near(frame.slot(first), chain[0]) && near(frame.slot(first - 1), chain[n - 1]), "the chain's ends");
        assert_eq!(SlotFrame::of(&d, n, 1.0).with_chain_start(n + first).chain_start(), first, "mod N");
        assert!(near(SlotFrame::of(&d, n, 1.0).slot(3), chain[3]), "SPEC.md §5's chain by default");
    }

    #[test]
    fn tiny_teams_stand_on_the_centroid() {
        let d = deployment(2.0, 1.0);
        assert!(slots(&d, 0, 1.0).is_empty());
        assert_eq!(slots(&d, 1, 1.0), vec![d.centroid]);
        assert_eq!(slot(&d, 1, 0, 1.0), d.centroid);
    }

    proptest! {
        #[test]
        fn one_slot_equals_the_chain_slot(
            n in 3usize..60,
            chord in 0.5f64..3.0,
            fraction in 0.0f64..1.0,
            heading in -PI..PI,
            cx in -50.0f64..50.0,
            cy in -50.0f64..50.0,
        ) {
            let nf = n as Real;
            let opening = PI / 4.0 + fraction * (2.0 * PI * (nf - 0.5) / nf - PI / 4.0);
            let d = Deployment { centroid: vec2(cx, cy), heading, chord, opening };
            let all = slots(&d, n, 1.0);
            for (i, s) in all.iter().enumerate() {
                let one = slot(&d, n, i, 1.0);
                prop_assert!((one - s).norm() < 1e-9, "slot {} of {}: {:?} vs {:?}", i, n, one, s);
            }
        }
    }
}
