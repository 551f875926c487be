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
fn sigint_stops_the_run_with_exit_2_and_removes_its_shared_memory() {
    let _guard = exclusive();
    let before = iceoryx2_files();
    let out = out_dir("sigint");
    let out_text = out.display().to_string();
    let child = spawn_herd(&["--mode", "realtime", "--steps", "600", "--out", &out_text]);
    let pid = child.id();
    wait_for_lines(&out.join("trajectory.csv"), 10, Duration::from_secs(60));
    signal(pid, libc::SIGINT);
    let output = wait_limited(child, Duration::from_secs(20));
    assert_eq!(output.status.code(), Some(2), "{}", String::from_utf8_lossy(&output.stderr));
    assert!(wait_until_no_process_mentions(&out_text, Duration::from_secs(10)), "stage processes outlived herd");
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
