//! The constellation's topics, their names and QoS: every process opens them with the
//! same limits, sized from N (publisher, subscriber and node counts with spares for a
//! restarted process and the monitor).

use herding_runtime::topic::TopicError;
use herding_runtime::{RuntimeNode, Topic, TopicQos};

use crate::constellation::EstimateExchange;
use crate::hosts::Placement;
use crate::messages::{
    CommandMsg, DecisionMsg, EstimateBatchMsg, EstimateMsg, ObservationMsg, StepReportMsg, WorldStateMsg,
};

/// Topic names under the run prefix.
pub mod names {
    /// WorldState(k), the plant's true state.
    pub const WORLD_STATE: &str = "world_state";
    /// Observation(k), the navigation system's broadcast.
    pub const OBSERVATION: &str = "observation";
    /// Estimate_i(k), each defender's θ_i(k).
    pub const ESTIMATE: &str = "estimate";
    /// EstimateBatch(k), the exchange's relayed estimates (relay only).
    pub const ESTIMATE_BATCH: &str = "estimate_batch";
    /// Decision_i(k), each defender's slot and θ_i(k+1).
    pub const DECISION: &str = "decision";
    /// Command(k), the controller's accelerations.
    pub const COMMAND: &str = "command";
    /// StepReport(k), the plant's report for the monitor.
    pub const STEP_REPORT: &str = "step_report";
}

/// Steps of every sender a subscriber may fall behind before the oldest is overwritten.
const STEPS_BEHIND: usize = 16;
/// Subscribers per topic kept for the observer (`[observe]`).
const OBSERVER: usize = 1;
/// Ports and nodes per topic kept for a host's Zenoh bridge (`[[host]]`: one publisher
/// standing in for the publishers on other hosts, one subscriber for the readers there).
const BRIDGE: usize = 1;
/// Spare ports and nodes per topic (a restarted process, its not yet removed predecessor).
const SPARE: usize = 3;

/// Every process of a constellation of `defenders` defenders: plant, sensing, N
/// defenders, controller, monitor, the exchange where the estimates are relayed, and
/// the observer where one watches.
pub fn process_count(defenders: usize, exchange: EstimateExchange) -> usize {
    defenders + 5 + usize::from(exchange == EstimateExchange::Relay)
}

/// The QoS of a topic with `publishers` and `subscribers` among the stages, room for
/// the observer, and spares.
fn qos(publishers: usize, subscribers: usize, defenders: usize) -> TopicQos {
    let mut q =
        TopicQos::for_counts(publishers + BRIDGE + SPARE, subscribers + OBSERVER + BRIDGE + SPARE, STEPS_BEHIND);
    q.max_nodes = process_count(defenders, EstimateExchange::Relay) + BRIDGE + SPARE;
    q
}

/// The constellation's topics, opened by one process.
#[derive(Debug)]
pub struct Ports {
    /// WorldState(k): plant -> sensing, controller, monitor.
    pub world_state: Topic<WorldStateMsg>,
    /// Observation(k): sensing -> defenders, plant, monitor.
    pub observation: Topic<ObservationMsg>,
    /// Estimate_i(k): defender i -> defenders (direct) or the exchange (relay), monitor
    /// (source = i).
    pub estimate: Topic<EstimateMsg>,
    /// EstimateBatch(k): exchange -> defenders, monitor (relay only).
    pub estimate_batch: Option<Topic<EstimateBatchMsg>>,
    /// Decision_i(k): defender i -> controller, plant, monitor (source = i).
    pub decision: Topic<DecisionMsg>,
    /// Command(k): controller -> plant, monitor.
    pub command: Topic<CommandMsg>,
    /// StepReport(k): plant -> monitor.
    pub step_report: Topic<StepReportMsg>,
}

impl Ports {
    /// Opens (or creates) every topic for a constellation of `defenders` defenders
    /// whose estimates travel by `exchange` (each topic has room for the observer and a
    /// bridge, whether or not they run, so that every process opens it with the same
    /// limits).
    pub fn open(node: &RuntimeNode, defenders: usize, exchange: EstimateExchange) -> Result<Self, TopicError> {
        let n = defenders;
        let estimate_batch = match exchange {
            EstimateExchange::Direct => None,
            EstimateExchange::Relay => Some(Topic::open_or_create(node, names::ESTIMATE_BATCH, &qos(1, n + 1, n))?),
        };
        Ok(Self {
            world_state: Topic::open_or_create(node, names::WORLD_STATE, &qos(1, 3, n))?,
            // The exchange subscribes too (one more than the direct exchange needs).
            observation: Topic::open_or_create(node, names::OBSERVATION, &qos(1, n + 3, n))?,
            estimate: Topic::open_or_create(node, names::ESTIMATE, &qos(n, n + 1, n))?,
            estimate_batch,
            decision: Topic::open_or_create(node, names::DECISION, &qos(n, 3, n))?,
            command: Topic::open_or_create(node, names::COMMAND, &qos(1, 2, n))?,
            step_report: Topic::open_or_create(node, names::STEP_REPORT, &qos(1, 1, n))?,
        })
    }

    /// Whether every process of this host has opened its ports (the plant starts step 0
    /// only then, so no message of the first step is missed): the stages placed here,
    /// the bridge standing in for those on other hosts, and the observer.
    pub fn all_connected(&self, placement: &Placement) -> bool {
        let at_least = |topic: &str, publishers: usize, subscribers: usize| {
            let (p, s) = placement.expected(topic);
            publishers >= p && subscribers >= s
        };
        let batch = self
            .estimate_batch
            .as_ref()
            .is_none_or(|t| at_least(names::ESTIMATE_BATCH, t.publisher_count(), t.subscriber_count()));
        at_least(names::WORLD_STATE, self.world_state.publisher_count(), self.world_state.subscriber_count())
            && at_least(names::OBSERVATION, self.observation.publisher_count(), self.observation.subscriber_count())
            && at_least(names::ESTIMATE, self.estimate.publisher_count(), self.estimate.subscriber_count())
            && batch
            && at_least(names::DECISION, self.decision.publisher_count(), self.decision.subscriber_count())
            && at_least(names::COMMAND, self.command.publisher_count(), self.command.subscriber_count())
            && at_least(names::STEP_REPORT, self.step_report.publisher_count(), self.step_report.subscriber_count())
    }
}
