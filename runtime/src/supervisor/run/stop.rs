//! The end of a supervised run: stop the children, clean up, report.

use std::time::Duration;

use super::{Phase, Process, Supervisor};
use crate::clock::MonotonicTime;
use crate::shutdown;
use crate::supervisor::cleanup::{self, RunFootprint};
use crate::supervisor::{ChildReport, SupervisorReport, SupervisorStatus};

impl Supervisor {
    /// Stops every child (SIGTERM, grace period, SIGKILL), removes the dead
    /// nodes' resources and the run's remaining files, and reports.
    pub fn shutdown(mut self) -> SupervisorReport {
        // (`Drop` then finds no child left to kill.)
        self.footprint.merge(&RunFootprint::collect(&self.config.prefix));
        for slot in &self.slots {
            if let Some(p) = &slot.process {
                p.signal(libc::SIGTERM);
            }
        }
        let grace_end = MonotonicTime::now() + self.config.shutdown_grace;
        let mut stragglers = Vec::new();
        loop {
            for slot in &mut self.slots {
                if let Some(cause) = slot.process.as_mut().and_then(Process::try_reap) {
                    slot.process = None;
                    slot.phase = Phase::Finished(cause);
                }
            }
            let alive = self.slots.iter().any(|s| s.process.is_some());
            if !alive {
                break;
            }
            if grace_end.has_passed() {
                for slot in &mut self.slots {
                    if let Some(p) = &slot.process {
                        p.signal(libc::SIGKILL);
                        stragglers.push(slot.spec.name.clone());
                    }
                }
                for slot in &mut self.slots {
                    while let Some(p) = slot.process.as_mut() {
                        if let Some(cause) = p.try_reap() {
                            slot.process = None;
                            slot.phase = Phase::Finished(cause);
                        } else {
                            std::thread::sleep(Duration::from_millis(5));
                        }
                    }
                }
                break;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        for name in &stragglers {
            self.log(&format!("{name} ignored SIGTERM; killed"));
        }
        self.footprint.merge(&RunFootprint::collect(&self.config.prefix));
        self.absorb_cleanup(cleanup::remove_dead_nodes(Some(&self.config.prefix)));
        let status = if shutdown::termination_requested() { SupervisorStatus::Terminated } else { self.status.clone() };
        let children = self
            .slots
            .iter()
            .map(|s| ChildReport {
                name: s.spec.name.clone(),
                restarts: s.restarts,
                last_step: s.last_step,
                pid: s.pid,
                end: match s.phase {
                    Phase::Finished(c) | Phase::GaveUp(c) | Phase::WaitingForRestart { cause: c, .. } => Some(c),
                    _ => None,
                },
            })
            .collect();
        self.ports = None;
        let files_removed = self.footprint.remove_files();
        let files_left = self.footprint.files();
        SupervisorReport {
            status,
            last_step: self.run_step,
            restarts: std::mem::take(&mut self.restarts),
            children,
            fault_log: std::mem::take(&mut self.fault_log),
            dead_nodes_cleaned: std::mem::take(&mut self.cleaned),
            stragglers_killed: stragglers,
            files_removed,
            files_left,
            interrupted_leftovers_removed: std::mem::take(&mut self.interrupted_records),
        }
    }
}

impl Drop for Supervisor {
    fn drop(&mut self) {
        for slot in &mut self.slots {
            if let Some(mut process) = slot.process.take() {
                process.signal(libc::SIGKILL);
                while process.try_reap().is_none() {
                    std::thread::sleep(Duration::from_millis(2));
                }
            }
        }
    }
}
