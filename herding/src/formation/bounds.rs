//! The policy box for θ and the action box for dθ/dt, clipping and explicit
//! Euler integration (SPEC.md §5).

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use super::{Formation, FormationRate};
use crate::math::{Real, clip_norm, rotate, wrap_angle};

/// Bounds of θ at policy scale (SPEC.md §5), for a policy trained on `N_π` defenders.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FormationBounds {
    /// ζ lower bound, m (default 0.8).
    pub chord_min: Real,
    /// ζ upper bound, m (default 3.0, the nominal barrier threshold).
    pub chord_max: Real,
    /// β lower bound, rad (default π/4).
    pub opening_min: Real,
    /// β upper bound, rad (default 2π(N_π − 0.5)/N_π = 2π·7.5/8).
    pub opening_max: Real,
    /// p_c is clipped to |p_c − p_p|_∞ <= this, m (default 80).
    pub centroid_box: Real,
}

impl FormationBounds {
    /// The SPEC defaults for a policy trained on `trained_team_size` defenders.
    pub fn for_team(trained_team_size: usize) -> Self {
        let n = trained_team_size as Real;
        Self {
            chord_min: 0.8,
            chord_max: 3.0,
            opening_min: PI / 4.0,
            opening_max: 2.0 * PI * (n - 0.5) / n,
            centroid_box: 80.0,
        }
    }

    /// θ clipped into the box and φ wrapped; `protected_centre` is p_p.
    pub fn clip(&self, theta: Formation, protected_centre: crate::math::Vec2) -> Formation {
        let rel = theta.centroid - protected_centre;
        let b = self.centroid_box;
        let rel = crate::math::vec2(rel.x.clamp(-b, b), rel.y.clamp(-b, b));
        Formation {
            centroid: protected_centre + rel,
            heading: wrap_angle(theta.heading),
            chord: theta.chord.clamp(self.chord_min, self.chord_max),
            opening: theta.opening.clamp(self.opening_min, self.opening_max),
        }
    }
}

impl Default for FormationBounds {
    fn default() -> Self {
        Self::for_team(8)
    }
}

/// Bounds of the action a = dθ/dt (SPEC.md §5).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ActionBounds {
    /// |(vx, vy)| bound, a norm, m/s (default 1.5).
    pub centroid_speed: Real,
    /// |φ̇| bound, rad/s (default 0.25).
    pub heading_rate: Real,
    /// |ζ̇| bound, m/s (default 0.4).
    pub chord_rate: Real,
    /// |β̇| bound, rad/s (default 2/3).
    pub opening_rate: Real,
}

impl Default for ActionBounds {
    fn default() -> Self {
        Self { centroid_speed: 1.5, heading_rate: 0.25, chord_rate: 0.4, opening_rate: 2.0 / 3.0 }
    }
}

impl ActionBounds {
    /// The per-component scale of the action (the actor's tanh outputs are multiplied by it).
    pub fn scale(&self) -> [Real; 5] {
        [self.centroid_speed, self.centroid_speed, self.heading_rate, self.chord_rate, self.opening_rate]
    }

    /// The action clipped into the box: (vx, vy) norm-clipped, each rate clipped.
    pub fn clip(&self, a: FormationRate) -> FormationRate {
        FormationRate {
            centroid_velocity: clip_norm(a.centroid_velocity, self.centroid_speed),
            heading_rate: a.heading_rate.clamp(-self.heading_rate, self.heading_rate),
            chord_rate: a.chord_rate.clamp(-self.chord_rate, self.chord_rate),
            opening_rate: a.opening_rate.clamp(-self.opening_rate, self.opening_rate),
        }
    }
}

/// dt·a as a change of θ, with the centroid velocity rotated from the frame of
/// `heading` to the world frame: `Δp_c = dt R(heading)(vx, vy)`.
pub fn rate_as_increment(rate: &FormationRate, heading: Real, dt: Real) -> [Real; 5] {
    let v = rotate(rate.centroid_velocity, heading);
    [v.x * dt, v.y * dt, rate.heading_rate * dt, rate.chord_rate * dt, rate.opening_rate * dt]
}

/// Explicit Euler step θ + dt·a, then clip and wrap (SPEC.md §5). The action is
/// assumed already clipped to its box.
pub fn integrate(
    theta: &Formation,
    rate: &FormationRate,
    dt: Real,
    bounds: &FormationBounds,
    protected_centre: crate::math::Vec2,
) -> Formation {
    let d = rate_as_increment(rate, theta.heading, dt);
    let t = theta.to_array();
    let next = Formation::from_array([t[0] + d[0], t[1] + d[1], t[2] + d[2], t[3] + d[3], t[4] + d[4]]);
    bounds.clip(next, protected_centre)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::vec2;

    #[test]
    fn default_opening_bound_is_seven_point_five_eighths() {
        let b = FormationBounds::default();
        assert!((b.opening_max - 2.0 * PI * 7.5 / 8.0).abs() < 1e-12);
    }

    #[test]
    fn centroid_velocity_is_norm_clipped_in_formation_frame() {
        let a = ActionBounds::default().clip(FormationRate {
            centroid_velocity: vec2(1.5, 1.5),
            heading_rate: 1.0,
            chord_rate: -1.0,
            opening_rate: 0.1,
        });
        assert!((a.centroid_velocity.norm() - 1.5).abs() < 1e-12);
        assert_eq!(a.heading_rate, 0.25);
        assert_eq!(a.chord_rate, -0.4);
        let theta = Formation { centroid: vec2(0.0, 0.0), heading: PI / 2.0, chord: 2.0, opening: PI };
        let next = integrate(&theta, &a, 0.1, &FormationBounds::default(), vec2(0.0, 0.0));
        // Formation x is world +y when φ = π/2.
        let expected = rotate(a.centroid_velocity, PI / 2.0) * 0.1;
        assert!((next.centroid - expected).norm() < 1e-12);
    }
}
