//! The supervisor with real child processes (src/bin/testnode.rs `child`).

use crate::support::exclusive;
use std::time::Duration;

use super::common::{assert_no_files_left, testnode};
use herding_runtime::fault::{FaultEvent, KillSpec};
use herding_runtime::node::RunPrefix;
use herding_runtime::supervisor::{
    ChildSpec, DeathCause, RestartPolicy, RunFootprint, Supervisor, SupervisorConfig, SupervisorError, SupervisorStatus,
};

fn child(name: &str) -> ChildSpec {
    ChildSpec::new(name, testnode()).args(["child"])
}

fn config(tag: &str) -> SupervisorConfig {
    let mut config = SupervisorConfig::new(RunPrefix::unique(tag));
    config.log_to_stderr = false;
    config
}

#[test]
fn a_killed_child_is_restarted_counted_and_logged_with_its_step() {
    let _guard = exclusive();
    let config = config("restart");
    let prefix = config.prefix.clone();
    let mut supervisor = Supervisor::new(config, vec![child("a"), child("b")]).unwrap();
    supervisor.schedule_kills([KillSpec { process: "b".into(), step: 10 }]);
    supervisor.start().unwrap();
    let first_pid = supervisor.pid("b").unwrap();
    let footprint = RunFootprint::collect(&prefix);
    let status = supervisor.run_until(|s| s.restart_count("b") == 1 && s.is_ready("b") && s.current_step() > Some(15));
    assert_eq!(status, SupervisorStatus::Running);
    assert_ne!(supervisor.pid("b"), Some(first_pid));
    let report = supervisor.shutdown();
    assert_eq!(report.restarts.len(), 1);
    let restart = &report.restarts[0];
    assert_eq!(restart.process, "b");
    assert_eq!(restart.attempt, 1);
    assert_eq!(restart.cause, DeathCause::Signaled { signal: 9 });
    assert!(restart.step.is_some_and(|s| (10..15).contains(&s)), "{:?}", restart.step);
    let kinds: Vec<&FaultEvent> = report.fault_log.records.iter().map(|r| &r.event).collect();
    assert_eq!(
        kinds,
        [&FaultEvent::Kill { process: "b".into() }, &FaultEvent::Restart { process: "b".into(), attempt: 1 }]
    );
    assert!(report.fault_log.records[0].step >= 10);
    assert!(report.stragglers_killed.is_empty(), "children honour SIGTERM");
    assert!(report.children.iter().all(|c| c.end == Some(DeathCause::Exited { code: 0 })), "{:?}", report.children);
    assert!(report.files_left.is_empty(), "{:?}", report.files_left);
    assert_no_files_left(&footprint, &prefix);
}

#[test]
fn a_silent_child_is_killed_after_the_heartbeat_timeout_and_restarted() {
    let _guard = exclusive();
    let mut config = config("hang");
    config.heartbeat_timeout = Some(Duration::from_millis(300));
    let prefix = config.prefix.clone();
    let hanging = child("h").env("HERD_TEST_HANG_AT", "3");
    let mut supervisor = Supervisor::new(config, vec![hanging]).unwrap();
    supervisor.start().unwrap();
    let footprint = RunFootprint::collect(&prefix);
    supervisor.run_until(|s| s.restart_count("h") == 1 && s.is_ready("h"));
    let report = supervisor.shutdown();
    assert_eq!(report.restarts[0].cause, DeathCause::HeartbeatTimeout);
    assert_eq!(report.restarts[0].step, Some(2), "last step beaten before hanging at 3");
    assert_no_files_left(&footprint, &prefix);
}

#[test]
fn children_that_finish_end_the_run_without_restarts() {
    let _guard = exclusive();
    let config = config("finish");
    let prefix = config.prefix.clone();
    let short = |n: &str| child(n).env("HERD_TEST_STEPS", "5").env("HERD_TEST_PERIOD_MS", "10");
    let mut supervisor = Supervisor::new(config, vec![short("x"), short("y")]).unwrap();
    supervisor.start().unwrap();
    let footprint = RunFootprint::collect(&prefix);
    let status = supervisor.run_until(|_| false);
    assert_eq!(status, SupervisorStatus::AllFinished);
    let report = supervisor.shutdown();
    assert!(report.restarts.is_empty());
    assert_eq!(report.last_step, Some(5));
    assert_no_files_left(&footprint, &prefix);
}

#[test]
fn a_child_that_waits_for_the_start_signal_begins_only_after_every_child_is_ready() {
    let _guard = exclusive();
    let config = config("startgate");
    let prefix = config.prefix.clone();
    let logs = std::env::temp_dir().join(format!("herd-startgate-{}", std::process::id()));
    std::fs::create_dir_all(&logs).unwrap();
    let logged = |n: &str| {
        child(n)
            .env("HERD_TEST_STEPS", "5")
            .env("HERD_TEST_PERIOD_MS", "10")
            .env("HERD_TEST_LOG_DIR", logs.display().to_string())
    };
    let pacer = logged("pacer").env("HERD_TEST_WAIT_START", "1");
    let slow = logged("slow").env("HERD_TEST_READY_AFTER_MS", "300");
    let mut supervisor = Supervisor::new(config, vec![pacer, slow]).unwrap();
    supervisor.start().unwrap();
    let footprint = RunFootprint::collect(&prefix);
    let status = supervisor.run_until(|_| false);
    assert_eq!(status, SupervisorStatus::AllFinished);
    let report = supervisor.shutdown();
    assert!(report.restarts.is_empty());
    let time = |file: &str| -> u64 {
        let path = logs.join(file);
        std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display())).parse().unwrap()
    };
    let (pacer_ready, pacer_start, slow_ready) = (time("pacer.ready"), time("pacer.start"), time("slow.ready"));
    assert!(
        slow_ready >= pacer_ready + 200_000_000,
        "the slow child was ready {} ms after the pacer",
        (slow_ready as i64 - pacer_ready as i64) / 1_000_000
    );
    assert!(
        pacer_start > slow_ready,
        "the pacer started {} ms before the slow child was ready",
        (slow_ready as i64 - pacer_start as i64) / 1_000_000
    );
    std::fs::remove_dir_all(&logs).unwrap();
    assert_no_files_left(&footprint, &prefix);
}

#[test]
fn a_failing_child_without_restarts_left_makes_the_supervisor_give_up() {
    let _guard = exclusive();
    let config = config("giveup");
    let failing = child("f")
        .env("HERD_TEST_STEPS", "3")
        .env("HERD_TEST_PERIOD_MS", "10")
        .env("HERD_TEST_EXIT_CODE", "3")
        .restart(RestartPolicy { max: 1, window_s: 60.0, backoff_ms: 10 });
    let mut supervisor = Supervisor::new(config, vec![failing]).unwrap();
    supervisor.start().unwrap();
    let status = supervisor.run_until(|_| false);
    assert_eq!(status, SupervisorStatus::GaveUp { process: "f".into(), cause: DeathCause::Exited { code: 3 } });
    let report = supervisor.shutdown();
    assert_eq!(report.restarts.len(), 1, "one restart allowed, then give up");
    assert!(report.files_left.is_empty());
}

#[test]
fn a_child_that_never_reports_ready_is_named_in_the_error() {
    let _guard = exclusive();
    let mut config = config("notready");
    config.ready_timeout = Duration::from_millis(400);
    config.shutdown_grace = Duration::from_millis(300);
    let sleeper = ChildSpec::new("sleeper", "/bin/sleep").args(["30"]).restart(RestartPolicy::NEVER);
    let mut supervisor = Supervisor::new(config, vec![child("ok"), sleeper]).unwrap();
    match supervisor.start() {
        Err(SupervisorError::NotReady { missing }) => assert_eq!(missing, ["sleeper"]),
        Err(SupervisorError::GaveUpDuringStart { process, cause }) => {
            assert_eq!((process.as_str(), cause), ("sleeper", DeathCause::ReadyTimeout));
        }
        other => panic!("{other:?}"),
    }
    let report = supervisor.shutdown();
    assert!(report.children.iter().all(|c| c.end.is_some()));
}

#[test]
fn duplicate_names_are_refused() {
    let _guard = exclusive();
    let err = Supervisor::new(config("dup"), vec![child("a"), child("a")]).unwrap_err();
    assert!(matches!(err, SupervisorError::DuplicateName(n) if n == "a"));
}
