//! What the supervisor runs: child specs, restart policies, timeouts.

use std::path::PathBuf;
use std::time::Duration;

use serde::{Deserialize, Serialize};

use crate::node::RunPrefix;

/// When a dead child is started again: at most `max` restarts within any
/// `window_s` seconds, each `backoff_ms` after the death was noticed.
/// In a constellation file: `restart = { max = 3, window_s = 10.0, backoff_ms = 50 }`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RestartPolicy {
    /// Restarts allowed per window (default 3; 0 = never restart).
    pub max: u32,
    /// The sliding window, seconds (default 10).
    pub window_s: f64,
    /// Wait before a restart, ms (default 50).
    pub backoff_ms: u64,
}

impl Default for RestartPolicy {
    fn default() -> Self {
        Self { max: 3, window_s: 10.0, backoff_ms: 50 }
    }
}

impl RestartPolicy {
    /// Never restart.
    pub const NEVER: RestartPolicy = RestartPolicy { max: 0, window_s: 0.0, backoff_ms: 0 };

    /// The backoff as a duration.
    pub fn backoff(&self) -> Duration {
        Duration::from_millis(self.backoff_ms)
    }

    /// The longest backoff a policy may ask for, ms: a restart later than a minute
    /// leaves a run with a gap no stage can wait through.
    pub const MAX_BACKOFF_MS: u64 = 60_000;

    /// Checks the values a constellation file may get wrong: `window_s` a positive
    /// finite number of seconds (0 allowed with `max = 0`, as in [`Self::NEVER`]), `backoff_ms` at most [`Self::MAX_BACKOFF_MS`]. The error
    /// names the key and its value.
    pub fn validate(&self) -> Result<(), String> {
        let never = self.max == 0 && self.window_s == 0.0;
        if !(self.window_s.is_finite() && (self.window_s > 0.0 || never)) {
            return Err(format!("restart.window_s = {} must be a positive number of seconds", self.window_s));
        }
        if self.backoff_ms > Self::MAX_BACKOFF_MS {
            return Err(format!(
                "restart.backoff_ms = {} is more than {} ms (a minute) between a death and its restart",
                self.backoff_ms,
                Self::MAX_BACKOFF_MS
            ));
        }
        Ok(())
    }

    /// Whether one more restart is allowed at time `now_s`, given the times
    /// (seconds, same origin) of the earlier restarts.
    pub fn allows_restart(&self, earlier_restarts_s: &[f64], now_s: f64) -> bool {
        let window = if self.window_s.is_finite() { self.window_s.max(0.0) } else { f64::INFINITY };
        let recent = earlier_restarts_s.iter().filter(|t| now_s - **t < window).count();
        recent < self.max as usize
    }
}

/// One process to run.
#[derive(Debug, Clone, PartialEq)]
pub struct ChildSpec {
    /// Unique name, e.g. `defender-3` (also its node name under the prefix).
    pub name: String,
    /// Executable.
    pub program: PathBuf,
    /// Arguments.
    pub args: Vec<String>,
    /// Extra environment variables (besides the supervisor's `HERD_*`).
    pub env: Vec<(String, String)>,
    /// Restart policy.
    pub restart: RestartPolicy,
}

impl ChildSpec {
    /// `program` with no arguments, named `name`, default restart policy.
    pub fn new(name: impl Into<String>, program: impl Into<PathBuf>) -> Self {
        Self {
            name: name.into(),
            program: program.into(),
            args: vec![],
            env: vec![],
            restart: RestartPolicy::default(),
        }
    }

    /// Adds arguments.
    pub fn args<I: IntoIterator<Item = S>, S: Into<String>>(mut self, args: I) -> Self {
        self.args.extend(args.into_iter().map(Into::into));
        self
    }

    /// Adds an environment variable.
    pub fn env(mut self, key: impl Into<String>, value: impl Into<String>) -> Self {
        self.env.push((key.into(), value.into()));
        self
    }

    /// Sets the restart policy.
    pub fn restart(mut self, policy: RestartPolicy) -> Self {
        self.restart = policy;
        self
    }
}

/// The supervisor's own settings.
#[derive(Debug, Clone, PartialEq)]
pub struct SupervisorConfig {
    /// The run prefix (children get its run id).
    pub prefix: RunPrefix,
    /// How long all children may take to report ready (default 10 s).
    pub ready_timeout: Duration,
    /// A ready child silent for longer, once the start signal went out (every child was
    /// ready), is killed and restarted (default 5 s; `None`: off).
    pub heartbeat_timeout: Option<Duration>,
    /// After SIGTERM, how long children may take to exit before SIGKILL (default 2 s).
    pub shutdown_grace: Duration,
    /// Longest sleep of the watch loop (default 20 ms).
    pub poll_interval: Duration,
    /// Print each restart and kill on stderr (default true).
    pub log_to_stderr: bool,
}

impl SupervisorConfig {
    /// Defaults for run `prefix`.
    pub fn new(prefix: RunPrefix) -> Self {
        Self {
            prefix,
            ready_timeout: Duration::from_secs(10),
            heartbeat_timeout: Some(Duration::from_secs(5)),
            shutdown_grace: Duration::from_secs(2),
            poll_interval: Duration::from_millis(20),
            log_to_stderr: true,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn restarts_are_limited_per_sliding_window() {
        let policy = RestartPolicy { max: 2, window_s: 10.0, backoff_ms: 0 };
        assert!(policy.allows_restart(&[], 0.0));
        assert!(policy.allows_restart(&[1.0], 2.0));
        assert!(!policy.allows_restart(&[1.0, 2.0], 3.0));
        // the first restart leaves the window at t = 11
        assert!(policy.allows_restart(&[1.0, 2.0], 11.5));
        assert!(!RestartPolicy::NEVER.allows_restart(&[], 0.0));
    }

    #[test]
    fn windows_that_are_not_positive_seconds_and_backoffs_over_a_minute_are_refused() {
        assert_eq!(RestartPolicy::default().validate(), Ok(()));
        assert_eq!(RestartPolicy::NEVER.validate(), Ok(()));
        for window_s in [-1.0, 0.0, f64::NAN, f64::INFINITY] {
            let err = RestartPolicy { window_s, ..RestartPolicy::default() }.validate().unwrap_err();
            assert!(err.contains("restart.window_s") && err.contains(&window_s.to_string()), "{err}");
        }
        let err = RestartPolicy { backoff_ms: u64::MAX, ..RestartPolicy::default() }.validate().unwrap_err();
        assert!(err.contains("restart.backoff_ms = 18446744073709551615"), "{err}");
        assert_eq!(RestartPolicy { backoff_ms: 60_000, ..RestartPolicy::default() }.validate(), Ok(()));
    }

    #[test]
    fn restart_policy_parses_from_its_constellation_form() {
        let p: RestartPolicy = toml::from_str("max = 3\nwindow_s = 10.0\nbackoff_ms = 50").unwrap();
        assert_eq!(p, RestartPolicy::default());
        assert!(toml::from_str::<RestartPolicy>("max = 3\nwindow_s = 10.0\nbackoff_ms = 50\nextra = 1").is_err());
    }
}
