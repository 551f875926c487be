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

/// The smallest distance over a mission from an attacker to the inside of a string (a
/// segment between two joined defenders, its end points excluded by 0.2 m): how close the
/// swarm came to the barriers themselves, not to the robots.
fn closest_approach_to_a_string(world: &mut World) -> f64 {
    let mut closest = f64::INFINITY;
    let barrier = world.context.model.effective_barrier();
    while world.outcome.is_none() {
        let record = world.step(&mut StandStill, &mut PerfectLinks).clone();
        let strings = herding::strings::Strings::of(&record.defenders, barrier);
        for (a, b) in strings.segments(&record.defenders) {
            for &p in &record.attackers {
                let (d, nearest) = herding::geometry::distance_point_segment(p, a, b);
                if (nearest - a).norm() > 0.2 && (nearest - b).norm() > 0.2 {
                    closest = closest.min(d);
                }
            }
        }
    }
    closest
}

#[test]
fn a_formation_that_stands_still_in_front_of_the_swarm_is_not_crossed() {
    let _guard = shared();
    let scenario = noise_free_train();
    for seed in 0..5 {
        let mut world = start_world(&scenario, seed, InitKind::Front);
        let closest = closest_approach_to_a_string(&mut world);
        assert_eq!(world.totals.barrier_crossings, 0, "seed {seed}");
        // The swarm pressed on a string: there its repulsion k_ad g(d) outweighed the pull
        // toward p_p (k_ap), so it was the string that held the attackers back.
        let p = world.attacker_params;
        let repulsion = p.k_ad * herding::attackers::kernel(closest, p.r_ad_safe, p.r_ad_avo);
        assert!(
            repulsion > p.k_ap,
            "seed {seed}: the swarm came only {closest:.2} m near a string ({repulsion:.1} <= {:.1})",
            p.k_ap
        );
    }
}

/// The scripted strategy's surround rate on noise-free train starts, measured on 200
/// missions per start (seeds 1000-1199, `surround_rate_of_the_script` below): 400/400 on
/// 2026-12-18, whose 95 % Wilson interval starts at 400/(400 + 1.96²) = 0.9905.
const SCRIPT_SURROUND_RATE: f64 = 400.0 / (400.0 + 1.959963984540054 * 1.959963984540054);

/// The least number of surrounds in `n` trials at `rate` that is not a regression: three
/// binomial standard deviations below the mean.
fn binomial_floor(n: u64, rate: f64) -> u64 {
    let n_f = n as f64;
    (n_f * rate - 3.0 * (n_f * rate * (1.0 - rate)).sqrt()).floor() as u64
}

fn scripted_surrounds(scenario: &Scenario, init: InitKind, seeds: std::ops::Range<u64>) -> u64 {
    seeds
        .filter(|&seed| {
            let start =
                scenario.sample_start(&mut mission_rng(seed, START_STREAM), Some(init), Some(HiddenSource::Drawn));
            let mut world =
                World::new(scenario, start, seed, WorldOptions { end_on_surround: true, ..Default::default() });
            world.run(&mut ScriptedStrategy::default(), &mut PerfectLinks) == Outcome::Surrounded
        })
        .count() as u64
}

/// The scripted strategy with sensing noise off surrounds nearly every train start from
/// the front and from behind: 200 trials each (other seeds than the measurement's), at
/// least the binomial floor of the measured rate (193 of 200).
#[test]
fn scripted_strategy_surrounds_noise_free_train_starts() {
    let _guard = shared();
    let scenario = noise_free_train();
    let trials = 200;
    let floor = binomial_floor(trials, SCRIPT_SURROUND_RATE);
    assert_eq!(floor, 193);
    for init in [InitKind::Front, InitKind::Behind] {
        let surrounded = scripted_surrounds(&scenario, init, 0..trials);
        assert!(surrounded >= floor, "{init:?}: {surrounded}/{trials} surrounded, at least {floor} expected");
    }
}

/// How SCRIPT_SURROUND_RATE was measured (400 missions; `cargo test -- --ignored` to rerun).
#[test]
#[ignore = "a measurement, not a check: it reruns the 400 missions behind SCRIPT_SURROUND_RATE"]
fn surround_rate_of_the_script() {
    let _guard = shared();
    let scenario = noise_free_train();
    let surrounded: u64 =
        [InitKind::Front, InitKind::Behind].map(|init| scripted_surrounds(&scenario, init, 1000..1200)).iter().sum();
    println!("scripted surround rate: {surrounded}/400 = {}", surrounded as f64 / 400.0);
}

/// Under the heavier `slope` noise (σ_p up to 10 m) a held attacker's estimate falls outside
/// the closed loop on most steps. The team now keeps guiding while its loop holds the swarm
/// (`world::stages::loop_holds`, RESULTS.md §8). With the former rule (margin 0, the
/// surrounded flag itself) it returned to defending around a swarm that all its strings
/// still held, and lost this mission (seed 4288, a start from behind, the script deciding).
#[test]
fn under_slope_noise_the_team_keeps_guiding_a_swarm_its_loop_holds() {
    let _guard = shared();
    let run = |margin: &str| {
        let overrides =
            vec!["model.sensing.profile=\"slope\"".to_string(), format!("model.guiding.reopen_margin_sigmas={margin}")];
        let scenario = Scenario::parse(&herding_scenario_text("train"), "train", &overrides).unwrap();
        let mut world = start_world(&scenario, 4288, InitKind::Mixed);
        let mut strategy = ScriptedStrategy::default();
        strategy.reset(&world.context);
        let (mut guiding, mut returns_with_every_string) = (false, 0);
        while world.outcome.is_none() {
            let record = world.step(&mut strategy, &mut PerfectLinks);
            let now = record.phase == herding::world::Phase::Guiding;
            if guiding && !now && record.strings.iter().all(|&s| s) {
                returns_with_every_string += 1;
            }
            guiding = now;
        }
        (world.outcome, returns_with_every_string)
    };
    let (outcome, returns) = run("3");
    assert_eq!((outcome, returns), (Some(Outcome::Delivered), 0));
    let (outcome, returns) = run("0");
    assert_eq!(outcome, Some(Outcome::Breach));
    assert!(returns > 0, "the former rule left guiding with the loop closed");
}
