//! The decision time of each baseline per step on compare-c1 (9 + 3): one
//! `BaselineDriver::decide` (capture check, phase, the method's commands for the whole
//! team), and one MPC quadratic programme on its own. Each mission first runs
//! `WARM_UP_STEPS` untimed steps so the groups have formed; a finished mission is replaced
//! by the next seed outside the timed region.
// criterion's macros generate the undocumented `benches` and `main`.
#![allow(missing_docs)]

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use herding::Scenario;
use herding::math::{Real, Vec2, vec2};
use herding::world::{START_STREAM, World, WorldOptions, mission_rng};
use herding_baselines::mpc::qp::{HalfPlane, MpcProblem, QpWeights, solve};
use herding_baselines::{BaselineConfig, BaselineDriver, BaselineKind};

/// Untimed steps after each mission starts.
const WARM_UP_STEPS: u32 = 40;

fn fresh(scenario: &Scenario, kind: BaselineKind, seed: u64) -> (World, BaselineDriver) {
    let start = scenario.sample_start(&mut mission_rng(seed, START_STREAM), None, None);
    let mut world = World::new(scenario, start, seed, WorldOptions::default());
    let mut driver = BaselineDriver::new(kind, &BaselineConfig::default(), &world).expect("9 + 3 suits every baseline");
    for _ in 0..WARM_UP_STEPS {
        if world.outcome.is_some() {
            break;
        }
        driver.step(&mut world);
    }
    (world, driver)
}

fn decision(c: &mut Criterion) {
    let scenario = Scenario::builtin("compare-c1").expect("builtin");
    let mut group = c.benchmark_group("baseline_decision_9v3");
    for kind in BaselineKind::ALL {
        group.bench_function(kind.name(), |b| {
            b.iter_custom(|iterations| {
                let mut seed = 0;
                let (mut world, mut driver) = fresh(&scenario, kind, seed);
                let mut timed = Duration::ZERO;
                for _ in 0..iterations {
                    if world.outcome.is_some() {
                        seed += 1;
                        (world, driver) = fresh(&scenario, kind, seed);
                    }
                    let observation = world.observe();
                    let clock = Instant::now();
                    let decided = black_box(driver.decide(&world));
                    timed += clock.elapsed();
                    driver.advance(&mut world, &observation, decided);
                }
                timed
            });
        });
    }
    group.finish();
}

fn one_programme(c: &mut Criterion) {
    let weights = QpWeights::default();
    let h = weights.horizon;
    let reference_positions: Vec<Vec2> = (1..=h).map(|t| vec2(0.25 * t as Real, 0.1 * t as Real)).collect();
    let reference_velocities = vec![vec2(2.0, 0.5); h];
    // Two neighbours' plans binding over part of the horizon.
    let half_planes: Vec<HalfPlane> = (1..=h)
        .filter(|t| t % 2 == 0)
        .flat_map(|t| {
            [
                HalfPlane { step: t, normal: vec2(0.0, 1.0), offset: -0.5 },
                HalfPlane { step: t, normal: vec2(-1.0, 0.0), offset: -3.0 },
            ]
        })
        .collect();
    let problem = MpcProblem {
        position: Vec2::zeros(),
        velocity: vec2(0.5, -0.3),
        reference_positions: &reference_positions,
        reference_velocities: &reference_velocities,
        half_planes: &half_planes,
        dt: 0.1,
        u_max: 15.0,
        v_max: 2.0,
        weights: &weights,
    };
    c.bench_function("mpc_programme_h15", |b| b.iter(|| solve(black_box(&problem)).expect("solvable")));
}

criterion_group!(benches, decision, one_programme);
criterion_main!(benches);
