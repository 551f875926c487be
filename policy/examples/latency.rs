//! Prints p50/p99 latencies: actor inference through burn (flex; ndarray too with
//! `--features ndarray`) over 10k calls on one state and on batches of 8 and 50 states, and
//! one DDPG/TD3 update at batch 64 per backend.
//!
//! `cargo run --release -p herding-policy --example latency [--features ndarray]`

use std::time::Instant;

use herding_policy::inference::ActorInference;
use herding_policy::learner::{Learner, LearnerConfig};
use herding_policy::network::{Actor, ComputeBackend, NetworkShape};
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
    let flat: Vec<f32> = states.concat();
    let mut k = 0;
    let mut sink = 0.0f32;
    for &backend in ComputeBackend::ALL {
        let actor = ActorInference::from_actor(&Actor::new(NetworkShape::default(), 1, &backend.device()));
        report(
            &format!("actor inference, one state, {backend:?}"),
            percentiles(500, 10_000, || {
                k = (k + 1) % states.len();
                sink += actor.act(&states[k])[0];
            }),
        );
        for team in [8, 50] {
            report(
                &format!("actor inference, {team} states, {backend:?}"),
                percentiles(500, 10_000, || sink += actor.act_batch(&flat[..12 * team])[0]),
            );
        }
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
    for &backend in ComputeBackend::ALL {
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
