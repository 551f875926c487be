//! How the constellation's messages are written down: one MCAP channel per topic, each
//! message as JSON with its header, under a JSON schema named after the message
//! (`herd.WorldState`, ...). The flight recorder (`herd run --record`) and the live view
//! (`herd run --live`) write them; `herd replay` reads them back. A record converts back
//! to the very message that was published, bit for bit (serde_json's `float_roundtrip`).
//!
//! Besides the topics, the recorder writes two derived channels for viewers: `/scene`
//! (Foxglove's well-known `SceneUpdate`: robots, strings, slots, areas, obstacles) and
//! `/latency` (each step's end-to-end latency and the misses so far).

use std::borrow::Cow;

use schemars::JsonSchema;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use herding_runtime::MessageHeader;
use herding_runtime::topic::Message;

use crate::messages::{
    CommandMsg, DecisionMsg, EstimateBatchMsg, EstimateMsg, MessageError, ObservationMsg, RobotState, StepReportMsg,
    WorldStateMsg,
};
use crate::ports::names;

/// The MCAP metadata record that holds the resolved constellation.
pub const CONSTELLATION_METADATA: &str = "herd.constellation";
/// Its key: the resolved constellation file, TOML.
pub const CONSTELLATION_KEY: &str = "constellation.toml";
/// Its key: the run id (the shared-memory prefix).
pub const RUN_ID_KEY: &str = "run_id";
/// The JSON message encoding of every channel but `/scene`.
pub const JSON: &str = "json";

/// The header of every recorded message, as published.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct HeaderRecord {
    /// Run id (the numeric form of the run prefix).
    pub run_id: u64,
    /// Episode within the run.
    pub episode: u32,
    /// The sender among the topic's publishers (defender i for estimates and decisions).
    pub source: u32,
    /// Step k.
    pub step: u64,
    /// CLOCK_MONOTONIC publish time, ns.
    pub publish_time_ns: u64,
}

impl From<MessageHeader> for HeaderRecord {
    fn from(h: MessageHeader) -> Self {
        Self {
            run_id: h.run_id,
            episode: h.episode,
            source: h.source,
            step: h.step,
            publish_time_ns: h.publish_time_ns,
        }
    }
}

/// One recorded message: its header and its payload.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Envelope<R> {
    /// The message header.
    pub header: HeaderRecord,
    /// The payload, its valid entries only.
    pub payload: R,
}

/// A message that has a recorded form: its topic, schema name and the conversions.
pub trait Recorded: Message {
    /// The JSON form of the payload.
    type Record: Serialize + DeserializeOwned + JsonSchema;
    /// The topic name under the run prefix ([`names`]).
    const TOPIC: &'static str;
    /// The schema name.
    const SCHEMA: &'static str;
    /// The recorded form.
    fn record(&self) -> Self::Record;
    /// The message back, exactly as published; counts above the capacities are errors.
    fn from_record(record: &Self::Record) -> Result<Self, MessageError>;
}

/// The MCAP channel (Foxglove topic) of a constellation topic.
pub fn channel_of(topic: &str) -> String {
    format!("/herd/{topic}")
}

/// The JSON schema of `R`, subschemas inlined (Foxglove resolves no references).
pub fn json_schema<R: JsonSchema>() -> Vec<u8> {
    let generator = schemars::generate::SchemaSettings::draft07()
        .with(|settings| settings.inline_subschemas = true)
        .into_generator();
    serde_json::to_vec(&generator.into_root_schema_for::<R>()).expect("a JSON schema serialises")
}

/// The Foxglove schema of a recorded message type.
pub fn schema_of<T: Recorded>() -> foxglove::Schema {
    foxglove::Schema::new(T::SCHEMA, "jsonschema", Cow::Owned(json_schema::<Envelope<T::Record>>()))
}

/// The JSON bytes of a message with its header.
pub fn encode<T: Recorded>(header: MessageHeader, payload: &T) -> Vec<u8> {
    serde_json::to_vec(&Envelope { header: header.into(), payload: payload.record() }).expect("a record serialises")
}

/// Why a recorded message could not be read back.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The bytes are not the JSON of the channel's record.
    #[error("{schema}: {source}")]
    Json {
        /// The schema the message was read as.
        schema: &'static str,
        /// serde_json's error.
        source: serde_json::Error,
    },
    /// The record's counts or numbers are not a valid message.
    #[error(transparent)]
    Message(#[from] MessageError),
}

/// The message and header of a recorded `T`.
pub fn decode<T: Recorded>(bytes: &[u8]) -> Result<(HeaderRecord, T), RecordError> {
    let envelope: Envelope<T::Record> =
        serde_json::from_slice(bytes).map_err(|source| RecordError::Json { schema: T::SCHEMA, source })?;
    Ok((envelope.header, T::from_record(&envelope.payload)?))
}

fn over(message: &'static str, field: &'static str, value: usize, capacity: usize) -> Result<(), MessageError> {
    if value > capacity { Err(MessageError::OverCapacity { message, field, value, capacity }) } else { Ok(()) }
}

/// The valid entries of a fixed-capacity array: the first `count`, at most all of them.
fn valid<T: Copy>(entries: &[T], count: u32) -> Vec<T> {
    entries[..(count as usize).min(entries.len())].to_vec()
}

fn fill<T: Copy + Default, const C: usize>(
    message: &'static str,
    field: &'static str,
    entries: &[T],
) -> Result<[T; C], MessageError> {
    over(message, field, entries.len(), C)?;
    let mut out = [T::default(); C];
    out[..entries.len()].copy_from_slice(entries);
    Ok(out)
}

/// WorldState(k) recorded: the valid robots only.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct WorldStateRecord {
    /// One of `messages::status`.
    pub status: u32,
    /// True defender states.
    pub defenders: Vec<RobotState>,
    /// True attacker states.
    pub attackers: Vec<RobotState>,
}

impl Recorded for WorldStateMsg {
    type Record = WorldStateRecord;
    const TOPIC: &'static str = names::WORLD_STATE;
    const SCHEMA: &'static str = "herd.WorldState";

    fn record(&self) -> WorldStateRecord {
        WorldStateRecord {
            status: self.status,
            defenders: valid(&self.defenders, self.defender_count),
            attackers: valid(&self.attackers, self.attacker_count),
        }
    }

    fn from_record(r: &WorldStateRecord) -> Result<Self, MessageError> {
        Ok(Self {
            defender_count: r.defenders.len() as u32,
            attacker_count: r.attackers.len() as u32,
            status: r.status,
            _pad: 0,
            defenders: fill("WorldState", "defenders", &r.defenders)?,
            attackers: fill("WorldState", "attackers", &r.attackers)?,
        })
    }
}

/// Observation(k) recorded: the valid defenders and estimates only.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ObservationRecord {
    /// k, the step observed.
    pub step: u32,
    /// 1 when the "surrounded" flag is raised.
    pub surrounded: u32,
    /// The phase code (0 defending, 1 guiding).
    pub phase: u32,
    /// The phase tracker's defending steps.
    pub defending_steps: u32,
    /// The phase tracker's reopen count.
    pub reopen_count: u32,
    /// One of `messages::status`.
    pub status: u32,
    /// Exact defender states.
    pub defenders: Vec<RobotState>,
    /// Estimated attacker states.
    pub estimates: Vec<RobotState>,
    /// c_att, m.
    pub swarm_centre: [f64; 2],
    /// v_att, m/s.
    pub swarm_velocity: [f64; 2],
    /// r_att, m.
    pub swarm_radius: f64,
}

impl Recorded for ObservationMsg {
    type Record = ObservationRecord;
    const TOPIC: &'static str = names::OBSERVATION;
    const SCHEMA: &'static str = "herd.Observation";

    fn record(&self) -> ObservationRecord {
        ObservationRecord {
            step: self.step,
            surrounded: self.surrounded,
            phase: self.phase,
            defending_steps: self.defending_steps,
            reopen_count: self.reopen_count,
            status: self.status,
            defenders: valid(&self.defenders, self.defender_count),
            estimates: valid(&self.estimates, self.attacker_count),
            swarm_centre: self.swarm_centre,
            swarm_velocity: self.swarm_velocity,
            swarm_radius: self.swarm_radius,
        }
    }

    fn from_record(r: &ObservationRecord) -> Result<Self, MessageError> {
        Ok(Self {
            step: r.step,
            defender_count: r.defenders.len() as u32,
            attacker_count: r.estimates.len() as u32,
            surrounded: r.surrounded,
            phase: r.phase,
            defending_steps: r.defending_steps,
            reopen_count: r.reopen_count,
            status: r.status,
            defenders: fill("Observation", "defenders", &r.defenders)?,
            estimates: fill("Observation", "estimates", &r.estimates)?,
            swarm_centre: r.swarm_centre,
            swarm_velocity: r.swarm_velocity,
            swarm_radius: r.swarm_radius,
        })
    }
}

/// The messages whose recorded form is the message itself (no fixed-capacity arrays).
macro_rules! recorded_as_itself {
    ($($message:ty => $topic:expr, $schema:literal;)*) => {$(
        impl Recorded for $message {
            type Record = $message;
            const TOPIC: &'static str = $topic;
            const SCHEMA: &'static str = $schema;

            fn record(&self) -> Self {
                *self
            }

            fn from_record(record: &Self) -> Result<Self, MessageError> {
                Ok(*record)
            }
        }
    )*};
}

recorded_as_itself! {
    EstimateMsg => names::ESTIMATE, "herd.Estimate";
    DecisionMsg => names::DECISION, "herd.Decision";
    StepReportMsg => names::STEP_REPORT, "herd.StepReport";
}

/// EstimateBatch(k) recorded: the valid estimates in sender order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct EstimateBatchRecord {
    /// The relayed estimates.
    pub estimates: Vec<EstimateMsg>,
}

impl Recorded for EstimateBatchMsg {
    type Record = EstimateBatchRecord;
    const TOPIC: &'static str = names::ESTIMATE_BATCH;
    const SCHEMA: &'static str = "herd.EstimateBatch";

    fn record(&self) -> EstimateBatchRecord {
        EstimateBatchRecord { estimates: valid(&self.estimates, self.count) }
    }

    fn from_record(r: &EstimateBatchRecord) -> Result<Self, MessageError> {
        Ok(Self {
            count: r.estimates.len() as u32,
            _pad: 0,
            estimates: fill("EstimateBatch", "estimates", &r.estimates)?,
        })
    }
}

/// Command(k) recorded: one acceleration per defender.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CommandRecord {
    /// u_i per defender in index order, m/s².
    pub commands: Vec<[f64; 2]>,
}

impl Recorded for CommandMsg {
    type Record = CommandRecord;
    const TOPIC: &'static str = names::COMMAND;
    const SCHEMA: &'static str = "herd.Command";

    fn record(&self) -> CommandRecord {
        CommandRecord { commands: valid(&self.commands, self.count) }
    }

    fn from_record(r: &CommandRecord) -> Result<Self, MessageError> {
        Ok(Self { count: r.commands.len() as u32, _pad: 0, commands: fill("Command", "commands", &r.commands)? })
    }
}

/// `/latency`: one step's latency as the plant's report gives it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LatencyRecord {
    /// Step k.
    pub step: u64,
    /// WorldState(k) published -> Command(k) received by the plant, µs (`None`: held).
    pub end_to_end_us: Option<f64>,
    /// Whether the command of this step missed its deadline and the last one was held.
    pub command_held: bool,
    /// Held commands so far (the monitor's end-to-end misses).
    pub misses: u64,
    /// The per-step budget, µs.
    pub budget_us: f64,
}

/// The schema name of `/latency`.
pub const LATENCY_SCHEMA: &str = "herd.Latency";
/// The channel of the scene.
pub const SCENE_CHANNEL: &str = "/scene";
/// The channel of the latency.
pub const LATENCY_CHANNEL: &str = "/latency";

#[cfg(test)]
mod tests {
    use super::*;
    use herding::dynamics::Robot;
    use herding::math::vec2;

    fn header(step: u64) -> MessageHeader {
        MessageHeader { run_id: 7, episode: 0, source: 2, step, publish_time_ns: 123_456_789 }
    }

    fn round_trip<T: Recorded + PartialEq>(message: T) {
        let bytes = encode(header(4), &message);
        let (h, back): (HeaderRecord, T) = decode(&bytes).unwrap();
        assert_eq!((h.step, h.source, h.publish_time_ns), (4, 2, 123_456_789));
        assert_eq!(back, message, "{}", T::SCHEMA);
    }

    #[test]
    fn every_message_reads_back_bit_for_bit() {
        // Numbers whose shortest decimal form is long, a negative zero and a subnormal.
        let awkward = [0.1 + 0.2, -0.0, 1e-310, std::f64::consts::PI * 1e7, -2.0f64.sqrt()];
        let robot = |x: f64| Robot { position: vec2(x, awkward[1]), velocity: vec2(awkward[2], awkward[3]) };
        let world = WorldStateMsg::new(&[robot(awkward[0]), robot(awkward[4])], &[robot(1.0)], 0);
        let bytes = encode(header(1), &world);
        let (_, back): (HeaderRecord, WorldStateMsg) = decode(&bytes).unwrap();
        let bits = |m: &WorldStateMsg| -> Vec<u64> {
            m.defenders
                .iter()
                .chain(&m.attackers)
                .flat_map(|r| r.position.iter().chain(&r.velocity))
                .map(|v| v.to_bits())
                .collect()
        };
        assert_eq!(bits(&back), bits(&world));
        assert_eq!((back.defender_count, back.attacker_count), (2, 1));
        round_trip(EstimateMsg { sender: 3, neighbour_count: 2, theta: awkward });
        round_trip(DecisionMsg {
            defender: 1,
            _pad: 0,
            slot: [awkward[0], 2.0],
            slot_velocity: [0.0, -0.0],
            rate: awkward,
            theta_next: awkward,
        });
        round_trip(StepReportMsg { status: 1, command_held: 0, world_published_ns: 5, command_received_ns: 9 });
        let command = CommandMsg::new(&[vec2(awkward[0], awkward[3])]);
        let (_, back): (HeaderRecord, CommandMsg) = decode(&encode(header(0), &command)).unwrap();
        assert_eq!(back.to_commands().unwrap(), command.to_commands().unwrap());
        assert_eq!(back.commands, command.commands);
    }

    #[test]
    fn a_record_above_the_capacity_or_of_another_schema_is_a_clear_error() {
        let record = CommandRecord { commands: vec![[0.0; 2]; 65] };
        let bytes = serde_json::to_vec(&Envelope { header: header(0).into(), payload: record }).unwrap();
        let err = decode::<CommandMsg>(&bytes).unwrap_err();
        assert!(err.to_string().contains("exceeds the capacity 64"), "{err}");
        let err = decode::<WorldStateMsg>(&bytes).unwrap_err();
        assert!(err.to_string().starts_with("herd.WorldState:"), "{err}");
    }

    #[test]
    fn the_schemas_are_self_contained_json_schemas() {
        let schema: serde_json::Value = serde_json::from_slice(&json_schema::<Envelope<WorldStateRecord>>()).unwrap();
        assert!(schema["properties"]["payload"]["properties"]["defenders"].is_object(), "{schema}");
        assert!(!serde_json::to_string(&schema).unwrap().contains("$ref"), "no references: {schema}");
    }
}
