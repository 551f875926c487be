//! Which defenders serve which attacker (notes/baselines.md §2.2 "Multi-attacker
//! extension", §3.2, §4.2 "Assignment"), and where each member stands around it.
//!
//! The world's strings join index-consecutive defenders (SPEC.md §5), so a group is a
//! block of consecutive indices: 9 + 3 gives {0, 1, 2}, {3, 4, 5}, {6, 7, 8}. Which block
//! serves which attacker is a minimum-cost assignment (Hungarian method of
//! `herding::scenario::assignment`, cost Σ |p_i − p_j| over the block), kept until a new
//! one is cheaper by a given fraction so the roles do not flicker. Around its attacker a
//! block of k stands in index order with its middle member toward the protected area, so
//! the strings between consecutive members face p_p and the side without a string faces
//! away from it:
//!
//! ```text
//! member r of k:  direction e(θ_p + (r − (k − 1)/2) 2π/k),  θ_p the bearing from the attacker to p_p
//! ```
//! (a choice of this harness: the notes' assignment by slots would join members by no
//! string at all).

use std::f64::consts::PI;
use std::ops::Range;

use herding::geometry::inside_polygon;
use herding::math::{Real, Vec2, bearing, heading_vector};
use herding::scenario::assignment::min_cost_assignment;

/// While guiding, an attacker counts as held within this distance of a member of its
/// group, m: the attackers' repulsion from the formation reaches 7 to 14 m (r_ad_avo,
/// SPEC.md §3), so an attacker pushed ahead of its group keeps fleeing it.
pub const HOLD_REACH: Real = 6.0;

/// The blocks of consecutive defenders, as equal as N and M allow (the first N mod M get
/// one more).
pub fn blocks(defenders: usize, attackers: usize) -> Vec<Range<usize>> {
    let m = attackers.max(1);
    let (base, extra) = (defenders / m, defenders % m);
    let mut start = 0;
    (0..m)
        .map(|g| {
            let len = base + usize::from(g < extra);
            let block = start..start + len;
            start += len;
            block
        })
        .collect()
}

/// The direction from an attacker to member `rank` of a group of `k` whose middle member
/// faces `toward_protected` (rad).
pub fn place_on_ring(toward_protected: Real, rank: usize, k: usize) -> Vec2 {
    let offset = rank as Real - (k as Real - 1.0) / 2.0;
    heading_vector(toward_protected + offset * 2.0 * PI / k.max(1) as Real)
}

/// The groups: which block of defenders serves each attacker.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Groups {
    blocks: Vec<Range<usize>>,
    /// block_of[j]: the block serving attacker j.
    block_of: Vec<usize>,
}

impl Groups {
    /// Forgets the assignment (a new mission).
    pub fn reset(&mut self) {
        self.blocks.clear();
        self.block_of.clear();
    }

    /// Whether an assignment exists.
    pub fn is_set(&self) -> bool {
        !self.block_of.is_empty()
    }

    /// Re-assigns the blocks to the attackers when a new assignment is cheaper by
    /// `switch_gain` (e.g. 0.2) than the current one (always on the first call).
    pub fn update(&mut self, defenders: &[Vec2], attackers: &[Vec2], switch_gain: Real) {
        let m = attackers.len();
        if self.blocks.len() != m || self.blocks.last().map_or(0, |b| b.end) != defenders.len() {
            self.blocks = blocks(defenders.len(), m);
            self.block_of.clear();
        }
        let cost: Vec<Vec<Real>> = (0..m)
            .map(|j| {
                self.blocks.iter().map(|b| b.clone().map(|i| (defenders[i] - attackers[j]).norm()).sum()).collect()
            })
            .collect();
        let best = min_cost_assignment(&cost);
        let total = |block_of: &[usize]| -> Real { block_of.iter().enumerate().map(|(j, &g)| cost[j][g]).sum() };
        if self.block_of.len() != m || total(&best) < (1.0 - switch_gain) * total(&self.block_of) {
            self.block_of = best;
        }
    }

    /// The defenders serving attacker `j`, in index order (empty before the first update).
    pub fn members(&self, j: usize) -> Range<usize> {
        self.block_of.get(j).map_or(0..0, |&g| self.blocks[g].clone())
    }

    /// While guiding, whether every attacker is still held: within [`HOLD_REACH`] of a
    /// member of its group (pushed ahead of its group, it keeps fleeing it).
    pub fn hold(&self, defenders: &[herding::dynamics::Robot], attackers: &[herding::dynamics::Robot]) -> bool {
        self.is_set()
            && attackers
                .iter()
                .enumerate()
                .all(|(j, a)| self.members(j).any(|i| (defenders[i].position - a.position).norm() <= HOLD_REACH))
    }

    /// The attacker defender `i` serves, with its rank in the group and the group's size.
    pub fn role(&self, i: usize) -> Option<(usize, usize, usize)> {
        self.block_of.iter().enumerate().find_map(|(j, &g)| {
            let b = &self.blocks[g];
            b.contains(&i).then(|| (j, i - b.start, b.len()))
        })
    }
}

/// Whether the `members` enclose `attacker`: at least three, the polygon they make in order
/// of bearing around it holds it strictly inside, and no side is longer than `max_side`
/// (a string, r_str, could span every side).
pub fn encloses(attacker: Vec2, members: &[Vec2], max_side: Real) -> bool {
    if members.len() < 3 {
        return false;
    }
    let mut ring = members.to_vec();
    ring.sort_by(|a, b| bearing(a - attacker).total_cmp(&bearing(b - attacker)));
    let k = ring.len();
    (0..k).all(|a| (ring[a] - ring[(a + 1) % k]).norm() <= max_side) && inside_polygon(attacker, &ring)
}

#[cfg(test)]
mod tests {
    use super::*;
    use herding::math::vec2;

    #[test]
    fn blocks_are_consecutive_and_as_equal_as_possible() {
        assert_eq!(blocks(9, 3), vec![0..3, 3..6, 6..9]);
        assert_eq!(blocks(10, 3), vec![0..4, 4..7, 7..10]);
    }

    #[test]
    fn each_block_serves_its_nearest_attacker_and_keeps_it_unless_much_cheaper() {
        let attackers = [vec2(0.0, 0.0), vec2(100.0, 0.0)];
        let far_first: Vec<Vec2> = [99.0, 98.0, 97.0, 1.0, 2.0, 3.0].iter().map(|&x| vec2(x, 0.0)).collect();
        let mut groups = Groups::default();
        groups.update(&far_first, &attackers, 0.2);
        assert_eq!((groups.members(0), groups.members(1)), (3..6, 0..3));
        assert_eq!(groups.role(4), Some((0, 1, 3)));
        // Both blocks now as near either attacker: no 20 % gain, the roles stay.
        let middle: Vec<Vec2> = [50.0, 50.0, 50.0, 50.0, 50.0, 50.0].iter().map(|&x| vec2(x, 0.0)).collect();
        groups.update(&middle, &attackers, 0.2);
        assert_eq!(groups.members(0), 3..6);
        let near_first: Vec<Vec2> = [1.0, 2.0, 3.0, 99.0, 98.0, 97.0].iter().map(|&x| vec2(x, 0.0)).collect();
        groups.update(&near_first, &attackers, 0.2);
        assert_eq!(groups.members(0), 0..3);
    }

    #[test]
    fn the_middle_member_faces_the_protected_area() {
        let toward = 0.3;
        assert!((place_on_ring(toward, 1, 3) - heading_vector(toward)).norm() < 1e-12);
        assert!((place_on_ring(toward, 0, 3) - heading_vector(toward - 2.0 * PI / 3.0)).norm() < 1e-12);
        assert!((place_on_ring(toward, 2, 3) - heading_vector(toward + 2.0 * PI / 3.0)).norm() < 1e-12);
    }

    #[test]
    fn three_close_members_on_every_side_enclose_and_a_wide_or_one_sided_group_does_not() {
        let ring: Vec<Vec2> = (0..3).map(|s| heading_vector(2.0 * s as Real) * 1.0).collect();
        assert!(encloses(Vec2::zeros(), &ring, 3.0));
        assert!(!encloses(Vec2::zeros(), &ring, 1.0), "sides of 1.7 m are longer than 1 m");
        let one_side = [vec2(1.0, 0.0), vec2(1.0, 1.0), vec2(1.0, -1.0)];
        assert!(!encloses(Vec2::zeros(), &one_side, 3.0));
        assert!(!encloses(Vec2::zeros(), &ring[..2], 3.0));
    }
}
