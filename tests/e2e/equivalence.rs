//! The lockstep constellation without faults reproduces the in-process World bit for bit.

use crate::support::*;

#[test]
fn lockstep_constellation_reproduces_the_in_process_trajectory_exactly() {
    let _guard = exclusive();
    let steps = 150;
    // The last run waits the low-latency way (polling, SCHED_FIFO where allowed): how a
    // stage waits must not change what it computes.
    let low_latency: &[&str] = &["--collect-poll-us", "300", "--realtime-priority", "10"];
    // Nor must the route of the estimates (the exchange hands them on in sender order).
    let relayed: &[&str] = &["--estimate-exchange", "relay"];
    for (seed, waiting) in [(0_u64, &[][..]), (1, &[]), (7, &[]), (1, low_latency), (7, relayed)] {
        let before = iceoryx2_files();
        let out = out_dir(&format!("equivalence-{seed}-{}", waiting.len()));
        let (seed_arg, steps_arg) = (seed.to_string(), steps.to_string());
        let mut args = vec!["--seed", &seed_arg, "--steps", &steps_arg];
        args.extend_from_slice(waiting);
        let summary = herd_summary(&args, &out, 0);
        let constellation = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
        let reference = in_process_trajectory(seed, steps);
        let rows = reference.lines().count() - 1;
        assert!(rows >= 100, "seed {seed}: the in-process mission ended after {rows} steps");
        assert_eq!(summary["steps"].as_u64(), Some(rows as u64), "seed {seed}");
        for (k, (a, b)) in constellation.lines().zip(reference.lines()).enumerate() {
            assert_eq!(a, b, "seed {seed}: line {k} differs (constellation first, in-process second)");
        }
        assert_eq!(constellation.lines().count(), reference.lines().count(), "seed {seed}");
        assert_eq!(summary["restart_count"].as_u64(), Some(0));
        let per_step = std::fs::read_to_string(out.join("latency_steps.csv")).unwrap();
        assert_eq!(per_step.lines().count(), rows + 1, "seed {seed}: one latency row per step");
        assert_no_new_iceoryx2_files(&before);
    }
}
