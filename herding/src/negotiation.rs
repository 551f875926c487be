//! The negotiation step (SPEC.md §9, paper Eq. 4) with Metropolis weights.
//!
//! ```text
//! θ_i(k+1) = clip(θ_i(k) + dt π(s_i(k)) + Σ_{j∈N_i(k)} w_ij (θ_j(k) ⊖ θ_i(k)))
//! w_ij     = min(c_θ dt, 1/(1 + max(d_i, d_j)))
//! ```
//! ⊖ is the plain difference except for φ, whose difference is wrapped to [−π, π);
//! dt π(s_i) adds the rate with its p_c part rotated by θ_i's own φ. d_i = |N_i(k)| is the
//! number of defenders within r_com (by geometry), so the weights are symmetric; only the
//! messages that arrived are summed (a lost packet drops j for that step). Metropolis
//! weights keep the step stable on the dense rings of N >= 30 (SPEC.md §9, fix).

use serde::{Deserialize, Serialize};

use crate::formation::bounds::rate_as_increment;
use crate::formation::{Formation, FormationBounds, FormationRate};
use crate::math::{Real, Vec2, clearly_beyond, clearly_within, wrap_angle};

/// Index of φ in [`Formation::to_array`].
const HEADING: usize = 2;

/// Consensus settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NegotiationConfig {
    /// c_θ (default 1.0); 0 switches negotiation off.
    pub gain: Real,
}

impl Default for NegotiationConfig {
    fn default() -> Self {
        Self { gain: 1.0 }
    }
}

/// One estimate message: θ_j(k) and its sender's neighbour count d_j.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EstimateMessage {
    /// j, the sending defender.
    pub sender: usize,
    /// θ_j(k).
    pub theta: Formation,
    /// d_j = |N_j(k)|.
    pub neighbour_count: usize,
}

/// The neighbour rule of SPEC.md §9: two defenders hear each other when |p_j − p_i| <= r_com.
/// Every place that decides who is a neighbour (the estimate's d_i, who receives it, whom a
/// defender process waits for, the communication graph) asks this function.
///
/// Clearly inside or outside by the squared distance, without the square root
/// ([`clearly_beyond`], [`clearly_within`]: a world step asks this some 5,000 times at
/// N = 50).
#[inline]
pub fn within_comm_radius(a: Vec2, b: Vec2, comm_radius: Real) -> bool {
    let squared = (a - b).norm_squared();
    if comm_radius >= 0.0 {
        if clearly_beyond(squared, comm_radius) {
            return false;
        }
        if clearly_within(squared, comm_radius) {
            return true;
        }
    }
    squared.sqrt() <= comm_radius
}

/// The defenders within r_com of defender `i` (excluding i), in index order, among the
/// team's `positions` (none for an `i` outside the team).
pub fn neighbours_within<I>(i: usize, positions: I, comm_radius: Real) -> impl Iterator<Item = usize>
where
    I: IntoIterator<Item = Vec2>,
    I::IntoIter: Clone,
{
    let positions = positions.into_iter();
    let own = positions.clone().nth(i);
    positions
        .enumerate()
        .filter_map(move |(j, p)| own.filter(|&own| j != i && within_comm_radius(p, own, comm_radius)).map(|_| j))
}

/// [`neighbours_within`] of every defender of the team's `positions`, each pair measured
/// once (the rule is symmetric): entry i lists i's neighbours in index order.
pub fn neighbour_table(positions: &[Vec2], comm_radius: Real) -> Vec<Vec<usize>> {
    let mut table = Vec::new();
    neighbour_table_into(positions, comm_radius, &mut table);
    table
}

/// [`neighbour_table`] into `table`, whose rows are cleared and refilled (a step after
/// the first allocates nothing).
pub fn neighbour_table_into(positions: &[Vec2], comm_radius: Real, table: &mut Vec<Vec<usize>>) {
    let n = positions.len();
    table.resize_with(n, || Vec::with_capacity(n.saturating_sub(1)));
    table.iter_mut().for_each(Vec::clear);
    for i in 0..n {
        for j in i + 1..n {
            if within_comm_radius(positions[j], positions[i], comm_radius) {
                table[i].push(j);
                table[j].push(i);
            }
        }
    }
}

/// θ_i(k+1) for one defender from its own θ_i(k), its own rate π(s_i(k)), and the
/// messages that arrived from its neighbours this step (`own_neighbour_count` is d_i).
/// The p_c part of the rate is rotated by θ_i's own φ; the φ difference is wrapped.
#[allow(clippy::too_many_arguments)] // the signature shared with the world step
pub fn negotiate(
    own: &Formation,
    own_rate: &FormationRate,
    own_neighbour_count: usize,
    received: &[EstimateMessage],
    dt: Real,
    cfg: &NegotiationConfig,
    bounds: &FormationBounds,
    protected_centre: Vec2,
) -> Formation {
    let current = own.to_array();
    let mut next = current;
    for (value, step) in next.iter_mut().zip(rate_as_increment(own_rate, own.heading, dt)) {
        *value += step;
    }
    let step_cap = cfg.gain * dt;
    for message in received {
        let weight = step_cap.min(1.0 / (1 + own_neighbour_count.max(message.neighbour_count)) as Real);
        for (c, other) in message.theta.to_array().into_iter().enumerate() {
            let difference = other - current[c];
            let difference = match c {
                // wrap_angle(±0) is +0: a neighbour that agrees skips the remainder.
                HEADING if difference == 0.0 => 0.0,
                HEADING => wrap_angle(difference),
                _ => difference,
            };
            next[c] += weight * difference;
        }
    }
    bounds.clip(Formation::from_array(next), protected_centre)
}

#[cfg(test)]
mod tests {
    use std::f64::consts::PI;

    use super::*;
    use crate::math::vec2;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    const DT: Real = 0.1;

    /// One synchronous negotiation step of the whole team with π = 0 and no packet loss.
    fn consensus_step(
        thetas: &[Formation],
        positions: &[Vec2],
        comm_radius: Real,
        bounds: &FormationBounds,
    ) -> Vec<Formation> {
        let neighbours: Vec<Vec<usize>> = (0..positions.len())
            .map(|i| neighbours_within(i, positions.iter().copied(), comm_radius).collect())
            .collect();
        (0..thetas.len())
            .map(|i| {
                let received: Vec<EstimateMessage> = neighbours[i]
                    .iter()
                    .map(|&j| EstimateMessage { sender: j, theta: thetas[j], neighbour_count: neighbours[j].len() })
                    .collect();
                let cfg = NegotiationConfig::default();
                negotiate(
                    &thetas[i],
                    &FormationRate::default(),
                    neighbours[i].len(),
                    &received,
                    DT,
                    &cfg,
                    bounds,
                    Vec2::zeros(),
                )
            })
            .collect()
    }

    fn random_formation(rng: &mut impl Rng, bounds: &FormationBounds) -> Formation {
        Formation {
            centroid: vec2(rng.random_range(-10.0..10.0), rng.random_range(-10.0..10.0)),
            heading: rng.random_range(-1.0..1.0),
            chord: rng.random_range(bounds.chord_min..bounds.chord_max),
            opening: rng.random_range(bounds.opening_min..bounds.opening_max),
        }
    }

    fn max_deviation_from(thetas: &[Formation], target: [Real; 5]) -> Real {
        thetas
            .iter()
            .flat_map(|t| t.to_array().into_iter().zip(target).map(|(a, b)| (a - b).abs()))
            .fold(0.0, Real::max)
    }

    fn mean(thetas: &[Formation]) -> [Real; 5] {
        let mut m = [0.0; 5];
        for t in thetas {
            for (acc, v) in m.iter_mut().zip(t.to_array()) {
                *acc += v / thetas.len() as Real;
            }
        }
        m
    }

    #[test]
    fn neighbours_are_within_the_radius_excluding_self() {
        let positions = [vec2(0.0, 0.0), vec2(5.0, 0.0), vec2(0.0, 5.01), vec2(-3.0, 4.0)];
        let of = |i| neighbours_within(i, positions.iter().copied(), 5.0).collect::<Vec<_>>();
        assert_eq!(of(0), vec![1, 3]);
        assert_eq!(of(2), vec![3]);
        assert!(of(9).is_empty());
    }

    #[test]
    fn two_defenders_move_toward_each_other_by_the_metropolis_weight() {
        let bounds = FormationBounds::default();
        let a = Formation { centroid: vec2(0.0, 0.0), heading: 0.0, chord: 1.0, opening: 2.0 };
        let b = Formation { centroid: vec2(1.0, 2.0), heading: 0.5, chord: 2.0, opening: 3.0 };
        // d_i = 1, d_j = 3: w = min(0.1, 1/4) = 0.1.
        let msg = EstimateMessage { sender: 1, theta: b, neighbour_count: 3 };
        let next = negotiate(
            &a,
            &FormationRate::default(),
            1,
            &[msg],
            DT,
            &NegotiationConfig::default(),
            &bounds,
            Vec2::zeros(),
        );
        let expected = Formation { centroid: vec2(0.1, 0.2), heading: 0.05, chord: 1.1, opening: 2.1 };
        assert!(max_deviation_from(&[next], expected.to_array()) < 1e-12);
        // With c_θ = 0.5 the cap is 0.05; with d_j = 19 the weight is 1/20 = 0.05 too.
        let slow = NegotiationConfig { gain: 0.5 };
        let next = negotiate(&a, &FormationRate::default(), 1, &[msg], DT, &slow, &bounds, Vec2::zeros());
        assert!((next.chord - 1.05).abs() < 1e-12);
        let crowded = EstimateMessage { neighbour_count: 19, ..msg };
        let next = negotiate(
            &a,
            &FormationRate::default(),
            1,
            &[crowded],
            DT,
            &NegotiationConfig::default(),
            &bounds,
            Vec2::zeros(),
        );
        assert!((next.chord - 1.05).abs() < 1e-12);
    }

    #[test]
    fn own_rate_moves_the_centroid_in_the_formation_frame_and_is_clipped() {
        let bounds = FormationBounds::default();
        let own = Formation { centroid: vec2(0.0, 0.0), heading: PI / 2.0, chord: 2.99, opening: 2.0 };
        let rate =
            FormationRate { centroid_velocity: vec2(1.0, 0.0), heading_rate: 0.2, chord_rate: 0.4, opening_rate: 0.0 };
        let next = negotiate(&own, &rate, 0, &[], DT, &NegotiationConfig::default(), &bounds, Vec2::zeros());
        assert!((next.centroid - vec2(0.0, 0.1)).norm() < 1e-12, "formation x is world +y at φ = π/2");
        assert!((next.heading - (PI / 2.0 + 0.02)).abs() < 1e-12);
        assert_eq!(next.chord, bounds.chord_max);
    }

    #[test]
    fn zero_gain_switches_negotiation_off() {
        let bounds = FormationBounds::default();
        let a = Formation { centroid: vec2(0.0, 0.0), heading: 0.0, chord: 1.0, opening: 2.0 };
        let msg = EstimateMessage { sender: 1, theta: Formation { chord: 2.0, ..a }, neighbour_count: 1 };
        let next = negotiate(
            &a,
            &FormationRate::default(),
            1,
            &[msg],
            DT,
            &NegotiationConfig { gain: 0.0 },
            &bounds,
            Vec2::zeros(),
        );
        assert_eq!(next, a);
    }

    #[test]
    fn consensus_converges_on_a_fixed_line_graph() {
        let bounds = FormationBounds::default();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let positions: Vec<Vec2> = (0..6).map(|i| vec2(4.0 * i as Real, 0.0)).collect();
        let mut thetas: Vec<Formation> = (0..6).map(|_| random_formation(&mut rng, &bounds)).collect();
        let target = mean(&thetas);
        for _ in 0..2000 {
            thetas = consensus_step(&thetas, &positions, 5.0, &bounds);
        }
        assert!(max_deviation_from(&thetas, target) < 1e-9);
    }

    #[test]
    fn headings_across_the_seam_agree_near_pi_not_zero() {
        let bounds = FormationBounds::default();
        let positions = [vec2(0.0, 0.0), vec2(1.0, 0.0), vec2(2.0, 0.0)];
        let base = Formation { centroid: vec2(0.0, 0.0), heading: 0.0, chord: 1.0, opening: 2.0 };
        let mut thetas = vec![
            Formation { heading: PI - 0.1, ..base },
            Formation { heading: -PI + 0.1, ..base },
            Formation { heading: PI - 0.05, ..base },
        ];
        for _ in 0..500 {
            thetas = consensus_step(&thetas, &positions, 5.0, &bounds);
        }
        // Circular mean of π − 0.1, π + 0.1 and π − 0.05 is π − 0.05/3.
        for t in &thetas {
            assert!(wrap_angle(t.heading - (PI - 0.05 / 3.0)).abs() < 1e-9, "{}", t.heading);
        }
    }

    #[test]
    fn closed_ring_of_fifty_reaches_consensus_within_500_steps() {
        let bounds = FormationBounds::default();
        let n = 50;
        let chord = 0.5;
        let radius = chord / (2.0 * (PI / n as Real).sin());
        let positions: Vec<Vec2> =
            (0..n).map(|i| radius * crate::math::heading_vector(2.0 * PI * i as Real / n as Real)).collect();
        assert!(((positions[1] - positions[0]).norm() - chord).abs() < 1e-12);
        let mut rng = ChaCha8Rng::seed_from_u64(50);
        let mut thetas: Vec<Formation> = (0..n).map(|_| random_formation(&mut rng, &bounds)).collect();
        let target = mean(&thetas);
        for _ in 0..500 {
            thetas = consensus_step(&thetas, &positions, 5.0, &bounds);
        }
        assert!(max_deviation_from(&thetas, target) < 1e-6);
    }

    #[test]
    fn the_neighbour_table_lists_what_neighbours_within_lists() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut refilled = vec![vec![7usize; 3]; 60]; // stale rows, more than any team here
        for n in [0, 1, 2, 9, 50, 9] {
            let positions: Vec<Vec2> =
                (0..n).map(|_| vec2(rng.random_range(-12.0..12.0), rng.random_range(-12.0..12.0))).collect();
            let table = neighbour_table(&positions, 5.0);
            neighbour_table_into(&positions, 5.0, &mut refilled);
            assert_eq!(refilled, table, "a refilled table of {n}");
            for (i, listed) in table.iter().enumerate() {
                let expected: Vec<usize> = neighbours_within(i, positions.iter().copied(), 5.0).collect();
                assert_eq!(listed, &expected, "defender {i} of {n}");
            }
        }
    }
}
