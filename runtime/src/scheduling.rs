//! Real-time scheduling of the calling process: `SCHED_FIFO` and locked memory.
//!
//! On a machine with fewer cores than processes, a woken stage often waits behind
//! other runnable ones; under `SCHED_FIFO` it preempts every normally scheduled task
//! at once. Linux needs root or `CAP_SYS_NICE` for it, and throttles real-time tasks
//! to 95 % of each second (`/proc/sys/kernel/sched_rt_runtime_us`): a constellation
//! that keeps both cores busy (a large one in lockstep) is then stopped for 50 ms
//! once a second, so use it where the stages leave the cores idle part of the time.

use thiserror::Error;

/// Highest `SCHED_FIFO` priority on Linux.
pub const MAX_PRIORITY: u8 = 99;

/// Why the scheduling policy could not be set.
#[derive(Debug, Error)]
pub enum SchedulingError {
    /// Priorities run from 1 to 99.
    #[error("SCHED_FIFO priority {0} is out of range 1..={MAX_PRIORITY}")]
    OutOfRange(u8),
    /// `sched_setscheduler` failed (usually EPERM).
    #[error("the kernel refused SCHED_FIFO priority {priority} ({cause}; it needs root or CAP_SYS_NICE)")]
    Refused {
        /// The priority asked for.
        priority: u8,
        /// The OS error.
        cause: std::io::Error,
    },
    /// `mlockall` failed (the RLIMIT_MEMLOCK of an unprivileged process, usually).
    #[error(
        "the kernel refused to lock the process's memory ({cause}; it needs root, CAP_IPC_LOCK or a larger `ulimit -l`)"
    )]
    LockRefused {
        /// The OS error.
        cause: std::io::Error,
    },
}

/// How the calling process is scheduled.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scheduling {
    /// The default time-sharing policy.
    Normal,
    /// `SCHED_FIFO` at this priority.
    Fifo(u8),
}

impl std::fmt::Display for Scheduling {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Scheduling::Normal => write!(f, "normal"),
            Scheduling::Fifo(p) => write!(f, "SCHED_FIFO {p}"),
        }
    }
}

/// Puts the calling process under `SCHED_FIFO` at `priority` (1..=99); children it
/// forks afterwards inherit it.
pub fn set_fifo_priority(priority: u8) -> Result<Scheduling, SchedulingError> {
    if priority == 0 || priority > MAX_PRIORITY {
        return Err(SchedulingError::OutOfRange(priority));
    }
    let param = libc::sched_param { sched_priority: i32::from(priority) };
    // SAFETY: sched_setscheduler reads `param` and changes only this process's policy.
    let rc = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
    if rc != 0 {
        return Err(SchedulingError::Refused { priority, cause: std::io::Error::last_os_error() });
    }
    Ok(Scheduling::Fifo(priority))
}

/// Locks every page the calling process has mapped, and every page it maps later,
/// into memory (`mlockall`), so that a step never waits on a page fault. Real-time
/// processes do this because the kernel may drop pages that are cold for a while (a
/// binary's rarely run code, read back from disk on the next use: tens of ms; this
/// VM runs DAMON's `pageout` scheme on all physical memory). Every later mapping is
/// populated whole when it is made, so map shared memory before the time-critical part
/// ([`Connect`](crate::topic::Connect) the ports at start-up).
pub fn lock_memory() -> Result<(), SchedulingError> {
    // SAFETY: mlockall only changes how this process's pages are kept.
    let rc = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
    if rc != 0 {
        return Err(SchedulingError::LockRefused { cause: std::io::Error::last_os_error() });
    }
    Ok(())
}

/// How the calling process is scheduled now.
pub fn current() -> Scheduling {
    // SAFETY: both calls only read this process's scheduling state.
    let policy = unsafe { libc::sched_getscheduler(0) };
    if policy != libc::SCHED_FIFO {
        return Scheduling::Normal;
    }
    let mut param = libc::sched_param { sched_priority: 0 };
    let _ = unsafe { libc::sched_getparam(0, &mut param) };
    Scheduling::Fifo(param.sched_priority.clamp(0, i32::from(MAX_PRIORITY)) as u8)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn priorities_outside_1_to_99_are_refused_before_asking_the_kernel() {
        assert!(matches!(set_fifo_priority(0), Err(SchedulingError::OutOfRange(0))));
        assert!(matches!(set_fifo_priority(100), Err(SchedulingError::OutOfRange(100))));
        assert_eq!(current(), Scheduling::Normal, "the test process was not changed");
    }

    #[test]
    fn a_forked_child_under_fifo_reports_it_or_the_kernel_says_why_not() {
        // In a child process, so the test harness keeps its normal scheduling.
        // SAFETY: the child only calls async-signal-safe functions and _exit.
        let pid = unsafe { libc::fork() };
        if pid == 0 {
            let code = match set_fifo_priority(5) {
                Ok(s) if current() == s && s == Scheduling::Fifo(5) => 0,
                Ok(_) => 1,
                Err(SchedulingError::Refused { .. }) => 2,
                Err(_) => 3,
            };
            unsafe { libc::_exit(code) };
        }
        let mut status = 0;
        assert_eq!(unsafe { libc::waitpid(pid, &mut status, 0) }, pid);
        let code = libc::WEXITSTATUS(status);
        assert!(code == 0 || code == 2, "child exited {code}: FIFO set but not reported");
    }
}
