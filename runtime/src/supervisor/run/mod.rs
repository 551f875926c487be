//! The supervisor's watch loop (see the module docs of `supervisor`).

mod stop;

use std::collections::HashSet;
use std::path::PathBuf;
use std::process::Command;
use std::time::Duration;

use super::child::{DeathCause, Process};
use super::cleanup::{self, DeadNodeCleanup, RunFootprint};
use super::heartbeat::{ChildState, HEARTBEAT_TOPIC, Heartbeat, env, heartbeat_qos};
use super::spec::{ChildSpec, RestartPolicy, SupervisorConfig};
use super::start::StartAnnouncer;
use super::{RestartRecord, SupervisorError, SupervisorStatus};
use crate::clock::MonotonicTime;
use crate::fault::{FaultEvent, FaultLog, KillSpec};
use crate::node::RuntimeNode;
use crate::shutdown;
use crate::topic::{Receive, Topic, TopicSubscriber};

/// How often at most the node list is scanned for dead nodes. A scan reads every
/// node's details file (TOML): with 55 nodes (50 + 20) a scan every 100 ms took a tenth
/// of the 2 cores' time (perf, 2026-12-16). Waitpid sees a dead child at once; the scan
/// is the second witness.
const NODE_SCAN_INTERVAL: Duration = Duration::from_secs(1);

/// What the log says of a dead child's restart: it will restart, it is never
/// restarted (a policy of `max = 0`), or its `used` restarts exhausted the window.
fn restart_verdict(policy: &RestartPolicy, used: u32, gave_up: bool) -> String {
    match (gave_up, policy.max) {
        (false, _) => "will restart".to_owned(),
        (true, 0) => "it is never restarted (its restart policy allows none)".to_owned(),
        (true, max) => format!("no restarts left ({used} used; at most {max} within {} s)", policy.window_s),
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    Starting { since: MonotonicTime },
    Ready,
    Finished(DeathCause),
    WaitingForRestart { at: MonotonicTime, cause: DeathCause },
    GaveUp(DeathCause),
}

#[derive(Debug)]
struct Slot {
    spec: ChildSpec,
    index: u32,
    process: Option<Process>,
    pid: Option<i32>,
    phase: Phase,
    last_beat: MonotonicTime,
    last_step: Option<u64>,
    restart_times_s: Vec<f64>,
    restarts: u32,
    kill_reason: Option<DeathCause>,
}

/// The supervisor's own iceoryx2 node and heartbeat ports; dropped before
/// the final sweep of the run's files.
#[derive(Debug)]
struct Ports {
    heartbeats: TopicSubscriber<Heartbeat>,
    _topic: Topic<Heartbeat>,
    start: StartAnnouncer,
    node: RuntimeNode,
}

/// Runs and watches a set of child processes (see the module docs).
///
/// Call [`Supervisor::shutdown`] at the end; dropping a supervisor without
/// it SIGKILLs the children that are still running.
#[derive(Debug)]
pub struct Supervisor {
    config: SupervisorConfig,
    slots: Vec<Slot>,
    ports: Option<Ports>,
    started: MonotonicTime,
    /// When the start signal went out: a ready child may be silent until then (it waits
    /// at the gate, or for the first input of a run that has not begun).
    announced: Option<MonotonicTime>,
    last_node_scan: MonotonicTime,
    run_step: Option<u64>,
    pending_kills: Vec<KillSpec>,
    expected_kills: Vec<KillSpec>,
    restarts: Vec<RestartRecord>,
    fault_log: FaultLog,
    cleaned: DeadNodeCleanup,
    interrupted_records: Vec<PathBuf>,
    footprint: RunFootprint,
    status: SupervisorStatus,
}

impl Supervisor {
    /// Prepares to run `children`: removes dead nodes left on the host by
    /// crashed runs, creates the node `herd/<run-id>/supervisor` and the
    /// heartbeat topic. Nothing is spawned yet.
    pub fn new(config: SupervisorConfig, children: Vec<ChildSpec>) -> Result<Self, SupervisorError> {
        let mut names = HashSet::new();
        for child in &children {
            if !names.insert(child.name.clone()) {
                return Err(SupervisorError::DuplicateName(child.name.clone()));
            }
        }
        let cleaned = cleanup::remove_dead_nodes(None);
        let interrupted = cleanup::remove_interrupted_leftovers();
        let node = RuntimeNode::create(&config.prefix, "supervisor")?;
        let topic = Topic::<Heartbeat>::open_or_create(&node, HEARTBEAT_TOPIC, &heartbeat_qos(children.len()))?;
        let heartbeats = topic.subscriber()?;
        let start = StartAnnouncer::open(&node, children.len())?;
        let now = MonotonicTime::now();
        let slots = children
            .into_iter()
            .enumerate()
            .map(|(i, spec)| Slot {
                spec,
                index: i as u32,
                process: None,
                pid: None,
                phase: Phase::Starting { since: now },
                last_beat: now,
                last_step: None,
                restart_times_s: vec![],
                restarts: 0,
                kill_reason: None,
            })
            .collect();
        Ok(Self {
            config,
            slots,
            ports: Some(Ports { heartbeats, start, _topic: topic, node }),
            started: now,
            announced: None,
            last_node_scan: now,
            run_step: None,
            pending_kills: vec![],
            expected_kills: vec![],
            restarts: vec![],
            fault_log: FaultLog::new(),
            cleaned,
            interrupted_records: interrupted,
            footprint: RunFootprint::default(),
            status: SupervisorStatus::Running,
        })
    }

    /// Schedules SIGKILLs of processes when the run reaches given steps
    /// (fault injection; logged in the fault log).
    pub fn schedule_kills(&mut self, kills: impl IntoIterator<Item = KillSpec>) {
        self.pending_kills.extend(kills);
    }

    /// Expects the children to kill themselves with SIGKILL at given steps (fault
    /// injection done by the children, on their own step, so that a kill lands exactly
    /// there): each such death of a named child is logged in the fault log at the step of
    /// its first expected kill, then treated as any other death.
    pub fn expect_kills(&mut self, kills: impl IntoIterator<Item = KillSpec>) {
        self.expected_kills.extend(kills);
        self.expected_kills.sort_by_key(|k| k.step);
    }

    /// Spawns every child and waits until all report ready.
    pub fn start(&mut self) -> Result<(), SupervisorError> {
        for i in 0..self.slots.len() {
            self.spawn(i).map_err(|source| SupervisorError::Spawn {
                name: self.slots[i].spec.name.clone(),
                program: self.slots[i].spec.program.display().to_string(),
                source,
            })?;
        }
        self.wait_ready()
    }

    /// Waits until every child that is not finished reports ready (children
    /// that die meanwhile are restarted under their policy).
    pub fn wait_ready(&mut self) -> Result<(), SupervisorError> {
        let deadline = MonotonicTime::now() + self.config.ready_timeout;
        loop {
            match self.poll() {
                SupervisorStatus::Terminated => return Err(SupervisorError::Terminated),
                SupervisorStatus::GaveUp { process, cause } => {
                    return Err(SupervisorError::GaveUpDuringStart { process, cause });
                }
                _ => {}
            }
            let missing: Vec<String> = self
                .slots
                .iter()
                .filter(|s| !matches!(s.phase, Phase::Ready | Phase::Finished(_)))
                .map(|s| s.spec.name.clone())
                .collect();
            if missing.is_empty() {
                if let Some(ports) = self.ports.as_mut() {
                    ports.start.announce(self.slots.len())?;
                }
                self.announced.get_or_insert_with(MonotonicTime::now);
                self.footprint.merge(&RunFootprint::collect(&self.config.prefix));
                return Ok(());
            }
            if deadline.has_passed() {
                return Err(SupervisorError::NotReady { missing });
            }
        }
    }

    /// The largest step any child reported so far.
    pub fn current_step(&self) -> Option<u64> {
        self.run_step
    }

    /// The restarts so far.
    pub fn restarts(&self) -> &[RestartRecord] {
        &self.restarts
    }

    /// Restarts of child `name` so far.
    pub fn restart_count(&self, name: &str) -> u32 {
        self.slots.iter().find(|s| s.spec.name == name).map_or(0, |s| s.restarts)
    }

    /// The current pid of child `name`.
    pub fn pid(&self, name: &str) -> Option<i32> {
        self.slots.iter().find(|s| s.spec.name == name).and_then(|s| s.process.as_ref().map(Process::pid))
    }

    /// Whether child `name` has reported ready since its last (re)start.
    pub fn is_ready(&self, name: &str) -> bool {
        self.slots.iter().any(|s| s.spec.name == name && s.phase == Phase::Ready)
    }

    /// SIGKILLs child `name` now (fault injection; logged at the current step).
    pub fn kill(&mut self, name: &str) -> bool {
        let step = self.run_step.unwrap_or(0);
        let Some(slot) = self.slots.iter().find(|s| s.spec.name == name) else {
            return false;
        };
        let Some(process) = &slot.process else {
            return false;
        };
        process.signal(libc::SIGKILL);
        self.log(&format!("killing {name} at step {step} (fault injection)"));
        self.fault_log.record(step, FaultEvent::Kill { process: name.to_owned() });
        true
    }

    fn log(&self, message: &str) {
        if self.config.log_to_stderr {
            eprintln!("supervisor: {message}");
        }
    }

    fn spawn(&mut self, i: usize) -> std::io::Result<()> {
        let count = self.slots.len();
        let run_step = self.run_step;
        let slot = &mut self.slots[i];
        let mut command = Command::new(&slot.spec.program);
        command
            .args(&slot.spec.args)
            .envs(slot.spec.env.iter().map(|(k, v)| (k, v)))
            .env(env::RUN_ID, self.config.prefix.run_id())
            .env(env::PROCESS_NAME, &slot.spec.name)
            .env(env::CHILD_INDEX, slot.index.to_string())
            .env(env::CHILD_COUNT, count.to_string())
            .env(env::RESTARTS, slot.restarts.to_string());
        if let Some(step) = run_step {
            command.env(env::START_STEP, step.to_string());
        }
        let process = Process::spawn(&mut command)?;
        let now = MonotonicTime::now();
        slot.pid = Some(process.pid());
        slot.process = Some(process);
        slot.phase = Phase::Starting { since: now };
        slot.last_beat = now;
        Ok(())
    }

    /// One watch iteration: waits up to the poll interval for heartbeats,
    /// reaps dead children, scans node liveness, enforces heartbeat
    /// timeouts and scheduled kills, and performs due restarts.
    pub fn poll(&mut self) -> SupervisorStatus {
        self.receive_heartbeats();
        self.reap();
        self.scan_nodes();
        self.enforce_timeouts();
        self.fire_scheduled_kills();
        self.restart_due();
        self.status = self.evaluate();
        self.status.clone()
    }

    /// Polls until the status is no longer `Running`, or `stop` returns true
    /// (checked after every poll; it sees the supervisor, e.g. its step).
    pub fn run_until(&mut self, mut stop: impl FnMut(&Supervisor) -> bool) -> SupervisorStatus {
        loop {
            let status = self.poll();
            if status != SupervisorStatus::Running || stop(self) {
                return status;
            }
        }
    }

    /// Takes the heartbeats that arrived within one poll interval.
    ///
    /// With a kill scheduled at a step it wakes on the first beat, so that the kill
    /// lands on its step. Otherwise it sleeps the whole interval and reads what came:
    /// being woken by every child's beat of every step (N + 4 per step) cost the
    /// constellation a fifth of its 2 cores, for a watch that only needs the interval.
    fn receive_heartbeats(&mut self) {
        let mut deadline = MonotonicTime::now() + self.config.poll_interval;
        let wake_on_beat = !self.pending_kills.is_empty();
        let Some(ports) = self.ports.as_mut() else {
            return;
        };
        if !wake_on_beat {
            std::thread::sleep(deadline.remaining());
            deadline = MonotonicTime::now();
        }
        let mut beats = Vec::new();
        while let Ok(Receive::Message(m)) = ports.heartbeats.receive_next(deadline) {
            beats.push(m.payload);
            deadline = MonotonicTime::now(); // take what is there, then go on
        }
        for beat in beats {
            self.on_heartbeat(beat);
        }
    }

    fn on_heartbeat(&mut self, beat: Heartbeat) {
        let Some(slot) = self.slots.get_mut(beat.child as usize) else {
            return;
        };
        // Ignore beats of an earlier incarnation still in the buffer.
        if slot.pid != Some(beat.pid as i32) {
            return;
        }
        slot.last_beat = MonotonicTime::now();
        match beat.child_state() {
            Some(ChildState::Ready) if matches!(slot.phase, Phase::Starting { .. }) => slot.phase = Phase::Ready,
            Some(ChildState::Alive | ChildState::Done) => {
                if matches!(slot.phase, Phase::Starting { .. }) {
                    slot.phase = Phase::Ready;
                }
                slot.last_step = Some(beat.step);
                self.run_step = Some(self.run_step.map_or(beat.step, |s| s.max(beat.step)));
            }
            _ => {}
        }
    }

    fn reap(&mut self) {
        for i in 0..self.slots.len() {
            let cause = self.slots[i].process.as_mut().and_then(Process::try_reap);
            if let Some(cause) = cause {
                self.on_death(i, cause);
            }
        }
    }

    fn on_death(&mut self, i: usize, reaped: DeathCause) {
        let now = MonotonicTime::now();
        let now_s = now.saturating_since(self.started).as_secs_f64();
        let name = self.slots[i].spec.name.clone();
        if reaped == (DeathCause::Signaled { signal: libc::SIGKILL })
            && self.slots[i].kill_reason.is_none()
            && let Some(at) = self.expected_kills.iter().position(|k| k.process == name)
        {
            let kill = self.expected_kills.remove(at);
            self.log(&format!("{name} killed itself at step {} (fault injection)", kill.step));
            self.fault_log.record(kill.step, FaultEvent::Kill { process: name.clone() });
        }
        let slot = &mut self.slots[i];
        slot.process = None;
        let cause = slot.kill_reason.take().unwrap_or(reaped);
        slot.phase = if cause.is_success() {
            Phase::Finished(cause)
        } else if slot.spec.restart.allows_restart(&slot.restart_times_s, now_s) {
            Phase::WaitingForRestart { at: now + slot.spec.restart.backoff(), cause }
        } else {
            Phase::GaveUp(cause)
        };
        let phase = slot.phase;
        if !cause.is_success() {
            let verdict = restart_verdict(&slot.spec.restart, slot.restarts, matches!(phase, Phase::GaveUp(_)));
            self.log(&format!("{name} {cause} at step {}; {verdict}", self.step_text()));
        }
    }

    fn step_text(&self) -> String {
        self.run_step.map_or_else(|| "-".to_owned(), |s| s.to_string())
    }

    fn scan_nodes(&mut self) {
        let now = MonotonicTime::now();
        if now.saturating_since(self.last_node_scan) < NODE_SCAN_INTERVAL {
            return;
        }
        self.last_node_scan = now;
        let dead = cleanup::dead_node_pids(&self.config.prefix);
        if dead.is_empty() {
            return;
        }
        // A dead node of a child we think is alive: the process is gone or
        // going; make sure, and let the next reap see it.
        for (_, pid) in &dead {
            let slot = self.slots.iter().find(|s| s.pid == Some(*pid));
            if let Some(process) = slot.and_then(|s| s.process.as_ref()) {
                process.signal(libc::SIGKILL);
            }
        }
        self.footprint.merge(&RunFootprint::collect(&self.config.prefix));
        self.absorb_cleanup(cleanup::remove_dead_nodes(Some(&self.config.prefix)));
    }

    fn absorb_cleanup(&mut self, report: DeadNodeCleanup) {
        self.cleaned.removed.extend(report.removed);
        self.cleaned.failed.extend(report.failed);
    }

    fn enforce_timeouts(&mut self) {
        let now = MonotonicTime::now();
        let (heartbeat, ready) = (self.config.heartbeat_timeout, self.config.ready_timeout);
        let announced = self.announced;
        for slot in &mut self.slots {
            let Some(process) = &slot.process else {
                continue;
            };
            let reason = match slot.phase {
                Phase::Ready
                    if let (Some(t), Some(start)) = (heartbeat, announced)
                        && now.saturating_since(slot.last_beat.max(start)) > t =>
                {
                    DeathCause::HeartbeatTimeout
                }
                Phase::Starting { since } if now.saturating_since(since) > ready => DeathCause::ReadyTimeout,
                _ => continue,
            };
            if slot.kill_reason.is_none() {
                process.signal(libc::SIGKILL);
                slot.kill_reason = Some(reason);
            }
        }
    }

    fn fire_scheduled_kills(&mut self) {
        let Some(step) = self.run_step else { return };
        let (due, later): (Vec<KillSpec>, Vec<KillSpec>) =
            std::mem::take(&mut self.pending_kills).into_iter().partition(|k| k.step <= step);
        self.pending_kills = later;
        for kill in due {
            self.kill(&kill.process);
        }
    }

    fn restart_due(&mut self) {
        let now = MonotonicTime::now();
        for i in 0..self.slots.len() {
            let Phase::WaitingForRestart { at, cause } = self.slots[i].phase else {
                continue;
            };
            if at > now {
                continue;
            }
            // Free the dead incarnation's ports before the new one opens them.
            self.footprint.merge(&RunFootprint::collect(&self.config.prefix));
            self.absorb_cleanup(cleanup::remove_dead_nodes(Some(&self.config.prefix)));
            if let Some(ports) = &self.ports {
                let _ = ports.node.iceoryx2().try_cleanup_dead_nodes();
            }
            let slot = &mut self.slots[i];
            slot.restarts += 1;
            slot.restart_times_s.push(now.saturating_since(self.started).as_secs_f64());
            let attempt = slot.restarts;
            let name = slot.spec.name.clone();
            let spawned = self.spawn(i);
            let pid = spawned.as_ref().ok().and(self.slots[i].pid);
            let step = self.run_step;
            self.restarts.push(RestartRecord {
                process: name.clone(),
                attempt,
                step,
                cause,
                at_s: now.saturating_since(self.started).as_secs_f64(),
                pid,
            });
            self.fault_log.record(step.unwrap_or(0), FaultEvent::Restart { process: name.clone(), attempt });
            self.log(&format!("restarting {name} at step {} (attempt {attempt}, {cause})", self.step_text()));
            if spawned.is_err() {
                self.on_death(i, DeathCause::SpawnFailed);
            }
        }
    }

    fn evaluate(&self) -> SupervisorStatus {
        if shutdown::termination_requested() {
            return SupervisorStatus::Terminated;
        }
        if let Some(slot) = self.slots.iter().find(|s| matches!(s.phase, Phase::GaveUp(_))) {
            let Phase::GaveUp(cause) = slot.phase else { unreachable!() };
            return SupervisorStatus::GaveUp { process: slot.spec.name.clone(), cause };
        }
        if self.slots.iter().all(|s| matches!(s.phase, Phase::Finished(_))) {
            return SupervisorStatus::AllFinished;
        }
        SupervisorStatus::Running
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_child_that_is_never_restarted_is_not_said_to_have_used_its_restarts() {
        let never = restart_verdict(&RestartPolicy::NEVER, 0, true);
        assert!(never.contains("never restarted") && !never.contains("left"), "{never}");
        let exhausted = restart_verdict(&RestartPolicy::default(), 3, true);
        assert_eq!(exhausted, "no restarts left (3 used; at most 3 within 10 s)");
        assert_eq!(restart_verdict(&RestartPolicy::default(), 1, false), "will restart");
    }
}
