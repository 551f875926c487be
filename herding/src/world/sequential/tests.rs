use super::*;
use crate::formation::Deployment;
use crate::formation::slots::slots;
use crate::math::wrap_angle;
use crate::scripted::ScriptedStrategy;
use crate::world::{PerfectLinks, START_STREAM, mission_rng};

/// The widest angle, seen from `centre`, between two consecutive slots: the way out.
fn widest_gap(points: &[Vec2], centre: Vec2) -> Real {
    let mut bearings: Vec<Real> = points.iter().map(|p| bearing(p - centre)).collect();
    bearings.sort_by(Real::total_cmp);
    let wrap = bearings[0] + 2.0 * PI - bearings[bearings.len() - 1];
    bearings.windows(2).map(|w| w[1] - w[0]).fold(wrap, Real::max)
}

#[test]
fn a_gap_of_a_third_of_pi_keeps_the_swarm_a_chain_of_a_third_of_pi_lets_it_go() {
    // SPEC.md §11 says the team "re-opens to beta = pi/3"; β is the chain's central angle
    // (SPEC.md §5). Read so, 12 defenders would span a sixth of a circle and leave the
    // swarm at the chain's centroid a way out of 160 degrees. Read as the
    // paper's "opening adjusted to π/3" (a gap of π/3), the chain spans 2π − π/3 and
    // the widest way out is the gap, facing the swarm met.
    let (n, spacing) = (12, 0.0);
    let toward = Vec2::new(20.0, 0.0);
    let gap = Reopening { toward, meet: toward, gap: REOPENED_GAP, speed: 2.0, min_chord: 0.0 };
    let deployment = |opening: Real| Deployment { centroid: Vec2::zeros(), heading: 0.0, chord: 1.5, opening };
    let as_gap = slots(&deployment(gap.chain_angle()), n, spacing);
    let as_chain = slots(&deployment(PI / 3.0), n, spacing);
    let held = centre_of(&as_gap.iter().map(|&p| Robot::at_rest(p)).collect::<Vec<_>>());
    assert!(widest_gap(&as_gap, held) < PI / 2.0, "{}", widest_gap(&as_gap, held));
    let way_out = widest_gap(&as_chain, Vec2::zeros());
    assert!(way_out > 0.8 * PI && way_out > 2.0 * widest_gap(&as_gap, held), "{way_out}");
    // The gap faces the swarm met: the chain's ends lie either side of the heading.
    let ends = [as_gap[0], as_gap[n - 1]];
    for end in ends {
        assert!(wrap_angle(bearing(end)).abs() < PI / 2.0, "{end:?}");
    }
}

#[test]
fn a_reopened_guiding_deployment_faces_the_swarm_met_with_the_gap() {
    let scenario = Scenario::builtin("pattern-seq").unwrap();
    let theta = Formation { centroid: Vec2::new(1.0, 2.0), heading: 2.5, chord: 1.5, opening: PI };
    let toward = Vec2::new(21.0, 2.0);
    let frozen = stages::GuidingShape {
        swarm_radius: 1.0,
        reopened: Some(Reopening { toward, meet: toward, gap: REOPENED_GAP, speed: 2.0, min_chord: 0.0 }),
    };
    let d = stages::deployment_of(&theta, 1.0, Some(&frozen), 12, &scenario.model);
    assert!((d.opening - (2.0 * PI - PI / 3.0)).abs() < 1e-12);
    assert!(d.heading.abs() < 1e-12, "φ points at the swarm met: {}", d.heading);
    let closed = stages::deployment_of(&theta, 1.0, Some(&stages::GuidingShape::frozen(1.0)), 12, &scenario.model);
    assert!((closed.heading - 2.5).abs() < 1e-12, "no re-opening: θ's own heading");
    // The re-opened chain's chord is raised to the re-opening's floor, never above the
    // barrier threshold; the floor does not act on a closed guiding loop.
    assert!(closed.chord < REOPENED_MIN_CHORD, "{}", closed.chord);
    let with_floor = |min_chord: Real| {
        let reopened = Some(Reopening { toward, meet: toward, gap: REOPENED_GAP, speed: 2.0, min_chord });
        stages::deployment_of(
            &theta,
            1.0,
            Some(&stages::GuidingShape { swarm_radius: 1.0, reopened }),
            12,
            &scenario.model,
        )
    };
    assert_eq!(with_floor(REOPENED_MIN_CHORD).chord, REOPENED_MIN_CHORD);
    assert_eq!(with_floor(0.0).chord, closed.chord);
    let threshold = scenario.model.barrier_coefficient * scenario.model.barrier_threshold;
    assert_eq!(with_floor(10.0).chord, threshold, "at most λ_str r_str");
}

#[test]
fn pattern_seq_starts_the_team_against_the_first_swarm_only() {
    let scenario = Scenario::builtin("pattern-seq").unwrap();
    let start = scenario.sample_start(&mut mission_rng(0, START_STREAM), None, None);
    assert_eq!(start.waves, vec![vec![3, 4, 5]], "6 attackers as two swarms of 3, the second later");
    assert!(start.groups.is_empty(), "one team, no sub-groups");
    let world = SequentialWorld::new(&scenario, &start, 0, WorldOptions::default());
    assert_eq!((world.world.defenders.len(), world.world.attackers.len()), (12, 3));
    assert_eq!(world.waiting.len(), 1);
}

#[test]
fn a_later_swarm_appears_after_the_delay_is_met_by_the_reopened_loop_and_merges() {
    // pattern-seq as shipped: the second swarm appears when the first is delivered (before
    // the delay is up), pushed out to pass the kinematic check, and the loop meets it.
    let scenario = Scenario::builtin("pattern-seq").unwrap();
    let delay_steps = (scenario.start.swarm_delay.unwrap() / scenario.model.dt).round() as u32;
    let seed = 23;
    let start = scenario.sample_start(&mut mission_rng(seed, START_STREAM), None, None);
    let mut world = SequentialWorld::new(&scenario, &start, seed, WorldOptions::default());
    assert_eq!((world.world.defenders.len(), world.world.attackers.len()), (12, 3));
    let mut strategy = ScriptedStrategy::default();
    strategy.reset(&world.world.context);
    let (mut appeared, mut reopened, mut merged, mut surrounded) = (None, false, None, None);
    while world.outcome.is_none() && world.step_count() < 3000 {
        world.step(&mut strategy, &mut PerfectLinks);
        if appeared.is_none() {
            if let Some(a) = &world.arriving {
                appeared = Some(a.appeared_at);
                assert_eq!(Some(a.appeared_at), surrounded.map(|s| s + delay_steps), "delay after surround");
            } else {
                assert_eq!(world.world.attackers.len(), 3, "the second swarm is not there before it appears");
                let bounds = world.world.context.model.action_bounds;
                assert_eq!(bounds, scenario.model.action_bounds, "the scene's bounds before a merge");
                surrounded = world.surrounded_at;
            }
        }
        reopened |= world.world.tracker().held;
        if merged.is_none() && world.merges == 1 {
            merged = Some(world.step_count());
            assert_eq!(world.world.attackers.len(), 6, "one World against both swarms");
            assert_eq!(world.world.tracker().phase, Phase::Defending, "the strategy decides for the merged swarm");
            let (bounds, scene) = (world.world.context.model.action_bounds, scenario.model.action_bounds);
            assert_eq!(bounds.chord_rate, MERGED_CHORD_RATE, "the merged formation's chord changes slower");
            assert!(MERGED_CHORD_RATE < scene.chord_rate);
            assert_eq!((bounds.centroid_speed, bounds.heading_rate), (scene.centroid_speed, scene.heading_rate));
            assert_eq!(bounds.opening_rate, scene.opening_rate);
            assert!(world.arriving.is_none() && world.waiting.is_empty());
            // The step of the merge keeps its record: both swarms, the step it was.
            let record = world.combined_record().expect("the merge step's record");
            assert_eq!((record.step, record.attackers.len()), (world.step_count(), 6));
        }
    }
    assert!(appeared.is_some(), "the second swarm appeared");
    assert!(reopened, "the loop re-opened toward it");
    assert!(merged.is_some(), "and it merged (outcome {:?})", world.outcome);
    assert_eq!(world.world.step, world.step_count());
    let all = world.combined_record().unwrap();
    assert_eq!(all.attackers.len(), 6);
}

#[test]
fn the_loop_meets_a_later_swarm_on_its_bearing_in_front_of_p_p_at_full_speed() {
    let protected = Disk { centre: Vec2::new(1.0, -2.0), radius: 2.0 };
    let swarm = Vec2::new(31.0, 38.0);
    let meet = intercept_point(swarm, &protected, INTERCEPT_DISTANCE);
    assert!(((meet - protected.centre).norm() - INTERCEPT_DISTANCE).abs() < 1e-12, "{meet:?}");
    assert!((bearing(meet - protected.centre) - bearing(swarm - protected.centre)).abs() < 1e-12, "on its bearing");
    // The guiding loop goes there, while it is re-opened toward the swarm, at the slower
    // side's full speed; otherwise to the safe area at v_g.
    let scenario = Scenario::builtin("pattern-seq").unwrap();
    let start = scenario.sample_start(&mut mission_rng(0, START_STREAM), None, None);
    let world = SequentialWorld::new(&scenario, &start, 0, WorldOptions::default());
    let reopening = world.reopening_toward(swarm);
    let ctx = &world.world.context;
    assert_eq!(reopening.meet, intercept_point(swarm, &ctx.protected, INTERCEPT_DISTANCE));
    let full = ctx.attacker_limits.v_max.min(ctx.defender_limits.v_max);
    let shape = |reopened| stages::GuidingShape { swarm_radius: 1.0, reopened };
    let (to, speed) = stages::guiding_target(Some(&shape(Some(reopening))), ctx);
    assert_eq!((to.centre, speed), (reopening.meet, full));
    let (to, speed) = stages::guiding_target(Some(&shape(None)), ctx);
    assert_eq!((to.centre, speed), (ctx.safe.centre, ctx.model.guiding.speed_factor * full));
    assert!(speed < full, "SPEC.md §12's v_g is slower: {speed}");
}

#[test]
fn the_team_renumbers_its_chain_to_reopen_toward_a_later_swarm_where_it_stands() {
    // pattern-seq, the policy's stand-in: run until the loop re-opens toward the second
    // swarm. The renumbered chain's re-opened slots are near the defenders (none crosses
    // the ring), while SPEC.md §5's numbering would turn the loop to face the gap.
    let scenario = Scenario::builtin("pattern-seq").unwrap();
    let seed = 5;
    let start = scenario.sample_start(&mut mission_rng(seed, START_STREAM), None, None);
    let mut world = SequentialWorld::new(&scenario, &start, seed, WorldOptions::default());
    let mut strategy = ScriptedStrategy::default();
    strategy.reset(&world.world.context);
    while world.outcome.is_none() && !world.world.tracker().held && world.step_count() < 3000 {
        world.step(&mut strategy, &mut PerfectLinks);
    }
    assert!(world.world.tracker().held, "the loop re-opened (outcome {:?})", world.outcome);
    let w = &world.world;
    let n = w.defenders.len();
    let stage = &w.defender_stages[0];
    let shape = stage.guiding.expect("guiding");
    let deployment = stages::deployment_of(&stage.theta, shape.swarm_radius, Some(&shape), n, &w.context.model);
    let displacement = |first: usize| {
        let frame = SlotFrame::of(&deployment, n, w.context.model.slot_spacing).with_chain_start(first);
        w.defenders.iter().enumerate().map(|(i, d)| (frame.slot(i) - d.position).norm()).fold(0.0, Real::max)
    };
    let radius = w.defenders.iter().map(|d| (d.position - centre_of(&w.defenders)).norm()).sum::<Real>() / n as Real;
    let chosen = w.context.chain_start;
    assert!(displacement(chosen) < radius, "renumbered: {} against the ring's radius {radius}", displacement(chosen));
    for first in 0..n {
        assert!(displacement(chosen) <= displacement(first) + 1e-9, "{first} is nearer");
    }
    // The gap (between the chain's ends, defenders chosen − 1 and chosen) faces the swarm met.
    let ends = (w.defenders[(chosen + n - 1) % n].position + w.defenders[chosen].position) / 2.0;
    let toward = world.arriving.as_ref().expect("not merged yet").centre();
    let off = wrap_angle(bearing(ends - centre_of(&w.defenders)) - bearing(toward - centre_of(&w.defenders)));
    assert!(off.abs() < PI / 4.0, "the gap is {off} rad off the swarm met");
}

#[test]
fn a_later_swarm_that_fails_the_kinematic_check_appears_at_the_nearest_place_that_passes() {
    let scenario = Scenario::builtin("pattern-seq").unwrap();
    let start = scenario.sample_start(&mut mission_rng(3, START_STREAM), None, None);
    let ctx = SequentialWorld::new(&scenario, &start, 3, WorldOptions::default()).world.context;
    let formation_speed = ctx.model.action_bounds.centroid_speed.min(ctx.defender_limits.v_max);
    let passes = |swarm: &[Robot], team: Vec2| {
        let positions: Vec<Vec2> = swarm.iter().map(|a| a.position).collect();
        barrier_can_block(team, &ctx.protected, &positions, formation_speed, ctx.attacker_limits.v_max)
    };
    // The team holds the first swarm 35 m out on one bearing; the second is drawn 26 m out
    // 90 degrees round: the barrier would need 35.1/1.5 = 23.4 s, the swarm 24/2.5 = 9.6 s.
    let team = ctx.protected.centre + Vec2::new(35.0, 0.0);
    let drawn: Vec<Robot> = [(-0.5, 26.0), (0.5, 26.0), (0.0, 27.0)]
        .map(|(x, y)| Robot::at_rest(ctx.protected.centre + Vec2::new(x, y)))
        .into();
    assert!(!passes(&drawn, team), "the drawn place cannot be defended from where the team is");
    let mut placed = drawn.clone();
    place_to_pass_check(&mut placed, team, &ctx);
    assert!(passes(&placed, team), "the place it appears at can");
    let shift = placed[0].position - drawn[0].position;
    for (p, d) in placed.iter().zip(&drawn) {
        assert!((p.position - d.position - shift).norm() < 1e-9, "the swarm moves as one");
    }
    let outward = unit(centre_of(&drawn) - ctx.protected.centre);
    assert!((unit(shift) - outward).norm() < 1e-9, "out along its bearing from p_p");
    let one_step_less: Vec<Robot> =
        placed.iter().map(|a| Robot::at_rest(a.position - outward * PUSH_OUT_STEP)).collect();
    assert!(!passes(&one_step_less, team), "and no further than needed");
    // A swarm that passes where it was drawn appears there.
    let mut near_team = drawn.clone();
    place_to_pass_check(&mut near_team, ctx.protected.centre + Vec2::new(0.0, 12.0), &ctx);
    assert_eq!(
        near_team.iter().map(|a| a.position).collect::<Vec<_>>(),
        drawn.iter().map(|a| a.position).collect::<Vec<_>>()
    );
}

#[test]
fn a_delay_longer_than_any_mission_means_the_later_swarm_never_comes() {
    // 1e300 s is u32::MAX steps: the due step saturates instead of overflowing.
    let scenario = Scenario::builtin_with("pattern-seq", &["start.swarm_delay_s=1e300".to_string()]).unwrap();
    let start = scenario.sample_start(&mut mission_rng(1, START_STREAM), None, None);
    let mut world = SequentialWorld::new(&scenario, &start, 1, WorldOptions::default());
    let mut strategy = ScriptedStrategy::default();
    strategy.reset(&world.world.context);
    let limit = scenario.model.mission_limit;
    while world.outcome.is_none() && world.step_count() <= limit {
        world.step(&mut strategy, &mut PerfectLinks);
    }
    assert!(world.surrounded_at.is_some(), "the first swarm was surrounded");
    assert!(world.arriving.is_none() && world.waiting.len() == 1, "the second never came");
    // Delivered while a swarm is still to come, the mission still ends at T_max.
    assert_eq!((world.outcome, world.step_count()), (Some(Outcome::Timeout), limit));
}
