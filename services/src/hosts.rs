//! A constellation spread over several hosts (`[[host]]`, `[link]`): which stage runs
//! where, and what that means for the topics of one host.
//!
//! ```toml
//! this_host = "base"                    # or `herd run --host base`
//! [[host]]
//! name = "base"
//! address = "10.77.0.1:7447"           # where this host's bridge listens
//! stages = ["plant", "sensing", "controller", "monitor"]
//! [[host]]
//! name = "robots"
//! address = "10.77.0.2:7447"
//! stages = ["defenders"]                # all of them; or "defender-0", "defender-1", ...
//! [link]
//! key = "herd/lab"                      # the constellation key all hosts share
//! user = "team"
//! password_file = "/etc/herd/team.password"
//! ```
//!
//! Each host runs `herd run --host NAME` with the same constellation file: its supervisor
//! starts the stages placed there and a `bridge` process that carries the topics between
//! the hosts' shared memory and Zenoh (crate `herding-bridge`). On a host, the bridge
//! stands in for the stages placed elsewhere: it publishes what they publish (one
//! publisher per topic) and subscribes to what they read, so [`Placement::expected`] counts
//! it where the stages of the other hosts would be.

use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::constellation::{EXCHANGE_PROCESS, EstimateExchange, defender_name};
use crate::ports::names;

/// The shorthand for every defender in [`Host::stages`].
pub const ALL_DEFENDERS: &str = "defenders";
/// The process name of a host's Zenoh bridge.
pub const BRIDGE_PROCESS: &str = "bridge";

/// `[[host]]`: one computer of the constellation.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Host {
    /// The host's name (`herd run --host NAME`).
    pub name: String,
    /// Where this host's bridge listens, `address:port` (e.g. `10.77.0.1:7447`): on TCP
    /// for Zenoh's declarations (and the data too with `[link] data = "tcp"`), and on UDP
    /// at the same port for the data. The bridges of the hosts listed after it connect.
    pub address: String,
    /// The stages placed on this host: `plant`, `sensing`, `controller`, `monitor`,
    /// `exchange` (relayed estimates), `defender-<i>`, or `defenders` for all defenders.
    /// The observer (`[observe]`) runs with the plant.
    pub stages: Vec<String>,
}

/// `[link]`: how the hosts' bridges reach each other.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Link {
    /// The constellation key: the Zenoh key expression under which this constellation's
    /// topics travel, `<key>/<topic>` (default `herd/<name>`). Two constellations on one
    /// network need two keys.
    #[serde(default)]
    pub key: Option<String>,
    /// The team's user name for Zenoh's user/password authentication: every bridge
    /// presents it and accepts only peers that present it with the same password (a peer
    /// without them is refused when it opens its session). Needs `password_file`.
    #[serde(default)]
    pub user: Option<String>,
    /// The file holding the team's password (its first line; keep it 0600).
    #[serde(default)]
    pub password_file: Option<PathBuf>,
    /// How the messages travel (default "udp"): over UDP, best effort, so that a lost
    /// datagram is a lost message as on a radio; or over TCP, retransmitted, so that a
    /// lost packet makes a late message. Zenoh's declarations (who subscribes to what)
    /// always go over TCP: over UDP, one lost declaration would cut a route for good.
    #[serde(default)]
    pub data: DataTransport,
}

/// `[link] data`: the transport of the messages between hosts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DataTransport {
    /// Best effort over UDP.
    #[default]
    Udp,
    /// Reliable over TCP.
    Tcp,
}

/// The password in `file`: its first line, trimmed; an error says what is wrong (not
/// the password).
pub fn read_password_file(file: &std::path::Path) -> Result<String, String> {
    let text = std::fs::read_to_string(file).map_err(|e| format!("{}: {e}", file.display()))?;
    let password = text.lines().next().unwrap_or("").trim().to_string();
    if password.is_empty() {
        return Err(format!("{}: the first line (the password) is empty", file.display()));
    }
    if password.contains(':') {
        return Err(format!("{}: the password may not hold ':'", file.display()));
    }
    Ok(password)
}

impl Link {
    /// The team's user name and password, where `[link]` names them.
    pub fn credentials(&self) -> Result<Option<(String, String)>, String> {
        let (Some(user), Some(file)) = (&self.user, &self.password_file) else { return Ok(None) };
        if user.is_empty() || user.contains(':') {
            return Err(format!("[link] user = {user:?} may not be empty or hold ':'"));
        }
        let password = read_password_file(file).map_err(|e| format!("[link] password_file {e}"))?;
        Ok(Some((user.clone(), password)))
    }

    /// The key expression prefix of a constellation named `name`.
    pub fn key_of(&self, name: &str) -> String {
        self.key.clone().unwrap_or_else(|| format!("herd/{name}"))
    }
}

/// Whether `name` may be a chunk of a key expression (a host name): letters, digits,
/// `-` and `_`.
pub fn valid_chunk(name: &str) -> bool {
    !name.is_empty() && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
}

/// Whether `key` may be a constellation key: chunks of [`valid_chunk`] joined by `/`.
pub fn valid_key(key: &str) -> bool {
    key.split('/').all(valid_chunk)
}

/// Every stage process of a constellation of `defenders` defenders (no observer, no bridge).
fn stage_names(defenders: usize, exchange: EstimateExchange) -> Vec<String> {
    let mut names = vec!["plant".to_string(), "sensing".to_string()];
    if exchange == EstimateExchange::Relay {
        names.push(EXCHANGE_PROCESS.to_string());
    }
    names.extend((0..defenders).map(defender_name));
    names.extend(["controller".to_string(), "monitor".to_string()]);
    names
}

/// Which stages of a constellation run on this host.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Placement {
    defenders: usize,
    exchange: EstimateExchange,
    /// The stage processes on this host.
    here: BTreeSet<String>,
    /// Whether stages run elsewhere (this host then runs a bridge).
    bridged: bool,
    /// Whether the observer runs here (it runs with the plant).
    observer: bool,
}

/// Who publishes and who reads each topic (ARCHITECTURE.md's message table).
fn writers_and_readers(topic: &str, defenders: usize, exchange: EstimateExchange) -> (Vec<String>, Vec<String>) {
    let all: Vec<String> = (0..defenders).map(defender_name).collect();
    let one = |s: &str| vec![s.to_string()];
    let with = |mut v: Vec<String>, more: &[&str]| {
        v.extend(more.iter().map(|s| s.to_string()));
        v
    };
    let relay = exchange == EstimateExchange::Relay;
    match topic {
        names::WORLD_STATE => (one("plant"), vec!["sensing".into(), "controller".into(), "monitor".into()]),
        names::OBSERVATION => {
            let readers = with(all, &["plant", "monitor"]);
            (one("sensing"), if relay { with(readers, &[EXCHANGE_PROCESS]) } else { readers })
        }
        names::ESTIMATE => {
            let readers = if relay { vec![EXCHANGE_PROCESS.to_string()] } else { all.clone() };
            (all, with(readers, &["monitor"]))
        }
        names::ESTIMATE_BATCH if relay => (one(EXCHANGE_PROCESS), with(all, &["monitor"])),
        names::DECISION => (all, vec!["controller".into(), "plant".into(), "monitor".into()]),
        names::COMMAND => (one("controller"), vec!["plant".into(), "monitor".into()]),
        names::STEP_REPORT => (one("plant"), one("monitor")),
        _ => (Vec::new(), Vec::new()),
    }
}

/// The topics of a constellation whose estimates travel by `exchange`.
pub fn topics(exchange: EstimateExchange) -> Vec<&'static str> {
    let mut t = vec![names::WORLD_STATE, names::OBSERVATION, names::ESTIMATE];
    if exchange == EstimateExchange::Relay {
        t.push(names::ESTIMATE_BATCH);
    }
    t.extend([names::DECISION, names::COMMAND, names::STEP_REPORT]);
    t
}

/// What this host's bridge does with one topic.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct BridgeRole {
    /// Subscribe here, send to Zenoh: a stage here publishes it and one elsewhere reads it.
    pub sends: bool,
    /// Receive from Zenoh, publish here: a stage elsewhere publishes it and one here reads it.
    pub receives: bool,
}

impl Placement {
    /// Every stage on one host (no `[[host]]`); `observer` whether the run is watched.
    pub fn single_host(defenders: usize, exchange: EstimateExchange, observer: bool) -> Self {
        let here = stage_names(defenders, exchange).into_iter().collect();
        Self { defenders, exchange, here, bridged: false, observer }
    }

    /// The stages of host `this` among `hosts`, checked: every stage is placed on exactly
    /// one host, every host named once, `this` one of them. `observer`: whether the run is
    /// watched (the observer runs with the plant).
    pub fn of(
        hosts: &[Host],
        this: &str,
        defenders: usize,
        exchange: EstimateExchange,
        observer: bool,
    ) -> Result<Self, String> {
        let stages = stage_names(defenders, exchange);
        let mut names = BTreeSet::new();
        let mut placed: Vec<Option<&str>> = vec![None; stages.len()];
        for host in hosts {
            if !valid_chunk(&host.name) {
                return Err(format!(
                    "[[host]] name {:?} must be letters, digits, - and _ (it is part of Zenoh keys)",
                    host.name
                ));
            }
            if !names.insert(host.name.as_str()) {
                return Err(format!("[[host]] name {:?} is given twice", host.name));
            }
            if host.address.rsplit_once(':').is_none_or(|(ip, port)| ip.is_empty() || port.parse::<u16>().is_err()) {
                return Err(format!(
                    "[[host]] {}: address = {:?} is not address:port, such as \"10.77.0.1:7447\"",
                    host.name, host.address
                ));
            }
            for stage in &host.stages {
                let matching: Vec<usize> = if stage == ALL_DEFENDERS {
                    (0..stages.len()).filter(|&k| stages[k].starts_with("defender-")).collect()
                } else {
                    stages.iter().position(|s| s == stage).into_iter().collect()
                };
                if matching.is_empty() {
                    return Err(format!(
                        "[[host]] {}: stage {stage:?} is not a stage of this constellation (one of {}, or \
                         {ALL_DEFENDERS:?})",
                        host.name,
                        stages.join(", ")
                    ));
                }
                for k in matching {
                    if let Some(other) = placed[k] {
                        return Err(format!("[[host]]: {} is placed on both {other} and {}", stages[k], host.name));
                    }
                    placed[k] = Some(&host.name);
                }
            }
        }
        if let Some(k) = placed.iter().position(Option::is_none) {
            return Err(format!("[[host]]: {} is placed on no host", stages[k]));
        }
        if !names.contains(this) {
            let known: Vec<&str> = names.into_iter().collect();
            return Err(format!("this_host = {this:?} is not a [[host]] (one of {})", known.join(", ")));
        }
        let here: BTreeSet<String> =
            stages.iter().zip(&placed).filter(|(_, h)| **h == Some(this)).map(|(s, _)| s.clone()).collect();
        let observer = observer && here.contains("plant");
        Ok(Self { defenders, exchange, here, bridged: hosts.len() > 1, observer })
    }

    /// Whether `stage` (a process name) runs on this host.
    pub fn runs_here(&self, stage: &str) -> bool {
        self.here.contains(stage)
    }

    /// Whether the plant runs here (the host whose run ends with the mission's outcome).
    pub fn has_plant(&self) -> bool {
        self.runs_here("plant")
    }

    /// Whether the observer runs here.
    pub fn has_observer(&self) -> bool {
        self.observer
    }

    /// Whether stages run on other hosts (a bridge runs here).
    pub fn is_bridged(&self) -> bool {
        self.bridged
    }

    /// The defenders running here.
    pub fn local_defenders(&self) -> Vec<usize> {
        (0..self.defenders).filter(|&i| self.runs_here(&defender_name(i))).collect()
    }

    /// The stage processes of this host, in start order.
    pub fn stages(&self) -> Vec<String> {
        stage_names(self.defenders, self.exchange).into_iter().filter(|s| self.runs_here(s)).collect()
    }

    /// How many stages write and read `topic`, in all and on this host.
    fn census(&self, topic: &str) -> Census {
        let (writers, readers) = writers_and_readers(topic, self.defenders, self.exchange);
        let here = |v: &[String]| v.iter().filter(|s| self.runs_here(s)).count();
        Census {
            writers: writers.len(),
            readers: readers.len(),
            writers_here: here(&writers),
            readers_here: here(&readers),
        }
    }

    fn role_of(&self, c: &Census) -> BridgeRole {
        if !self.bridged {
            return BridgeRole::default();
        }
        BridgeRole {
            sends: c.writers_here > 0 && c.readers_here < c.readers,
            receives: c.writers_here < c.writers && c.readers_here > 0,
        }
    }

    /// What the bridge of this host does with `topic`.
    pub fn bridge_role(&self, topic: &str) -> BridgeRole {
        self.role_of(&self.census(topic))
    }

    /// The publishers and subscribers `topic` has on this host once every process here
    /// opened its ports: the stages here, the bridge standing in for those elsewhere
    /// (one port each way), and the observer (a subscriber of every topic).
    pub fn expected(&self, topic: &str) -> (usize, usize) {
        let c = self.census(topic);
        let role = self.role_of(&c);
        let observer = usize::from(self.observer && c.writers > 0);
        (c.writers_here + usize::from(role.receives), c.readers_here + usize::from(role.sends) + observer)
    }
}

/// The stages that write and read one topic, in all and on one host.
struct Census {
    writers: usize,
    readers: usize,
    writers_here: usize,
    readers_here: usize,
}

/// One host's status, put for every other host every 100 ms by its bridge once every
/// process of the host has connected its ports.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HostStatus {
    /// The hosts whose statuses reach this one (in its current session, lately).
    pub hears: Vec<String>,
    /// The mission's end as the host saw it (a terminal `messages::status`), once it ended.
    pub end: Option<u32>,
    /// The last step the host forwarded or received.
    pub step: u64,
}

/// What a bridge did (`bridge.json` in the run folder).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BridgeSummary {
    /// This host.
    pub host: String,
    /// The constellation key.
    pub key: String,
    /// Whether peers had to present the team's user and password.
    pub authenticated: bool,
    /// Messages put for other hosts, per topic (a message read by two hosts counts twice).
    pub sent: BTreeMap<String, u64>,
    /// Messages from other hosts published here, per topic.
    pub received: BTreeMap<String, u64>,
    /// Statuses received, per host.
    pub statuses: BTreeMap<String, u64>,
    /// Messages refused: an unknown key, a malformed or invalid payload.
    pub rejected: u64,
    /// Why the first refused message was refused.
    pub first_rejection: Option<String>,
    /// How often this host opened a new Zenoh session (a host stayed silent).
    pub reopened: u32,
    /// The mission's end as seen here (`messages::status::name`), if it ended.
    pub outcome: Option<String>,
    /// How the bridge ended: "mission end", "stopped" or "other host silent".
    pub ended_by: String,
    /// The last step forwarded or received.
    pub last_step: u64,
}

impl BridgeSummary {
    /// Reads `bridge.json` of the run folder `out`.
    pub fn read(out: &std::path::Path) -> anyhow::Result<Self> {
        use anyhow::Context;
        let path = out.join(crate::launch::BRIDGE_SUMMARY);
        let text = std::fs::read_to_string(&path).with_context(|| format!("cannot read {}", path.display()))?;
        serde_json::from_str(&text).with_context(|| format!("{} is not a bridge summary", path.display()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_hosts() -> Vec<Host> {
        vec![
            Host {
                name: "base".into(),
                address: "10.0.0.1:7447".into(),
                stages: ["plant", "sensing", "controller", "monitor"].map(String::from).to_vec(),
            },
            Host { name: "robots".into(), address: "10.0.0.2:7447".into(), stages: vec![ALL_DEFENDERS.into()] },
        ]
    }

    #[test]
    fn one_host_expects_the_counts_of_the_message_table() {
        let p = Placement::single_host(8, EstimateExchange::Direct, true);
        assert_eq!(p.expected(names::WORLD_STATE), (1, 4));
        assert_eq!(p.expected(names::OBSERVATION), (1, 8 + 2 + 1));
        assert_eq!(p.expected(names::ESTIMATE), (8, 8 + 1 + 1));
        assert_eq!(p.expected(names::DECISION), (8, 4));
        assert_eq!(p.expected(names::COMMAND), (1, 3));
        assert_eq!(p.expected(names::STEP_REPORT), (1, 2));
        assert_eq!(p.expected(names::ESTIMATE_BATCH), (0, 0));
        let relay = Placement::single_host(8, EstimateExchange::Relay, false);
        assert_eq!(relay.expected(names::ESTIMATE), (8, 2));
        assert_eq!(relay.expected(names::ESTIMATE_BATCH), (1, 9));
        assert_eq!(relay.expected(names::OBSERVATION), (1, 11));
        assert!(!relay.is_bridged() && relay.bridge_role(names::OBSERVATION) == BridgeRole::default());
    }

    #[test]
    fn the_bridge_stands_in_for_the_stages_of_the_other_host() {
        let base = Placement::of(&two_hosts(), "base", 3, EstimateExchange::Direct, true).unwrap();
        let robots = Placement::of(&two_hosts(), "robots", 3, EstimateExchange::Direct, true).unwrap();
        assert!(base.has_plant() && base.has_observer() && !robots.has_plant() && !robots.has_observer());
        assert_eq!(robots.local_defenders(), vec![0, 1, 2]);
        // The robots read the observation; the base sends it, the robots' bridge publishes it.
        assert_eq!(base.bridge_role(names::OBSERVATION), BridgeRole { sends: true, receives: false });
        assert_eq!(robots.bridge_role(names::OBSERVATION), BridgeRole { sends: false, receives: true });
        assert_eq!(robots.expected(names::OBSERVATION), (1, 3));
        assert_eq!(base.expected(names::OBSERVATION), (1, 2 + 1 + 1));
        // The estimates: the defenders read each other's on their host, the monitor at the base.
        assert_eq!(robots.expected(names::ESTIMATE), (3, 3 + 1));
        assert_eq!(base.expected(names::ESTIMATE), (1, 1 + 1));
        assert_eq!(base.expected(names::DECISION), (1, 3 + 1));
        // Nothing on the robots' host reads the world state or the commands.
        assert_eq!(robots.expected(names::WORLD_STATE), (0, 0));
        assert_eq!(robots.bridge_role(names::COMMAND), BridgeRole::default());
        assert_eq!(robots.stages(), vec!["defender-0", "defender-1", "defender-2"]);
    }

    #[test]
    fn defenders_split_over_two_hosts_bridge_the_estimates_both_ways() {
        let mut hosts = two_hosts();
        hosts[0].stages.push("defender-0".into());
        hosts[1].stages = vec!["defender-1".into()];
        let base = Placement::of(&hosts, "base", 2, EstimateExchange::Direct, false).unwrap();
        assert_eq!(base.bridge_role(names::ESTIMATE), BridgeRole { sends: true, receives: true });
        assert_eq!(base.expected(names::ESTIMATE), (2, 1 + 1 + 1));
        assert_eq!(base.local_defenders(), vec![0]);
    }

    #[test]
    fn a_stage_on_no_host_on_two_or_unknown_is_refused_with_its_name() {
        let mut hosts = two_hosts();
        hosts[0].stages.retain(|s| s != "monitor");
        let e = Placement::of(&hosts, "base", 3, EstimateExchange::Direct, false).unwrap_err();
        assert!(e.contains("monitor is placed on no host"), "{e}");
        let mut hosts = two_hosts();
        hosts[1].stages.push("defender-1".into());
        let e = Placement::of(&hosts, "base", 3, EstimateExchange::Direct, false).unwrap_err();
        assert!(e.contains("defender-1 is placed on both robots and robots"), "{e}");
        let mut hosts = two_hosts();
        hosts[1].stages.push("defender-9".into());
        let e = Placement::of(&hosts, "base", 3, EstimateExchange::Direct, false).unwrap_err();
        assert!(e.contains("\"defender-9\" is not a stage"), "{e}");
        let e = Placement::of(&two_hosts(), "lab", 3, EstimateExchange::Direct, false).unwrap_err();
        assert!(e.contains("this_host = \"lab\" is not a [[host]] (one of base, robots)"), "{e}");
        let mut hosts = two_hosts();
        hosts[1].address = "udp/10.0.0.2".into();
        let e = Placement::of(&hosts, "base", 3, EstimateExchange::Direct, false).unwrap_err();
        assert!(e.contains("is not address:port"), "{e}");
    }
}
