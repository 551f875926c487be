//! `herd replay`: a recording's decisions re-run. Every defender's [`DefenderLoop`] (the
//! code the defender process runs) is fed, step by step, the recorded Observation(k) and
//! the neighbours' recorded Estimate_j(k) (or the exchange's batch), with the recorded
//! constellation's seeded losses and delays; its Estimate_i(k) and Decision_i(k) are
//! compared bit for bit with the recorded ones. A lockstep run replays without a
//! difference. From a step K another strategy can take over (`--from-step K --strategy
//! S`): the replay then says where its decisions first depart from the recorded ones.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use herding::world::DefenderStrategy;
use serde::Serialize;

use crate::constellation::{Constellation, ConstellationError, EstimateExchange};
use crate::messages::{
    CommandMsg, DecisionMsg, EstimateBatchMsg, EstimateMsg, MessageError, ObservationMsg, StepReportMsg, WorldStateMsg,
    status,
};
use crate::record::{self, Recorded};
use crate::stage::defender::{DefenderLoop, Observed};
use crate::stats::ProcessStats;

/// Why a recording could not be replayed.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The file could not be read.
    #[error("cannot read the recording {path}: {cause}")]
    Read {
        /// The file.
        path: String,
        /// The I/O error.
        cause: std::io::Error,
    },
    /// The file is not a readable MCAP file.
    #[error("{path} is not a readable MCAP recording: {reason}")]
    NotMcap {
        /// The file.
        path: String,
        /// What the MCAP reader said.
        reason: String,
    },
    /// The file has no constellation metadata (not written by `herd run --record`).
    #[error(
        "{path} holds no `{}` metadata record: it was not written by `herd run --record`",
        record::CONSTELLATION_METADATA
    )]
    NoConstellation {
        /// The file.
        path: String,
    },
    /// The recorded constellation does not parse or build a mission.
    #[error(transparent)]
    Constellation(#[from] ConstellationError),
    /// A recorded message does not read back.
    #[error("{path}: a message on {channel} does not read back: {reason}")]
    Record {
        /// The file.
        path: String,
        /// The channel.
        channel: String,
        /// Why.
        reason: String,
    },
    /// A recorded message is not a valid model value.
    #[error("recorded message: {0}")]
    Message(#[from] MessageError),
    /// The strategy could not be built.
    #[error("{0}")]
    Strategy(String),
}

/// The messages of one recorded step.
#[derive(Debug, Clone, Default)]
pub struct RecordedStep {
    /// WorldState(k).
    pub world: Option<WorldStateMsg>,
    /// Observation(k).
    pub observation: Option<ObservationMsg>,
    /// Estimate_i(k) by sender.
    pub estimates: BTreeMap<u32, EstimateMsg>,
    /// EstimateBatch(k) (relayed estimates only).
    pub batch: Option<EstimateBatchMsg>,
    /// Decision_i(k) by defender.
    pub decisions: BTreeMap<u32, DecisionMsg>,
    /// Command(k).
    pub command: Option<CommandMsg>,
    /// StepReport(k).
    pub report: Option<StepReportMsg>,
}

/// A recording read back.
#[derive(Debug, Clone)]
pub struct Recording {
    /// The file.
    pub path: PathBuf,
    /// The recorded run's constellation.
    pub constellation: Constellation,
    /// Its run id.
    pub run_id: String,
    /// Every channel's topic with its schema name and message encoding.
    pub channels: BTreeMap<String, (String, String)>,
    /// The messages by step.
    pub steps: BTreeMap<u64, RecordedStep>,
}

impl Recording {
    /// Reads `path`, a file of `herd run --record`.
    pub fn read(path: &Path) -> Result<Self, ReplayError> {
        let shown = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|cause| ReplayError::Read { path: shown.clone(), cause })?;
        let not_mcap = |e: mcap::McapError| ReplayError::NotMcap { path: shown.clone(), reason: e.to_string() };
        let mut metadata = None;
        for record in mcap::read::LinearReader::new(&bytes).map_err(not_mcap)? {
            if let mcap::records::Record::Metadata(m) = record.map_err(not_mcap)?
                && m.name == record::CONSTELLATION_METADATA
            {
                metadata = Some(m.metadata);
            }
        }
        let metadata = metadata.ok_or_else(|| ReplayError::NoConstellation { path: shown.clone() })?;
        let toml = metadata
            .get(record::CONSTELLATION_KEY)
            .ok_or_else(|| ReplayError::NoConstellation { path: shown.clone() })?;
        let constellation = Constellation::parse(toml, &format!("{shown} (recorded)"))?;
        let run_id = metadata.get(record::RUN_ID_KEY).cloned().unwrap_or_default();
        let mut channels = BTreeMap::new();
        let mut steps: BTreeMap<u64, RecordedStep> = BTreeMap::new();
        for message in mcap::MessageStream::new(&bytes).map_err(not_mcap)? {
            let message = message.map_err(not_mcap)?;
            let topic = message.channel.topic.clone();
            let schema = message.channel.schema.as_ref().map(|s| s.name.clone()).unwrap_or_default();
            channels.entry(topic.clone()).or_insert((schema, message.channel.message_encoding.clone()));
            let data: &[u8] = &message.data;
            let bad = |reason: String| ReplayError::Record { path: shown.clone(), channel: topic.clone(), reason };
            let read = |steps: &mut BTreeMap<u64, RecordedStep>| -> Result<(), record::RecordError> {
                fn put<T: Recorded>(
                    data: &[u8],
                    steps: &mut BTreeMap<u64, RecordedStep>,
                    slot: impl FnOnce(&mut RecordedStep, u32, T),
                ) -> Result<(), record::RecordError> {
                    let (header, message) = record::decode::<T>(data)?;
                    slot(steps.entry(header.step).or_default(), header.source, message);
                    Ok(())
                }
                match topic.strip_prefix("/herd/") {
                    Some(t) if t == WorldStateMsg::TOPIC => put(data, steps, |s, _, m| s.world = Some(m)),
                    Some(t) if t == ObservationMsg::TOPIC => put(data, steps, |s, _, m| s.observation = Some(m)),
                    Some(t) if t == EstimateMsg::TOPIC => put(data, steps, |s, i, m| {
                        s.estimates.insert(i, m);
                    }),
                    Some(t) if t == EstimateBatchMsg::TOPIC => put(data, steps, |s, _, m| s.batch = Some(m)),
                    Some(t) if t == DecisionMsg::TOPIC => put(data, steps, |s, i, m| {
                        s.decisions.insert(i, m);
                    }),
                    Some(t) if t == CommandMsg::TOPIC => put(data, steps, |s, _, m| s.command = Some(m)),
                    Some(t) if t == StepReportMsg::TOPIC => put(data, steps, |s, _, m| s.report = Some(m)),
                    // The scene and the latency are for viewers.
                    _ => Ok(()),
                }
            };
            read(&mut steps).map_err(|e| bad(e.to_string()))?;
        }
        Ok(Self { path: path.to_path_buf(), constellation, run_id, channels, steps })
    }
}

/// Where a replayed decision first departs from the recorded one.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Difference {
    /// Step k.
    pub step: u64,
    /// Defender i.
    pub defender: usize,
    /// `estimate` (Estimate_i(k): θ_i(k)) or `decision` (Decision_i(k)).
    pub message: &'static str,
    /// The first field that differs (or `missing` where nothing was recorded).
    pub field: &'static str,
    /// The recorded values of that field.
    pub recorded: Vec<f64>,
    /// The replayed values.
    pub replayed: Vec<f64>,
}

/// What a replay found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReplayReport {
    /// The recording.
    pub recording: PathBuf,
    /// The strategy that decided until the hand-over (the recorded one).
    pub recorded_strategy: String,
    /// The step from which another strategy decided, and its name.
    pub handed_over: Option<(u64, String)>,
    /// Steps replayed (up to and with the first difference).
    pub steps: u64,
    /// Decisions (of every defender) replayed.
    pub decisions: u64,
    /// The first difference, if any.
    pub first_difference: Option<Difference>,
}

/// The first field of `recorded` and `replayed` (named `fields`) whose bits differ.
fn first_field(
    message: &'static str,
    step: u64,
    defender: usize,
    fields: &[(&'static str, Vec<f64>, Vec<f64>)],
) -> Option<Difference> {
    fields.iter().find(|(_, a, b)| a.iter().map(|v| v.to_bits()).ne(b.iter().map(|v| v.to_bits()))).map(
        |(field, recorded, replayed)| Difference {
            step,
            defender,
            message,
            field,
            recorded: recorded.clone(),
            replayed: replayed.clone(),
        },
    )
}

/// A replayed message of which nothing was recorded.
fn missing(message: &'static str, step: u64, defender: usize, replayed: Vec<f64>) -> Difference {
    Difference { step, defender, message, field: "missing", recorded: vec![], replayed }
}

fn estimate_difference(
    step: u64,
    i: usize,
    recorded: Option<&EstimateMsg>,
    replayed: &EstimateMsg,
) -> Option<Difference> {
    let Some(r) = recorded else { return Some(missing("estimate", step, i, replayed.theta.to_vec())) };
    first_field(
        "estimate",
        step,
        i,
        &[
            ("theta", r.theta.to_vec(), replayed.theta.to_vec()),
            ("neighbour_count", vec![f64::from(r.neighbour_count)], vec![f64::from(replayed.neighbour_count)]),
        ],
    )
}

fn decision_difference(
    step: u64,
    i: usize,
    recorded: Option<&DecisionMsg>,
    replayed: &DecisionMsg,
) -> Option<Difference> {
    let Some(r) = recorded else { return Some(missing("decision", step, i, replayed.slot.to_vec())) };
    first_field(
        "decision",
        step,
        i,
        &[
            ("rate", r.rate.to_vec(), replayed.rate.to_vec()),
            ("theta_next", r.theta_next.to_vec(), replayed.theta_next.to_vec()),
            ("slot", r.slot.to_vec(), replayed.slot.to_vec()),
            ("slot_velocity", r.slot_velocity.to_vec(), replayed.slot_velocity.to_vec()),
        ],
    )
}

/// A maker of defender strategies (one per defender).
pub type StrategyMaker<'a> = &'a dyn Fn() -> Result<Box<dyn DefenderStrategy>, String>;

/// Replays `recording`'s decisions, with the recorded strategy, or from step K on with
/// another (`hand_over = Some((K, name, maker))`), until the first difference.
pub fn replay(
    recording: &Recording,
    hand_over: Option<(u64, &str, StrategyMaker<'_>)>,
) -> Result<ReplayReport, ReplayError> {
    let c = &recording.constellation;
    let mission = c.mission()?;
    let n = mission.defenders();
    let mut defenders = Vec::with_capacity(n);
    for i in 0..n {
        let strategy =
            crate::stage::defender::defender_strategy(c).map_err(|e| ReplayError::Strategy(format!("{e:#}")))?;
        defenders.push(DefenderLoop::new(i, &mission, c, strategy, false));
    }
    let mut stats = ProcessStats::new("replay", 0);
    let mut report = ReplayReport {
        recording: recording.path.clone(),
        recorded_strategy: c.strategy.name().to_string(),
        handed_over: hand_over.as_ref().map(|(k, name, _)| (*k, name.to_string())),
        steps: 0,
        decisions: 0,
        first_difference: None,
    };
    for (&k, step) in &recording.steps {
        let Some(observation) = &step.observation else { continue };
        if status::is_terminal(observation.status) {
            break;
        }
        if let Some((from, _, maker)) = &hand_over
            && k == *from
        {
            for defender in &mut defenders {
                defender.hand_over(maker().map_err(ReplayError::Strategy)?);
            }
        }
        let broadcast = observation.to_observation()?;
        let observed: Vec<Observed> =
            defenders.iter_mut().map(|d| d.observe(k, broadcast.clone(), &mut stats)).collect();
        report.steps += 1;
        let mut first = None;
        // Every defender decides (and publishes its estimate) before any negotiates.
        for (i, (defender, seen)) in defenders.iter_mut().zip(&observed).enumerate() {
            let own = EstimateMsg::from_message(&defender.decide(seen));
            first = first.or_else(|| estimate_difference(k, i, step.estimates.get(&(i as u32)), &own));
        }
        for (i, (defender, seen)) in defenders.iter_mut().zip(&observed).enumerate() {
            let arrived = match (c.timing.estimate_exchange, &step.batch) {
                (EstimateExchange::Relay, Some(batch)) => batch.from_sources(&seen.wait_for)?,
                (EstimateExchange::Relay, None) => Vec::new(),
                (EstimateExchange::Direct, _) => seen
                    .wait_for
                    .iter()
                    .filter_map(|j| step.estimates.get(j))
                    .map(EstimateMsg::to_message)
                    .collect::<Result<_, _>>()?,
            };
            let decision = DecisionMsg::from_decision(&defender.negotiate(k, seen, arrived, &mut stats));
            report.decisions += 1;
            first = first.or_else(|| decision_difference(k, i, step.decisions.get(&(i as u32)), &decision));
        }
        if first.is_some() {
            report.first_difference = first;
            break;
        }
    }
    Ok(report)
}
