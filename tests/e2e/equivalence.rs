//! The lockstep constellation without faults reproduces the in-process World bit for bit.

use herding_services::constellation::Constellation;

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

/// Runs `herd run --scenario <scene> --steps <steps>` (and `extra`) in lockstep, checks
/// that it writes the in-process trajectory of the same constellation bit for bit, and
/// returns that trajectory with the constellation.
fn lockstep_scene_matches_in_process(scene: &str, steps: u32, extra: &[&str]) -> (String, Constellation) {
    let out = out_dir(&format!("equivalence-{scene}"));
    let steps_arg = steps.to_string();
    let mut args = vec!["--scenario", scene, "--steps", &steps_arg];
    args.extend_from_slice(extra);
    let summary = herd_summary(&args, &out, 0);
    assert_eq!(summary["steps"].as_u64(), Some(steps as u64), "{scene}");
    let c = Constellation { scenario: scene.into(), ..Constellation::default_embedded() };
    let reference = in_process_trajectory_of(&c, steps);
    let run = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    assert_eq!(run.lines().count(), steps as usize + 1, "{scene}");
    assert_same_rows(&run, &reference, scene);
    (reference, c)
}

/// The lab scene (issue 15.4): unicycle robots whose headings the plant process keeps;
/// `herd run --scenario lab-6v2` in lockstep writes the in-process trajectory bit for bit.
#[test]
fn lockstep_lab_scene_with_unicycles_reproduces_the_in_process_trajectory_exactly() {
    let _guard = exclusive();
    let before = iceoryx2_files();
    lockstep_scene_matches_in_process("lab-6v2", 300, &[]);
    assert_no_new_iceoryx2_files(&before);
}

/// A large team (issue 13): every defender process of a 30 + 15 constellation runs what the
/// in-process World runs for 30 defenders, the shipped pair's `models/policy-scale` with the
/// transfer's bottom anchor, and the run writes the in-process trajectory bit for bit. The
/// 8 + 3 policy alone, or the transfer without the anchor, would have written another.
#[test]
fn lockstep_large_team_runs_the_policy_for_large_teams_in_every_defender_process() {
    let _guard = exclusive();
    let before = iceoryx2_files();
    let (reference, c) = lockstep_scene_matches_in_process("scale-30v15", 100, &["--estimate-exchange", "relay"]);
    let small = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/policy");
    let eight_plus_three = Constellation { model: Some(small.into()), ..c.clone() };
    assert_ne!(in_process_trajectory_of(&eight_plus_three, 100), reference, "models/policy decides alike");
    let unanchored = Constellation { overrides: vec!["model.transfer.bottom_anchor=0".into()], ..c };
    assert_ne!(in_process_trajectory_of(&unanchored, 100), reference, "the anchor moves nothing");
    assert_no_new_iceoryx2_files(&before);
}

/// Lockstep stays exact with faults (issue 19.3): a defender killed at step 10 and
/// restarted, bursty packet loss, a lost navigation broadcast, links up to two steps late
/// and a stalled sensing stage; the in-process World replays the same faults and the run
/// writes its trajectory bit for bit.
#[test]
fn lockstep_constellation_with_faults_reproduces_the_in_process_replay_exactly() {
    let _guard = exclusive();
    let before = iceoryx2_files();
    let dir = out_dir("equivalence-faults");
    let faults = concat!(
        "[[fault]]\nkill = { process = \"defender-2\", step = 10 }\n",
        "[[fault]]\npacket_loss = { model = \"gilbert-elliott\", p = 0.2, r = 0.5, seed = 3 }\n",
        "[[fault]]\nbroadcast_loss = { model = \"bernoulli\", p = 0.2, seed = 4 }\n",
        "[[fault]]\nlink_delay = { min_steps = 0, max_steps = 2, seed = 5 }\n",
        "[[fault]]\ndelay = { process = \"sensing\", step = 20, delay_ms = 50 }\n",
    );
    let file = constellation_with(&dir, faults);
    let steps = 150;
    let out = dir.join("run");
    let summary = herd_summary(&[&file, "--steps", &steps.to_string()], &out, 0);
    assert_eq!(summary["restart_count"], 1, "{}", summary["restarts"]);
    assert!(summary["links"]["broadcasts_missed"].as_u64().unwrap() > 0, "{}", summary["links"]);
    assert!(summary["links"]["lost"].as_u64().unwrap() > 0, "{}", summary["links"]);
    let restarted: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("processes/defender-2.1.json")).unwrap()).unwrap();
    assert_eq!(restarted["joined_at"], 11, "the restarted defender rejoins at the step after its kill");
    let c = herding_services::constellation::Constellation::load(std::path::Path::new(&file)).unwrap();
    let reference = in_process_trajectory_of(&c, steps);
    let run = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    assert!(reference.lines().count() > 100);
    for (k, (a, b)) in run.lines().zip(reference.lines()).enumerate() {
        assert_eq!(a, b, "line {k} differs (constellation first, in-process replay second)");
    }
    assert_eq!(run.lines().count(), reference.lines().count());
    // Without the replay the World would not have written this trajectory.
    assert_ne!(run, in_process_trajectory(c.seed, steps));
    // `herd sim --constellation` is the same replay from the command line (it runs the
    // mission to its end; the run stopped at 150 steps).
    let sim = dir.join("sim");
    let output = herd_cli(&["sim", "--constellation", &file, "--out", &sim.display().to_string()]);
    assert!(output.status.code().is_some_and(|c| c <= 1), "{}", String::from_utf8_lossy(&output.stderr));
    let replayed = std::fs::read_to_string(sim.join("trajectory.csv")).unwrap();
    assert!(replayed.lines().count() >= run.lines().count());
    for (k, (a, b)) in run.lines().zip(replayed.lines()).enumerate() {
        assert_eq!(a, b, "line {k} differs (constellation first, herd sim --constellation second)");
    }
    assert_no_new_iceoryx2_files(&before);
}
