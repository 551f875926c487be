//! Prints p50/p99 latencies: actor inference on one state over 10k calls (plain-f32
//! copy, burn flex, burn ndarray) and one DDPG/TD3 update at batch 64 per backend.
//!
//! `cargo run --release -p herding-policy --example latency`

use std::time::Instant;

use herding_policy::inference::ActorInference;
use herding_policy::learner::{Learner, LearnerConfig};
use herding_policy::network::{Actor, ComputeBackend, NetworkShape, matrix, tensor_values};
use herding_policy::replay::{ReplayBuffer, Transition};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// (p50, p99, mean) in µs of `calls` timed calls after `warmup` untimed ones.
fn percentiles(warmup: usize, calls: usize, mut f: impl FnMut()) -> (f64, f64, f64) {
    for _ in 0..warmup {
        f();
    }
    let mut times: Vec<f64> = (0..calls)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64() * 1e6
        })
        .collect();
    times.sort_by(f64::total_cmp);
    let mean = times.iter().sum::<f64>() / calls as f64;
    (times[calls / 2], times[calls * 99 / 100], mean)
}

fn report(name: &str, (p50, p99, mean): (f64, f64, f64)) {
    println!("{name:<40} p50 {p50:>9.2} us   p99 {p99:>9.2} us   mean {mean:>9.2} us");
}

fn main() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let states: Vec<Vec<f32>> = (0..64).map(|_| (0..12).map(|_| rng.random_range(-1.0..1.0)).collect()).collect();
    let actor = Actor::new(NetworkShape::default(), 1, &ComputeBackend::Flex.device());
    let mut fast = ActorInference::from_actor(&actor);
    let mut k = 0;
    let mut sink = 0.0f32;
    report(
        "actor inference, plain f32",
        percentiles(500, 10_000, || {
            k = (k + 1) % states.len();
            sink += fast.act(&states[k])[0];
        }),
    );
    for backend in [ComputeBackend::Flex, ComputeBackend::NdArray] {
        let dev = backend.device();
        let actor = Actor::new(NetworkShape::default(), 1, &dev);
        report(
            &format!("actor inference, burn {backend:?}"),
            percentiles(500, 10_000, || {
                k = (k + 1) % states.len();
                sink += tensor_values(actor.forward(matrix(states[k].clone(), 1, 12, &dev)))[0];
            }),
        );
    }

    let mut replay = ReplayBuffer::new(4096, 12, 5);
    for i in 0..4096 {
        let a: Vec<f32> = (0..5).map(|_| rng.random_range(-1.0..1.0)).collect();
        let t = Transition {
            state: &states[i % 64],
            action: &a,
            reward: rng.random_range(-2.0..0.0),
            next_state: &states[(i + 1) % 64],
            terminal: i % 100 == 0,
        };
        replay.push(t);
    }
    for backend in [ComputeBackend::Flex, ComputeBackend::NdArray] {
        for (name, config) in [("DDPG", LearnerConfig::ddpg()), ("TD3", LearnerConfig::td3())] {
            let mut learner = Learner::new(NetworkShape::default(), config, backend, 3);
            let batch = replay.sample(64, &mut rng);
            report(
                &format!("train step {name} batch 64, {backend:?}"),
                percentiles(20, 500, || sink += learner.update(&batch, None).critic_loss),
            );
        }
    }
    println!("(checksum {sink:.3})");
}
