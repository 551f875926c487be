//! Sampling a start (SPEC.md §11 train) and the kinematic check every start must pass.
//!
//! One attempt draws, in this order: the attack bearing ψ; the swarm centre
//! c = p_p + U[25, 30] e(ψ); each attacker uniform in the axis-aligned square of side
//! `swarm_square_side` about c, at rest; a coin for "mixed"; p_c = p_p + a e(ψ) + l e(ψ + π/2)
//! with a = U[3, 8] (front) or −U[3, 6] (behind) and l = U[−3, 3]; φ = bearing(p_c → c) ± 10°;
//! ζ = U[1, 2]; β = U[0.45, 0.6] π; the defenders uniform in ±1.5 m boxes about their slots
//! (each redrawn while closer than `defender_separation` to an earlier one), re-labelled
//! to the slots by minimum-cost assignment; the safe area at U[30, 40] m along ψ ± 20°; the
//! obstacles. Every attempt draws the same values whatever `init` is, so a seed gives front
//! and behind starts that share the swarm. An attempt that fails the kinematic check
//! ([`barrier_can_block`]) or the placement rules (obstacles clear of robots and areas) is
//! redrawn, at most `max_attempts` times (the last attempt is returned if none passes).

use std::f64::consts::PI;

use super::assignment::min_cost_assignment;
use super::{
    ExplicitStart, HiddenSource, InitKind, InitialState, ObstaclePlacement, SafePlacement, Scenario, SwarmShape,
};
use crate::attackers::AttackerParams;
use crate::dynamics::Robot;
use crate::formation::Formation;
use crate::formation::slots::slots;
use crate::formation::transfer::deploy;
use crate::geometry::Disk;
use crate::math::{Real, Vec2, bearing, heading_vector, unit, vec2, wrap_angle};
use crate::sensing::SwarmEstimate;

/// Robots start at least this far outside every obstacle, m.
const ROBOT_CLEARANCE: Real = 0.5;
/// Redraws of one defender's jitter before keeping a close one.
const SEPARATION_TRIES: usize = 100;

/// The kinematic check of SPEC.md §11: can a barrier stand in front of p_p before the
/// nearest attacker, at full speed, reaches ρ_p?
///
/// ```text
/// a*       = the attacker nearest p_p;   t_attack = max(|a* − p_p| − ρ_p, 0) / v_a
/// b        = p_p + ρ_p unit(a* − p_p)    (the point of the protected disk facing a*)
/// t_block  = |b − p_c| / v_c             (the formation moving at its bound v_c)
/// passes  ⇔ t_block <= t_attack
/// ```
/// A necessary condition, deliberately simple: the attackers are taken at full speed from
/// the first instant (pessimistic for the defenders) and the barrier as the centroid reaching
/// b (optimistic: it ignores the chain's shape). No attackers: passes.
///
/// ```
/// use herding::geometry::Disk;
/// use herding::math::vec2;
/// use herding::scenario::barrier_can_block;
/// let protected = Disk { centre: vec2(0.0, 0.0), radius: 2.0 };
/// // The attacker needs (27 − 2)/2.5 = 10 s; the formation (6 + 2)/1.5 = 5.3 s.
/// assert!(barrier_can_block(vec2(-6.0, 0.0), &protected, &[vec2(27.0, 0.0)], 1.5, 2.5));
/// ```
pub fn barrier_can_block(
    centroid: Vec2,
    protected: &Disk,
    attackers: &[Vec2],
    formation_speed: Real,
    attacker_speed: Real,
) -> bool {
    let Some(nearest) = attackers
        .iter()
        .copied()
        .min_by(|a, b| (a - protected.centre).norm_squared().total_cmp(&(b - protected.centre).norm_squared()))
    else {
        return true;
    };
    let to_attacker = nearest - protected.centre;
    let attack_time = (to_attacker.norm() - protected.radius).max(0.0) / attacker_speed;
    let block_point = protected.centre + unit(to_attacker) * protected.radius;
    let block_time = (block_point - centroid).norm() / formation_speed;
    block_time <= attack_time
}

/// A uniform draw in [lo, hi] that consumes exactly one random value; lo when hi <= lo.
fn uniform(rng: &mut impl rand::Rng, [lo, hi]: [Real; 2]) -> Real {
    let t: Real = rng.random();
    if hi > lo { lo + (hi - lo) * t } else { lo }
}

/// One attempt, with what the checks need besides the state.
struct Attempt {
    state: InitialState,
    /// The centre of the swarm's square, m.
    swarm_centre: Vec2,
}

/// [`Scenario::sample_start`].
pub(super) fn sample_start(
    s: &Scenario,
    rng: &mut impl rand::Rng,
    init: Option<InitKind>,
    hidden: Option<HiddenSource>,
) -> InitialState {
    let attacker_params = match hidden.unwrap_or(s.hidden) {
        HiddenSource::Fixed => s.fixed_params,
        HiddenSource::Drawn => s.hidden_ranges.sample(rng),
    };
    if let Some(explicit) = &s.explicit {
        return explicit_start(s, explicit, attacker_params, rng).state;
    }
    let mut attempts = 0;
    loop {
        let attempt = draw(s, rng, init, attacker_params);
        attempts += 1;
        if acceptable(s, &attempt) || attempts >= s.start.max_attempts {
            return attempt.state;
        }
    }
}

/// One draw of every random part of a start.
fn draw(s: &Scenario, rng: &mut impl rand::Rng, init: Option<InitKind>, attacker_params: AttackerParams) -> Attempt {
    let st = &s.start;
    let p_p = s.protected.centre;
    let psi = uniform(rng, st.bearing);
    let (ahead, side) = (heading_vector(psi), heading_vector(psi + PI / 2.0));
    let swarm_centre = p_p + ahead * uniform(rng, st.swarm_distance);
    let attackers = place_swarm(s, rng, swarm_centre, psi);
    let coin: Real = rng.random();
    let kind = match init.unwrap_or(s.init) {
        InitKind::Mixed if coin < 0.5 => InitKind::Front,
        InitKind::Mixed => InitKind::Behind,
        k => k,
    };
    let depth: Real = rng.random();
    let along = match kind {
        InitKind::Behind => -uniform_at(st.behind_distance, depth),
        _ => uniform_at(st.front_distance, depth),
    };
    let centroid = p_p + ahead * along + side * uniform(rng, [-st.lateral, st.lateral]);
    let formation = Formation {
        centroid,
        heading: wrap_angle(bearing(swarm_centre - centroid) + uniform(rng, [-st.heading_jitter, st.heading_jitter])),
        chord: uniform(rng, st.chord),
        opening: uniform(rng, st.opening),
    };
    let defenders = place_defenders(s, rng, &formation, &attackers);
    let safe = place_safe(s, rng, psi);
    let obstacles = s
        .obstacles
        .iter()
        .map(|o| Disk { centre: obstacle_centre(s, rng, &o.placement, psi, swarm_centre, &safe), radius: o.radius })
        .collect();
    let state = InitialState { formation, defenders, attackers, attacker_params, safe, obstacles, init: kind };
    Attempt { state, swarm_centre }
}

/// The attackers about the swarm centre `centre`, attacked from bearing `psi`, as the
/// scenario's [`SwarmShape`] lays them out, at rest.
fn place_swarm(s: &Scenario, rng: &mut impl rand::Rng, centre: Vec2, psi: Real) -> Vec<Robot> {
    let m = s.attacker_count;
    match s.start.swarm_shape {
        SwarmShape::Square => {
            let half = s.start.swarm_square_side / 2.0;
            (0..m)
                .map(|_| {
                    let x = uniform(rng, [-half, half]);
                    let y = uniform(rng, [-half, half]);
                    Robot::at_rest(centre + vec2(x, y))
                })
                .collect()
        }
        SwarmShape::Vee { spacing, half_angle, jitter } => {
            // Attacker 0 at the apex; then left arm, right arm, left, ... one spacing further each pair.
            let offsets: Vec<Vec2> = (0..m)
                .map(|j| {
                    if j == 0 {
                        return Vec2::zeros();
                    }
                    let side = if j % 2 == 1 { 1.0 } else { -1.0 };
                    let rank = j.div_ceil(2) as Real;
                    heading_vector(psi + side * half_angle) * (rank * spacing)
                })
                .collect();
            let mean = offsets.iter().sum::<Vec2>() / m as Real;
            offsets
                .iter()
                .map(|&q| {
                    let x = uniform(rng, [-jitter, jitter]);
                    let y = uniform(rng, [-jitter, jitter]);
                    Robot::at_rest(centre + q - mean + vec2(x, y))
                })
                .collect()
        }
    }
}

/// lo + (hi − lo) t.
fn uniform_at([lo, hi]: [Real; 2], t: Real) -> Real {
    lo + (hi - lo).max(0.0) * t
}

/// The defenders about their slots, re-labelled by minimum-cost assignment, at rest.
fn place_defenders(s: &Scenario, rng: &mut impl rand::Rng, formation: &Formation, attackers: &[Robot]) -> Vec<Robot> {
    let n = s.defender_count;
    let swarm_radius = SwarmEstimate::exact(attackers).radius;
    let deployment = deploy(formation, swarm_radius, &s.model.transfer_context(n), &s.model.transfer);
    let targets = slots(&deployment, n, s.model.slot_spacing);
    let jitter = s.start.slot_jitter;
    let separation = s.start.defender_separation;
    let mut points: Vec<Vec2> = Vec::with_capacity(n);
    for slot in &targets {
        let mut point = *slot;
        for _ in 0..SEPARATION_TRIES {
            point = slot + vec2(uniform(rng, [-jitter, jitter]), uniform(rng, [-jitter, jitter]));
            if points.iter().all(|q| (q - point).norm() >= separation) {
                break;
            }
        }
        points.push(point);
    }
    let cost: Vec<Vec<Real>> = targets.iter().map(|t| points.iter().map(|p| (t - p).norm()).collect()).collect();
    min_cost_assignment(&cost).into_iter().map(|k| Robot::at_rest(points[k])).collect()
}

/// The safe area for attack bearing `psi`.
fn place_safe(s: &Scenario, rng: &mut impl rand::Rng, psi: Real) -> Disk {
    match s.safe {
        SafePlacement::Fixed(disk) => disk,
        SafePlacement::AlongBearing { distance, bearing_spread, radius } => {
            let d = uniform(rng, distance);
            let b = psi + uniform(rng, [-bearing_spread, bearing_spread]);
            Disk { centre: s.protected.centre + heading_vector(b) * d, radius }
        }
    }
}

fn obstacle_centre(
    s: &Scenario,
    rng: &mut impl rand::Rng,
    placement: &ObstaclePlacement,
    psi: Real,
    swarm_centre: Vec2,
    safe: &Disk,
) -> Vec2 {
    match *placement {
        ObstaclePlacement::World(centre) => centre,
        ObstaclePlacement::AttackFrame { along, across } => {
            s.protected.centre + heading_vector(psi) * along + heading_vector(psi + PI / 2.0) * across
        }
        ObstaclePlacement::BetweenSwarmAndSafe { fraction, .. } => {
            swarm_centre + (safe.centre - swarm_centre) * uniform(rng, fraction)
        }
    }
}

/// The kinematic check and the placement rules.
fn acceptable(s: &Scenario, attempt: &Attempt) -> bool {
    let state = &attempt.state;
    let attackers: Vec<Vec2> = state.attackers.iter().map(|a| a.position).collect();
    let formation_speed = s.model.action_bounds.centroid_speed.min(s.defender_limits.v_max);
    if !barrier_can_block(state.formation.centroid, &s.protected, &attackers, formation_speed, s.attacker_limits.v_max)
    {
        return false;
    }
    let apart = |a: &Disk, b: &Disk, gap: Real| (a.centre - b.centre).norm() >= a.radius + b.radius + gap;
    if !apart(&state.safe, &s.protected, 0.0) {
        return false;
    }
    let swarm_disk = Disk { centre: attempt.swarm_centre, radius: s.start.swarm_square_side / 2f64.sqrt() };
    state.obstacles.iter().zip(&s.obstacles).all(|(obstacle, spec)| {
        let clear_of_robots = state
            .defenders
            .iter()
            .chain(&state.attackers)
            .all(|r| (r.position - obstacle.centre).norm() >= obstacle.radius + ROBOT_CLEARANCE);
        let clearance = match spec.placement {
            ObstaclePlacement::BetweenSwarmAndSafe { clearance, .. } => clearance,
            _ => 0.0,
        };
        clear_of_robots
            && apart(obstacle, &s.protected, 0.0)
            && apart(obstacle, &state.safe, clearance)
            && (clearance == 0.0 || apart(obstacle, &swarm_disk, clearance))
    })
}

/// The explicit start, with its safe area and obstacles placed for the swarm's bearing.
fn explicit_start(
    s: &Scenario,
    e: &ExplicitStart,
    attacker_params: AttackerParams,
    rng: &mut impl rand::Rng,
) -> Attempt {
    let swarm_centre = SwarmEstimate::exact(&e.attackers).centre;
    let psi = bearing(swarm_centre - s.protected.centre);
    let safe = place_safe(s, rng, psi);
    let obstacles = s
        .obstacles
        .iter()
        .map(|o| Disk { centre: obstacle_centre(s, rng, &o.placement, psi, swarm_centre, &safe), radius: o.radius })
        .collect();
    let facing = (e.formation.centroid - s.protected.centre).dot(&(swarm_centre - s.protected.centre));
    let init = if facing >= 0.0 { InitKind::Front } else { InitKind::Behind };
    let state = InitialState {
        formation: e.formation,
        defenders: e.defenders.clone(),
        attackers: e.attackers.clone(),
        attacker_params,
        safe,
        obstacles,
        init,
    };
    Attempt { state, swarm_centre }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    use super::*;

    const PROTECTED: Disk = Disk { centre: Vec2::new(0.0, 0.0), radius: 2.0 };

    #[test]
    fn kinematic_check_compares_block_and_attack_times() {
        // Attacker 27 m out: (27 − 2)/2.5 = 10 s. Block point (2, 0).
        let attackers = [vec2(27.0, 0.0), vec2(40.0, 5.0)];
        // From (−12, 0): 14/1.5 = 9.33 s <= 10 s.
        assert!(barrier_can_block(vec2(-12.0, 0.0), &PROTECTED, &attackers, 1.5, 2.5));
        // From (−14, 0): 16/1.5 = 10.67 s > 10 s.
        assert!(!barrier_can_block(vec2(-14.0, 0.0), &PROTECTED, &attackers, 1.5, 2.5));
        // The nearest attacker decides, not the first.
        let near_second = [vec2(40.0, 0.0), vec2(0.0, 12.0)];
        // (12 − 2)/2.5 = 4 s; from (0, −5) the block point (0, 2) is 7 m away: 4.67 s.
        assert!(!barrier_can_block(vec2(0.0, -5.0), &PROTECTED, &near_second, 1.5, 2.5));
        assert!(barrier_can_block(vec2(0.0, -3.0), &PROTECTED, &near_second, 1.5, 2.5));
        assert!(barrier_can_block(vec2(100.0, 0.0), &PROTECTED, &[], 1.5, 2.5));
    }

    fn scenario(name: &str) -> Scenario {
        Scenario::builtin(name).unwrap()
    }

    #[test]
    fn sampling_is_deterministic_per_seed() {
        let s = scenario("train");
        let a = s.sample_start(&mut ChaCha8Rng::seed_from_u64(42), None, None);
        let b = s.sample_start(&mut ChaCha8Rng::seed_from_u64(42), None, None);
        let c = s.sample_start(&mut ChaCha8Rng::seed_from_u64(43), None, None);
        assert_eq!(a, b);
        assert_ne!(a, c);
    }

    #[test]
    fn front_and_behind_from_one_seed_share_the_swarm() {
        let s = scenario("train");
        let front = s.sample_start(&mut ChaCha8Rng::seed_from_u64(5), Some(InitKind::Front), None);
        let behind = s.sample_start(&mut ChaCha8Rng::seed_from_u64(5), Some(InitKind::Behind), None);
        assert_eq!((front.init, behind.init), (InitKind::Front, InitKind::Behind));
        assert_eq!(front.attackers, behind.attackers);
        assert_eq!(front.attacker_params, behind.attacker_params);
    }

    #[test]
    fn hidden_source_override_selects_the_fixed_set() {
        let s = scenario("train");
        let start = s.sample_start(&mut ChaCha8Rng::seed_from_u64(1), None, Some(HiddenSource::Fixed));
        assert_eq!(start.attacker_params, AttackerParams::fixed());
        let drawn = s.sample_start(&mut ChaCha8Rng::seed_from_u64(1), None, None);
        assert_ne!(drawn.attacker_params, AttackerParams::fixed());
    }

    /// Checks one sampled start against the SPEC.md §11 ranges and the kinematic check.
    fn check_start(s: &Scenario, start: &InitialState) {
        let st = &s.start;
        let p_p = s.protected.centre;
        let n = s.defender_count;
        assert_eq!((start.defenders.len(), start.attackers.len()), (n, s.attacker_count));
        // Swarm: a square of the given side; its centre U[25, 30] m out.
        let xs = start.attackers.iter().map(|a| a.position.x);
        let ys = start.attackers.iter().map(|a| a.position.y);
        let span = |v: Vec<Real>| {
            v.iter().cloned().fold(Real::NEG_INFINITY, Real::max) - v.iter().cloned().fold(Real::INFINITY, Real::min)
        };
        let side = st.swarm_square_side;
        if st.swarm_shape == SwarmShape::Square {
            assert!(span(xs.collect()) <= side + 1e-9 && span(ys.collect()) <= side + 1e-9);
        }
        assert!(start.attackers.iter().all(|a| a.velocity == Vec2::zeros()));
        let mean = SwarmEstimate::exact(&start.attackers).centre;
        let half_diagonal = side / 2f64.sqrt();
        let d = (mean - p_p).norm();
        assert!(d >= st.swarm_distance[0] - half_diagonal && d <= st.swarm_distance[1] + half_diagonal, "swarm at {d}");
        // Formation: p_c in front or behind, φ toward the swarm ± 10°, ζ and β in range.
        let f = &start.formation;
        let ahead = unit(mean - p_p);
        let along = (f.centroid - p_p).dot(&ahead);
        let across = (f.centroid - p_p).perp(&ahead).abs();
        let slack = half_diagonal; // the bearing is the square's centre's, not the mean's
        match start.init {
            InitKind::Front => {
                assert!(along >= st.front_distance[0] - slack && along <= st.front_distance[1] + slack, "along {along}")
            }
            InitKind::Behind => assert!(
                -along >= st.behind_distance[0] - slack && -along <= st.behind_distance[1] + slack,
                "along {along}"
            ),
            InitKind::Mixed => panic!("a drawn start is never mixed"),
        }
        assert!(across <= st.lateral + slack, "across {across}");
        let toward = bearing(mean - f.centroid);
        assert!(wrap_angle(f.heading - toward).abs() <= st.heading_jitter + 0.2, "heading");
        assert!(f.chord >= st.chord[0] && f.chord <= st.chord[1]);
        assert!(f.opening >= st.opening[0] && f.opening <= st.opening[1]);
        // Defenders: at rest, each within the jitter box of some slot, labels of minimum cost.
        let deployment =
            deploy(f, SwarmEstimate::exact(&start.attackers).radius, &s.model.transfer_context(n), &s.model.transfer);
        let targets = slots(&deployment, n, s.model.slot_spacing);
        let within = |p: Vec2, q: Vec2| (p - q).abs().max() <= st.slot_jitter + 1e-9;
        for d in &start.defenders {
            assert_eq!(d.velocity, Vec2::zeros());
            assert!(targets.iter().any(|t| within(d.position, *t)), "defender far from every slot");
        }
        let labelled: Real = start.defenders.iter().zip(&targets).map(|(d, t)| (d.position - t).norm()).sum();
        for i in 0..n {
            for j in i + 1..n {
                // No swap of two labels lowers the cost.
                let (a, b) = (start.defenders[i].position, start.defenders[j].position);
                let now = (a - targets[i]).norm() + (b - targets[j]).norm();
                let swapped = (a - targets[j]).norm() + (b - targets[i]).norm();
                assert!(now <= swapped + 1e-9, "labels {i}, {j} (total {labelled})");
            }
        }
        // Safe area U[30, 40] m out, within 20° of the attack bearing.
        if let SafePlacement::AlongBearing { distance, bearing_spread, .. } = s.safe {
            let r = (start.safe.centre - p_p).norm();
            assert!(r >= distance[0] - 1e-9 && r <= distance[1] + 1e-9);
            let off = wrap_angle(bearing(start.safe.centre - p_p) - bearing(mean - p_p)).abs();
            assert!(off <= bearing_spread + (half_diagonal / d).asin() + 1e-9, "safe bearing off by {off}");
        }
        // Obstacles clear of every robot and of both areas.
        for o in &start.obstacles {
            assert!(
                start
                    .defenders
                    .iter()
                    .chain(&start.attackers)
                    .all(|r| (r.position - o.centre).norm() >= o.radius + ROBOT_CLEARANCE)
            );
            assert!((o.centre - start.safe.centre).norm() >= o.radius + start.safe.radius);
            assert!((o.centre - p_p).norm() >= o.radius + s.protected.radius);
        }
        // The kinematic check.
        let positions: Vec<Vec2> = start.attackers.iter().map(|a| a.position).collect();
        let speed = s.model.action_bounds.centroid_speed.min(s.defender_limits.v_max);
        assert!(barrier_can_block(f.centroid, &s.protected, &positions, speed, s.attacker_limits.v_max));
    }

    #[test]
    fn sampled_starts_lie_in_the_spec_ranges_and_pass_the_kinematic_check() {
        for name in Scenario::builtin_names() {
            let s = scenario(name);
            let mut rng = ChaCha8Rng::seed_from_u64(17);
            let mut kinds = [0, 0];
            for _ in 0..100 {
                let start = s.sample_start(&mut rng, None, None);
                kinds[(start.init == InitKind::Behind) as usize] += 1;
                check_start(&s, &start);
            }
            if s.init == InitKind::Mixed {
                assert!(kinds[0] > 25 && kinds[1] > 25, "{name}: front/behind {kinds:?}");
            }
        }
    }

    #[test]
    fn slow_formations_are_redrawn_until_they_can_block() {
        // At 0.5 m/s many front starts lose the race; the sampler must skip them.
        let bounds =
            "model.action_bounds={ centroid_speed = 0.5, heading_rate = 0.25, chord_rate = 0.4, opening_rate = 0.6 }";
        let s = Scenario::builtin_with("train", &[bounds.into(), "start.init=front".into()]).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let rejected = (0..200)
            .filter(|_| {
                let attempt = draw(&s, &mut rng, None, AttackerParams::fixed());
                let positions: Vec<Vec2> = attempt.state.attackers.iter().map(|a| a.position).collect();
                !barrier_can_block(attempt.state.formation.centroid, &s.protected, &positions, 0.5, 2.5)
            })
            .count();
        assert!(rejected > 20, "only {rejected} of 200 raw draws fail");
        for _ in 0..100 {
            check_start(&s, &s.sample_start(&mut rng, None, None));
        }
    }

    #[test]
    fn obstacle_between_swarm_and_safe_area_is_clear_of_both() {
        let s = scenario("compare-c2");
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..100 {
            let start = s.sample_start(&mut rng, None, None);
            assert_eq!(start.obstacles.len(), 1);
            let o = start.obstacles[0];
            let mean = SwarmEstimate::exact(&start.attackers).centre;
            let (to_safe, to_obstacle) = (start.safe.centre - mean, o.centre - mean);
            // Between: in front of the swarm toward the safe area, near that segment.
            assert!(to_obstacle.dot(&to_safe) > 0.0 && to_obstacle.norm() < to_safe.norm());
            assert!(to_obstacle.perp(&unit(to_safe)).abs() < s.start.swarm_square_side);
            assert!((o.centre - start.safe.centre).norm() >= o.radius + start.safe.radius + 1.0 - 1e-9);
            assert!(start.attackers.iter().all(|a| (a.position - o.centre).norm() >= o.radius + 1.0));
        }
    }
}
