//! The record of every fault that happened, with its step, as JSON.

use serde::{Deserialize, Serialize};

/// What happened.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum FaultEvent {
    /// The step's message on link `from -> to` was dropped.
    PacketLost {
        /// Sender index.
        from: usize,
        /// Receiver index.
        to: usize,
    },
    /// A process was killed (SIGKILL).
    Kill {
        /// Process name.
        process: String,
    },
    /// A process was stalled.
    Delay {
        /// Process name.
        process: String,
        /// Stall in ms.
        delay_ms: u64,
    },
    /// Sensor data was withheld.
    SensorDropout,
    /// A process was restarted after it died.
    Restart {
        /// Process name.
        process: String,
        /// Restart number of this process, from 1.
        attempt: u32,
    },
}

/// One entry of the fault log.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct FaultRecord {
    /// The run's step when it happened.
    pub step: u64,
    /// The fault.
    #[serde(flatten)]
    pub event: FaultEvent,
}

/// Every fault of a run, in the order recorded.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct FaultLog {
    /// The entries.
    pub records: Vec<FaultRecord>,
}

impl FaultLog {
    /// An empty log.
    pub fn new() -> Self {
        Self::default()
    }

    /// Appends `event` at `step`.
    pub fn record(&mut self, step: u64, event: FaultEvent) {
        self.records.push(FaultRecord { step, event });
    }

    /// Appends all of `other`.
    pub fn extend(&mut self, other: FaultLog) {
        self.records.extend(other.records);
    }

    /// The log as pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("fault log serialises")
    }

    /// Writes the log as JSON to `path`.
    pub fn write_json(&self, path: &std::path::Path) -> std::io::Result<()> {
        std::fs::write(path, self.to_json())
    }
}
