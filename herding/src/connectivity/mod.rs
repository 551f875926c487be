//! The connectivity term u_c (SPEC.md §9, notes/connectivity.md). OWNER: helper H2.
//!
//! - [`ProtectedGraph`]: the graph whose cliques are protected, with hysteresis
//!   (an edge enters at r <= 0.8 r_com and leaves at r > r_com);
//! - [`cliques`]: maximal cliques containing a vertex, Bron–Kerbosch with pivoting on u64 bitsets;
//! - [`fiedler`]: λ2 of a weighted clique and its gradient from the Fiedler vector.

pub mod cliques;
pub mod fiedler;

use crate::math::{Real, Vec2};

/// Adjacency as one u64 bitset per defender (N <= 64), kept between steps for hysteresis.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ProtectedGraph {
    pub adjacency: Vec<u64>,
}

impl ProtectedGraph {
    /// Updates the edges from the current positions: (i, j) enters when r_ij <= enter_fraction·r_com
    /// and leaves when r_ij > r_com.
    pub fn update(&mut self, positions: &[Vec2], comm_radius: Real, enter_fraction: Real) {
        let _ = (positions, comm_radius, enter_fraction);
        todo!("H2")
    }
}

/// Whether the plain communication graph (edges r_ij <= r_com) is connected.
pub fn communication_graph_connected(positions: &[Vec2], comm_radius: Real) -> bool {
    let _ = (positions, comm_radius);
    todo!("H2")
}
