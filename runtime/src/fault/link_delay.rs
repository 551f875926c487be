//! Seeded per-link delay: each directed link between defenders carries its messages a
//! fixed number of steps late, drawn once per link from `[min_steps, max_steps]` by a
//! hash of (seed, sender, receiver), so that every process (and the in-process World)
//! that asks about a link gets the same answer without talking to the others.

use serde::{Deserialize, Serialize};

/// How late the messages on each link arrive, in steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct LinkDelay {
    /// The shortest delay of a link, steps.
    pub min_steps: u32,
    /// The longest delay of a link, steps.
    pub max_steps: u32,
    /// Seed of the draw of each link's delay.
    pub seed: u64,
}

impl LinkDelay {
    /// No delay on any link.
    pub const NONE: LinkDelay = LinkDelay { min_steps: 0, max_steps: 0, seed: 0 };

    /// The delay of the link `from -> to`, steps.
    pub fn steps(&self, from: usize, to: usize) -> u32 {
        if self.max_steps <= self.min_steps {
            return self.min_steps;
        }
        let span = u64::from(self.max_steps - self.min_steps) + 1;
        let key = self.seed ^ ((from as u64) << 32 | (to as u64 & 0xffff_ffff)).rotate_left(17);
        self.min_steps + (split_mix(key) % span) as u32
    }

    /// Whether some link is late.
    pub fn is_none(&self) -> bool {
        self.max_steps == 0
    }
}

/// SplitMix64's finaliser: a well-mixed 64-bit hash of `x`.
fn split_mix(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_link_gets_a_fixed_delay_in_range_and_the_range_is_covered() {
        let delay = LinkDelay { min_steps: 1, max_steps: 3, seed: 5 };
        let mut seen = [0_u32; 4];
        for from in 0..20 {
            for to in 0..20 {
                let d = delay.steps(from, to);
                assert!((1..=3).contains(&d), "{d}");
                assert_eq!(d, delay.steps(from, to), "a link's delay does not change");
                seen[d as usize] += 1;
            }
        }
        assert!(seen[1..].iter().all(|&c| c > 80), "{seen:?}");
        let other = LinkDelay { seed: 6, ..delay };
        assert!((0..20).any(|j| other.steps(0, j) != delay.steps(0, j)), "the seed changes the draw");
    }

    #[test]
    fn equal_bounds_delay_every_link_alike_and_none_delays_nothing() {
        let all = LinkDelay { min_steps: 2, max_steps: 2, seed: 9 };
        assert!((0..8).all(|i| (0..8).all(|j| all.steps(i, j) == 2)));
        assert!(LinkDelay::NONE.is_none() && LinkDelay::NONE.steps(3, 4) == 0);
    }
}
