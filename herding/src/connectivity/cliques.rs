//! Maximal cliques containing one vertex (Bron–Kerbosch with Tomita pivoting, u64 bitsets). OWNER: helper H2.

/// Every maximal clique (as a bitset) of the graph `adjacency` that contains `vertex`.
pub fn maximal_cliques_containing(vertex: usize, adjacency: &[u64]) -> Vec<u64> {
    let _ = (vertex, adjacency);
    todo!("H2")
}
