//! The controller process: the robot-level control law for every defender
//! ([`control_commands`], SPEC.md §9 and Appendix A) from WorldState(k) and the N
//! decisions of step k. A decision that misses its deadline is replaced by that
//! defender's last one (hold last; a miss is counted).

use anyhow::Result;
use herding::connectivity::ProtectedGraph;
use herding::dynamics::Robot;
use herding::math::Vec2;
use herding::world::stages::control_commands;
use herding_runtime::HoldLast;
use herding_runtime::clock::MonotonicTime;

use super::next_message;
use crate::messages::{CommandMsg, Decision, status};
use crate::process::{StageArgs, StageProcess};

/// The slots the control law tracks at one step.
#[derive(Clone, Debug, PartialEq)]
pub struct SlotTargets {
    /// p_i* per defender.
    pub slots: Vec<Vec2>,
    /// v_i* per defender.
    pub velocities: Vec<Vec2>,
    /// Whether some defender's decision did not arrive (the step counts a miss).
    pub missing: bool,
}

/// The slot targets of `step` from the decisions that `arrived` (by defender): a late
/// defender's last decision is held; one that never decided keeps its place (its own
/// position, zero velocity).
pub fn slot_targets(
    held: &mut [HoldLast<(Vec2, Vec2)>],
    step: u64,
    arrived: &[Option<Decision>],
    defenders: &[Robot],
) -> SlotTargets {
    let mut targets = SlotTargets {
        slots: Vec::with_capacity(held.len()),
        velocities: Vec::with_capacity(held.len()),
        missing: false,
    };
    for (i, hold) in held.iter_mut().enumerate() {
        let decision = arrived.get(i).copied().flatten();
        targets.missing |= decision.is_none();
        let (slot, velocity) = hold
            .update(step, decision.map(|d| (d.slot, d.slot_velocity)))
            .copied()
            .unwrap_or((defenders[i].position, Vec2::zeros()));
        targets.slots.push(slot);
        targets.velocities.push(velocity);
    }
    targets
}

/// The controller process's life.
pub fn run(args: &StageArgs) -> Result<()> {
    let mut p = StageProcess::start(args)?;
    let n = p.mission.defenders();
    let mut world_states = p.ports.world_state.subscriber()?;
    let mut decisions = p.ports.decision.subscriber()?;
    decisions.set_wait_mode(p.constellation.timing.collect_wait_mode());
    let commands = p.ports.command.publisher(0)?;
    if !p.connect(&[&world_states, &decisions, &commands])? {
        return p.finish(0);
    }
    p.ready()?;
    let ctx = p.mission.context.clone();
    let sources: Vec<u32> = (0..n as u32).collect();
    let wait = p.constellation.timing.input_wait(0.8, 2);
    let mut graph = ProtectedGraph::default();
    let mut held: Vec<HoldLast<(Vec2, Vec2)>> = (0..n).map(|_| HoldLast::new()).collect();
    let mut step = 0;
    while let Some(message) = next_message(&mut world_states)? {
        step = message.header.step;
        p.beat(step)?;
        if status::is_terminal(message.payload.status) {
            break;
        }
        let deadline = MonotonicTime::now() + wait;
        let (defenders, _) = message.payload.robots()?;
        let collected = decisions.collect_step(step, &sources, deadline)?;
        let mut arrived: Vec<Option<Decision>> = vec![None; n];
        for m in &collected.messages {
            let d = m.payload.to_decision()?;
            if let Some(slot) = arrived.get_mut(d.defender) {
                *slot = Some(d);
            }
        }
        let targets = slot_targets(&mut held, step, &arrived, &defenders);
        if targets.missing {
            p.stats.miss(step);
        }
        let terms = control_commands(&defenders, &targets.slots, &targets.velocities, &mut graph, &ctx);
        let u: Vec<Vec2> = terms.iter().map(|t| t.total()).collect();
        p.inject_faults(step);
        commands.publish(step, &CommandMsg::new(&u))?;
    }
    p.finish(step)
}

#[cfg(test)]
mod tests {
    use super::*;
    use herding::formation::{Formation, FormationRate};
    use herding::math::vec2;

    fn decision(defender: usize, x: f64) -> Decision {
        Decision {
            defender,
            slot: vec2(x, 0.0),
            slot_velocity: vec2(0.0, 1.0),
            rate: FormationRate::default(),
            theta_next: Formation::default(),
        }
    }

    #[test]
    fn a_late_decision_is_replaced_by_the_defenders_last_one_and_counts_a_miss() {
        let defenders = [Robot { position: vec2(-1.0, -1.0), velocity: Vec2::zeros() }; 2];
        let mut held: Vec<HoldLast<(Vec2, Vec2)>> = (0..2).map(|_| HoldLast::new()).collect();
        let first = slot_targets(&mut held, 0, &[Some(decision(0, 1.0)), None], &defenders);
        assert_eq!(first.slots, vec![vec2(1.0, 0.0), vec2(-1.0, -1.0)], "never decided: stays where it is");
        assert_eq!(first.velocities[1], Vec2::zeros());
        assert!(first.missing);
        let second = slot_targets(&mut held, 1, &[None, Some(decision(1, 5.0))], &defenders);
        assert_eq!(second.slots, vec![vec2(1.0, 0.0), vec2(5.0, 0.0)], "defender 0's step-0 decision is held");
        assert_eq!(second.velocities[0], vec2(0.0, 1.0));
        assert!(second.missing);
        let third = slot_targets(&mut held, 2, &[Some(decision(0, 2.0)), Some(decision(1, 6.0))], &defenders);
        assert_eq!((third.slots, third.missing), (vec![vec2(2.0, 0.0), vec2(6.0, 0.0)], false));
        assert_eq!(held[0].misses(), 1);
    }
}
