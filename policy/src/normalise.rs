//! Fixed-bound feature normalisation (SPEC.md §8): each feature x with bounds
//! [lo, hi] maps to `clip(2 (x − lo)/(hi − lo) − 1, −1, 1)`, the same map for
//! both networks; the bounds are stored with the checkpoint.

use serde::{Deserialize, Serialize};

/// The bounds [lo, hi] of one feature (hi > lo).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FeatureBounds {
    /// Lower bound (maps to −1).
    pub lo: f64,
    /// Upper bound (maps to +1).
    pub hi: f64,
}

impl FeatureBounds {
    /// The bounds [lo, hi].
    pub const fn new(lo: f64, hi: f64) -> Self {
        Self { lo, hi }
    }

    /// `clip(2 (x − lo)/(hi − lo) − 1, −1, 1)`; a NaN input maps to 0, the centre.
    pub fn normalise(&self, x: f64) -> f64 {
        let y = 2.0 * (x - self.lo) / (self.hi - self.lo) - 1.0;
        if y.is_nan() { 0.0 } else { y.clamp(-1.0, 1.0) }
    }

    /// The inverse map on [−1, 1]: `lo + (y + 1)(hi − lo)/2` (inputs outside are clipped first).
    pub fn denormalise(&self, y: f64) -> f64 {
        self.lo + (y.clamp(-1.0, 1.0) + 1.0) * 0.5 * (self.hi - self.lo)
    }
}

/// Normalises every value with its bounds (the shorter of the two lengths is used).
pub fn normalise_all(values: &[f64], bounds: &[FeatureBounds]) -> Vec<f64> {
    values.iter().zip(bounds).map(|(x, b)| b.normalise(*x)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn maps_bounds_to_unit_interval_ends_and_clips() {
        let b = FeatureBounds::new(0.8, 3.0);
        assert_eq!(b.normalise(0.8), -1.0);
        assert_eq!(b.normalise(3.0), 1.0);
        assert!((b.normalise(1.9)).abs() < 1e-12);
        assert_eq!(b.normalise(10.0), 1.0);
        assert_eq!(b.normalise(-10.0), -1.0);
        assert_eq!(b.normalise(f64::NAN), 0.0);
    }

    proptest! {
        #[test]
        fn round_trip_inside_the_bounds(lo in -50.0f64..50.0, width in 0.1f64..100.0, t in 0.0f64..=1.0) {
            let b = FeatureBounds::new(lo, lo + width);
            let x = lo + t * width;
            let back = b.denormalise(b.normalise(x));
            prop_assert!((back - x).abs() < 1e-9 * (1.0 + x.abs()));
        }

        #[test]
        fn output_always_in_unit_interval(x in -1e6f64..1e6) {
            let y = FeatureBounds::new(0.0, 20.0).normalise(x);
            prop_assert!((-1.0..=1.0).contains(&y));
        }
    }
}
