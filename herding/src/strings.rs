//! Strings: the virtual barriers between index-adjacent defenders (SPEC.md §5). OWNER: helper H1.
//!
//! String i joins defenders i and i+1 (0-based), string N−1 the closing pair (N−1, 0);
//! each exists when the actual distance is <= the effective threshold 1.05 λ_str r_str.

use crate::math::{Real, Vec2};

/// Which of the N strings exist, `present[i]` for the pair (i, (i+1) mod N).
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct Strings {
    pub present: Vec<bool>,
}

impl Strings {
    /// The strings of defenders at `positions` with effective threshold `threshold` (m).
    pub fn of(positions: &[Vec2], threshold: Real) -> Self {
        let _ = (positions, threshold);
        todo!("H1")
    }

    /// All N strings exist (SPEC.md §6 "closed loop").
    pub fn closed_loop(&self) -> bool {
        !self.present.is_empty() && self.present.iter().all(|&p| p)
    }

    /// The existing segments as (a, b) endpoint pairs.
    pub fn segments<'a>(&'a self, positions: &'a [Vec2]) -> impl Iterator<Item = (Vec2, Vec2)> + 'a {
        let n = positions.len();
        self.present
            .iter()
            .enumerate()
            .filter(|(_, p)| **p)
            .map(move |(i, _)| (positions[i], positions[(i + 1) % n]))
    }
}
