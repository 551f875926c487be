//! The guiding phase: a velocity obstacle steers the closed loop toward the safe area
//! (SPEC.md §9).
//!
//! The closed loop moves as a rigid disk of radius R_loop = ζ'/(2 sin(π/N)) + D_r + margin.
//! Its velocity comes from a velocity obstacle (SPEC.md §9, choices: 5 s look-ahead):
//! ```text
//! v_ref = v_g unit(p_s − c_att) min(1, |p_s − c_att|/ρ_s)
//! candidates: v_ref, and v_g s e(2π m/72) for m = 0..71, s ∈ {0.2, 0.4, 0.6, 0.8, 1.0}
//! hazards:    each obstacle inflated by R_loop, the protected area with radius ρ_p + R_loop
//! t_c(v):     first t ∈ [0, T] at which the loop centre moving at v is within a hazard's
//!             combined radius while approaching it (∞ if none)
//! choice:     the admissible (t_c = ∞) candidate nearest v_ref, else argmin 0.2/t_c + |v − v_ref|
//! ```
//! A loop that already overlaps a hazard may move away from it (or stay), never deeper.

use serde::{Deserialize, Serialize};

use crate::geometry::Disk;
use std::f64::consts::PI;
use std::sync::LazyLock;

use crate::math::{Real, Vec2, heading_vector, unit};

/// Number of candidate headings (every 5°).
const CANDIDATE_HEADINGS: usize = 72;

/// Candidate speeds as fractions of v_g.
const CANDIDATE_SPEED_FRACTIONS: [Real; 5] = [0.2, 0.4, 0.6, 0.8, 1.0];

/// Weight of the time-to-contact penalty 0.2/t_c when no candidate is admissible, m.
const CONTACT_PENALTY: Real = 0.2;

/// Floor of t_c in the penalty, s, so that contact now stays finite and comparable.
const MIN_CONTACT_TIME: Real = 1e-9;

/// Guiding settings (defaults from SPEC.md §9).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GuidingConfig {
    /// v_g = speed_factor · min(v_a, v_d) (0.75).
    pub speed_factor: Real,
    /// look-ahead of the truncated cones, s (5).
    pub lookahead: Real,
    /// added to the loop radius, m (0.5).
    pub loop_margin: Real,
    /// steps with the estimated loop open before the team returns to defending (5).
    pub reopen_after_steps: u32,
    /// While guiding, an attacker's estimate outside the loop opens the estimated loop only
    /// when it lies outside by more than this many standard deviations of that estimate
    /// (3; 0: any estimate outside, the "surrounded" flag itself). See
    /// [`crate::world::stages::loop_holds`].
    pub reopen_margin_sigmas: Real,
    /// The guiding loop's chord is at most λ_str r_str minus this, m (0: the transfer's
    /// chord as it is). Robots that track their slots less closely than a double integrator
    /// (the lab's unicycles) need this slack: at the transfer's cap the slots stand
    /// λ_str r_str apart and a string breaks 5 % further.
    pub chord_slack: Real,
}

impl Default for GuidingConfig {
    fn default() -> Self {
        Self {
            speed_factor: 0.75,
            lookahead: 5.0,
            loop_margin: 0.5,
            reopen_after_steps: 5,
            reopen_margin_sigmas: 3.0,
            chord_slack: 0.0,
        }
    }
}

/// R_loop = ζ'/(2 sin(π/N)) + D_r + margin, m: the circumradius of the closed N-gon of
/// chord ζ', plus the two-layer offset D_r and a margin. E.g. ζ' = 2, N = 6: 2 + D_r + margin.
pub fn loop_radius(chord: Real, layer_offset: Real, n: usize, margin: Real) -> Real {
    // N >= 3 in every scenario; N < 2 would divide by sin(π) = 0.
    let sides = n.max(2) as Real;
    chord / (2.0 * (PI / sides).sin()) + layer_offset + margin
}

/// The loop's velocity: v_ref = v_g unit(p_s − c_att) min(1, |p_s − c_att|/ρ_s), then the
/// velocity obstacle against `obstacles` and the protected area (radius ρ_p + R_loop).
/// `loop_centre` is the loop's current centre (the swarm estimate's centre is `swarm_centre`),
/// `guiding_speed` is v_g (the caller applies `speed_factor`: v_g = 0.75 min(v_a, v_d)).
#[allow(clippy::too_many_arguments)] // the signature shared with the world step
pub fn guiding_velocity(
    loop_centre: Vec2,
    loop_radius: Real,
    swarm_centre: Vec2,
    safe: &Disk,
    protected: &Disk,
    obstacles: &[Disk],
    guiding_speed: Real,
    cfg: &GuidingConfig,
) -> Vec2 {
    let reference = reference_velocity(swarm_centre, safe, guiding_speed);
    let hazards: Vec<Disk> = obstacles
        .iter()
        .chain(std::iter::once(protected))
        .map(|d| Disk { centre: d.centre, radius: d.radius + loop_radius })
        .collect();
    let contact = |v: Vec2| {
        hazards
            .iter()
            .map(|h| time_to_contact(loop_centre - h.centre, v, h.radius, cfg.lookahead))
            .fold(Real::INFINITY, Real::min)
    };
    if contact(reference).is_infinite() {
        return reference;
    }
    // The admissible candidate nearest v_ref, the first of equals: a candidate no nearer
    // than the best so far cannot replace it, so its contact time is not needed. One whose
    // squared distance is clearly larger is not even measured (the margin keeps the test
    // on the rounded distances exact).
    let mut nearest_admissible: Option<(Vec2, Real, Real)> = None;
    for v in candidate_velocities(guiding_speed) {
        let squared = (v - reference).norm_squared();
        if nearest_admissible.is_some_and(|(_, _, best_squared)| squared > best_squared * (1.0 + 1e-9)) {
            continue;
        }
        let distance = (v - reference).norm();
        if nearest_admissible.is_some_and(|(_, best, _)| distance.total_cmp(&best).is_ge()) {
            continue;
        }
        if contact(v).is_infinite() {
            nearest_admissible = Some((v, distance, squared));
        }
    }
    if let Some((v, _, _)) = nearest_admissible {
        return v;
    }
    std::iter::once(reference)
        .chain(candidate_velocities(guiding_speed))
        .map(|v| (v, CONTACT_PENALTY / contact(v).max(MIN_CONTACT_TIME) + (v - reference).norm()))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map_or(reference, |(v, _)| v)
}

/// v_ref = v_g unit(p_s − c_att) min(1, |p_s − c_att|/ρ_s): toward the safe area, slowing
/// inside a radius ρ_s of its centre.
pub fn reference_velocity(swarm_centre: Vec2, safe: &Disk, guiding_speed: Real) -> Vec2 {
    let to_safe = safe.centre - swarm_centre;
    let distance = to_safe.norm();
    let slowdown = if distance < safe.radius {
        distance / safe.radius
    } else if distance > 0.0 {
        1.0
    } else {
        0.0
    };
    guiding_speed * slowdown * unit(to_safe)
}

/// The candidate headings e(2π m/72), computed once (every defender asks for them every
/// guiding step).
static CANDIDATE_UNIT_HEADINGS: LazyLock<[Vec2; CANDIDATE_HEADINGS]> =
    LazyLock::new(|| std::array::from_fn(|m| heading_vector(2.0 * PI * m as Real / CANDIDATE_HEADINGS as Real)));

/// The 72 × 5 candidate velocities v_g s e(2π m/72).
fn candidate_velocities(guiding_speed: Real) -> impl Iterator<Item = Vec2> {
    CANDIDATE_UNIT_HEADINGS
        .iter()
        .flat_map(move |&heading| CANDIDATE_SPEED_FRACTIONS.into_iter().map(move |s| guiding_speed * s * heading))
}

/// The first time t ∈ [0, `lookahead`] at which a point at `offset` from a disk's centre,
/// moving at `velocity`, is within `radius` of it while approaching; ∞ if it never is
/// (the truncated cone of the velocity obstacle). Already inside and approaching: 0.
pub fn time_to_contact(offset: Vec2, velocity: Vec2, radius: Real, lookahead: Real) -> Real {
    let closing = offset.dot(&velocity);
    if closing >= 0.0 {
        return Real::INFINITY;
    }
    let gap = offset.norm_squared() - radius * radius;
    if gap <= 0.0 {
        return 0.0;
    }
    let speed_squared = velocity.norm_squared();
    let discriminant = closing * closing - speed_squared * gap;
    if discriminant < 0.0 {
        return Real::INFINITY;
    }
    // |offset + v t|² = R²: t = (−o·v − sqrt((o·v)² − |v|²(|o|² − R²)))/|v|².
    let t = (-closing - discriminant.sqrt()) / speed_squared;
    if t <= lookahead { t } else { Real::INFINITY }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::vec2;

    const LOOP_RADIUS: Real = 2.0;

    fn far_protected() -> Disk {
        Disk { centre: vec2(-100.0, -100.0), radius: 5.0 }
    }

    fn safe() -> Disk {
        Disk { centre: vec2(20.0, 0.0), radius: 2.0 }
    }

    fn steer(obstacles: &[Disk], protected: &Disk, loop_centre: Vec2, swarm_centre: Vec2) -> Vec2 {
        guiding_velocity(
            loop_centre,
            LOOP_RADIUS,
            swarm_centre,
            &safe(),
            protected,
            obstacles,
            1.0,
            &GuidingConfig::default(),
        )
    }

    #[test]
    fn loop_radius_is_the_polygon_circumradius_plus_offsets() {
        // ζ' = 2, N = 6: circumradius 2/(2 sin(π/6)) = 2.
        assert!((loop_radius(2.0, 0.3, 6, 0.5) - 2.8).abs() < 1e-12);
    }

    #[test]
    fn without_obstacles_the_reference_is_taken_exactly() {
        let v = steer(&[], &far_protected(), vec2(0.0, 0.0), vec2(0.0, 0.0));
        assert_eq!(v, vec2(1.0, 0.0));
    }

    #[test]
    fn slows_on_arrival_at_the_safe_area() {
        // Swarm centre 0.5 m from p_s with ρ_s = 2: a quarter of v_g.
        let v = steer(&[], &far_protected(), vec2(19.5, 0.0), vec2(19.5, 0.0));
        assert!((v - vec2(0.25, 0.0)).norm() < 1e-12);
        let v = steer(&[], &far_protected(), vec2(20.0, 0.0), vec2(20.0, 0.0));
        assert_eq!(v, Vec2::zeros());
    }

    #[test]
    fn obstacle_straight_ahead_is_avoided_close_to_the_reference() {
        // Combined radius 1 + 2 = 3 at ~4 m: the reference (1, 0) hits it after ~1 s.
        let obstacle = Disk { centre: vec2(4.0, -0.3), radius: 1.0 };
        let v = steer(&[obstacle], &far_protected(), vec2(0.0, 0.0), vec2(0.0, 0.0));
        let lookahead = GuidingConfig::default().lookahead;
        assert!(time_to_contact(-obstacle.centre, vec2(1.0, 0.0), 3.0, lookahead).is_finite());
        assert!(time_to_contact(-obstacle.centre, v, 3.0, lookahead).is_infinite());
        // The cone's upper edge is at asin(3/|c|) − atan(0.3/4) ≈ 44.1°: the nearest
        // admissible candidate is 0.8 v_g at 45° (|Δv| ≈ 0.713, vs 0.715 for 0.6 v_g at 45°
        // and 0.8 for 0.2 v_g straight on, which reaches the disk only after 5.07 s).
        assert!((v - 0.8 * heading_vector(PI / 4.0)).norm() < 1e-12, "{v}");
    }

    #[test]
    fn slowing_down_beats_swerving_when_contact_falls_beyond_the_look_ahead() {
        // At ~6 m, 0.6 v_g straight on reaches the inflated disk after 3.015/0.6 ≈ 5.03 s > 5 s:
        // admissible with |Δv| = 0.4, nearer than any swerve (0.8 v_g at 30°: 0.504).
        let obstacle = Disk { centre: vec2(6.0, -0.3), radius: 1.0 };
        let v = steer(&[obstacle], &far_protected(), vec2(0.0, 0.0), vec2(0.0, 0.0));
        assert!((v - vec2(0.6, 0.0)).norm() < 1e-12, "{v}");
    }

    #[test]
    fn protected_area_is_a_hazard_inflated_by_the_loop_radius() {
        // Protected disk of radius 3 at (8, 0): combined radius 5, reached after 3 s.
        let protected = Disk { centre: vec2(8.0, 0.0), radius: 3.0 };
        let v = steer(&[], &protected, vec2(0.0, 0.0), vec2(0.0, 0.0));
        assert!(time_to_contact(-protected.centre, v, 5.0, 5.0).is_infinite());
        assert!(v.x > 0.0, "still progresses toward the safe area: {v}");
    }

    #[test]
    fn overlapping_loop_may_leave_but_not_go_deeper() {
        // Loop centre 4 m from a protected area of combined radius 6, safe area beyond it.
        let protected = Disk { centre: vec2(4.0, 0.0), radius: 4.0 };
        let v = steer(&[], &protected, vec2(0.0, 0.0), vec2(0.0, 0.0));
        assert!(v.dot(&(vec2(0.0, 0.0) - protected.centre)) >= 0.0, "{v}");
        assert!(v.norm() > 0.0);
    }

    #[test]
    fn time_to_contact_of_a_head_on_approach() {
        assert!((time_to_contact(vec2(-10.0, 0.0), vec2(2.0, 0.0), 4.0, 5.0) - 3.0).abs() < 1e-12);
        assert!(time_to_contact(vec2(-10.0, 0.0), vec2(1.0, 0.0), 4.0, 5.0).is_infinite(), "beyond the look-ahead");
        assert!(time_to_contact(vec2(-10.0, 0.0), vec2(-1.0, 0.0), 4.0, 5.0).is_infinite(), "moving away");
        assert!(time_to_contact(vec2(-10.0, 5.0), vec2(2.0, 0.0), 4.0, 5.0).is_infinite(), "passes beside");
        assert_eq!(time_to_contact(vec2(-1.0, 0.0), vec2(1.0, 0.0), 4.0, 5.0), 0.0, "inside, approaching");
    }

    #[test]
    fn boxed_in_loop_trades_contact_time_against_the_reference() {
        // A ring of obstacles 0.9 m beyond the inflated radius (every candidate reaches one
        // within 5 s) and one 0.1 m straight ahead, on the reference's path.
        let mut obstacles: Vec<Disk> =
            (0..12).map(|m| Disk { centre: 4.9 * heading_vector(2.0 * PI * m as Real / 12.0), radius: 2.0 }).collect();
        obstacles.push(Disk { centre: vec2(4.1, 0.0), radius: 2.0 });
        let contact = |v: Vec2| {
            obstacles
                .iter()
                .map(|o| time_to_contact(-o.centre, v, o.radius + LOOP_RADIUS, 5.0))
                .fold(Real::INFINITY, Real::min)
        };
        let reference = vec2(1.0, 0.0);
        assert!(candidate_velocities(1.0).all(|v| contact(v).is_finite()), "no admissible candidate");
        let v = steer(&obstacles, &far_protected(), vec2(0.0, 0.0), vec2(0.0, 0.0));
        let cost = |v: Vec2| 0.2 / contact(v) + (v - reference).norm();
        // The reference costs 0.2/0.1 s = 2; going up at 0.2 v_g costs 0.2/4.5 + 1.02.
        assert!((contact(reference) - 0.1).abs() < 1e-9);
        assert!(cost(v) <= cost(0.2 * vec2(0.0, 1.0)) + 1e-12, "{v}");
        assert!(candidate_velocities(1.0).all(|c| cost(v) <= cost(c) + 1e-12));
        assert!(contact(v) > 1.0);
    }

    proptest::proptest! {
        #[test]
        fn the_pruned_search_picks_what_the_exhaustive_one_picks(
            centre in (-10.0f64..10.0, -10.0f64..10.0),
            swarm in (-10.0f64..10.0, -10.0f64..10.0),
            hazards in proptest::collection::vec((-12.0f64..12.0, -12.0f64..12.0, 0.5f64..4.0), 1..5),
        ) {
            // The search as it was: every candidate's contact time, then the nearest admissible.
            let (centre, swarm) = (vec2(centre.0, centre.1), vec2(swarm.0, swarm.1));
            let mut disks: Vec<Disk> = hazards.iter().map(|&(x, y, r)| Disk { centre: vec2(x, y), radius: r }).collect();
            let protected = disks.pop().expect("one hazard at least");
            let cfg = GuidingConfig::default();
            let v = guiding_velocity(centre, LOOP_RADIUS, swarm, &safe(), &protected, &disks, 1.0, &cfg);
            let inflated: Vec<Disk> = disks
                .iter()
                .chain(std::iter::once(&protected))
                .map(|d| Disk { centre: d.centre, radius: d.radius + LOOP_RADIUS })
                .collect();
            let contact = |v: Vec2| {
                inflated.iter().map(|h| time_to_contact(centre - h.centre, v, h.radius, cfg.lookahead)).fold(Real::INFINITY, Real::min)
            };
            let reference = reference_velocity(swarm, &safe(), 1.0);
            let exhaustive = if contact(reference).is_infinite() {
                Some(reference)
            } else {
                candidate_velocities(1.0)
                    .filter(|&c| contact(c).is_infinite())
                    .map(|c| (c, (c - reference).norm()))
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .map(|(c, _)| c)
            };
            if let Some(expected) = exhaustive {
                proptest::prop_assert_eq!(v, expected);
            }
        }
    }
}
