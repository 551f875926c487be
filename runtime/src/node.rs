//! One process's iceoryx2 node, named under the run's prefix.
//!
//! Every service and node of one run lives under `herd/<run-id>/`, so two
//! constellations on one host never collide and the supervisor can tell the
//! run's nodes (and their leftovers) from everybody else's.

use std::sync::OnceLock;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use iceoryx2::node::{NodeView, NodeWaitFailure};
use iceoryx2::prelude::*;
use iceoryx2::service::ServiceListError;

use crate::shutdown;

/// The root under which all runs are named.
pub const PREFIX_ROOT: &str = "herd";

/// The per-run name prefix `herd/<run-id>`; services are `herd/<run-id>/<topic>`
/// and nodes `herd/<run-id>/<process-name>`.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct RunPrefix {
    run_id: String,
}

/// Why a run id or a name under it is not acceptable.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum NameError {
    /// The run id is empty or holds characters other than `[A-Za-z0-9_.-]`.
    #[error("run id {0:?} must be non-empty and use only [A-Za-z0-9_.-]")]
    BadRunId(String),
    /// The full name is longer than iceoryx2 accepts.
    #[error("name {name:?} has {len} bytes, iceoryx2 accepts at most {max}")]
    TooLong {
        /// The offending name.
        name: String,
        /// Its length in bytes.
        len: usize,
        /// The limit.
        max: usize,
    },
}

impl RunPrefix {
    /// A prefix for run `run_id` (characters `[A-Za-z0-9_.-]`).
    pub fn new(run_id: &str) -> Result<Self, NameError> {
        let valid =
            !run_id.is_empty() && run_id.chars().all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '.' | '-'));
        if !valid {
            return Err(NameError::BadRunId(run_id.to_owned()));
        }
        Ok(Self { run_id: run_id.to_owned() })
    }

    /// A prefix no other process uses: `<tag>-<pid>-<counter>-<start>`, `<start>` the
    /// microseconds since the epoch at this process's first call, in base 36. The pid
    /// alone is not enough: in a pid namespace every `herd run` may get the same pid,
    /// and a run killed while iceoryx2 was creating a service leaves that service "in
    /// creation" under its prefix, so that the next run of the same name failed with
    /// `HangsInCreation`. Meant for runs and tests; `tag` is sanitised to `[A-Za-z0-9_.-]`.
    pub fn unique(tag: &str) -> Self {
        static COUNTER: AtomicU64 = AtomicU64::new(0);
        static START: OnceLock<String> = OnceLock::new();
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let start = START.get_or_init(|| {
            let micros =
                std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_micros());
            base36(micros)
        });
        let tag: String = tag
            .chars()
            .map(|c| if c.is_ascii_alphanumeric() || matches!(c, '_' | '.' | '-') { c } else { '_' })
            .collect();
        Self { run_id: format!("{tag}-{}-{n}-{start}", std::process::id()) }
    }

    /// The run ids of live nodes whose run id starts with `start`: how a test finds the
    /// prefix of a `herd run` it started (`run-<its pid>-`).
    pub fn live_run_ids(start: &str) -> Vec<String> {
        quiet_iceoryx2_logs();
        let mut ids = std::collections::BTreeSet::new();
        let _ = Node::<ipc::Service>::list(Config::global_config(), |state| {
            if let NodeState::Alive(view) = &state
                && let Some(details) = view.details().as_ref()
                && let Some(run_id) = run_id_of(details.name().as_str())
                && run_id.starts_with(start)
            {
                ids.insert(run_id.to_owned());
            }
            CallbackProgression::Continue
        });
        ids.into_iter().collect()
    }

    /// The run id alone.
    pub fn run_id(&self) -> &str {
        &self.run_id
    }

    /// The prefix as text, `herd/<run-id>`.
    pub fn as_path(&self) -> String {
        format!("{PREFIX_ROOT}/{}", self.run_id)
    }

    /// The full service name of `topic`: `herd/<run-id>/<topic>`.
    pub fn service_name(&self, topic: &str) -> String {
        format!("{PREFIX_ROOT}/{}/{topic}", self.run_id)
    }

    /// Whether a service or node name belongs to this run.
    pub fn owns(&self, name: &str) -> bool {
        name.strip_prefix(&self.as_path()).is_some_and(|rest| rest.starts_with('/'))
    }

    /// The names of the services iceoryx2 lists under this prefix now, sorted:
    /// what `iox2 service list` (iceoryx2's own command line, which reads the same
    /// records) prints of the run. Topics and their event services both appear.
    pub fn live_services(&self) -> Result<Vec<String>, ServiceListError> {
        quiet_iceoryx2_logs();
        let mut names = Vec::new();
        crate::supervisor::cleanup::while_sweeping(|| {
            ipc::Service::list(Config::global_config(), |details| {
                let name = details.static_details.name().as_str();
                if self.owns(name) {
                    names.push(name.to_owned());
                }
                CallbackProgression::Continue
            })
        })?;
        names.sort();
        Ok(names)
    }

    /// A stable 64-bit id of the run (FNV-1a of the run id), for message headers.
    pub fn numeric_id(&self) -> u64 {
        self.run_id
            .bytes()
            .fold(0xcbf2_9ce4_8422_2325_u64, |h, b| (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3))
    }
}

/// The run id of a node or service name under `herd/`: `herd/<run-id>/...`.
pub(crate) fn run_id_of(name: &str) -> Option<&str> {
    let rest = name.strip_prefix(PREFIX_ROOT)?.strip_prefix('/')?;
    rest.split_once('/').map(|(run, _)| run)
}

/// `n` in base 36, lower case.
fn base36(mut n: u128) -> String {
    const DIGITS: &[u8; 36] = b"0123456789abcdefghijklmnopqrstuvwxyz";
    let mut digits = Vec::new();
    loop {
        digits.push(DIGITS[(n % 36) as usize]);
        n /= 36;
        if n == 0 {
            break;
        }
    }
    digits.iter().rev().map(|&d| d as char).collect()
}

impl std::fmt::Display for RunPrefix {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.as_path())
    }
}

/// Errors of node creation.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    /// The node name is not acceptable.
    #[error(transparent)]
    Name(#[from] NameError),
    /// iceoryx2 refused to create the node.
    #[error("cannot create iceoryx2 node {name:?}: {reason}")]
    Create {
        /// The node's full name.
        name: String,
        /// iceoryx2's reason.
        reason: String,
    },
}

/// A process's iceoryx2 node, named `herd/<run-id>/<process-name>`.
///
/// Creating one silences iceoryx2's config warning (log level Error) and
/// installs the SIGINT/SIGTERM handlers; dropping it removes its resources.
#[derive(Debug)]
pub struct RuntimeNode {
    node: Node<ipc::Service>,
    prefix: RunPrefix,
    process_name: String,
}

/// iceoryx2's configuration for herd's nodes: the global one without iceoryx2's own
/// sweep for dead nodes when a node is created or dropped. That sweep waits, without end,
/// for the dynamic config of a service that a process killed in the middle of creating it
/// left half made (seen: a sensing process of a `herd run` SIGKILLed 20 ms after its
/// start hung in its exit for minutes). The supervisor removes dead nodes itself, with
/// calls that do not wait ([`remove_dead_nodes`](crate::supervisor::remove_dead_nodes)),
/// at its start, after each death and at the end.
fn node_config() -> Config {
    let mut config = Config::global_config().clone();
    config.global.node.cleanup_dead_nodes_on_creation = false;
    config.global.node.cleanup_dead_nodes_on_destruction = false;
    config
}

/// Sets iceoryx2's log level to Error (silences "No config file was loaded").
pub fn quiet_iceoryx2_logs() {
    set_log_level(LogLevel::Error);
}

impl RuntimeNode {
    /// Creates the node `herd/<run-id>/<process_name>`.
    pub fn create(prefix: &RunPrefix, process_name: &str) -> Result<Self, NodeError> {
        quiet_iceoryx2_logs();
        shutdown::install_handlers();
        let full = prefix.service_name(process_name);
        let name = NodeName::new(&full).map_err(|_| NameError::TooLong {
            len: full.len(),
            max: iceoryx2::constants::MAX_NODE_NAME_LENGTH,
            name: full.clone(),
        })?;
        let node = NodeBuilder::new()
            .name(&name)
            .config(&node_config())
            .create::<ipc::Service>()
            .map_err(|e| NodeError::Create { name: full.clone(), reason: format!("{e:?}") })?;
        Ok(Self { node, prefix: prefix.clone(), process_name: process_name.to_owned() })
    }

    /// The run prefix.
    pub fn prefix(&self) -> &RunPrefix {
        &self.prefix
    }

    /// The process name given at creation.
    pub fn process_name(&self) -> &str {
        &self.process_name
    }

    /// The underlying iceoryx2 node (for services this crate does not wrap).
    pub fn iceoryx2(&self) -> &Node<ipc::Service> {
        &self.node
    }

    /// Sleeps `cycle` (use `Duration::ZERO` for a check) and returns `false`
    /// once SIGINT/SIGTERM was received: `while node.wait(period) { .. }`.
    pub fn wait(&self, cycle: Duration) -> bool {
        if shutdown::termination_requested() {
            return false;
        }
        match self.node.wait(cycle) {
            Ok(()) => true,
            Err(NodeWaitFailure::TerminationRequest) => {
                shutdown::request_termination();
                false
            }
            // Some signal cut the sleep short; it may be SIGINT/SIGTERM.
            Err(NodeWaitFailure::Interrupt) => !shutdown::termination_requested(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unique_prefixes_carry_the_pid_a_counter_and_the_process_start() {
        let (a, b) = (RunPrefix::unique("run"), RunPrefix::unique("r u/n"));
        let pid = std::process::id();
        let parts: Vec<&str> = a.run_id().split('-').collect();
        assert_eq!((parts.len(), parts[0], parts[1]), (4, "run", pid.to_string().as_str()), "{}", a.run_id());
        assert!(b.run_id().starts_with(&format!("r_u_n-{pid}-")), "{}", b.run_id());
        assert_ne!(a, b);
        assert_eq!(a.run_id().rsplit('-').next(), b.run_id().rsplit('-').next(), "one start per process");
        assert!(RunPrefix::new(a.run_id()).is_ok());
    }

    #[test]
    fn base36_digits() {
        assert_eq!(base36(0), "0");
        assert_eq!(base36(35), "z");
        assert_eq!(base36(36), "10");
        assert_eq!(base36(1_766_000_000_000_000).len(), 10);
    }
}
