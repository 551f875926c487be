//! # herding-bridge
//!
//! Robots on other hosts. A constellation with `[[host]]` entries (see
//! `herding_services::hosts`) runs one `herd run --host NAME` per host; each host's
//! supervisor starts the stages placed there and a `bridge` process, which carries the
//! constellation's topics between that host's shared memory and Zenoh:
//!
//! ```text
//! host base:   plant, sensing, controller, monitor  <-iceoryx2->  bridge
//!                                                                   |  Zenoh: <key>/to/<host>/<topic>
//! host robots: defender-0 .. defender-N-1           <-iceoryx2->  bridge
//! ```
//!
//! On each host the bridge stands in for the stages of the other hosts: it subscribes
//! to what they read and publishes what they write, with the writer's header (step,
//! source, publish time). The stages stay as they are; they do not know which of their
//! peers is remote.
//!
//! - [`link`]: the Zenoh session of a host: its endpoints, no multicast scouting, and
//!   the team's user/password authentication (a peer without them is refused);
//! - [`keys`]: the key expressions of a constellation;
//! - [`lane`]: one topic across the link, both ways;
//! - [`process`]: the bridge process's life (start-up handshake, forwarding, the end);
//! - [`probe`]: what an outside peer can read from, and put into, a constellation's link.

pub mod keys;
pub mod lane;
pub mod link;
pub mod probe;
pub mod process;

pub use herding_services::hosts::BridgeSummary;
