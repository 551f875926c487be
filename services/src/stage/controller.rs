//! The controller process: the robot-level control law for every defender
//! ([`control_commands`], SPEC.md §9 and Appendix A) from WorldState(k) and the N
//! decisions of step k. A decision that misses its deadline is replaced by that
//! defender's last one (hold last; a miss is counted).

use anyhow::Result;
use herding::connectivity::ProtectedGraph;
use herding::math::Vec2;
use herding::world::stages::control_commands;
use herding_runtime::HoldLast;
use herding_runtime::clock::MonotonicTime;

use super::next_message;
use crate::messages::{CommandMsg, status};
use crate::process::{StageArgs, StageProcess};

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
        let mut missing = false;
        let mut slots = Vec::with_capacity(n);
        let mut velocities = Vec::with_capacity(n);
        for (i, hold) in held.iter_mut().enumerate() {
            let arrived = collected.messages.iter().find(|m| m.header.source == i as u32);
            let arrived = match arrived {
                Some(m) => Some(m.payload.to_decision()?),
                None => None,
            };
            missing |= arrived.is_none();
            let (slot, velocity) = hold
                .update(step, arrived.map(|d| (d.slot, d.slot_velocity)))
                .copied()
                .unwrap_or((defenders[i].position, Vec2::zeros()));
            slots.push(slot);
            velocities.push(velocity);
        }
        if missing {
            p.stats.miss(step);
        }
        let terms = control_commands(&defenders, &slots, &velocities, &mut graph, &ctx);
        let u: Vec<Vec2> = terms.iter().map(|t| t.total()).collect();
        p.injected_delay(step);
        commands.publish(step, &CommandMsg::new(&u))?;
    }
    p.finish(step)
}
