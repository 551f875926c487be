//! One `World::step` (observation, strategy, negotiation, slots, control law, plant,
//! outcome, metrics), for the scenarios train (8 + 3) and scale-50v20 (50 + 20).
//!
//! Four strategies: `constant` returns a fixed zero rate, so the number is the world's
//! own cost; `scripted` adds the (cheap) hand-written strategy; `policy` is the shipped
//! policy as the World runs it, one burn forward pass for all N defenders of a step
//! (`DefenderStrategy::decide_team`); `policy-one-by-one` is the same policy asked once
//! per defender, as N defender processes ask it. Each world first runs `WARM_UP_STEPS`
//! untimed steps; a finished mission is replaced by a fresh one (next seed) outside the
//! timed region. Targets: 8 + 3 <= 20 µs, 50 + 20 <= 250 µs (constant); 50 + 20 with the
//! policy <= 150 µs.
// criterion's macros generate the undocumented `benches` and `main`.
#![allow(missing_docs)]

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use herding::Scenario;
use herding::formation::{Formation, FormationRate};
use herding::scripted::ScriptedStrategy;
use herding::world::{
    DefenderStrategy, MissionContext, Observation, PerfectLinks, START_STREAM, World, WorldOptions, mission_rng,
};
use herding_policy::checkpoint::{LARGE_TEAM_SIZE, load_shipped, load_shipped_for_large_teams};
use herding_policy::network::ComputeBackend;
use herding_policy::strategy::PolicyStrategy;

/// Untimed steps after each world is created, so the formation and filters are past their start.
const WARM_UP_STEPS: u32 = 30;

/// The shipped policy asked once per defender (the trait's default `decide_team`).
#[derive(Clone)]
struct OneByOne(PolicyStrategy);

impl DefenderStrategy for OneByOne {
    fn reset(&mut self, context: &MissionContext) {
        self.0.reset(context);
    }

    fn decide(&mut self, defender: usize, observation: &Observation, own: &Formation) -> FormationRate {
        self.0.decide(defender, observation, own)
    }
}

/// A strategy that always asks for the same rate (zero: hold θ), to exclude strategy cost.
struct ConstantRate(FormationRate);

impl DefenderStrategy for ConstantRate {
    fn reset(&mut self, _context: &MissionContext) {}

    fn decide(&mut self, _defender: usize, _observation: &Observation, _own: &Formation) -> FormationRate {
        self.0
    }
}

/// A world that renews itself when its mission ends.
struct RenewingWorld<S: DefenderStrategy> {
    scenario: Scenario,
    strategy: S,
    world: World,
    seed: u64,
}

impl<S: DefenderStrategy> RenewingWorld<S> {
    fn new(scenario: Scenario, strategy: S) -> Self {
        let world = Self::fresh_world(&scenario, 0);
        let mut this = Self { scenario, strategy, world, seed: 0 };
        this.warm_up();
        this
    }

    fn fresh_world(scenario: &Scenario, seed: u64) -> World {
        let start = scenario.sample_start(&mut mission_rng(seed, START_STREAM), None, None);
        World::new(scenario, start, seed, WorldOptions::default())
    }

    /// Resets the strategy and runs the untimed warm-up; renews again if it ended meanwhile.
    fn warm_up(&mut self) {
        loop {
            self.strategy.reset(&self.world.context);
            for _ in 0..WARM_UP_STEPS {
                if self.world.outcome.is_some() {
                    break;
                }
                self.world.step(&mut self.strategy, &mut PerfectLinks);
            }
            if self.world.outcome.is_none() {
                return;
            }
            self.renew_world_only();
        }
    }

    fn renew_world_only(&mut self) {
        self.seed += 1;
        self.world = Self::fresh_world(&self.scenario, self.seed);
    }

    /// Total time of `iterations` world steps, renewals and warm-ups excluded.
    fn time_steps(&mut self, iterations: u64) -> Duration {
        let mut total = Duration::ZERO;
        for _ in 0..iterations {
            if self.world.outcome.is_some() {
                self.renew_world_only();
                self.warm_up();
            }
            let clock = Instant::now();
            let record = self.world.step(&mut self.strategy, &mut PerfectLinks);
            black_box(record);
            total += clock.elapsed();
        }
        total
    }
}

fn world_step(c: &mut Criterion) {
    // The shipped pair, as `herd` runs it without --model: models/policy for 8 + 3,
    // models/policy-scale for the 50 + 20 team (the same network shape, so the same cost).
    let load = |checkpoint: Result<_, _>| {
        PolicyStrategy::from_checkpoint(&checkpoint.expect("the embedded shipped models load"))
            .expect("the shipped models drive herding")
    };
    let shipped = load(load_shipped(ComputeBackend::default()))
        .with_larger_teams(LARGE_TEAM_SIZE, load(load_shipped_for_large_teams(ComputeBackend::default())));
    let mut group = c.benchmark_group("world_step");
    for name in ["train", "scale-50v20"] {
        let scenario = match Scenario::resolve(name) {
            Ok(s) => s,
            Err(e) => panic!("benchmark scenario {name}: {e}"),
        };
        let mut constant = RenewingWorld::new(scenario.clone(), ConstantRate(FormationRate::default()));
        group.bench_function(format!("{name}/constant"), |b| b.iter_custom(|n| constant.time_steps(n)));
        let mut scripted = RenewingWorld::new(scenario.clone(), ScriptedStrategy::default());
        group.bench_function(format!("{name}/scripted"), |b| b.iter_custom(|n| scripted.time_steps(n)));
        let mut policy = RenewingWorld::new(scenario.clone(), shipped.clone());
        group.bench_function(format!("{name}/policy"), |b| b.iter_custom(|n| policy.time_steps(n)));
        let mut one_by_one = RenewingWorld::new(scenario, OneByOne(shipped.clone()));
        group.bench_function(format!("{name}/policy-one-by-one"), |b| b.iter_custom(|n| one_by_one.time_steps(n)));
    }
    group.finish();
}

criterion_group!(benches, world_step);
criterion_main!(benches);
