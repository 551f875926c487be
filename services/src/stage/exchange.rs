//! The exchange process (`timing.estimate_exchange = "relay"`): the shared medium the
//! defenders' estimates travel through.
//!
//! ```text
//! Observation(k) -> collect every Estimate_i(k) within the negotiation window
//!                -> EstimateBatch(k) out (in sender order)
//! ```
//!
//! It forwards what it got and decides nothing: each defender keeps its neighbours'
//! estimates from the batch, drops lost ones with its seeded per-link loss, and counts
//! a neighbour missing from the batch as late, as it would in the direct exchange. So
//! the negotiation sees the same messages in the same order either way, and a
//! constellation's trajectory does not depend on the route. What it saves: in the
//! direct exchange every estimate is delivered to, and may wake, every defender (N²
//! deliveries a step, 2,500 for 50 defenders, which fill 2 cores); here each is
//! delivered once to the exchange and each batch once to every defender (2N).

use anyhow::{Result, bail};
use herding_runtime::clock::MonotonicTime;

use super::next_message;
use crate::messages::{EstimateBatchMsg, status};
use crate::process::{StageArgs, StageProcess};

/// The exchange process's life.
pub fn run(args: &StageArgs) -> Result<()> {
    let mut p = StageProcess::start(args)?;
    let n = p.mission.defenders();
    let Some(batches) = p.ports.estimate_batch.as_ref() else {
        bail!("the exchange runs only where timing.estimate_exchange = \"relay\"");
    };
    let batch_out = batches.publisher(0)?;
    let mut observations = p.ports.observation.subscriber()?;
    let mut estimates = p.ports.estimate.subscriber()?;
    estimates.set_wait_mode(p.constellation.timing.collect_wait_mode());
    if !p.connect(&[&observations, &estimates, &batch_out])? {
        return p.finish(0);
    }
    p.ready()?;
    let timing = &p.constellation.timing;
    let window = timing.input_wait(timing.negotiation_window, 1);
    let senders: Vec<u32> = (0..n as u32).collect();
    let mut step = 0;
    while let Some(message) = next_message(&mut observations)? {
        step = message.header.step;
        p.beat(step)?;
        if status::is_terminal(message.payload.status) {
            break;
        }
        let deadline = MonotonicTime::now() + window;
        let collected = estimates.collect_step(step, &senders, deadline)?;
        p.inject_faults(step);
        batch_out.publish(step, &EstimateBatchMsg::new(collected.messages.iter().map(|m| m.payload)))?;
    }
    p.finish(step)
}

#[cfg(test)]
mod tests {
    use crate::messages::{EstimateBatchMsg, EstimateMsg};

    #[test]
    fn the_batch_hands_on_every_estimate_in_sender_order_and_each_defender_keeps_its_own() {
        let estimate =
            |sender: u32| EstimateMsg { sender, neighbour_count: 1, theta: [sender as f64, 0.0, 0.0, 1.0, 2.0] };
        // Collected in arrival order, which is not sender order.
        let batch = EstimateBatchMsg::new([estimate(4), estimate(0), estimate(2)]);
        let all: Vec<usize> = batch.from_sources(&[0, 2, 4]).unwrap().iter().map(|m| m.sender).collect();
        assert_eq!(all, vec![0, 2, 4]);
        let mine: Vec<usize> = batch.from_sources(&[4, 3]).unwrap().iter().map(|m| m.sender).collect();
        assert_eq!(mine, vec![4], "a neighbour missing from the batch is simply absent (late)");
    }
}
