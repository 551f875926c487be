//! The defects the probing of issue 19 found, each reproduced: a killed plant, a
//! required latency budget, input that used to be accepted without a word.

use std::time::Duration;

use crate::support::*;

/// A killed plant ends the run (a restarted plant would start the mission over). The
/// log says it is never restarted (not "no restarts left", which suggests restarts
/// were used), and summary.json counts the steps that ran, not 0.
#[test]
fn a_killed_plant_is_said_never_to_restart_and_the_summary_keeps_the_steps_that_ran() {
    let _guard = exclusive();
    let before = iceoryx2_files();
    let out = out_dir("kill-plant");
    let file = constellation_with(&out, "[[fault]]\nkill = { process = \"plant\", step = 20 }\n");
    let output = herd(&[&file, "--steps", "100", "--out", &out.display().to_string()]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("plant") && stderr.contains("never restarted"), "{stderr}");
    assert!(!stderr.contains("no restarts left"), "{stderr}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["outcome"], "error", "{summary}");
    assert!(summary["steps"].as_u64().unwrap() >= 19, "steps: {}", summary["steps"]);
    assert_eq!(summary["restart_count"], 0);
    assert_no_new_iceoryx2_files(&before);
}

/// A step stalled for 100 ms misses the 66.7 ms budget: without `--require-budget` the
/// delivered mission exits 0 with the verdict in summary.json; with it, exit 3.
#[test]
fn a_required_budget_that_is_missed_exits_3_and_says_so_in_the_summary() {
    let _guard = exclusive();
    let out = out_dir("budget");
    let file = constellation_with(&out, "[[fault]]\ndelay = { process = \"sensing\", step = 5, delay_ms = 100 }\n");
    let summary = herd_summary(&[&file, "--steps", "20"], &out, 0);
    assert_eq!((summary["budget_required"].as_bool(), summary["budget_met"].as_bool()), (Some(false), Some(false)));
    let summary = herd_summary(&[&file, "--steps", "20", "--require-budget"], &out, 3);
    assert_eq!((summary["budget_required"].as_bool(), summary["budget_met"].as_bool()), (Some(true), Some(false)));
    assert_eq!(summary["outcome"], "step-limit");
    // Without the stall the same run meets it (lockstep steps take about a millisecond).
    let summary = herd_summary(&["--steps", "20", "--require-budget"], &out, 0);
    assert_eq!(summary["budget_met"].as_bool(), Some(true), "{}", summary["latency"]);
}

/// Input that used to be accepted: each is refused up front with exit 2, naming the key.
#[test]
fn faults_on_missing_processes_absurd_rates_steps_and_backoffs_are_refused_before_anything_starts() {
    let _guard = shared();
    let out = out_dir("refused");
    let cases = [
        ("[[fault]]\nkill = { process = \"defender-99\", step = 10 }\n", "\"defender-99\""),
        ("[[fault]]\nkill = { process = \"navigator\", step = 10 }\n", "\"navigator\""),
        ("[restart]\nmax = 3\nwindow_s = -1.0\nbackoff_ms = 50\n", "restart.window_s"),
        ("[restart]\nmax = 3\nwindow_s = 10.0\nbackoff_ms = 86400000\n", "restart.backoff_ms"),
    ];
    for (i, (extra, needle)) in cases.iter().enumerate() {
        let file = out.join(format!("case-{i}.toml"));
        std::fs::write(&file, format!("scenario = \"train\"\n{extra}")).unwrap();
        let output = herd_cli(&["run", &file.display().to_string(), "--out", &out.display().to_string()]);
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(2), "{extra}: {stderr}");
        assert!(stderr.contains(needle) && stderr.contains(&format!("case-{i}.toml")), "{extra}: {stderr}");
    }
    for (args, needle) in [
        (vec!["run", "--rate", "1e9", "--mode", "realtime"], "timing.rate_hz"),
        (vec!["run", "--set", "model.dt=1e308"], "model.dt"),
        (vec!["sim", "--set", "model.dt=1e308"], "model.dt"),
    ] {
        let output = herd_cli(&args);
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(needle), "{args:?}: {stderr}");
    }
}

/// The pid of the defender process with `index` of the run writing into `out`.
fn defender_pid(out: &str, index: usize) -> Option<i32> {
    let index = index.to_string();
    live_processes().into_iter().find_map(|(pid, args)| {
        let is_defender = args.first().is_some_and(|p| p.ends_with("/defender"));
        let index_at = args.iter().position(|a| a == "--index");
        let has_index = index_at.and_then(|i| args.get(i + 1)).is_some_and(|i| *i == index);
        (is_defender && has_index && args.iter().any(|a| a == out)).then_some(pid)
    })
}

/// A defender SIGSTOPped for 6 s in a realtime run is silent, so the supervisor takes it
/// for hung after 30 periods (2 s), SIGKILLs and restarts it (issue 19.6: it used to
/// be left stopped, with 0 restarts).
#[test]
fn a_stopped_defender_in_a_realtime_run_is_restarted() {
    let _guard = exclusive();
    let before = iceoryx2_files();
    let out = out_dir("sigstop");
    let out_text = out.display().to_string();
    let child = spawn_herd(&["--mode", "realtime", "--steps", "180", "--out", &out_text]);
    wait_for_lines(&out.join("trajectory.csv"), 30, Duration::from_secs(60));
    let pid = defender_pid(&out_text, 2).expect("defender-2 runs");
    signal(pid as u32, libc::SIGSTOP);
    std::thread::sleep(Duration::from_secs(6));
    signal(pid as u32, libc::SIGCONT); // if it was not restarted, it goes on from here
    let output = wait_limited(child, Duration::from_secs(60));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(matches!(output.status.code(), Some(0 | 1)), "{stderr}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let restarts = summary["restarts"].as_array().unwrap();
    assert!(
        restarts
            .iter()
            .any(|r| r["process"] == "defender-2" && r["cause"].to_string().to_lowercase().contains("heartbeat")),
        "restarts: {restarts:?}\n{stderr}"
    );
    assert_no_new_iceoryx2_files(&before);
}

/// The default run starts its defenders from perturbed estimates (issue 19.8), so that
/// they negotiate, and lost estimates change the trajectory: `--loss 0.6` used to give
/// the lossless run's trajectory bit for bit.
#[test]
fn packet_loss_changes_the_default_runs_trajectory() {
    let _guard = exclusive();
    let (lossless, lossy) = (out_dir("lossless"), out_dir("lossy"));
    herd_summary(&["--steps", "60"], &lossless, 0);
    let summary = herd_summary(&["--steps", "60", "--loss", "0.6"], &lossy, 0);
    assert!(summary["links"]["lost"].as_u64().unwrap() > 0, "{}", summary["links"]);
    let read = |dir: &std::path::Path| std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
    let (a, b) = (read(&lossless), read(&lossy));
    assert_eq!(a.lines().count(), b.lines().count());
    assert_ne!(a, b, "60 % loss left the trajectory as it was");
    // Lockstep and seeded: the lossy run repeats itself.
    let again = out_dir("lossy-again");
    herd_summary(&["--steps", "60", "--loss", "0.6"], &again, 0);
    assert_eq!(read(&again), b);
}

/// A defender that misses the navigation broadcast predicts it (issue 19.2):
/// `--broadcast-loss` changes the trajectory, is counted, and repeats itself in lockstep.
#[test]
fn broadcast_loss_changes_the_trajectory_and_repeats_itself() {
    let _guard = exclusive();
    let (lossless, lossy, again) =
        (out_dir("broadcast-lossless"), out_dir("broadcast-lossy"), out_dir("broadcast-again"));
    herd_summary(&["--steps", "60"], &lossless, 0);
    let summary = herd_summary(&["--steps", "60", "--broadcast-loss", "0.5"], &lossy, 0);
    let missed = summary["links"]["broadcasts_missed"].as_u64().unwrap();
    // 8 defenders x 59 steps that have a broadcast to predict from, half of them missed.
    assert!((150..330).contains(&missed), "{missed} broadcasts missed of 472 at p = 0.5");
    let read = |dir: &std::path::Path| std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
    assert_ne!(read(&lossless), read(&lossy), "a lost broadcast left the trajectory as it was");
    herd_summary(&["--steps", "60", "--broadcast-loss", "0.5"], &again, 0);
    assert_eq!(read(&again), read(&lossy));
}

/// A kill fires on its step, and lockstep stays deterministic with it (issue 19.2: a
/// kill at step 10 used to fire at steps 10, 100, 90, 144 and 27 in five runs): two
/// runs of one constellation file with a kill at step 10 write identical trajectories.
#[test]
fn two_lockstep_runs_with_a_kill_at_step_10_write_identical_trajectories() {
    let _guard = exclusive();
    let before = iceoryx2_files();
    let dir = out_dir("kill-twice");
    let file = constellation_with(&dir, "[[fault]]\nkill = { process = \"defender-2\", step = 10 }\n");
    let mut trajectories = Vec::new();
    for run in 0..2 {
        let out = dir.join(format!("run-{run}"));
        let summary = herd_summary(&[&file, "--steps", "60"], &out, 0);
        let kills: Vec<_> =
            summary["faults"]["records"].as_array().unwrap().iter().filter(|r| r["kind"] == "kill").collect();
        assert_eq!(kills.len(), 1, "{}", summary["faults"]);
        assert_eq!(kills[0]["step"], 10, "{}", summary["faults"]);
        assert_eq!(summary["restart_count"], 1);
        trajectories.push(std::fs::read_to_string(out.join("trajectory.csv")).unwrap());
    }
    assert_eq!(trajectories[0].lines().count(), 61);
    assert!(trajectories[0] == trajectories[1], "the two runs' trajectories differ");
    assert_no_new_iceoryx2_files(&before);
}
