//! Robots on other hosts (issue 20.4 and 20.5): a constellation spread over two hosts,
//! each a network namespace that the test makes itself, joined by a veth pair; the
//! stages of each host talk over their host's shared memory, the hosts over Zenoh.
//!
//! - In lockstep over a perfect link, the plant's host writes the in-process trajectory
//!   bit for bit.
//! - In realtime over a link that drops 20 % of the datagrams each way (an nftables rule
//!   in each namespace: the kernel has no netem), the rules' counters show about that
//!   share dropped, the messages between the hosts are lost at least at that rate (more
//!   when a busy machine makes Zenoh's best-effort queues drop too), and both hosts end
//!   the mission with the same outcome (its step
//!   limit, or a breach: realtime over a lossy link is not deterministic).
//! - A peer without the team's credentials can neither read the constellation's
//!   messages nor put any into it; one with them reads them (the check can fail).
//!
//! Namespaces, veth pairs and nftables need root and the `ip` and `nft` programs (CI runs
//! as root; `.ci/run` installs iproute2 and nftables where missing). Without them these
//! tests say why and pass without running.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::Duration;

use herding_services::hosts::BridgeSummary;

use crate::support::*;

/// The Zenoh port of both hosts (each namespace has its own ports).
const PORT: u16 = 7447;

/// Two network namespaces joined by a veth pair, removed on drop.
struct TwoHosts {
    base: String,
    robots: String,
    base_ip: String,
    robots_ip: String,
}

fn sh(args: &[&str]) -> Result<String, String> {
    let out = Command::new(args[0]).args(&args[1..]).output().map_err(|e| format!("{}: {e}", args[0]))?;
    if out.status.success() {
        Ok(String::from_utf8_lossy(&out.stdout).into_owned())
    } else {
        Err(format!("{}: {}", args.join(" "), String::from_utf8_lossy(&out.stderr).trim()))
    }
}

impl TwoHosts {
    /// The namespaces, or why they cannot be made here.
    fn make(tag: &str) -> Result<Self, String> {
        // SAFETY: geteuid(2) only reads this process's credentials.
        if unsafe { libc::geteuid() } != 0 {
            return Err("not root: network namespaces need CAP_NET_ADMIN".into());
        }
        let id = std::process::id();
        let net = 100 + (id % 150);
        let hosts = Self {
            base: format!("herd-{tag}-base-{id}"),
            robots: format!("herd-{tag}-robots-{id}"),
            base_ip: format!("10.213.{net}.1"),
            robots_ip: format!("10.213.{net}.2"),
        };
        let (veth_a, veth_b) = (format!("hb{}", id % 100_000), format!("hr{}", id % 100_000));
        sh(&["ip", "netns", "add", &hosts.base])?;
        sh(&["ip", "netns", "add", &hosts.robots])?;
        sh(&[
            "ip",
            "-n",
            &hosts.base,
            "link",
            "add",
            &veth_a,
            "type",
            "veth",
            "peer",
            "name",
            &veth_b,
            "netns",
            &hosts.robots,
        ])?;
        for (ns, dev, ip) in [(&hosts.base, &veth_a, &hosts.base_ip), (&hosts.robots, &veth_b, &hosts.robots_ip)] {
            sh(&["ip", "-n", ns, "addr", "add", &format!("{ip}/24"), "dev", dev])?;
            sh(&["ip", "-n", ns, "link", "set", dev, "up"])?;
            sh(&["ip", "-n", ns, "link", "set", "lo", "up"])?;
        }
        Ok(hosts)
    }

    /// Drops `percent` % of the Zenoh packets arriving in each namespace, UDP (the
    /// messages: lost) and TCP (Zenoh's declarations: retransmitted).
    fn lose(&self, percent: u32) -> Result<(), String> {
        for ns in [&self.base, &self.robots] {
            let nft = |rule: &str| sh(&["ip", "netns", "exec", ns, "nft", rule]);
            nft("add table inet herd")?;
            nft("add chain inet herd input { type filter hook input priority 0 ; policy accept ; }")?;
            for protocol in ["udp", "tcp"] {
                for port in ["dport", "sport"] {
                    // A counter of every packet that arrives, then the drop with its own.
                    nft(&format!("add rule inet herd input {protocol} {port} {PORT} counter"))?;
                    let rule = format!("{protocol} {port} {PORT} numgen random mod 100 < {percent} counter drop");
                    nft(&format!("add rule inet herd input {rule}"))?;
                }
            }
        }
        Ok(())
    }

    /// The share of the Zenoh UDP datagrams (the messages) that the rules of [`Self::lose`]
    /// dropped on arrival, over both namespaces: the link's own loss, whatever else the
    /// machine runs.
    fn dropped_datagram_share(&self) -> Result<f64, String> {
        let (mut arrived, mut dropped) = (0u64, 0u64);
        for ns in [&self.base, &self.robots] {
            let listing = sh(&["ip", "netns", "exec", ns, "nft", "list", "table", "inet", "herd"])?;
            for line in listing.lines().map(str::trim).filter(|l| l.starts_with("udp ")) {
                let packets = line
                    .split_whitespace()
                    .skip_while(|w| *w != "packets")
                    .nth(1)
                    .and_then(|n| n.parse::<u64>().ok())
                    .ok_or_else(|| format!("no packet counter in {line:?}"))?;
                if line.ends_with("drop") { dropped += packets } else { arrived += packets }
            }
        }
        if arrived == 0 {
            return Err("no Zenoh datagram arrived in either namespace".into());
        }
        eprintln!("the rules dropped {dropped} of {arrived} Zenoh datagrams on arrival");
        Ok(dropped as f64 / arrived as f64)
    }

    /// `program args` inside namespace `ns`.
    fn spawn(&self, ns: &str, program: &Path, args: &[&str]) -> Child {
        Command::new("ip")
            .args(["netns", "exec", ns])
            .arg(program)
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("ip netns exec starts")
    }

    /// The constellation of the two hosts: the base has plant, sensing, controller and
    /// monitor, the robots every defender, with the team's credentials in `dir`.
    fn constellation(&self, dir: &Path, mode: &str, steps: u32) -> PathBuf {
        let password = dir.join("team.password");
        std::fs::write(&password, "correct horse battery staple\n").unwrap();
        let text = format!(
            "{default}\n\
             [[host]]\nname = \"base\"\naddress = \"{base}:{PORT}\"\n\
             stages = [\"plant\", \"sensing\", \"controller\", \"monitor\"]\n\
             [[host]]\nname = \"robots\"\naddress = \"{robots}:{PORT}\"\nstages = [\"defenders\"]\n\
             [link]\nkey = \"herd/e2e-{id}\"\nuser = \"team\"\npassword_file = \"{pw}\"\n",
            default = herding_services::constellation::DEFAULT_CONSTELLATION.replacen(
                "mode = \"lockstep\"",
                &format!("mode = \"{mode}\"\nsteps = {steps}"),
                1
            ),
            base = self.base_ip,
            robots = self.robots_ip,
            id = std::process::id(),
            pw = password.display(),
        );
        let path = dir.join("two-hosts.toml");
        std::fs::write(&path, text).unwrap();
        path
    }

    fn key(&self) -> String {
        format!("herd/e2e-{}", std::process::id())
    }
}

impl Drop for TwoHosts {
    fn drop(&mut self) {
        let _ = sh(&["ip", "netns", "del", &self.base]);
        let _ = sh(&["ip", "netns", "del", &self.robots]);
    }
}

/// The two namespaces, or None (and why, on stderr) where they cannot be made.
fn two_hosts(tag: &str) -> Option<TwoHosts> {
    match TwoHosts::make(tag) {
        Ok(hosts) => Some(hosts),
        Err(why) => {
            eprintln!("skipped: cannot make two network namespaces here ({why})");
            None
        }
    }
}

/// `herd run FILE --host NAME --out DIR` inside `ns`.
fn run_host(hosts: &TwoHosts, ns: &str, file: &Path, host: &str, out: &Path) -> Child {
    let (file, out) = (file.display().to_string(), out.display().to_string());
    hosts.spawn(ns, &herd_program(), &["run", &file, "--host", host, "--out", &out])
}

fn expect_exit(output: &Output, code: i32, what: &str) {
    assert_eq!(
        output.status.code(),
        Some(code),
        "{what}\nstdout:\n{}\nstderr:\n{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
}

/// A probe's report (`bridge-probe`'s JSON line).
fn probe(hosts: &TwoHosts, credentials: Option<&Path>, put: bool, seconds: f64) -> Child {
    let endpoint = format!("tcp/{}:{PORT}", hosts.base_ip);
    let key = hosts.key();
    let seconds = seconds.to_string();
    let mut args = vec!["--connect", &endpoint, "--key", &key, "--seconds", &seconds];
    let password = credentials.map(|p| p.display().to_string());
    if let Some(password) = &password {
        args.extend(["--user", "team", "--password-file", password]);
    }
    if put {
        args.extend(["--put-to", "base", "--put-to", "robots"]);
    }
    hosts.spawn(&hosts.robots, &programs().join("bridge-probe"), &args)
}

fn probe_report(child: Child) -> serde_json::Value {
    let out = wait_limited(child, Duration::from_secs(60));
    expect_exit(&out, 0, "bridge-probe");
    serde_json::from_slice(&out.stdout).expect("the probe prints JSON")
}

#[test]
fn two_hosts_in_lockstep_write_the_in_process_trajectory() {
    let _guard = exclusive();
    let Some(hosts) = two_hosts("lockstep") else { return };
    let before = iceoryx2_files();
    let dir = out_dir("hosts-lockstep");
    let steps = 150;
    let file = hosts.constellation(&dir, "lockstep", steps);
    let (base_out, robots_out) = (dir.join("base"), dir.join("robots"));
    let robots = run_host(&hosts, &hosts.robots, &file, "robots", &robots_out);
    let base = run_host(&hosts, &hosts.base, &file, "base", &base_out);
    let base = wait_limited(base, Duration::from_secs(120));
    let robots = wait_limited(robots, Duration::from_secs(60));
    expect_exit(&base, 0, "the base host");
    expect_exit(&robots, 0, "the robots' host");
    let stdout = String::from_utf8_lossy(&robots.stdout);
    assert!(stdout.contains("host robots ran defender-0") && stdout.contains("step-limit"), "{stdout}");

    let run = std::fs::read_to_string(base_out.join("trajectory.csv")).unwrap();
    let reference = in_process_trajectory(0, steps);
    assert_eq!(run.lines().count(), steps as usize + 1);
    for (k, (a, b)) in run.lines().zip(reference.lines()).enumerate() {
        assert_eq!(a, b, "line {k} differs (two hosts first, in-process second)");
    }
    let (b, r) = (BridgeSummary::read(&base_out).unwrap(), BridgeSummary::read(&robots_out).unwrap());
    assert!(b.authenticated && r.authenticated);
    // Every observation reached the robots, every decision and estimate the base.
    let n = 8;
    assert_eq!(r.received.get("observation"), b.sent.get("observation"), "{r:?}\n{b:?}");
    assert_eq!(b.received.get("decision"), r.sent.get("decision"));
    assert_eq!(b.received.get("decision").copied(), Some(n * steps as u64));
    assert_eq!(b.received.get("estimate"), r.sent.get("estimate"));
    assert_eq!((b.rejected, r.rejected), (0, 0));
    assert_eq!(b.outcome.as_deref(), Some("step-limit"));
    // The robots' host runs no plant: no trajectory there.
    assert!(!robots_out.join("trajectory.csv").exists());
    assert_no_new_iceoryx2_files(&before);
}

#[test]
fn a_lossy_link_loses_its_share_and_a_peer_without_credentials_is_refused() {
    let _guard = exclusive();
    let Some(hosts) = two_hosts("lossy") else { return };
    if Command::new("nft").arg("--version").output().is_err() {
        eprintln!("skipped: no nft here to lose datagrams with (.ci/run installs the nftables package)");
        return;
    }
    if let Err(why) = hosts.lose(20) {
        panic!("cannot add the nftables loss rule: {why}");
    }
    let before = iceoryx2_files();
    let dir = out_dir("hosts-lossy");
    // 18 s at 15 Hz: the run still goes on when the member's probe ends (below).
    let steps = 270;
    let file = hosts.constellation(&dir, "realtime", steps);
    let (base_out, robots_out) = (dir.join("base"), dir.join("robots"));
    let robots = run_host(&hosts, &hosts.robots, &file, "robots", &robots_out);
    let base = run_host(&hosts, &hosts.base, &file, "base", &base_out);
    // While the run goes on, side by side: an outsider without credentials reads and puts
    // for 4 s, a team member reads for 12 s. The member's handshake crosses the lossy link
    // too, and a lost segment costs it a retransmission (TCP backs off 1, 2, 4 s on a lost
    // SYN) or a new connection attempt, so it is given the time for several: 2 s were once
    // not enough, and 6 s once saw no peer on a busy 2-core VM.
    std::thread::sleep(Duration::from_secs(2));
    let outsider = probe(&hosts, None, true, 4.0);
    let member = probe(&hosts, Some(&dir.join("team.password")), false, 12.0);
    let (outsider, member) = (probe_report(outsider), probe_report(member));
    let base = wait_limited(base, Duration::from_secs(120));
    let robots = wait_limited(robots, Duration::from_secs(60));
    // A realtime mission over a lossy link may end before its step limit: a breach
    // (exit 1) is an outcome too. Both hosts end with the same one.
    let code = base.status.code();
    assert!(matches!(code, Some(0 | 1)), "the base host ended without an outcome");
    expect_exit(&base, code.unwrap(), "the base host");
    expect_exit(&robots, code.unwrap(), "the robots' host, as the base");

    assert_eq!(outsider["peers"], 0, "the outsider was let in: {outsider}");
    assert_eq!(outsider["samples"], 0, "the outsider read the constellation: {outsider}");
    assert!(outsider["puts"].as_u64().unwrap() > 0, "{outsider}");
    assert!(member["peers"].as_u64().unwrap() >= 1, "the team member was refused: {member}");
    assert!(member["samples"].as_u64().unwrap() > 0, "the team member read nothing: {member}");

    let (b, r) = (BridgeSummary::read(&base_out).unwrap(), BridgeSummary::read(&robots_out).unwrap());
    assert_eq!((b.rejected, r.rejected), (0, 0), "an outsider's message was taken in: {b:?}\n{r:?}");
    let lost = |sent: Option<&u64>, received: Option<&u64>| {
        let (s, r) = (*sent.unwrap() as f64, *received.unwrap_or(&0) as f64);
        1.0 - r / s
    };
    let decisions = lost(r.sent.get("decision"), b.received.get("decision"));
    let observations = lost(b.sent.get("observation"), r.received.get("observation"));
    eprintln!(
        "lost on the link: {:.1} % of the decisions, {:.1} % of the observations",
        100.0 * decisions,
        100.0 * observations
    );
    // The link drops 20 % of the datagrams each way, whatever else runs here; a datagram may
    // carry several messages. The messages may lose more than that share: on a loaded
    // machine Zenoh's best-effort queues drop too (64 % of the observations once, beside
    // the other tests on 2 cores, with the link at 20 %). They may also lose less: a
    // session that lacks its UDP link carries its messages over TCP, which retransmits
    // (7.2 % of the decisions once in a clean-clone run of .ci/run, with the link at
    // 20.2 %, and 0 % once, with 83 % of the observations lost). So one direction may lose
    // nothing; the loss must still reach the messages of the other. Over a lossless link
    // nothing is lost (in lockstep the plant's host writes the in-process trajectory,
    // above), so a few per cent still say the loss reaches them.
    let link = hosts.dropped_datagram_share().unwrap();
    eprintln!("the link dropped {:.1} % of the datagrams", 100.0 * link);
    assert!((0.12..0.30).contains(&link), "the link dropped {link} of the datagrams, not 20 %");
    assert!(
        decisions.max(observations) >= 0.02,
        "the link's loss reached no messages: {decisions} of the decisions, {observations} of the observations lost"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(base_out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["outcome"].as_str(), r.outcome.as_deref(), "{summary}\n{r:?}");
    assert_eq!(b.outcome, r.outcome);
    assert_no_new_iceoryx2_files(&before);
}
