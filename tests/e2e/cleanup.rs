//! Shared memory is removed at the end, on SIGINT, and after a SIGKILLed supervisor.

use std::time::Duration;

use crate::support::*;

#[test]
fn a_finished_run_leaves_no_shared_memory() {
    let _guard = exclusive();
    let before = iceoryx2_files();
    let out = out_dir("finished");
    let summary = herd_summary(&["--steps", "30"], &out, 0);
    assert_eq!(summary["cleanup"]["files_left"].as_array().map(Vec::len), Some(0));
    assert_no_new_iceoryx2_files(&before);
    assert!(processes_mentioning(&out.display().to_string()).is_empty());
}

#[test]
fn sigint_and_sigterm_stop_the_run_with_exit_130_and_remove_its_shared_memory() {
    let _guard = exclusive();
    for (name, sig) in [("sigint", libc::SIGINT), ("sigterm", libc::SIGTERM)] {
        let before = iceoryx2_files();
        let out = out_dir(name);
        let out_text = out.display().to_string();
        let child = spawn_herd(&["--mode", "realtime", "--steps", "600", "--out", &out_text]);
        let pid = child.id();
        wait_for_lines(&out.join("trajectory.csv"), 10, Duration::from_secs(60));
        signal(pid, sig);
        let output = wait_limited(child, Duration::from_secs(20));
        let stderr = String::from_utf8_lossy(&output.stderr);
        // 130 = 128 + SIGINT, the shell's convention for an interrupted command (issue 19.7).
        assert_eq!(output.status.code(), Some(130), "{name}: {stderr}");
        assert!(stderr.contains("interrupted at step"), "{name}: {stderr}");
        assert!(wait_until_no_process_mentions(&out_text, Duration::from_secs(10)), "stage processes outlived herd");
        assert_no_new_iceoryx2_files(&before);
    }
}

/// A `herd run` SIGKILLed in its first milliseconds, while iceoryx2 creates its node,
/// used to leave node records that no later run removed (issue 19.1); the next run now
/// removes them, and its own prefix never meets a dead run's.
#[test]
fn runs_killed_in_their_first_milliseconds_leave_nothing_once_the_next_run_has_run() {
    let _guard = exclusive();
    let before = iceoryx2_files();
    let tag = format!("herd-e2e-{}-early-kill", std::process::id());
    for (i, ms) in [5, 10, 15, 20, 20, 20, 20, 20, 30, 50].iter().enumerate() {
        let out = out_dir(&format!("early-kill-{i}"));
        let mut child = spawn_herd(&["--steps", "30", "--out", &out.display().to_string()]);
        std::thread::sleep(Duration::from_millis(*ms));
        child.kill().unwrap();
        child.wait().unwrap();
    }
    // Stages a killed herd had started get SIGTERM from the kernel and wind down.
    assert!(wait_until_no_process_mentions(&tag, Duration::from_secs(20)), "stages outlived their herd");
    // A service a killed run left in creation is taken for stale once 5 s old.
    std::thread::sleep(Duration::from_secs(6));
    let out = out_dir("after-early-kills");
    herd_summary(&["--steps", "30"], &out, 0);
    assert_no_new_iceoryx2_files(&before);
}

#[test]
fn after_a_sigkilled_supervisor_the_next_run_leaves_no_shared_memory() {
    let _guard = exclusive();
    let before = iceoryx2_files();
    let out = out_dir("sigkill");
    let out_text = out.display().to_string();
    let mut child = spawn_herd(&["--mode", "realtime", "--steps", "600", "--out", &out_text]);
    wait_for_lines(&out.join("trajectory.csv"), 10, Duration::from_secs(60));
    signal(child.id(), libc::SIGKILL);
    child.wait().unwrap();
    // The orphaned stages get SIGTERM from the kernel (parent-death signal) and wind down.
    assert!(wait_until_no_process_mentions(&out_text, Duration::from_secs(10)), "orphaned stage processes remain");
    let next = out_dir("after-sigkill");
    let summary = herd_summary(&["--steps", "20"], &next, 0);
    assert_eq!(summary["steps"].as_u64(), Some(20));
    assert_no_new_iceoryx2_files(&before);
}

/// The leftover check counts only files that belong to nothing alive (issue 19.9): it holds
/// beside another constellation running on the host, and it still sees a leftover.
#[test]
fn the_leftover_check_holds_beside_another_live_constellation_and_still_sees_leftovers() {
    let _guard = exclusive();
    let before = iceoryx2_files();
    let other = out_dir("beside-other");
    let other_text = other.display().to_string();
    let child = spawn_herd(&["--mode", "realtime", "--steps", "600", "--out", &other_text]);
    wait_for_lines(&other.join("trajectory.csv"), 10, Duration::from_secs(60));
    let grown = iceoryx2_files();
    assert!(grown.difference(&before).count() > 20, "the other constellation's files are there");
    herd_summary(&["--steps", "30"], &out_dir("beside-mine"), 0);
    assert!(new_iceoryx2_leftovers(&before).is_empty(), "{:?}", new_iceoryx2_leftovers(&before));
    // A file of nothing alive is a leftover.
    let fake = std::path::PathBuf::from(format!("/dev/shm/iox2_{}_e2e_leftover.data", std::process::id()));
    std::fs::write(&fake, b"x").unwrap();
    let seen = new_iceoryx2_leftovers(&before);
    std::fs::remove_file(&fake).unwrap();
    assert_eq!(seen, vec![fake]);
    signal(child.id(), libc::SIGINT);
    let output = wait_limited(child, Duration::from_secs(20));
    assert_eq!(output.status.code(), Some(130), "{}", String::from_utf8_lossy(&output.stderr));
    assert_no_new_iceoryx2_files(&before);
}

/// A process killed between creating a service's dynamic config and sizing it leaves a
/// zero-size segment, on which iceoryx2 0.10's `Service::list` waits without end: a soak's
/// `herd run` hung in its shutdown on one that an early-killed run had left, until the
/// file was removed by hand. Such segments are swept now: a run beside one ends, and the
/// segment is gone.
#[test]
fn a_zero_size_segment_left_by_a_killed_process_does_not_hang_the_next_run() {
    use herding_runtime::{RunPrefix, RuntimeNode, Topic, TopicQos};
    let _guard = exclusive();
    let before = iceoryx2_files();
    let node = RuntimeNode::create(&RunPrefix::unique("e2e-half-made"), "maker").unwrap();
    let topic =
        Topic::<herding_services::messages::StepReportMsg>::open_or_create(&node, "probe", &TopicQos::default())
            .unwrap();
    let made: Vec<std::path::PathBuf> = iceoryx2_files()
        .difference(&before)
        .filter(|f| f.starts_with("/dev/shm") && f.extension().is_some_and(|e| e == "dynamic"))
        .cloned()
        .collect();
    assert!(!made.is_empty(), "the probe service has a dynamic config");
    // As its creator would have left it, killed before sizing it. This process never
    // touches the service again (its mapping is gone): it is forgotten, not dropped.
    for f in &made {
        std::fs::OpenOptions::new().write(true).open(f).unwrap().set_len(0).unwrap();
    }
    std::mem::forget(topic);
    std::mem::forget(node);
    let out = out_dir("beside-half-made");
    let child = spawn_herd(&["--steps", "20", "--out", &out.display().to_string()]);
    let output = wait_limited(child, Duration::from_secs(60));
    assert_eq!(output.status.code(), Some(0), "{}", String::from_utf8_lossy(&output.stderr));
    assert!(made.iter().all(|f| !f.exists()), "the abandoned segments were swept: {made:?}");
}
