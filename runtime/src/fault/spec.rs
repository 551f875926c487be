//! Fault specifications as written in a constellation file, and the
//! validated plan a run consults step by step.
//!
//! ```toml
//! [[fault]]
//! packet_loss = { model = "gilbert-elliott", p = 0.1, r = 0.5, seed = 7 }
//! [[fault]]
//! kill = { process = "defender-3", step = 120 }
//! [[fault]]
//! delay = { process = "sensing", step = 40, delay_ms = 100 }
//! [[fault]]
//! sensor_dropout = { start_step = 200, end_step = 230 }
//! [[fault]]
//! broadcast_loss = { model = "bernoulli", p = 0.3, seed = 2 }
//! [[fault]]
//! link_delay = { min_steps = 0, max_steps = 2, seed = 4 }
//! ```

use std::time::Duration;

use serde::{Deserialize, Serialize};

use super::link_delay::LinkDelay;
use super::link_loss::{LinkLoss, LossModel, StepWindow};

/// One fault of a constellation file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum FaultSpec {
    /// Packet loss on the peer-to-peer links, decided at the receiver.
    PacketLoss(PacketLossSpec),
    /// SIGKILL a process when the run reaches a step.
    Kill(KillSpec),
    /// Stall a process for a while at a step.
    Delay(DelaySpec),
    /// No sensor data during a window of steps.
    SensorDropout(SensorDropoutSpec),
    /// Loss of the navigation broadcast, decided per defender (the keys of
    /// `packet_loss`); a defender that misses it predicts it from the last one it heard.
    BroadcastLoss(PacketLossSpec),
    /// Estimates that arrive steps late, a fixed delay per link.
    LinkDelay(LinkDelaySpec),
}

/// Which loss process.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LossModelKind {
    /// Independent losses with probability `p`.
    Bernoulli,
    /// Bursts: `p` = P(Good -> Bad), `r` = P(Bad -> Good).
    GilbertElliott,
}

/// `packet_loss = { model, p, r, loss_good, loss_bad, seed, start_step, end_step }`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PacketLossSpec {
    /// `"bernoulli"` or `"gilbert-elliott"`.
    pub model: LossModelKind,
    /// Bernoulli: the loss rate; Gilbert-Elliott: P(Good -> Bad) per step.
    pub p: f64,
    /// Gilbert-Elliott only: P(Bad -> Good) per step (required there).
    #[serde(default)]
    pub r: Option<f64>,
    /// Gilbert-Elliott only: loss probability in Good (default 0).
    #[serde(default)]
    pub loss_good: Option<f64>,
    /// Gilbert-Elliott only: loss probability in Bad (default 1).
    #[serde(default)]
    pub loss_bad: Option<f64>,
    /// Base seed; each link derives its own stream from it (default 0).
    #[serde(default)]
    pub seed: u64,
    /// First step with losses (default 0).
    #[serde(default)]
    pub start_step: u64,
    /// First step without losses again (default: none).
    #[serde(default)]
    pub end_step: Option<u64>,
}

/// `kill = { process, step }`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KillSpec {
    /// Process name, e.g. `"defender-3"`.
    pub process: String,
    /// Step at which it is killed.
    pub step: u64,
}

/// `delay = { process, step, delay_ms }`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DelaySpec {
    /// Process name.
    pub process: String,
    /// Step during which it stalls.
    pub step: u64,
    /// Stall in milliseconds.
    pub delay_ms: u64,
}

/// `link_delay = { min_steps, max_steps, seed }`: each directed link between defenders
/// delivers its estimates a fixed number of steps late, drawn per link from
/// `[min_steps, max_steps]` (equal bounds: every link alike).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkDelaySpec {
    /// The shortest delay of a link, steps (default 0).
    #[serde(default)]
    pub min_steps: u32,
    /// The longest delay of a link, steps.
    pub max_steps: u32,
    /// Seed of each link's draw (default 0).
    #[serde(default)]
    pub seed: u64,
}

/// The longest link delay accepted, steps (10 s at 15 Hz).
pub const MAX_LINK_DELAY_STEPS: u32 = 150;

/// `sensor_dropout = { start_step, end_step }`: steps [start, end).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorDropoutSpec {
    /// First step without sensor data.
    pub start_step: u64,
    /// First step with sensor data again.
    pub end_step: u64,
}

/// Why a fault list is not acceptable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FaultSpecError {
    /// A probability lies outside [0, 1] or is not finite.
    #[error("{what} `{field}` = {value}: must be a probability in [0, 1]")]
    NotAProbability {
        /// Which fault (`packet_loss`, `broadcast_loss`).
        what: &'static str,
        /// The key.
        field: &'static str,
        /// The value.
        value: f64,
    },
    /// Gilbert-Elliott needs `r`.
    #[error("{0} with model gilbert-elliott needs `r` (P(Bad -> Good))")]
    MissingR(&'static str),
    /// `r`, `loss_good` or `loss_bad` given for Bernoulli.
    #[error("{what} with model bernoulli takes only `p`, but `{key}` is given")]
    NotForBernoulli {
        /// Which fault.
        what: &'static str,
        /// The key that does not belong.
        key: &'static str,
    },
    /// More than one entry of a fault that a run can have once.
    #[error("at most one {what} fault, but {count} are given")]
    SeveralOf {
        /// Which fault (`packet_loss`, `broadcast_loss`, `link_delay`).
        what: &'static str,
        /// How many.
        count: usize,
    },
    /// A link delay whose bounds are out of order or too long.
    #[error("link_delay: min_steps {min} and max_steps {max} must satisfy min_steps <= max_steps <= {limit}")]
    BadLinkDelay {
        /// min_steps.
        min: u32,
        /// max_steps.
        max: u32,
        /// The longest accepted.
        limit: u32,
    },
    /// A sensor dropout from step 0: before its first measurement the navigation system
    /// has no estimate to predict from.
    #[error(
        "sensor_dropout from step 0: the navigation system needs one measurement to predict from, so start_step must be 1 or later"
    )]
    DropoutAtStart,
    /// A window ends before it starts.
    #[error("{what}: end step {end} is before start step {start}")]
    EmptyWindow {
        /// Which fault.
        what: &'static str,
        /// Start step.
        start: u64,
        /// End step.
        end: u64,
    },
}

impl PacketLossSpec {
    /// Bernoulli loss with probability `p` at every step, seeded by `seed`.
    pub fn bernoulli(p: f64, seed: u64) -> Self {
        Self {
            model: LossModelKind::Bernoulli,
            p,
            r: None,
            loss_good: None,
            loss_bad: None,
            seed,
            start_step: 0,
            end_step: None,
        }
    }

    /// The validated loss model, seed and window; `what` names the fault in errors.
    pub fn to_link_loss(&self, what: &'static str) -> Result<LinkLoss, FaultSpecError> {
        let probability = |field: &'static str, value: f64| {
            if value.is_finite() && (0.0..=1.0).contains(&value) {
                Ok(value)
            } else {
                Err(FaultSpecError::NotAProbability { what, field, value })
            }
        };
        let model = match self.model {
            LossModelKind::Bernoulli => {
                for (key, v) in [("r", self.r), ("loss_good", self.loss_good), ("loss_bad", self.loss_bad)] {
                    if v.is_some() {
                        return Err(FaultSpecError::NotForBernoulli { what, key });
                    }
                }
                LossModel::Bernoulli { rate: probability("p", self.p)? }
            }
            LossModelKind::GilbertElliott => LossModel::GilbertElliott {
                good_to_bad: probability("p", self.p)?,
                bad_to_good: probability("r", self.r.ok_or(FaultSpecError::MissingR(what))?)?,
                loss_in_good: probability("loss_good", self.loss_good.unwrap_or(0.0))?,
                loss_in_bad: probability("loss_bad", self.loss_bad.unwrap_or(1.0))?,
            },
        };
        if let Some(end) = self.end_step.filter(|end| *end < self.start_step) {
            return Err(FaultSpecError::EmptyWindow { what, start: self.start_step, end });
        }
        Ok(LinkLoss::new(model, self.seed, StepWindow { start: self.start_step, end: self.end_step }))
    }
}

/// The validated faults of one run, asked step by step.
#[derive(Debug, Clone)]
pub struct FaultPlan {
    link_loss: LinkLoss,
    broadcast_loss: LinkLoss,
    link_delay: LinkDelay,
    kills: Vec<KillSpec>,
    delays: Vec<DelaySpec>,
    dropouts: Vec<SensorDropoutSpec>,
}

impl Default for FaultPlan {
    fn default() -> Self {
        Self {
            link_loss: LinkLoss::lossless(),
            broadcast_loss: LinkLoss::lossless(),
            link_delay: LinkDelay::NONE,
            kills: vec![],
            delays: vec![],
            dropouts: vec![],
        }
    }
}

impl FaultPlan {
    /// Validates `specs` (at most one packet_loss, broadcast_loss, link_delay and
    /// sensor_dropout; probabilities in [0, 1]; windows not empty; a dropout from step 1
    /// on; link delays in order and at most [`MAX_LINK_DELAY_STEPS`]).
    pub fn new(specs: &[FaultSpec]) -> Result<Self, FaultSpecError> {
        let once = |what: &'static str, count: usize| {
            if count > 1 { Err(FaultSpecError::SeveralOf { what, count }) } else { Ok(()) }
        };
        let count = |pick: fn(&FaultSpec) -> bool| specs.iter().filter(|s| pick(s)).count();
        once("packet_loss", count(|s| matches!(s, FaultSpec::PacketLoss(_))))?;
        once("broadcast_loss", count(|s| matches!(s, FaultSpec::BroadcastLoss(_))))?;
        once("link_delay", count(|s| matches!(s, FaultSpec::LinkDelay(_))))?;
        let mut plan = FaultPlan::default();
        for spec in specs {
            match spec {
                FaultSpec::PacketLoss(loss) => plan.link_loss = loss.to_link_loss("packet_loss")?,
                FaultSpec::BroadcastLoss(loss) => plan.broadcast_loss = loss.to_link_loss("broadcast_loss")?,
                FaultSpec::LinkDelay(d) => {
                    if d.min_steps > d.max_steps || d.max_steps > MAX_LINK_DELAY_STEPS {
                        return Err(FaultSpecError::BadLinkDelay {
                            min: d.min_steps,
                            max: d.max_steps,
                            limit: MAX_LINK_DELAY_STEPS,
                        });
                    }
                    plan.link_delay = LinkDelay { min_steps: d.min_steps, max_steps: d.max_steps, seed: d.seed };
                }
                FaultSpec::Kill(k) => plan.kills.push(k.clone()),
                FaultSpec::Delay(d) => plan.delays.push(d.clone()),
                FaultSpec::SensorDropout(s) => {
                    if s.end_step < s.start_step {
                        return Err(FaultSpecError::EmptyWindow {
                            what: "sensor_dropout",
                            start: s.start_step,
                            end: s.end_step,
                        });
                    }
                    if s.start_step == 0 {
                        return Err(FaultSpecError::DropoutAtStart);
                    }
                    plan.dropouts.push(s.clone());
                }
            }
        }
        once("sensor_dropout", plan.dropouts.len())?;
        Ok(plan)
    }

    /// The packet-loss model (lossless when none is configured). Clone it
    /// into every receiver: decisions do not depend on who asks.
    pub fn link_loss(&self) -> &LinkLoss {
        &self.link_loss
    }

    /// The navigation broadcast's loss, decided on the link ([`BROADCAST_SENDER`], i)
    /// for defender i (lossless when none is configured).
    ///
    /// [`BROADCAST_SENDER`]: super::link_loss::BROADCAST_SENDER
    pub fn broadcast_loss(&self) -> &LinkLoss {
        &self.broadcast_loss
    }

    /// Each link's delay (none when no link_delay is configured).
    pub fn link_delay(&self) -> LinkDelay {
        self.link_delay
    }

    /// The processes to kill at exactly `step`.
    pub fn kills_at(&self, step: u64) -> impl Iterator<Item = &str> {
        self.kills.iter().filter(move |k| k.step == step).map(|k| k.process.as_str())
    }

    /// All kill faults.
    pub fn kills(&self) -> &[KillSpec] {
        &self.kills
    }

    /// How long `process` must stall at `step` (summed when several apply).
    pub fn delay_at(&self, process: &str, step: u64) -> Option<Duration> {
        let ms: u64 = self.delays.iter().filter(|d| d.step == step && d.process == process).map(|d| d.delay_ms).sum();
        (ms > 0).then(|| Duration::from_millis(ms))
    }

    /// Whether sensor data is withheld at `step`.
    pub fn sensor_dropout(&self, step: u64) -> bool {
        self.dropouts.iter().any(|s| (s.start_step..s.end_step).contains(&step))
    }

    /// The steps at which `process` is to be killed, in order.
    pub fn kill_steps_of(&self, process: &str) -> Vec<u64> {
        let mut steps: Vec<u64> = self.kills.iter().filter(|k| k.process == process).map(|k| k.step).collect();
        steps.sort_unstable();
        steps
    }

    /// Every process a kill or a delay names, with the fault's kind ("kill", "delay"),
    /// for the caller to check against the processes that exist.
    pub fn named_processes(&self) -> impl Iterator<Item = (&'static str, &str)> {
        let kills = self.kills.iter().map(|k| ("kill", k.process.as_str()));
        kills.chain(self.delays.iter().map(|d| ("delay", d.process.as_str())))
    }

    /// The longest injected delay, ms (0 without delays).
    pub fn longest_delay_ms(&self) -> u64 {
        self.delays.iter().map(|d| d.delay_ms).max().unwrap_or(0)
    }

    /// The sensor dropout's steps `[start, end)`, if there is one.
    pub fn sensor_dropout_window(&self) -> Option<(u64, u64)> {
        self.dropouts.first().map(|s| (s.start_step, s.end_step))
    }
}
