//! Chaos (issue 19, BENCHMARKS.md): many runs, each with one process SIGKILLed at a
//! random step, or `herd run` itself (the supervisor) SIGKILLed at a random moment, its
//! first milliseconds included. Every run must end (delivered, a step limit, or a clear
//! give-up), and once the next run has run nothing of any of them is left in /dev/shm or
//! /tmp/iceoryx2. Ignored in CI (minutes): `cargo test -p herding-e2e --test e2e --
//! --ignored chaos` (`HERD_CHAOS_RUNS`, default 100; `HERD_CHAOS_SEED`, default 1).

use std::time::{Duration, Instant};

use crate::support::*;

/// A small seeded generator (xorshift64*), so that a failing sequence can be rerun.
struct Draw(u64);

impl Draw {
    fn below(&mut self, n: u64) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) % n
    }
}

fn env_or(key: &str, default: u64) -> u64 {
    std::env::var(key).ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

#[test]
#[ignore = "minutes: run with --ignored chaos"]
fn chaos_every_run_with_a_random_kill_ends_and_leaves_nothing_once_the_next_has_run() {
    let _guard = exclusive();
    let runs = env_or("HERD_CHAOS_RUNS", 100);
    let mut draw = Draw(env_or("HERD_CHAOS_SEED", 1).max(1));
    let before = iceoryx2_files();
    let dir = out_dir("chaos");
    let processes: Vec<String> = ["herd", "plant", "sensing", "controller", "monitor"]
        .into_iter()
        .map(String::from)
        .chain((0..8).map(|i| format!("defender-{i}")))
        .collect();
    let started = Instant::now();
    let mut tally = std::collections::BTreeMap::<String, u32>::new();
    for run in 0..runs {
        let target = &processes[draw.below(processes.len() as u64) as usize];
        let out = dir.join(format!("run-{run}"));
        let out_text = out.display().to_string();
        let outcome = if target == "herd" {
            // The supervisor itself, at a random moment of its first 1.5 s (start-up included).
            let ms = draw.below(1500);
            let mut child = spawn_herd(&["--steps", "60", "--out", &out_text]);
            std::thread::sleep(Duration::from_millis(ms));
            let _ = child.kill();
            let _ = child.wait();
            assert!(
                wait_until_no_process_mentions(&out_text, Duration::from_secs(30)),
                "run {run}: stages outlived their killed herd"
            );
            format!("herd killed at {ms} ms")
        } else {
            let step = draw.below(60);
            std::fs::create_dir_all(&out).unwrap();
            let file =
                constellation_with(&out, &format!("[[fault]]\nkill = {{ process = \"{target}\", step = {step} }}\n"));
            let output =
                wait_limited(spawn_herd(&[&file, "--steps", "60", "--out", &out_text]), Duration::from_secs(120));
            let stderr = String::from_utf8_lossy(&output.stderr);
            let code = output.status.code();
            match (target.as_str(), code) {
                ("plant", Some(2)) => assert!(stderr.contains("never restarted"), "run {run}: {stderr}"),
                (_, Some(0 | 1)) => {}
                _ => panic!("run {run}: {target} killed at step {step} ended with {code:?}\n{stderr}"),
            }
            assert!(wait_until_no_process_mentions(&out_text, Duration::from_secs(10)), "run {run}: processes remain");
            format!("{target} killed at step {step}: exit {}", code.unwrap_or(-1))
        };
        *tally.entry(outcome.split(" killed").next().unwrap().to_owned()).or_default() += 1;
        eprintln!("chaos run {run}: {outcome}");
    }
    // The next run works and, with it, nothing of any earlier run is left.
    let out = dir.join("after");
    herd_summary(&["--steps", "30"], &out, 0);
    assert_no_new_iceoryx2_files(&before);
    eprintln!("chaos: {runs} runs in {:.0} s, kills per target: {tally:?}", started.elapsed().as_secs_f64());
}
