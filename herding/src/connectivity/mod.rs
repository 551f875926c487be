//! The connectivity term u_c (SPEC.md §9, paper Appendix A).
//!
//! - [`ProtectedGraph`]: the graph whose cliques are protected, with hysteresis
//!   (an edge enters at r <= 0.8 r_com and leaves at r > r_com);
//! - [`cliques`]: maximal cliques containing a vertex, Bron–Kerbosch with pivoting on u64 bitsets;
//! - [`fiedler`]: λ2 of a weighted clique and its gradient from the Fiedler vector;
//! - [`barrier_derivative`]: dg(λ2; δ1, δ2)/dλ2 of the barrier g of paper Eq. 2 on λ2.

pub mod cliques;
pub mod fiedler;

use std::collections::VecDeque;
use std::f64::consts::PI;

use crate::math::{Real, Vec2, clearly_beyond, clearly_within};
use crate::negotiation::within_comm_radius;

/// The most defenders a [`ProtectedGraph`] holds: one bit of a u64 per defender.
pub const MAX_GRAPH_SIZE: usize = 64;

/// Adjacency as one u64 bitset per defender (N <= 64), kept between steps for hysteresis,
/// with the maximal cliques through each defender.
///
/// The cliques are found again only where an edge entered or left: with the hysteresis a
/// held formation keeps its graph for many steps, and the clique search of 50 defenders
/// is a tenth of a world step. A vertex's cliques depend only on the edges among itself
/// and its neighbours (the search from it never leaves that set), so an edge (a, b) that
/// changed is searched again from a, b and their common neighbours only.
#[derive(Clone, Debug, Default)]
pub struct ProtectedGraph {
    /// Bit j of entry i is set when the edge (i, j) is protected (symmetric, no self-loops).
    adjacency: Vec<u64>,
    /// `cliques[i]`: what [`maximal_cliques_containing`](cliques::maximal_cliques_containing)
    /// gives for i, in its order.
    cliques: Vec<Vec<u64>>,
    /// The radius within which every pair is an edge after the latest update,
    /// min(enter_fraction, 1) · r_com, m.
    enter_radius: Real,
}

impl PartialEq for ProtectedGraph {
    /// Two graphs are equal when their edges are (the cliques follow from them).
    fn eq(&self, other: &Self) -> bool {
        self.adjacency == other.adjacency
    }
}

impl Eq for ProtectedGraph {}

impl ProtectedGraph {
    /// Updates the edges from the current positions: (i, j) enters when r_ij <= enter_fraction·r_com
    /// and leaves when r_ij > r_com.
    ///
    /// Between the two radii an edge keeps its previous state. When the team size changes
    /// the graph starts afresh (no edges kept). Defenders beyond [`MAX_GRAPH_SIZE`] get no edges.
    pub fn update(&mut self, positions: &[Vec2], comm_radius: Real, enter_fraction: Real) {
        let n = positions.len().min(MAX_GRAPH_SIZE);
        // Cliques found for another team size must be found again.
        let resized = self.cliques.len() != n;
        if self.adjacency.len() != n {
            self.adjacency = vec![0; n];
        }
        // The vertices whose cliques an entered or left edge may change.
        let mut touched = 0u64;
        let enter_radius = enter_fraction * comm_radius;
        // A pair within both radii is an edge whatever it was.
        self.enter_radius = enter_radius.min(comm_radius);
        for i in 0..n {
            for j in (i + 1)..n {
                let squared = (positions[i] - positions[j]).norm_squared();
                let edge = self.adjacency[i] & (1 << j) != 0;
                // Clearly beyond r_com, or clearly within the entering radius (itself
                // within r_com), by the squared distance: no square root.
                let keep = if clearly_beyond(squared, comm_radius) {
                    false
                } else if enter_radius <= comm_radius && clearly_within(squared, enter_radius) {
                    true
                } else {
                    let r = squared.sqrt();
                    if r > comm_radius { false } else { edge || r <= enter_radius }
                };
                if keep != edge {
                    // Common neighbours are the same before and after: only (i, j) changed.
                    touched |= (1 << i) | (1 << j) | (self.adjacency[i] & self.adjacency[j]);
                }
                if keep {
                    self.adjacency[i] |= 1 << j;
                    self.adjacency[j] |= 1 << i;
                } else {
                    self.adjacency[i] &= !(1 << j);
                    self.adjacency[j] &= !(1 << i);
                }
            }
        }
        if resized {
            self.cliques = vec![Vec::new(); n];
            touched = cliques::first_vertices(n);
        }
        if touched != 0 {
            self.find_cliques(touched);
        }
    }

    /// The maximal cliques through each vertex of `vertices` (a bitset), for the current
    /// edges.
    fn find_cliques(&mut self, vertices: u64) {
        let graph = cliques::Neighbourhoods::of(&self.adjacency);
        for vertex in cliques::members(vertices) {
            graph.maximal_cliques_containing(vertex, &mut self.cliques[vertex]);
        }
    }

    /// Bit j of entry i is set when the edge (i, j) is protected (symmetric, no self-loops).
    pub fn adjacency(&self) -> &[u64] {
        &self.adjacency
    }

    /// The radius within which every pair is an edge after the latest update,
    /// min(enter_fraction, 1) · r_com, m; 0 before the first.
    pub fn enter_radius(&self) -> Real {
        self.enter_radius
    }

    /// The number of defenders in the graph.
    pub fn len(&self) -> usize {
        self.adjacency.len()
    }

    /// Whether the graph has no defender.
    pub fn is_empty(&self) -> bool {
        self.adjacency.is_empty()
    }

    /// The maximal cliques (member bitsets) containing `vertex`, in the order of
    /// [`maximal_cliques_containing`](cliques::maximal_cliques_containing); none for a
    /// vertex outside the graph.
    pub fn cliques_containing(&self, vertex: usize) -> &[u64] {
        self.cliques.get(vertex).map_or(&[], Vec::as_slice)
    }

    /// Whether (i, j) is an edge.
    pub fn has_edge(&self, i: usize, j: usize) -> bool {
        i != j && j < MAX_GRAPH_SIZE && self.adjacency.get(i).is_some_and(|row| row & (1 << j) != 0)
    }
}

/// Whether the plain communication graph (edges r_ij <= r_com) is connected.
///
/// A team of zero or one defender is connected.
pub fn communication_graph_connected(positions: &[Vec2], comm_radius: Real) -> bool {
    let n = positions.len();
    if n <= 1 {
        return true;
    }
    let mut reached = vec![false; n];
    let mut queue = VecDeque::from([0usize]);
    reached[0] = true;
    let mut count = 1;
    while let Some(i) = queue.pop_front() {
        for j in 0..n {
            if !reached[j] && within_comm_radius(positions[i], positions[j], comm_radius) {
                reached[j] = true;
                count += 1;
                queue.push_back(j);
            }
        }
    }
    count == n
}

/// dg(λ; δ1, δ2)/dλ of the barrier g(λ; δ1, δ2) (the kernel of paper Eq. 2 on λ2), taken at
/// max(λ, δ1 + 0.01(δ2 − δ1)) (SPEC.md §9):
///
/// ```text
/// s = λ − δ1,  Δ = δ2 − δ1
/// dg/dλ = −(1 + cos(π s/Δ))/s² − (π/Δ) sin(π s/Δ)/s   for 0 < s <= Δ,   0 for s > Δ
/// ```
/// Always <= 0; zero from λ = δ2 on. A non-positive Δ switches the barrier off (0).
pub fn barrier_derivative(lambda2: Real, floor: Real, ceiling: Real) -> Real {
    let width = ceiling - floor;
    if width <= 0.0 {
        return 0.0;
    }
    let s = (lambda2 - floor).max(0.01 * width);
    if s >= width {
        return 0.0;
    }
    let phase = PI * s / width;
    -(1.0 + phase.cos()) / (s * s) - (PI / width) * phase.sin() / s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::vec2;

    fn line(spacings: &[Real]) -> Vec<Vec2> {
        let mut x = 0.0;
        let mut points = vec![vec2(0.0, 0.0)];
        for s in spacings {
            x += s;
            points.push(vec2(x, 0.0));
        }
        points
    }

    #[test]
    fn edges_enter_at_the_inner_radius_and_leave_beyond_the_outer() {
        let mut graph = ProtectedGraph::default();
        graph.update(&line(&[4.5]), 5.0, 0.8);
        assert!(!graph.has_edge(0, 1), "4.5 m > 4 m: no entry");
        graph.update(&line(&[3.9]), 5.0, 0.8);
        assert!(graph.has_edge(0, 1) && graph.has_edge(1, 0));
        graph.update(&line(&[4.9]), 5.0, 0.8);
        assert!(graph.has_edge(0, 1), "inside r_com: kept");
        graph.update(&line(&[5.1]), 5.0, 0.8);
        assert!(!graph.has_edge(0, 1));
        graph.update(&line(&[4.9]), 5.0, 0.8);
        assert!(!graph.has_edge(0, 1), "re-entry needs 4 m again");
    }

    #[test]
    fn the_kept_cliques_are_those_of_the_current_edges() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut graph = ProtectedGraph::default();
        let mut positions: Vec<Vec2> =
            (0..20).map(|_| vec2(rng.random_range(0.0..12.0), rng.random_range(0.0..12.0))).collect();
        let mut recomputed = 0;
        for step in 0..300 {
            // A random walk, and a change of team size now and then.
            if step % 97 == 96 {
                positions.truncate(positions.len() - 3);
            }
            for p in &mut positions {
                *p += vec2(rng.random_range(-0.3..0.3), rng.random_range(-0.3..0.3));
            }
            let before = graph.adjacency().to_vec();
            graph.update(&positions, 5.0, 0.8);
            recomputed += usize::from(before != graph.adjacency());
            for vertex in 0..=positions.len() {
                assert_eq!(
                    graph.cliques_containing(vertex),
                    cliques::maximal_cliques_containing(vertex, graph.adjacency()),
                    "step {step}, vertex {vertex}"
                );
            }
        }
        assert!(recomputed > 10 && recomputed < 290, "edges changed at {recomputed} of 300 steps");
    }

    #[test]
    fn team_size_change_resets_the_graph() {
        let mut graph = ProtectedGraph::default();
        graph.update(&line(&[1.0, 1.0]), 5.0, 0.8);
        assert_eq!(graph.adjacency(), [0b110, 0b101, 0b011]);
        graph.update(&line(&[4.5]), 5.0, 0.8);
        assert_eq!(graph.adjacency(), [0, 0]);
    }

    #[test]
    fn communication_graph_connectivity_on_lines() {
        assert!(communication_graph_connected(&line(&[5.0, 4.0, 5.0]), 5.0));
        assert!(!communication_graph_connected(&line(&[5.0, 5.01, 1.0]), 5.0));
        assert!(communication_graph_connected(&[], 5.0));
        assert!(communication_graph_connected(&[vec2(1.0, 1.0)], 5.0));
        // A star: connected through the centre only.
        let star = [vec2(0.0, 0.0), vec2(4.0, 0.0), vec2(-4.0, 0.0), vec2(0.0, 4.0)];
        assert!(communication_graph_connected(&star, 5.0));
        assert!(!communication_graph_connected(&star[1..], 5.0));
    }

    #[test]
    fn barrier_derivative_is_zero_above_the_ceiling_and_steep_near_the_floor() {
        assert_eq!(barrier_derivative(0.08, 0.02, 0.08), 0.0);
        assert_eq!(barrier_derivative(0.5, 0.02, 0.08), 0.0);
        // s = Δ/2: −(1 + 0)/s² − (π/Δ)(1)/s with Δ = 0.06, s = 0.03.
        let expected = -1.0 / 0.0009 - (PI / 0.06) / 0.03;
        assert!((barrier_derivative(0.05, 0.02, 0.08) - expected).abs() < 1e-9);
        // Below the clamp the value is frozen at s = 0.01 Δ.
        assert_eq!(barrier_derivative(0.0, 0.02, 0.08), barrier_derivative(0.0206, 0.02, 0.08));
        assert!(barrier_derivative(0.021, 0.02, 0.08) < barrier_derivative(0.03, 0.02, 0.08));
    }

    #[test]
    fn barrier_derivative_matches_finite_differences_of_the_barrier() {
        // g(λ) = (1 + cos(π s/Δ))/s, the barrier whose derivative §8.3 gives.
        let barrier = |l: Real| {
            let s: Real = l - 0.02;
            (1.0 + (PI * s / 0.06).cos()) / s
        };
        for &l in &[0.025, 0.04, 0.06, 0.075] {
            let h = 1e-7;
            let numeric = (barrier(l + h) - barrier(l - h)) / (2.0 * h);
            let analytic = barrier_derivative(l, 0.02, 0.08);
            assert!((numeric - analytic).abs() < 1e-4 * analytic.abs(), "{numeric} vs {analytic}");
        }
    }
}
