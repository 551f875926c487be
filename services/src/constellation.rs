//! The constellation file: which mission, which strategy, which timing, which faults.
//!
//! ```toml
//! name = "default"
//! scenario = "train"          # builtin name or scenario file
//! overrides = []              # scenario `key.path=value` overrides
//! seed = 0                    # start, sensing noise
//! strategy = "policy"         # the trained actor in `model`, or "scripted"
//! [timing]
//! mode = "lockstep"           # or "realtime"
//! rate_hz = 15.0
//! [restart]
//! max = 3
//! [[fault]]
//! packet_loss = { model = "bernoulli", p = 0.4, seed = 0 }
//! ```
//!
//! `herd run` writes the resolved copy (command-line overrides applied) into the run's
//! output folder; every process reads that copy, so all of them agree on the mission.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

use herding::formation::Formation;
use herding::scenario::{InitialState, MAX_ATTACKERS, MAX_DEFENDERS, Scenario, ScenarioError};
use herding::world::{
    LinkDelivery, MissionContext, START_STREAM, StepRange, WorldOptions, initial_estimates, mission_rng,
};
use herding_policy::choice::{Strategy, StrategyKind};
use herding_policy::mission::{MissionPlan, several_swarms};
use herding_runtime::fault::FaultSpecError;
use herding_runtime::{FaultPlan, FaultSpec, KeepAwake, RestartPolicy, WaitMode};
use serde::{Deserialize, Serialize};

use crate::hosts::{Host, Link, Placement};
use crate::links::LossyLinks;

/// The embedded default constellation (`scenarios/constellation.toml`).
pub const DEFAULT_CONSTELLATION: &str = include_str!("../../scenarios/constellation.toml");

/// How the stages are paced.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum TimingMode {
    /// Each stage waits for its inputs of step k; deterministic.
    #[default]
    Lockstep,
    /// The plant ticks at `rate_hz` on absolute deadlines; late inputs are held.
    Realtime,
}

impl TimingMode {
    /// "lockstep" or "realtime".
    pub fn name(self) -> &'static str {
        match self {
            TimingMode::Lockstep => "lockstep",
            TimingMode::Realtime => "realtime",
        }
    }
}

/// How the defenders' estimates travel (`timing.estimate_exchange`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum EstimateExchange {
    /// Every defender subscribes to every defender's Estimate_i(k) and keeps its
    /// neighbours' (ARCHITECTURE.md): N² deliveries and up to N² wake-ups a step.
    #[default]
    Direct,
    /// An `exchange` process, the shared radio medium, gathers the step's estimates
    /// within the negotiation window and forwards them as one EstimateBatch(k); each
    /// defender keeps its neighbours' from it. 2N deliveries a step, one more hop;
    /// packet loss is still drawn per link at the receiver. For large teams.
    Relay,
}

/// `[timing]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Timing {
    /// Lockstep or realtime pacing of the stages (default lockstep).
    #[serde(default)]
    pub mode: TimingMode,
    /// Step rate in realtime mode, Hz (default 15).
    #[serde(default = "default_rate")]
    pub rate_hz: f64,
    /// Stop after this many steps even if the mission goes on (default: run to the outcome).
    #[serde(default)]
    pub steps: Option<u64>,
    /// Realtime: the negotiation window closes this fraction of a step after the
    /// observation arrived (default 0.5).
    #[serde(default = "default_window")]
    pub negotiation_window: f64,
    /// Lockstep: how long a stage waits for a missing input before treating it as lost, ms
    /// (default 2000; a stall guard, never reached without faults). The guard is per
    /// stage: a step whose defender is stopped takes up to two of them, the other
    /// defenders' wait for its estimate and then the controller's for its decision.
    #[serde(default = "default_stall")]
    pub stall_timeout_ms: u64,
    /// A latency soak: keep stepping after the mission's outcome until `steps`; the run
    /// reports the first outcome (default false; needs `steps`).
    #[serde(default)]
    pub soak: bool,
    /// How long a defender waiting for its neighbours' estimates, and the controller
    /// waiting for the decisions, keep polling (yielding the core between polls) before
    /// they sleep until notified, µs (default 0: sleep at once). With more processes
    /// than cores the data often comes within it, which saves a wake-up per message.
    #[serde(default)]
    pub collect_poll_us: u64,
    /// Run every stage process under `SCHED_FIFO` at this priority, 1-99, with its
    /// memory locked (default 0: normal scheduling, pageable memory). Needs root (or
    /// CAP_SYS_NICE and CAP_IPC_LOCK); where refused, each process says so once and runs
    /// without. See `herding_runtime::scheduling` for the kernel's 95 % throttle.
    #[serde(default)]
    pub realtime_priority: u8,
    /// Keep the cores from halting for the length of the run (default "off"):
    /// "idle-poll" holds a 0 µs wake-up latency request (the kernel polls when idle;
    /// needs root), "spin" pins a `SCHED_IDLE` spinning thread to each core. On a
    /// virtual machine a halted vCPU may be run again only tens of ms after a stage
    /// is woken on it. Costs a host core per core; where refused, the run says so and
    /// goes on without. See `herding_runtime::keep_awake`.
    #[serde(default)]
    pub keep_cores_awake: KeepAwake,
    /// How the estimates travel between the defenders (default "direct"; "relay" adds
    /// an `exchange` process that forwards each step's estimates as one message).
    #[serde(default)]
    pub estimate_exchange: EstimateExchange,
    /// The run must meet its latency budget (default false): a run whose monitor's
    /// verdict is not "pass" exits with status 3 even when the mission succeeded.
    #[serde(default)]
    pub require_budget: bool,
}

/// The part of a period a defender waits for the relayed estimates beyond the
/// negotiation window ([`Timing::relayed_estimates_wait`]).
const RELAY_GRACE: f64 = 0.05;

fn default_rate() -> f64 {
    15.0
}
fn default_window() -> f64 {
    0.5
}
fn default_stall() -> u64 {
    2000
}

impl Default for Timing {
    fn default() -> Self {
        Self {
            mode: TimingMode::Lockstep,
            rate_hz: default_rate(),
            steps: None,
            negotiation_window: default_window(),
            stall_timeout_ms: default_stall(),
            soak: false,
            collect_poll_us: 0,
            realtime_priority: 0,
            keep_cores_awake: KeepAwake::Off,
            estimate_exchange: EstimateExchange::Direct,
            require_budget: false,
        }
    }
}

impl Timing {
    /// The step period T = 1 / rate.
    pub fn period(&self) -> Duration {
        Duration::from_secs_f64(1.0 / self.rate_hz)
    }

    /// The per-step latency budget of the monitor: one period.
    pub fn budget(&self) -> Duration {
        self.period()
    }

    /// How the defenders and the controller wait for the messages of a step from
    /// several senders (`collect_poll_us`).
    pub fn collect_wait_mode(&self) -> WaitMode {
        match self.collect_poll_us {
            0 => WaitMode::Block,
            us => WaitMode::YieldThenBlock(Duration::from_micros(us)),
        }
    }

    /// How long a defender waits for the exchange's EstimateBatch(k) after its
    /// observation arrived (`estimate_exchange = "relay"`): the exchange's own window
    /// (which it starts on the same observation) and a grace of 5 % of a period for
    /// its forwarding in realtime; two stall timeouts in lockstep.
    pub fn relayed_estimates_wait(&self) -> Duration {
        match self.mode {
            TimingMode::Realtime => self.period().mul_f64((self.negotiation_window + RELAY_GRACE).min(0.95)),
            TimingMode::Lockstep => self.input_wait(self.negotiation_window, 2),
        }
    }

    /// How long a stage waits for an input after its own input of the step arrived:
    /// `fraction` of a period in realtime, `stages` stall timeouts in lockstep.
    pub fn input_wait(&self, fraction: f64, stages: u32) -> Duration {
        match self.mode {
            TimingMode::Realtime => self.period().mul_f64(fraction),
            TimingMode::Lockstep => Duration::from_millis(self.stall_timeout_ms) * stages.max(1),
        }
    }
}

/// One constellation file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Constellation {
    /// A name for outputs.
    #[serde(default = "default_name")]
    pub name: String,
    /// A builtin scenario name or the path of a scenario file.
    pub scenario: String,
    /// Scenario overrides `key.path=value`, applied before validation.
    #[serde(default)]
    pub overrides: Vec<String>,
    /// The mission seed (start and sensing noise).
    #[serde(default)]
    pub seed: u64,
    /// The defending-phase strategy.
    #[serde(default)]
    pub strategy: StrategyKind,
    /// Checkpoint folder of the policy (default: the shipped pair embedded in the binary,
    /// `models/policy-scale` for teams of 10 or more).
    #[serde(default)]
    pub model: Option<PathBuf>,
    /// The defenders' start estimates θ_i(0) perturbed by ± this fraction of each
    /// parameter's range (p_c equal), as `herd experiment` does (default: all equal).
    #[serde(default)]
    pub perturb_estimates: Option<f64>,
    /// Which `[[host]]` this `herd run` is (`herd run --host NAME`); only with `[[host]]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub this_host: Option<String>,
    /// `[timing]`: pacing, rate, step limit, waits and scheduling of the stages.
    #[serde(default)]
    pub timing: Timing,
    /// Restart policy of every process.
    #[serde(default)]
    pub restart: RestartPolicy,
    /// Faults to inject.
    #[serde(default, rename = "fault")]
    pub faults: Vec<FaultSpec>,
    /// `[observe]`: the flight recorder and the live view (`herd run --record`, `--live`).
    #[serde(default, skip_serializing_if = "Observe::is_off")]
    pub observe: Observe,
    /// `[[host]]`: the constellation spread over several hosts, their topics carried by
    /// Zenoh (none: every stage on this host). See [`crate::hosts`].
    #[serde(default, rename = "host", skip_serializing_if = "Vec::is_empty")]
    pub hosts: Vec<Host>,
    /// `[link]`: how the hosts' bridges reach each other (with `[[host]]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub link: Option<Link>,
}

/// `[observe]`: who watches the run. Both are served by one observer process that
/// subscribes to every topic; the stages stay unaware of it.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Observe {
    /// Record every message of the run into this MCAP file (a relative path lies in the
    /// run folder).
    #[serde(default)]
    pub record: Option<PathBuf>,
    /// Serve the live view (the Foxglove WebSocket protocol) on `host:port` (port 0: any
    /// free port; the address bound is written to `live.json` in the run folder).
    #[serde(default)]
    pub live: Option<String>,
}

impl Observe {
    /// Whether nobody watches (no observer process).
    pub fn is_off(&self) -> bool {
        self.record.is_none() && self.live.is_none()
    }

    /// The live view's (host, port), checked.
    pub fn live_address(&self) -> Result<Option<(String, u16)>, String> {
        let Some(address) = &self.live else { return Ok(None) };
        let (host, port) = address
            .rsplit_once(':')
            .ok_or_else(|| format!("observe.live = {address:?} must be host:port, e.g. 127.0.0.1:8765"))?;
        let port = port
            .parse::<u16>()
            .map_err(|_| format!("observe.live = {address:?}: the port {port:?} is not a number in 0..=65535"))?;
        if host.is_empty() {
            return Err(format!("observe.live = {address:?} names no host (127.0.0.1 serves this machine only)"));
        }
        Ok(Some((host.trim_start_matches('[').trim_end_matches(']').to_string(), port)))
    }
}

/// The process name of the observer (`[observe]`).
pub const OBSERVER_PROCESS: &str = "observer";

fn default_name() -> String {
    "default".into()
}

/// Why a constellation cannot run.
#[derive(Debug, thiserror::Error)]
pub enum ConstellationError {
    // The causes are in the messages, and not also `source`s, so that a printed
    // error chain says each once.
    /// The constellation file could not be read.
    #[error("cannot read constellation file {path}: {cause}")]
    Read {
        /// The file's path, as displayed.
        path: String,
        /// The I/O error.
        cause: std::io::Error,
    },
    /// The TOML is malformed, or has an unknown key or a wrongly typed value.
    #[error("invalid constellation {origin}: {message}")]
    Parse {
        /// The constellation's file path, or its name.
        origin: String,
        /// What the TOML deserialiser reported.
        message: String,
    },
    /// The scenario could not be found, read or validated (with its overrides).
    #[error("constellation {origin}: scenario: {cause}")]
    Scenario {
        /// The constellation's file path, or its name.
        origin: String,
        /// The scenario's error.
        cause: ScenarioError,
    },
    /// The `[[fault]]` entries do not make a valid fault plan.
    #[error("constellation {origin}: faults: {cause}")]
    Faults {
        /// The constellation's file path, or its name.
        origin: String,
        /// Why the fault plan was rejected.
        cause: FaultSpecError,
    },
    /// A timing value, the team size or `perturb_estimates` is out of its domain.
    #[error("constellation {origin}: {message}")]
    Invalid {
        /// The constellation's file path, or its name.
        origin: String,
        /// What is wrong, naming the key and its value.
        message: String,
    },
}

/// Everything a process derives from the constellation: the scenario, the start, the
/// mission facts and the fault plan (every process computes the same values).
#[derive(Clone, Debug)]
pub struct Mission {
    /// The scenario, resolved and validated with the constellation's overrides.
    pub scenario: Scenario,
    /// The start sampled from the scenario with the mission seed (the start stream).
    pub start: InitialState,
    /// The fixed facts of the mission: team size, areas, obstacles, model and limits.
    pub context: MissionContext,
    /// The faults to inject, from the `[[fault]]` entries.
    pub faults: FaultPlan,
    /// The World options the in-process twin of this mission runs with.
    pub options: WorldOptions,
}

impl Mission {
    /// N.
    pub fn defenders(&self) -> usize {
        self.start.defenders.len()
    }

    /// M.
    pub fn attackers(&self) -> usize {
        self.start.attackers.len()
    }

    /// θ_i(0) of every defender, as the in-process World starts them.
    pub fn initial_estimates(&self, seed: u64) -> Vec<Formation> {
        initial_estimates(&self.start, seed, &self.options, &self.context)
    }

    /// The in-process twin of this mission with `strategy`: its scenario, start, World
    /// options and faults replayed (defender kills as `herding::world::crash`, packet
    /// loss, broadcast loss and link delay; kills of other processes are not replayed).
    /// Run with the constellation's seed, it writes the trajectory of a lockstep run of the
    /// constellation (`herd sim --constellation`, the e2e equivalence tests).
    pub fn in_process_plan(&self, strategy: Strategy) -> MissionPlan {
        let mut plan = MissionPlan::new(self.scenario.clone(), strategy);
        plan.options = self.options;
        plan.crashes = self
            .faults
            .kills()
            .iter()
            .filter_map(|k| {
                let index = k.process.strip_prefix("defender-")?.parse::<usize>().ok()?;
                Some((index, u32::try_from(k.step).ok()?))
            })
            .collect();
        let faults = self.faults.clone();
        let links = move |_seed: u64| -> Box<dyn LinkDelivery + Send> { Box::new(LossyLinks::of(&faults)) };
        plan.links = Some(Arc::new(links));
        plan
    }
}

impl Constellation {
    /// Parses and validates a constellation text; `origin` names it in errors.
    pub fn parse(text: &str, origin: &str) -> Result<Self, ConstellationError> {
        let c: Constellation = toml::from_str(text)
            .map_err(|e| ConstellationError::Parse { origin: origin.into(), message: e.to_string() })?;
        c.validate(origin)?;
        Ok(c)
    }

    /// Reads and validates a constellation file.
    pub fn load(path: &Path) -> Result<Self, ConstellationError> {
        let text = std::fs::read_to_string(path)
            .map_err(|cause| ConstellationError::Read { path: path.display().to_string(), cause })?;
        Self::parse(&text, &path.display().to_string())
    }

    /// The embedded default.
    pub fn default_embedded() -> Self {
        Self::parse(DEFAULT_CONSTELLATION, "<embedded scenarios/constellation.toml>")
            .expect("the embedded constellation is valid")
    }

    /// The resolved copy as TOML.
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("a constellation serialises")
    }

    /// Checks timing, faults and the mission (scenario and counts).
    pub fn validate(&self, origin: &str) -> Result<(), ConstellationError> {
        let invalid = |message: String| ConstellationError::Invalid { origin: origin.into(), message };
        let t = &self.timing;
        if !(t.rate_hz.is_finite() && t.rate_hz > 0.0) {
            return Err(invalid(format!("timing.rate_hz = {} must be a positive number", t.rate_hz)));
        }
        if t.rate_hz > MAX_RATE_HZ {
            return Err(invalid(format!(
                "timing.rate_hz = {} is above {MAX_RATE_HZ} Hz: no stage can keep a period under a millisecond \
                 (a step of 8 + 3 takes about 1 ms end to end)",
                t.rate_hz
            )));
        }
        if !(t.negotiation_window.is_finite() && t.negotiation_window > 0.0 && t.negotiation_window < 1.0) {
            return Err(invalid(format!("timing.negotiation_window = {} must lie in (0, 1)", t.negotiation_window)));
        }
        if t.stall_timeout_ms == 0 {
            return Err(invalid("timing.stall_timeout_ms must be positive".into()));
        }
        if t.realtime_priority > herding_runtime::scheduling::MAX_PRIORITY {
            return Err(invalid(format!(
                "timing.realtime_priority = {} must lie in 0..=99 (0: normal scheduling)",
                t.realtime_priority
            )));
        }
        if t.collect_poll_us > 1_000_000 {
            return Err(invalid(format!(
                "timing.collect_poll_us = {} is more than a second of polling per step",
                t.collect_poll_us
            )));
        }
        if t.soak && t.steps.is_none() {
            return Err(invalid("timing.soak needs timing.steps (how long to keep stepping)".into()));
        }
        self.restart.validate().map_err(invalid)?;
        self.observe.live_address().map_err(invalid)?;
        if self.strategy.baseline().is_some() {
            return Err(invalid(format!(
                "strategy = \"{}\" is a baseline of the comparison, which commands the defenders on the true state \
                 in process only (herd sim, herd eval, herd experiment compare); a constellation runs \"policy\" or \
                 \"scripted\"",
                self.strategy.name()
            )));
        }
        let mission = self.mission_at(origin)?;
        // A file may leave this_host to `herd run --host`: its hosts are checked as seen
        // from the first.
        let first = self.hosts.first().map(|h| h.name.as_str());
        self.placement_as(self.this_host.as_deref().or(first), mission.defenders()).map_err(invalid)?;
        Ok(())
    }

    /// Which stages of this constellation run on this host (all of them without
    /// `[[host]]`), for a team of `defenders`.
    pub fn placement(&self, defenders: usize) -> Result<Placement, ConstellationError> {
        self.placement_as(self.this_host.as_deref(), defenders)
            .map_err(|message| ConstellationError::Invalid { origin: self.name.clone(), message })
    }

    fn placement_as(&self, this: Option<&str>, defenders: usize) -> Result<Placement, String> {
        let exchange = self.timing.estimate_exchange;
        let observer = !self.observe.is_off();
        if self.hosts.is_empty() {
            if let Some(this) = &self.this_host {
                return Err(format!("this_host = {this:?} needs [[host]] entries saying which stage runs where"));
            }
            if self.link.is_some() {
                return Err("[link] needs [[host]] entries saying which stage runs where".into());
            }
            return Ok(Placement::single_host(defenders, exchange, observer));
        }
        let Some(this) = this else {
            let names: Vec<&str> = self.hosts.iter().map(|h| h.name.as_str()).collect();
            return Err(format!(
                "[[host]] needs this_host (or `herd run --host NAME`): which of {} this is",
                names.join(", ")
            ));
        };
        if let Some(link) = &self.link
            && link.user.is_some() != link.password_file.is_some()
        {
            return Err("[link] user and password_file go together (Zenoh's user/password authentication)".into());
        }
        if let Some(key) = self.link.as_ref().and_then(|l| l.key.as_ref())
            && !crate::hosts::valid_key(key)
        {
            return Err(format!(
                "[link] key = {key:?} cannot be a Zenoh key expression here (letters, digits, - and _, chunks joined \
                 by /)"
            ));
        }
        Placement::of(&self.hosts, this, defenders, exchange, observer)
    }

    /// The mission of this constellation (scenario, start, context, fault plan).
    pub fn mission(&self) -> Result<Mission, ConstellationError> {
        self.mission_at(&self.name)
    }

    fn mission_at(&self, origin: &str) -> Result<Mission, ConstellationError> {
        let scenario = Scenario::resolve_with(&self.scenario, &self.overrides)
            .map_err(|cause| ConstellationError::Scenario { origin: origin.into(), cause })?;
        let faults = FaultPlan::new(&self.faults)
            .map_err(|cause| ConstellationError::Faults { origin: origin.into(), cause })?;
        if scenario.start.swarms > 1 {
            return Err(ConstellationError::Invalid {
                origin: origin.into(),
                message: format!(
                    "scenario {} {}, which runs in process only (herd sim, herd eval, herd experiment patterns); a constellation runs \
                     one team against one swarm",
                    scenario.name,
                    several_swarms(&scenario)
                ),
            });
        }
        let start = scenario.sample_start(&mut mission_rng(self.seed, START_STREAM), None, None);
        let (n, m) = (start.defenders.len(), start.attackers.len());
        if n == 0 || n > MAX_DEFENDERS || m > MAX_ATTACKERS {
            return Err(ConstellationError::Invalid {
                origin: origin.into(),
                message: format!(
                    "{n} defenders and {m} attackers exceed the message capacities ({MAX_DEFENDERS}, {MAX_ATTACKERS})"
                ),
            });
        }
        let processes = self.process_names(n);
        for (fault, process) in faults.named_processes() {
            if !processes.iter().any(|p| p == process) {
                return Err(ConstellationError::Invalid {
                    origin: origin.into(),
                    message: format!(
                        "a {fault} fault names process {process:?}, which this constellation does not have \
                         ({n} defenders; its processes: {})",
                        processes.join(", ")
                    ),
                });
            }
        }
        if faults.longest_delay_ms() > MAX_DELAY_MS {
            return Err(ConstellationError::Invalid {
                origin: origin.into(),
                message: format!(
                    "a delay fault of {} ms is more than {MAX_DELAY_MS} ms (a minute): the supervisor takes a \
                     stage silent that long for hung",
                    faults.longest_delay_ms()
                ),
            });
        }
        if let Some(p) = self.perturb_estimates
            && !(p.is_finite() && (0.0..=1.0).contains(&p))
        {
            return Err(ConstellationError::Invalid {
                origin: origin.into(),
                message: format!("perturb_estimates = {p} must lie in [0, 1]"),
            });
        }
        let context = MissionContext::of(&scenario, &start);
        let sensor_dropout = faults.sensor_dropout_window().map(|(start, end)| StepRange {
            start: u32::try_from(start).unwrap_or(u32::MAX),
            end: u32::try_from(end).unwrap_or(u32::MAX),
        });
        let options = WorldOptions {
            perturb_estimates: self.perturb_estimates.filter(|&p| p > 0.0),
            sensor_dropout,
            ..WorldOptions::default()
        };
        Ok(Mission { scenario, start, context, faults, options })
    }

    /// The processes of this constellation, in start order: plant, sensing, the
    /// exchange (relayed estimates only), defenders, controller, monitor, the observer
    /// (`[observe]` only).
    pub fn process_names(&self, defenders: usize) -> Vec<String> {
        let mut names = vec!["plant".to_string(), "sensing".to_string()];
        if self.timing.estimate_exchange == EstimateExchange::Relay {
            names.push(EXCHANGE_PROCESS.to_string());
        }
        names.extend((0..defenders).map(defender_name));
        names.extend(["controller".to_string(), "monitor".to_string()]);
        if !self.observe.is_off() {
            names.push(OBSERVER_PROCESS.to_string());
        }
        names
    }
}

/// The fastest step rate a constellation may ask for, Hz.
pub const MAX_RATE_HZ: f64 = 1000.0;

/// The longest injected delay a constellation may ask for, ms.
pub const MAX_DELAY_MS: u64 = 60_000;

/// The process name of the estimate exchange (`timing.estimate_exchange = "relay"`).
pub const EXCHANGE_PROCESS: &str = "exchange";

/// The process name of defender `i`: `defender-i`.
pub fn defender_name(i: usize) -> String {
    format!("defender-{i}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_default_is_train_eight_against_three_lockstep_seed_zero() {
        let c = Constellation::default_embedded();
        assert_eq!(c.scenario, "train");
        assert_eq!(c.seed, 0);
        assert_eq!(c.timing.mode, TimingMode::Lockstep);
        let m = c.mission().unwrap();
        assert_eq!((m.defenders(), m.attackers()), (8, 3));
    }

    #[test]
    fn resolved_copy_parses_back_to_the_same_constellation() {
        let mut c = Constellation::default_embedded();
        c.timing.steps = Some(42);
        c.faults.push(FaultSpec::Kill(herding_runtime::fault::KillSpec { process: "defender-3".into(), step: 50 }));
        assert_eq!(Constellation::parse(&c.to_toml(), "copy").unwrap(), c);
    }

    #[test]
    fn unknown_keys_and_bad_rates_are_clear_errors() {
        let err = Constellation::parse("scenario = \"train\"\nbogus = 1\n", "x.toml").unwrap_err();
        assert!(err.to_string().contains("x.toml") && err.to_string().contains("bogus"), "{err}");
        let err = Constellation::parse("scenario = \"train\"\n[timing]\nrate_hz = -1.0\n", "y").unwrap_err();
        assert!(err.to_string().contains("rate_hz"), "{err}");
        let err = Constellation::parse("scenario = \"no-such-scenario\"\n", "z").unwrap_err();
        assert!(matches!(err, ConstellationError::Scenario { .. }), "{err}");
    }

    #[test]
    fn faults_on_processes_that_do_not_exist_are_refused_with_the_list_of_those_that_do() {
        let kill = |process: &str| {
            format!("scenario = \"train\"\n[[fault]]\nkill = {{ process = \"{process}\", step = 10 }}\n")
        };
        assert!(Constellation::parse(&kill("defender-7"), "k.toml").is_ok());
        for process in ["defender-99", "defender-8", "planner", "exchange"] {
            let text = Constellation::parse(&kill(process), "k.toml").unwrap_err().to_string();
            assert!(text.contains("k.toml") && text.contains(&format!("{process:?}")), "{text}");
            assert!(text.contains("8 defenders") && text.contains("plant, sensing, defender-0"), "{text}");
        }
        let delay = "scenario = \"train\"\n[[fault]]\ndelay = { process = \"radio\", step = 3, delay_ms = 10 }\n";
        let text = Constellation::parse(delay, "d.toml").unwrap_err().to_string();
        assert!(text.contains("delay fault") && text.contains("\"radio\""), "{text}");
        let long = "scenario = \"train\"\n[[fault]]\ndelay = { process = \"sensing\", step = 3, delay_ms = 60001 }\n";
        let text = Constellation::parse(long, "l.toml").unwrap_err().to_string();
        assert!(text.contains("60001 ms"), "{text}");
    }

    #[test]
    fn rates_above_a_kilohertz_and_bad_restart_policies_are_refused() {
        let rate = |hz: &str| format!("scenario = \"train\"\n[timing]\nrate_hz = {hz}\n");
        assert!(Constellation::parse(&rate("1000.0"), "r.toml").is_ok());
        let text = Constellation::parse(&rate("1e9"), "r.toml").unwrap_err().to_string();
        assert!(text.contains("r.toml") && text.contains("timing.rate_hz = 1000000000"), "{text}");
        for restart in [
            "max = 3, window_s = -1.0, backoff_ms = 50",
            "max = 3, window_s = nan, backoff_ms = 50",
            "max = 3, window_s = inf, backoff_ms = 50",
            "max = 3, window_s = 0.0, backoff_ms = 50",
            "max = 3, window_s = 10.0, backoff_ms = 18446744073709551615",
        ] {
            let text = format!("scenario = \"train\"\nrestart = {{ {restart} }}\n");
            let err = Constellation::parse(&text, "p.toml").unwrap_err().to_string();
            assert!(err.contains("p.toml") && err.contains("restart."), "{restart}: {err}");
        }
    }

    #[test]
    fn waiting_defaults_to_sleeping_and_polling_and_priority_are_checked() {
        let c = Constellation::default_embedded();
        assert_eq!(c.timing.collect_wait_mode(), WaitMode::Block);
        assert_eq!(c.timing.realtime_priority, 0);
        let text = "scenario = \"train\"\n[timing]\ncollect_poll_us = 300\nrealtime_priority = 10\n";
        let c = Constellation::parse(text, "fast.toml").unwrap();
        assert_eq!(c.timing.collect_wait_mode(), WaitMode::YieldThenBlock(Duration::from_micros(300)));
        assert_eq!(c.timing.realtime_priority, 10);
        let err =
            Constellation::parse("scenario = \"train\"\n[timing]\nrealtime_priority = 100\n", "p.toml").unwrap_err();
        assert!(err.to_string().contains("p.toml") && err.to_string().contains("realtime_priority"), "{err}");
        let err = Constellation::parse("scenario = \"train\"\n[timing]\ncollect_poll_us = 2000000\n", "q").unwrap_err();
        assert!(err.to_string().contains("collect_poll_us"), "{err}");
    }

    #[test]
    fn cores_are_left_to_the_kernel_unless_the_file_says_how_to_keep_them_awake() {
        assert_eq!(Constellation::default_embedded().timing.keep_cores_awake, KeepAwake::Off);
        for (text, method) in [("idle-poll", KeepAwake::IdlePoll), ("spin", KeepAwake::Spin), ("off", KeepAwake::Off)] {
            let c =
                Constellation::parse(&format!("scenario = \"train\"\n[timing]\nkeep_cores_awake = \"{text}\"\n"), "a")
                    .unwrap();
            assert_eq!(c.timing.keep_cores_awake, method);
            assert_eq!(Constellation::parse(&c.to_toml(), "copy").unwrap(), c);
        }
        let err = Constellation::parse("scenario = \"train\"\n[timing]\nkeep_cores_awake = \"always\"\n", "k.toml")
            .unwrap_err();
        let text = err.to_string();
        assert!(text.contains("k.toml") && text.contains("keep_cores_awake") && text.contains("idle-poll"), "{text}");
    }

    #[test]
    fn relayed_estimates_add_the_exchange_process_and_wait_a_little_past_its_window() {
        let c = Constellation::default_embedded();
        assert_eq!(c.timing.estimate_exchange, EstimateExchange::Direct);
        assert!(!c.process_names(8).iter().any(|p| p == EXCHANGE_PROCESS));
        let text = "scenario = \"train\"\n[timing]\nmode = \"realtime\"\nestimate_exchange = \"relay\"\n";
        let c = Constellation::parse(text, "r.toml").unwrap();
        assert_eq!(c.timing.estimate_exchange, EstimateExchange::Relay);
        assert_eq!(Constellation::parse(&c.to_toml(), "copy").unwrap(), c);
        assert_eq!(
            c.process_names(2),
            ["plant", "sensing", "exchange", "defender-0", "defender-1", "controller", "monitor"]
        );
        // 15 Hz: the exchange closes its window at 0.5 T, a defender waits until 0.55 T.
        let exchange = c.timing.input_wait(c.timing.negotiation_window, 1);
        let grace = c.timing.relayed_estimates_wait() - exchange;
        assert!(grace.abs_diff(Duration::from_micros(3_333)) < Duration::from_micros(1), "{grace:?}");
        let err = Constellation::parse("scenario = \"train\"\n[timing]\nestimate_exchange = \"mesh\"\n", "e.toml")
            .unwrap_err();
        let text = err.to_string();
        assert!(text.contains("e.toml") && text.contains("estimate_exchange") && text.contains("relay"), "{text}");
    }

    #[test]
    fn an_observed_run_adds_the_observer_and_a_bad_live_address_is_named() {
        let c = Constellation::default_embedded();
        assert!(c.observe.is_off() && !c.process_names(2).iter().any(|p| p == OBSERVER_PROCESS));
        assert!(!c.to_toml().contains("[observe]"), "nothing written for an unobserved run");
        let text = "scenario = \"train\"\n[observe]\nrecord = \"run.mcap\"\nlive = \"127.0.0.1:0\"\n";
        let c = Constellation::parse(text, "o.toml").unwrap();
        assert_eq!(c.process_names(1).last().map(String::as_str), Some(OBSERVER_PROCESS));
        assert_eq!(c.observe.live_address(), Ok(Some(("127.0.0.1".into(), 0))));
        assert_eq!(Constellation::parse(&c.to_toml(), "copy").unwrap(), c);
        for (live, says) in [("localhost", "host:port"), ("127.0.0.1:http", "not a number"), (":8765", "no host")] {
            let text = format!("scenario = \"train\"\n[observe]\nlive = \"{live}\"\n");
            let err = Constellation::parse(&text, "l.toml").unwrap_err().to_string();
            assert!(err.contains("l.toml") && err.contains("observe.live") && err.contains(says), "{err}");
        }
        let err = Constellation::parse("scenario = \"train\"\n[observe]\nrecrd = \"x\"\n", "u.toml").unwrap_err();
        assert!(err.to_string().contains("recrd"), "{err}");
    }

    #[test]
    fn the_two_host_example_places_every_stage_on_one_host() {
        let text = include_str!("../../scenarios/constellation-two-hosts.toml");
        let mut c = Constellation::parse(text, "two-hosts").unwrap();
        let e = c.placement(8).unwrap_err().to_string();
        assert!(e.contains("needs this_host (or `herd run --host NAME`): which of base, robots"), "{e}");
        c.this_host = Some("robots".into());
        let robots = c.placement(8).unwrap();
        assert!(robots.is_bridged() && !robots.has_plant());
        assert_eq!(robots.local_defenders(), (0..8).collect::<Vec<_>>());
        // The resolved copy every process reads says which host it is.
        let resolved = Constellation::parse(&c.to_toml(), "resolved").unwrap();
        assert_eq!(resolved.placement(8).unwrap(), robots);
        let mut alone = Constellation::default_embedded();
        alone.this_host = Some("base".into());
        let e = alone.validate("x").unwrap_err().to_string();
        assert!(e.contains("this_host = \"base\" needs [[host]] entries"), "{e}");
        let mut half = c.clone();
        half.link.as_mut().unwrap().password_file = None;
        assert!(half.validate("x").unwrap_err().to_string().contains("user and password_file go together"));
        let mut wild = c.clone();
        wild.link.as_mut().unwrap().key = Some("herd/*".into());
        assert!(wild.validate("x").unwrap_err().to_string().contains("[link] key = \"herd/*\" cannot be"));
    }
}
