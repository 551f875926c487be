//! The stages of one step, as pure functions, in the order of SPEC.md §9:
//!
//! ```text
//! observe -> each defender: rate a_i, estimate θ_i(k) out, θ_i(k+1) = negotiate, slot p_i*(k+1)
//!         -> controller: u_i = u_f + u_a + u_c -> plant: defenders move, attackers react
//!         -> outcome check
//! ```
//!
//! The in-process [`World`](super::World) and the constellation's processes call these
//! same functions in the same order, so a lockstep constellation reproduces the
//! in-process trajectory exactly.

use std::f64::consts::PI;

use crate::attackers::{AttackerInputs, AttackerParams, Barrier, attacker_commands};
use crate::connectivity::ProtectedGraph;
use crate::control::{ControlInputs, ControlTerms, team_control_terms};
use crate::dynamics::{Limits, Robot};
use crate::formation::slots::{SlotFrame, layer_offset};
use crate::formation::transfer::{chord_floor, deploy, effective_threshold};
use crate::formation::{Deployment, Formation, FormationRate};
use crate::geometry::{Disk, distance_point_segment, inside_polygon, segments_intersect};
use crate::guiding::{guiding_velocity, loop_radius};
use crate::math::{Real, Vec2, bearing, clip_norm, rotate};
use crate::negotiation::{EstimateMessage, negotiate, neighbours_within};
use crate::outcome::{breached, surrounded};
use crate::params::ModelParams;
use crate::plant::{Headings, PlantModel, move_robots};
use crate::sensing::SwarmEstimate;
use crate::strings::Strings;

use super::phase::Phase;

/// What the navigation system broadcasts at step k (SPEC.md §4): exact defender
/// states, the swarm estimate, and the "surrounded" flag evaluated from the estimates.
#[derive(Clone, Debug, PartialEq)]
pub struct Observation {
    /// k, the step it was made at (0 for the first).
    pub step: u32,
    /// Every defender's true position and velocity (known exactly, SPEC.md §4).
    pub defenders: Vec<Robot>,
    /// The attackers as the navigation system estimates them, with the swarm descriptors.
    pub swarm: SwarmEstimate,
    /// Closed loop of the actual defenders with every *estimated* attacker inside.
    pub surrounded: bool,
    /// The team phase after this step's flag.
    pub phase: Phase,
}

impl Observation {
    /// Observation(`step`) as a defender that missed its broadcast predicts it from this,
    /// the last one it received: every defender and every attacker estimate moved on at
    /// its velocity for the steps between (the swarm's centre at the mean velocity, its
    /// radius kept), the flag and the phase as they were.
    pub fn predicted(&self, step: u32, dt: f64) -> Observation {
        let elapsed = dt * f64::from(step.saturating_sub(self.step));
        let moved = |r: &Robot| Robot { position: r.position + r.velocity * elapsed, velocity: r.velocity };
        let mut swarm = self.swarm.clone();
        swarm.attackers = self.swarm.attackers.iter().map(moved).collect();
        swarm.centre = self.swarm.centre + self.swarm.velocity * elapsed;
        Observation { step, defenders: self.defenders.iter().map(moved).collect(), swarm, ..self.clone() }
    }
}

/// The fixed facts of a mission a strategy may use.
#[derive(Clone, Debug, PartialEq)]
pub struct MissionContext {
    /// N, the number of defenders.
    pub team_size: usize,
    /// The protected area (p_p, ρ_p).
    pub protected: Disk,
    /// The safe area (p_s, ρ_s) the swarm is herded into.
    pub safe: Disk,
    /// The circular obstacles.
    pub obstacles: Vec<Disk>,
    /// The model's constants (SPEC.md §1-§9).
    pub model: ModelParams,
    /// The defenders' speed and acceleration bounds (v_d, u_d).
    pub defender_limits: Limits,
    /// The attackers' speed and acceleration bounds (v_a, u_a).
    pub attacker_limits: Limits,
    /// How the robots move: the double integrator, or unicycles (SPEC.md §10).
    pub plant: PlantModel,
    /// The defender on the formation chain's first slot: 0 (SPEC.md §5: defender i on
    /// slot i) unless the team renumbered its chain to re-open its loop toward a later
    /// swarm ([`crate::world::sequential`], [`SlotFrame::with_chain_start`]).
    pub chain_start: usize,
}

/// What the defenders decide: per defender, from the shared observation and its own
/// estimate θ_i, the action a_i = dθ/dt (SPEC.md §9). A strategy may keep state per
/// defender; `reset` starts a new mission.
///
/// A defender process asks [`decide`](Self::decide) for its one defender; the in-process
/// World asks [`decide_team`](Self::decide_team) once per defending step for the whole
/// team, which a strategy may answer in one batch (the learned policy: one forward pass of
/// the actor for all N states). Both must give the same rates.
pub trait DefenderStrategy {
    /// Starts a new mission.
    fn reset(&mut self, context: &MissionContext);
    /// a_i for defender `defender` (0-based). The World clips it to the action box.
    fn decide(&mut self, defender: usize, observation: &Observation, own: &Formation) -> FormationRate;
    /// a_i for every defender i, `own[i]` its estimate θ_i, in index order. The default asks
    /// [`decide`](Self::decide) for defender 0, 1, ... in turn.
    fn decide_team(&mut self, observation: &Observation, own: &[Formation]) -> Vec<FormationRate> {
        own.iter().enumerate().map(|(i, theta)| self.decide(i, observation, theta)).collect()
    }
}

/// What the radios deliver: the estimates on the links between defenders, and the
/// navigation broadcast to each defender.
pub trait LinkDelivery {
    /// Whether defender `to` receives the estimate defender `from` sent at step `step`.
    fn delivered(&mut self, step: u32, from: usize, to: usize) -> bool;

    /// Whether defender `to` receives the navigation broadcast Observation(`step`); one
    /// that misses it predicts it from the last one it received
    /// ([`Observation::predicted`]). Every one arrives unless a fault says otherwise.
    fn broadcast_delivered(&mut self, _step: u32, _to: usize) -> bool {
        true
    }

    /// How many steps late the estimates on the link `from -> to` arrive: at step k
    /// defender `to` hears the estimate `from` sent at step k − d (none while k < d). 0, the
    /// same step, unless a fault says otherwise. A link's delay does not change during a
    /// mission.
    fn delay_steps(&self, _from: usize, _to: usize) -> u32 {
        0
    }
}

/// Every message arrives.
#[derive(Clone, Copy, Debug, Default)]
pub struct PerfectLinks;

impl LinkDelivery for PerfectLinks {
    fn delivered(&mut self, _step: u32, _from: usize, _to: usize) -> bool {
        true
    }
}

/// The "surrounded" flag of the navigation system, or the true test when given true states.
pub fn surrounded_flag(defenders: &[Robot], attackers: &[Vec2], model: &ModelParams) -> bool {
    let positions: Vec<Vec2> = defenders.iter().map(|d| d.position).collect();
    let strings = Strings::of(&positions, model.effective_barrier());
    surrounded(&positions, &strings, attackers)
}

/// Whether the team, guiding, still holds the swarm by what it knows: SPEC.md §6 returns
/// it to defending when "the estimated loop stays open" (a choice of SPEC.md §12). The
/// estimated loop is open when a string is missing, or when some attacker's estimate lies
/// outside the polygon of the defenders by more than k = `[model.guiding]
/// reopen_margin_sigmas` standard deviations of that estimate (`sigmas[j]`,
/// [`crate::sensing::Navigation::position_sigmas`]):
///
/// ```text
/// holds = closed loop  and  for every j: inside(p̂_j) or dist(p̂_j, polygon) < k σ_j
/// ```
///
/// With k = 0 this is the "surrounded" flag itself ([`surrounded_flag`]), the team's rule
/// until 2026-12-25: under the heavier `slope` noise (σ_p 10 m far out) an estimate of a
/// held attacker falls outside a closed ring of radius 4 m on most steps, and the team kept
/// returning to defending around a swarm its strings still held. A closed loop cannot lose
/// an attacker (a string is never crossed, SPEC.md §3), so only an attacker seen clearly
/// outside says that one was never inside: the flag is raised from estimates, and one
/// estimate step inside may raise it early. k = 3 keeps that case (an attacker seen
/// outside by 3σ) and ignores the noise. Where σ_j is 0 (no noise, or within r_env/3) any
/// estimate outside opens the loop.
pub fn loop_holds(defenders: &[Robot], estimates: &[Vec2], sigmas: &[Real], model: &ModelParams) -> bool {
    let positions: Vec<Vec2> = defenders.iter().map(|d| d.position).collect();
    let strings = Strings::of(&positions, model.effective_barrier());
    if !strings.closed_loop() {
        return false;
    }
    // The loop is closed, so its strings are the polygon's edges.
    let k = model.guiding.reopen_margin_sigmas;
    let clearly_outside = |(j, &p): (usize, &Vec2)| {
        !inside_polygon(p, &positions) && {
            let distance = strings
                .segments(&positions)
                .map(|(a, b)| distance_point_segment(p, a, b).0)
                .fold(Real::INFINITY, Real::min);
            distance >= k * sigmas.get(j).copied().unwrap_or(0.0)
        }
    };
    !estimates.iter().enumerate().any(clearly_outside)
}

/// The closed-polygon opening 2π(N − 1)/N.
pub fn closed_opening(team_size: usize) -> Real {
    2.0 * PI * (team_size as Real - 1.0) / team_size as Real
}

/// One defender's own knowledge beyond θ_i: what it froze when guiding started.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct GuidingShape {
    /// The swarm radius used by the transfer, frozen at the switch (m).
    pub swarm_radius: Real,
    /// While a later swarm is met (pattern-seq), the loop re-opened toward it.
    pub reopened: Option<Reopening>,
}

impl GuidingShape {
    /// The shape frozen at the switch to guiding, swarm radius `swarm_radius`.
    pub fn frozen(swarm_radius: Real) -> Self {
        Self { swarm_radius, reopened: None }
    }
}

/// A guiding loop re-opened toward a swarm that appeared later (SPEC.md §11 pattern-seq,
/// paper §V-F: "the formation opening is therefore adjusted to π/3, allowing the defenders
/// to guide the first swarm toward the newly appearing swarm while preventing it from
/// escaping"): the chain keeps the swarm it holds and leaves a gap of `gap` facing
/// `toward`, and the loop is guided at `speed` to `meet` (on the swarm's bearing in front
/// of p_p, [`crate::world::sequential::intercept_point`]) instead of the safe area.
///
/// **The paper's π/3 is the gap, not the chain's central angle β of SPEC.md §5**: a chain
/// of central angle π/3 spans a sixth of a circle and lets the swarm it held go
/// (`world::sequential::tests::a_gap_of_a_third_of_pi_keeps_the_swarm_a_chain_of_a_third_of_pi_lets_it_go`);
/// the chain here spans β' = 2π − π/3.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reopening {
    /// The centre of the swarm met, m: the gap faces it.
    pub toward: Vec2,
    /// Where the loop is guided to meet it, m.
    pub meet: Vec2,
    /// The gap of the chain facing it, rad (π/3).
    pub gap: Real,
    /// The loop's guiding speed while it goes to meet the swarm, m/s.
    pub speed: Real,
    /// The chain's chord is at least this while re-opened, m.
    pub min_chord: Real,
}

impl Reopening {
    /// β' of the re-opened chain: 2π minus the gap.
    pub fn chain_angle(&self) -> Real {
        2.0 * PI - self.gap
    }
}

/// The deployment of θ_i: the transfer of SPEC.md §9, and in the guiding phase the
/// swarm radius frozen at the switch, β' never below the closed value and the chord at
/// most λ_str r_str minus `[model.guiding] chord_slack` (when that is set); re-opened
/// ([`Reopening`]), the chain of β' = 2π − gap with its gap facing the swarm met and its
/// chord at least the re-opening's (and at most λ_str r_str).
pub fn deployment_of(
    theta: &Formation,
    swarm_radius: Real,
    guiding: Option<&GuidingShape>,
    team_size: usize,
    model: &ModelParams,
) -> Deployment {
    let ctx = model.transfer_context(team_size);
    match guiding {
        None => deploy(theta, swarm_radius, &ctx, &model.transfer),
        Some(shape) => {
            let mut d = deploy(theta, shape.swarm_radius, &ctx, &model.transfer);
            if model.guiding.chord_slack > 0.0 {
                let cap = effective_threshold(&ctx) - model.guiding.chord_slack;
                d.chord = d.chord.min(cap).max(chord_floor(&ctx));
            }
            match shape.reopened {
                None => d.opening = d.opening.max(closed_opening(team_size)),
                Some(reopening) => {
                    d.chord = d.chord.max(reopening.min_chord.min(effective_threshold(&ctx)));
                    d.opening = reopening.chain_angle();
                    d.heading = bearing(reopening.toward - d.centroid);
                }
            }
            d
        }
    }
}

/// Where the guiding loop is guided and how fast: the safe area at v_g = speed_factor ·
/// min(v_a, v_d) (SPEC.md §9), or while re-opened toward a later swarm ([`Reopening`]) a
/// disk of the safe area's radius at the meeting point, at the re-opening's speed.
pub fn guiding_target(guiding: Option<&GuidingShape>, ctx: &MissionContext) -> (Disk, Real) {
    match guiding.and_then(|g| g.reopened) {
        Some(reopening) => (Disk { centre: reopening.meet, radius: ctx.safe.radius }, reopening.speed),
        None => (ctx.safe, ctx.model.guiding.speed_factor * ctx.attacker_limits.v_max.min(ctx.defender_limits.v_max)),
    }
}

/// The guiding-phase rate of defender i (SPEC.md §9): π_i = (R(−φ_i) v_VO, 0, 0, 0), the
/// loop guided toward `destination` at `speed` (the safe area at v_g; a later swarm's
/// meeting point while re-opened toward it, [`Reopening`]; [`guiding_target`]).
pub fn guiding_rate(
    own: &Formation,
    deployment: &Deployment,
    swarm: &SwarmEstimate,
    (destination, speed): (Disk, Real),
    ctx: &MissionContext,
) -> FormationRate {
    let n = ctx.team_size;
    let model = &ctx.model;
    let offset = layer_offset(deployment.chord, deployment.opening, n, model.slot_spacing);
    let radius = loop_radius(deployment.chord, offset, n, model.guiding.loop_margin);
    let v = guiding_velocity(
        own.centroid,
        radius,
        swarm.centre,
        &destination,
        &ctx.protected,
        &ctx.obstacles,
        speed,
        &model.guiding,
    );
    FormationRate { centroid_velocity: rotate(v, -own.heading), ..FormationRate::default() }
}

/// The defender's decision stage after its rate is known: the message it sends.
pub fn estimate_message(sender: usize, theta: &Formation, defenders: &[Robot], comm_radius: Real) -> EstimateMessage {
    let neighbour_count = neighbours_within(sender, defenders.iter().map(|d| d.position), comm_radius).count();
    EstimateMessage { sender, theta: *theta, neighbour_count }
}

/// θ_i(k+1) from θ_i(k), its rate and the messages that arrived (negotiation, SPEC.md §9).
pub fn next_estimate(
    own: &Formation,
    rate: &FormationRate,
    own_neighbour_count: usize,
    received: &[EstimateMessage],
    ctx: &MissionContext,
) -> Formation {
    let m = &ctx.model;
    negotiate(own, rate, own_neighbour_count, received, m.dt, &m.negotiation, &m.formation_bounds, ctx.protected.centre)
}

/// Defender i's slot p_i*(k+1) and slot velocity v_i* = (p_i*(k+1) − p_i*(k))/dt,
/// norm-clipped to v_d (SPEC.md §9), both from its own estimates.
pub fn slot_target(i: usize, before: &Deployment, after: &Deployment, ctx: &MissionContext) -> (Vec2, Vec2) {
    slot_target_in(i, &slot_frame(before, ctx), &slot_frame(after, ctx), ctx)
}

/// The team's slot frame of deployment `d`: its N slots, r_d1 and the team's chain start
/// ([`MissionContext::chain_start`]).
pub fn slot_frame(d: &Deployment, ctx: &MissionContext) -> SlotFrame {
    SlotFrame::of(d, ctx.team_size, ctx.model.slot_spacing).with_chain_start(ctx.chain_start)
}

/// [`slot_target`] with the two deployments' slot frames already made (a team whose
/// defenders share their deployments makes them once).
pub fn slot_target_in(i: usize, before: &SlotFrame, after: &SlotFrame, ctx: &MissionContext) -> (Vec2, Vec2) {
    let p_before = before.slot(i);
    let p_after = after.slot(i);
    let v = clip_norm((p_after - p_before) / ctx.model.dt, ctx.defender_limits.v_max);
    (p_after, v)
}

/// The controller stage: u_i for every defender (SPEC.md §9, Appendix A); updates the
/// protected graph.
pub fn control_commands(
    defenders: &[Robot],
    slot_positions: &[Vec2],
    slot_velocities: &[Vec2],
    graph: &mut ProtectedGraph,
    ctx: &MissionContext,
) -> Vec<ControlTerms> {
    let positions: Vec<Vec2> = defenders.iter().map(|d| d.position).collect();
    let m = &ctx.model;
    graph.update(&positions, m.comm_radius, m.control.protected_enter_fraction);
    let inputs = ControlInputs {
        defenders,
        slots: slot_positions,
        slot_velocities,
        obstacles: &ctx.obstacles,
        graph,
        comm_radius: m.comm_radius,
        max_command: ctx.defender_limits.u_max,
    };
    team_control_terms(&inputs, &m.control)
}

/// What the plant reports about one step.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct PlantReport {
    /// Strings after the defenders moved (what the attackers saw).
    pub strings: Strings,
    /// Attacker step segments that crossed a string this step.
    pub barrier_crossings: u32,
    /// Robots inside an obstacle after this step.
    pub obstacle_penetrations: u32,
}

/// The plant stage: defenders move with their commands, then the attackers react to the
/// new defender positions and strings (SPEC.md §9), each side by the scenario's plant
/// model (the unicycles turn `headings`, empty for the double integrator).
pub fn plant_step(
    defenders: &mut [Robot],
    attackers: &mut [Robot],
    headings: &mut Headings,
    commands: &[Vec2],
    attacker_params: &AttackerParams,
    ctx: &MissionContext,
) -> PlantReport {
    move_defenders(defenders, headings, commands, ctx);
    move_attackers(defenders, attackers, headings, attacker_params, ctx, &[])
}

/// The plant's first half: the defenders move with their commands.
pub fn move_defenders(defenders: &mut [Robot], headings: &mut Headings, commands: &[Vec2], ctx: &MissionContext) {
    let plant = &ctx.plant;
    move_robots(
        plant.defender_unicycle(),
        &ctx.defender_limits,
        ctx.model.dt,
        defenders,
        &mut headings.defenders,
        commands,
    );
}

/// The plant's second half: the attackers react to the moved defenders and their strings,
/// and to `others`, the other sub-groups' (none for one team); then what crossed a string
/// and what is inside an obstacle is counted.
pub fn move_attackers(
    defenders: &[Robot],
    attackers: &mut [Robot],
    headings: &mut Headings,
    attacker_params: &AttackerParams,
    ctx: &MissionContext,
    others: &[Barrier<'_>],
) -> PlantReport {
    let m = &ctx.model;
    let positions: Vec<Vec2> = defenders.iter().map(|d| d.position).collect();
    let strings = Strings::of(&positions, m.effective_barrier());
    let inputs = AttackerInputs {
        attackers,
        defenders: &positions,
        strings: &strings,
        protected_centre: ctx.protected.centre,
        obstacles: &ctx.obstacles,
        avoid_obstacles: m.attackers_avoid_obstacles,
        others,
    };
    let attacker_u = attacker_commands(&inputs, attacker_params);
    let before: Vec<Vec2> = attackers.iter().map(|a| a.position).collect();
    let plant = &ctx.plant;
    move_robots(plant.attacker_unicycle(), &ctx.attacker_limits, m.dt, attackers, &mut headings.attackers, &attacker_u);
    let segments: Vec<(Vec2, Vec2)> = strings.segments(&positions).collect();
    let mut barrier_crossings = 0;
    for (a, from) in attackers.iter().zip(&before) {
        if segments.iter().any(|&(p, q)| segments_intersect(*from, a.position, p, q)) {
            barrier_crossings += 1;
        }
    }
    let inside = |p: Vec2| ctx.obstacles.iter().any(|o| (p - o.centre).norm() < o.radius);
    let obstacle_penetrations = defenders.iter().chain(attackers.iter()).filter(|r| inside(r.position)).count() as u32;
    PlantReport { strings, barrier_crossings, obstacle_penetrations }
}

/// The outcome check on the true state after the plant moved (SPEC.md §6).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TrueOutcome {
    /// An attacker is inside the protected area.
    pub breach: bool,
    /// Closed loop with every true attacker inside.
    pub surrounded: bool,
}

/// Breach and surrounded from the true state.
pub fn check_outcome(defenders: &[Robot], attackers: &[Robot], ctx: &MissionContext) -> TrueOutcome {
    let attacker_positions: Vec<Vec2> = attackers.iter().map(|a| a.position).collect();
    TrueOutcome {
        breach: breached(&attacker_positions, &ctx.protected),
        surrounded: surrounded_flag(defenders, &attacker_positions, &ctx.model),
    }
}

/// The mission's outcome after the outcome check of step `step` (SPEC.md §6): breach wins;
/// with `end_on_surround` a true surround ends it; delivered needs the guiding phase, a
/// true surround and the true swarm centre within ρ_s of p_s; then the time limits.
pub fn decide_outcome(
    truth: &TrueOutcome,
    phase: Phase,
    defending_steps: u32,
    step: u32,
    true_swarm_centre: Vec2,
    end_on_surround: bool,
    ctx: &MissionContext,
) -> Option<super::Outcome> {
    use super::Outcome;
    let model = &ctx.model;
    if truth.breach {
        Some(Outcome::Breach)
    } else if truth.surrounded && end_on_surround {
        Some(Outcome::Surrounded)
    } else if truth.surrounded
        && phase == Phase::Guiding
        && (true_swarm_centre - ctx.safe.centre).norm() <= ctx.safe.radius
    {
        Some(Outcome::Delivered)
    } else if timed_out(defending_steps, step, model) {
        Some(Outcome::Timeout)
    } else {
        None
    }
}

/// The time limits of SPEC.md §6: T_def defending steps or T_max steps.
pub(crate) fn timed_out(defending_steps: u32, step: u32, model: &ModelParams) -> bool {
    defending_steps >= model.defending_limit || step >= model.mission_limit
}

/// The outcome of a step of a strategy that commands the defenders itself (the
/// comparison's baselines, [`World::advance_commanded`](super::World::advance_commanded)):
/// a breach wins; delivered when its phase is guiding and D_S = 0 (`distance_to_safe`, the
/// paper's success for the comparison: notes/baselines.md §1); then the time limits, on
/// its own tracker's defending steps.
pub fn decide_commanded_outcome(
    truth: &TrueOutcome,
    tracker: &super::PhaseTracker,
    step: u32,
    distance_to_safe: Real,
    ctx: &MissionContext,
) -> Option<super::Outcome> {
    use super::Outcome;
    if truth.breach {
        Some(Outcome::Breach)
    } else if tracker.phase == Phase::Guiding && distance_to_safe <= 0.0 {
        Some(Outcome::Delivered)
    } else if timed_out(tracker.defending_steps, step, &ctx.model) {
        Some(Outcome::Timeout)
    } else {
        None
    }
}

/// The true swarm centre (mean attacker position).
pub fn swarm_centre(attackers: &[Robot]) -> Vec2 {
    if attackers.is_empty() {
        return Vec2::zeros();
    }
    attackers.iter().map(|a| a.position).sum::<Vec2>() / attackers.len() as Real
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::vec2;
    use crate::scenario::Scenario;
    use crate::world::{START_STREAM, mission_rng};

    fn context() -> MissionContext {
        let scenario = Scenario::builtin("train").unwrap();
        let start = scenario.sample_start(&mut mission_rng(5, START_STREAM), None, None);
        MissionContext::of(&scenario, &start)
    }

    fn still(x: Real, y: Real) -> Robot {
        Robot { position: vec2(x, y), velocity: Vec2::zeros() }
    }

    #[test]
    fn an_estimate_clearly_outside_opens_the_loop_and_noise_near_it_does_not() {
        let model = ModelParams::default();
        // Eight defenders on a circle of radius 3.5 m: chords of 2.68 m, every string there.
        let ring: Vec<Robot> = (0..8)
            .map(|i| {
                let a = 2.0 * PI * i as Real / 8.0;
                still(3.5 * a.cos(), 3.5 * a.sin())
            })
            .collect();
        let inside = [vec2(0.0, 0.0), vec2(1.0, 0.5)];
        let k = model.guiding.reopen_margin_sigmas;
        assert_eq!(k, 3.0);
        assert!(loop_holds(&ring, &inside, &[2.0, 2.0], &model));
        // 1.8 m outside (a defender stands at (3.5, 0)): within 3σ of an estimate with σ 1 m,
        // beyond 3σ of one with σ 0.5 m or 0.
        let outside = [vec2(0.0, 0.0), vec2(5.3, 0.0)];
        assert!(loop_holds(&ring, &outside, &[1.0, 1.0], &model), "noise, not an escape");
        assert!(!loop_holds(&ring, &outside, &[1.0, 0.5], &model), "seen clearly outside");
        assert!(!loop_holds(&ring, &outside, &[0.0, 0.0], &model), "exact knowledge");
        // Margin 0 is the surrounded flag itself.
        let guiding = crate::guiding::GuidingConfig { reopen_margin_sigmas: 0.0, ..model.guiding };
        let flag_rule = ModelParams { guiding, ..model.clone() };
        for estimates in [&inside[..], &outside[..]] {
            assert_eq!(
                loop_holds(&ring, estimates, &[5.0, 5.0], &flag_rule),
                surrounded_flag(&ring, estimates, &flag_rule)
            );
        }
        // A missing string opens the loop whatever the estimates say.
        let mut broken = ring.clone();
        broken[0].position = vec2(9.0, 0.0);
        assert!(!loop_holds(&broken, &inside, &[0.0, 0.0], &model));
    }

    #[test]
    fn the_closed_opening_is_two_pi_times_n_minus_one_over_n() {
        assert!((closed_opening(8) - 2.0 * PI * 7.0 / 8.0).abs() < 1e-15);
        assert!((closed_opening(50) - 2.0 * PI * 49.0 / 50.0).abs() < 1e-15);
    }

    #[test]
    fn a_guiding_deployment_keeps_the_frozen_radius_and_never_lowers_beta_below_closed() {
        let ctx = context();
        let theta = Formation { centroid: vec2(5.0, 0.0), heading: 0.0, chord: 2.0, opening: 1.0 };
        let frozen = GuidingShape::frozen(1.0);
        let defending = deployment_of(&theta, 9.0, None, 8, &ctx.model);
        let guiding = deployment_of(&theta, 9.0, Some(&frozen), 8, &ctx.model);
        assert_eq!(guiding.opening, closed_opening(8), "β' raised to the closed value");
        assert!(defending.opening < closed_opening(8));
        assert_eq!(guiding.chord, deployment_of(&theta, 1.0, None, 8, &ctx.model).chord, "the frozen r_att is used");
    }

    #[test]
    fn the_chord_slack_keeps_a_guiding_loop_of_six_below_the_barrier_threshold() {
        // Six defenders: the transfer gives z = (8/6) 2.5 = 3.33 m, capped at λ_str r_str = 3 m,
        // which a string outlasts by only 5 %.
        let mut ctx = context();
        let theta = Formation { centroid: vec2(5.0, 0.0), heading: 0.0, chord: 2.5, opening: 5.0 };
        let frozen = GuidingShape::frozen(1.0);
        let at_cap = deployment_of(&theta, 1.0, Some(&frozen), 6, &ctx.model);
        assert!((at_cap.chord - 3.0).abs() < 1e-12, "{}", at_cap.chord);
        ctx.model.guiding.chord_slack = 0.8;
        let slack = deployment_of(&theta, 1.0, Some(&frozen), 6, &ctx.model);
        assert!((slack.chord - 2.2).abs() < 1e-12, "{}", slack.chord);
        assert_eq!(deployment_of(&theta, 1.0, None, 6, &ctx.model).chord, at_cap.chord, "defending: unchanged");
        let narrow = Formation { chord: 1.2, ..theta };
        assert_eq!(
            deployment_of(&narrow, 1.0, Some(&frozen), 6, &ctx.model).chord,
            deployment_of(&narrow, 1.0, None, 6, &ctx.model).chord,
            "a chord below the cap is kept"
        );
    }

    #[test]
    fn the_slot_velocity_is_the_slot_motion_over_dt_clipped_to_v_d() {
        let ctx = context();
        let theta = Formation { centroid: vec2(5.0, 0.0), heading: 0.0, chord: 2.0, opening: 2.0 };
        let before = deployment_of(&theta, 1.0, None, 8, &ctx.model);
        let slow = deployment_of(&Formation { centroid: vec2(5.05, 0.0), ..theta }, 1.0, None, 8, &ctx.model);
        let (slot, velocity) = slot_target(3, &before, &slow, &ctx);
        assert!((velocity - vec2(0.5, 0.0)).norm() < 1e-9, "0.05 m in 0.1 s: {velocity}");
        assert!((slot - crate::formation::slots::slot(&slow, 8, 3, ctx.model.slot_spacing)).norm() < 1e-12);
        let far = deployment_of(&Formation { centroid: vec2(9.0, 0.0), ..theta }, 1.0, None, 8, &ctx.model);
        let (_, velocity) = slot_target(3, &before, &far, &ctx);
        assert!((velocity.norm() - ctx.defender_limits.v_max).abs() < 1e-9, "clipped to v_d: {velocity}");
    }

    #[test]
    fn an_estimate_message_counts_the_senders_neighbours_by_geometry() {
        let theta = Formation::default();
        let defenders = [still(0.0, 0.0), still(4.0, 0.0), still(0.0, 5.0), still(0.0, 5.01)];
        let message = estimate_message(0, &theta, &defenders, 5.0);
        assert_eq!((message.sender, message.neighbour_count), (0, 2), "4 m and 5 m count, 5.01 m does not");
    }

    #[test]
    fn the_plant_moves_the_defenders_then_the_attackers_and_counts_what_crossed() {
        let ctx = context();
        let mut defenders = vec![still(10.0, -1.0), still(10.0, 1.0)];
        let mut attackers = vec![still(30.0, 0.0)];
        let commands = vec![vec2(1.0, 0.0), vec2(0.0, 0.0)];
        let report = plant_step(
            &mut defenders,
            &mut attackers,
            &mut Headings::default(),
            &commands,
            &AttackerParams::fixed(),
            &ctx,
        );
        assert!((defenders[0].velocity - vec2(0.1, 0.0)).norm() < 1e-12, "u dt added to v");
        assert_eq!(defenders[1].position, vec2(10.0, 1.0));
        assert!(attackers[0].position.x < 30.0, "the attacker heads for p_p");
        assert_eq!(report.strings.present.len(), 2);
        assert_eq!((report.barrier_crossings, report.obstacle_penetrations), (0, 0));
    }

    #[test]
    fn breach_beats_surround_and_delivery_needs_guiding_inside_the_safe_area() {
        let ctx = context();
        let outcome = |breach, surrounded, phase, defending, step, centre, end_on_surround| {
            decide_outcome(&TrueOutcome { breach, surrounded }, phase, defending, step, centre, end_on_surround, &ctx)
        };
        let safe = ctx.safe.centre;
        let away = safe + vec2(ctx.safe.radius + 1.0, 0.0);
        assert_eq!(outcome(true, true, Phase::Guiding, 5, 10, safe, true), Some(super::super::Outcome::Breach));
        assert_eq!(outcome(false, true, Phase::Defending, 5, 10, away, true), Some(super::super::Outcome::Surrounded));
        assert_eq!(outcome(false, true, Phase::Guiding, 5, 10, safe, false), Some(super::super::Outcome::Delivered));
        assert_eq!(outcome(false, true, Phase::Defending, 5, 10, safe, false), None, "not yet guiding");
        assert_eq!(outcome(false, true, Phase::Guiding, 5, 10, away, false), None, "not yet in the safe area");
        let limits = (ctx.model.defending_limit, ctx.model.mission_limit);
        assert_eq!(
            outcome(false, false, Phase::Defending, limits.0, 10, away, false),
            Some(super::super::Outcome::Timeout)
        );
        assert_eq!(
            outcome(false, false, Phase::Guiding, 5, limits.1, away, false),
            Some(super::super::Outcome::Timeout)
        );
    }

    #[test]
    fn the_true_swarm_centre_is_the_mean_attacker_position() {
        assert_eq!(swarm_centre(&[]), Vec2::zeros());
        assert_eq!(swarm_centre(&[still(1.0, 2.0), still(3.0, -2.0)]), vec2(2.0, 0.0));
    }
}
