//! Robot-level control law u_i = u_f + u_a + u_c (SPEC.md §9, paper Appendix A).
//!
//! ```text
//! u_f = k_p (p_i* − p_i) + k_v (v_i* − v_i)
//! u_a = k_a Σ_{j: r_ij <= r_com} |g'(r_ij; r_lo, r_hi)| n_ij + k_a Σ_obstacles |g'(d_o; r_lo, r_hi)| n_o
//! u_c = −k_c Σ_{C ∈ Q_i, |C| >= 2} dg(λ2(G_C); δ1, δ2)/dλ2 · dλ2(G_C)/dp_i
//! ```
//! n_ij is the unit vector from j to i (e(2π i/N) when r_ij < 1e-6); for an obstacle d_o is
//! the distance to its surface and n_o its outward normal at the nearest surface point;
//! Q_i are the maximal cliques of the protected graph containing i. |u_a| and |u_c| are each
//! saturated at u_d. A clique whose λ2 provably reaches δ2 contributes exactly zero and skips
//! its eigen-solve: first by λ2 >= |C| min a_ij (a complete weighted graph), then by
//! Gershgorin's bound ([`algebraic_connectivity_lower_bound`]).

use serde::{Deserialize, Serialize};

use std::collections::HashMap;
use std::f64::consts::PI;
use std::hash::{BuildHasherDefault, Hasher};

use crate::attackers::kernel_derivative;
use crate::connectivity::cliques::members;
use crate::connectivity::fiedler::{CliqueConnectivity, algebraic_connectivity_lower_bound, edge_weight};
use crate::connectivity::{ProtectedGraph, barrier_derivative};
use crate::dynamics::Robot;
use crate::geometry::Disk;
use crate::math::{Real, Vec2, clearly_beyond, clip_norm, heading_vector};

/// Below this distance a repulsion has no direction and uses e(2π i/N) (SPEC.md §9).
const COINCIDENT: Real = 1e-6;

/// Gains and thresholds of the control law (defaults from SPEC.md §9).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControlGains {
    /// k_p (2)
    pub k_p: Real,
    /// k_v (2)
    pub k_v: Real,
    /// k_a (1)
    pub k_a: Real,
    /// k_c (1); 0 switches the connectivity term off.
    pub k_c: Real,
    /// r_lo, m (0.4): collision-avoidance kernel inner radius.
    pub avoid_inner: Real,
    /// r_hi, m (0.8): collision-avoidance kernel outer radius.
    pub avoid_outer: Real,
    /// δ1 (0.02)
    pub connectivity_floor: Real,
    /// δ2 (0.08)
    pub connectivity_ceiling: Real,
    /// protected edges enter at this fraction of r_com (0.8).
    pub protected_enter_fraction: Real,
}

impl Default for ControlGains {
    fn default() -> Self {
        Self {
            k_p: 2.0,
            k_v: 2.0,
            k_a: 1.0,
            k_c: 1.0,
            avoid_inner: 0.4,
            avoid_outer: 0.8,
            connectivity_floor: 0.02,
            connectivity_ceiling: 0.08,
            protected_enter_fraction: 0.8,
        }
    }
}

/// The three terms of one defender's command, for logging.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct ControlTerms {
    /// u_f, m/s².
    pub formation: Vec2,
    /// u_a, m/s², saturated at u_d.
    pub avoidance: Vec2,
    /// u_c, m/s², saturated at u_d.
    pub connectivity: Vec2,
}

impl ControlTerms {
    /// u_i = u_f + u_a + u_c (the plant clips it to u_max).
    pub fn total(&self) -> Vec2 {
        self.formation + self.avoidance + self.connectivity
    }
}

/// Per-step inputs shared by every defender's control law.
#[derive(Clone, Copy, Debug)]
pub struct ControlInputs<'a> {
    /// True defender states.
    pub defenders: &'a [Robot],
    /// p_i*(k+1) per defender (each from its own θ_i).
    pub slots: &'a [Vec2],
    /// v_i* per defender, already norm-clipped to v_d.
    pub slot_velocities: &'a [Vec2],
    /// Circular obstacles.
    pub obstacles: &'a [Disk],
    /// The protected graph, already updated for this step from `defenders`' positions
    /// (its edges also tell u_a which defenders can be within r_hi).
    pub graph: &'a ProtectedGraph,
    /// r_com, m.
    pub comm_radius: Real,
    /// u_d: |u_a| and |u_c| are each saturated at this.
    pub max_command: Real,
}

/// u_f, u_a and u_c for defender `i`.
pub fn control_terms(i: usize, inputs: &ControlInputs<'_>, gains: &ControlGains) -> ControlTerms {
    terms_with(i, inputs, gains, &mut CliqueSolutions::default())
}

/// u_f, u_a and u_c for every defender, in index order: what [`control_terms`] gives for
/// each, with each clique's eigen-problem solved once for all its members.
pub fn team_control_terms(inputs: &ControlInputs<'_>, gains: &ControlGains) -> Vec<ControlTerms> {
    let mut solutions = CliqueSolutions::with_capacity_and_hasher(2 * inputs.defenders.len(), Default::default());
    (0..inputs.defenders.len()).map(|i| terms_with(i, inputs, gains, &mut solutions)).collect()
}

/// The cliques of one step already solved, by their member bitset, with the barrier's slope
/// dg/dλ at their λ2 (the same for every member): None for one whose λ2 provably reaches
/// δ2 (it contributes zero).
type CliqueSolutions = HashMap<u64, Option<(CliqueConnectivity, Real)>, BuildHasherDefault<BitsetHasher>>;

/// A hasher for member bitsets: one multiplication (Fibonacci hashing). The map is only
/// looked up, never iterated, so its hash order cannot reach a result; the default
/// SipHash cost more than the lookups saved.
#[derive(Default)]
struct BitsetHasher(u64);

impl Hasher for BitsetHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        for &byte in bytes {
            self.write_u64(u64::from(byte));
        }
    }

    fn write_u64(&mut self, bits: u64) {
        self.0 = (self.0 ^ bits).wrapping_mul(0x9e37_79b9_7f4a_7c15).rotate_left(29);
    }
}

fn terms_with(
    i: usize,
    inputs: &ControlInputs<'_>,
    gains: &ControlGains,
    solutions: &mut CliqueSolutions,
) -> ControlTerms {
    let me = &inputs.defenders[i];
    let formation = gains.k_p * (inputs.slots[i] - me.position) + gains.k_v * (inputs.slot_velocities[i] - me.velocity);
    ControlTerms {
        formation,
        avoidance: clip_norm(avoidance_term(i, inputs, gains), inputs.max_command),
        connectivity: clip_norm(connectivity_term(i, inputs, gains, solutions), inputs.max_command),
    }
}

/// u_a before saturation.
fn avoidance_term(i: usize, inputs: &ControlInputs<'_>, gains: &ControlGains) -> Vec2 {
    let me = inputs.defenders[i].position;
    let fallback = || heading_vector(2.0 * PI * i as Real / inputs.defenders.len() as Real);
    let repulsion = |distance: Real| kernel_derivative(distance, gains.avoid_inner, gains.avoid_outer).abs();
    let mut total = Vec2::zeros();
    // g' is exactly 0 beyond r_hi, and adding a zero term leaves the sum as it is (it
    // starts at +0 and never becomes −0), so a neighbour beyond both r_hi and r_com is
    // skipped by the squared distance, without the square root.
    let reach = inputs.comm_radius.min(gains.avoid_outer);
    let repel_from = |j: usize| {
        let away = me - inputs.defenders[j].position;
        if clearly_beyond(away.norm_squared(), reach) {
            return;
        }
        let r = away.norm();
        if r > inputs.comm_radius {
            return;
        }
        let direction = if r < COINCIDENT { fallback() } else { away / r };
        total += repulsion(r) * direction;
    };
    // Every pair within r_hi is a protected edge when the graph's entering radius reaches
    // r_hi (by default 4 m against 0.8 m): then only i's edges are visited, in index order.
    let n = inputs.defenders.len();
    if inputs.graph.len() == n && i < n && inputs.graph.enter_radius() >= reach {
        members(inputs.graph.adjacency()[i]).for_each(repel_from);
    } else {
        (0..n).filter(|&j| j != i).for_each(repel_from);
    }
    for obstacle in inputs.obstacles {
        let away = me - obstacle.centre;
        let from_centre = away.norm();
        // Outward normal at the nearest surface point (inside the disk too, so the
        // repulsion pushes out; there the distance is negative and g' sits on its plateau).
        let direction = if from_centre < COINCIDENT { fallback() } else { away / from_centre };
        total += repulsion(from_centre - obstacle.radius) * direction;
    }
    gains.k_a * total
}

/// u_c before saturation.
fn connectivity_term(
    i: usize,
    inputs: &ControlInputs<'_>,
    gains: &ControlGains,
    solutions: &mut CliqueSolutions,
) -> Vec2 {
    if gains.k_c == 0.0 || i >= inputs.graph.len() {
        return Vec2::zeros();
    }
    let mut total = Vec2::zeros();
    for &clique in inputs.graph.cliques_containing(i) {
        if clique.count_ones() < 2 {
            continue;
        }
        // The members in index order, so i's place is the number of members below it.
        let local = (clique & ((1u64 << i) - 1)).count_ones() as usize;
        let solution = solutions.entry(clique).or_insert_with(|| {
            let points: Vec<Vec2> = members(clique).map(|j| inputs.defenders[j].position).collect();
            if lambda2_lower_bound(&points, inputs.comm_radius) >= gains.connectivity_ceiling
                || clearly_reaches_ceiling(algebraic_connectivity_lower_bound(&points, inputs.comm_radius), gains)
            {
                return None;
            }
            let solution = CliqueConnectivity::of(points, inputs.comm_radius);
            let slope = barrier_derivative(solution.lambda2(), gains.connectivity_floor, gains.connectivity_ceiling);
            // A zero slope times a finite gradient is ±0, and subtracting ±0 from a total
            // that started at +0 leaves it as it is: the clique is skipped like one the
            // bounds rule out.
            (slope != 0.0).then_some((solution, slope))
        });
        let Some((solution, slope)) = solution else { continue };
        total -= gains.k_c * *slope * solution.gradient(local);
    }
    total
}

/// Whether a lower bound on a clique's λ2 is clearly at or above δ2, where the barrier's
/// slope is zero: by more than any rounding of the eigen-solve's λ2 (its matrix has norm
/// below 2|C| + 1 <= 129).
fn clearly_reaches_ceiling(lower_bound: Real, gains: &ControlGains) -> bool {
    lower_bound >= gains.connectivity_ceiling + 1e-9
}

/// |C| min_ij a_ij <= λ2 of the complete weighted graph on `points` (L >= min a · L(K_n),
/// and λ2(K_n) = n). h is decreasing on [0, r_com], so min a = h(max r_ij).
fn lambda2_lower_bound(points: &[Vec2], comm_radius: Real) -> Real {
    let mut widest_squared: Real = 0.0;
    for (k, p) in points.iter().enumerate() {
        for q in &points[k + 1..] {
            widest_squared = widest_squared.max((p - q).norm_squared());
        }
    }
    points.len() as Real * edge_weight(widest_squared.sqrt(), comm_radius)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::connectivity::fiedler::clique_algebraic_connectivity;
    use crate::formation::bounds::integrate as integrate_formation;
    use crate::formation::slots::slots;
    use crate::formation::{ActionBounds, Deployment, Formation, FormationBounds, FormationRate};
    use crate::math::vec2;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    const R_COM: Real = 5.0;

    struct Team {
        robots: Vec<Robot>,
        slots: Vec<Vec2>,
        slot_velocities: Vec<Vec2>,
        obstacles: Vec<Disk>,
        graph: ProtectedGraph,
    }

    impl Team {
        /// Defenders at rest on their slots, the protected graph built from scratch.
        fn at(positions: &[Vec2]) -> Self {
            let mut graph = ProtectedGraph::default();
            graph.update(positions, R_COM, 0.8);
            Self {
                robots: positions.iter().map(|&p| Robot::at_rest(p)).collect(),
                slots: positions.to_vec(),
                slot_velocities: vec![Vec2::zeros(); positions.len()],
                obstacles: Vec::new(),
                graph,
            }
        }

        fn terms(&self, i: usize, max_command: Real) -> ControlTerms {
            let inputs = ControlInputs {
                defenders: &self.robots,
                slots: &self.slots,
                slot_velocities: &self.slot_velocities,
                obstacles: &self.obstacles,
                graph: &self.graph,
                comm_radius: R_COM,
                max_command,
            };
            control_terms(i, &inputs, &ControlGains::default())
        }
    }

    #[test]
    fn the_team_terms_are_each_defenders_own_to_the_last_bit() {
        // Packed teams (many overlapping cliques near the barrier) and spread ones.
        let mut rng = ChaCha8Rng::seed_from_u64(31);
        let mut weak_cliques = 0;
        for (n, spread) in [(8, 4.0), (20, 6.0), (50, 14.0), (50, 30.0)] {
            let positions: Vec<Vec2> =
                (0..n).map(|_| vec2(rng.random_range(-spread..spread), rng.random_range(-spread..spread))).collect();
            // The graph is kept from the packed start while the team spreads out 22 %, as the
            // protected graph's hysteresis keeps edges up to r_com: weak cliques appear.
            let mut team = Team::at(&positions);
            for robot in &mut team.robots {
                robot.position *= 1.22;
            }
            let inputs = ControlInputs {
                defenders: &team.robots,
                slots: &team.slots,
                slot_velocities: &team.slot_velocities,
                obstacles: &team.obstacles,
                graph: &team.graph,
                comm_radius: R_COM,
                max_command: 20.0,
            };
            let together = team_control_terms(&inputs, &ControlGains::default());
            assert_eq!(together.len(), n);
            for (i, terms) in together.iter().enumerate() {
                assert_eq!(*terms, team.terms(i, 20.0), "defender {i} of {n}");
            }
            weak_cliques += together.iter().filter(|t| t.connectivity != Vec2::zeros()).count();
        }
        assert!(weak_cliques > 0, "some clique is weak, so the shared solutions are used");
    }

    /// |g'(0.6; 0.4, 0.8)|: x = 0.2, a x = π/2, so (π/2 + 1)/0.04.
    const SLOPE_AT_0_6: Real = (std::f64::consts::FRAC_PI_2 + 1.0) / 0.04;

    #[test]
    fn formation_term_is_a_pd_on_the_slot() {
        let mut team = Team::at(&[vec2(0.0, 0.0), vec2(3.0, 0.0)]);
        team.slots[0] = vec2(1.0, 2.0);
        team.slot_velocities[0] = vec2(0.5, 0.0);
        team.robots[0].velocity = vec2(0.0, 1.0);
        let u = team.terms(0, 15.0);
        assert!((u.formation - vec2(2.0 + 1.0, 4.0 - 2.0)).norm() < 1e-12);
        assert_eq!(u.avoidance, Vec2::zeros(), "3 m is beyond r_hi");
        assert_eq!(u.total(), u.formation + u.avoidance + u.connectivity);
    }

    #[test]
    fn avoidance_repels_a_close_neighbour() {
        let team = Team::at(&[vec2(0.0, 0.0), vec2(0.6, 0.0)]);
        let u = team.terms(0, 1e6);
        assert!((u.avoidance - vec2(-SLOPE_AT_0_6, 0.0)).norm() < 1e-9, "{}", u.avoidance);
        let v = team.terms(1, 1e6);
        assert!((v.avoidance + u.avoidance).norm() < 1e-9, "symmetric");
        // Saturated at u_d, direction kept.
        let u = team.terms(0, 15.0);
        assert!((u.avoidance - vec2(-15.0, 0.0)).norm() < 1e-9);
    }

    #[test]
    fn coincident_defenders_separate_along_their_own_headings() {
        let team = Team::at(&[vec2(1.0, 1.0), vec2(1.0, 1.0), vec2(4.0, 4.0), vec2(-4.0, 4.0)]);
        let u0 = team.terms(0, 15.0).avoidance;
        let u1 = team.terms(1, 15.0).avoidance;
        // e(2π·0/4) = +x and e(2π·1/4) = +y, saturated.
        assert!((u0 - vec2(15.0, 0.0)).norm() < 1e-9, "{u0}");
        assert!((u1 - vec2(0.0, 15.0)).norm() < 1e-9, "{u1}");
    }

    #[test]
    fn avoidance_pushes_out_of_an_obstacle_surface() {
        let mut team = Team::at(&[vec2(1.6, 0.0), vec2(10.0, 0.0)]);
        team.obstacles.push(Disk { centre: vec2(0.0, 0.0), radius: 1.0 });
        let u = team.terms(0, 1e6);
        assert!((u.avoidance - vec2(SLOPE_AT_0_6, 0.0)).norm() < 1e-9, "{}", u.avoidance);
        // Inside the disk the push is still outward.
        team.robots[0].position = vec2(0.0, 0.5);
        assert!(team.terms(0, 15.0).avoidance.y > 14.9);
    }

    #[test]
    fn connectivity_is_off_for_a_well_connected_team() {
        let team = Team::at(&[vec2(0.0, 0.0), vec2(2.0, 0.0), vec2(2.0, 2.0), vec2(0.0, 2.0)]);
        for i in 0..4 {
            assert_eq!(team.terms(i, 15.0).connectivity, Vec2::zeros());
        }
    }

    #[test]
    fn connectivity_pulls_a_stretched_protected_edge_back() {
        let mut team = Team::at(&[vec2(0.0, 0.0), vec2(3.0, 0.0)]);
        // The edge entered at 3 m; at 4.5 m it is kept, λ2 = 2h(4.5) ≈ 0.024 < δ2.
        team.robots[1].position = vec2(4.5, 0.0);
        team.graph.update(&[vec2(0.0, 0.0), vec2(4.5, 0.0)], R_COM, 0.8);
        let lambda2 = clique_algebraic_connectivity(&[vec2(0.0, 0.0), vec2(4.5, 0.0)], R_COM);
        assert!(lambda2 < 0.08 && lambda2 > 0.02);
        let u0 = team.terms(0, 1e6).connectivity;
        let u1 = team.terms(1, 1e6).connectivity;
        assert!(u0.x > 0.0 && u0.y.abs() < 1e-12, "{u0}");
        assert!((u0 + u1).norm() < 1e-9 * u0.norm());
        // −k_c g'(λ2) · 2 h'(4.5)(p_0 − p_1)/4.5, with (p_0 − p_1)/4.5 = (−1, 0).
        let h_slope = -std::f64::consts::PI / 10.0 * (0.9 * std::f64::consts::PI).sin();
        let expected = barrier_derivative(lambda2, 0.02, 0.08) * 2.0 * h_slope;
        assert!((u0.x - expected).abs() < 1e-9 * expected, "{} vs {expected}", u0.x);
        // A fresh graph would not protect the 4.5 m edge at all.
        assert_eq!(Team::at(&[vec2(0.0, 0.0), vec2(4.5, 0.0)]).terms(0, 1e6).connectivity, Vec2::zeros());
    }

    #[test]
    fn lambda2_lower_bound_never_exceeds_lambda2() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for trial in 0..500 {
            let n = 2 + trial % 7;
            let points: Vec<Vec2> =
                (0..n).map(|_| vec2(rng.random_range(0.0..4.0), rng.random_range(0.0..4.0))).collect();
            assert!(lambda2_lower_bound(&points, R_COM) <= clique_algebraic_connectivity(&points, R_COM) + 1e-12);
        }
    }

    /// SPEC.md §9: with perfect slot tracking over random θ in the policy box, u_c = 0 in
    /// at least 99% of configurations. θ follows random walks with random rates (so the
    /// protected graph's hysteresis is exercised), for N = 8, 20, 50.
    #[test]
    fn connectivity_term_is_silent_under_perfect_tracking() {
        let mut rng = ChaCha8Rng::seed_from_u64(99);
        let rates = ActionBounds::default();
        let (mut configurations, mut active) = (0usize, 0usize);
        for &n in &[8usize, 20, 50] {
            let bounds = FormationBounds::for_team(n);
            for _ in 0..4 {
                let mut theta = Formation {
                    centroid: Vec2::zeros(),
                    heading: rng.random_range(-3.0..3.0),
                    chord: rng.random_range(bounds.chord_min..bounds.chord_max),
                    opening: rng.random_range(bounds.opening_min..bounds.opening_max),
                };
                let mut graph = ProtectedGraph::default();
                for _ in 0..60 {
                    let rate = FormationRate::from_array(std::array::from_fn(|c| {
                        rng.random_range(-1.0..1.0) * rates.scale()[c]
                    }));
                    theta = integrate_formation(&theta, &rates.clip(rate), 0.1, &bounds, Vec2::zeros());
                    let deployment = Deployment {
                        centroid: theta.centroid,
                        heading: theta.heading,
                        chord: theta.chord,
                        opening: theta.opening,
                    };
                    let positions = slots(&deployment, n, 1.0);
                    graph.update(&positions, R_COM, 0.8);
                    let mut team = Team::at(&positions);
                    team.graph = graph.clone();
                    configurations += 1;
                    if (0..n).any(|i| team.terms(i, 15.0).connectivity != Vec2::zeros()) {
                        active += 1;
                    }
                }
            }
        }
        assert!((active as Real) <= 0.01 * configurations as Real, "{active} of {configurations}");
    }

    #[test]
    fn the_avoidance_through_the_graph_edges_is_the_one_over_every_defender() {
        let mut rng = ChaCha8Rng::seed_from_u64(31);
        for trial in 0..50 {
            // Crowded teams, pairs closer than r_hi = 0.8 m among them.
            let n = 2 + trial % 30;
            let positions: Vec<Vec2> =
                (0..n).map(|_| vec2(rng.random_range(0.0..4.0), rng.random_range(0.0..3.0))).collect();
            let mut team = Team::at(&positions);
            let through_edges: Vec<Vec2> = (0..n).map(|i| team.terms(i, 1e9).avoidance).collect();
            team.graph = ProtectedGraph::default(); // no graph: every defender is visited
            let over_everyone: Vec<Vec2> = (0..n).map(|i| team.terms(i, 1e9).avoidance).collect();
            let bits = |v: &[Vec2]| v.iter().map(|u| (u.x.to_bits(), u.y.to_bits())).collect::<Vec<_>>();
            assert_eq!(bits(&through_edges), bits(&over_everyone), "trial {trial}");
            if trial == 20 {
                assert!(over_everyone.iter().filter(|u| u.norm() > 0.0).count() > 5, "the team repels");
            }
        }
    }

    #[test]
    fn skipping_the_cliques_that_reach_the_ceiling_changes_no_bit_of_u_c() {
        let gains = ControlGains::default();
        // u_c summed over every clique of two or more, each solved, without any skip.
        // Cliques seen: skipped by the widest edge, by the circle bound, and solved with a
        // zero and a non-zero slope.
        let mut seen = [0; 4];
        let mut every_clique_solved = |team: &Team, i: usize| {
            let mut total = Vec2::zeros();
            for &clique in team.graph.cliques_containing(i).iter().filter(|c| c.count_ones() >= 2) {
                let members: Vec<usize> = (0..team.robots.len()).filter(|&j| clique & (1 << j) != 0).collect();
                let local = members.iter().position(|&j| j == i).expect("i is a member");
                let points: Vec<Vec2> = members.iter().map(|&j| team.robots[j].position).collect();
                let kind = if lambda2_lower_bound(&points, R_COM) >= gains.connectivity_ceiling {
                    0
                } else if clearly_reaches_ceiling(algebraic_connectivity_lower_bound(&points, R_COM), &gains) {
                    1
                } else {
                    2
                };
                let solution = CliqueConnectivity::of(points, R_COM);
                let slope =
                    barrier_derivative(solution.lambda2(), gains.connectivity_floor, gains.connectivity_ceiling);
                total -= gains.k_c * slope * solution.gradient(local);
                seen[kind + usize::from(kind == 2 && slope != 0.0)] += 1;
            }
            clip_norm(total, 1e9)
        };
        let mut rng = ChaCha8Rng::seed_from_u64(37);
        for trial in 0..200 {
            // Edges entered along a line of defenders, then stretched: the hysteresis keeps
            // them up to r_com, so some cliques fall below δ2 and most stay above.
            let n = 3 + trial % 20;
            let length = [8.0, 2.5 * n as Real][trial % 2];
            let compact: Vec<Vec2> =
                (0..n).map(|_| vec2(rng.random_range(0.0..length), rng.random_range(0.0..1.5))).collect();
            let mut team = Team::at(&compact);
            let stretch = rng.random_range(1.0..1.25);
            for (robot, p) in team.robots.iter_mut().zip(&compact) {
                robot.position = p * stretch;
            }
            let stretched: Vec<Vec2> = team.robots.iter().map(|r| r.position).collect();
            team.graph.update(&stretched, R_COM, 0.8);
            for i in 0..n {
                let expected = every_clique_solved(&team, i);
                let u = team.terms(i, 1e9).connectivity;
                assert_eq!(
                    (u.x.to_bits(), u.y.to_bits()),
                    (expected.x.to_bits(), expected.y.to_bits()),
                    "trial {trial}, {i}"
                );
            }
        }
        assert!(seen.iter().all(|&count| count >= 5), "cliques seen of each kind: {seen:?}");
    }
}
