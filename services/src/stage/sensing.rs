//! The sensing process: the navigation system of SPEC.md §4 on the true world state.
//!
//! WorldState(k) in -> [`SensingStage::observe`] -> Observation(k) out (with the phase
//! tracker's counters). During an injected sensor dropout it measures no attacker and
//! predicts their estimates instead ([`SensingStage::predict`]); the defenders' own states,
//! the flag and the phase are as on any step (what the in-process World does with the same
//! `WorldOptions::sensor_dropout`).

use anyhow::Result;
use herding::dynamics::Robot;
use herding::world::{MissionContext, Observation, SensingStage, StepRange};
use herding_runtime::FaultEvent;

use super::next_message;
use crate::messages::{ObservationMsg, status};
use crate::process::{StageArgs, StageProcess};

/// Observation(k) of the true robots: measured, or predicted inside the `dropout` window
/// (then `true`: the step is logged as a dropout).
pub fn sense(
    sensing: &mut SensingStage,
    dropout: Option<StepRange>,
    k: u32,
    defenders: &[Robot],
    attackers: &[Robot],
    ctx: &MissionContext,
) -> (Observation, bool) {
    let predicted = if dropout.is_some_and(|w| w.contains(k)) { sensing.predict(k, defenders, ctx) } else { None };
    match predicted {
        Some((observation, _)) => (observation, true),
        None => (sensing.observe(k, defenders, attackers, ctx).0, false),
    }
}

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
        p.inject_faults(step);
        observations.publish(step, &ObservationMsg::from_observation(&observation).with_tracker(&sensing.tracker))?;
    }
    p.finish(step)
}

#[cfg(test)]
mod tests {
    use super::*;
    use herding::math::vec2;
    use herding::scenario::Scenario;
    use herding::world::{START_STREAM, mission_rng};

    #[test]
    fn inside_the_window_the_attackers_are_predicted_and_the_defenders_are_as_they_are() {
        let scenario = Scenario::builtin("train").unwrap();
        let start = scenario.sample_start(&mut mission_rng(4, START_STREAM), None, None);
        let ctx = MissionContext::of(&scenario, &start);
        let window = Some(StepRange { start: 1, end: 3 });
        let mut sensing = SensingStage::new(&ctx, start.attackers.len(), 4);
        let (first, dropped) = sense(&mut sensing, window, 0, &start.defenders, &start.attackers, &ctx);
        assert!(!dropped);
        let mut moved = start.defenders.clone();
        moved[0].position += vec2(1.0, 0.0);
        // The attackers jump, but nothing measures them.
        let jumped: Vec<Robot> =
            start.attackers.iter().map(|a| Robot { position: a.position + vec2(9.0, 9.0), ..*a }).collect();
        let (second, dropped) = sense(&mut sensing, window, 1, &moved, &jumped, &ctx);
        assert!(dropped);
        assert_eq!(second.defenders, moved, "the defenders' own states are still known");
        for (a, b) in first.swarm.attackers.iter().zip(&second.swarm.attackers) {
            assert!((b.position - (a.position + a.velocity * ctx.model.dt)).norm() < 1e-9, "a constant-velocity step");
        }
        let (_, dropped) = sense(&mut sensing, window, 3, &moved, &jumped, &ctx);
        assert!(!dropped, "the window ends before step 3");
        // Before any measurement there is nothing to predict from: the stage measures.
        let mut fresh = SensingStage::new(&ctx, start.attackers.len(), 4);
        let (_, dropped) =
            sense(&mut fresh, Some(StepRange { start: 0, end: 5 }), 0, &start.defenders, &start.attackers, &ctx);
        assert!(!dropped);
    }
}
