//! One supervised OS process: spawn, reap without blocking, signal.

use std::process::{Child, Command, ExitStatus, Stdio};

use serde::{Deserialize, Serialize};

/// How a child ended (or why the supervisor considered it dead).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum DeathCause {
    /// It exited with this status code.
    Exited {
        /// Exit status.
        code: i32,
    },
    /// A signal ended it.
    Signaled {
        /// Signal number (9 = SIGKILL).
        signal: i32,
    },
    /// It stopped sending heartbeats and was killed.
    HeartbeatTimeout,
    /// It never reported ready in time and was killed.
    ReadyTimeout,
    /// It could not be started.
    SpawnFailed,
}

impl DeathCause {
    /// From a reaped status.
    pub fn from_status(status: ExitStatus) -> Self {
        use std::os::unix::process::ExitStatusExt;
        match (status.code(), status.signal()) {
            (Some(code), _) => DeathCause::Exited { code },
            (None, Some(signal)) => DeathCause::Signaled { signal },
            (None, None) => DeathCause::Exited { code: -1 },
        }
    }

    /// Whether it is a normal end (exit status 0), which is not restarted.
    pub fn is_success(&self) -> bool {
        *self == DeathCause::Exited { code: 0 }
    }
}

impl std::fmt::Display for DeathCause {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DeathCause::Exited { code } => write!(f, "exited with status {code}"),
            DeathCause::Signaled { signal } => write!(f, "killed by signal {signal}"),
            DeathCause::HeartbeatTimeout => f.write_str("heartbeat timeout"),
            DeathCause::ReadyTimeout => f.write_str("not ready in time"),
            DeathCause::SpawnFailed => f.write_str("could not be started"),
        }
    }
}

/// A running child process.
#[derive(Debug)]
pub(super) struct Process {
    child: Child,
}

impl Process {
    pub(super) fn spawn(command: &mut Command) -> std::io::Result<Self> {
        command.stdin(Stdio::null());
        Ok(Self { child: command.spawn()? })
    }

    pub(super) fn pid(&self) -> i32 {
        self.child.id() as i32
    }

    /// `waitpid(pid, WNOHANG)`: the cause if it has ended.
    pub(super) fn try_reap(&mut self) -> Option<DeathCause> {
        match self.child.try_wait() {
            Ok(Some(status)) => Some(DeathCause::from_status(status)),
            Ok(None) => None,
            // ECHILD: already reaped elsewhere; treat as gone.
            Err(_) => Some(DeathCause::Exited { code: -1 }),
        }
    }

    /// Sends `signal` (e.g. `libc::SIGTERM`).
    pub(super) fn signal(&self, signal: i32) {
        // SAFETY: kill(2) on our own, not yet reaped child; at worst ESRCH.
        unsafe { libc::kill(self.pid(), signal) };
    }
}
