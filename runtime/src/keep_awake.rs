//! Keeping the cores from halting while a run is on.
//!
//! An idle core halts (`HLT`, or `MWAIT`), and waking it again takes time: on bare
//! metal microseconds, on a virtual machine a trip through the host, which may run the
//! woken vCPU only tens of milliseconds later. A stage woken on a halted vCPU then
//! starts late although the machine is idle, and a 15 Hz step misses its deadline (see
//! BENCHMARKS.md §Runtime, the 120 s stalls). Real-time setups keep the cores out of
//! their halt; this module does it for the length of a run, two ways:
//!
//! - [`KeepAwake::IdlePoll`]: a power-management quality-of-service request of 0 µs
//!   wake-up latency, held on `/dev/cpu_dma_latency` (what `cyclictest` and tuned's
//!   `latency-performance` profile do). The kernel's cpuidle governor then idles in its
//!   polling state instead of halting; idle time stays idle time, no task is added.
//!   Needs root (the device is `crw-------`) and a kernel with cpuidle.
//! - [`KeepAwake::Spin`]: one thread per allowed core, pinned to it, under
//!   `SCHED_IDLE`, spinning: it runs only when nothing else wants the core, and any
//!   woken task preempts it at once. Needs no privilege; the cores then count as busy.
//!
//! Either costs a full core of the host per core, for the length of the run: it is a
//! setting for latency measurements and real-time missions, off by default.

use std::fs::File;
use std::io::{Read, Write};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::thread::JoinHandle;
use std::time::Duration;

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// The kernel's device for CPU wake-up latency requests (PM QoS).
pub const CPU_LATENCY_DEVICE: &str = "/dev/cpu_dma_latency";

/// How the cores are kept from halting during a run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum KeepAwake {
    /// Leave the cores to the kernel's idle policy (default).
    #[default]
    Off,
    /// Hold a 0 µs wake-up latency request: the kernel polls instead of halting (root).
    IdlePoll,
    /// A `SCHED_IDLE` spinning thread pinned to each allowed core (no privilege).
    Spin,
}

impl KeepAwake {
    /// "off", "idle-poll" or "spin", as in a constellation file.
    pub fn name(self) -> &'static str {
        match self {
            KeepAwake::Off => "off",
            KeepAwake::IdlePoll => "idle-poll",
            KeepAwake::Spin => "spin",
        }
    }
}

/// Why the cores could not be kept awake.
#[derive(Debug, Error)]
pub enum KeepAwakeError {
    /// The latency device could not be opened or written (usually not root).
    #[error("cannot hold a 0 us wake-up latency request on {CPU_LATENCY_DEVICE} ({cause}; it needs root)")]
    LatencyRequest {
        /// The OS error.
        cause: std::io::Error,
    },
    /// The kernel did not take the request (another value was read back).
    #[error("{CPU_LATENCY_DEVICE} reads {0} us after the 0 us request (the kernel did not take it)")]
    LatencyNotTaken(i32),
    /// The cores this process may run on could not be read.
    #[error("cannot read the cores this process may run on ({0})")]
    Affinity(std::io::Error),
    /// A spinning thread could not be started, pinned or put under `SCHED_IDLE`.
    #[error("cannot start the spinning thread of core {core}: {cause}")]
    Spinner {
        /// The core.
        core: usize,
        /// The OS error.
        cause: std::io::Error,
    },
}

/// What keeping the cores awake cost, when it ended.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct AwakeReport {
    /// "off", "idle-poll" or "spin".
    pub method: String,
    /// The cores kept awake (every core for `idle-poll`, the pinned ones for `spin`).
    pub cores: Vec<usize>,
    /// `spin`: the CPU time the spinning threads took, s (time no stage wanted).
    pub spin_cpu_s: f64,
    /// Why the method asked for could not be held (the run went on without).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub refused: Option<String>,
}

impl AwakeReport {
    /// The report of a method that could not be held.
    pub fn refused(method: KeepAwake, error: &KeepAwakeError) -> Self {
        Self { method: method.name().into(), refused: Some(error.to_string()), ..Self::default() }
    }
}

/// Keeps the cores awake until released or dropped.
#[derive(Debug)]
pub struct AwakeCores {
    method: KeepAwake,
    cores: Vec<usize>,
    hold: Hold,
}

#[derive(Debug)]
enum Hold {
    Nothing,
    /// The request lasts while the file is open.
    LatencyRequest(#[allow(dead_code)] File),
    Spinners {
        stop: Arc<AtomicBool>,
        threads: Vec<JoinHandle<Duration>>,
        tids: Vec<i32>,
    },
}

impl AwakeCores {
    /// Starts keeping the cores awake by `method` (`Off` holds nothing).
    pub fn hold(method: KeepAwake) -> Result<Self, KeepAwakeError> {
        let (cores, hold) = match method {
            KeepAwake::Off => (Vec::new(), Hold::Nothing),
            KeepAwake::IdlePoll => (online_cores()?, Hold::LatencyRequest(request_zero_latency()?)),
            KeepAwake::Spin => {
                let cores = allowed_cores()?;
                (cores.clone(), start_spinners(&cores)?)
            }
        };
        Ok(Self { method, cores, hold })
    }

    /// The method in force.
    pub fn method(&self) -> KeepAwake {
        self.method
    }

    /// The cores kept awake.
    pub fn cores(&self) -> &[usize] {
        &self.cores
    }

    /// `spin`: the kernel thread ids of the spinning threads, one per core, in the
    /// order of [`cores`](Self::cores).
    pub fn spinner_tids(&self) -> &[i32] {
        match &self.hold {
            Hold::Spinners { tids, .. } => tids,
            _ => &[],
        }
    }

    /// Stops keeping the cores awake and says what it cost.
    pub fn release(mut self) -> AwakeReport {
        let spin = self.stop();
        AwakeReport {
            method: self.method.name().into(),
            cores: self.cores.clone(),
            spin_cpu_s: spin.as_secs_f64(),
            refused: None,
        }
    }

    fn stop(&mut self) -> Duration {
        match std::mem::replace(&mut self.hold, Hold::Nothing) {
            Hold::Nothing => Duration::ZERO,
            Hold::LatencyRequest(file) => {
                drop(file);
                Duration::ZERO
            }
            Hold::Spinners { stop, threads, .. } => {
                stop.store(true, Ordering::Relaxed);
                threads.into_iter().filter_map(|t| t.join().ok()).sum()
            }
        }
    }
}

impl Drop for AwakeCores {
    fn drop(&mut self) {
        self.stop();
    }
}

/// The wake-up latency the kernel now honours for every core, µs (the smallest
/// request held; a large default when none is).
pub fn current_latency_request() -> Result<i32, std::io::Error> {
    let mut value = [0u8; 4];
    File::open(CPU_LATENCY_DEVICE)?.read_exact(&mut value)?;
    Ok(i32::from_ne_bytes(value))
}

fn request_zero_latency() -> Result<File, KeepAwakeError> {
    let cause = |cause| KeepAwakeError::LatencyRequest { cause };
    let mut file = File::options().read(true).write(true).open(CPU_LATENCY_DEVICE).map_err(cause)?;
    // The device takes the request as a binary 32-bit integer, µs.
    file.write_all(&0i32.to_ne_bytes()).map_err(cause)?;
    match current_latency_request() {
        Ok(0) => Ok(file),
        Ok(other) => Err(KeepAwakeError::LatencyNotTaken(other)),
        Err(e) => Err(cause(e)),
    }
}

fn online_cores() -> Result<Vec<usize>, KeepAwakeError> {
    // SAFETY: sysconf only reads a system value.
    let n = unsafe { libc::sysconf(libc::_SC_NPROCESSORS_ONLN) };
    if n < 1 {
        return Err(KeepAwakeError::Affinity(std::io::Error::last_os_error()));
    }
    Ok((0..n as usize).collect())
}

/// The cores the calling thread may run on.
fn allowed_cores() -> Result<Vec<usize>, KeepAwakeError> {
    // SAFETY: a zeroed cpu_set_t is an empty set; sched_getaffinity fills it.
    let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
    let rc = unsafe { libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) };
    if rc != 0 {
        return Err(KeepAwakeError::Affinity(std::io::Error::last_os_error()));
    }
    // SAFETY: CPU_ISSET reads the set for an index below CPU_SETSIZE.
    Ok((0..libc::CPU_SETSIZE as usize).filter(|&c| unsafe { libc::CPU_ISSET(c, &set) }).collect())
}

/// Pins the calling thread to `core` and puts it under `SCHED_IDLE`; returns its tid.
fn become_spinner(core: usize) -> Result<i32, std::io::Error> {
    // SAFETY: the set is built on the stack and only read by the kernel; with pid 0
    // both calls change the calling thread only.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(core, &mut set);
        if libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) != 0 {
            return Err(std::io::Error::last_os_error());
        }
        let param = libc::sched_param { sched_priority: 0 };
        if libc::sched_setscheduler(0, libc::SCHED_IDLE, &param) != 0 {
            return Err(std::io::Error::last_os_error());
        }
        Ok(libc::gettid())
    }
}

fn thread_cpu_time() -> Duration {
    let mut t = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes `t`.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
    Duration::new(t.tv_sec.max(0) as u64, t.tv_nsec.clamp(0, 999_999_999) as u32)
}

fn start_spinners(cores: &[usize]) -> Result<Hold, KeepAwakeError> {
    let stop = Arc::new(AtomicBool::new(false));
    let mut threads = Vec::new();
    let mut tids = Vec::new();
    let mut failure = None;
    for &core in cores {
        let (ready, started) = mpsc::channel();
        let flag = Arc::clone(&stop);
        let spawned = std::thread::Builder::new().name(format!("keep-awake-{core}")).spawn(move || {
            let set_up = become_spinner(core);
            let ok = set_up.is_ok();
            let _ = ready.send(set_up);
            if !ok {
                return Duration::ZERO;
            }
            // A plain load, no `spin_loop` hint: on a virtual machine a loop of PAUSE
            // instructions may make the host deschedule the vCPU (pause-loop exiting),
            // the very thing this thread is here to prevent.
            while !flag.load(Ordering::Relaxed) {}
            thread_cpu_time()
        });
        let outcome = match spawned {
            Ok(handle) => {
                threads.push(handle);
                started.recv().unwrap_or_else(|_| Err(std::io::Error::other("the thread ended before it started")))
            }
            Err(e) => Err(e),
        };
        match outcome {
            Ok(tid) => tids.push(tid),
            Err(cause) => {
                failure = Some(KeepAwakeError::Spinner { core, cause });
                break;
            }
        }
    }
    if let Some(e) = failure {
        stop.store(true, Ordering::Relaxed);
        for t in threads {
            let _ = t.join();
        }
        return Err(e);
    }
    Ok(Hold::Spinners { stop, threads, tids })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `/proc/self/task/<tid>/stat`: (policy, last core) of a thread.
    fn policy_and_core(tid: i32) -> (u32, usize) {
        let stat = std::fs::read_to_string(format!("/proc/self/task/{tid}/stat")).unwrap();
        // The fields after the command name, which is in parentheses: field 3 is the
        // state, so field n is at index n - 3; 39 is the last core, 41 the policy.
        let rest: Vec<&str> = stat[stat.rfind(')').unwrap() + 2..].split(' ').collect();
        (rest[41 - 3].parse().unwrap(), rest[39 - 3].parse().unwrap())
    }

    #[test]
    fn spin_pins_one_idle_policy_thread_to_each_allowed_core_and_stops_them() {
        let awake = AwakeCores::hold(KeepAwake::Spin).unwrap();
        let cores = allowed_cores().unwrap();
        assert_eq!(awake.cores(), cores.as_slice());
        assert_eq!(awake.spinner_tids().len(), cores.len());
        std::thread::sleep(Duration::from_millis(200));
        for (&tid, &core) in awake.spinner_tids().iter().zip(awake.cores()) {
            let (policy, last_core) = policy_and_core(tid);
            assert_eq!(policy, libc::SCHED_IDLE as u32, "thread {tid} is not SCHED_IDLE");
            assert_eq!(last_core, core, "thread {tid} ran off its core");
        }
        let tids = awake.spinner_tids().to_vec();
        let report = awake.release();
        assert_eq!(report.method, "spin");
        assert!(report.spin_cpu_s > 0.0, "the spinners took no CPU time: {report:?}");
        for tid in tids {
            assert!(!std::path::Path::new(&format!("/proc/self/task/{tid}")).exists(), "thread {tid} still runs");
        }
    }

    /// Whether this process may hold a wake-up latency request: the device opens for
    /// writing (root, or a granted device), decided before the method under test runs.
    fn may_request_latency() -> bool {
        std::fs::OpenOptions::new().write(true).open(CPU_LATENCY_DEVICE).is_ok()
    }

    #[test]
    fn idle_poll_holds_a_zero_latency_request_where_allowed_and_says_why_not_elsewhere() {
        let allowed = may_request_latency();
        match AwakeCores::hold(KeepAwake::IdlePoll) {
            Ok(_) if !allowed => panic!("idle-poll held a request although {CPU_LATENCY_DEVICE} is not writable"),
            Err(e) if allowed => panic!("{CPU_LATENCY_DEVICE} is writable, yet idle-poll was refused: {e}"),
            Ok(awake) => {
                assert_eq!(current_latency_request().unwrap(), 0);
                assert!(!awake.cores().is_empty());
                let report = awake.release();
                assert_eq!((report.method.as_str(), report.spin_cpu_s), ("idle-poll", 0.0));
                // The request is gone with the file (unless another process holds one).
                let after = current_latency_request().unwrap();
                assert!(after > 0, "{CPU_LATENCY_DEVICE} still reads {after} us after the release");
            }
            Err(e @ KeepAwakeError::LatencyRequest { .. }) => {
                assert!(e.to_string().contains(CPU_LATENCY_DEVICE), "{e}");
            }
            Err(e) => panic!("unexpected: {e}"),
        }
    }

    #[test]
    fn off_holds_nothing() {
        let awake = AwakeCores::hold(KeepAwake::Off).unwrap();
        assert!(awake.cores().is_empty() && awake.spinner_tids().is_empty());
        assert_eq!(awake.release(), AwakeReport { method: "off".into(), ..Default::default() });
    }

    #[test]
    fn methods_read_as_in_a_constellation_file() {
        #[derive(Deserialize)]
        struct File {
            keep: KeepAwake,
        }
        for method in [KeepAwake::Off, KeepAwake::IdlePoll, KeepAwake::Spin] {
            let f: File = toml::from_str(&format!("keep = \"{}\"", method.name())).unwrap();
            assert_eq!(f.keep, method);
        }
        assert!(toml::from_str::<File>("keep = \"always\"").is_err());
    }
}
