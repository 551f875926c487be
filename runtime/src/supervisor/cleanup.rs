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

use crate::node::{RunPrefix, quiet_iceoryx2_logs};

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
    let mut report = DeadNodeCleanup::default();
    for (name, pid, view) in dead {
        match view.try_remove_stale_resources() {
            Ok(()) => report.removed.push((name, pid)),
            Err(_) => report.failed.push(name),
        }
    }
    report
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
        quiet_iceoryx2_logs();
        let mut footprint = Self::default();
        let _ = Node::<ipc::Service>::list(Config::global_config(), |state| {
            let (name, id) = match &state {
                NodeState::Alive(v) => (node_name_and_pid(v).0, v.id().value()),
                NodeState::Dead(v) => (node_name_and_pid(v).0, v.id().value()),
                _ => return CallbackProgression::Continue,
            };
            if prefix.owns(&name) {
                footprint.node_ids.insert(id.to_string());
                footprint.tokens.insert(id.to_string());
            }
            CallbackProgression::Continue
        });
        let _ = ipc::Service::list(Config::global_config(), |details| {
            let config = &details.static_details;
            if prefix.owns(config.name().as_str()) {
                footprint.tokens.insert(config.service_hash().as_str().to_owned());
                footprint.tokens.insert(config.unique_service_id().value().to_string());
            }
            CallbackProgression::Continue
        });
        // Port ids are recorded as `iox2_<port-id>.port_tag` in each node's folder.
        for node_id in footprint.node_ids.clone() {
            let dir = Path::new(ICEORYX2_ROOT).join("nodes").join(&node_id);
            for file in list_files(&dir) {
                if let Some(id) = file_stem_id(&file, ".port_tag") {
                    footprint.tokens.insert(id);
                }
            }
        }
        footprint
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
