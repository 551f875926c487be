//! Criterion benches: actor inference through burn on every backend of the build (flex;
//! ndarray too with `--features ndarray`), for one state (a defender process) and for the
//! 8 and 50 states of a team in one batch (the in-process World), and one training update
//! at batch 64 for DDPG and TD3 on each backend.
//! For p50/p99 of inference run `cargo run --release -p herding-policy --example latency`.
// criterion's macros generate the undocumented `benches` and `main`.
#![allow(missing_docs)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use herding_policy::inference::ActorInference;
use herding_policy::learner::{Learner, LearnerConfig};
use herding_policy::network::{Actor, ComputeBackend, NetworkShape};
use herding_policy::replay::{Batch, ReplayBuffer, Transition};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn random_state(rng: &mut ChaCha8Rng) -> Vec<f32> {
    (0..12).map(|_| rng.random_range(-1.0..1.0)).collect()
}

fn random_batch(rng: &mut ChaCha8Rng) -> Batch {
    let mut replay = ReplayBuffer::new(4096, 12, 5);
    for _ in 0..4096 {
        let s = random_state(rng);
        let s2 = random_state(rng);
        let a: Vec<f32> = (0..5).map(|_| rng.random_range(-1.0..1.0)).collect();
        let terminal = rng.random_bool(0.01);
        replay.push(Transition {
            state: &s,
            action: &a,
            reward: rng.random_range(-2.0..0.0),
            next_state: &s2,
            terminal,
        });
    }
    replay.sample(64, rng)
}

fn inference(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let states: Vec<f32> = (0..50).flat_map(|_| random_state(&mut rng)).collect();
    for &backend in ComputeBackend::ALL {
        let actor = ActorInference::from_actor(&Actor::new(NetworkShape::default(), 1, &backend.device()));
        c.bench_function(&format!("actor_inference_one_state_{backend:?}"), |b| {
            b.iter(|| black_box(actor.act(black_box(&states[..12]))[0]))
        });
        for team in [8, 50] {
            c.bench_function(&format!("actor_inference_batch_of_{team}_{backend:?}"), |b| {
                b.iter(|| black_box(actor.act_batch(black_box(&states[..12 * team]))[0]))
            });
        }
    }
}

fn training_step(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let batch = random_batch(&mut rng);
    for &backend in ComputeBackend::ALL {
        for (name, config) in [("ddpg", LearnerConfig::ddpg()), ("td3", LearnerConfig::td3())] {
            let mut learner = Learner::new(NetworkShape::default(), config, backend, 3);
            c.bench_function(&format!("train_step_{name}_batch64_{backend:?}"), |b| {
                b.iter(|| black_box(learner.update(&batch, None)))
            });
        }
    }
}

criterion_group!(benches, inference, training_step);
criterion_main!(benches);
