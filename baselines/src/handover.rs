//! The guiding phase after a baseline's capture (notes/baselines.md §1, harness
//! recommendation): the defenders keep the configuration they captured in and translate
//! it rigidly toward the safe area, steered by the same velocity obstacle as the
//! formation's closed loop (`herding::guiding`, at v_g = 0.75 min(v_a, v_d)), tracked by
//! the same controller (`herding::world::stages::control_commands`).
//!
//! ```text
//! at the switch: c = true swarm centre,  o_i = p_i − c,  R = max_i |o_i| + margin
//! each step:     v = VO(c, R, swarm centre, p_s, hazards),  c += v dt
//!                p_i* = c + o_i,  v_i* = v
//! ```

use herding::connectivity::ProtectedGraph;
use herding::dynamics::Robot;
use herding::guiding::guiding_velocity;
use herding::math::{Real, Vec2};
use herding::world::MissionContext;
use herding::world::stages::{control_commands, swarm_centre};

/// The captured configuration being carried to the safe area.
#[derive(Clone, Debug, PartialEq)]
pub struct RigidGuiding {
    centre: Vec2,
    offsets: Vec<Vec2>,
    radius: Real,
    graph: ProtectedGraph,
}

/// This step's guiding targets and commands.
#[derive(Clone, Debug, PartialEq)]
pub struct GuidingStep {
    /// p_i* per defender.
    pub slots: Vec<Vec2>,
    /// u_i per defender (the controller's).
    pub commands: Vec<Vec2>,
}

impl RigidGuiding {
    /// Starts guiding from the configuration of `defenders` around `attackers`.
    pub fn start(defenders: &[Robot], attackers: &[Robot], ctx: &MissionContext) -> Self {
        let centre = swarm_centre(attackers);
        let offsets: Vec<Vec2> = defenders.iter().map(|d| d.position - centre).collect();
        let radius = offsets.iter().map(|o| o.norm()).fold(0.0, Real::max) + ctx.model.guiding.loop_margin;
        Self { centre, offsets, radius, graph: ProtectedGraph::default() }
    }

    /// Moves the configuration on by one step and returns the defenders' targets and
    /// commands.
    pub fn step(&mut self, defenders: &[Robot], attackers: &[Robot], ctx: &MissionContext) -> GuidingStep {
        let m = &ctx.model;
        let speed = m.guiding.speed_factor * ctx.attacker_limits.v_max.min(ctx.defender_limits.v_max);
        let velocity = guiding_velocity(
            self.centre,
            self.radius,
            swarm_centre(attackers),
            &ctx.safe,
            &ctx.protected,
            &ctx.obstacles,
            speed,
            &m.guiding,
        );
        self.centre += velocity * m.dt;
        let slots: Vec<Vec2> = self.offsets.iter().map(|o| self.centre + o).collect();
        let velocities = vec![velocity; slots.len()];
        let terms = control_commands(defenders, &slots, &velocities, &mut self.graph, ctx);
        GuidingStep { slots, commands: terms.iter().map(|t| t.total()).collect() }
    }

    /// The loop radius the velocity obstacle inflates its hazards by, m.
    pub fn radius(&self) -> Real {
        self.radius
    }
}

/// The guiding phase of the baselines that work in groups (one per attacker): each
/// group keeps around its attacker with its middle member on the far side from the safe
/// area, so the attacker, fleeing it, runs toward p_s; the group follows at its velocity.
///
/// ```text
/// member r of k:  p* = p_j + R_e e(θ_s + (r − (k − 1)/2) 2π/k),  θ_s the bearing of p_j − p_s
///                 v* = v_j          (tracked by the formation's controller)
/// ```
/// Why not [`RigidGuiding`]: the attackers of SPEC.md §3 are repelled by the nearest point
/// of the formation only, and strings join index-consecutive defenders only, so a group's
/// polygon has a side without a string, between two defenders, which repels an attacker
/// along it rather than across it: a rigidly translated group loses its attacker through
/// that side within a few seconds (measured with `herd sim --strategy mpc`: the team
/// re-opened after 5 to 20 guiding steps, again and again). Only the formation method's
/// one closed loop has a string on every side.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct EscortGuiding {
    graph: ProtectedGraph,
}

impl EscortGuiding {
    /// This step's targets and commands for the groups (`groups[j]`: the defenders of
    /// attacker j, in index order) at `radius` from their attackers.
    pub fn step(
        &mut self,
        defenders: &[Robot],
        attackers: &[Robot],
        groups: &crate::groups::Groups,
        radius: Real,
        ctx: &MissionContext,
    ) -> GuidingStep {
        let mut slots: Vec<Vec2> = defenders.iter().map(|d| d.position).collect();
        let mut velocities = vec![Vec2::zeros(); defenders.len()];
        for (j, attacker) in attackers.iter().enumerate() {
            let members = groups.members(j);
            let k = members.len();
            let behind = herding::math::bearing(attacker.position - ctx.safe.centre);
            for (rank, i) in members.enumerate() {
                slots[i] = attacker.position + crate::groups::place_on_ring(behind, rank, k) * radius;
                velocities[i] = attacker.velocity;
            }
        }
        let terms = control_commands(defenders, &slots, &velocities, &mut self.graph, ctx);
        GuidingStep { slots, commands: terms.iter().map(|t| t.total()).collect() }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use herding::scenario::Scenario;
    use herding::world::{START_STREAM, mission_rng};

    #[test]
    fn the_captured_configuration_moves_rigidly_toward_the_safe_area() {
        let scenario = Scenario::builtin("compare-c1").unwrap();
        let start = scenario.sample_start(&mut mission_rng(3, START_STREAM), None, None);
        let ctx = MissionContext::of(&scenario, &start);
        // Captured: the defenders in a ring of 2 m around the swarm.
        let centre = swarm_centre(&start.attackers);
        let defenders: Vec<Robot> =
            (0..9).map(|i| Robot::at_rest(centre + herding::math::heading_vector(i as Real * 0.7) * 2.0)).collect();
        let mut guiding = RigidGuiding::start(&defenders, &start.attackers, &ctx);
        let before = (ctx.safe.centre - guiding.centre).norm();
        let first = guiding.step(&defenders, &start.attackers, &ctx);
        let second = guiding.step(&defenders, &start.attackers, &ctx);
        let shift = second.slots[0] - first.slots[0];
        for i in 1..defenders.len() {
            assert!((second.slots[i] - first.slots[i] - shift).norm() < 1e-12, "rigid");
        }
        assert!((ctx.safe.centre - guiding.centre).norm() < before, "toward p_s");
        assert!(shift.norm() > 0.0 && shift.norm() <= 0.75 * 1.5 * ctx.model.dt + 1e-12, "at most v_g dt");
    }
}
