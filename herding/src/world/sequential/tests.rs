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
    let gap = Reopening { toward, gap: REOPENED_GAP };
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
    let frozen = stages::GuidingShape { swarm_radius: 1.0, reopened: Some(Reopening { toward, gap: REOPENED_GAP }) };
    let d = stages::deployment_of(&theta, 1.0, Some(&frozen), 12, &scenario.model);
    assert!((d.opening - (2.0 * PI - PI / 3.0)).abs() < 1e-12);
    assert!(d.heading.abs() < 1e-12, "φ points at the swarm met: {}", d.heading);
    let closed = stages::deployment_of(&theta, 1.0, Some(&stages::GuidingShape::frozen(1.0)), 12, &scenario.model);
    assert!((closed.heading - 2.5).abs() < 1e-12, "no re-opening: θ's own heading");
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
    // The second swarm on the first's bearing, 5 s after the surround: it comes into the
    // re-opened loop's reach (with pattern-seq's own placement it does not, RESULTS.md §10).
    let overrides = ["start.swarm_separation_deg=[0.0, 0.0]".to_string(), "start.swarm_delay_s=5.0".to_string()];
    let scenario = Scenario::builtin_with("pattern-seq", &overrides).unwrap();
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
                surrounded = world.surrounded_at;
            }
        }
        reopened |= world.world.tracker().held;
        if merged.is_none() && world.merges == 1 {
            merged = Some(world.step_count());
            assert_eq!(world.world.attackers.len(), 6, "one World against both swarms");
            assert_eq!(world.world.tracker().phase, Phase::Defending, "the strategy decides for the merged swarm");
            assert!(world.arriving.is_none() && world.waiting.is_empty());
        }
    }
    assert!(appeared.is_some(), "the second swarm appeared");
    assert!(reopened, "the loop re-opened toward it");
    assert!(merged.is_some(), "and it merged (outcome {:?})", world.outcome);
    assert_eq!(world.world.step, world.step_count());
    let all = world.combined_record().unwrap();
    assert_eq!(all.attackers.len(), 6);
}
