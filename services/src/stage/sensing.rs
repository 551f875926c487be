//! The sensing process: the navigation system of SPEC.md §4 on the true world state.
//!
//! WorldState(k) in -> [`SensingStage::observe`] -> Observation(k) out (with the phase
//! tracker's counters). During an injected sensor dropout it does not measure and
//! republishes the last observation as step k (hold last).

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
    let mut sensing = SensingStage::new(&ctx, p.mission.attackers(), p.constellation.seed);
    let mut last: Option<ObservationMsg> = None;
    let mut step = 0;
    while let Some(message) = next_message(&mut world_states)? {
        step = message.header.step;
        p.beat(step)?;
        if status::is_terminal(message.payload.status) {
            observations.publish(step, &ObservationMsg::terminal(step as u32, message.payload.status))?;
            break;
        }
        p.injected_delay(step);
        let held = last.filter(|_| p.mission.faults.sensor_dropout(step));
        let out = match held {
            Some(mut m) => {
                p.stats.faults.record(step, FaultEvent::SensorDropout);
                m.step = step as u32;
                m
            }
            None => {
                let (defenders, attackers) = message.payload.robots()?;
                let (observation, _) = sensing.observe(step as u32, &defenders, &attackers, &ctx);
                ObservationMsg::from_observation(&observation).with_tracker(&sensing.tracker)
            }
        };
        observations.publish(step, &out)?;
        last = Some(out);
    }
    p.finish(step)
}
