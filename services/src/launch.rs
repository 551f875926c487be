//! Starting a whole constellation under the runtime's [`Supervisor`]: the resolved
//! constellation file, one child per process, the scheduled kills, the watch loop until
//! the plant has finished, the shutdown (which removes the run's shared memory), and
//! what every process left in the run folder.

use std::path::{Path, PathBuf};
use std::time::Duration;

use herding_policy::choice::Strategy;
use herding_runtime::clock::MonotonicTime;
use herding_runtime::{
    AwakeCores, AwakeReport, ChildSpec, LatencySummary, RestartPolicy, RunPrefix, Supervisor, SupervisorConfig,
    SupervisorReport,
};

use crate::constellation::{
    Constellation, ConstellationError, EXCHANGE_PROCESS, OBSERVER_PROCESS, Timing, TimingMode, defender_name,
};
use crate::hosts::BRIDGE_PROCESS;
use crate::stage::monitor::files;
use crate::stage::observer;
use crate::stage::plant::PlantSummary;
use crate::stats::ProcessStats;

/// The stage programs, as built by cargo into one target folder.
pub const PROGRAMS: [&str; 7] = ["plant", "sensing", "defender", "controller", "monitor", "exchange", "observer"];
/// What a host's bridge writes into the run folder when it ends (`[[host]]`).
pub const BRIDGE_SUMMARY: &str = "bridge.json";
/// The resolved constellation's file name in the run folder.
pub const RESOLVED_FILE: &str = "constellation.toml";
/// How long the other processes may take to end after the plant finished.
const WIND_DOWN: Duration = Duration::from_secs(10);

/// Why a constellation could not be run.
#[derive(Debug, thiserror::Error)]
pub enum LaunchError {
    /// The constellation's mission could not be built (scenario, faults, counts).
    #[error(transparent)]
    Constellation(#[from] ConstellationError),
    /// A stage program is not in the programs folder.
    #[error("the stage program `{program}` is missing at {path} (build it with `cargo build -p herding-services`)")]
    MissingProgram {
        /// The program's name, one of [`PROGRAMS`].
        program: &'static str,
        /// Where it was looked for.
        path: String,
    },
    /// The policy strategy's model could not be loaded.
    #[error(
        "the policy strategy needs a trained model at {model}: {reason} (train one with `herd train`, or set strategy = \"scripted\")"
    )]
    MissingModel {
        /// The model's checkpoint folder, or the shipped model's name when none is given.
        model: String,
        /// Why loading it failed.
        reason: String,
    },
    /// The team's credentials (`[link] user`, `password_file`) cannot be read.
    #[error("{0}")]
    Credentials(String),
    /// The output folder or a file in it could not be created or written.
    #[error("cannot prepare the output folder {path}: {source}")]
    Output {
        /// The folder or file that failed.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The supervisor could not be set up or could not start the processes.
    #[error("supervisor: {0}")]
    Supervisor(#[from] herding_runtime::supervisor::SupervisorError),
}

/// What a finished run left behind.
#[derive(Debug)]
pub struct RunResult {
    /// The run's unique id: its shared-memory names are `herd/<run-id>/...`.
    pub run_id: String,
    /// `plant.json` (None if the plant never finished).
    pub plant: Option<PlantSummary>,
    /// `latency.json` (None if the monitor never finished).
    pub latency: Option<LatencySummary>,
    /// What the supervisor did: final status, restarts, every child, the fault log.
    pub supervisor: SupervisorReport,
    /// How the cores were kept awake during the run (`timing.keep_cores_awake`).
    pub awake: AwakeReport,
    /// Every process incarnation's statistics.
    pub processes: Vec<ProcessStats>,
}

/// The folder of the stage programs: next to the running executable.
pub fn programs_next_to_current_exe() -> PathBuf {
    std::env::current_exe()
        .ok()
        .and_then(|exe| exe.parent().map(Path::to_path_buf))
        .unwrap_or_else(|| PathBuf::from("."))
}

fn program(bin_dir: &Path, name: &'static str) -> Result<PathBuf, LaunchError> {
    let path = bin_dir.join(name);
    if path.is_file() {
        Ok(path)
    } else {
        Err(LaunchError::MissingProgram { program: name, path: path.display().to_string() })
    }
}

fn output_error(path: &Path) -> impl FnOnce(std::io::Error) -> LaunchError + '_ {
    move |source| LaunchError::Output { path: path.display().to_string(), source }
}

/// How long a ready process may be silent before the supervisor takes it for hung,
/// SIGKILLs and restarts it. Every stage beats once a step.
/// - Realtime: the plant ticks every period whatever the others do, and no stage waits
///   longer than a period for an input, so a process silent for 30 periods (2 s at 15 Hz,
///   at least 2 s) is stopped or hung: a defender SIGSTOPped for 6 s is restarted.
/// - Lockstep: a stage waits up to two stall timeouts for an input, and a stage behind a
///   dead one waits behind it, so silence is normal for several stall timeouts.
fn heartbeat_timeout(timing: &Timing) -> Duration {
    match timing.mode {
        TimingMode::Realtime => (timing.period() * 30).max(Duration::from_secs(2)),
        TimingMode::Lockstep => {
            let stall = Duration::from_millis(timing.stall_timeout_ms);
            (stall * 5 + Duration::from_secs(5)).max(Duration::from_secs(10))
        }
    }
}

/// Runs `constellation` with the programs of `bin_dir`, writing into `out`.
pub fn launch(constellation: &Constellation, out: &Path, bin_dir: &Path) -> Result<RunResult, LaunchError> {
    let mission = constellation.mission()?;
    if let Err(e) = Strategy::load(constellation.strategy, constellation.model.as_deref()) {
        let model = match &constellation.model {
            Some(dir) => dir.display().to_string(),
            None => herding_policy::checkpoint::SHIPPED_MODEL_NAME.to_string(),
        };
        return Err(LaunchError::MissingModel { model, reason: e.to_string() });
    }
    let placement = constellation.placement(mission.defenders())?;
    let mut programs = Vec::new();
    for name in PROGRAMS {
        programs.push(program(bin_dir, name)?);
    }
    let bridge = if placement.is_bridged() { Some(program(bin_dir, BRIDGE_PROCESS)?) } else { None };
    if let Some(link) = constellation.link.as_ref().filter(|_| placement.is_bridged()) {
        link.credentials().map_err(LaunchError::Credentials)?;
    }
    std::fs::create_dir_all(out).map_err(output_error(out))?;
    let out = out.canonicalize().map_err(output_error(out))?;
    for stale in [
        PathBuf::from("plant.json"),
        PathBuf::from(files::SUMMARY),
        PathBuf::from("trajectory.csv"),
        PathBuf::from(observer::files::SUMMARY),
        PathBuf::from(observer::files::LIVE),
        PathBuf::from(BRIDGE_SUMMARY),
    ] {
        let _ = std::fs::remove_file(out.join(stale));
    }
    let _ = std::fs::remove_dir_all(ProcessStats::folder(&out));
    let resolved = out.join(RESOLVED_FILE);
    std::fs::write(&resolved, constellation.to_toml()).map_err(output_error(&resolved))?;

    let common =
        ["--constellation".to_string(), resolved.display().to_string(), "--out".into(), out.display().to_string()];
    let spec = |name: String, program: &Path, restart: RestartPolicy| {
        ChildSpec::new(name, program).args(common.clone()).restart(restart)
    };
    let policy = constellation.restart;
    let here = |name: &str| placement.runs_here(name);
    let mut children = Vec::new();
    // A restarted plant would start the mission over: it is never restarted.
    if here("plant") {
        children.push(spec("plant".into(), &programs[0], RestartPolicy::NEVER));
    }
    if here("sensing") {
        children.push(spec("sensing".into(), &programs[1], policy));
    }
    if here(EXCHANGE_PROCESS) {
        children.push(spec(EXCHANGE_PROCESS.into(), &programs[5], policy));
    }
    for i in placement.local_defenders() {
        children.push(spec(defender_name(i), &programs[2], policy).args(["--index".to_string(), i.to_string()]));
    }
    if here("controller") {
        children.push(spec("controller".into(), &programs[3], policy));
    }
    if here("monitor") {
        children.push(spec("monitor".into(), &programs[4], policy));
    }
    if placement.has_observer() {
        // A restarted recorder would start its file over: it is never restarted.
        children.push(spec(OBSERVER_PROCESS.into(), &programs[6], RestartPolicy::NEVER));
    }
    if let Some(bridge) = &bridge {
        // A restarted bridge reconnects (the other hosts hold the messages it missed as lost).
        children.push(spec(BRIDGE_PROCESS.into(), bridge, policy));
    }

    let prefix = RunPrefix::unique("run");
    let run_id = prefix.run_id().to_string();
    let mut config = SupervisorConfig::new(prefix);
    config.ready_timeout = Duration::from_secs(60);
    config.heartbeat_timeout = Some(heartbeat_timeout(&constellation.timing));
    let mut supervisor = Supervisor::new(config, children)?;
    // Each process kills itself on its own step (StageProcess::inject_faults), so that
    // a kill lands on its step in lockstep too; the supervisor logs it and restarts.
    supervisor.expect_kills(mission.faults.kills().iter().filter(|k| placement.runs_here(&k.process)).cloned());
    // Held from before the first child starts (its start-up connects and warms up) to
    // after the last has ended.
    let method = constellation.timing.keep_cores_awake;
    let awake = AwakeCores::hold(method).map_err(|e| {
        eprintln!("warning: timing.keep_cores_awake = \"{}\": {e}; the run goes on without", method.name());
        AwakeReport::refused(method, &e)
    });
    if let Err(e) = supervisor.start() {
        let _ = supervisor.shutdown();
        return Err(e.into());
    }
    // The host of the plant ends with the mission; another ends when its bridge saw the end.
    let plant_file = out.join(if placement.has_plant() { "plant.json" } else { BRIDGE_SUMMARY });
    let mut plant_done_at: Option<MonotonicTime> = None;
    supervisor.run_until(|_| {
        if plant_done_at.is_none() && plant_file.exists() {
            plant_done_at = Some(MonotonicTime::now());
        }
        plant_done_at.is_some_and(|t| MonotonicTime::now().saturating_since(t) > WIND_DOWN)
    });
    let report = supervisor.shutdown();
    let awake = awake.map_or_else(|refused| refused, AwakeCores::release);
    let plant = PlantSummary::read(&out).ok();
    let latency =
        std::fs::read_to_string(out.join(files::SUMMARY)).ok().and_then(|text| serde_json::from_str(&text).ok());
    Ok(RunResult { run_id, plant, latency, supervisor: report, awake, processes: ProcessStats::read_all(&out) })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_realtime_process_silent_for_thirty_periods_is_taken_for_hung_a_lockstep_one_much_later() {
        let realtime = Timing { mode: TimingMode::Realtime, ..Timing::default() };
        let close = |a: Duration, b: Duration| a.abs_diff(b) < Duration::from_micros(1);
        assert!(close(heartbeat_timeout(&realtime), Duration::from_secs(2)), "{:?}", heartbeat_timeout(&realtime));
        let slow = Timing { mode: TimingMode::Realtime, rate_hz: 5.0, ..Timing::default() };
        assert!(close(heartbeat_timeout(&slow), Duration::from_secs(6)));
        let fast = Timing { mode: TimingMode::Realtime, rate_hz: 100.0, ..Timing::default() };
        assert_eq!(heartbeat_timeout(&fast), Duration::from_secs(2));
        assert_eq!(heartbeat_timeout(&Timing::default()), Duration::from_secs(15));
    }
}
