//! Between the actor's normalised action u in [-1, 1]^5 and the formation rate
//! a = dθ/dt = (vx, vy, φ̇, ζ̇, β̇) (SPEC.md §5): a = u ⊙ scale, then the action box
//! (|(vx, vy)| <= 1.5 as a norm, each rate clipped).
//!
//! Because vx and vy share one bound, the norm clip is the same in normalised units:
//! [`ActionMap::project`] gives the normalised action that actually runs, which is
//! what the replay buffer stores.

use herding::formation::{ActionBounds, FormationRate};
use herding::math::Real;

/// Number of action components.
pub const ACTION_COMPONENTS: usize = 5;

/// Scales and clips actions with the action bounds.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct ActionMap {
    /// The action box.
    pub bounds: ActionBounds,
}

impl ActionMap {
    /// The map for `bounds`.
    pub fn new(bounds: ActionBounds) -> Self {
        Self { bounds }
    }

    /// The map whose scale is `scale` = (vx, vy, φ̇, ζ̇, β̇) bounds, as stored in a
    /// checkpoint; `None` unless there are 5 finite positive values with vx = vy.
    pub fn from_scale(scale: &[f64]) -> Option<Self> {
        let valid = scale.len() == ACTION_COMPONENTS && scale.iter().all(|s| s.is_finite() && *s > 0.0);
        if !valid || scale[0] != scale[1] {
            return None;
        }
        Some(Self::new(ActionBounds {
            centroid_speed: scale[0],
            heading_rate: scale[2],
            chord_rate: scale[3],
            opening_rate: scale[4],
        }))
    }

    /// The formation rate of a normalised action (clipped to the action box).
    pub fn to_rate(&self, normalised: &[f32]) -> FormationRate {
        let scale = self.bounds.scale();
        let a: [Real; ACTION_COMPONENTS] =
            std::array::from_fn(|k| (normalised.get(k).copied().unwrap_or(0.0) as Real).clamp(-1.0, 1.0) * scale[k]);
        self.bounds.clip(FormationRate::from_array(a))
    }

    /// The normalised action of a formation rate (clipped to the box first), e.g. to
    /// label a demonstration from the scripted strategy.
    pub fn to_normalised(&self, rate: &FormationRate) -> [f32; ACTION_COMPONENTS] {
        let clipped = self.bounds.clip(*rate).to_array();
        let scale = self.bounds.scale();
        std::array::from_fn(|k| if scale[k] > 0.0 { (clipped[k] / scale[k]) as f32 } else { 0.0 })
    }

    /// In place: the normalised action that runs — each component clipped to [-1, 1],
    /// then (u_x, u_y) norm-clipped to 1.
    pub fn project(&self, normalised: &mut [f32]) {
        for u in normalised.iter_mut() {
            *u = u.clamp(-1.0, 1.0);
        }
        if normalised.len() >= 2 {
            let norm = normalised[0].hypot(normalised[1]);
            if norm > 1.0 {
                normalised[0] /= norm;
                normalised[1] /= norm;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use herding::math::vec2;

    #[test]
    fn scales_each_component_by_its_bound_and_norm_clips_velocity() {
        let map = ActionMap::default();
        let rate = map.to_rate(&[1.0, 1.0, -1.0, 0.5, 0.3]);
        assert!((rate.centroid_velocity.norm() - 1.5).abs() < 1e-12);
        assert!((rate.centroid_velocity.x - rate.centroid_velocity.y).abs() < 1e-12);
        assert_eq!(rate.heading_rate, -0.25);
        assert!((rate.chord_rate - 0.2).abs() < 1e-7);
        assert!((rate.opening_rate - 0.2).abs() < 1e-7);
    }

    #[test]
    fn projection_matches_the_executed_rate() {
        let map = ActionMap::default();
        let mut u = [0.9f32, -0.8, 1.7, -0.2, 0.0];
        map.project(&mut u);
        assert!((u[0].hypot(u[1]) - 1.0).abs() < 1e-6);
        assert_eq!(u[2], 1.0);
        let from_projected = map.to_rate(&u).to_array();
        let from_raw = map.to_rate(&[0.9, -0.8, 1.7, -0.2, 0.0]).to_array();
        for (a, b) in from_projected.iter().zip(&from_raw) {
            assert!((a - b).abs() < 1e-6);
        }
    }

    #[test]
    fn map_from_a_stored_scale() {
        let map = ActionMap::from_scale(&[1.5, 1.5, 0.25, 0.4, 2.0 / 3.0]).unwrap();
        assert_eq!(map, ActionMap::default());
        assert!(ActionMap::from_scale(&[1.5, 1.0, 0.25, 0.4, 0.5]).is_none());
        assert!(ActionMap::from_scale(&[1.5, 1.5, 0.25, 0.4]).is_none());
        assert!(ActionMap::from_scale(&[1.5, 1.5, 0.0, 0.4, 0.5]).is_none());
    }

    #[test]
    fn normalised_round_trip_inside_the_box() {
        let map = ActionMap::default();
        let rate = FormationRate {
            centroid_velocity: vec2(0.6, -0.9),
            heading_rate: 0.1,
            chord_rate: -0.4,
            opening_rate: 0.5,
        };
        let back = map.to_rate(&map.to_normalised(&rate)).to_array();
        for (a, b) in back.iter().zip(&rate.to_array()) {
            assert!((a - b).abs() < 1e-6);
        }
        let big = FormationRate { heading_rate: 3.0, ..rate };
        assert_eq!(map.to_normalised(&big)[2], 1.0);
    }
}
