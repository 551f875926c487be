//! Criterion benches: actor inference on one state (plain-f32 copy and burn on both
//! backends) and one training update at batch 64 for DDPG and TD3 on both backends.
//! For p50/p99 of inference run `cargo run --release -p herding-policy --example latency`.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use herding_policy::inference::ActorInference;
use herding_policy::learner::{Learner, LearnerConfig};
use herding_policy::network::{Actor, ComputeBackend, NetworkShape, matrix, tensor_values};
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
    let state = random_state(&mut rng);
    let actor = Actor::new(NetworkShape::default(), 1, &ComputeBackend::Flex.device());
    let mut fast = ActorInference::from_actor(&actor);
    c.bench_function("actor_inference_plain_f32", |b| b.iter(|| black_box(fast.act(black_box(&state))[0])));
    for backend in [ComputeBackend::Flex, ComputeBackend::NdArray] {
        let dev = backend.device();
        let actor = Actor::new(NetworkShape::default(), 1, &dev);
        c.bench_function(&format!("actor_inference_burn_{backend:?}"), |b| {
            b.iter(|| tensor_values(actor.forward(matrix(state.clone(), 1, 12, &dev))))
        });
    }
}

fn training_step(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let batch = random_batch(&mut rng);
    for backend in [ComputeBackend::Flex, ComputeBackend::NdArray] {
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
