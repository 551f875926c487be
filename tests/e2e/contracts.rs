//! Contracts written once and run on every implementation (STYLE.md §8): what every
//! `runtime::Clock` and every `herding::DefenderStrategy` must do, whoever wrote it.

use std::time::Duration;

use herding::formation::{Formation, FormationRate};
use herding::scenario::Scenario;
use herding::scripted::ScriptedStrategy;
use herding::world::{DefenderStrategy, Observation, PerfectLinks, START_STREAM, World, WorldOptions, mission_rng};
use herding_policy::checkpoint::load_shipped;
use herding_policy::network::ComputeBackend;
use herding_policy::strategy::PolicyStrategy;
use herding_runtime::clock::{Clock, LockstepClock, ManualClock, MonotonicTime, RealtimeClock};

use crate::support::{exclusive, shared};

/// A clock that gives `count` steps: 0, 1, ... `count` − 1 in order, then `None` for good;
/// after each step its inputs are due no earlier than the step began; a clock that is not
/// kept waiting misses nothing.
fn clock_contract(mut clock: impl Clock, count: u64) {
    for expected in 0..count {
        let asked = MonotonicTime::now();
        assert_eq!(clock.next_step(), Some(expected), "the steps come in order");
        assert!(clock.input_deadline() >= asked, "step {expected}: inputs due before the step began");
    }
    assert_eq!(clock.next_step(), None, "no step after the last");
    assert_eq!(clock.next_step(), None, "and none later either");
    assert_eq!(clock.misses(), 0, "nothing overran");
}

#[test]
fn every_clock_keeps_the_clock_contract() {
    let _guard = exclusive();
    clock_contract(LockstepClock::new(Some(5)), 5);
    // 20 Hz, not faster: a miss needs this thread held off the core for a whole period
    // between two steps, which a 5 ms period (200 Hz) met once on a busy 2-core VM.
    clock_contract(RealtimeClock::new(20.0, Some(5)), 5);
    let mut manual = ManualClock::new(Duration::from_millis(10));
    manual.release(5);
    clock_contract(manual, 5);
}

/// The observations and estimates of a scripted train mission (seed 3), every 10th step
/// of its first 200, for the strategies under test to decide on.
fn situations() -> (World, Vec<(Observation, Vec<Formation>)>) {
    let scenario = Scenario::builtin("train").unwrap();
    let start = scenario.sample_start(&mut mission_rng(3, START_STREAM), None, None);
    let mut world = World::new(&scenario, start, 3, WorldOptions::default());
    let mut script = ScriptedStrategy::default();
    script.reset(&world.context);
    let mut seen = Vec::new();
    while world.outcome.is_none() && world.step < 200 {
        let mut sensing = world.sensing.clone();
        let (observation, _) = sensing.observe(world.step, &world.defenders, &world.attackers, &world.context);
        if world.step.is_multiple_of(10) {
            seen.push((observation, world.estimates()));
        }
        world.step(&mut script, &mut PerfectLinks);
    }
    (world, seen)
}

/// A strategy, fresh from `make`: after `reset` it decides finite rates of a sane size
/// (the World clips them to the action box); deciding for the team at once
/// (`decide_team`) gives what deciding defender by defender gives; and it is a function of
/// what it was shown since its reset, so a second copy decides the same.
fn strategy_contract(name: &str, make: &dyn Fn() -> Box<dyn DefenderStrategy>) {
    let (world, situations) = situations();
    assert!(situations.len() >= 10, "{name}: too few situations");
    let (mut one_by_one, mut as_team, mut again) = (make(), make(), make());
    for s in [&mut one_by_one, &mut as_team, &mut again] {
        s.reset(&world.context);
    }
    for (k, (observation, estimates)) in situations.iter().enumerate() {
        let singly: Vec<FormationRate> =
            estimates.iter().enumerate().map(|(i, own)| one_by_one.decide(i, observation, own)).collect();
        let team = as_team.decide_team(observation, estimates);
        let repeated: Vec<FormationRate> =
            estimates.iter().enumerate().map(|(i, own)| again.decide(i, observation, own)).collect();
        assert_eq!(team, singly, "{name}, situation {k}: decide_team differs from decide");
        assert_eq!(repeated, singly, "{name}, situation {k}: a second copy decides differently");
        for (i, rate) in singly.iter().enumerate() {
            let values = rate.to_array();
            assert!(
                values.iter().all(|v| v.is_finite() && v.abs() < 1e3),
                "{name}, situation {k}, defender {i}: {rate:?}"
            );
        }
    }
}

#[test]
fn the_scripted_strategy_keeps_the_strategy_contract() {
    let _guard = shared();
    strategy_contract("scripted", &|| Box::new(ScriptedStrategy::default()));
}

#[test]
fn the_shipped_policy_keeps_the_strategy_contract() {
    let _guard = shared();
    let policy = PolicyStrategy::from_checkpoint(&load_shipped(ComputeBackend::default()).unwrap()).unwrap();
    strategy_contract("policy", &|| Box::new(policy.clone()));
}

#[test]
fn the_policy_without_velocity_observation_keeps_the_strategy_contract() {
    let _guard = shared();
    let policy = PolicyStrategy::from_checkpoint(&load_shipped(ComputeBackend::default()).unwrap()).unwrap();
    let blind = policy.without_velocity_observation();
    strategy_contract("policy without velocity", &|| Box::new(blind.clone()));
}
