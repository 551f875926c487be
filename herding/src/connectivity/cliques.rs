//! Maximal cliques containing one vertex (Bron–Kerbosch with Tomita pivoting, u64 bitsets).
//!
//! Every clique through i lies in {i} ∪ N(i), so the maximal cliques of G that contain i are
//! exactly the output of Bron–Kerbosch started from R = {i}, P = N(i), X = ∅. Each recursion picks the
//! pivot u ∈ P ∪ X maximising |P ∩ N(u)| and branches only on P \ N(u) (Tomita et al.).
//! Sets are `u64` bitsets (bit j = defender j), so the graph has at most 64 vertices.

/// The vertices of the bitset `set`, in increasing order.
#[inline]
pub fn members(mut set: u64) -> impl Iterator<Item = usize> {
    std::iter::from_fn(move || {
        (set != 0).then(|| {
            let v = set.trailing_zeros() as usize;
            set &= set - 1;
            v
        })
    })
}

/// The bitset of vertices 0..n (all 64 for n >= 64).
#[inline]
pub fn first_vertices(n: usize) -> u64 {
    if n >= 64 { u64::MAX } else { (1u64 << n) - 1 }
}

/// Every maximal clique (as a bitset) of the graph `adjacency` that contains `vertex`.
///
/// `adjacency[j]` is the neighbour bitset of vertex j (self-loops are ignored). A vertex
/// without neighbours yields the single clique `{vertex}`; a vertex outside the graph
/// (`vertex >= adjacency.len()` or `vertex >= 64`) yields no clique.
pub fn maximal_cliques_containing(vertex: usize, adjacency: &[u64]) -> Vec<u64> {
    let mut cliques = Vec::new();
    if vertex < adjacency.len() {
        Neighbourhoods::of(adjacency).maximal_cliques_containing(vertex, &mut cliques);
    }
    cliques
}

/// The adjacency bitsets with self-loops and vertices outside the graph masked out: made
/// once for the searches from several vertices of one graph.
pub struct Neighbourhoods {
    masked: [u64; 64],
}

impl Neighbourhoods {
    /// The graph of `adjacency` (`adjacency[j]` the neighbour bitset of vertex j).
    pub fn of(adjacency: &[u64]) -> Self {
        let existing = first_vertices(adjacency.len());
        let mut masked = [0u64; 64];
        for (v, (slot, row)) in masked.iter_mut().zip(adjacency).enumerate() {
            *slot = row & !(1u64 << v) & existing;
        }
        Self { masked }
    }

    /// What [`maximal_cliques_containing`] gives for `vertex`, into `cliques` (cleared
    /// first); none for a vertex at 64 or beyond.
    pub fn maximal_cliques_containing(&self, vertex: usize, cliques: &mut Vec<u64>) {
        cliques.clear();
        if vertex < 64 {
            self.expand(1u64 << vertex, self.neighbours(vertex), 0, cliques);
        }
    }

    /// N(v) without v itself.
    #[inline]
    fn neighbours(&self, v: usize) -> u64 {
        self.masked[v]
    }

    /// One Bron–Kerbosch call: R the clique so far, P the candidates, X the excluded.
    fn expand(&self, clique: u64, mut candidates: u64, mut excluded: u64, out: &mut Vec<u64>) {
        if candidates == 0 {
            if excluded == 0 {
                out.push(clique);
            }
            return;
        }
        let pivot = self.pivot(candidates | excluded, candidates);
        let mut branch = candidates & !self.neighbours(pivot);
        while branch != 0 {
            let v = branch.trailing_zeros() as usize;
            let bit = 1u64 << v;
            let n_v = self.neighbours(v);
            self.expand(clique | bit, candidates & n_v, excluded & n_v, out);
            candidates &= !bit;
            excluded |= bit;
            branch &= !bit;
        }
    }

    /// The u ∈ `pool` with the most neighbours in `candidates` (Tomita's pivot).
    fn pivot(&self, mut pool: u64, candidates: u64) -> usize {
        let mut best = pool.trailing_zeros() as usize;
        let mut best_count = 0;
        while pool != 0 {
            let u = pool.trailing_zeros() as usize;
            let count = (candidates & self.neighbours(u)).count_ones();
            if count > best_count {
                best = u;
                best_count = count;
            }
            pool &= pool - 1;
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn random_graph(n: usize, density: f64, rng: &mut impl Rng) -> Vec<u64> {
        let mut adjacency = vec![0u64; n];
        for i in 0..n {
            for j in (i + 1)..n {
                if rng.random::<f64>() < density {
                    adjacency[i] |= 1 << j;
                    adjacency[j] |= 1 << i;
                }
            }
        }
        adjacency
    }

    fn is_clique(set: u64, adjacency: &[u64]) -> bool {
        (0..adjacency.len()).filter(|&v| set & (1 << v) != 0).all(|v| (set & !(1u64 << v)) & !adjacency[v] == 0)
    }

    /// Reference: every subset containing `vertex` that is a clique and cannot be extended.
    fn brute_force_maximal_cliques(vertex: usize, adjacency: &[u64]) -> Vec<u64> {
        let n = adjacency.len();
        let mut out: Vec<u64> = (0u64..(1 << n))
            .filter(|&s| s & (1 << vertex) != 0 && is_clique(s, adjacency))
            .filter(|&s| (0..n).all(|w| s & (1 << w) != 0 || !is_clique(s | (1 << w), adjacency)))
            .collect();
        out.sort_unstable();
        out
    }

    #[test]
    fn matches_brute_force_on_random_graphs() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for trial in 0..300 {
            let n = 1 + trial % 12;
            let density = [0.2, 0.5, 0.8][trial % 3];
            let adjacency = random_graph(n, density, &mut rng);
            for vertex in 0..n {
                let mut found = maximal_cliques_containing(vertex, &adjacency);
                found.sort_unstable();
                assert_eq!(found, brute_force_maximal_cliques(vertex, &adjacency), "n={n} vertex={vertex}");
            }
        }
    }

    #[test]
    fn isolated_vertex_is_its_own_clique() {
        let adjacency = vec![0b010, 0b001, 0b000];
        assert_eq!(maximal_cliques_containing(2, &adjacency), vec![0b100]);
        assert_eq!(maximal_cliques_containing(0, &adjacency), vec![0b011]);
    }

    #[test]
    fn triangle_with_tail_has_two_cliques_at_the_junction() {
        // 0-1-2 triangle, 2-3 edge.
        let adjacency = vec![0b0110, 0b0101, 0b1011, 0b0100];
        let mut found = maximal_cliques_containing(2, &adjacency);
        found.sort_unstable();
        assert_eq!(found, vec![0b0111, 0b1100]);
        assert_eq!(maximal_cliques_containing(3, &adjacency), vec![0b1100]);
    }

    #[test]
    fn vertex_outside_graph_has_no_clique() {
        assert!(maximal_cliques_containing(5, &[0, 0]).is_empty());
    }
}
