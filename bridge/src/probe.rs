//! What an outside peer can do on a constellation's link: open a session to a host's
//! endpoint (with or without the team's credentials), read everything under the
//! constellation key for a while, and put messages there. `bridge-probe` runs it; the
//! end-to-end tests run it without credentials to show that such a peer is refused.

use std::path::Path;
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};
use zenoh::Wait;
use zenoh::handlers::FifoChannel;

use crate::link::{self, Credentials, LinkError};

/// What the probe puts.
const JUNK: &str = "not a constellation message";

/// What the probe saw (printed as JSON by `bridge-probe`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProbeReport {
    /// The most peers the probe's session was connected to at once while it read (a
    /// count taken at the end alone would miss a peer whose run ended first).
    pub peers: usize,
    /// Messages read under the key, not counting the probe's own puts.
    pub samples: u64,
    /// The probe's own puts read back (a session hears what it puts).
    pub own_puts_read: u64,
    /// The first keys read (at most 8).
    pub keys: Vec<String>,
    /// Messages put under the key.
    pub puts: u64,
}

/// What to probe.
#[derive(Debug, Clone)]
pub struct Probe<'a> {
    /// The endpoint to connect to, e.g. `tcp/10.77.0.1:7447`.
    pub connect: &'a str,
    /// The constellation key: the probe reads `<key>/**` and puts on `<key>/to/<host>/<topic>`.
    pub key: &'a str,
    /// Credentials to present, if any.
    pub credentials: Option<Credentials>,
    /// How long to read (and put, every 50 ms).
    pub duration: Duration,
    /// Put junk on every host's keys of these hosts' topics.
    pub put_to: Vec<String>,
    /// Where to write the dictionary file credentials need.
    pub scratch: &'a Path,
}

/// Runs the probe.
pub fn run(probe: &Probe<'_>) -> Result<ProbeReport, LinkError> {
    let dictionary = probe.scratch.join(format!("probe-users-{}.txt", std::process::id()));
    let config = link::config(&[], &[probe.connect.to_string()], 1, probe.credentials.as_ref(), &dictionary)?;
    let session = link::open(config)?;
    let everything = format!("{}/**", probe.key);
    let subscriber = session
        .declare_subscriber(everything.as_str())
        .with(FifoChannel::new(4096))
        .wait()
        .map_err(|e| LinkError::Zenoh(format!("cannot subscribe to {everything}: {e}")))?;
    let mut report = ProbeReport::default();
    let start = Instant::now();
    let mut put_due = start;
    let mut count_due = start;
    while start.elapsed() < probe.duration {
        if Instant::now() >= count_due {
            count_due += Duration::from_millis(100);
            report.peers = report.peers.max(session.info().peers_zid().wait().count());
        }
        if let Ok(Some(sample)) = subscriber.recv_timeout(Duration::from_millis(10)) {
            if sample.payload().to_bytes().as_ref() == JUNK.as_bytes() {
                report.own_puts_read += 1;
                continue;
            }
            report.samples += 1;
            if report.keys.len() < 8 {
                report.keys.push(sample.key_expr().as_str().to_string());
            }
        }
        if Instant::now() >= put_due {
            put_due += Duration::from_millis(50);
            for host in &probe.put_to {
                for topic in ["observation", "decision", "status/intruder"] {
                    let key = format!("{}/to/{host}/{topic}", probe.key);
                    if session.put(key, JUNK).wait().is_ok() {
                        report.puts += 1;
                    }
                }
            }
        }
    }
    report.peers = report.peers.max(session.info().peers_zid().wait().count());
    let _ = std::fs::remove_file(&dictionary);
    let _ = session.close().wait();
    Ok(report)
}
