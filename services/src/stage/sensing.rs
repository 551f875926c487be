//! The sensing process: the navigation system of SPEC.md §4 on the true world state.
//!
//! WorldState(k) in -> [`SensingStage::observe`] -> Observation(k) out (with the phase
//! tracker's counters). During an injected sensor dropout it measures no attacker and
//! predicts their estimates instead ([`SensingStage::predict`]); the defenders' own states,
//! the flag and the phase are as on any step (what the in-process World does with the same
//! `WorldOptions::sensor_dropout`).

use anyhow::Result;
use herding::world::SensingStage;
use herding_runtime::FaultEvent;

use super::next_message;
use crate::messages::{ObservationMsg, status};
use crate::process::{StageArgs, StageProcess};

/// The sensing process's life.
pub fn run(args: &StageArgs) -> Result<()> {
    let mut p = StageProcess::start(args)?;
    let mut world_states = p.ports.world_state.subscriber()?;
    let observations = p.ports.observation.publisher(0)?;
    if !p.connect(&[&world_states, &observations])? {
        return p.finish(0);
    }
    p.ready()?;
    let ctx = p.mission.context.clone();
    let dropout = p.mission.options.sensor_dropout;
    let mut sensing = SensingStage::new(&ctx, p.mission.attackers(), p.constellation.seed);
    let mut step = 0;
    while let Some(message) = next_message(&mut world_states)? {
        step = message.header.step;
        p.beat(step)?;
        if status::is_terminal(message.payload.status) {
            observations.publish(step, &ObservationMsg::terminal(step as u32, message.payload.status))?;
            break;
        }
        let (defenders, attackers) = message.payload.robots()?;
        let k = step as u32;
        let predicted =
            if dropout.is_some_and(|w| w.contains(k)) { sensing.predict(k, &defenders, &ctx) } else { None };
        let observation = match predicted {
            Some((observation, _)) => {
                p.stats.faults.record(step, FaultEvent::SensorDropout);
                observation
            }
            None => sensing.observe(k, &defenders, &attackers, &ctx).0,
        };
        p.injected_delay(step);
        observations.publish(step, &ObservationMsg::from_observation(&observation).with_tracker(&sensing.tracker))?;
    }
    p.finish(step)
}
