//! Shared-memory hygiene: find the run's iceoryx2 files, remove dead nodes'
//! resources, and sweep what is left after the run.
//!
//! iceoryx2 0.10 (Linux defaults) keeps a run's state in
//! - `/dev/shm/iox2_<hash>_<id>.{dynamic,data,event_mgmt,...}`, where `<id>`
//!   is a service id (dynamic config) or a port id (data segment, event);
//! - `/tmp/iceoryx2/services/iox2_<service-hash>.service` (static config);
//! - `/tmp/iceoryx2/nodes/<node-id>/...` and `nodes/iox2_<node-id>.node_monitor*`;
//! - `/tmp/iceoryx2/iox2_<listener-id>.event` (event sockets).
//!
//! [`RunFootprint::collect`] gathers these ids for every node and service
//! whose name lies under the run's prefix (alive or dead), so the files can be
//! listed before and after, and removed when nothing of the run is alive. The
//! host-wide `iox2_*global_mgmt` file (16 bytes) is shared and never touched.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;

use crate::node::{RunPrefix, quiet_iceoryx2_logs, run_id_of};

/// A zero-size iceoryx2 segment this old is abandoned: iceoryx2 sizes a segment right
/// after it creates it, so its creator died in between.
pub const ABANDONED_SEGMENT_AGE: std::time::Duration = std::time::Duration::from_secs(1);

/// An iceoryx2 segment still write-only this long after it was made is abandoned: iceoryx2
/// creates a dynamic storage with the owner's write permission alone and makes it readable
/// once it is initialised, microseconds later, so its creator died in between.
pub const UNINITIALISED_SEGMENT_AGE: std::time::Duration = std::time::Duration::from_secs(5);

/// Removes the abandoned iceoryx2 segments in `/dev/shm`, and returns them: the zero-size
/// ones older than `min_age`, and those still write-only (never initialised) older than
/// `min_age` and `UNINITIALISED_SEGMENT_AGE` (5 s).
///
/// A process killed between creating a service's dynamic config and sizing it leaves a
/// zero-size `/dev/shm/iox2_*.dynamic`. iceoryx2 0.10 then waits without end in every call
/// that opens that config (it retries a zero-size mapping with no timeout):
/// `Service::list`, and the removal of a dead node's resources. Seen: a `herd run` of a
/// soak hung in its shutdown, in `Service::list`, on a segment that a `herd run`
/// SIGKILLed 20 ms after its start had left, until the file was removed by hand 2.5
/// minutes later; it went on at once. Nobody can use such a segment, whoever made it.
///
/// A process killed between sizing a segment and initialising it leaves it write-only
/// (seen: a 71-byte `iox2_*.event_mgmt` of mode 0200 after the early-kill test, on a
/// machine loaded by a training run and a build); nobody can open it either, and no node
/// record names it.
pub fn remove_abandoned_segments(min_age: std::time::Duration) -> Vec<PathBuf> {
    use std::os::unix::fs::PermissionsExt;
    let now = std::time::SystemTime::now();
    let uninitialised_age = min_age.max(UNINITIALISED_SEGMENT_AGE);
    let mut removed = Vec::new();
    for entry in std::fs::read_dir(SHM_DIR).into_iter().flatten().flatten() {
        let path = entry.path();
        let ours = path.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.starts_with("iox2_"));
        let Ok(meta) = entry.metadata() else { continue };
        let age = meta.modified().ok().and_then(|t| now.duration_since(t).ok()).unwrap_or_default();
        let unreadable = meta.permissions().mode() & 0o400 == 0;
        let abandoned = (meta.len() == 0 && age >= min_age) || (unreadable && age >= uninitialised_age);
        if ours && meta.is_file() && abandoned && std::fs::remove_file(&path).is_ok() {
            removed.push(path);
        }
    }
    removed
}

/// Runs `call`, an iceoryx2 call that opens other services' dynamic configs (a listing
/// of services, the removal of dead nodes), while a sweeper thread removes abandoned
/// segments ([`remove_abandoned_segments`]) every 100 ms, so that one left by a killed
/// process delays it by about [`ABANDONED_SEGMENT_AGE`] instead of hanging it.
pub(crate) fn while_sweeping<R>(call: impl FnOnce() -> R) -> R {
    let done = std::sync::atomic::AtomicBool::new(false);
    std::thread::scope(|scope| {
        scope.spawn(|| {
            while !done.load(std::sync::atomic::Ordering::Relaxed) {
                remove_abandoned_segments(ABANDONED_SEGMENT_AGE);
                std::thread::sleep(std::time::Duration::from_millis(100));
            }
        });
        let result = call();
        done.store(true, std::sync::atomic::Ordering::Relaxed);
        result
    })
}

/// Where iceoryx2 keeps shared-memory segments.
pub const SHM_DIR: &str = "/dev/shm";
/// iceoryx2's root for static configs, node records and event sockets.
pub const ICEORYX2_ROOT: &str = "/tmp/iceoryx2";

/// The ids by which a run's files are named.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RunFootprint {
    tokens: BTreeSet<String>,
    node_ids: BTreeSet<String>,
}

/// The result of removing dead nodes' resources.
#[derive(Debug, Clone, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct DeadNodeCleanup {
    /// Names and pids of the dead nodes whose resources were removed.
    pub removed: Vec<(String, i32)>,
    /// Names of dead nodes whose cleanup failed.
    pub failed: Vec<String>,
}

fn node_name_and_pid<V: NodeView>(view: &V) -> (String, i32) {
    view.details().as_ref().map(|d| (d.name().as_str().to_owned(), d.process_id().value())).unwrap_or_default()
}

/// Removes the resources of dead nodes: those of `prefix`, or every dead
/// node on the host with `None` (leftovers of crashed runs).
pub fn remove_dead_nodes(prefix: Option<&RunPrefix>) -> DeadNodeCleanup {
    quiet_iceoryx2_logs();
    let mut dead = Vec::new();
    let _ = Node::<ipc::Service>::list(Config::global_config(), |state| {
        if let NodeState::Dead(view) = state {
            let (name, pid) = node_name_and_pid(&view);
            if prefix.is_none_or(|p| p.owns(&name)) {
                dead.push((name, pid, view));
            }
        }
        CallbackProgression::Continue
    });
    while_sweeping(|| {
        let mut report = DeadNodeCleanup::default();
        for (name, pid, view) in dead {
            match view.try_remove_stale_resources() {
                Ok(()) => report.removed.push((name, pid)),
                Err(_) => report.failed.push(name),
            }
        }
        report
    })
}

/// Removes what herd processes killed in the middle of creating (or of removing) their
/// iceoryx2 resources left behind, and returns the files removed.
///
/// A process SIGKILLed in its first milliseconds (a `herd run` killed within ~50 ms)
/// leaves records that [`Node::list`] reports neither alive nor dead, or that iceoryx2's
/// own dead-node cleanup removes only in part, so that no later run ever removed them:
/// - `nodes/<id>/iox2_node.details` of a node that is not alive, naming a node under
///   `herd/` whose process no longer exists (a live process's node may be in creation now), with its node monitor;
/// - a node folder without details that holds only port and service tags (tags are made
///   after the details, so the node's removal had begun), with its node monitor;
/// - a service's static config under `herd/<run-id>/` older than 5 s when no node of
///   that run is alive (a run makes its node before its services), and an empty static
///   config older than 5 s (its creator died between creating and writing it);
/// - a listener's event socket that no process has bound ([`remove_dead_event_sockets`]).
pub fn remove_interrupted_leftovers() -> Vec<PathBuf> {
    quiet_iceoryx2_logs();
    let mut removed = remove_abandoned_segments(ABANDONED_SEGMENT_AGE);
    removed.extend(remove_dead_event_sockets(Path::new(ICEORYX2_ROOT)));
    let mut alive = BTreeSet::new();
    let mut live_runs = BTreeSet::new();
    let _ = Node::<ipc::Service>::list(Config::global_config(), |state| {
        // A dead node still listed is one whose cleanup failed: the rules below decide on
        // it as on an unlisted one.
        if let NodeState::Alive(v) = &state {
            alive.insert(v.id().value().to_string());
            if let Some(run) = run_id_of(&node_name_and_pid(v).0) {
                live_runs.insert(run.to_owned());
            }
        }
        CallbackProgression::Continue
    });
    let listed_at = std::time::SystemTime::now();
    let nodes = Path::new(ICEORYX2_ROOT).join("nodes");
    for entry in std::fs::read_dir(&nodes).into_iter().flatten().flatten() {
        let dir = entry.path();
        let Some(id) = dir.file_name().and_then(|n| n.to_str()).map(str::to_owned) else {
            continue;
        };
        if !dir.is_dir() || alive.contains(&id) {
            continue;
        }
        let files = list_files(&dir);
        let stale = match std::fs::read_to_string(dir.join("iox2_node.details")) {
            Ok(details) => {
                node_record(&details).is_some_and(|(name, pid)| run_id_of(&name).is_some() && !process_exists(pid))
            }
            Err(_) => {
                !files.is_empty()
                    && files.iter().all(|f| f.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.ends_with("_tag")))
            }
        };
        if !stale {
            continue;
        }
        removed.extend(files.into_iter().filter(|f| std::fs::remove_file(f).is_ok()));
        let _ = std::fs::remove_dir(&dir);
        let monitor = format!("iox2_{id}.");
        for entry in std::fs::read_dir(&nodes).into_iter().flatten().flatten() {
            let file = entry.path();
            let is_monitor = file.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.starts_with(&monitor));
            if is_monitor && file.is_file() && std::fs::remove_file(&file).is_ok() {
                removed.push(file);
            }
        }
    }
    let services = Path::new(ICEORYX2_ROOT).join("services");
    for file in list_files(&services) {
        let old = std::fs::metadata(&file)
            .and_then(|m| m.modified())
            .is_ok_and(|t| listed_at.duration_since(t).is_ok_and(|age| age > STALE_SERVICE_AGE));
        let text = std::fs::read_to_string(&file).ok();
        // An empty one is a creation that never finished (iceoryx2 writes the config
        // right after it creates the file): whose it was cannot be read, and nobody can
        // open that service again while it is there.
        let abandoned = text.as_deref().is_some_and(str::is_empty);
        let run = text.as_deref().and_then(service_run);
        let stale = abandoned || run.is_some_and(|run| !live_runs.contains(&run));
        if old && stale && std::fs::remove_file(&file).is_ok() {
            removed.push(file);
        }
    }
    removed
}

/// Removes the event sockets in `root` (`iox2_*.event`, a listener's Unix datagram
/// socket) that no process has bound any more, and returns them.
///
/// A listener's socket file outlives its process when that process is killed before
/// iceoryx2 records the listener's port, or after its node's records are gone: seen, a
/// `/tmp/iceoryx2/iox2_<id>.event` that no node or port tag named, after the early-kill
/// test in CI, which no later run removed. Whose it was cannot be read from the name,
/// but the kernel says whether it is alive: a connection to a socket that nobody has
/// bound is refused, while one bound by a live process (being made now included: binding
/// creates the file) is accepted. Only refused ones are removed, whoever made them.
pub fn remove_dead_event_sockets(root: &Path) -> Vec<PathBuf> {
    use std::os::unix::fs::FileTypeExt;
    let mut removed = Vec::new();
    for entry in std::fs::read_dir(root).into_iter().flatten().flatten() {
        let path = entry.path();
        let named =
            path.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.starts_with("iox2_") && n.ends_with(".event"));
        let socket = entry.file_type().is_ok_and(|t| t.is_socket());
        if !(named && socket) {
            continue;
        }
        let refused = std::os::unix::net::UnixDatagram::unbound()
            .and_then(|probe| probe.connect(&path))
            .is_err_and(|e| e.kind() == std::io::ErrorKind::ConnectionRefused);
        if refused && std::fs::remove_file(&path).is_ok() {
            removed.push(path);
        }
    }
    removed
}

/// A service of a run with no live node is stale once it is this old.
const STALE_SERVICE_AGE: std::time::Duration = std::time::Duration::from_secs(5);

/// The run id of a service's static config (its `service_name`), if it is herd's.
fn service_run(static_config: &str) -> Option<String> {
    let line = static_config.lines().find(|l| l.trim_start().starts_with("service_name"))?;
    let name = line.split_once('=')?.1.trim().strip_prefix('"')?.strip_suffix('"')?;
    run_id_of(name).map(str::to_owned)
}

/// The `name` and `process` of a node details file (the top-level keys of its TOML,
/// before the first table).
fn node_record(details: &str) -> Option<(String, i32)> {
    let (mut name, mut pid) = (None, None);
    for line in details.lines().take_while(|l| !l.trim_start().starts_with('[')) {
        let Some((key, value)) = line.split_once('=') else {
            continue;
        };
        match key.trim() {
            "name" => name = value.trim().strip_prefix('"').and_then(|v| v.strip_suffix('"')).map(str::to_owned),
            "process" => pid = value.trim().parse().ok(),
            _ => {}
        }
    }
    Some((name?, pid?))
}

/// Whether a process with `pid` exists (signal 0 reaches it, or it exists but is not ours).
fn process_exists(pid: i32) -> bool {
    // SAFETY: kill(2) with signal 0 sends nothing; it only checks the pid.
    let result = unsafe { libc::kill(pid, 0) };
    result == 0 || std::io::Error::last_os_error().raw_os_error() != Some(libc::ESRCH)
}

/// The pids of the run's nodes that iceoryx2 reports dead.
pub fn dead_node_pids(prefix: &RunPrefix) -> Vec<(String, i32)> {
    let mut dead = Vec::new();
    let _ = Node::<ipc::Service>::list(Config::global_config(), |state| {
        if let NodeState::Dead(view) = &state {
            let (name, pid) = node_name_and_pid(view);
            if prefix.owns(&name) {
                dead.push((name, pid));
            }
        }
        CallbackProgression::Continue
    });
    dead
}

impl RunFootprint {
    /// The ids of every node (alive or dead) and service under `prefix` now.
    pub fn collect(prefix: &RunPrefix) -> Self {
        let mut footprint = Self::default();
        footprint.add_nodes(|name, _| prefix.owns(name));
        footprint.add_services(|name| prefix.owns(name));
        footprint.add_port_ids();
        footprint
    }

    /// The ids of what is alive on the host now, whoever runs it: every live node (with
    /// its ports), every service of a herd run that has a live node, and every service
    /// not named under `herd/` (another iceoryx2 user's). What a check for the leftovers
    /// of finished runs must not count: with it, a test that runs beside another
    /// constellation, or beside any other user of iceoryx2, sees only files that belong
    /// to nothing alive.
    pub fn collect_live() -> Self {
        let mut footprint = Self::default();
        let mut live_runs = BTreeSet::new();
        footprint.add_nodes(|name, alive| {
            if let Some(run) = run_id_of(name).filter(|_| alive) {
                live_runs.insert(run.to_owned());
            }
            alive
        });
        footprint.add_services(|name| run_id_of(name).is_none_or(|run| live_runs.contains(run)));
        footprint.add_port_ids();
        footprint
    }

    /// Adds the nodes, alive or dead, for which `keep(name, alive)` holds.
    fn add_nodes(&mut self, mut keep: impl FnMut(&str, bool) -> bool) {
        quiet_iceoryx2_logs();
        let _ = Node::<ipc::Service>::list(Config::global_config(), |state| {
            let (name, id, alive) = match &state {
                NodeState::Alive(v) => (node_name_and_pid(v).0, v.id().value(), true),
                NodeState::Dead(v) => (node_name_and_pid(v).0, v.id().value(), false),
                _ => return CallbackProgression::Continue,
            };
            if keep(&name, alive) {
                self.node_ids.insert(id.to_string());
                self.tokens.insert(id.to_string());
            }
            CallbackProgression::Continue
        });
    }

    /// Adds the services whose name `keep` accepts.
    fn add_services(&mut self, keep: impl Fn(&str) -> bool) {
        let _ = while_sweeping(|| {
            ipc::Service::list(Config::global_config(), |details| {
                let config = &details.static_details;
                if keep(config.name().as_str()) {
                    self.tokens.insert(config.service_hash().as_str().to_owned());
                    self.tokens.insert(config.unique_service_id().value().to_string());
                }
                CallbackProgression::Continue
            })
        });
    }

    /// Port ids are recorded as `iox2_<port-id>.port_tag` in each node's folder.
    fn add_port_ids(&mut self) {
        for node_id in &self.node_ids {
            let dir = Path::new(ICEORYX2_ROOT).join("nodes").join(node_id);
            for file in list_files(&dir) {
                if let Some(id) = file_stem_id(&file, ".port_tag") {
                    self.tokens.insert(id);
                }
            }
        }
    }

    /// Whether `path` (a file in `/dev/shm` or under `/tmp/iceoryx2`) belongs to the
    /// nodes and services of this footprint.
    pub fn owns(&self, path: &Path) -> bool {
        self.owns_file(path)
    }

    /// Whether nothing of the run was found.
    pub fn is_empty(&self) -> bool {
        self.tokens.is_empty()
    }

    /// Merges another footprint (e.g. collected earlier in the run).
    pub fn merge(&mut self, other: &RunFootprint) {
        self.tokens.extend(other.tokens.iter().cloned());
        self.node_ids.extend(other.node_ids.iter().cloned());
    }

    /// The existing files in `/dev/shm` and `/tmp/iceoryx2` that belong to the run.
    pub fn files(&self) -> Vec<PathBuf> {
        let mut files: Vec<PathBuf> = list_files(Path::new(SHM_DIR))
            .into_iter()
            .chain(list_files(Path::new(ICEORYX2_ROOT)))
            .filter(|path| self.owns_file(path))
            .collect();
        files.sort();
        files
    }

    fn owns_file(&self, path: &Path) -> bool {
        let in_node_dir = path
            .parent()
            .and_then(|p| p.file_name())
            .and_then(|n| n.to_str())
            .is_some_and(|dir| self.node_ids.contains(dir));
        let Some(name) = path.file_name().and_then(|n| n.to_str()) else {
            return false;
        };
        if name.ends_with("global_mgmt") {
            return false;
        }
        in_node_dir || name.split(['_', '.']).any(|part| self.tokens.contains(part))
    }

    /// Deletes the run's files (and emptied node folders); call only when no
    /// process of the run is alive. Returns what was removed.
    pub fn remove_files(&self) -> Vec<PathBuf> {
        let mut removed = Vec::new();
        for file in self.files() {
            if std::fs::remove_file(&file).is_ok() {
                removed.push(file);
            }
        }
        for node_id in &self.node_ids {
            let _ = std::fs::remove_dir(Path::new(ICEORYX2_ROOT).join("nodes").join(node_id));
        }
        removed
    }
}

/// `iox2_<id><suffix>` -> `<id>`.
fn file_stem_id(path: &Path, suffix: &str) -> Option<String> {
    let name = path.file_name()?.to_str()?;
    Some(name.strip_prefix("iox2_")?.strip_suffix(suffix)?.to_owned())
}

/// Every regular file under `dir`, recursively (missing folders give none).
fn list_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for entry in entries.flatten() {
            let path = entry.path();
            match entry.file_type() {
                Ok(t) if t.is_dir() => stack.push(path),
                Ok(_) => out.push(path),
                Err(_) => {}
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_node_record_gives_its_name_and_process() {
        let details = "executable = \"herd\"\nprocess = 21694\nname = \"herd/run-21694-0/supervisor\"\n\n[config.global]\nprefix = \"iox2_\"\n";
        assert_eq!(node_record(details), Some(("herd/run-21694-0/supervisor".to_owned(), 21694)));
        assert_eq!(node_record("process = 1\n"), None);
        assert_eq!(node_record("not toml ["), None);
    }

    #[test]
    fn herd_names_give_their_run() {
        assert_eq!(run_id_of("herd/run-1-0-x/supervisor"), Some("run-1-0-x"));
        assert_eq!(run_id_of("herd/run-1-0-x/supervisor/heartbeat"), Some("run-1-0-x"));
        assert_eq!(run_id_of("herdsman/run/x"), None);
        assert_eq!(run_id_of("other/run/x"), None);
        let config = "service_hash = \"a1\"\nservice_name = \"herd/run-3530-0-hp6/supervisor/heartbeat\"\n";
        assert_eq!(service_run(config).as_deref(), Some("run-3530-0-hp6"));
        assert_eq!(service_run("service_name = \"camera/frames\"\n"), None);
    }

    #[test]
    fn only_old_zero_size_or_never_initialised_iceoryx2_segments_count_as_abandoned() {
        use std::os::unix::fs::PermissionsExt;
        let name = |what: &str| PathBuf::from(format!("{SHM_DIR}/iox2_unit_{}_{what}.dynamic", std::process::id()));
        let (old_empty, new_empty, old_full) = (name("old-empty"), name("new-empty"), name("old-full"));
        let (old_write_only, new_write_only) = (name("old-write-only"), name("new-write-only"));
        let an_hour_ago = std::time::SystemTime::now() - std::time::Duration::from_secs(3600);
        for (path, bytes, age, mode) in [
            (&old_empty, 0, true, 0o600),
            (&new_empty, 0, false, 0o600),
            (&old_full, 8, true, 0o600),
            (&old_write_only, 71, true, 0o200),
            (&new_write_only, 71, false, 0o200),
        ] {
            let file = std::fs::File::create(path).unwrap();
            file.set_len(bytes).unwrap();
            if age {
                file.set_modified(an_hour_ago).unwrap();
            }
            file.set_permissions(std::fs::Permissions::from_mode(mode)).unwrap();
        }
        let removed = remove_abandoned_segments(std::time::Duration::from_secs(60));
        let kept = (new_empty.exists(), old_full.exists(), new_write_only.exists());
        for path in [&new_empty, &old_full, &new_write_only] {
            let _ = std::fs::remove_file(path);
        }
        assert!(removed.contains(&old_empty) && !old_empty.exists());
        assert!(removed.contains(&old_write_only) && !old_write_only.exists(), "never initialised, its maker died");
        assert_eq!(kept, (true, true, true), "a fresh one may be in creation; a sized readable one is in use");
    }

    #[test]
    fn only_event_sockets_that_nobody_has_bound_are_removed() {
        let root = std::env::temp_dir().join(format!("herd-unit-event-sockets-{}", std::process::id()));
        std::fs::create_dir_all(&root).unwrap();
        let path = |what: &str| root.join(format!("iox2_{what}.event"));
        let (dead, alive, other) = (path("dead"), path("alive"), root.join("not-iceoryx2.event"));
        drop(std::os::unix::net::UnixDatagram::bind(&dead).unwrap());
        let _listening = std::os::unix::net::UnixDatagram::bind(&alive).unwrap();
        drop(std::os::unix::net::UnixDatagram::bind(&other).unwrap());
        let plain = path("plain-file");
        std::fs::write(&plain, b"x").unwrap();
        let removed = remove_dead_event_sockets(&root);
        let kept = (alive.exists(), other.exists(), plain.exists());
        let _ = std::fs::remove_dir_all(&root);
        assert_eq!(removed, vec![dead.clone()]);
        assert_eq!(kept, (true, true, true), "a bound socket is alive; the rest is not iceoryx2's event socket");
    }

    #[test]
    fn only_processes_that_are_gone_count_as_gone() {
        assert!(process_exists(std::process::id() as i32));
        assert!(process_exists(1));
        assert!(!process_exists(i32::MAX));
    }
}
