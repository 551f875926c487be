//! Baseline 3: MPC-based multiple herding (Chen, Wu, Yang, Cao, Wang, Liu; RA-L 9(3)
//! 2024), reconstructed in notes/baselines.md §4.2: a regular polygon of defenders around
//! each attacker's predicted position, each defender tracking its vertex with its own
//! model-predictive controller ([`qp`], solved by `clarabel`).
//!
//! ```text
//! prediction:  p̂_{j,t} = p_j + t dt v_j   (constant velocity, t = 1..H; the "weak" variant)
//! groups:      a block of consecutive defenders per attacker ([`crate::groups`]; the
//!              Hungarian method on the distance, kept unless 15 % cheaper)
//! vertices:    member r of k at the direction e(θ_{0,j} + (r − (k−1)/2) 2π/k), the middle
//!              vertex toward p_p (θ_{0,j} = bearing of p_p − p_j)
//! radius:      R(τ) = max(R_min, R_0 − κ τ), τ the time since the group assembled
//!              (every member within R_0 + 1 m of its attacker); R_0 before that
//! references:  p*_t = p̂_{j,t} + R(τ + t dt) e(θ_{0,j} + 2πs/k),   v*_t = v_j
//! constraints: |u| <= u_d, |v| <= v_d (discs, second-order cones); per neighbour within range and step,
//!              n·(p_t − p̂_{k,t}) >= d_safe with n from its previous plan to ours;
//!              per obstacle, n·(p_t − o) >= ρ_o + margin (soft)
//! apply u_0; keep the plan, shifted, as the neighbours' prediction of the next step
//! encircled:   every attacker inside its group's polygon, every side <= r_str
//! ```

pub mod qp;

use serde::{Deserialize, Serialize};

use herding::math::{Real, Vec2, bearing, unit};
use herding::world::MissionContext;

use crate::groups::{Groups, encloses, place_on_ring};
use crate::{Baseline, BaselineDecision, TrueState};

use self::qp::{HalfPlane, MpcProblem, QpWeights};

/// The MPC baseline's parameters (notes/baselines.md §4.2; \[R\] choices).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MpcConfig {
    /// The horizon and the cost's weights (H = 15, Q = 10, Q_v = 1, R = 0.1, Q_f = 50).
    pub weights: QpWeights,
    /// R_0, the polygon's radius until its group has assembled, m (3).
    pub start_radius: Real,
    /// R_min, its smallest radius, m (1).
    pub min_radius: Real,
    /// κ, how fast it shrinks once assembled, m/s (0.3).
    pub shrink_rate: Real,
    /// A group has assembled when every member is within R_0 + this of its attacker, m (1).
    pub assembly_margin: Real,
    /// The assignment changes when a new one is this fraction cheaper (0.15).
    pub switch_gain: Real,
    /// d_safe between defenders' planned positions, m (0.6).
    pub safe_distance: Real,
    /// A collision constraint is added at a step only where the previous plans come this
    /// close beyond d_safe (or beyond an obstacle's clearance), m (1.5): the others cannot
    /// bind within a step's motion, and leaving them out keeps the programme small.
    pub constraint_range: Real,
    /// Clearance from an obstacle's edge, m (0.3).
    pub obstacle_margin: Real,
    /// k_p, k_v of the fallback law u = k_p (p*_1 − p) + k_v (v*_1 − v) if a solve fails.
    pub fallback_gains: [Real; 2],
}

impl Default for MpcConfig {
    fn default() -> Self {
        Self {
            weights: QpWeights::default(),
            start_radius: 3.0,
            min_radius: 1.0,
            shrink_rate: 0.3,
            assembly_margin: 1.0,
            switch_gain: 0.15,
            safe_distance: 0.6,
            constraint_range: 1.5,
            obstacle_margin: 0.3,
            fallback_gains: [1.0, 2.0],
        }
    }
}

/// The MPC baseline's state: the assignment, each group's assembly time and each
/// defender's last plan.
#[derive(Clone, Debug, Default)]
pub struct MpcBaseline {
    config: MpcConfig,
    groups: Groups,
    /// Per attacker, the step its group assembled.
    assembled_at: Vec<Option<u32>>,
    /// Per defender, its predicted positions p_1..p_H of the last step.
    plans: Vec<Vec<Vec2>>,
    /// Solves that failed (the fallback law was used), over the mission.
    failed_solves: u32,
}

impl MpcBaseline {
    /// The baseline with `config`.
    pub fn new(config: MpcConfig) -> Self {
        Self { config, ..Self::default() }
    }

    /// How many solves failed so far (the fallback law ran instead).
    pub fn failed_solves(&self) -> u32 {
        self.failed_solves
    }

    /// R at `seconds` after assembly (None: not assembled).
    fn radius(&self, since_assembly: Option<Real>) -> Real {
        let c = &self.config;
        match since_assembly {
            Some(t) => (c.start_radius - c.shrink_rate * t.max(0.0)).max(c.min_radius),
            None => c.start_radius,
        }
    }
}

impl Baseline for MpcBaseline {
    fn reset(&mut self, _context: &MissionContext) {
        self.groups.reset();
        self.assembled_at.clear();
        self.plans.clear();
        self.failed_solves = 0;
    }

    fn defend(&mut self, state: &TrueState<'_>, ctx: &MissionContext) -> BaselineDecision {
        let cfg = self.config;
        let (n, m) = (state.defenders.len(), state.attackers.len());
        let h = cfg.weights.horizon.max(1);
        let dt = ctx.model.dt;
        let p_p = ctx.protected.centre;
        let predicted: Vec<Vec<Vec2>> = state
            .attackers
            .iter()
            .map(|a| (1..=h).map(|t| a.position + a.velocity * (t as Real * dt)).collect())
            .collect();
        let toward: Vec<Real> = state.attackers.iter().map(|a| bearing(p_p - a.position)).collect();
        self.assembled_at.resize(m, None);
        let since = |j: usize, extra: Real, at: &[Option<u32>]| {
            at[j].map(|s| Real::from(state.step.saturating_sub(s)) * dt + extra)
        };
        let positions: Vec<Vec2> = state.defenders.iter().map(|d| d.position).collect();
        let attackers: Vec<Vec2> = state.attackers.iter().map(|a| a.position).collect();
        self.groups.update(&positions, &attackers, cfg.switch_gain);
        // Assembly: every member of a group near its attacker.
        for (j, attacker) in attackers.iter().enumerate() {
            let reach = cfg.start_radius + cfg.assembly_margin;
            let mut group = self.groups.members(j);
            let near = group.clone().all(|i| (positions[i] - attacker).norm() <= reach);
            if self.assembled_at[j].is_none() && group.next().is_some() && near {
                self.assembled_at[j] = Some(state.step);
            }
        }
        if self.plans.len() != n {
            self.plans = positions.iter().map(|&p| vec![p; h]).collect();
        }
        let mut commands = Vec::with_capacity(n);
        let mut targets = Vec::with_capacity(n);
        let mut new_plans = Vec::with_capacity(n);
        for (i, defender) in state.defenders.iter().enumerate() {
            let (j, rank, k) = self.groups.role(i).expect("every defender is in a group");
            let direction = place_on_ring(toward[j], rank, k);
            let reference_positions: Vec<Vec2> = (1..=h)
                .map(|t| predicted[j][t - 1] + direction * self.radius(since(j, t as Real * dt, &self.assembled_at)))
                .collect();
            let reference_velocities = vec![state.attackers[j].velocity; h];
            let mut half_planes = Vec::new();
            let own_plan = &self.plans[i];
            for plan in self.plans.iter().enumerate().filter(|&(other, _)| other != i).map(|(_, p)| p) {
                for t in 1..=h {
                    let apart = own_plan[t - 1] - plan[t - 1];
                    if apart.norm() < cfg.safe_distance + cfg.constraint_range {
                        let normal = unit(apart);
                        let offset = normal.dot(&plan[t - 1]) + cfg.safe_distance;
                        half_planes.push(HalfPlane { step: t, normal, offset });
                    }
                }
            }
            for obstacle in &ctx.obstacles {
                let clearance = obstacle.radius + cfg.obstacle_margin;
                for t in 1..=h {
                    let apart = own_plan[t - 1] - obstacle.centre;
                    if apart.norm() < clearance + cfg.constraint_range {
                        let normal = unit(apart);
                        half_planes.push(HalfPlane {
                            step: t,
                            normal,
                            offset: normal.dot(&obstacle.centre) + clearance,
                        });
                    }
                }
            }
            let problem = MpcProblem {
                position: defender.position,
                velocity: defender.velocity,
                reference_positions: &reference_positions,
                reference_velocities: &reference_velocities,
                half_planes: &half_planes,
                dt,
                u_max: ctx.defender_limits.u_max,
                v_max: ctx.defender_limits.v_max,
                weights: &cfg.weights,
            };
            match qp::solve(&problem) {
                Ok(plan) => {
                    commands.push(plan.accelerations[0]);
                    // Shifted by one step: what the neighbours expect of us next step.
                    let mut next = plan.positions[1.min(h - 1)..].to_vec();
                    next.resize(h, *plan.positions.last().expect("H >= 1"));
                    new_plans.push(next);
                }
                Err(_) => {
                    self.failed_solves += 1;
                    let [kp, kv] = cfg.fallback_gains;
                    commands.push(
                        (reference_positions[0] - defender.position) * kp
                            + (reference_velocities[0] - defender.velocity) * kv,
                    );
                    new_plans.push(reference_positions.clone());
                }
            }
            targets.push(reference_positions[0]);
        }
        self.plans = new_plans;
        BaselineDecision { commands, targets }
    }

    fn groups(&self) -> Option<&Groups> {
        self.groups.is_set().then_some(&self.groups)
    }

    fn captured(&self, state: &TrueState<'_>, ctx: &MissionContext) -> bool {
        self.groups.is_set()
            && (0..state.attackers.len()).all(|j| {
                let polygon: Vec<Vec2> = self.groups.members(j).map(|i| state.defenders[i].position).collect();
                encloses(state.attackers[j].position, &polygon, ctx.model.barrier_threshold)
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use herding::dynamics::{Robot, integrate_all};
    use herding::math::vec2;

    #[test]
    fn three_defenders_close_a_shrinking_triangle_around_a_still_attacker() {
        let mut ctx = crate::test_context();
        ctx.obstacles.clear();
        let attackers = [Robot::at_rest(vec2(10.0, 0.0))];
        let mut defenders =
            vec![Robot::at_rest(vec2(4.0, 0.0)), Robot::at_rest(vec2(4.0, 3.0)), Robot::at_rest(vec2(4.0, -3.0))];
        let mut baseline = MpcBaseline::new(MpcConfig::default());
        baseline.reset(&ctx);
        let mut captured_at = None;
        for step in 0..300 {
            let state = TrueState { step, defenders: &defenders, attackers: &attackers };
            if baseline.captured(&state, &ctx) {
                captured_at = Some(step);
                break;
            }
            let decision = baseline.defend(&state, &ctx);
            integrate_all(&ctx.defender_limits, ctx.model.dt, &mut defenders, &decision.commands);
        }
        let step = captured_at.expect("the triangle closes around the attacker");
        assert!(step < 200, "captured at step {step}");
        assert_eq!(baseline.failed_solves(), 0);
        // One vertex faces the protected area (at the origin): the defender there is nearest it.
        let nearest = defenders.iter().map(|d| d.position.norm()).fold(Real::INFINITY, Real::min);
        assert!(nearest < 10.0 - 0.5, "{nearest}");
    }
}
