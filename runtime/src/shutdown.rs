//! Termination requests (SIGINT, SIGTERM) seen by this process.
//!
//! iceoryx2 installs SIGINT/SIGTERM handlers that only record the signal; its
//! `Node::wait` and `WaitSet` report it as `TerminationRequest`. Reading the
//! recorded signal *consumes* it, so whichever part of the runtime sees it
//! first stores it here in a sticky, process-wide flag: every later caller of
//! [`termination_requested`] sees `true`, and loops end so that nodes drop
//! cleanly (their shared memory is then removed by iceoryx2 itself).

use std::sync::atomic::{AtomicBool, Ordering};

use iceoryx2_bb_posix::signal::SignalHandler;

static REQUESTED: AtomicBool = AtomicBool::new(false);

/// Whether SIGINT or SIGTERM has been received (or [`request_termination`]
/// called). Sticky: once `true`, it stays `true`.
///
/// The first call installs iceoryx2's signal handlers if nothing did yet.
pub fn termination_requested() -> bool {
    if REQUESTED.load(Ordering::Relaxed) {
        return true;
    }
    if SignalHandler::termination_requested() {
        REQUESTED.store(true, Ordering::Relaxed);
        return true;
    }
    false
}

/// Marks termination as requested, e.g. when an iceoryx2 wait returned
/// `TerminationRequest` (it consumed the signal). After an `Interrupt`
/// (some signal cut a wait short) call [`termination_requested`] instead.
pub fn request_termination() {
    REQUESTED.store(true, Ordering::Relaxed);
}

/// Installs the SIGINT/SIGTERM handlers now (idempotent). A process that
/// never waits on iceoryx2 would otherwise die the default way on SIGTERM and
/// leave stale shared memory behind.
pub fn install_handlers() {
    let _ = termination_requested();
}
