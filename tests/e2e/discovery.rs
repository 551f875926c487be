//! A running constellation is visible to iceoryx2's own discovery, the records
//! `iox2 service list` reads: every topic of the run under its prefix while it runs,
//! nothing after.

use std::process::Command;
use std::time::{Duration, Instant};

use crate::support::*;
use herding_runtime::RunPrefix;
use herding_runtime::supervisor::{HEARTBEAT_TOPIC, START_TOPIC};
use herding_services::ports::names;

/// The topics of a constellation with direct estimates (ARCHITECTURE.md) and the
/// supervisor's two.
const TOPICS: [&str; 8] = [
    names::COMMAND,
    names::DECISION,
    names::ESTIMATE,
    names::OBSERVATION,
    names::STEP_REPORT,
    HEARTBEAT_TOPIC,
    START_TOPIC,
    names::WORLD_STATE,
];

#[test]
fn the_runs_services_are_listed_while_it_runs_and_gone_after() {
    let _guard = exclusive();
    let before = iceoryx2_files();
    let out = out_dir("discovery");
    let out_text = out.display().to_string();
    // Realtime at 15 Hz: 60 steps take 4 s, time enough to look.
    let child = spawn_herd(&["--mode", "realtime", "--steps", "60", "--out", &out_text]);
    // `herd run` names its run `run-<its pid>-0-<its start>` (RunPrefix::unique).
    let start = Instant::now();
    let mut ids = Vec::new();
    while ids.is_empty() && start.elapsed() < Duration::from_secs(30) {
        std::thread::sleep(Duration::from_millis(20));
        ids = RunPrefix::live_run_ids(&format!("run-{}-0-", child.id()));
    }
    assert_eq!(ids.len(), 1, "the run's id: {ids:?}");
    let prefix = RunPrefix::new(&ids[0]).unwrap();
    let mut expected: Vec<String> =
        TOPICS.iter().flat_map(|t| [prefix.service_name(t), format!("{}.event", prefix.service_name(t))]).collect();
    expected.sort();
    let start = Instant::now();
    let mut listed = Vec::new();
    while start.elapsed() < Duration::from_secs(30) && listed != expected {
        std::thread::sleep(Duration::from_millis(50));
        listed = prefix.live_services().unwrap();
    }
    assert_eq!(listed, expected, "the services iceoryx2 lists under {prefix} while the run runs");
    // iceoryx2's own command line, where it is installed, shows the same.
    if let Ok(cli) = Command::new("iox2").args(["service", "list"]).output() {
        let text = String::from_utf8_lossy(&cli.stdout);
        for name in &expected {
            assert!(text.contains(&format!("\"{name}\"")), "`iox2 service list` lacks {name}:\n{text}");
        }
    }
    let output = wait_limited(child, Duration::from_secs(120));
    assert_eq!(output.status.code(), Some(0), "{}", String::from_utf8_lossy(&output.stderr));
    assert_eq!(prefix.live_services().unwrap(), Vec::<String>::new(), "services left after the run");
    assert_no_new_iceoryx2_files(&before);
}
