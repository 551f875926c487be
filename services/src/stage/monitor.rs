//! The monitor process: it listens to every topic and records, per step k, from the
//! publish times in the message headers:
//!
//! - `sensing`: Observation(k) − WorldState(k);
//! - `decision`: Estimate_i(k) − Observation(k), per defender;
//! - `negotiation`: Decision_i(k) − Estimate_i(k), per defender;
//! - `control`: Command(k) − the last Decision_i(k);
//! - `plant`: StepReport(k) − Command(k) received by the plant;
//! - `end_to_end`: WorldState(k) published -> Command(k) received by the plant (a held
//!   command counts a miss instead).
//!
//! A step is recorded when the plant's StepReport(k) arrives (everything of step k was
//! published before it). At the end it writes `latency.json`, `latency.hlog` and
//! `latency_percentiles.csv` into the run folder.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::time::Duration;

use anyhow::{Context, Result};
use herding_runtime::clock::MonotonicTime;
use herding_runtime::monitor::END_TO_END;
use herding_runtime::topic::{Message, TopicError};
use herding_runtime::{LatencyMonitor, Receive, TopicSubscriber};

use crate::messages::status;
use crate::process::{StageArgs, StageProcess};

/// File names of the monitor's outputs in the run folder.
pub mod files {
    pub const SUMMARY: &str = "latency.json";
    pub const INTERVAL_LOG: &str = "latency.hlog";
    pub const PERCENTILES: &str = "latency_percentiles.csv";
}

/// Publish times (ns) of one step's messages.
#[derive(Clone, Debug, Default)]
struct StepTimes {
    world: Option<u64>,
    observation: Option<u64>,
    estimates: Vec<Option<u64>>,
    decisions: Vec<Option<u64>>,
    command: Option<u64>,
}

fn ns(d: u64) -> Duration {
    Duration::from_nanos(d)
}

/// Which topic a publish time came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Source {
    World,
    Observation,
    Estimate,
    Decision,
    Command,
}

impl StepTimes {
    fn new(n: usize) -> Self {
        Self { estimates: vec![None; n], decisions: vec![None; n], ..Self::default() }
    }

    /// Notes the publish time `t` of the message of `source` from sender `sender`.
    fn note(&mut self, source: Source, sender: usize, t: u64) {
        let slot = match source {
            Source::World => Some(&mut self.world),
            Source::Observation => Some(&mut self.observation),
            Source::Estimate => self.estimates.get_mut(sender),
            Source::Decision => self.decisions.get_mut(sender),
            Source::Command => Some(&mut self.command),
        };
        if let Some(slot) = slot {
            *slot = Some(t);
        }
    }

    fn record(&self, monitor: &mut LatencyMonitor, report_ns: u64, command_received_ns: Option<u64>) {
        let gap = |a: Option<u64>, b: Option<u64>| match (a, b) {
            (Some(a), Some(b)) => Some(ns(b.saturating_sub(a))),
            _ => None,
        };
        if let Some(d) = gap(self.world, self.observation) {
            monitor.record("sensing", d);
        }
        for (e, d) in self.estimates.iter().zip(&self.decisions) {
            if let Some(x) = gap(self.observation, *e) {
                monitor.record("decision", x);
            }
            if let Some(x) = gap(*e, *d) {
                monitor.record("negotiation", x);
            }
        }
        let last_decision = self.decisions.iter().flatten().max().copied();
        if let Some(d) = gap(last_decision, self.command) {
            monitor.record("control", d);
        }
        if let Some(d) = gap(command_received_ns, Some(report_ns)) {
            monitor.record("plant", d);
        }
    }
}

/// Every message waiting in `subscriber`, without waiting.
fn drain<T: Message>(
    subscriber: &mut TopicSubscriber<T>,
    mut each: impl FnMut(u64, u32, u64),
) -> Result<(), TopicError> {
    while let Receive::Message(m) = subscriber.receive_next(MonotonicTime::now())? {
        each(m.header.step, m.header.source, m.header.publish_time_ns);
    }
    Ok(())
}

/// The monitor process's life.
pub fn run(args: &StageArgs) -> Result<()> {
    let mut p = StageProcess::start(args)?;
    let n = p.mission.defenders();
    let mut world = p.ports.world_state.subscriber()?;
    let mut observation = p.ports.observation.subscriber()?;
    let mut estimate = p.ports.estimate.subscriber()?;
    let mut decision = p.ports.decision.subscriber()?;
    let mut command = p.ports.command.subscriber()?;
    let mut reports = p.ports.step_report.subscriber()?;
    p.ready()?;
    let mut monitor = LatencyMonitor::new(p.constellation.timing.budget());
    let mut steps: BTreeMap<u64, StepTimes> = BTreeMap::new();
    let mut last_interval = MonotonicTime::now();
    let mut step = 0;
    loop {
        let report = match reports.receive_next(MonotonicTime::now() + Duration::from_millis(200))? {
            Receive::Message(r) => Some(r),
            Receive::TimedOut => None,
            Receive::Terminated => break,
        };
        let mut events: Vec<(Source, u64, u32, u64)> = Vec::new();
        drain(&mut world, |k, s, t| events.push((Source::World, k, s, t)))?;
        drain(&mut observation, |k, s, t| events.push((Source::Observation, k, s, t)))?;
        drain(&mut estimate, |k, s, t| events.push((Source::Estimate, k, s, t)))?;
        drain(&mut decision, |k, s, t| events.push((Source::Decision, k, s, t)))?;
        drain(&mut command, |k, s, t| events.push((Source::Command, k, s, t)))?;
        for (source, k, s, t) in events {
            steps.entry(k).or_insert_with(|| StepTimes::new(n)).note(source, s as usize, t);
        }
        let now = MonotonicTime::now();
        if now.saturating_since(last_interval) >= Duration::from_secs(1) {
            monitor.end_interval(now);
            last_interval = now;
        }
        let Some(report) = report else { continue };
        step = report.header.step;
        p.beat(step)?;
        let r = report.payload;
        if r.world_published_ns != 0 {
            let received = (r.command_held == 0).then_some(r.command_received_ns);
            match received {
                Some(at) => monitor.record(END_TO_END, ns(at.saturating_sub(r.world_published_ns))),
                None => monitor.record_miss(END_TO_END),
            }
            if let Some(times) = steps.get(&step) {
                times.record(&mut monitor, report.header.publish_time_ns, received);
            }
        }
        steps.retain(|k, _| *k > step);
        if status::is_terminal(r.status) {
            break;
        }
    }
    write_outputs(&p, &monitor)?;
    p.finish(step)
}

fn write_outputs(p: &StageProcess, monitor: &LatencyMonitor) -> Result<()> {
    let out = &p.out;
    let path = out.join(files::SUMMARY);
    std::fs::write(&path, monitor.summary().to_json() + "\n").with_context(|| format!("cannot write {}", path.display()))?;
    let path = out.join(files::INTERVAL_LOG);
    let mut log = BufWriter::new(File::create(&path).with_context(|| format!("cannot write {}", path.display()))?);
    monitor.write_interval_log(&mut log)?;
    let path = out.join(files::PERCENTILES);
    let mut csv = BufWriter::new(File::create(&path).with_context(|| format!("cannot write {}", path.display()))?);
    monitor.write_percentile_csv(&mut csv)?;
    Ok(())
}
