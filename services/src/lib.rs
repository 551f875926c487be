//! # herding-services
//!
//! The constellation's processes, each a thin loop around the pure stages of
//! `herding::world::stages`, and the fixed-size messages they exchange:
//!
//! ```text
//! plant --WorldState(k)--> sensing --Observation(k)--> defender i (x N)
//! defender i --Estimate_i(k)--> defenders within r_com (negotiation)
//! defender i --Decision_i(k)--> controller --Command(k)--> plant
//! plant --StepReport(k)--> monitor (which also listens to every other topic)
//! ```
//!
//! With `timing.estimate_exchange = "relay"` the estimates go through one more
//! process, the shared medium: `defender i --Estimate_i(k)--> exchange
//! --EstimateBatch(k)--> defenders`, 2N deliveries a step instead of N² (for large teams,
//! where the direct exchange's N² deliveries and wake-ups fill the cores).
//!
//! Start-up: every process opens its topics, waits until every process of the
//! constellation has opened its own, connects its ports to all their peers (iceoryx2
//! would otherwise map the peers' shared memory in the first step), and reports ready;
//! a defender first makes one throwaway decision and negotiation ([`stage::defender::warm_up`]).
//! The plant, which paces the run, begins step 0 only when the supervisor's start
//! signal says every process is ready. (Without this, the first 15 Hz step of a 50 + 20
//! constellation with locked memory took 172 ms.)
//!
//! - [`constellation`]: the constellation file and the mission every process derives from it;
//! - [`ports`]: topic names and QoS; [`messages`]: the `#[repr(C)]` payloads;
//! - [`stage`]: one module per process with its loop (the binaries only call them);
//! - [`process`]: the setup every process shares; [`stats`]: what each one counted;
//! - [`trajectory`]: the exact trajectory CSV; [`links`]: lossy links for the in-process World;
//! - [`record`]: the messages as recorded (MCAP channels, JSON schemas) and [`scene`], the
//!   Foxglove scene of a step, written by the observer process (`[observe]`: the flight
//!   recorder and the live view); [`replay`]: a recording's decisions re-run;
//! - [`hosts`]: a constellation spread over several hosts (`[[host]]`), which stage runs
//!   where and what the Zenoh bridge of a host (crate `herding-bridge`) stands in for.

pub mod constellation;
pub mod hosts;
pub mod launch;
pub mod links;
pub mod messages;
pub mod ports;
pub mod process;
pub mod record;
pub mod replay;
pub mod scene;
pub mod stage;
pub mod stats;
pub mod summary;
pub mod trajectory;
