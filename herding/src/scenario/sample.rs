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
    ExplicitStart, GroupStart, HiddenSource, InitKind, InitialState, ObstaclePlacement, SafePlacement, Scenario,
    SwarmArrival, SwarmShape,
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
    // Swarm 0 at ψ, the others each U[separation] further round (pattern-two).
    let blocks = even_blocks(s.attacker_count, st.swarms);
    let mut attackers = place_swarm(s, rng, swarm_centre, psi, blocks[0]);
    let mut swarms = vec![(psi, swarm_centre)];
    for &m in &blocks[1..] {
        let bearing_k = swarms.last().expect("swarm 0").0 + uniform(rng, st.swarm_separation);
        let centre_k = p_p + heading_vector(bearing_k) * uniform(rng, st.swarm_distance);
        attackers.extend(place_swarm(s, rng, centre_k, bearing_k, m));
        swarms.push((bearing_k, centre_k));
    }
    let coin: Real = rng.random();
    let kind = match init.unwrap_or(s.init) {
        InitKind::Mixed if coin < 0.5 => InitKind::Front,
        InitKind::Mixed => InitKind::Behind,
        k => k,
    };
    // The team faces the swarm, or with several swarms at once their mean centre (it splits
    // after); with sequential swarms, the first (the others are not there yet).
    let arrival = st.arrival();
    let (ahead, side, target) = if arrival == SwarmArrival::AtOnce {
        let mean = swarms.iter().map(|(_, c)| *c).sum::<Vec2>() / swarms.len() as Real;
        let b = bearing(mean - p_p);
        (heading_vector(b), heading_vector(b + PI / 2.0), mean)
    } else {
        (ahead, side, swarm_centre)
    };
    let depth: Real = rng.random();
    let along = match kind {
        InitKind::Behind => -uniform_at(st.behind_distance, depth),
        _ => uniform_at(st.front_distance, depth),
    };
    let centroid = p_p + ahead * along + side * uniform(rng, [-st.lateral, st.lateral]);
    let formation = Formation {
        centroid,
        heading: wrap_angle(bearing(target - centroid) + uniform(rng, [-st.heading_jitter, st.heading_jitter])),
        chord: uniform(rng, st.chord),
        opening: uniform(rng, st.opening),
    };
    let defenders = place_defenders(s, rng, &formation, start_swarm_radius(&attackers, &blocks, arrival));
    let safe = place_safe(s, rng, psi);
    let obstacles = s
        .obstacles
        .iter()
        .map(|o| Disk { centre: obstacle_centre(s, rng, &o.placement, psi, swarm_centre, &safe), radius: o.radius })
        .collect();
    let groups = if arrival == SwarmArrival::AtOnce {
        split_team(s, rng, &formation, kind, &defenders, &attackers, &blocks, &swarms)
    } else {
        Vec::new()
    };
    let waves = if arrival == SwarmArrival::OneAfterAnother { later_swarms(&blocks) } else { Vec::new() };
    let state =
        InitialState { formation, defenders, attackers, attacker_params, safe, obstacles, init: kind, groups, waves };
    Attempt { state, swarm_centre }
}

/// `m` attackers about the swarm centre `centre`, attacked from bearing `psi`, as the
/// scenario's [`SwarmShape`] lays them out, at rest.
fn place_swarm(s: &Scenario, rng: &mut impl rand::Rng, centre: Vec2, psi: Real, m: usize) -> Vec<Robot> {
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

/// The attacker indices of every swarm after the first, for swarms of `blocks` attackers
/// laid out in order.
fn later_swarms(blocks: &[usize]) -> Vec<Vec<usize>> {
    let mut first = blocks.first().copied().unwrap_or(0);
    blocks[1..]
        .iter()
        .map(|&m| {
            let wave: Vec<usize> = (first..first + m).collect();
            first += m;
            wave
        })
        .collect()
}

/// The sizes of the teams that decide apart in a mission of `s`: one per sub-group when
/// its swarms come at once (in proportion to the swarms, the sizes the start splits it into), else the
/// whole team (swarms one after the other meet one team).
pub fn deciding_team_sizes(s: &Scenario) -> Vec<usize> {
    if s.start.arrival() == SwarmArrival::AtOnce {
        proportional_sizes(s.defender_count, &even_blocks(s.attacker_count, s.start.swarms))
    } else {
        vec![s.defender_count]
    }
}

/// `total` split into `parts` consecutive blocks as even as can be, the first ones larger.
fn even_blocks(total: usize, parts: usize) -> Vec<usize> {
    (0..parts).map(|k| total / parts + usize::from(k < total % parts)).collect()
}

/// The sub-groups of a team split over several swarms (SPEC.md §11 pattern-two, paper
/// §V-F: "we first divide the defenders into two subgroups according to the spatial
/// distribution of the attackers"): sub-group k has N M_k / M defenders (largest
/// remainder, at least 3), a formation of its own facing swarm k (placed as the team's
/// is, `kind` front or behind, with the team's ζ and β), and its safe area along swarm
/// k's bearing; the defenders go to the sub-groups' slots by one minimum-cost assignment
/// over the whole team, and each sub-group's ring order is its slots' order.
#[allow(clippy::too_many_arguments)]
fn split_team(
    s: &Scenario,
    rng: &mut impl rand::Rng,
    team: &Formation,
    kind: InitKind,
    defenders: &[Robot],
    attackers: &[Robot],
    blocks: &[usize],
    swarms: &[(Real, Vec2)],
) -> Vec<GroupStart> {
    let st = &s.start;
    let p_p = s.protected.centre;
    let sizes = proportional_sizes(defenders.len(), blocks);
    let mut first_attacker = 0;
    let mut plans = Vec::new();
    let mut targets: Vec<Vec2> = Vec::new();
    for (k, (&m, &(psi, centre))) in blocks.iter().zip(swarms).enumerate() {
        let swarm: Vec<usize> = (first_attacker..first_attacker + m).collect();
        first_attacker += m;
        let along = match kind {
            InitKind::Behind => -uniform(rng, st.behind_distance),
            _ => uniform(rng, st.front_distance),
        };
        let centroid = p_p
            + heading_vector(psi) * along
            + heading_vector(psi + PI / 2.0) * uniform(rng, [-st.lateral, st.lateral]);
        let formation = Formation {
            centroid,
            heading: wrap_angle(bearing(centre - centroid) + uniform(rng, [-st.heading_jitter, st.heading_jitter])),
            ..*team
        };
        let own: Vec<Robot> = swarm.iter().map(|&j| attackers[j]).collect();
        let n = sizes[k];
        let deployment =
            deploy(&formation, SwarmEstimate::exact(&own).radius, &s.model.transfer_context(n), &s.model.transfer);
        targets.extend(slots(&deployment, n, s.model.slot_spacing));
        plans.push((swarm, formation, place_safe(s, rng, psi)));
    }
    let cost: Vec<Vec<Real>> =
        targets.iter().map(|t| defenders.iter().map(|d| (t - d.position).norm()).collect()).collect();
    let mut assigned = min_cost_assignment(&cost).into_iter();
    plans
        .into_iter()
        .zip(&sizes)
        .map(|((attackers, formation, safe), &n)| GroupStart {
            defenders: assigned.by_ref().take(n).collect(),
            attackers,
            formation,
            safe,
        })
        .collect()
}

/// Sub-group sizes in proportion to the swarms' `blocks` (largest remainder), each at
/// least 3, summing to `n` (validation guarantees n >= 3 per swarm).
fn proportional_sizes(n: usize, blocks: &[usize]) -> Vec<usize> {
    let m: usize = blocks.iter().sum();
    let mut sizes: Vec<usize> = blocks.iter().map(|&b| (n * b / m).max(3)).collect();
    while sizes.iter().sum::<usize>() > n {
        let largest = (0..sizes.len()).max_by_key(|&k| sizes[k]).expect("a block");
        sizes[largest] -= 1;
    }
    let mut k = 0;
    while sizes.iter().sum::<usize>() < n {
        // The remainders in block order: the larger swarms first.
        let order: Vec<usize> = {
            let mut o: Vec<usize> = (0..blocks.len()).collect();
            o.sort_by_key(|&i| std::cmp::Reverse((n * blocks[i]) % m));
            o
        };
        sizes[order[k % order.len()]] += 1;
        k += 1;
    }
    sizes
}

/// lo + (hi − lo) t.
fn uniform_at([lo, hi]: [Real; 2], t: Real) -> Real {
    lo + (hi - lo).max(0.0) * t
}

/// The swarm radius that the team's start deployment is sized for: the one swarm's; with
/// several swarms at once, the largest of theirs (the team is one formation of a single
/// swarm's size that then splits, not a ring round all swarms together, whose radius would
/// be their distance apart); with sequential swarms, the first's (the others are not
/// there yet).
fn start_swarm_radius(attackers: &[Robot], blocks: &[usize], arrival: SwarmArrival) -> Real {
    let mut first = 0;
    let radii = blocks.iter().map(|&m| {
        let radius = SwarmEstimate::exact(&attackers[first..first + m]).radius;
        first += m;
        radius
    });
    match arrival {
        SwarmArrival::Single => SwarmEstimate::exact(attackers).radius,
        SwarmArrival::AtOnce => radii.fold(0.0, Real::max),
        SwarmArrival::OneAfterAnother => radii.take(1).fold(0.0, Real::max),
    }
}

/// The defenders about their slots of a deployment sized for `swarm_radius`, re-labelled by
/// minimum-cost assignment, at rest.
fn place_defenders(s: &Scenario, rng: &mut impl rand::Rng, formation: &Formation, swarm_radius: Real) -> Vec<Robot> {
    let n = s.defender_count;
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
    // A later swarm (sequential swarms) is not there at the start: the check is the first's.
    let present: Vec<Vec2> =
        (0..attackers.len()).filter(|j| !state.waves.iter().any(|w| w.contains(j))).map(|j| attackers[j]).collect();
    let formation_speed = s.model.action_bounds.centroid_speed.min(s.defender_limits.v_max);
    let apart = |a: &Disk, b: &Disk, gap: Real| (a.centre - b.centre).norm() >= a.radius + b.radius + gap;
    let one_team = state.groups.is_empty();
    if one_team
        && !barrier_can_block(
            state.formation.centroid,
            &s.protected,
            &present,
            formation_speed,
            s.attacker_limits.v_max,
        )
    {
        return false;
    }
    // Split over several swarms, each sub-group must be able to block its own.
    for group in &state.groups {
        let swarm: Vec<Vec2> = group.attackers.iter().map(|&j| attackers[j]).collect();
        let v_a = s.attacker_limits.v_max;
        if !barrier_can_block(group.formation.centroid, &s.protected, &swarm, formation_speed, v_a)
            || !apart(&group.safe, &s.protected, 0.0)
        {
            return false;
        }
    }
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
        groups: Vec::new(),
        waves: Vec::new(),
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
    fn split_starts_give_each_swarm_a_sub_group() {
        let s = scenario("pattern-two");
        let mut rng = ChaCha8Rng::seed_from_u64(23);
        for _ in 0..50 {
            let start = s.sample_start(&mut rng, None, None);
            assert_eq!(start.groups.len(), 2);
            // Every defender in exactly one sub-group of 8; the swarms are the blocks 0-2, 3-5.
            let mut all: Vec<usize> = start.groups.iter().flat_map(|g| g.defenders.clone()).collect();
            all.sort_unstable();
            assert_eq!(all, (0..16).collect::<Vec<_>>());
            assert_eq!(start.groups[0].attackers, vec![0, 1, 2]);
            assert_eq!(start.groups[1].attackers, vec![3, 4, 5]);
            let p_p = s.protected.centre;
            let mut bearings = Vec::new();
            for g in &start.groups {
                assert_eq!(g.defenders.len(), 8);
                let swarm: Vec<Robot> = g.attackers.iter().map(|&j| start.attackers[j]).collect();
                let centre = SwarmEstimate::exact(&swarm).centre;
                let d = (centre - p_p).norm();
                assert!((25.0 - 1.8..=30.0 + 1.8).contains(&d), "swarm at {d}");
                bearings.push(bearing(centre - p_p));
                let toward = bearing(centre - g.formation.centroid);
                assert!(
                    wrap_angle(g.formation.heading - toward).abs() <= s.start.heading_jitter + 0.2,
                    "toward its swarm"
                );
                let safe_off = wrap_angle(bearing(g.safe.centre - p_p) - bearing(centre - p_p)).abs();
                assert!(safe_off < 20f64.to_radians() + 0.1, "its safe area along its bearing: {safe_off}");
                let formation_speed = s.model.action_bounds.centroid_speed.min(s.defender_limits.v_max);
                let positions: Vec<Vec2> = swarm.iter().map(|a| a.position).collect();
                assert!(barrier_can_block(g.formation.centroid, &s.protected, &positions, formation_speed, 2.5));
            }
            let apart = wrap_angle(bearings[1] - bearings[0]).abs();
            assert!((55f64.to_radians()..=125f64.to_radians()).contains(&apart), "swarms {apart} rad apart");
            // Before the split the team is one formation of a single swarm's size: each
            // defender within the jitter box of a slot of the deployment for the larger
            // swarm, not of a ring round both swarms (whose radius is their distance apart).
            let radius = |j: std::ops::Range<usize>| SwarmEstimate::exact(&start.attackers[j]).radius;
            let largest = radius(0..3).max(radius(3..6));
            let context = s.model.transfer_context(16);
            let team_slots =
                slots(&deploy(&start.formation, largest, &context, &s.model.transfer), 16, s.model.slot_spacing);
            for d in &start.defenders {
                let near = |t: &Vec2| (d.position - t).abs().max() <= s.start.slot_jitter + 1e-9;
                assert!(team_slots.iter().any(near), "a defender away from the team's slots");
            }
            assert!(SwarmEstimate::exact(&start.attackers).radius > 2.0 * largest, "both swarms span more than one");
        }
        assert_eq!(proportional_sizes(16, &[3, 3]), vec![8, 8]);
        assert_eq!(proportional_sizes(12, &[4, 2]), vec![8, 4]);
        assert_eq!(proportional_sizes(9, &[4, 1]), vec![6, 3], "at least 3 each");
        assert_eq!(even_blocks(7, 2), vec![4, 3]);
    }

    #[test]
    fn the_teams_that_decide_apart_are_the_sub_groups_of_a_split_start() {
        let two = scenario("pattern-two");
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let start = two.sample_start(&mut rng, None, None);
        let drawn: Vec<usize> = start.groups.iter().map(|g| g.defenders.len()).collect();
        assert_eq!(deciding_team_sizes(&two), drawn);
        assert_eq!(deciding_team_sizes(&two), vec![8, 8]);
        // Swarms one after the other meet the whole team; one swarm too.
        assert_eq!(deciding_team_sizes(&scenario("pattern-seq")), vec![12]);
        assert_eq!(deciding_team_sizes(&scenario("scale-30v15")), vec![30]);
    }

    #[test]
    fn sampled_starts_lie_in_the_spec_ranges_and_pass_the_kinematic_check() {
        for name in Scenario::builtin_names() {
            let s = scenario(name);
            if s.start.swarms > 1 {
                continue; // split_starts_give_each_swarm_a_sub_group below
            }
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
