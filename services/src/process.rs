//! What every stage process does around its loop: read its arguments, the resolved
//! constellation and its identity (`HERD_*` from the supervisor), open its node, the
//! heartbeat and the topics; apply injected delays; write its statistics at the end.

use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context, Result, bail};
use clap::Parser;
use herding_runtime::clock::MonotonicTime;
use herding_runtime::scheduling;
use herding_runtime::supervisor::ChildContext;
use herding_runtime::{Connect, FaultEvent, HeartbeatPublisher, RuntimeNode};

use crate::constellation::{Constellation, Mission};
use crate::hosts::Placement;
use crate::ports::Ports;
use crate::stats::ProcessStats;

/// How long a stage waits for every process of the constellation to open its ports.
const CONNECT_TIMEOUT: Duration = Duration::from_secs(30);

/// The command line of every stage binary.
#[derive(Debug, Clone, Parser)]
pub struct StageArgs {
    /// The resolved constellation file `herd run` wrote into the output folder.
    #[arg(long, value_name = "FILE")]
    pub constellation: PathBuf,
    /// The run's output folder.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// The defender index (defender processes only).
    #[arg(long)]
    pub index: Option<usize>,
}

/// One running stage process.
pub struct StageProcess {
    /// The resolved constellation, read from `--constellation`.
    pub constellation: Constellation,
    /// The mission derived from it (the same in every process).
    pub mission: Mission,
    /// Which stages run on this host (all of them without `[[host]]`).
    pub placement: Placement,
    /// Who this process is (`HERD_*` from the supervisor): run prefix, name, restarts.
    pub child: ChildContext,
    /// The run's output folder (`--out`).
    pub out: PathBuf,
    /// This incarnation's statistics, written by [`Self::finish`].
    pub stats: ProcessStats,
    /// The constellation's topics, opened by this process.
    pub ports: Ports,
    /// Ready, step and done reports to the supervisor.
    pub heartbeat: HeartbeatPublisher,
    /// This process's iceoryx2 node, named after the process under the run prefix.
    pub node: RuntimeNode,
    /// The step at which this incarnation kills itself (fault injection), if any:
    /// incarnation r applies the (r + 1)-th kill of this process, by step.
    kill_step: Option<u64>,
}

impl StageProcess {
    /// Reads everything and opens the ports; the caller reports ready when it has made
    /// its publishers and subscribers.
    pub fn start(args: &StageArgs) -> Result<Self> {
        end_with_the_supervisor();
        let constellation = Constellation::load(&args.constellation)?;
        let mission = constellation.mission()?;
        let child = ChildContext::from_env().context("a stage process runs under `herd run`")?;
        let node = RuntimeNode::create(&child.prefix, &child.name)?;
        let heartbeat = child.heartbeat(&node)?;
        let placement = constellation.placement(mission.defenders())?;
        let ports = Ports::open(&node, mission.defenders(), constellation.timing.estimate_exchange)?;
        let mut stats = ProcessStats::new(&child.name, child.restarts);
        stats.scheduling = apply_scheduling(&child.name, constellation.timing.realtime_priority);
        let kill_step = mission.faults.kill_steps_of(&child.name).get(child.restarts as usize).copied();
        Ok(Self {
            constellation,
            mission,
            placement,
            out: args.out.clone(),
            stats,
            ports,
            heartbeat,
            node,
            child,
            kill_step,
        })
    }

    /// Waits until every process of the constellation has opened its ports, then
    /// connects `ports` (this process's) to all their peers, so that the first step
    /// does not map shared memory. `false` if SIGINT or SIGTERM came first.
    pub fn connect(&self, ports: &[&dyn Connect]) -> Result<bool> {
        let connect_by = MonotonicTime::now() + CONNECT_TIMEOUT;
        while !self.ports.all_connected(&self.placement) {
            if connect_by.has_passed() {
                bail!("not every process of the constellation opened its ports within {CONNECT_TIMEOUT:?}");
            }
            if !self.node.wait(Duration::from_millis(2)) {
                return Ok(false);
            }
        }
        for port in ports {
            port.connect()?;
        }
        Ok(true)
    }

    /// Reports ready to the supervisor.
    pub fn ready(&self) -> Result<()> {
        Ok(self.heartbeat.ready()?)
    }

    /// Reports being at `step`.
    pub fn beat(&mut self, step: u64) -> Result<()> {
        self.stats.steps = self.stats.steps.max(step + 1);
        Ok(self.heartbeat.beat(step)?)
    }

    /// Injects this process's faults of `step`: a kill, then a delay.
    ///
    /// Every stage calls it at one point of its step: right before it publishes its first
    /// output of step k (the plant before WorldState(k), sensing before Observation(k), a
    /// defender before Estimate_i(k), the exchange before EstimateBatch(k), the controller
    /// before Command(k)). So a delay of d ms holds that output back by d ms after the stage
    /// had everything it needed to send it, and a kill at step k ends the process with its
    /// inputs of step k read and nothing of step k sent, in every run alike.
    ///
    /// Kills: incarnation r (r restarts before it) applies the (r + 1)-th kill of this
    /// process, by step, if its step comes; it SIGKILLs itself (no clean-up, as a crash),
    /// and the supervisor logs the kill and restarts it.
    pub fn inject_faults(&mut self, step: u64) {
        if self.kill_step == Some(step) {
            // SAFETY: kill(2) on this process with SIGKILL: it ends here.
            unsafe { libc::kill(libc::getpid(), libc::SIGKILL) };
        }
        if let Some(d) = self.mission.faults.delay_at(&self.child.name, step) {
            self.stats
                .faults
                .record(step, FaultEvent::Delay { process: self.child.name.clone(), delay_ms: d.as_millis() as u64 });
            std::thread::sleep(d);
        }
    }

    /// Reports done, writes the statistics and lets the last messages be read.
    pub fn finish(self, step: u64) -> Result<()> {
        self.stats.write(&self.out)?;
        self.heartbeat.done(step)?;
        // Subscribers may still be copying the last samples out of our segments.
        std::thread::sleep(Duration::from_millis(150));
        Ok(())
    }
}

/// With `priority` > 0, puts this process under `SCHED_FIFO` at `priority` and locks
/// its memory; a refusal is said once on stderr and the process runs without it.
/// Returns what holds, e.g. `SCHED_FIFO 10, memory locked`.
fn apply_scheduling(name: &str, priority: u8) -> String {
    if priority == 0 {
        return scheduling::current().to_string();
    }
    if let Err(e) = scheduling::set_fifo_priority(priority) {
        eprintln!("{name}: warning: {e}; running with normal scheduling");
    }
    let locked = match scheduling::lock_memory() {
        Ok(()) => ", memory locked",
        Err(e) => {
            eprintln!("{name}: warning: {e}; running with pageable memory");
            ""
        }
    };
    format!("{}{locked}", scheduling::current())
}

/// Asks the kernel to send SIGTERM when the supervisor (our parent) dies, so that a
/// SIGKILLed `herd run` leaves no orphans holding shared memory: they wind down and
/// drop their nodes. If the parent is already gone, termination is requested at once.
fn end_with_the_supervisor() {
    // SAFETY: prctl(PR_SET_PDEATHSIG) only sets a flag of this process.
    unsafe { libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM as libc::c_ulong) };
    if std::os::unix::process::parent_id() == 1 {
        herding_runtime::shutdown::request_termination();
    }
}

/// The `main` of a stage binary: runs `body`, prints an error as one line, exit code 1.
pub fn stage_main(body: impl FnOnce(&StageArgs) -> Result<()>) -> std::process::ExitCode {
    let args = StageArgs::parse();
    match body(&args) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            let name = std::env::var(herding_runtime::supervisor::env::PROCESS_NAME).unwrap_or_else(|_| "stage".into());
            eprintln!("{name}: error: {e:#}");
            std::process::ExitCode::from(1)
        }
    }
}
