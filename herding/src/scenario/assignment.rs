//! Minimum-cost assignment (the linear assignment problem) by the O(n³) Hungarian
//! algorithm with row and column potentials (Kuhn–Munkres, shortest augmenting paths).
//! Used to re-label sampled defenders to their slots (SPEC.md §11); N <= 64 makes brute
//! force impossible and this instant.
//!
//! ```
//! use herding::scenario::assignment::min_cost_assignment;
//! let cost = vec![vec![4.0, 1.0, 3.0], vec![2.0, 0.0, 5.0], vec![3.0, 2.0, 2.0]];
//! assert_eq!(min_cost_assignment(&cost), vec![1, 0, 2]); // 1 + 2 + 2 = 5
//! ```

use crate::math::Real;

/// For a square matrix `cost` (rows × columns, finite entries), the column assigned to each
/// row so that the sum of `cost[row][column]` is minimal and every column is used once.
pub fn min_cost_assignment(cost: &[Vec<Real>]) -> Vec<usize> {
    let n = cost.len();
    debug_assert!(cost.iter().all(|row| row.len() == n), "cost must be square");
    // 1-based potentials; column 0 is the virtual start of every augmenting path.
    let mut row_potential = vec![0.0; n + 1];
    let mut column_potential = vec![0.0; n + 1];
    // row_of_column[j]: the row matched to column j (0 = none).
    let mut row_of_column = vec![0usize; n + 1];
    let mut previous_column = vec![0usize; n + 1];
    for row in 1..=n {
        row_of_column[0] = row;
        let mut column = 0;
        let mut slack = vec![Real::INFINITY; n + 1];
        let mut visited = vec![false; n + 1];
        loop {
            visited[column] = true;
            let i = row_of_column[column];
            let mut delta = Real::INFINITY;
            let mut next = 0;
            for j in 1..=n {
                if visited[j] {
                    continue;
                }
                let reduced = cost[i - 1][j - 1] - row_potential[i] - column_potential[j];
                if reduced < slack[j] {
                    slack[j] = reduced;
                    previous_column[j] = column;
                }
                if slack[j] < delta {
                    delta = slack[j];
                    next = j;
                }
            }
            if next == 0 {
                // Only reachable with non-finite costs; keep the matching found so far.
                break;
            }
            for j in 0..=n {
                if visited[j] {
                    row_potential[row_of_column[j]] += delta;
                    column_potential[j] -= delta;
                } else {
                    slack[j] -= delta;
                }
            }
            column = next;
            if row_of_column[column] == 0 {
                break;
            }
        }
        // Augment along the path back to the virtual column.
        while column != 0 {
            let before = previous_column[column];
            row_of_column[column] = row_of_column[before];
            column = before;
        }
    }
    let mut assignment = vec![0; n];
    for j in 1..=n {
        if row_of_column[j] > 0 {
            assignment[row_of_column[j] - 1] = j - 1;
        }
    }
    assignment
}

#[cfg(test)]
mod tests {
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;

    fn total(cost: &[Vec<Real>], assignment: &[usize]) -> Real {
        assignment.iter().enumerate().map(|(i, &j)| cost[i][j]).sum()
    }

    /// The minimum over all permutations, by Heap's algorithm.
    fn brute_force_minimum(cost: &[Vec<Real>]) -> Real {
        let n = cost.len();
        let mut perm: Vec<usize> = (0..n).collect();
        let mut best = total(cost, &perm);
        let mut c = vec![0; n];
        let mut i = 0;
        while i < n {
            if c[i] < i {
                if i % 2 == 0 {
                    perm.swap(0, i)
                } else {
                    perm.swap(c[i], i)
                }
                best = best.min(total(cost, &perm));
                c[i] += 1;
                i = 0;
            } else {
                c[i] = 0;
                i += 1;
            }
        }
        best
    }

    #[test]
    fn matches_brute_force_on_random_matrices() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for trial in 0..300 {
            let n = 1 + trial % 7;
            let cost: Vec<Vec<Real>> = (0..n).map(|_| (0..n).map(|_| rng.random_range(-5.0..10.0)).collect()).collect();
            let assignment = min_cost_assignment(&cost);
            let mut used = assignment.clone();
            used.sort_unstable();
            assert_eq!(used, (0..n).collect::<Vec<_>>(), "a permutation");
            assert!((total(&cost, &assignment) - brute_force_minimum(&cost)).abs() < 1e-9, "trial {trial}");
        }
    }

    #[test]
    fn recovers_a_hidden_permutation_of_64() {
        // Cost 0 on a shuffled diagonal, 1 elsewhere: the unique optimum is the shuffle.
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let mut hidden: Vec<usize> = (0..64).collect();
        for i in (1..64).rev() {
            hidden.swap(i, rng.random_range(0..=i));
        }
        let cost: Vec<Vec<Real>> = (0..64)
            .map(|i| (0..64).map(|j| if hidden[i] == j { 0.0 } else { 1.0 + rng.random::<Real>() }).collect())
            .collect();
        assert_eq!(min_cost_assignment(&cost), hidden);
        assert!(min_cost_assignment(&[]).is_empty());
    }
}
