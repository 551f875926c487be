//! Baseline 1: Voronoi-based pursuit with one guard per attacker (Deng & Kong, RA-L 5(4),
//! 2020), reconstructed in notes/baselines.md §2.2.
//!
//! ```text
//! cells:    Voronoi diagram of every defender and attacker, in a box around them all
//! groups:   a block of consecutive defenders per attacker ([`crate::groups`], kept unless
//!           a new assignment is 20 % cheaper)
//! pursuer:  heads for the midpoint c_i of the edge it shares with its attacker's cell
//!           (steepest descent of the cell's area: ∂A_e/∂p_i = −(L_i/d_i)(c_i − p_i)),
//!           or straight for the attacker when it shares none
//! guard:    q* = the point of the attacker's cell nearest p_p; the member whose shared
//!           edge is nearest q* (0.5 m hysteresis) heads for q* when it lies on that edge,
//!           else holds station on [p_e, p_p] at ρ_p + r_g from p_p
//! capture:  an attacker within r_cap of a member of its group is held: the group closes
//!           a ring of radius r_hold around it, member r of k at
//!           p* = p_e + r_hold e(θ_p + (r − (k−1)/2) 2π/k) (the strings toward p_p),
//!           v_des = v_e + k_hold (p* − p), at most v_d; the groups stop changing, until
//!           the attacker gets further than r_str from every member (then it is chased again)
//! captured: every attacker held, every member of its group within 0.5 m of its place on
//!           the ring: the hand-over to guiding
//! holds:    while guiding, every attacker within `groups::HOLD_REACH` of a member of its group
//! ```
//! The hold is the multi-attacker herding extension's choice (notes §2.2 extends a
//! capture method made for one attacker that is then neutralised): in this world a
//! captured attacker keeps fleeing from the nearest defender, so its group closes around
//! it, and the groups need not capture every attacker at the same instant.
//! The standard Voronoi diagram is kept even though the faster attackers of condition 2
//! really dominate an Apollonius cell (notes §2.2): that is the baseline as published.

use serde::{Deserialize, Serialize};

use herding::dynamics::Robot;
use herding::geometry::distance_point_segment;
use std::cmp::Ordering;

use herding::math::{Real, Vec2, bearing, clip_norm, unit};
use herding::world::MissionContext;

use crate::cells::{Cell, bounding_box_around};
use crate::groups::{Groups, place_on_ring};
use crate::{Baseline, BaselineDecision, TrueState, velocity_command};

/// The Voronoi baseline's parameters (notes/baselines.md §2.2; \[R\] reconstruction choices).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VoronoiConfig {
    /// r_cap: an attacker is captured with a defender this close, m (0.5).
    pub capture_radius: Real,
    /// r_g: the guard's standoff outside the protected area, m (1).
    pub guard_standoff: Real,
    /// A new guard must be this much nearer q* than the current one, m (0.5).
    pub guard_hysteresis: Real,
    /// The groups change when a new assignment is this fraction cheaper (0.2).
    pub regroup_gain: Real,
    /// The box the cells are clipped to: this far beyond every robot and p_p, m (20;
    /// the scenarios have no arena wall).
    pub arena_margin: Real,
    /// k_v of u = k_v (v_des − v), 1/s (2, the authors' `k_v2u`).
    pub velocity_gain: Real,
    /// r_hold, the radius of the ring a group closes around its captured attacker, m (1.2).
    pub hold_radius: Real,
    /// k_hold of the ring's tracking, 1/s (2).
    pub hold_gain: Real,
}

impl Default for VoronoiConfig {
    fn default() -> Self {
        Self {
            capture_radius: 0.5,
            guard_standoff: 1.0,
            guard_hysteresis: 0.5,
            regroup_gain: 0.2,
            arena_margin: 20.0,
            velocity_gain: 2.0,
            hold_radius: 1.2,
            hold_gain: 2.0,
        }
    }
}

/// The Voronoi baseline's state between steps: the groups, each group's guard, and which
/// attackers are held.
#[derive(Clone, Debug, Default)]
pub struct VoronoiBaseline {
    config: VoronoiConfig,
    groups: Groups,
    guards: Vec<Option<usize>>,
    held: Vec<bool>,
}

impl VoronoiBaseline {
    /// The baseline with `config`.
    pub fn new(config: VoronoiConfig) -> Self {
        Self { config, ..Self::default() }
    }

    /// The guard of each attacker (None before the first step or for an empty group).
    pub fn guards(&self) -> &[Option<usize>] {
        &self.guards
    }

    /// Member r of attacker j's ring (held): its place, r_hold from the attacker.
    fn ring_place(&self, attacker: Vec2, rank: usize, k: usize, ctx: &MissionContext) -> Vec2 {
        attacker + place_on_ring(bearing(ctx.protected.centre - attacker), rank, k) * self.config.hold_radius
    }
}

/// How close to its place on the ring a member counts as there, m.
const RING_TOLERANCE: Real = 0.5;

/// The sites of the diagram: defenders 0..N, then attackers N..N+M.
fn sites(state: &TrueState<'_>) -> Vec<Vec2> {
    state.defenders.iter().chain(state.attackers).map(|r| r.position).collect()
}

impl Baseline for VoronoiBaseline {
    fn reset(&mut self, _context: &MissionContext) {
        self.groups.reset();
        self.guards.clear();
        self.held.clear();
    }

    fn defend(&mut self, state: &TrueState<'_>, ctx: &MissionContext) -> BaselineDecision {
        let (n, m) = (state.defenders.len(), state.attackers.len());
        let cfg = self.config;
        let positions: Vec<Vec2> = state.defenders.iter().map(|d| d.position).collect();
        let attackers: Vec<Vec2> = state.attackers.iter().map(|a| a.position).collect();
        self.held.resize(m, false);
        if !self.held.iter().any(|&h| h) {
            self.groups.update(&positions, &attackers, cfg.regroup_gain);
        }
        // Capture and release of each attacker.
        let barrier = ctx.model.barrier_threshold;
        for (j, attacker) in attackers.iter().enumerate() {
            let nearest =
                self.groups.members(j).map(|i| (positions[i] - attacker).norm()).fold(Real::INFINITY, Real::min);
            if !self.held[j] && nearest <= cfg.capture_radius {
                self.held[j] = true;
            } else if self.held[j] && nearest > barrier {
                self.held[j] = false;
            }
        }
        let all = sites(state);
        let bound = bounding_box_around(all.iter().copied().chain([ctx.protected.centre]), cfg.arena_margin);
        self.guards.resize(m, None);
        let v_max = ctx.defender_limits.v_max;
        let p_p = ctx.protected.centre;
        let mut targets = positions.clone();
        let mut desired = vec![Vec2::zeros(); n];
        for (j, &attacker) in attackers.iter().enumerate() {
            let group = self.groups.members(j);
            if self.held[j] {
                let k = group.len();
                for (rank, i) in group.enumerate() {
                    targets[i] = self.ring_place(attacker, rank, k, ctx);
                    let v = state.attackers[j].velocity + (targets[i] - positions[i]) * cfg.hold_gain;
                    desired[i] = clip_norm(v, v_max);
                }
                continue;
            }
            let cell = Cell::of(&all, n + j, &bound);
            let q_star = cell.nearest_point(p_p);
            // The guard: the member whose shared edge lies nearest q* (ties: nearest p_p).
            let edge_distance = |i: usize| {
                cell.shared_edge(i).map_or(Real::INFINITY, |e| distance_point_segment(q_star, e.from, e.to).0)
            };
            let score = |i: usize| (edge_distance(i), (positions[i] - p_p).norm());
            let best = group.clone().min_by(|&a, &b| score(a).partial_cmp(&score(b)).unwrap_or(Ordering::Equal));
            let current = self.guards[j].filter(|g| group.contains(g));
            self.guards[j] = match (current, best) {
                (Some(g), Some(b)) if edge_distance(b) + cfg.guard_hysteresis >= edge_distance(g) => Some(g),
                (_, b) => b,
            };
            for i in group {
                if Some(i) == self.guards[j] {
                    // The guard slows to hold its station.
                    targets[i] = if edge_distance(i) < 1e-6 {
                        q_star
                    } else {
                        p_p + unit(attacker - p_p) * (ctx.protected.radius + cfg.guard_standoff)
                    };
                    desired[i] = heading_at_speed(&state.defenders[i], targets[i], v_max);
                } else {
                    // A pursuer runs at v_d for its shared edge's midpoint (notes §2.2).
                    targets[i] = cell.shared_edge(i).map_or(attacker, |e| e.midpoint());
                    desired[i] = unit(targets[i] - positions[i]) * v_max;
                }
            }
        }
        let commands =
            state.defenders.iter().zip(&desired).map(|(d, &v)| velocity_command(v, d, cfg.velocity_gain)).collect();
        BaselineDecision { commands, targets }
    }

    fn groups(&self) -> Option<&Groups> {
        self.groups.is_set().then_some(&self.groups)
    }

    fn captured(&self, state: &TrueState<'_>, ctx: &MissionContext) -> bool {
        let m = state.attackers.len();
        self.held.len() == m
            && self.held.iter().all(|&h| h)
            && (0..m).all(|j| {
                let attacker = state.attackers[j].position;
                let group = self.groups.members(j);
                let k = group.len();
                group.enumerate().all(|(rank, i)| {
                    (state.defenders[i].position - self.ring_place(attacker, rank, k, ctx)).norm() <= RING_TOLERANCE
                })
            })
    }
}

/// v_max toward `target`, slowing inside the last metre so a defender holds its station.
fn heading_at_speed(robot: &Robot, target: Vec2, v_max: Real) -> Vec2 {
    let gap = target - robot.position;
    unit(gap) * v_max * gap.norm().min(1.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use herding::math::vec2;

    fn context() -> MissionContext {
        crate::test_context()
    }

    #[test]
    fn pursuers_head_for_their_shared_edge_and_the_guard_stands_between_attacker_and_area() {
        let ctx = context();
        // One attacker 10 m out on +x; three defenders around it; p_p at the origin.
        let attackers = [Robot::at_rest(vec2(10.0, 0.0))];
        let defenders =
            [Robot::at_rest(vec2(8.0, 0.0)), Robot::at_rest(vec2(12.0, 2.0)), Robot::at_rest(vec2(12.0, -2.0))];
        let state = TrueState { step: 0, defenders: &defenders, attackers: &attackers };
        let mut baseline = VoronoiBaseline::new(VoronoiConfig::default());
        baseline.reset(&ctx);
        let decision = baseline.defend(&state, &ctx);
        assert_eq!(baseline.guards(), &[Some(0)], "the defender on the protected side guards");
        // The guard's shared edge is the bisector x = 9, which holds q*: it heads there.
        assert!((decision.targets[0] - vec2(9.0, 0.0)).norm() < 1e-9, "{}", decision.targets[0]);
        // A pursuer heads for the midpoint of its shared edge, which lies on its bisector.
        let t = decision.targets[1];
        assert!(((t - defenders[1].position).norm() - (t - attackers[0].position).norm()).abs() < 1e-9);
        assert!(decision.commands.iter().all(|u| u.norm() > 0.0));
        assert!(!baseline.captured(&state, &ctx));
        // A member within r_cap: the attacker is held, its group closes a ring of r_hold.
        let close = [Robot::at_rest(vec2(9.7, 0.0)), defenders[1], defenders[2]];
        let state = TrueState { step: 1, defenders: &close, attackers: &attackers };
        let held = baseline.defend(&state, &ctx);
        for t in &held.targets {
            assert!(((t - attackers[0].position).norm() - 1.2).abs() < 1e-9, "the ring of r_hold: {t}");
        }
        assert!((held.targets[1] - vec2(8.8, 0.0)).norm() < 1e-9, "the middle member toward p_p");
        assert!(!baseline.captured(&state, &ctx), "held, but the group is not on its ring yet");
        let ring: Vec<Robot> = held.targets.iter().map(|&t| Robot::at_rest(t)).collect();
        assert!(baseline.captured(&TrueState { step: 1, defenders: &ring, attackers: &attackers }, &ctx));
        // Away beyond r_str of every member: chased again.
        let fled = [Robot::at_rest(vec2(20.0, 0.0))];
        baseline.defend(&TrueState { step: 2, defenders: &close, attackers: &fled }, &ctx);
        assert!(!baseline.captured(&TrueState { step: 2, defenders: &close, attackers: &fled }, &ctx));
    }
}
