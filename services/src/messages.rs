//! The constellation's messages: `#[repr(C)]` plain data with fixed capacities
//! (64 defenders, 32 attackers) so that they travel zero-copy over iceoryx2, and
//! their conversions to and from the `herding` types. Every conversion back checks
//! counts against the capacities and that every number is finite.

use herding::dynamics::Robot;
use herding::formation::{Formation, FormationRate};
use herding::math::{Vec2, vec2};
use herding::negotiation::EstimateMessage;
use herding::scenario::{MAX_ATTACKERS, MAX_DEFENDERS};
use herding::sensing::SwarmEstimate;
use herding::world::{Observation, Phase, PhaseTracker};
use herding_runtime::ZeroCopySend;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// A message that could not be turned back into model values.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum MessageError {
    /// A number in the message is NaN or infinite.
    #[error("{message}: `{field}` is not finite ({value})")]
    NotFinite {
        /// The message type, e.g. "WorldState".
        message: &'static str,
        /// The field that holds the number.
        field: &'static str,
        /// The first non-finite number found.
        value: f64,
    },
    /// A count or index in the message is larger than the fixed capacity allows.
    #[error("{message}: `{field}` = {value} exceeds the capacity {capacity}")]
    OverCapacity {
        /// The message type, e.g. "Command".
        message: &'static str,
        /// The count or index field.
        field: &'static str,
        /// Its value.
        value: usize,
        /// The largest value allowed.
        capacity: usize,
    },
}

fn finite(message: &'static str, field: &'static str, values: &[f64]) -> Result<(), MessageError> {
    match values.iter().find(|v| !v.is_finite()) {
        Some(&value) => Err(MessageError::NotFinite { message, field, value }),
        None => Ok(()),
    }
}

fn within(message: &'static str, field: &'static str, value: u32, capacity: usize) -> Result<usize, MessageError> {
    let value = value as usize;
    if value > capacity { Err(MessageError::OverCapacity { message, field, value, capacity }) } else { Ok(value) }
}

/// Position and velocity of one robot.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[type_name("herd::RobotState")]
pub struct RobotState {
    /// (x, y), m.
    pub position: [f64; 2],
    /// (vx, vy), m/s.
    pub velocity: [f64; 2],
}

impl RobotState {
    /// The state of `r`.
    pub fn from_robot(r: &Robot) -> Self {
        Self { position: [r.position.x, r.position.y], velocity: [r.velocity.x, r.velocity.y] }
    }

    /// The robot back, unchecked (the message conversions check finiteness).
    pub fn to_robot(&self) -> Robot {
        Robot { position: vec2(self.position[0], self.position[1]), velocity: vec2(self.velocity[0], self.velocity[1]) }
    }

    fn values(&self) -> [f64; 4] {
        [self.position[0], self.position[1], self.velocity[0], self.velocity[1]]
    }
}

fn pack<const C: usize>(robots: &[Robot]) -> [RobotState; C] {
    let mut out = [RobotState::default(); C];
    for (slot, r) in out.iter_mut().zip(robots) {
        *slot = RobotState::from_robot(r);
    }
    out
}

fn unpack(message: &'static str, field: &'static str, states: &[RobotState]) -> Result<Vec<Robot>, MessageError> {
    states.iter().map(|s| finite(message, field, &s.values()).map(|_| s.to_robot())).collect()
}

/// Mission status carried by the world state.
pub mod status {
    /// The mission goes on.
    pub const RUNNING: u32 = 0;
    /// Surrounded and the swarm centre inside the safe area (success).
    pub const DELIVERED: u32 = 1;
    /// An attacker reached the protected area (failure).
    pub const BREACH: u32 = 2;
    /// The defending-phase limit T_def or the mission limit T_max passed.
    pub const TIMEOUT: u32 = 3;
    /// The run stopped at its `--steps` limit before the mission ended.
    pub const STEP_LIMIT: u32 = 4;
    /// The run was stopped (SIGINT/SIGTERM or a fatal error in the plant).
    pub const STOPPED: u32 = 5;

    /// Whether the mission is over (every stage winds down on such a message).
    pub fn is_terminal(status: u32) -> bool {
        status != RUNNING
    }

    /// The name used in summaries.
    pub fn name(status: u32) -> &'static str {
        match status {
            RUNNING => "running",
            DELIVERED => "delivered",
            BREACH => "breach",
            TIMEOUT => "timeout",
            STEP_LIMIT => "step-limit",
            _ => "stopped",
        }
    }

    /// The status of a mission outcome.
    pub fn of_outcome(outcome: herding::Outcome) -> u32 {
        match outcome {
            herding::Outcome::Delivered => DELIVERED,
            herding::Outcome::Breach => BREACH,
            herding::Outcome::Timeout => TIMEOUT,
            // Constellations never end on surround (training only); count it as delivered-like stop.
            herding::Outcome::Surrounded => STOPPED,
        }
    }
}

/// WorldState(k): the true state the plant publishes.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("herd::WorldState")]
pub struct WorldStateMsg {
    /// N: how many entries of `defenders` are valid.
    pub defender_count: u32,
    /// M: how many entries of `attackers` are valid.
    pub attacker_count: u32,
    /// One of [`status`].
    pub status: u32,
    /// Padding to 8-byte alignment (0).
    pub _pad: u32,
    /// True defender states, the first `defender_count` valid.
    pub defenders: [RobotState; MAX_DEFENDERS],
    /// True attacker states, the first `attacker_count` valid.
    pub attackers: [RobotState; MAX_ATTACKERS],
}

impl WorldStateMsg {
    /// The world state of `defenders` and `attackers` with `status`.
    pub fn new(defenders: &[Robot], attackers: &[Robot], status: u32) -> Self {
        Self {
            defender_count: defenders.len() as u32,
            attacker_count: attackers.len() as u32,
            status,
            _pad: 0,
            defenders: pack(defenders),
            attackers: pack(attackers),
        }
    }

    /// (defenders, attackers), checked.
    pub fn robots(&self) -> Result<(Vec<Robot>, Vec<Robot>), MessageError> {
        let n = within("WorldState", "defender_count", self.defender_count, MAX_DEFENDERS)?;
        let m = within("WorldState", "attacker_count", self.attacker_count, MAX_ATTACKERS)?;
        Ok((
            unpack("WorldState", "defenders", &self.defenders[..n])?,
            unpack("WorldState", "attackers", &self.attackers[..m])?,
        ))
    }
}

/// Observation(k): what the navigation system broadcasts.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("herd::Observation")]
pub struct ObservationMsg {
    /// k, the step observed.
    pub step: u32,
    /// N: how many entries of `defenders` are valid.
    pub defender_count: u32,
    /// M: how many entries of `estimates` are valid.
    pub attacker_count: u32,
    /// 1 when the "surrounded" flag (from the estimates) is raised, else 0.
    pub surrounded: u32,
    /// [`Phase::code`].
    pub phase: u32,
    /// The phase tracker's defending steps after this step (the plant's timeout check).
    pub defending_steps: u32,
    /// The phase tracker's reopen count after this step.
    pub reopen_count: u32,
    /// One of [`status`]: a terminal status tells the defenders to wind down.
    pub status: u32,
    /// Exact defender states, the first `defender_count` valid.
    pub defenders: [RobotState; MAX_DEFENDERS],
    /// Estimated attacker states, the first `attacker_count` valid.
    pub estimates: [RobotState; MAX_ATTACKERS],
    /// c_att: mean estimated attacker position, m.
    pub swarm_centre: [f64; 2],
    /// v_att: mean estimated attacker velocity, m/s.
    pub swarm_velocity: [f64; 2],
    /// r_att: estimated swarm radius, m.
    pub swarm_radius: f64,
}

impl ObservationMsg {
    /// The message of `o`, status running and the tracker's counters 0 (see [`Self::with_tracker`]).
    pub fn from_observation(o: &Observation) -> Self {
        Self {
            step: o.step,
            defender_count: o.defenders.len() as u32,
            attacker_count: o.swarm.attackers.len() as u32,
            surrounded: o.surrounded as u32,
            phase: o.phase.code() as u32,
            defending_steps: 0,
            reopen_count: 0,
            status: status::RUNNING,
            defenders: pack(&o.defenders),
            estimates: pack(&o.swarm.attackers),
            swarm_centre: [o.swarm.centre.x, o.swarm.centre.y],
            swarm_velocity: [o.swarm.velocity.x, o.swarm.velocity.y],
            swarm_radius: o.swarm.radius,
        }
    }

    /// The observation with the tracker's counters (what the plant needs for the outcome).
    pub fn with_tracker(mut self, tracker: &PhaseTracker) -> Self {
        self.defending_steps = tracker.defending_steps;
        self.reopen_count = tracker.reopen_count;
        self
    }

    /// An empty observation carrying only a terminal `status` (the end of the mission).
    pub fn terminal(step: u32, status: u32) -> Self {
        let mut m = Self::from_observation(&Observation {
            step,
            defenders: vec![],
            swarm: SwarmEstimate::default(),
            surrounded: false,
            phase: Phase::Defending,
        });
        m.status = status;
        m
    }

    /// The observation back, checked (counts within the capacities, every number finite).
    pub fn to_observation(&self) -> Result<Observation, MessageError> {
        let n = within("Observation", "defender_count", self.defender_count, MAX_DEFENDERS)?;
        let m = within("Observation", "attacker_count", self.attacker_count, MAX_ATTACKERS)?;
        let swarm_values = [
            self.swarm_centre[0],
            self.swarm_centre[1],
            self.swarm_velocity[0],
            self.swarm_velocity[1],
            self.swarm_radius,
        ];
        finite("Observation", "swarm", &swarm_values)?;
        Ok(Observation {
            step: self.step,
            defenders: unpack("Observation", "defenders", &self.defenders[..n])?,
            swarm: SwarmEstimate {
                attackers: unpack("Observation", "estimates", &self.estimates[..m])?,
                centre: vec2(self.swarm_centre[0], self.swarm_centre[1]),
                velocity: vec2(self.swarm_velocity[0], self.swarm_velocity[1]),
                radius: self.swarm_radius,
            },
            surrounded: self.surrounded != 0,
            phase: if self.phase == 0 { Phase::Defending } else { Phase::Guiding },
        })
    }
}

/// StepReport(k): what the plant reports after step k (for the monitor and the run's end).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[type_name("herd::StepReport")]
pub struct StepReportMsg {
    /// One of [`status`] after this step.
    pub status: u32,
    /// 1 when the command of this step missed its deadline and the last one was held.
    pub command_held: u32,
    /// CLOCK_MONOTONIC publish time of WorldState(k), ns.
    pub world_published_ns: u64,
    /// CLOCK_MONOTONIC time Command(k) was received by the plant, ns (0 if it never came).
    pub command_received_ns: u64,
}

/// Estimate_i(k): θ_i(k) and the sender's neighbour count.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[type_name("herd::Estimate")]
pub struct EstimateMsg {
    /// i, the sending defender.
    pub sender: u32,
    /// d_i: how many neighbours the sender has this step.
    pub neighbour_count: u32,
    /// θ_i(k) as (x, y, φ, ζ, β): centroid in m, heading in rad, chord in m, opening in rad.
    pub theta: [f64; 5],
}

impl EstimateMsg {
    /// The message of a model estimate.
    pub fn from_message(m: &EstimateMessage) -> Self {
        Self { sender: m.sender as u32, neighbour_count: m.neighbour_count as u32, theta: m.theta.to_array() }
    }

    /// The estimate back, checked (sender below the capacity, θ finite).
    pub fn to_message(&self) -> Result<EstimateMessage, MessageError> {
        within("Estimate", "sender", self.sender, MAX_DEFENDERS - 1)?;
        finite("Estimate", "theta", &self.theta)?;
        Ok(EstimateMessage {
            sender: self.sender as usize,
            theta: Formation::from_array(self.theta),
            neighbour_count: self.neighbour_count as usize,
        })
    }
}

/// EstimateBatch(k): every Estimate_i(k) the exchange received within the negotiation
/// window, in sender order (`timing.estimate_exchange = "relay"`). The first `count`
/// entries are valid.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("herd::EstimateBatch")]
pub struct EstimateBatchMsg {
    /// How many entries of `estimates` are valid.
    pub count: u32,
    /// Padding to 8-byte alignment (0).
    pub _pad: u32,
    /// The estimates in sender order, the first `count` valid.
    pub estimates: [EstimateMsg; MAX_DEFENDERS],
}

impl EstimateBatchMsg {
    /// The batch of `estimates`, sorted by sender (at most [`MAX_DEFENDERS`] are kept).
    pub fn new(estimates: impl IntoIterator<Item = EstimateMsg>) -> Self {
        let mut out = [EstimateMsg::default(); MAX_DEFENDERS];
        let mut count = 0;
        for (slot, e) in out.iter_mut().zip(estimates) {
            *slot = e;
            count += 1;
        }
        out[..count].sort_by_key(|e| e.sender);
        Self { count: count as u32, _pad: 0, estimates: out }
    }

    /// The estimates of the senders in `sources`, in sender order, checked.
    pub fn from_sources(&self, sources: &[u32]) -> Result<Vec<EstimateMessage>, MessageError> {
        let n = within("EstimateBatch", "count", self.count, MAX_DEFENDERS)?;
        self.estimates[..n].iter().filter(|e| sources.contains(&e.sender)).map(EstimateMsg::to_message).collect()
    }
}

/// Decision_i(k): defender i's slot p_i*(k+1), slot velocity, its rate and θ_i(k+1).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[type_name("herd::Decision")]
pub struct DecisionMsg {
    /// i, the deciding defender.
    pub defender: u32,
    /// Padding to 8-byte alignment (0).
    #[serde(skip)]
    pub _pad: u32,
    /// p_i*(k+1): the defender's slot, m.
    pub slot: [f64; 2],
    /// v_i*: the slot's velocity, norm-clipped to v_d, m/s.
    pub slot_velocity: [f64; 2],
    /// a_i as executed (clipped): (vx, vy) m/s, φ̇ rad/s, ζ̇ m/s, β̇ rad/s.
    pub rate: [f64; 5],
    /// θ_i(k+1) as (x, y, φ, ζ, β).
    pub theta_next: [f64; 5],
}

/// A decision back in model types.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decision {
    /// i, the deciding defender.
    pub defender: usize,
    /// p_i*(k+1): the defender's slot, m.
    pub slot: Vec2,
    /// v_i*: the slot's velocity, norm-clipped to v_d, m/s.
    pub slot_velocity: Vec2,
    /// a_i as executed (clipped).
    pub rate: FormationRate,
    /// θ_i(k+1).
    pub theta_next: Formation,
}

impl From<&herding::world::DefenderDecision> for Decision {
    fn from(d: &herding::world::DefenderDecision) -> Self {
        Self {
            defender: d.defender,
            slot: d.slot,
            slot_velocity: d.slot_velocity,
            rate: d.rate,
            theta_next: d.theta_next,
        }
    }
}

impl DecisionMsg {
    /// The message of a decision.
    pub fn from_decision(d: &Decision) -> Self {
        Self {
            defender: d.defender as u32,
            _pad: 0,
            slot: [d.slot.x, d.slot.y],
            slot_velocity: [d.slot_velocity.x, d.slot_velocity.y],
            rate: d.rate.to_array(),
            theta_next: d.theta_next.to_array(),
        }
    }

    /// The decision back, checked (defender below the capacity, every number finite).
    pub fn to_decision(&self) -> Result<Decision, MessageError> {
        within("Decision", "defender", self.defender, MAX_DEFENDERS - 1)?;
        finite("Decision", "slot", &[self.slot[0], self.slot[1], self.slot_velocity[0], self.slot_velocity[1]])?;
        finite("Decision", "rate", &self.rate)?;
        finite("Decision", "theta_next", &self.theta_next)?;
        Ok(Decision {
            defender: self.defender as usize,
            slot: vec2(self.slot[0], self.slot[1]),
            slot_velocity: vec2(self.slot_velocity[0], self.slot_velocity[1]),
            rate: FormationRate::from_array(self.rate),
            theta_next: Formation::from_array(self.theta_next),
        })
    }
}

/// Command(k): the acceleration command of every defender.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("herd::Command")]
pub struct CommandMsg {
    /// N: how many entries of `commands` are valid.
    pub count: u32,
    /// Padding to 8-byte alignment (0).
    pub _pad: u32,
    /// u_i per defender in index order, m/s², the first `count` valid.
    pub commands: [[f64; 2]; MAX_DEFENDERS],
}

impl CommandMsg {
    /// The message of one acceleration command per defender, in index order.
    pub fn new(commands: &[Vec2]) -> Self {
        let mut out = [[0.0; 2]; MAX_DEFENDERS];
        for (slot, u) in out.iter_mut().zip(commands) {
            *slot = [u.x, u.y];
        }
        Self { count: commands.len() as u32, _pad: 0, commands: out }
    }

    /// The accelerations back, checked (count within the capacity, every number finite).
    pub fn to_commands(&self) -> Result<Vec<Vec2>, MessageError> {
        let n = within("Command", "count", self.count, MAX_DEFENDERS)?;
        self.commands[..n].iter().map(|c| finite("Command", "commands", c).map(|_| vec2(c[0], c[1]))).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nan_in_a_decision_is_a_clear_error() {
        let mut m = DecisionMsg::default();
        m.rate[2] = f64::NAN;
        let err = m.to_decision().unwrap_err();
        assert!(matches!(err, MessageError::NotFinite { field: "rate", .. }), "{err}");
    }

    #[test]
    fn counts_above_capacity_are_rejected() {
        let mut m = CommandMsg::new(&[vec2(1.0, 2.0)]);
        assert_eq!(m.to_commands().unwrap(), vec![vec2(1.0, 2.0)]);
        m.count = 65;
        assert!(matches!(m.to_commands(), Err(MessageError::OverCapacity { capacity: 64, .. })));
    }

    #[test]
    fn an_estimate_batch_hands_out_the_asked_senders_in_sender_order() {
        let estimate = |sender: u32| EstimateMsg { sender, neighbour_count: 2, theta: [sender as f64; 5] };
        let batch = EstimateBatchMsg::new([estimate(5), estimate(1), estimate(3)]);
        assert_eq!(batch.count, 3);
        let senders: Vec<usize> = batch.from_sources(&[5, 1, 9]).unwrap().iter().map(|m| m.sender).collect();
        assert_eq!(senders, vec![1, 5]);
        let mut bad = batch;
        bad.estimates[0].theta[4] = f64::INFINITY;
        assert!(matches!(bad.from_sources(&[1]), Err(MessageError::NotFinite { field: "theta", .. })));
        bad.count = 65;
        assert!(matches!(bad.from_sources(&[1]), Err(MessageError::OverCapacity { capacity: 64, .. })));
    }

    #[test]
    fn world_state_round_trip_is_exact() {
        let d = [Robot { position: vec2(0.1, -2.0), velocity: vec2(1e-17, 3.0) }; 3];
        let a = [Robot { position: vec2(25.0, 1.0), velocity: vec2(-2.5, 0.0) }];
        let (dd, aa) = WorldStateMsg::new(&d, &a, status::RUNNING).robots().unwrap();
        assert_eq!(dd, d.to_vec());
        assert_eq!(aa, a.to_vec());
    }
}
