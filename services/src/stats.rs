//! What one stage process counted (deadline misses, held inputs, link decisions,
//! injected faults), written as `processes/<name>.<restarts>.json` into the run folder.

use std::path::{Path, PathBuf};

use herding_runtime::FaultLog;
use serde::{Deserialize, Serialize};

/// Delivered and lost estimates on one link `from -> to`, as decided at the receiver.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LinkTally {
    /// The sending defender's index.
    pub from: usize,
    /// The receiving defender's index.
    pub to: usize,
    /// In range and delivered.
    pub delivered: u64,
    /// In range and dropped by the loss model.
    pub lost: u64,
    /// In range but not arrived within the negotiation window (treated as lost).
    pub late: u64,
}

/// The statistics of one incarnation of one process.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ProcessStats {
    /// The process name, e.g. "plant" or "defender-3".
    pub name: String,
    /// Restarts before this incarnation.
    pub restarts: u32,
    /// Steps worked on (largest step + 1).
    pub steps: u64,
    /// Steps whose input missed its deadline (the last good value was held).
    pub misses: u64,
    /// Those steps, in order.
    pub missed_steps: Vec<u64>,
    /// The step this incarnation joined at (restarted processes).
    pub joined_at: Option<u64>,
    /// Incoming links (defenders only).
    pub links: Vec<LinkTally>,
    /// Navigation broadcasts this defender missed and predicted (`broadcast_loss`).
    #[serde(default)]
    pub broadcasts_missed: u64,
    /// Injected faults this process applied (delays, sensor dropouts).
    pub faults: FaultLog,
    /// How the process was scheduled (`normal`, `SCHED_FIFO 10, memory locked`).
    #[serde(default)]
    pub scheduling: String,
    /// How long the throwaway warm-up step before connecting took, in µs (defenders).
    #[serde(default)]
    pub warm_up_us: Option<u64>,
}

impl ProcessStats {
    /// Empty statistics of `name` after `restarts` restarts.
    pub fn new(name: &str, restarts: u32) -> Self {
        Self { name: name.to_string(), restarts, ..Self::default() }
    }

    /// Counts a missed input at `step`.
    pub fn miss(&mut self, step: u64) {
        self.misses += 1;
        self.missed_steps.push(step);
    }

    /// The tally of link `from -> to`, created on first use.
    pub fn link(&mut self, from: usize, to: usize) -> &mut LinkTally {
        let at = match self.links.iter().position(|l| l.from == from && l.to == to) {
            Some(at) => at,
            None => {
                self.links.push(LinkTally { from, to, ..LinkTally::default() });
                self.links.len() - 1
            }
        };
        &mut self.links[at]
    }

    /// The folder of the statistics files in the run folder `out`.
    pub fn folder(out: &Path) -> PathBuf {
        out.join("processes")
    }

    /// Writes `processes/<name>.<restarts>.json`.
    pub fn write(&self, out: &Path) -> std::io::Result<()> {
        let dir = Self::folder(out);
        std::fs::create_dir_all(&dir)?;
        let json = serde_json::to_string_pretty(self).expect("stats serialise");
        std::fs::write(dir.join(format!("{}.{}.json", self.name, self.restarts)), json)
    }

    /// Every statistics file of the run folder `out` (unreadable files are skipped).
    pub fn read_all(out: &Path) -> Vec<ProcessStats> {
        let Ok(entries) = std::fs::read_dir(Self::folder(out)) else { return vec![] };
        let mut all: Vec<ProcessStats> = entries
            .flatten()
            .filter_map(|e| std::fs::read_to_string(e.path()).ok())
            .filter_map(|text| serde_json::from_str(&text).ok())
            .collect();
        all.sort_by(|a, b| (a.name.as_str(), a.restarts).cmp(&(b.name.as_str(), b.restarts)));
        all
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn link_tallies_accumulate_per_link() {
        let mut s = ProcessStats::new("defender-1", 0);
        s.link(0, 1).delivered += 1;
        s.link(2, 1).lost += 1;
        s.link(0, 1).delivered += 1;
        assert_eq!(s.links.len(), 2);
        assert_eq!(s.links[0], LinkTally { from: 0, to: 1, delivered: 2, lost: 0, late: 0 });
    }
}
