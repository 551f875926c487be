//! Behaviour of the whole world: determinism, outcomes, and the scripted strategy.

use crate::support::shared;
use herding::InitKind;
use herding::formation::FormationRate;
use herding::scenario::{HiddenSource, Scenario};
use herding::scripted::ScriptedStrategy;
use herding::world::{
    DefenderStrategy, MissionContext, Observation, PerfectLinks, START_STREAM, World, WorldOptions, mission_rng,
};
use herding::{Outcome, formation::Formation};

fn start_world(scenario: &Scenario, seed: u64, init: InitKind) -> World {
    let start = scenario.sample_start(&mut mission_rng(seed, START_STREAM), Some(init), None);
    World::new(scenario, start, seed, WorldOptions::default())
}

fn noise_free_train() -> Scenario {
    let overrides = vec!["model.sensing.profile=\"off\"".to_string()];
    let text = herding_scenario_text("train");
    Scenario::parse(&text, "train", &overrides).expect("train with noise off")
}

fn herding_scenario_text(name: &str) -> String {
    std::fs::read_to_string(format!("{}/../scenarios/{name}.toml", env!("CARGO_MANIFEST_DIR"))).expect("scenario file")
}

/// A strategy that keeps θ where it is.
struct StandStill;

impl DefenderStrategy for StandStill {
    fn reset(&mut self, _context: &MissionContext) {}
    fn decide(&mut self, _defender: usize, _observation: &Observation, _own: &Formation) -> FormationRate {
        FormationRate::default()
    }
}

#[test]
fn same_seed_gives_identical_trajectory_and_different_seeds_differ() {
    let _guard = shared();
    let scenario = Scenario::builtin("train").unwrap();
    let trace = |seed: u64| {
        let mut world = start_world(&scenario, seed, InitKind::Mixed);
        let mut strategy = ScriptedStrategy::default();
        strategy.reset(&world.context);
        let mut positions = Vec::new();
        for _ in 0..300 {
            if world.outcome.is_some() {
                break;
            }
            let record = world.step(&mut strategy, &mut PerfectLinks);
            positions.push((record.defenders.clone(), record.attackers.clone(), record.estimated_attackers.clone()));
        }
        positions
    };
    assert_eq!(trace(7), trace(7));
    assert_ne!(trace(7), trace(8));
}

#[test]
fn without_defenders_the_swarm_breaches() {
    let _guard = shared();
    let scenario = Scenario::builtin("train").unwrap();
    let mut start = scenario.sample_start(&mut mission_rng(3, START_STREAM), Some(InitKind::Front), None);
    start.defenders.clear();
    let mut world = World::new(&scenario, start, 3, WorldOptions::default());
    assert_eq!(world.run(&mut StandStill, &mut PerfectLinks), Outcome::Breach);
}

#[test]
fn a_formation_that_stands_still_in_front_of_the_swarm_is_not_crossed() {
    let _guard = shared();
    let scenario = noise_free_train();
    for seed in 0..5 {
        let mut world = start_world(&scenario, seed, InitKind::Front);
        world.run(&mut StandStill, &mut PerfectLinks);
        assert_eq!(world.totals.barrier_crossings, 0, "seed {seed}");
    }
}

/// The scripted strategy with sensing noise off surrounds and delivers nearly every
/// train start from the front and from behind (issue 2: at least 95 % on 200 trials;
/// here 40 trials each, at least 36).
#[test]
fn scripted_strategy_surrounds_noise_free_train_starts() {
    let _guard = shared();
    let scenario = noise_free_train();
    for init in [InitKind::Front, InitKind::Behind] {
        let mut surrounded = 0;
        let trials = 40;
        for seed in 0..trials {
            let start =
                scenario.sample_start(&mut mission_rng(seed, START_STREAM), Some(init), Some(HiddenSource::Drawn));
            let mut world =
                World::new(&scenario, start, seed, WorldOptions { end_on_surround: true, ..Default::default() });
            if world.run(&mut ScriptedStrategy::default(), &mut PerfectLinks) == Outcome::Surrounded {
                surrounded += 1;
            }
        }
        assert!(surrounded >= 36, "{init:?}: {surrounded}/{trials} surrounded");
    }
}
