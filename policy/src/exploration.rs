//! Exploration in normalised action space (SPEC.md §8): Gaussian noise per component
//! with σ a fraction of that component's bound (0.1), clipped to the bounds; and
//! uniform random actions for the warm-up.
//!
//! Actions are normalised to [-1, 1]^A, so "σ = 0.1 of the bound" is σ = 0.1 here
//! for every component, and clipping to the bounds is clipping to [-1, 1] (SPEC.md
//! §13: the prototype's σ was absolute and unclipped).

use rand::Rng;
use rand_distr::{Distribution, Normal};

/// Adds N(0, σ²) to every component of a normalised action and clips to [-1, 1].
/// A σ that is not positive and finite adds nothing.
pub fn add_gaussian_noise<R: Rng + ?Sized>(action: &mut [f32], sigma: f64, rng: &mut R) {
    match Normal::new(0.0f64, sigma) {
        Ok(normal) if sigma > 0.0 => {
            for a in action.iter_mut() {
                *a = ((*a as f64) + normal.sample(rng)).clamp(-1.0, 1.0) as f32;
            }
        }
        _ => {
            for a in action.iter_mut() {
                *a = a.clamp(-1.0, 1.0);
            }
        }
    }
}

/// A uniform random action in [-1, 1]^dim (the warm-up policy).
pub fn uniform_action<R: Rng + ?Sized>(dim: usize, rng: &mut R) -> Vec<f32> {
    (0..dim).map(|_| rng.random_range(-1.0f32..=1.0)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn gaussian_noise_has_requested_spread_and_is_clipped() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let n = 20_000;
        let mut sum_sq = 0.0;
        for _ in 0..n {
            let mut a = [0.0f32];
            add_gaussian_noise(&mut a, 0.1, &mut rng);
            sum_sq += (a[0] as f64).powi(2);
        }
        let sigma = (sum_sq / n as f64).sqrt();
        assert!((sigma - 0.1).abs() < 0.005, "σ = {sigma}");
        for _ in 0..1000 {
            let mut a = [0.99f32, -0.99];
            add_gaussian_noise(&mut a, 0.1, &mut rng);
            assert!(a.iter().all(|v| (-1.0..=1.0).contains(v)));
        }
        let mut a = [2.0f32];
        add_gaussian_noise(&mut a, 0.0, &mut rng);
        assert_eq!(a, [1.0]);
    }

    #[test]
    fn uniform_actions_cover_the_box() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let draws: Vec<f32> = (0..2000).flat_map(|_| uniform_action(2, &mut rng)).collect();
        assert!(draws.iter().all(|v| (-1.0..=1.0).contains(v)));
        assert!(draws.iter().any(|v| *v > 0.95) && draws.iter().any(|v| *v < -0.95));
        let mean: f32 = draws.iter().sum::<f32>() / draws.len() as f32;
        assert!(mean.abs() < 0.05);
    }
}
