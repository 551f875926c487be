//! `herd run [CONSTELLATION.toml]`: the mission as a constellation of processes (plant,
//! sensing, one per defender, controller, monitor) under the runtime's supervisor.
//!
//! Writes into `--out` (default `out/run`): `summary.json`, `trajectory.csv`,
//! `latency.json`, `latency.hlog` (HdrHistogram interval log), `latency_percentiles.csv`,
//! the figure `latency.png`/`latency.svg`, the resolved `constellation.toml` and each
//! process's statistics under `processes/`. Exit code: 0 delivered (or the `--steps`
//! limit reached), 1 breach or timeout, 2 an error, 3 the budget was required
//! (`--require-budget`) and missed, 130 interrupted.
//!
//! A constellation spread over several hosts (`[[host]]`) runs `herd run FILE --host NAME`
//! on each: the plant's host writes the files above, another host its `bridge.json` and
//! the statistics of its processes, and exits with the mission's end as its bridge saw it.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use herding_runtime::fault::PacketLossSpec;
use herding_runtime::supervisor::{SupervisorError, SupervisorStatus};
use herding_runtime::{AwakeReport, FaultSpec, KeepAwake, LatencySummary};
use herding_services::constellation::{Constellation, EstimateExchange, TimingMode};
use herding_services::hosts::{BridgeSummary, Placement};
use herding_services::launch::{BRIDGE_SUMMARY, LaunchError, RunResult, launch, programs_next_to_current_exe};
use herding_services::stage::monitor::files;
use herding_services::stage::observer::{self, ObserverSummary};
use herding_services::summary::MissionReport;

use super::{Verdict, print, wrote};
use crate::figures::{self, latency::LatencyFigure, latency::read_percentiles};
use crate::mission::{load_strategy, print_team_note};

/// `herd run`.
#[derive(Debug, Clone, Args)]
pub struct RunArgs {
    /// The constellation file (default: the embedded scenarios/constellation.toml:
    /// train scenario, 8 + 3, lockstep, seed 0).
    #[arg(value_name = "CONSTELLATION.toml")]
    pub constellation: Option<PathBuf>,
    /// Output folder (created if missing).
    #[arg(long, default_value = "out/run", value_name = "DIR")]
    pub out: PathBuf,
    /// Timing mode (overrides the file).
    #[arg(long, value_enum)]
    pub mode: Option<TimingMode>,
    /// Realtime step rate, Hz (overrides the file).
    #[arg(long, value_name = "HZ")]
    pub rate: Option<f64>,
    /// Stop after N steps even if the mission goes on.
    #[arg(long, value_name = "N")]
    pub steps: Option<u64>,
    /// A latency soak: keep stepping after the outcome until --steps (which it needs).
    #[arg(long, requires = "steps")]
    pub soak: bool,
    /// Defenders and controller poll for their step's messages this long (yielding the
    /// core between polls) before they sleep, µs; 0 sleeps at once (overrides the file).
    #[arg(long, value_name = "US")]
    pub collect_poll_us: Option<u64>,
    /// Run the stage processes under SCHED_FIFO at this priority, 1-99, with their
    /// memory locked; 0: normal scheduling (overrides the file; needs root).
    #[arg(long, value_name = "PRIO")]
    pub realtime_priority: Option<u8>,
    /// Keep the cores from halting during the run: idle-poll (a 0 us wake-up latency
    /// request, needs root) or spin (a SCHED_IDLE spinning thread per core); off leaves
    /// them to the kernel (overrides the file). For 15 Hz soaks on a virtual machine.
    #[arg(long, value_enum, value_name = "HOW")]
    pub keep_cores_awake: Option<KeepAwake>,
    /// How the estimates travel: direct (every defender to every defender) or relay
    /// (through an exchange process, one batch a step: for large teams) (overrides the file).
    #[arg(long, value_enum, value_name = "HOW")]
    pub estimate_exchange: Option<EstimateExchange>,
    /// Bernoulli packet loss on the defender links (replaces the file's packet_loss).
    #[arg(long, value_name = "P")]
    pub loss: Option<f64>,
    /// Bernoulli loss of the navigation broadcast, per defender (replaces the file's
    /// broadcast_loss); a defender that misses it predicts it from the last one it heard.
    #[arg(long, value_name = "P")]
    pub broadcast_loss: Option<f64>,
    /// A builtin scenario name or scenario file (overrides the file's), e.g. `scale-50v20`.
    #[arg(long, value_name = "NAME|FILE")]
    pub scenario: Option<String>,
    /// Mission seed (overrides the file).
    #[arg(long, value_name = "S")]
    pub seed: Option<u64>,
    /// A scenario override `key.path=value` added to the file's; may be repeated.
    #[arg(long = "set", value_name = "KEY.PATH=VALUE")]
    pub overrides: Vec<String>,
    /// Require the latency budget: a run whose monitor's verdict is not "pass" (a step
    /// over one period, or a missed deadline) exits with status 3 even when the mission
    /// succeeded (overrides the file's timing.require_budget).
    #[arg(long)]
    pub require_budget: bool,
    /// Print the processes and topics of the constellation before running.
    #[arg(long)]
    pub print_graph: bool,
    /// Record every message of the run into an MCAP file (default `run.mcap` in the output
    /// folder), with the scene and latency channels for Foxglove; `herd replay` reads it.
    /// Give the file as `--record=FILE`.
    #[arg(long, value_name = "FILE", num_args = 0..=1, require_equals = true, default_missing_value = "run.mcap")]
    pub record: Option<PathBuf>,
    /// Serve the running constellation to Foxglove (Open connection, Foxglove WebSocket)
    /// on ADDR, host:port (default 127.0.0.1:8765, this machine only; port 0 takes any
    /// free port, written to live.json in the output folder).
    /// Give the address as `--live=ADDR`.
    #[arg(long, value_name = "ADDR", num_args = 0..=1, require_equals = true, default_missing_value = "127.0.0.1:8765")]
    pub live: Option<String>,
    /// Which of the constellation's `[[host]]` entries this machine is (overrides the
    /// file's this_host): it starts the stages placed here and a bridge that carries the
    /// topics to the other hosts over Zenoh. Run `herd run FILE --host NAME` on each host.
    #[arg(long, value_name = "NAME")]
    pub host: Option<String>,
}

/// The constellation of the arguments: the file (or the embedded default) with the
/// command-line overrides applied, validated.
pub fn constellation_of(args: &RunArgs) -> Result<Constellation> {
    let mut c = match &args.constellation {
        Some(path) => Constellation::load(path)?,
        None => Constellation::default_embedded(),
    };
    if let Some(mode) = args.mode {
        c.timing.mode = mode;
    }
    if let Some(rate) = args.rate {
        c.timing.rate_hz = rate;
    }
    if let Some(steps) = args.steps {
        if steps == 0 {
            bail!("--steps must be at least 1");
        }
        c.timing.steps = Some(steps);
    }
    if let Some(seed) = args.seed {
        c.seed = seed;
    }
    c.timing.soak |= args.soak;
    c.timing.require_budget |= args.require_budget;
    if let Some(us) = args.collect_poll_us {
        c.timing.collect_poll_us = us;
    }
    if let Some(priority) = args.realtime_priority {
        c.timing.realtime_priority = priority;
    }
    if let Some(how) = args.keep_cores_awake {
        c.timing.keep_cores_awake = how;
    }
    if let Some(how) = args.estimate_exchange {
        c.timing.estimate_exchange = how;
    }
    if let Some(scenario) = &args.scenario {
        c.scenario = scenario.clone();
    }
    if let Some(p) = args.loss {
        c.faults.retain(|f| !matches!(f, FaultSpec::PacketLoss(_)));
        c.faults.push(FaultSpec::PacketLoss(PacketLossSpec::bernoulli(p, c.seed)));
    }
    if let Some(p) = args.broadcast_loss {
        c.faults.retain(|f| !matches!(f, FaultSpec::BroadcastLoss(_)));
        c.faults.push(FaultSpec::BroadcastLoss(PacketLossSpec::bernoulli(p, c.seed)));
    }
    c.overrides.extend(args.overrides.iter().cloned());
    if let Some(file) = &args.record {
        c.observe.record = Some(file.clone());
    }
    if let Some(address) = &args.live {
        c.observe.live = Some(address.clone());
    }
    if let Some(host) = &args.host {
        c.this_host = Some(host.clone());
    }
    c.validate("the command line")?;
    Ok(c)
}

fn graph_text(c: &Constellation, defenders: usize) -> String {
    let estimates = match c.timing.estimate_exchange {
        EstimateExchange::Direct => "defender-i --estimate--> defenders within r_com, monitor\n".to_string(),
        EstimateExchange::Relay => format!(
            "defender-i --estimate--> exchange, monitor\n\
             exchange --estimate_batch--> defender-0..{last} (each keeps its neighbours'), monitor\n",
            last = defenders.saturating_sub(1)
        ),
    };
    let exchange = if c.timing.estimate_exchange == EstimateExchange::Relay { ", exchange" } else { "" };
    format!(
        "constellation {name}: {n} defender processes\n\
         plant --world_state--> sensing, controller, monitor\n\
         sensing --observation--> defender-0..{last}{exchange}, plant, monitor\n\
         {estimates}\
         defender-i --decision--> controller, plant, monitor\n\
         controller --command--> plant, monitor\n\
         plant --step_report--> monitor\n\
         processes: {processes}\n",
        name = c.name,
        n = defenders,
        last = defenders.saturating_sub(1),
        processes = c.process_names(defenders).join(", ")
    )
}

/// Runs `herd run`.
pub fn run(args: &RunArgs) -> Result<Verdict> {
    let constellation = constellation_of(args)?;
    let mission = constellation.mission()?;
    if args.print_graph {
        print(&graph_text(&constellation, mission.defenders()))?;
    }
    if let Ok(strategy) = load_strategy(constellation.strategy, constellation.model.as_deref()) {
        print_team_note(&strategy, &mission.scenario);
    }
    let result = match launch(&constellation, &args.out, &programs_next_to_current_exe()) {
        Err(LaunchError::Supervisor(SupervisorError::Terminated)) => {
            eprintln!("interrupted while the processes were starting; they were stopped and cleaned up");
            return Ok(Verdict::Interrupted);
        }
        other => other?,
    };
    let out = args.out.as_path();
    let placement = constellation.placement(mission.defenders())?;
    if !placement.has_plant() {
        return host_without_plant(&constellation, &placement, &result, out);
    }
    let summary = MissionReport::of_run(&constellation, &mission, &result);
    let run = summary.run.as_ref().context("a run's report has its run details")?;
    let path = out.join("summary.json");
    std::fs::write(&path, serde_json::to_string_pretty(&summary)? + "\n")
        .with_context(|| format!("cannot write {}", path.display()))?;
    let mut written = vec![path, out.join("trajectory.csv"), out.join(files::SUMMARY), out.join(files::INTERVAL_LOG)];
    let percentiles = out.join(files::PERCENTILES);
    if percentiles.is_file() {
        let curves = read_percentiles(&percentiles)?;
        let title = format!(
            "{} ({} + {}, {}): latency percentiles",
            constellation.name,
            mission.defenders(),
            mission.attackers(),
            constellation.timing.mode.name()
        );
        let budget_us = constellation.timing.budget().as_micros() as f64;
        written.extend(figures::save(&LatencyFigure { title, curves, budget_us }, out, "latency")?);
    }

    let mut report = format!(
        "{}: {} after {} steps ({} + {}, {}, seed {}), {} restart(s)\n",
        constellation.name,
        summary.mission.outcome,
        summary.mission.steps,
        mission.defenders(),
        mission.attackers(),
        constellation.timing.mode.name(),
        constellation.seed,
        run.restart_count
    );
    let links = &run.links;
    if links.lost > 0 {
        report.push_str(&format!(
            "links: {} delivered, {} lost ({:.1} %), {} late\n",
            links.delivered,
            links.lost,
            100.0 * links.drop_rate,
            links.late
        ));
    }
    if let Some(latency) = &run.latency {
        report.push_str(&latency_table(latency));
    }
    report.push_str(&awake_line(&run.keep_cores_awake));
    if !constellation.observe.is_off() {
        report.push_str(&observer_lines(out));
        written.push(out.join(observer::files::SUMMARY));
    }
    if !run.cleanup.files_left.is_empty() {
        report
            .push_str(&format!("warning: {} shared-memory file(s) of the run remain\n", run.cleanup.files_left.len()));
    }
    report += &wrote(written.iter().filter(|p| p.exists()));
    let budget_missed = run.budget_required && run.budget_met != Some(true);
    if budget_missed {
        report.push_str(&format!(
            "the latency budget ({} us a step) was required and not met\n",
            constellation.timing.budget().as_micros()
        ));
    }
    print(&report)?;
    if run.cleanup.status == SupervisorStatus::Terminated {
        eprintln!("interrupted at step {}; the processes were stopped and cleaned up", summary.mission.steps);
        return Ok(Verdict::Interrupted);
    }
    match summary.mission.outcome.as_str() {
        "delivered" | "step-limit" if budget_missed => Ok(Verdict::BudgetMissed),
        "delivered" | "step-limit" => Ok(Verdict::Success),
        "breach" | "timeout" => Ok(Verdict::MissionFailed),
        other => bail!(
            "the constellation did not finish the mission ({other}; supervisor: {:?}); see the processes' messages above",
            run.cleanup.status
        ),
    }
}

/// The end of a run on a host without the plant (`[[host]]`): what its stages and its
/// bridge did, and the mission's end as the bridge saw it (the outcome, trajectory and
/// latency are written on the plant's host).
fn host_without_plant(
    constellation: &Constellation,
    placement: &Placement,
    result: &RunResult,
    out: &std::path::Path,
) -> Result<Verdict> {
    let host = constellation.this_host.as_deref().unwrap_or("?");
    let bridge = BridgeSummary::read(out);
    let mut report = format!(
        "{}: host {host} ran {} and its bridge, {} restart(s)\n",
        constellation.name,
        placement.stages().join(", "),
        result.supervisor.restarts.len()
    );
    let outcome = match &bridge {
        Ok(b) => {
            let count = |m: &std::collections::BTreeMap<String, u64>| m.values().sum::<u64>();
            report.push_str(&format!(
                "the mission ended {} at step {} (as the bridge saw it; the outcome and trajectory are on the plant's \
                 host); link: {} messages sent, {} received, {} refused\n",
                b.outcome.as_deref().unwrap_or("without an end"),
                b.last_step,
                count(&b.sent),
                count(&b.received),
                b.rejected
            ));
            report.push_str(&wrote([&out.join(BRIDGE_SUMMARY)]));
            b.outcome.clone().unwrap_or_default()
        }
        Err(e) => {
            report.push_str(&format!("warning: the bridge left no summary ({e:#})\n"));
            String::new()
        }
    };
    print(&report)?;
    if result.supervisor.status == SupervisorStatus::Terminated {
        eprintln!("interrupted; the processes were stopped and cleaned up");
        return Ok(Verdict::Interrupted);
    }
    match outcome.as_str() {
        "delivered" | "step-limit" => Ok(Verdict::Success),
        "breach" | "timeout" => Ok(Verdict::MissionFailed),
        other => bail!("host {host} did not see the mission end ({other:?}); see the processes' messages above"),
    }
}

/// What the observer recorded and served.
fn observer_lines(out: &std::path::Path) -> String {
    let summary = match ObserverSummary::read(out) {
        Ok(summary) => summary,
        Err(e) => return format!("warning: the observer left no summary ({e:#})\n"),
    };
    let messages: u64 = summary.messages.values().sum();
    let mut lines = String::new();
    if let Some(file) = &summary.recording {
        lines.push_str(&format!(
            "recorded {messages} messages on {} channels of {} steps into {} (replay: herd replay {})\n",
            summary.messages.len(),
            summary.steps,
            file.display(),
            file.display()
        ));
    }
    if let Some(address) = &summary.live {
        lines.push_str(&format!("live view served on ws://{address}\n"));
    }
    if !summary.incomplete_steps.is_empty() {
        let first: Vec<String> = summary.incomplete_steps.iter().take(5).map(u64::to_string).collect();
        lines.push_str(&format!(
            "warning: {} step(s) miss a message in the observer's view (first: {})\n",
            summary.incomplete_steps.len(),
            first.join(", ")
        ));
    }
    lines
}

/// What keeping the cores awake did ("" when it was off).
fn awake_line(awake: &AwakeReport) -> String {
    let cores = awake.cores.iter().map(usize::to_string).collect::<Vec<_>>().join(", ");
    match (awake.method.as_str(), &awake.refused) {
        ("off", _) => String::new(),
        (method, Some(why)) => format!("cores not kept awake ({method} refused: {why})\n"),
        ("spin", None) => format!(
            "cores kept awake: spin on cores {cores} ({:.1} s of CPU time no process wanted)\n",
            awake.spin_cpu_s
        ),
        (method, None) => format!("cores kept awake: {method} on cores {cores}\n"),
    }
}

/// The latency table: one line per stage, µs.
pub fn latency_table(latency: &LatencySummary) -> String {
    let mut t = format!(
        "{:<12} {:>8} {:>9} {:>9} {:>9} {:>9} {:>7}\n",
        "stage", "count", "p50 us", "p99 us", "p99.9 us", "max us", "misses"
    );
    for s in &latency.stages {
        t.push_str(&format!(
            "{:<12} {:>8} {:>9} {:>9} {:>9} {:>9} {:>7}\n",
            s.stage, s.count, s.p50_us, s.p99_us, s.p999_us, s.max_us, s.misses
        ));
    }
    t.push_str(&format!(
        "verdict: {:?} (budget {} us, judged on {})\n",
        latency.verdict,
        latency.budget_us,
        latency.judged_stage.as_deref().unwrap_or("-")
    ));
    t
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Wrapper {
        #[command(flatten)]
        run: RunArgs,
    }

    fn parse(args: &[&str]) -> RunArgs {
        Wrapper::try_parse_from(std::iter::once("run").chain(args.iter().copied())).unwrap().run
    }

    #[test]
    fn command_line_overrides_replace_the_files_values() {
        let c = constellation_of(&parse(&[
            "--mode", "realtime", "--rate", "20", "--steps", "7", "--seed", "3", "--loss", "0.4",
        ]))
        .unwrap();
        assert_eq!(c.timing.mode, TimingMode::Realtime);
        assert_eq!(c.timing.rate_hz, 20.0);
        assert_eq!(c.timing.steps, Some(7));
        assert_eq!(c.seed, 3);
        let losses: Vec<_> = c.faults.iter().filter(|f| matches!(f, FaultSpec::PacketLoss(_))).collect();
        assert_eq!(losses.len(), 1);
        let FaultSpec::PacketLoss(p) = losses[0] else { unreachable!() };
        assert_eq!((p.p, p.seed), (0.4, 3));
    }

    #[test]
    fn keep_cores_awake_on_the_command_line_replaces_the_files_and_bad_values_are_refused() {
        assert_eq!(constellation_of(&parse(&[])).unwrap().timing.keep_cores_awake, KeepAwake::Off);
        let c = constellation_of(&parse(&["--keep-cores-awake", "idle-poll"])).unwrap();
        assert_eq!(c.timing.keep_cores_awake, KeepAwake::IdlePoll);
        let err = Wrapper::try_parse_from(["run", "--keep-cores-awake", "always"]).err().unwrap().to_string();
        assert!(err.contains("always") && err.contains("spin"), "{err}");
    }

    #[test]
    fn the_estimate_route_on_the_command_line_replaces_the_files_and_the_graph_shows_the_exchange() {
        let c = constellation_of(&parse(&[])).unwrap();
        assert_eq!(c.timing.estimate_exchange, EstimateExchange::Direct);
        assert!(!graph_text(&c, 8).contains("exchange"));
        let c = constellation_of(&parse(&["--estimate-exchange", "relay"])).unwrap();
        assert_eq!(c.timing.estimate_exchange, EstimateExchange::Relay);
        let graph = graph_text(&c, 8);
        assert!(graph.contains("defender-i --estimate--> exchange, monitor"), "{graph}");
        assert!(graph.contains("processes: plant, sensing, exchange, defender-0"), "{graph}");
        let err = Wrapper::try_parse_from(["run", "--estimate-exchange", "mesh"]).err().unwrap().to_string();
        assert!(err.contains("mesh") && err.contains("relay"), "{err}");
    }

    #[test]
    fn the_awake_line_says_what_it_cost_or_why_it_was_refused() {
        let report = |method: &str, refused: Option<&str>| AwakeReport {
            method: method.into(),
            cores: vec![0, 1],
            spin_cpu_s: 3.31,
            refused: refused.map(String::from),
        };
        assert_eq!(awake_line(&report("off", None)), "");
        assert!(awake_line(&report("spin", None)).contains("cores 0, 1 (3.3 s"));
        assert!(awake_line(&report("idle-poll", Some("needs root"))).contains("refused: needs root"));
    }

    #[test]
    fn a_loss_above_one_is_rejected() {
        assert!(constellation_of(&parse(&["--loss", "1.5"])).is_err());
    }
}
