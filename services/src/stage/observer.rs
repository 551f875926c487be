//! The observer process (`[observe]`): the flight recorder and the live view. It
//! subscribes to every topic, like the monitor, and hands each message to one Foxglove
//! context with two kinds of sink:
//!
//! - the flight recorder (`observe.record`): an MCAP file with one channel per topic
//!   (`/herd/<topic>`, JSON under a JSON schema named `herd.<Message>`, see
//!   [`crate::record`]), the scene (`/scene`, Foxglove's `SceneUpdate`) and the latency
//!   (`/latency`), and the resolved constellation as the metadata record
//!   [`record::CONSTELLATION_METADATA`];
//! - the live view (`observe.live`): the same channels served over the Foxglove WebSocket
//!   protocol while the run goes on (the address bound is written to `live.json`).
//!
//! Messages are logged at their publish time (CLOCK_MONOTONIC, shifted to the Unix epoch
//! once at start), so a viewer's timeline is the run's. The stages publish as they always
//! do: shared memory hands the observer the same samples as every other subscriber.
//! What it saw is written to `observer.json`: messages per channel, and the steps with a
//! message missing (none in a lockstep run that kept up).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

use anyhow::{Context, Result, bail};
use foxglove::messages::{SceneUpdate, Timestamp};
use foxglove::{Channel, McapWriterHandle, RawChannel, WebSocketServerHandle};
use herding_runtime::clock::MonotonicTime;
use herding_runtime::topic::TopicError;
use herding_runtime::{Connect, MessageHeader, Receive, Stamped, TopicSubscriber};
use serde::{Deserialize, Serialize};

use crate::messages::{DecisionMsg, WorldStateMsg, status};
use crate::process::{StageArgs, StageProcess};
use crate::record::{self, LatencyRecord, Recorded};
use crate::scene;

/// File names of the observer's outputs in the run folder.
pub mod files {
    /// What the observer saw (an [`super::ObserverSummary`]).
    pub const SUMMARY: &str = "observer.json";
    /// The live view's address (a [`super::LiveAddress`]).
    pub const LIVE: &str = "live.json";
    /// The recording's default name (`herd run --record` without a file).
    pub const RECORDING: &str = "run.mcap";
}

/// Where the live view listens (`live.json`).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LiveAddress {
    /// host:port bound.
    pub address: String,
    /// The WebSocket URL, `ws://host:port`.
    pub url: String,
}

/// What the observer saw (`observer.json`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObserverSummary {
    /// The MCAP file written, if recording.
    pub recording: Option<PathBuf>,
    /// The live view's address, if serving.
    pub live: Option<String>,
    /// Messages per channel.
    pub messages: BTreeMap<String, u64>,
    /// Steps with a step report seen.
    pub steps: u64,
    /// Steps of which some message (world state, observation, N estimates, N decisions,
    /// command) was not seen: the observer fell behind, or a stage never published it.
    pub incomplete_steps: Vec<u64>,
    /// Live-view clients connected at the end.
    pub live_clients: usize,
}

impl ObserverSummary {
    /// Reads `observer.json` of the run folder `out`.
    pub fn read(out: &Path) -> Result<Self> {
        let path = out.join(files::SUMMARY);
        let text = std::fs::read_to_string(&path).with_context(|| format!("cannot read {}", path.display()))?;
        serde_json::from_str(&text).with_context(|| format!("{} is not an observer summary", path.display()))
    }
}

/// A topic's subscriber and its channel.
struct Tap<T: Recorded> {
    subscriber: TopicSubscriber<T>,
    channel: Arc<RawChannel>,
}

impl<T: Recorded> Tap<T> {
    fn new(subscriber: TopicSubscriber<T>, ctx: &Arc<foxglove::Context>) -> Result<Self> {
        let channel = ctx
            .channel_builder(record::channel_of(T::TOPIC))
            .message_encoding(record::JSON)
            .schema(record::schema_of::<T>())
            .build_raw()
            .with_context(|| format!("cannot open the channel of {}", T::TOPIC))?;
        Ok(Self { subscriber, channel })
    }

    /// Logs every waiting message, handing each to `each` after.
    fn drain(&mut self, clock: &EpochClock, counts: &mut Counts, mut each: impl FnMut(&Stamped<T>)) -> Result<()> {
        while let Receive::Message(m) = self.subscriber.receive_next(MonotonicTime::now()).map_err(tap_error)? {
            self.log(&m, clock, counts);
            each(&m);
        }
        Ok(())
    }

    fn log(&self, m: &Stamped<T>, clock: &EpochClock, counts: &mut Counts) {
        let bytes = record::encode(m.header, &m.payload);
        self.channel.log_with_meta(&bytes, clock.meta(&m.header));
        *counts.entry(self.channel.topic().to_string()).or_default() += 1;
    }
}

fn tap_error(e: TopicError) -> anyhow::Error {
    anyhow::Error::new(e).context("the observer's subscriber failed")
}

type Counts = BTreeMap<String, u64>;

/// CLOCK_MONOTONIC publish times to Unix-epoch log times.
struct EpochClock {
    offset_ns: i128,
}

impl EpochClock {
    fn now() -> Self {
        let epoch = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap_or_default();
        Self { offset_ns: epoch.as_nanos() as i128 - i128::from(MonotonicTime::now().as_nanos()) }
    }

    fn epoch_ns(&self, monotonic_ns: u64) -> u64 {
        (i128::from(monotonic_ns) + self.offset_ns).max(0) as u64
    }

    fn meta(&self, header: &MessageHeader) -> foxglove::PartialMetadata {
        foxglove::PartialMetadata { log_time: Some(self.epoch_ns(header.publish_time_ns)) }
    }

    fn timestamp(&self, monotonic_ns: u64) -> Timestamp {
        let ns = self.epoch_ns(monotonic_ns);
        Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
    }
}

/// What one step brought, for the scene and the completeness check.
#[derive(Default)]
struct StepSeen {
    world: Option<WorldStateMsg>,
    observation: bool,
    estimates: usize,
    decisions: Vec<DecisionMsg>,
    command: bool,
}

/// The observer process's life.
pub fn run(args: &StageArgs) -> Result<()> {
    let mut p = StageProcess::start(args)?;
    let observe = p.constellation.observe.clone();
    if observe.is_off() {
        bail!("the observer runs only where the constellation has [observe] record or live");
    }
    let n = p.mission.defenders();
    let ctx = foxglove::Context::new();
    let mut world = Tap::new(p.ports.world_state.subscriber()?, &ctx)?;
    let mut observation = Tap::new(p.ports.observation.subscriber()?, &ctx)?;
    let mut estimate = Tap::new(p.ports.estimate.subscriber()?, &ctx)?;
    let mut batch = match &p.ports.estimate_batch {
        Some(topic) => Some(Tap::new(topic.subscriber()?, &ctx)?),
        None => None,
    };
    let mut decision = Tap::new(p.ports.decision.subscriber()?, &ctx)?;
    let mut command = Tap::new(p.ports.command.subscriber()?, &ctx)?;
    let mut report = Tap::new(p.ports.step_report.subscriber()?, &ctx)?;
    let scene_channel: Channel<SceneUpdate> = ctx.channel_builder(record::SCENE_CHANNEL).build();
    let latency_channel = ctx
        .channel_builder(record::LATENCY_CHANNEL)
        .message_encoding(record::JSON)
        .schema(foxglove::Schema::new(record::LATENCY_SCHEMA, "jsonschema", record::json_schema::<LatencyRecord>()))
        .build_raw()
        .context("cannot open the latency channel")?;

    let recording =
        observe.record.as_ref().map(|file| if file.is_absolute() { file.clone() } else { p.out.join(file) });
    let mcap = match &recording {
        Some(path) => Some(start_recording(&ctx, path, &p)?),
        None => None,
    };
    let server = match observe.live_address().map_err(anyhow::Error::msg)? {
        Some((host, port)) => Some(start_live_view(&ctx, &host, port, &p.out)?),
        None => None,
    };
    let live = server.as_ref().map(|(_, live)| live.address.clone());

    let mut ports: Vec<&dyn Connect> = vec![
        &world.subscriber,
        &observation.subscriber,
        &estimate.subscriber,
        &decision.subscriber,
        &command.subscriber,
        &report.subscriber,
    ];
    ports.extend(batch.as_ref().map(|b| &b.subscriber as &dyn Connect));
    if !p.connect(&ports)? {
        return p.finish(0);
    }
    p.ready()?;

    let clock = EpochClock::now();
    let budget_us = p.constellation.timing.budget().as_secs_f64() * 1e6;
    let mut counts = Counts::new();
    let mut seen: BTreeMap<u64, StepSeen> = BTreeMap::new();
    let mut summary = ObserverSummary { recording: recording.clone(), live, ..ObserverSummary::default() };
    let mut misses = 0;
    let mut step = 0;
    loop {
        let got = match report.subscriber.receive_next(MonotonicTime::now() + Duration::from_millis(200)) {
            Ok(Receive::Message(r)) => Some(r),
            Ok(Receive::TimedOut) => None,
            Ok(Receive::Terminated) => break,
            Err(e) => return Err(tap_error(e)),
        };
        world.drain(&clock, &mut counts, |m| seen.entry(m.header.step).or_default().world = Some(m.payload))?;
        observation.drain(&clock, &mut counts, |m| seen.entry(m.header.step).or_default().observation = true)?;
        estimate.drain(&clock, &mut counts, |m| seen.entry(m.header.step).or_default().estimates += 1)?;
        if let Some(batch) = batch.as_mut() {
            batch.drain(&clock, &mut counts, |_| {})?;
        }
        decision.drain(&clock, &mut counts, |m| seen.entry(m.header.step).or_default().decisions.push(m.payload))?;
        command.drain(&clock, &mut counts, |m| seen.entry(m.header.step).or_default().command = true)?;
        let Some(r) = got else { continue };
        report.log(&r, &clock, &mut counts);
        step = r.header.step;
        p.beat(step)?;
        summary.steps += 1;
        let this = seen.remove(&step).unwrap_or_default();
        if let Some(w) = &this.world {
            let stamp = clock.timestamp(r.payload.world_published_ns.max(r.header.publish_time_ns));
            let update = scene::scene(w, &this.decisions, &p.mission.context, Some(stamp));
            scene_channel.log_with_meta(&update, clock.meta(&r.header));
            *counts.entry(record::SCENE_CHANNEL.to_string()).or_default() += 1;
        }
        // The plant's last report (a terminal status) follows a step that published nothing else.
        let complete = this.world.is_some()
            && this.observation
            && this.estimates >= n
            && this.decisions.len() >= n
            && this.command;
        let held = r.payload.command_held != 0;
        misses += u64::from(held);
        if r.payload.world_published_ns != 0 {
            if !complete {
                summary.incomplete_steps.push(step);
            }
            let end_to_end_us = (!held)
                .then(|| r.payload.command_received_ns.saturating_sub(r.payload.world_published_ns) as f64 / 1e3);
            let latency = LatencyRecord { step, end_to_end_us, command_held: held, misses, budget_us };
            let bytes = serde_json::to_vec(&latency).expect("a latency record serialises");
            latency_channel.log_with_meta(&bytes, clock.meta(&r.header));
            *counts.entry(record::LATENCY_CHANNEL.to_string()).or_default() += 1;
        }
        seen.retain(|k, _| *k > step);
        if status::is_terminal(r.payload.status) {
            break;
        }
    }
    summary.messages = counts;
    if let Some((server, _)) = server {
        summary.live_clients = server.client_count();
        // Clients see the last step before the server goes.
        std::thread::sleep(Duration::from_millis(300));
        server.stop().wait_blocking();
    }
    if let (Some(mcap), Some(path)) = (mcap, &recording) {
        mcap.close().with_context(|| format!("cannot finish the recording {}", path.display()))?;
    }
    let path = p.out.join(files::SUMMARY);
    let json = serde_json::to_string_pretty(&summary).context("cannot encode the observer summary")?;
    std::fs::write(&path, json + "\n").with_context(|| format!("cannot write {}", path.display()))?;
    p.finish(step)
}

fn start_recording(
    ctx: &Arc<foxglove::Context>,
    path: &Path,
    p: &StageProcess,
) -> Result<McapWriterHandle<std::io::BufWriter<std::fs::File>>> {
    if let Some(folder) = path.parent() {
        std::fs::create_dir_all(folder).with_context(|| format!("cannot create {}", folder.display()))?;
    }
    let _ = std::fs::remove_file(path);
    let mcap = ctx
        .mcap_writer()
        .create_new_buffered_file(path)
        .with_context(|| format!("cannot create the recording {}", path.display()))?;
    let metadata = BTreeMap::from([
        (record::CONSTELLATION_KEY.to_string(), p.constellation.to_toml()),
        (record::RUN_ID_KEY.to_string(), p.child.prefix.run_id().to_string()),
    ]);
    mcap.write_metadata(record::CONSTELLATION_METADATA, metadata)
        .with_context(|| format!("cannot write the constellation into {}", path.display()))?;
    Ok(mcap)
}

fn start_live_view(
    ctx: &Arc<foxglove::Context>,
    host: &str,
    port: u16,
    out: &Path,
) -> Result<(WebSocketServerHandle, LiveAddress)> {
    let server = foxglove::WebSocketServer::new()
        .name("herd")
        .bind(host, port)
        .context(ctx)
        .start_blocking()
        .with_context(|| format!("cannot serve the live view on {host}:{port}"))?;
    let address = format!("{host}:{}", server.port());
    let live = LiveAddress { url: format!("ws://{address}"), address };
    let path = out.join(files::LIVE);
    let json = serde_json::to_string_pretty(&live).context("cannot encode live.json")?;
    std::fs::write(&path, json + "\n").with_context(|| format!("cannot write {}", path.display()))?;
    eprintln!("observer: live view on {} (open it in Foxglove: Open connection, Foxglove WebSocket)", live.url);
    Ok((server, live))
}
