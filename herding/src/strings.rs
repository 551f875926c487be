//! Strings: the virtual barriers between index-adjacent defenders (SPEC.md §5).
//!
//! String i joins defenders i and i+1 (0-based), string N−1 the closing pair (N−1, 0);
//! each exists when the actual distance is <= the effective threshold 1.05 λ_str r_str.

use crate::math::{Real, Vec2};

/// Which of the N strings exist, `present[i]` for the pair (i, (i+1) mod N).
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct Strings {
    /// `present[i]`: the string between defenders i and (i+1) mod N exists.
    pub present: Vec<bool>,
}

impl Strings {
    /// The strings of defenders at `positions` with effective threshold `threshold` (m):
    /// string i exists when |p_i − p_(i+1) mod N| <= threshold. Fewer than two defenders
    /// have no strings (and no closed loop).
    pub fn of(positions: &[Vec2], threshold: Real) -> Self {
        let n = positions.len();
        if n < 2 {
            return Self::default();
        }
        let present = (0..n).map(|i| (positions[i] - positions[(i + 1) % n]).norm() <= threshold).collect();
        Self { present }
    }

    /// How many strings exist.
    pub fn count(&self) -> usize {
        self.present.iter().filter(|&&p| p).count()
    }

    /// All N strings exist (SPEC.md §6 "closed loop").
    pub fn closed_loop(&self) -> bool {
        !self.present.is_empty() && self.present.iter().all(|&p| p)
    }

    /// The existing segments as (a, b) endpoint pairs.
    pub fn segments<'a>(&'a self, positions: &'a [Vec2]) -> impl Iterator<Item = (Vec2, Vec2)> + 'a {
        let n = positions.len();
        self.present.iter().enumerate().filter(|(_, p)| **p).map(move |(i, _)| (positions[i], positions[(i + 1) % n]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::vec2;

    #[test]
    fn each_adjacent_pair_and_the_closing_pair_is_tested_against_the_threshold() {
        // Square of side 3 with one corner pulled out: (0,0) (3,0) (3,3) (0,3.2).
        let p = [vec2(0.0, 0.0), vec2(3.0, 0.0), vec2(3.0, 3.0), vec2(0.0, 3.2)];
        let s = Strings::of(&p, 3.15);
        // 0-1: 3, 1-2: 3, 2-3: sqrt(9 + 0.04) = 3.0067, 3-0: 3.2
        assert_eq!(s.present, vec![true, true, true, false]);
        assert!(!s.closed_loop());
        assert_eq!(s.count(), 3);
        assert!(Strings::of(&p, 3.2).closed_loop());
    }

    #[test]
    fn a_distance_equal_to_the_threshold_is_a_string() {
        let p = [vec2(0.0, 0.0), vec2(2.0, 0.0), vec2(1.0, 1.0)];
        assert_eq!(Strings::of(&p, 2.0).present, vec![true, true, true]);
        assert_eq!(Strings::of(&p, 1.99).present, vec![false, true, true]);
    }

    #[test]
    fn segments_follow_the_present_strings() {
        let p = [vec2(0.0, 0.0), vec2(1.0, 0.0), vec2(5.0, 0.0)];
        let s = Strings::of(&p, 1.0);
        let segs: Vec<_> = s.segments(&p).collect();
        assert_eq!(segs, vec![(p[0], p[1])]);
    }

    #[test]
    fn fewer_than_two_defenders_have_no_loop() {
        assert!(!Strings::of(&[], 3.0).closed_loop());
        assert!(!Strings::of(&[vec2(0.0, 0.0)], 3.0).closed_loop());
    }
}
