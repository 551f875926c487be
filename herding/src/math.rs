//! Scalar and vector aliases, and the few angle helpers SPEC.md uses everywhere.
//!
//! `wrap(x)` maps an angle to [-π, π); `e(a)` is the unit vector (cos a, sin a);
//! `unit(v)` of a vector shorter than 1e-9 is (1, 0) (SPEC.md, preamble).

use std::f64::consts::PI;

/// Every quantity of the model is `f64` (SPEC.md, preamble).
pub type Real = f64;
/// A 2-D vector in metres (positions), m/s (velocities) or m/s² (commands).
pub type Vec2 = nalgebra::Vector2<Real>;

/// Shorthand constructor for a [`Vec2`].
#[inline]
pub fn vec2(x: Real, y: Real) -> Vec2 {
    Vec2::new(x, y)
}

/// SPEC `wrap`: the angle mapped to [-π, π).
#[inline]
pub fn wrap_angle(angle: Real) -> Real {
    let wrapped = (angle + PI).rem_euclid(2.0 * PI) - PI;
    // rem_euclid can return exactly 2π for tiny negative inputs after rounding.
    if wrapped >= PI { wrapped - 2.0 * PI } else { wrapped }
}

/// SPEC `e(a)`: the unit vector at angle `angle`.
#[inline]
pub fn heading_vector(angle: Real) -> Vec2 {
    vec2(angle.cos(), angle.sin())
}

/// SPEC `unit(v)`: `v / |v|`, or (1, 0) when `|v| < 1e-9`.
#[inline]
pub fn unit(v: Vec2) -> Vec2 {
    let n = v.norm();
    if n < 1e-9 { vec2(1.0, 0.0) } else { v / n }
}

/// The angle of a vector, `atan2(y, x)`, in (-π, π].
#[inline]
pub fn bearing(v: Vec2) -> Real {
    v.y.atan2(v.x)
}

/// Rotates `v` counter-clockwise by `angle` (the matrix R(angle) of SPEC.md §5).
#[inline]
pub fn rotate(v: Vec2, angle: Real) -> Vec2 {
    let (s, c) = angle.sin_cos();
    vec2(c * v.x - s * v.y, s * v.x + c * v.y)
}

/// `v` scaled down, if needed, so that `|v| <= max_norm`.
#[inline]
pub fn clip_norm(v: Vec2, max_norm: Real) -> Vec2 {
    let n = v.norm();
    if n > max_norm && n > 0.0 { v * (max_norm / n) } else { v }
}

/// The relative band around r² within which a squared distance does not decide on its own
/// which side of r a distance lies: outside it, the comparison of the squared distance with
/// r² gives the answer of the rounded distance (its square root), so hot loops can skip the
/// root (the neighbour tests of a 50-defender step ask some 5,000 times).
const SQUARED_DISTANCE_BAND: Real = 1e-9;

/// Whether a distance whose square is `squared` is clearly beyond `radius` (≥ 0): the
/// rounded distance is then beyond it too. False does not mean within: test the distance.
#[inline]
pub fn clearly_beyond(squared: Real, radius: Real) -> bool {
    squared > radius * radius * (1.0 + SQUARED_DISTANCE_BAND)
}

/// Whether a distance whose square is `squared` is clearly within `radius` (≥ 0): the
/// rounded distance is then within it too. False does not mean beyond: test the distance.
#[inline]
pub fn clearly_within(squared: Real, radius: Real) -> bool {
    squared < radius * radius * (1.0 - SQUARED_DISTANCE_BAND)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_squared_distance_screens_agree_with_the_rounded_distance() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let (mut beyond, mut within) = (0, 0);
        for _ in 0..100_000 {
            let radius: Real = rng.random_range(0.1..10.0);
            // Distances next to the radius (a few ulps to 1e-8 off), where rounding decides.
            let d = radius * (1.0 + rng.random_range(-1e-8..1e-8));
            let squared = (heading_vector(rng.random_range(0.0..6.3)) * d).norm_squared();
            let distance = squared.sqrt();
            if clearly_beyond(squared, radius) {
                assert!(distance > radius, "{distance} called beyond {radius}");
                beyond += 1;
            }
            if clearly_within(squared, radius) {
                assert!(distance <= radius, "{distance} called within {radius}");
                within += 1;
            }
        }
        assert!(beyond > 10_000 && within > 10_000, "both screens decide most cases: {beyond}, {within}");
        // Squared distances a few ulps from r², where a comparison without the band fails.
        for _ in 0..10_000 {
            let radius: Real = rng.random_range(0.1..10.0);
            let r_squared = radius * radius;
            for ulps in -8i64..=8 {
                let squared = Real::from_bits((r_squared.to_bits() as i64 + ulps) as u64);
                assert!(!clearly_beyond(squared, radius) || squared.sqrt() > radius);
                assert!(!clearly_within(squared, radius) || squared.sqrt() <= radius);
            }
        }
        assert!(!clearly_beyond(25.0, 5.0) && !clearly_within(25.0, 5.0), "on the radius: test the distance");
    }

    #[test]
    fn wrap_maps_into_half_open_interval() {
        assert_eq!(wrap_angle(PI), -PI);
        assert!((wrap_angle(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-12);
        assert!((wrap_angle(-3.0 * PI / 2.0) - PI / 2.0).abs() < 1e-12);
        for k in -20..20 {
            let w = wrap_angle(0.3 + k as f64 * 2.0 * PI);
            assert!((w - 0.3).abs() < 1e-9);
            assert!((-PI..PI).contains(&w));
        }
    }

    #[test]
    fn unit_of_tiny_vector_is_x_axis() {
        assert_eq!(unit(vec2(1e-12, 0.0)), vec2(1.0, 0.0));
        assert!((unit(vec2(3.0, 4.0)) - vec2(0.6, 0.8)).norm() < 1e-15);
    }

    #[test]
    fn rotate_quarter_turn() {
        assert!((rotate(vec2(1.0, 0.0), PI / 2.0) - vec2(0.0, 1.0)).norm() < 1e-15);
    }

    #[test]
    fn clip_norm_keeps_direction() {
        let v = clip_norm(vec2(3.0, 4.0), 1.0);
        assert!((v - vec2(0.6, 0.8)).norm() < 1e-15);
        assert_eq!(clip_norm(vec2(0.1, 0.0), 1.0), vec2(0.1, 0.0));
    }
}
