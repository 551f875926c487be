//! λ2 of a weighted clique and dλ2/dp_k from the Fiedler vector (notes/connectivity.md §8.2). OWNER: helper H2.

use crate::math::{Real, Vec2};

/// λ2 of the clique `members` (indices into `positions`) with weights
/// a_ij = (1 + cos(π r_ij/r_com))/2, and dλ2/dp_k for member `k` (averaged over the
/// eigenspace when λ2 is repeated).
pub fn algebraic_connectivity_gradient(members: &[usize], positions: &[Vec2], comm_radius: Real, k: usize) -> (Real, Vec2) {
    let _ = (members, positions, comm_radius, k);
    todo!("H2")
}
