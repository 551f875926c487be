//! The bridge process of one host (`[[host]]`): its life from start-up to the end.
//!
//! 1. It opens the lanes of the topics that cross this host's boundary (a subscriber for
//!    each topic a stage here writes and one elsewhere reads, a publisher for each topic
//!    a stage elsewhere writes and one here reads), its Zenoh session and its one
//!    subscription (`<key>/to/<this host>/**`), and connects its ports here.
//! 2. Once every process here has connected (it sends nothing before), it tells the
//!    other hosts, every 100 ms, which hosts it hears, and reports ready to its
//!    supervisor only once every other host is heard here and hears this host, and its
//!    session has its links to each (TCP, and UDP for the messages) or the run's messages
//!    already cross it: the plant's host starts step 0 when its supervisor has every
//!    child ready, so no host misses step 0.
//!    A host whose status does not come within 3 s (or whose links are not all up by
//!    then, before any message of the run has crossed: once the run goes on, a new
//!    session would only cut it) gets a new session from the host that connects to it: over
//!    UDP, a lost declaration (a subscription, or a key mapping later messages refer to)
//!    would cut the route for good, and a new session declares everything again.
//! 3. It forwards: each local message of a stage here to every host that reads its topic,
//!    each message from another host (checked) into this host's shared memory.
//! 4. It ends a second after the mission's end: a terminal observation (here, or from
//!    another host), or another host's status saying so. Where the terminal observation
//!    itself was lost on the way, it publishes one here, so the stages here wind down.
//!    Another host silent for 10 s ends it too (the stages here are stopped the same way).
//!
//! What it did is written to `bridge.json` (a [`BridgeSummary`]).

use std::collections::BTreeMap;
use std::time::Duration;

use anyhow::{Context, Result, bail};
use herding_runtime::clock::MonotonicTime;
use herding_runtime::shutdown;
use herding_services::constellation::EstimateExchange;
use herding_services::hosts::{BridgeSummary, DataTransport, HostStatus, Placement, topics};
use herding_services::launch::BRIDGE_SUMMARY;
use herding_services::messages::{
    CommandMsg, DecisionMsg, EstimateBatchMsg, EstimateMsg, ObservationMsg, StepReportMsg, WorldStateMsg, status,
};
use herding_services::ports::names;
use herding_services::process::{StageArgs, StageProcess};
use herding_services::record::Recorded;
use zenoh::Wait;
use zenoh::handlers::FifoChannel;
use zenoh::qos::{CongestionControl, Reliability};

use crate::keys::{self, Carried};
use crate::lane::{Lane, TypedLane};
use crate::link::{self, SessionPlan};

/// How often a bridge sends its status and beats.
const STATUS_PERIOD: Duration = Duration::from_millis(100);
/// A host not heard from for this long (or, before the run, without its links) gets a
/// new session from the host that connects to it.
const REOPEN_AFTER: Duration = Duration::from_secs(3);
/// A host not heard from for this long is taken for gone.
const SILENCE_LIMIT: Duration = Duration::from_secs(10);
/// How long a bridge goes on after the end, for the last messages and statuses.
const AFTER_THE_END: Duration = Duration::from_secs(1);
/// How long a bridge waits at start for every other host to be connected.
const START_LIMIT: Duration = Duration::from_secs(55);
/// How long the bridge gives its session to close at the end.
const CLOSE_LIMIT: Duration = Duration::from_millis(500);
/// Messages from Zenoh held before the bridge reads them.
const INBOX: usize = 4096;

/// The lane of `topic` on this host, where the topic crosses its boundary.
fn lane_of(p: &StageProcess, placement: &Placement, topic: &str) -> Result<Option<Box<dyn Lane>>> {
    let role = placement.bridge_role(topic);
    if !role.sends && !role.receives {
        return Ok(None);
    }
    let (s, r) = (role.sends, role.receives);
    let ports = &p.ports;
    let lane: Box<dyn Lane> = match topic {
        names::WORLD_STATE => Box::new(TypedLane::<WorldStateMsg>::open(&ports.world_state, s, r)?),
        names::OBSERVATION => Box::new(TypedLane::<ObservationMsg>::open(&ports.observation, s, r)?),
        names::ESTIMATE => Box::new(TypedLane::<EstimateMsg>::open(&ports.estimate, s, r)?),
        names::ESTIMATE_BATCH => match &ports.estimate_batch {
            Some(t) => Box::new(TypedLane::<EstimateBatchMsg>::open(t, s, r)?),
            None => return Ok(None),
        },
        names::DECISION => Box::new(TypedLane::<DecisionMsg>::open(&ports.decision, s, r)?),
        names::COMMAND => Box::new(TypedLane::<CommandMsg>::open(&ports.command, s, r)?),
        names::STEP_REPORT => Box::new(TypedLane::<StepReportMsg>::open(&ports.step_report, s, r)?),
        other => bail!("the bridge knows no topic {other:?}"),
    };
    Ok(Some(lane))
}

/// The bridge process's life.
pub fn run(args: &StageArgs) -> Result<()> {
    // Zenoh's own log on stderr: its errors, or what RUST_LOG asks for.
    zenoh::init_log_from_env_or("error");
    let mut p = StageProcess::start(args)?;
    let plan = SessionPlan::of(&p.constellation)?;
    let here = plan.host.name.clone();
    let n = p.mission.defenders();
    let exchange: EstimateExchange = p.constellation.timing.estimate_exchange;
    let observer = !p.constellation.observe.is_off();
    let placement = p.placement.clone();
    // Which other hosts read each topic.
    let mut readers: BTreeMap<&str, Vec<String>> = BTreeMap::new();
    for other in &plan.others {
        let theirs =
            Placement::of(&p.constellation.hosts, &other.name, n, exchange, observer).map_err(anyhow::Error::msg)?;
        for topic in topics(exchange) {
            if theirs.bridge_role(topic).receives {
                readers.entry(topic).or_default().push(other.name.clone());
            }
        }
    }
    let mut lanes = Vec::new();
    for topic in topics(exchange) {
        if let Some(lane) = lane_of(&p, &placement, topic)? {
            lanes.push(lane);
        }
    }
    let local_defenders = placement.local_defenders();
    let from_here = |topic: &str| -> Box<dyn Fn(u32) -> bool> {
        match topic {
            names::ESTIMATE | names::DECISION => {
                let mine = local_defenders.clone();
                Box::new(move |source| mine.contains(&(source as usize)))
            }
            _ => Box::new(|_| true),
        }
    };
    let filters: Vec<Box<dyn Fn(u32) -> bool>> = lanes.iter().map(|l| from_here(l.topic())).collect();

    let dictionary = link::dictionary_in(&p.out);
    let config = link::config(&plan.listen, &plan.connect, plan.listen.len(), plan.credentials.as_ref(), &dictionary)?;
    // Over UDP the messages are best effort (lost, not late); the declarations stay reliable.
    let reliability = match plan.data {
        DataTransport::Udp => Reliability::BestEffort,
        DataTransport::Tcp => Reliability::Reliable,
    };
    let inbox = keys::inbox(&plan.key, &here);
    let mut zenoh = Zenoh::open(config.clone(), &inbox)?;

    let ports: Vec<_> = lanes.iter().flat_map(|l| l.ports()).collect();
    if !p.connect(&ports)? {
        return p.finish(0);
    }
    drop(ports);

    let mut summary = BridgeSummary {
        host: here.clone(),
        key: plan.key.clone(),
        authenticated: plan.credentials.is_some(),
        ..BridgeSummary::default()
    };
    let run_id = p.node.prefix().numeric_id();
    let started = MonotonicTime::now();
    // Per other host (whose processes have all connected, or it would send no status):
    // when its status last came, and when it last said it hears this host.
    let mut heard: BTreeMap<String, MonotonicTime> = BTreeMap::new();
    let mut hears_us: BTreeMap<String, MonotonicTime> = BTreeMap::new();
    let mut opened_at = started;
    let mut status_due = started;
    let mut links_up = false;
    let mut ready = false;
    let mut end: Option<u32> = None;
    let mut ended_at: Option<MonotonicTime> = None;
    let mut terminal_seen = false;
    let mut step = 0_u64;
    loop {
        if shutdown::termination_requested() {
            summary.ended_by = "stopped".into();
            break;
        }
        // From the other hosts.
        let mut first = zenoh
            .subscriber
            .recv_timeout(Duration::from_millis(1))
            .map_err(|e| anyhow::anyhow!("the bridge's subscription failed: {e}"))?;
        while let Some(sample) = first.take() {
            let bytes = sample.payload().to_bytes();
            let key = sample.key_expr().as_str();
            match keys::carried(&plan.key, &here, key) {
                Some(Carried::Topic(topic)) => match lanes.iter().find(|l| l.topic() == topic) {
                    Some(lane) => match lane.incoming(&bytes, run_id) {
                        Ok((k, terminal)) => {
                            *summary.received.entry(topic.to_string()).or_default() += 1;
                            step = step.max(k);
                            if let Some(s) = terminal {
                                terminal_seen = true;
                                end.get_or_insert(s);
                            }
                        }
                        Err(e) => reject(&mut summary, format!("{key}: {e:#}")),
                    },
                    None => reject(&mut summary, format!("{key}: no stage here reads {topic}")),
                },
                Some(Carried::Status(from)) if plan.others.iter().any(|h| h.name == from) => {
                    match serde_json::from_slice::<HostStatus>(&bytes) {
                        Ok(s) => {
                            *summary.statuses.entry(from.to_string()).or_default() += 1;
                            heard.insert(from.to_string(), MonotonicTime::now());
                            if s.hears.contains(&here) {
                                hears_us.insert(from.to_string(), MonotonicTime::now());
                            }
                            if let Some(e) = s.end {
                                end.get_or_insert(e);
                            }
                        }
                        Err(e) => reject(&mut summary, format!("{key}: not a host status: {e}")),
                    }
                }
                _ => reject(&mut summary, format!("{key}: not a key of this constellation for {here}")),
            }
            first =
                zenoh.subscriber.try_recv().map_err(|e| anyhow::anyhow!("the bridge's subscription failed: {e}"))?;
        }
        // To the other hosts.
        for (lane, filter) in lanes.iter_mut().zip(&filters) {
            let Some(hosts) = readers.get(lane.topic()) else { continue };
            for (k, bytes, terminal) in lane.outgoing(filter.as_ref())? {
                step = step.max(k);
                if let Some(s) = terminal {
                    terminal_seen = true;
                    end.get_or_insert(s);
                }
                for h in hosts {
                    let key = keys::data(&plan.key, h, lane.topic());
                    // A full queue drops, as a radio would: a stage never waits for the link.
                    zenoh
                        .session
                        .put(key, bytes.clone())
                        .congestion_control(CongestionControl::Drop)
                        .reliability(reliability)
                        .wait()
                        .map_err(|e| anyhow::anyhow!("cannot put {}: {e}", lane.topic()))?;
                    *summary.sent.entry(lane.topic().to_string()).or_default() += 1;
                }
            }
        }
        let now = MonotonicTime::now();
        if status_due.has_passed() {
            status_due = now + STATUS_PERIOD;
            let recent = |t: Option<&MonotonicTime>| {
                t.is_some_and(|t| *t > opened_at && now.saturating_since(*t) < REOPEN_AFTER)
            };
            let hears: Vec<String> =
                plan.others.iter().filter(|h| recent(heard.get(&h.name))).map(|h| h.name.clone()).collect();
            let status = HostStatus { hears, end, step };
            let bytes = serde_json::to_vec(&status).expect("a status serialises");
            for h in &plan.others {
                zenoh
                    .session
                    .put(keys::status(&plan.key, &h.name, &here), bytes.clone())
                    .congestion_control(CongestionControl::Drop)
                    .reliability(reliability)
                    .wait()
                    .map_err(|e| anyhow::anyhow!("cannot put the status: {e}"))?;
            }
            // A beat counts as ready with the supervisor: only once every host is connected.
            if ready {
                p.beat(step)?;
            }
            // Asked once a period: listing the links allocates.
            links_up = zenoh.has_links(plan.others.len(), plan.data);
            // A host we do not hear from may not have our subscription, or we theirs:
            // over UDP a declaration (and the key mappings later messages refer to) may be
            // lost for good. A new session declares everything again.
            let silent = plan.others.iter().any(|h| {
                let since =
                    |t: Option<&MonotonicTime>| now.saturating_since(t.copied().unwrap_or(started).max(opened_at));
                since(heard.get(&h.name)) > REOPEN_AFTER || since(hears_us.get(&h.name)) > REOPEN_AFTER
            });
            // Before the run, the links must be complete too. Once messages cross, the run
            // has begun elsewhere: a new session then would only cut it (over a lossy link
            // the next one may be as incomplete, and a new one every 3 s loses most steps).
            let incomplete =
                !ready && !run_has_begun(&summary) && now.saturating_since(opened_at) > REOPEN_AFTER && !links_up;
            // The hosts that connect open new sessions (the first host only listens: a
            // new session of a connecting host is a fresh start for both).
            if (silent || incomplete) && end.is_none() && !plan.connect.is_empty() {
                let age = |t: Option<&MonotonicTime>| {
                    t.map_or("never".to_string(), |t| format!("{:.1} s ago", now.saturating_since(*t).as_secs_f64()))
                };
                for h in &plan.others {
                    eprintln!(
                        "bridge: new session (step {step}, session {:.1} s old, links {}): {} last heard {}, last heard us {}",
                        now.saturating_since(opened_at).as_secs_f64(),
                        if links_up { "up" } else { "incomplete" },
                        h.name,
                        age(heard.get(&h.name)),
                        age(hears_us.get(&h.name)),
                    );
                }
                zenoh.close_in_background();
                zenoh = Zenoh::open(config.clone(), &inbox)?;
                opened_at = MonotonicTime::now();
                links_up = false;
                summary.reopened += 1;
            }
        }
        if !ready {
            // Both ways: each other host heard here, and hearing us.
            let both_ways = |h: &&herding_services::hosts::Host| {
                heard.get(&h.name).is_some_and(|t| *t > opened_at)
                    && hears_us.get(&h.name).is_some_and(|t| *t > opened_at)
            };
            if plan.others.iter().all(|h| both_ways(&h)) && (links_up || run_has_begun(&summary)) {
                p.ready()?;
                ready = true;
            } else if now.saturating_since(started) > START_LIMIT {
                let missing: Vec<&str> =
                    plan.others.iter().filter(|h| !both_ways(h)).map(|h| h.name.as_str()).collect();
                if missing.is_empty() {
                    bail!(
                        "every host answered both ways, but the session's TCP and UDP links to each did not come up within \
                         {START_LIMIT:?} (is UDP at their [[host]] addresses let through?)"
                    );
                }
                bail!(
                    "host(s) {} not heard both ways within {START_LIMIT:?} (start `herd run --host NAME` there, \
                     check their [[host]] addresses and the team's credentials)",
                    missing.join(", ")
                );
            }
        }
        if end.is_none()
            && ready
            && let Some(h) = plan
                .others
                .iter()
                .find(|h| heard.get(&h.name).is_some_and(|t| now.saturating_since(*t) > SILENCE_LIMIT))
        {
            eprintln!("bridge: host {} silent for {SILENCE_LIMIT:?}; ending this host's run", h.name);
            summary.ended_by = "other host silent".into();
            end = Some(status::STOPPED);
        }
        if let Some(s) = end {
            let at = *ended_at.get_or_insert(now);
            if !terminal_seen {
                // The terminal observation was lost on the way: the stages here still wait.
                for lane in &lanes {
                    lane.publish_end(step, s, run_id)?;
                }
                terminal_seen = true;
            }
            if now.saturating_since(at) > AFTER_THE_END {
                if summary.ended_by.is_empty() {
                    summary.ended_by = "mission end".into();
                }
                break;
            }
        }
    }
    summary.outcome = end.map(|s| status::name(s).to_string());
    summary.last_step = step;
    let path = p.out.join(BRIDGE_SUMMARY);
    let json = serde_json::to_string_pretty(&summary).context("cannot encode the bridge summary")?;
    std::fs::write(&path, json + "\n").with_context(|| format!("cannot write {}", path.display()))?;
    p.finish(step)?;
    // After `done`: closing a session whose peer is gone may wait for it.
    zenoh.close_in_background();
    std::thread::sleep(CLOSE_LIMIT);
    Ok(())
}

/// A Zenoh session and this host's one subscription.
struct Zenoh {
    session: zenoh::Session,
    subscriber: zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
}

impl Zenoh {
    fn open(config: zenoh::Config, inbox: &str) -> Result<Self> {
        let session = link::open(config)?;
        let subscriber = session
            .declare_subscriber(inbox)
            .with(FifoChannel::new(INBOX))
            .wait()
            .map_err(|e| anyhow::anyhow!("cannot subscribe to {inbox}: {e}"))?;
        Ok(Self { session, subscriber })
    }

    /// Whether the session has, to each of `hosts` other hosts, the links `data` needs:
    /// a TCP link (the declarations), and with UDP data a UDP link (otherwise the
    /// best-effort messages would take the TCP link, retransmitted instead of lost).
    fn has_links(&self, hosts: usize, data: DataTransport) -> bool {
        let links: Vec<String> =
            self.session.info().links().wait().map(|l| l.dst().protocol().as_str().to_string()).collect();
        let count = |protocol: &str| links.iter().filter(|p| *p == protocol).count();
        count("tcp") >= hosts && (data == DataTransport::Tcp || count("udp") >= hosts)
    }

    /// Closes the session without waiting (closing toward a peer that is gone may wait).
    fn close_in_background(self) {
        std::thread::spawn(move || {
            drop(self.subscriber);
            let _ = self.session.close().wait();
        });
    }
}

/// Whether messages of the run have crossed this bridge, either way (the run has begun).
fn run_has_begun(summary: &BridgeSummary) -> bool {
    !summary.received.is_empty() || !summary.sent.is_empty()
}

fn reject(summary: &mut BridgeSummary, why: String) {
    if summary.first_rejection.is_none() {
        eprintln!("bridge: refused a message: {why}");
        summary.first_rejection = Some(why);
    }
    summary.rejected += 1;
}

/// The end of the mission a message says, for the messages that say it.
pub trait Ending: Recorded {
    /// The terminal status this message carries, if any.
    fn terminal_status(&self) -> Option<u32> {
        None
    }
    /// The message that tells the stages reading it that the mission ended at `step`
    /// with `status`, where this topic has one.
    fn end_of_mission(_step: u64, _status: u32) -> Option<Self> {
        None
    }
}

impl Ending for ObservationMsg {
    fn terminal_status(&self) -> Option<u32> {
        status::is_terminal(self.status).then_some(self.status)
    }
    fn end_of_mission(step: u64, status: u32) -> Option<Self> {
        Some(ObservationMsg::terminal(u32::try_from(step).unwrap_or(u32::MAX), status))
    }
}

impl Ending for WorldStateMsg {
    fn terminal_status(&self) -> Option<u32> {
        status::is_terminal(self.status).then_some(self.status)
    }
}

impl Ending for EstimateMsg {}
impl Ending for EstimateBatchMsg {}
impl Ending for DecisionMsg {}
impl Ending for CommandMsg {}
impl Ending for StepReportMsg {}
