//! The constellation's topics, their names and QoS: every process opens them with the
//! same limits, sized from N (publisher, subscriber and node counts with spares for a
//! restarted process and the monitor).

use herding_runtime::topic::TopicError;
use herding_runtime::{RuntimeNode, Topic, TopicQos};

use crate::constellation::EstimateExchange;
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
    let mut q = TopicQos::for_counts(publishers + SPARE, subscribers + OBSERVER + SPARE, STEPS_BEHIND);
    q.max_nodes = process_count(defenders, EstimateExchange::Relay) + SPARE;
    q
}

/// The constellation's topics, opened by one process.
#[derive(Debug)]
pub struct Ports {
    /// Observer processes that subscribe to every topic (the recorder and live view: 0 or 1).
    pub observers: usize,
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
    /// whose estimates travel by `exchange`, watched by `observers` observers (each
    /// topic has room for one more subscriber than the stages need, whether or not it
    /// is used, so that every process opens it with the same limits).
    pub fn open(
        node: &RuntimeNode,
        defenders: usize,
        exchange: EstimateExchange,
        observers: usize,
    ) -> Result<Self, TopicError> {
        let n = defenders;
        let estimate_batch = match exchange {
            EstimateExchange::Direct => None,
            EstimateExchange::Relay => Some(Topic::open_or_create(node, names::ESTIMATE_BATCH, &qos(1, n + 1, n))?),
        };
        Ok(Self {
            observers,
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

    /// Whether every process has connected its subscribers and publishers (the plant
    /// starts step 0 only then, so no message of the first step is missed), the
    /// observer's included.
    pub fn all_connected(&self, defenders: usize) -> bool {
        let n = defenders;
        let o = self.observers;
        let (estimate_readers, exchange_reader, relayed) = match &self.estimate_batch {
            // The exchange and the monitor read the estimates; the defenders and the
            // monitor read the batches.
            Some(batch) => (2, 1, batch.publisher_count() >= 1 && batch.subscriber_count() > n + o),
            // The defenders and the monitor.
            None => (n + 1, 0, true),
        };
        self.world_state.subscriber_count() >= 3 + o
            && self.observation.subscriber_count() >= n + 2 + exchange_reader + o
            && self.observation.publisher_count() >= 1
            && self.estimate.subscriber_count() >= estimate_readers + o
            && self.estimate.publisher_count() >= n
            && relayed
            && self.decision.subscriber_count() >= 3 + o
            && self.decision.publisher_count() >= n
            && self.command.subscriber_count() >= 2 + o
            && self.command.publisher_count() >= 1
            && self.step_report.subscriber_count() > o
    }
}
