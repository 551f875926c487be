//! The monitor process: it listens to every topic and records, per step k, from the
//! publish times in the message headers:
//!
//! - `sensing`: Observation(k) − WorldState(k);
//! - `decision`: Estimate_i(k) − Observation(k), per defender;
//! - `negotiation`: Decision_i(k) − Estimate_i(k), per defender;
//! - `exchange` (relayed estimates only): EstimateBatch(k) − the last Estimate_i(k);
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
use std::io::{BufWriter, Write};
use std::time::Duration;

use anyhow::{Context, Result};
use herding_runtime::clock::MonotonicTime;
use herding_runtime::monitor::END_TO_END;
use herding_runtime::topic::{Message, TopicError};
use herding_runtime::{Connect, LatencyMonitor, Receive, TopicSubscriber};

use crate::messages::status;
use crate::process::{StageArgs, StageProcess};

/// File names of the monitor's outputs in the run folder.
pub mod files {
    /// The latency percentiles and verdict, JSON (a [`herding_runtime::LatencySummary`]).
    pub const SUMMARY: &str = "latency.json";
    /// The HdrHistogram interval log: one histogram per segment per 1 s interval.
    pub const INTERVAL_LOG: &str = "latency.hlog";
    /// The percentile curve of every segment, CSV (`stage,percentile,value_us`).
    pub const PERCENTILES: &str = "latency_percentiles.csv";
    /// One row per step with each segment's latency, µs, CSV.
    pub const STEPS: &str = "latency_steps.csv";
}

/// Publish times (ns) of one step's messages.
#[derive(Clone, Debug, Default)]
struct StepTimes {
    world: Option<u64>,
    observation: Option<u64>,
    estimates: Vec<Option<u64>>,
    batch: Option<u64>,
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
    Batch,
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
            Source::Batch => Some(&mut self.batch),
            Source::Decision => self.decisions.get_mut(sender),
            Source::Command => Some(&mut self.command),
        };
        if let Some(slot) = slot {
            *slot = Some(t);
        }
    }

    /// Records the stages of this step into `monitor`; returns them (the slowest
    /// defender's decision and negotiation) for the per-step file.
    fn record(&self, monitor: &mut LatencyMonitor, report_ns: u64, command_received_ns: Option<u64>) -> StepStages {
        let gap = |a: Option<u64>, b: Option<u64>| match (a, b) {
            (Some(a), Some(b)) => Some(ns(b.saturating_sub(a))),
            _ => None,
        };
        let mut stages = StepStages { sensing: gap(self.world, self.observation), ..StepStages::default() };
        if let Some(d) = stages.sensing {
            monitor.record("sensing", d);
        }
        for (e, d) in self.estimates.iter().zip(&self.decisions) {
            if let Some(x) = gap(self.observation, *e) {
                monitor.record("decision", x);
                stages.decision = stages.decision.max(Some(x));
            }
            if let Some(x) = gap(*e, *d) {
                monitor.record("negotiation", x);
                stages.negotiation = stages.negotiation.max(Some(x));
            }
        }
        let last_estimate = self.estimates.iter().flatten().max().copied();
        if let Some(d) = gap(last_estimate, self.batch) {
            monitor.record("exchange", d);
        }
        let last_decision = self.decisions.iter().flatten().max().copied();
        stages.control = gap(last_decision, self.command);
        if let Some(d) = stages.control {
            monitor.record("control", d);
        }
        stages.delivery = gap(self.command, command_received_ns);
        stages.plant = gap(command_received_ns, Some(report_ns));
        if let Some(d) = stages.plant {
            monitor.record("plant", d);
        }
        stages
    }
}

/// One step's stage latencies (the slowest defender's for decision and negotiation).
#[derive(Clone, Copy, Debug, Default)]
struct StepStages {
    sensing: Option<Duration>,
    decision: Option<Duration>,
    negotiation: Option<Duration>,
    control: Option<Duration>,
    /// Command published -> received by the plant.
    delivery: Option<Duration>,
    plant: Option<Duration>,
}

/// `latency_steps.csv`: one row per step, µs, empty where a message was missing.
struct StepFile {
    out: BufWriter<File>,
    path: std::path::PathBuf,
    start_ns: Option<u64>,
}

impl StepFile {
    const HEADER: &str =
        "step,time_s,end_to_end_us,sensing_us,decision_max_us,negotiation_max_us,control_us,delivery_us,plant_us";

    fn create(path: &std::path::Path) -> Result<Self> {
        let file = File::create(path).with_context(|| format!("cannot write {}", path.display()))?;
        let mut out = BufWriter::new(file);
        writeln!(out, "{}", Self::HEADER).with_context(|| format!("cannot write {}", path.display()))?;
        Ok(Self { out, path: path.to_path_buf(), start_ns: None })
    }

    fn row(&mut self, step: u64, world_ns: u64, end_to_end: Option<Duration>, s: &StepStages) -> Result<()> {
        let start = *self.start_ns.get_or_insert(world_ns);
        let us = |d: Option<Duration>| d.map_or(String::new(), |d| d.as_micros().to_string());
        writeln!(
            self.out,
            "{step},{:.6},{},{},{},{},{},{},{}",
            world_ns.saturating_sub(start) as f64 * 1e-9,
            us(end_to_end),
            us(s.sensing),
            us(s.decision),
            us(s.negotiation),
            us(s.control),
            us(s.delivery),
            us(s.plant)
        )
        .with_context(|| format!("cannot write {}", self.path.display()))
    }

    fn finish(mut self) -> Result<()> {
        self.out.flush().with_context(|| format!("cannot write {}", self.path.display()))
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
    let mut batch = p.ports.estimate_batch.as_ref().map(|t| t.subscriber()).transpose()?;
    let mut ports: Vec<&dyn Connect> = vec![&world, &observation, &estimate, &decision, &command, &reports];
    ports.extend(batch.as_ref().map(|b| b as &dyn Connect));
    if !p.connect(&ports)? {
        return p.finish(0);
    }
    p.ready()?;
    let mut monitor = LatencyMonitor::new(p.constellation.timing.budget());
    let mut steps: BTreeMap<u64, StepTimes> = BTreeMap::new();
    let mut last_interval = MonotonicTime::now();
    let mut step_file = StepFile::create(&p.out.join(files::STEPS))?;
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
        if let Some(batch) = batch.as_mut() {
            drain(batch, |k, s, t| events.push((Source::Batch, k, s, t)))?;
        }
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
            let end_to_end = received.map(|at| ns(at.saturating_sub(r.world_published_ns)));
            match end_to_end {
                Some(d) => monitor.record(END_TO_END, d),
                None => monitor.record_miss(END_TO_END),
            }
            let stages = match steps.get(&step) {
                Some(times) => times.record(&mut monitor, report.header.publish_time_ns, received),
                None => StepStages::default(),
            };
            step_file.row(step, r.world_published_ns, end_to_end, &stages)?;
        }
        steps.retain(|k, _| *k > step);
        if status::is_terminal(r.status) {
            break;
        }
    }
    step_file.finish()?;
    write_outputs(&p, &monitor)?;
    p.finish(step)
}

fn write_outputs(p: &StageProcess, monitor: &LatencyMonitor) -> Result<()> {
    let out = &p.out;
    let path = out.join(files::SUMMARY);
    std::fs::write(&path, monitor.summary().to_json() + "\n")
        .with_context(|| format!("cannot write {}", path.display()))?;
    let path = out.join(files::INTERVAL_LOG);
    let mut log = BufWriter::new(File::create(&path).with_context(|| format!("cannot write {}", path.display()))?);
    monitor.write_interval_log(&mut log)?;
    let path = out.join(files::PERCENTILES);
    let mut csv = BufWriter::new(File::create(&path).with_context(|| format!("cannot write {}", path.display()))?);
    monitor.write_percentile_csv(&mut csv)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_stage_is_the_gap_between_its_input_and_its_output_and_the_slowest_defender_counts() {
        let mut times = StepTimes::new(2);
        let ms = 1_000_000;
        times.note(Source::World, 0, 10 * ms);
        times.note(Source::Observation, 0, 11 * ms);
        times.note(Source::Estimate, 0, 12 * ms);
        times.note(Source::Estimate, 1, 14 * ms);
        times.note(Source::Decision, 0, 15 * ms);
        times.note(Source::Decision, 1, 15 * ms);
        times.note(Source::Command, 0, 17 * ms);
        times.note(Source::Estimate, 7, 99 * ms); // no such defender: ignored
        let mut monitor = LatencyMonitor::new(Duration::from_millis(66));
        let stages = times.record(&mut monitor, 20 * ms, Some(18 * ms));
        let millis = |d: Option<Duration>| d.map(|d| d.as_millis());
        assert_eq!(millis(stages.sensing), Some(1));
        assert_eq!(millis(stages.decision), Some(3), "the slower defender: 14 - 11 ms");
        assert_eq!(millis(stages.negotiation), Some(3), "defender 0: 15 - 12 ms");
        assert_eq!(millis(stages.control), Some(2), "after the last decision");
        assert_eq!((millis(stages.delivery), millis(stages.plant)), (Some(1), Some(2)));
        let summary = monitor.summary();
        let count = |name: &str| summary.stages.iter().find(|s| s.stage == name).map_or(0, |s| s.count);
        assert_eq!((count("sensing"), count("decision"), count("negotiation"), count("exchange")), (1, 2, 2, 0));
        // A step without a command records no control or plant stage.
        let mut partial = StepTimes::new(1);
        partial.note(Source::World, 0, ms);
        let stages = partial.record(&mut monitor, 5 * ms, None);
        assert_eq!((stages.sensing, stages.control, stages.plant), (None, None, None));
    }
}
