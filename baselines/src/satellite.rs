//! Baseline 2: satellite-style herding (Chen, Zhang, Wu, Wu, He, Zhang, Wang; T-ASE 21(4)
//! 2024), reconstructed from the paper's one-paragraph description in
//! notes/baselines.md §3.2; every choice is a parameter of [`SatelliteConfig`].
//!
//! ```text
//! groups:    a block of consecutive defenders per attacker ([`crate::groups`]), its
//!            slots on a ring of radius R_0 around it, the middle one on the ray from the
//!            attacker toward p_p (the blocking slot)
//! approach:  p* = slot, ṗ* = the attacker's velocity, until every member is within
//!            the arrival tolerance of its slot
//! orbit:     p* = c + ρ e(θ),  θ̇ = ω + k_gap (g_after − g_before)/2,  ρ̇ = −κ down to ρ_min,
//!            ω = min(ω_max, v_orbit/ρ),  ṗ* = ċ + ρ̇ e(θ) + ρ θ̇ e(θ + π/2),  c the attacker
//! track:     u = k_p (p* − p) + k_v (ṗ* − v)
//! encircled: every group orbiting with every ρ_i <= ρ_min + 0.2 m, every member within
//!            r_str of its attacker and every bearing gap (true positions) below the
//!            barrier angle 2 asin(min(1, r_str/2ρ)) of the group's widest orbit ρ
//! ```
//! Choice: a defender next to a wide gap closes it by the gap-equalising term instead of
//! switching its rotation centre to the neighbour across the gap (the paper's rule, which
//! the notes reconstruct only in outline); the effect, bearings evening out, is the same.

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use herding::math::{Real, Vec2, bearing, heading_vector};
use herding::world::MissionContext;

use crate::groups::{Groups, place_on_ring};
use crate::{Baseline, BaselineDecision, TrueState};

/// The satellite baseline's parameters (all \[R\], notes/baselines.md §3.2).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SatelliteConfig {
    /// R_0, the approach ring's radius, m (3.5).
    pub approach_radius: Real,
    /// A member counts as arrived this close to its slot, m (0.5).
    pub arrival_tolerance: Real,
    /// κ, the spiral's inward speed, m/s (0.3).
    pub spiral_rate: Real,
    /// ρ_min, the smallest orbit radius, m (1).
    pub min_radius: Real,
    /// ω_max, the largest angular speed, rad/s (1).
    pub max_angular_speed: Real,
    /// v_orbit, the tangential speed ρω aims at, m/s (1).
    pub orbit_speed: Real,
    /// k_gap, how fast the bearings even out, 1/s (1).
    pub gap_gain: Real,
    /// k_p of the tracking law, 1/s² (4: with 1 the members lag a fleeing attacker and
    /// never close their ring).
    pub position_gain: Real,
    /// k_v of the tracking law, 1/s (4).
    pub velocity_gain: Real,
    /// The groups change (while approaching) when a new assignment is this fraction cheaper (0.2).
    pub regroup_gain: Real,
}

impl Default for SatelliteConfig {
    fn default() -> Self {
        Self {
            approach_radius: 3.5,
            arrival_tolerance: 0.5,
            spiral_rate: 0.3,
            min_radius: 1.0,
            max_angular_speed: 1.0,
            orbit_speed: 1.0,
            gap_gain: 1.0,
            position_gain: 4.0,
            velocity_gain: 4.0,
            regroup_gain: 0.2,
        }
    }
}

/// One member's orbit (θ_i, ρ_i).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Orbit {
    angle: Real,
    radius: Real,
}

/// The satellite baseline's state: the groups, and each orbiting member's (θ, ρ).
#[derive(Clone, Debug, Default)]
pub struct SatelliteBaseline {
    config: SatelliteConfig,
    groups: Groups,
    /// Per defender, its orbit once its group orbits.
    orbits: Vec<Option<Orbit>>,
}

impl SatelliteBaseline {
    /// The baseline with `config`.
    pub fn new(config: SatelliteConfig) -> Self {
        Self { config, ..Self::default() }
    }

    /// Whether every group orbits (the approach is over).
    pub fn orbiting(&self) -> bool {
        !self.orbits.is_empty() && self.orbits.iter().all(Option::is_some)
    }
}

/// The angle from `a` forward to `b`, in [0, 2π).
fn gap(a: Real, b: Real) -> Real {
    (b - a).rem_euclid(2.0 * PI)
}

/// The angular gaps before and after each member of a ring (by bearing): for bearings in
/// any order, (gap to the previous, gap to the next) of each, in the input's order.
fn ring_gaps(bearings: &[Real]) -> Vec<(Real, Real)> {
    let k = bearings.len();
    if k < 2 {
        return vec![(2.0 * PI, 2.0 * PI); k];
    }
    let mut order: Vec<usize> = (0..k).collect();
    order.sort_by(|&a, &b| bearings[a].rem_euclid(2.0 * PI).total_cmp(&bearings[b].rem_euclid(2.0 * PI)));
    let mut gaps = vec![(0.0, 0.0); k];
    for (rank, &i) in order.iter().enumerate() {
        let previous = order[(rank + k - 1) % k];
        let next = order[(rank + 1) % k];
        gaps[i] = (gap(bearings[previous], bearings[i]), gap(bearings[i], bearings[next]));
    }
    gaps
}

/// The barrier angle 2 asin(min(1, r_str / 2ρ)): the widest bearing gap a string closes at
/// radius ρ.
pub fn barrier_angle(barrier: Real, radius: Real) -> Real {
    2.0 * (barrier / (2.0 * radius.max(1e-9))).min(1.0).asin()
}

impl Baseline for SatelliteBaseline {
    fn reset(&mut self, _context: &MissionContext) {
        self.groups.reset();
        self.orbits.clear();
    }

    fn defend(&mut self, state: &TrueState<'_>, ctx: &MissionContext) -> BaselineDecision {
        let cfg = self.config;
        let n = state.defenders.len();
        let dt = ctx.model.dt;
        let p_p = ctx.protected.centre;
        let positions: Vec<Vec2> = state.defenders.iter().map(|d| d.position).collect();
        let attackers: Vec<Vec2> = state.attackers.iter().map(|a| a.position).collect();
        self.orbits.resize(n, None);
        if !self.orbits.iter().any(Option::is_some) {
            self.groups.update(&positions, &attackers, cfg.regroup_gain);
        }
        let mut targets = positions.clone();
        let mut target_velocities = vec![Vec2::zeros(); n];
        for (j, attacker) in state.attackers.iter().enumerate() {
            let group: Vec<usize> = self.groups.members(j).collect();
            let k = group.len();
            let blocking = bearing(p_p - attacker.position);
            let slot = |rank: usize| attacker.position + place_on_ring(blocking, rank, k) * cfg.approach_radius;
            let orbiting = group.iter().all(|&i| self.orbits[i].is_some());
            let arrived =
                group.iter().enumerate().all(|(rank, &i)| (positions[i] - slot(rank)).norm() <= cfg.arrival_tolerance);
            if !orbiting && arrived {
                for &i in &group {
                    let offset = positions[i] - attacker.position;
                    self.orbits[i] = Some(Orbit { angle: bearing(offset), radius: offset.norm() });
                }
            }
            if !group.iter().all(|&i| self.orbits[i].is_some()) {
                for (rank, &i) in group.iter().enumerate() {
                    targets[i] = slot(rank);
                    target_velocities[i] = attacker.velocity;
                }
                continue;
            }
            let angles: Vec<Real> = group.iter().map(|&i| self.orbits[i].expect("orbiting").angle).collect();
            let gaps = ring_gaps(&angles);
            for (&i, (before, after)) in group.iter().zip(gaps) {
                let orbit = self.orbits[i].as_mut().expect("orbiting");
                let radial_rate = if orbit.radius > cfg.min_radius { -cfg.spiral_rate } else { 0.0 };
                let spin = cfg.max_angular_speed.min(cfg.orbit_speed / orbit.radius.max(1e-9));
                let angular_rate = spin + cfg.gap_gain * (after - before) / 2.0;
                orbit.angle += angular_rate * dt;
                orbit.radius = (orbit.radius + radial_rate * dt).max(cfg.min_radius);
                let radial = heading_vector(orbit.angle);
                let tangential = heading_vector(orbit.angle + PI / 2.0);
                targets[i] = attacker.position + radial * orbit.radius;
                target_velocities[i] =
                    attacker.velocity + radial * radial_rate + tangential * (orbit.radius * angular_rate);
            }
        }
        let commands = state
            .defenders
            .iter()
            .enumerate()
            .map(|(i, d)| {
                (targets[i] - d.position) * cfg.position_gain + (target_velocities[i] - d.velocity) * cfg.velocity_gain
            })
            .collect();
        BaselineDecision { commands, targets }
    }

    fn groups(&self) -> Option<&Groups> {
        self.groups.is_set().then_some(&self.groups)
    }

    fn captured(&self, state: &TrueState<'_>, ctx: &MissionContext) -> bool {
        if !self.orbiting() {
            return false;
        }
        let barrier = ctx.model.barrier_threshold;
        (0..state.attackers.len()).all(|j| {
            let centre = state.attackers[j].position;
            let group: Vec<usize> = self.groups.members(j).collect();
            let offsets: Vec<Vec2> = group.iter().map(|&i| state.defenders[i].position - centre).collect();
            let spiralled = group.iter().all(|&i| {
                self.orbits.get(i).copied().flatten().is_some_and(|o| o.radius <= self.config.min_radius + 0.2)
            });
            let close = spiralled && offsets.iter().all(|o| o.norm() <= barrier);
            let widest_orbit = group
                .iter()
                .filter_map(|&i| self.orbits.get(i).copied().flatten())
                .map(|o| o.radius)
                .fold(0.0, Real::max);
            let bearings: Vec<Real> = offsets.iter().map(|&o| bearing(o)).collect();
            let limit = barrier_angle(barrier, widest_orbit);
            offsets.len() >= 2 && close && ring_gaps(&bearings).iter().all(|&(_, after)| after < limit)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use herding::dynamics::Robot;
    use herding::math::vec2;

    fn context() -> MissionContext {
        crate::test_context()
    }

    #[test]
    fn gaps_are_measured_around_the_ring_in_bearing_order() {
        let gaps = ring_gaps(&[0.0, PI, PI / 2.0]);
        assert!((gaps[0].0 - PI).abs() < 1e-12 && (gaps[0].1 - PI / 2.0).abs() < 1e-12);
        assert!((gaps[2].0 - PI / 2.0).abs() < 1e-12 && (gaps[2].1 - PI / 2.0).abs() < 1e-12);
        assert!((barrier_angle(3.0, 1.0) - PI).abs() < 1e-12, "a 3 m string closes any gap at 1 m");
        assert!(barrier_angle(3.0, 3.0) < PI / 2.0);
    }

    #[test]
    fn a_group_approaches_its_ring_then_orbits_inward_until_encircled() {
        let ctx = context();
        let attackers = [Robot::at_rest(vec2(10.0, 0.0))];
        // Three defenders already on the ring, the first on the blocking side.
        let ring = |a: Real| Robot::at_rest(vec2(10.0, 0.0) + heading_vector(PI + a) * 3.5);
        let mut defenders = vec![ring(0.0), ring(2.0 * PI / 3.0), ring(4.0 * PI / 3.0)];
        let mut baseline = SatelliteBaseline::new(SatelliteConfig::default());
        baseline.reset(&ctx);
        let mut encircled_at = None;
        for step in 0..200 {
            let state = TrueState { step, defenders: &defenders, attackers: &attackers };
            if baseline.captured(&state, &ctx) {
                encircled_at = Some(step);
                break;
            }
            let decision = baseline.defend(&state, &ctx);
            herding::dynamics::integrate_all(&ctx.defender_limits, ctx.model.dt, &mut defenders, &decision.commands);
        }
        assert!(baseline.orbiting());
        let step = encircled_at.expect("the spiral closes in");
        // From 3.5 m to 1.2 m at 0.3 m/s takes about 7.7 s.
        assert!((60..120).contains(&step), "encircled at step {step}");
    }
}
