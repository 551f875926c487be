//! A SIGKILLed run leaves its shared memory behind; the next run removes it.
//!
//! Alone in its own test binary: any node created on the host cleans dead
//! nodes, so a parallel test could hide the leak this test first asserts.

use crate::support::exclusive;
use std::io::BufRead;
use std::process::{Command, Stdio};
use std::time::Duration;

use super::common::{eventually, testnode};
use herding_runtime::node::RunPrefix;
use herding_runtime::supervisor::{RunFootprint, Supervisor, SupervisorConfig, dead_node_pids};

#[test]
fn a_sigkilled_runs_leftovers_are_removed_by_the_next_run() {
    let _guard = exclusive();
    let crashed = RunPrefix::unique("crashed");
    let mut echo = Command::new(testnode())
        .args(["echo", crashed.run_id(), "in", "out", "1"])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    std::io::BufReader::new(echo.stdout.take().unwrap()).read_line(&mut line).unwrap();
    assert_eq!(line, "ready\n", "echo never opened its topics");
    let mut footprint = RunFootprint::default();
    assert!(eventually(Duration::from_secs(2), || {
        footprint = RunFootprint::collect(&crashed);
        footprint.files().len() >= 10
    }));
    echo.kill().unwrap(); // SIGKILL: no cleanup by the process itself
    echo.wait().unwrap();
    let leaked = footprint.files();
    assert!(leaked.len() >= 10, "SIGKILL should leave files behind: {leaked:?}");
    assert_eq!(dead_node_pids(&crashed).len(), 1);

    let mut config = SupervisorConfig::new(RunPrefix::unique("next"));
    config.log_to_stderr = false;
    let next_prefix = config.prefix.clone();
    let supervisor = Supervisor::new(config, vec![]).unwrap();
    assert!(footprint.files().is_empty(), "left after the next run started: {:#?}", footprint.files());
    assert!(dead_node_pids(&crashed).is_empty());
    let next_footprint = RunFootprint::collect(&next_prefix);
    let report = supervisor.shutdown();
    assert!(report.files_left.is_empty());
    assert!(!next_footprint.is_empty());
    assert!(next_footprint.files().is_empty(), "{:#?}", next_footprint.files());
}
