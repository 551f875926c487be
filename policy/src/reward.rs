//! The herding reward (SPEC.md §7, paper Eq. 3), a pure function of the true
//! post-step geometry and the non-escape angle φ_nea (computed by the caller with
//! `herding::non_escape::non_escape_angle`).
//!
//! ```text
//! p_att = c − p_p,  r_ap = |p_att| − ρ_p,  p_nea = p_p + ρ_p unit(p_att)
//! h1 = dist(p_c, [c, p_nea]),  h2 = |wrap(φ − bearing(c − p_c))|
//! f_sur = φ_nea/(2π) − 1 (− 1 more when φ_nea < π/20)
//! f_dis = min(r_ap − r_env/2, 0),  f_pos = min(ρ_p − h1, 0),  f_ali = min(π/60 − h2, 0)
//! f = 2 f_sur + f_dis + f_pos + f_ali   if φ_nea <= π  (always, in the static-weight variant)
//!   = 2 f_sur (+ f_dis in the distance-kept variant)   otherwise
//! r = r_ter + f,  r_ter = +2000 surrounded, −2000 breach, 0 otherwise
//! ```

use std::f64::consts::PI;

use herding::geometry::distance_point_segment;
use herding::math::{Real, Vec2, bearing, unit, wrap_angle};
use serde::{Deserialize, Serialize};

/// Terminal reward magnitude r_ter (SPEC.md §7).
pub const TERMINAL_REWARD: Real = 2000.0;

/// Which form of f is used.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum RewardVariant {
    /// The paper's state-dependent reward: only 2 f_sur once φ_nea > π.
    #[default]
    StateDependent,
    /// The static-weight variant (paper Fig. 6): always the first branch.
    #[cfg_attr(feature = "clap", value(name = "static"))]
    StaticWeight,
    /// The state-dependent reward keeping f_dis in the second branch (SPEC.md §7, a choice).
    DistanceKept,
}

impl RewardVariant {
    /// The command-line name: "state-dependent", "static" or "distance-kept".
    pub fn name(self) -> &'static str {
        match self {
            RewardVariant::StateDependent => "state-dependent",
            RewardVariant::StaticWeight => "static",
            RewardVariant::DistanceKept => "distance-kept",
        }
    }
}

/// How the step ended, for r_ter (breach wins over surrounded; the caller decides).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StepEvent {
    /// Neither breach nor surround.
    #[default]
    Ongoing,
    /// Every attacker surrounded (true state): +2000.
    Surrounded,
    /// An attacker reached the protected area: −2000.
    Breach,
}

/// The true post-step facts the reward reads.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RewardInputs {
    /// c: true swarm centre, m.
    pub swarm_centre: Vec2,
    /// p_p: protected centre, m.
    pub protected_centre: Vec2,
    /// ρ_p: protected radius, m.
    pub protected_radius: Real,
    /// p_c: the formation centroid, m.
    pub formation_centroid: Vec2,
    /// φ: the formation heading, rad.
    pub formation_heading: Real,
    /// φ_nea in [0, 2π], rad.
    pub non_escape_angle: Real,
    /// r_env: the environment scale, m (15).
    pub env_scale: Real,
    /// How the step ended.
    pub event: StepEvent,
}

/// Every term of the reward, logged separately (SPEC.md §7).
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct RewardTerms {
    /// f_sur
    pub surround: Real,
    /// f_dis
    pub distance: Real,
    /// f_pos
    pub position: Real,
    /// f_ali
    pub alignment: Real,
    /// f, the weighted shaping actually used by the branch.
    pub shaping: Real,
    /// r_ter
    pub terminal: Real,
    /// r = r_ter + f
    pub total: Real,
}

/// The reward terms of one step.
pub fn reward_terms(inputs: &RewardInputs, variant: RewardVariant) -> RewardTerms {
    let phi_nea = inputs.non_escape_angle;
    let (c, p_p, rho_p) = (inputs.swarm_centre, inputs.protected_centre, inputs.protected_radius);
    let p_att = c - p_p;
    let r_ap = p_att.norm() - rho_p;
    let p_nea = p_p + unit(p_att) * rho_p;
    let (h1, _) = distance_point_segment(inputs.formation_centroid, c, p_nea);
    let h2 = wrap_angle(inputs.formation_heading - bearing(c - inputs.formation_centroid)).abs();

    let mut surround = phi_nea / (2.0 * PI) - 1.0;
    if phi_nea < PI / 20.0 {
        surround -= 1.0;
    }
    let distance = (r_ap - inputs.env_scale / 2.0).min(0.0);
    let position = (rho_p - h1).min(0.0);
    let alignment = (PI / 60.0 - h2).min(0.0);

    let first_branch = 2.0 * surround + distance + position + alignment;
    let shaping = match variant {
        RewardVariant::StaticWeight => first_branch,
        _ if phi_nea <= PI => first_branch,
        RewardVariant::StateDependent => 2.0 * surround,
        RewardVariant::DistanceKept => 2.0 * surround + distance,
    };
    let terminal = match inputs.event {
        StepEvent::Ongoing => 0.0,
        StepEvent::Surrounded => TERMINAL_REWARD,
        StepEvent::Breach => -TERMINAL_REWARD,
    };
    RewardTerms { surround, distance, position, alignment, shaping, terminal, total: terminal + shaping }
}

#[cfg(test)]
mod tests {
    use super::*;
    use herding::math::vec2;

    /// p_p at the origin with ρ_p = 5, swarm 20 m out on +x, formation on the line
    /// between them facing the swarm, r_env = 15.
    fn aligned(phi_nea: Real) -> RewardInputs {
        RewardInputs {
            swarm_centre: vec2(20.0, 0.0),
            protected_centre: vec2(0.0, 0.0),
            protected_radius: 5.0,
            formation_centroid: vec2(10.0, 0.0),
            formation_heading: 0.0,
            non_escape_angle: phi_nea,
            env_scale: 15.0,
            event: StepEvent::Ongoing,
        }
    }

    fn close(a: Real, b: Real) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn aligned_formation_far_out_only_pays_the_surround_term() {
        let t = reward_terms(&aligned(PI / 2.0), RewardVariant::StateDependent);
        assert!(close(t.surround, -0.75));
        assert_eq!((t.distance, t.position, t.alignment), (0.0, 0.0, 0.0));
        assert!(close(t.shaping, -1.5));
        assert!(close(t.total, -1.5));
    }

    #[test]
    fn small_non_escape_angle_costs_one_more() {
        let t = reward_terms(&aligned(0.1), RewardVariant::StateDependent);
        assert!(close(t.surround, 0.1 / (2.0 * PI) - 2.0));
        let t = reward_terms(&aligned(PI / 20.0), RewardVariant::StateDependent);
        assert!(close(t.surround, 1.0 / 40.0 - 1.0));
    }

    #[test]
    fn distance_term_when_swarm_is_closer_than_half_the_scale() {
        // |c − p_p| = 9: r_ap = 4, f_dis = 4 − 7.5 = −3.5.
        let mut inputs = aligned(PI / 2.0);
        inputs.swarm_centre = vec2(9.0, 0.0);
        inputs.formation_centroid = vec2(7.0, 0.0);
        let t = reward_terms(&inputs, RewardVariant::StateDependent);
        assert!(close(t.distance, -3.5));
        assert!(close(t.shaping, 2.0 * -0.75 - 3.5));
    }

    #[test]
    fn position_term_is_distance_to_the_corridor_beyond_rho_p() {
        // Corridor is [p_nea, c] = [(5,0), (20,0)]; p_c at (12, 8): h1 = 8, f_pos = 5 − 8 = −3.
        let mut inputs = aligned(PI / 2.0);
        inputs.formation_centroid = vec2(12.0, 8.0);
        // Face the swarm so only f_pos is active: bearing from p_c to c.
        inputs.formation_heading = (-8.0f64).atan2(8.0);
        let t = reward_terms(&inputs, RewardVariant::StateDependent);
        assert!(close(t.position, -3.0));
        assert_eq!(t.alignment, 0.0);
        // Beyond the far end: distance to c itself. p_c = (30, 0): h1 = 10.
        inputs.formation_centroid = vec2(30.0, 0.0);
        inputs.formation_heading = PI;
        assert!(close(reward_terms(&inputs, RewardVariant::StateDependent).position, -5.0));
    }

    #[test]
    fn alignment_term_uses_wrapped_bearing_error() {
        let mut inputs = aligned(PI / 2.0);
        inputs.formation_heading = 0.5;
        assert!(close(reward_terms(&inputs, RewardVariant::StateDependent).alignment, PI / 60.0 - 0.5));
        // φ = 2π − 0.5 is 0.5 off after wrapping, not 2π − 0.5.
        inputs.formation_heading = 2.0 * PI - 0.5;
        assert!((reward_terms(&inputs, RewardVariant::StateDependent).alignment - (PI / 60.0 - 0.5)).abs() < 1e-9);
        inputs.formation_heading = 0.01;
        assert_eq!(reward_terms(&inputs, RewardVariant::StateDependent).alignment, 0.0);
    }

    fn misplaced(phi_nea: Real) -> RewardInputs {
        let mut inputs = aligned(phi_nea);
        inputs.swarm_centre = vec2(9.0, 0.0);
        inputs.formation_centroid = vec2(12.0, 8.0);
        inputs.formation_heading = 1.0;
        inputs
    }

    #[test]
    fn branch_switches_above_pi() {
        let at_pi = reward_terms(&misplaced(PI), RewardVariant::StateDependent);
        assert!(close(at_pi.shaping, 2.0 * at_pi.surround + at_pi.distance + at_pi.position + at_pi.alignment));
        assert!(at_pi.distance < 0.0 && at_pi.position < 0.0 && at_pi.alignment < 0.0);
        let above = reward_terms(&misplaced(PI + 0.01), RewardVariant::StateDependent);
        assert!(close(above.shaping, 2.0 * above.surround));
        assert!(above.position < 0.0, "terms are still reported");
    }

    #[test]
    fn static_weight_variant_always_uses_first_branch() {
        let t = reward_terms(&misplaced(1.5 * PI), RewardVariant::StaticWeight);
        assert!(close(t.shaping, 2.0 * t.surround + t.distance + t.position + t.alignment));
        assert!(close(t.surround, -0.25));
    }

    #[test]
    fn distance_kept_variant_adds_f_dis_above_pi() {
        let t = reward_terms(&misplaced(1.5 * PI), RewardVariant::DistanceKept);
        assert!(close(t.shaping, 2.0 * t.surround + t.distance));
        let below = reward_terms(&misplaced(0.5 * PI), RewardVariant::DistanceKept);
        let paper = reward_terms(&misplaced(0.5 * PI), RewardVariant::StateDependent);
        assert_eq!(below, paper);
    }

    #[test]
    fn terminal_rewards_add_to_shaping() {
        let mut inputs = aligned(2.0 * PI);
        inputs.event = StepEvent::Surrounded;
        let t = reward_terms(&inputs, RewardVariant::StateDependent);
        assert!(close(t.surround, 0.0));
        assert_eq!(t.total, 2000.0);
        inputs.event = StepEvent::Breach;
        inputs.non_escape_angle = PI / 2.0;
        assert!(close(reward_terms(&inputs, RewardVariant::StateDependent).total, -2001.5));
    }
}
