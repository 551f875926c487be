//! The plant process: it owns the true world (defenders, attackers, the attackers'
//! hidden parameters, the outcome) and paces the constellation.
//!
//! ```text
//! step k: WorldState(k) out -> wait Command(k) (deadline; hold the last one if late)
//!         -> the step's observation and decisions -> plant_step -> check_outcome
//!         -> StepRecord (as the in-process World measures it) -> trajectory row
//!         -> decide_outcome -> StepReport(k) out
//! ```
//!
//! At the end it publishes a terminal WorldState so that every stage winds down, and
//! writes `trajectory.csv` (the schema of `herd sim`) and `plant.json` into the run folder.

use std::path::Path;
use std::time::Duration;

use anyhow::{Context, Result};
use herding::attackers::AttackerParams;
use herding::dynamics::Robot;
use herding::formation::{Formation, FormationRate};
use herding::math::Vec2;
use herding::plant::Headings;
use herding::world::stages::{TrueOutcome, check_outcome, decide_outcome, plant_step};
use herding::world::{MissionContext, MissionSummary, MissionTally, Observation, StepInputs, StepRecord};
use herding_runtime::clock::MonotonicTime;
use herding_runtime::topic::{TopicPublisher, TopicSubscriber};
use herding_runtime::{Clock, HoldLast, LockstepClock, RealtimeClock, Receive};
use serde::{Deserialize, Serialize};

use crate::constellation::{Mission, Timing, TimingMode};
use crate::messages::{CommandMsg, DecisionMsg, ObservationMsg, StepReportMsg, WorldStateMsg, status};
use crate::process::{StageArgs, StageProcess};
use crate::trajectory::TrajectoryWriter;

/// `plant.json`: the mission as the plant saw it (the mission part of `summary.json`) and
/// its deadline misses.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlantSummary {
    /// The mission, measured as the in-process World measures it.
    #[serde(flatten)]
    pub mission: MissionSummary,
    /// Steps whose command missed its deadline (the last command was held).
    pub command_misses: u64,
    /// Which steps those were.
    pub command_missed_steps: Vec<u64>,
    /// Steps that overran the realtime clock's deadline.
    pub clock_misses: u64,
    /// Which steps those were.
    pub clock_missed_steps: Vec<u64>,
}

impl PlantSummary {
    /// Reads `plant.json` of the run folder `out`.
    pub fn read(out: &Path) -> Result<Self> {
        let path = out.join("plant.json");
        let text = std::fs::read_to_string(&path).with_context(|| format!("cannot read {}", path.display()))?;
        serde_json::from_str(&text).with_context(|| format!("{} is not a plant summary", path.display()))
    }
}

/// The plant's clock: lockstep (as fast as the stages go) or realtime.
enum StepClock {
    Lockstep(LockstepClock),
    Realtime(RealtimeClock),
}

impl StepClock {
    fn of(timing: &Timing) -> Self {
        match timing.mode {
            TimingMode::Lockstep => {
                StepClock::Lockstep(LockstepClock::new(timing.steps).with_stall_timeout(timing.input_wait(0.0, 4)))
            }
            TimingMode::Realtime => StepClock::Realtime(RealtimeClock::new(timing.rate_hz, timing.steps)),
        }
    }

    fn next_step(&mut self) -> Option<u64> {
        match self {
            StepClock::Lockstep(c) => c.next_step(),
            StepClock::Realtime(c) => c.next_step(),
        }
    }

    /// When Command(k) is due.
    fn command_deadline(&self) -> MonotonicTime {
        match self {
            StepClock::Lockstep(c) => c.input_deadline(),
            StepClock::Realtime(c) => c.within_current_step(0.9),
        }
    }

    /// The steps that overran their deadline (realtime only).
    fn misses(&self) -> (u64, Vec<u64>) {
        match self {
            StepClock::Lockstep(_) => (0, Vec::new()),
            StepClock::Realtime(c) => (c.misses(), c.missed_steps().to_vec()),
        }
    }
}

/// The plant's topics.
struct PlantPorts {
    commands: TopicSubscriber<CommandMsg>,
    observations: TopicSubscriber<ObservationMsg>,
    decisions: TopicSubscriber<DecisionMsg>,
    world_out: TopicPublisher<WorldStateMsg>,
    report_out: TopicPublisher<StepReportMsg>,
}

/// What the plant knows between steps: the true robots and the latest inputs.
struct PlantState {
    ctx: MissionContext,
    defenders: Vec<Robot>,
    attackers: Vec<Robot>,
    /// The unicycles' headings (empty for the double integrator).
    headings: Headings,
    /// The swarm's hidden parameters.
    params: AttackerParams,
    /// θ_i(k+1), p_i*(k+1) and a_i of the latest decision of each defender.
    thetas: Vec<Formation>,
    slots: Vec<Vec2>,
    rates: Vec<FormationRate>,
    held_command: HoldLast<Vec<Vec2>>,
    held_observation: HoldLast<ObservationMsg>,
    tally: MissionTally,
    command_misses: Vec<u64>,
    /// The phase tracker's counts of the latest observation.
    defending_steps: u32,
    reopen_count: u32,
}

/// What one step's inputs were.
struct StepInputsReceived {
    command: Vec<Vec2>,
    command_held: bool,
    received_ns: u64,
    observation: ObservationMsg,
}

impl PlantState {
    /// The world at the start of `mission` (of seed `seed`), no input yet.
    fn new(mission: &Mission, seed: u64) -> Self {
        let start = &mission.start;
        Self {
            ctx: mission.context.clone(),
            thetas: mission.initial_estimates(seed),
            slots: start.defenders.iter().map(|d| d.position).collect(),
            rates: vec![FormationRate::default(); start.defenders.len()],
            defenders: start.defenders.clone(),
            attackers: start.attackers.clone(),
            headings: Headings::at_start(
                &mission.context.plant,
                start.defenders.len(),
                start.formation.heading,
                &start.attackers,
                mission.context.protected.centre,
            ),
            params: start.attacker_params,
            held_command: HoldLast::new(),
            held_observation: HoldLast::new(),
            tally: MissionTally::default(),
            command_misses: Vec::new(),
            defending_steps: 0,
            reopen_count: 0,
        }
    }

    /// Waits for Command(k) until its deadline (holding the last one if it is late), then
    /// takes Observation(k) and the step's decisions, which came before the command.
    fn receive(
        &mut self,
        k: u64,
        ports: &mut PlantPorts,
        deadline: MonotonicTime,
    ) -> Result<Option<StepInputsReceived>> {
        let n = self.defenders.len();
        let arrived = match ports.commands.receive_step(k, deadline)? {
            Receive::Message(c) => Some(c.payload.to_commands()?),
            Receive::TimedOut => None,
            Receive::Terminated => return Ok(None),
        };
        let received_ns = if arrived.is_some() { MonotonicTime::now().as_nanos() } else { 0 };
        let command_held = arrived.is_none();
        if command_held {
            self.command_misses.push(k);
        }
        let command = self.held_command.update(k, arrived).cloned().unwrap_or_else(|| vec![Vec2::zeros(); n]);
        // Observation(k) and the decisions came before the command; wait briefly only.
        let soon = MonotonicTime::now() + Duration::from_millis(if command_held { 1 } else { 200 });
        let observation = match ports.observations.receive_step(k, soon)? {
            Receive::Message(o) => Some(o.payload),
            _ => None,
        };
        let observation = *self.held_observation.update(k, observation).context("no observation ever arrived")?;
        let sources: Vec<u32> = (0..n as u32).collect();
        for d in ports.decisions.collect_step(k, &sources, soon)?.messages {
            let d = d.payload.to_decision()?;
            self.thetas[d.defender] = d.theta_next;
            self.slots[d.defender] = d.slot;
            self.rates[d.defender] = d.rate;
        }
        Ok(Some(StepInputsReceived { command, command_held, received_ns, observation }))
    }

    /// Moves the world with the step's command and measures it as the World does.
    fn advance(&mut self, k: u64, inputs: &StepInputsReceived) -> Result<StepRecord> {
        let seen: Observation = inputs.observation.to_observation()?;
        let report = plant_step(
            &mut self.defenders,
            &mut self.attackers,
            &mut self.headings,
            &inputs.command,
            &self.params,
            &self.ctx,
        );
        let truth = check_outcome(&self.defenders, &self.attackers, &self.ctx);
        let record = StepRecord::measure(
            &StepInputs {
                step: k as u32 + 1,
                observation: &seen,
                defenders: &self.defenders,
                attackers: &self.attackers,
                estimates: &self.thetas,
                rates: &self.rates,
                slots: &self.slots,
                report: &report,
                truth: &truth,
            },
            &self.ctx,
        );
        self.tally.add(&record, &report, self.ctx.model.comm_radius);
        self.defending_steps = inputs.observation.defending_steps;
        self.reopen_count = inputs.observation.reopen_count;
        Ok(record)
    }
}

/// The plant process's life.
pub fn run(args: &StageArgs) -> Result<()> {
    let mut p = StageProcess::start(args)?;
    let mut ports = PlantPorts {
        commands: p.ports.command.subscriber()?,
        observations: p.ports.observation.subscriber()?,
        decisions: p.ports.decision.subscriber()?,
        world_out: p.ports.world_state.publisher(0)?,
        report_out: p.ports.step_report.publisher(0)?,
    };
    let mut start_gate = p.child.start_gate(&p.node)?;
    let connected =
        p.connect(&[&ports.commands, &ports.observations, &ports.decisions, &ports.world_out, &ports.report_out])?;
    if !connected {
        return p.finish(0);
    }
    p.ready()?;
    // Every other process has connected and warmed up when the supervisor says start.
    if !start_gate.wait()? {
        return p.finish(0);
    }
    let timing = p.constellation.timing.clone();
    let mut clock = StepClock::of(&timing);
    let mut state = PlantState::new(&p.mission, p.constellation.seed);
    let mut trajectory = TrajectoryWriter::create(&p.out.join("trajectory.csv"), &state.ctx, state.attackers.len())?;
    let mut final_status = status::STOPPED;
    let mut step = 0;
    // A soak goes on past the outcome; the first outcome is the run's.
    let mut soak_outcome: Option<u32> = None;
    while let Some(k) = clock.next_step() {
        step = k;
        p.beat(k)?;
        p.inject_faults(k);
        let header =
            ports.world_out.publish(k, &WorldStateMsg::new(&state.defenders, &state.attackers, status::RUNNING))?;
        let Some(inputs) = state.receive(k, &mut ports, clock.command_deadline())? else { break };
        let record = state.advance(k, &inputs)?;
        trajectory.write(&record)?;
        let outcome = decide_outcome(
            &TrueOutcome { breach: record.breach, surrounded: record.surrounded },
            record.phase,
            inputs.observation.defending_steps,
            record.step,
            record.true_swarm_centre,
            false,
            &state.ctx,
        );
        let mut now_status = outcome.map_or(status::RUNNING, status::of_outcome);
        if timing.soak && status::is_terminal(now_status) {
            soak_outcome.get_or_insert(now_status);
            now_status = status::RUNNING;
        }
        if now_status == status::RUNNING && timing.steps == Some(k + 1) {
            now_status = soak_outcome.unwrap_or(status::STEP_LIMIT);
        }
        let report = StepReportMsg {
            status: now_status,
            command_held: u32::from(inputs.command_held),
            world_published_ns: header.publish_time_ns,
            command_received_ns: inputs.received_ns,
        };
        ports.report_out.publish(k, &report)?;
        if status::is_terminal(now_status) {
            final_status = now_status;
            break;
        }
    }
    if final_status == status::STOPPED {
        ports.report_out.publish(step, &StepReportMsg { status: status::STOPPED, ..StepReportMsg::default() })?;
    }
    // Every stage winds down on the terminal world state.
    ports.world_out.publish(step + 1, &WorldStateMsg::new(&state.defenders, &state.attackers, final_status))?;
    trajectory.finish()?;
    write_summary(&p.out, &state, status::name(final_status), clock.misses())?;
    p.finish(step)
}

/// Writes `plant.json`.
fn write_summary(out: &Path, state: &PlantState, outcome: &str, clock_misses: (u64, Vec<u64>)) -> Result<()> {
    let summary = PlantSummary {
        mission: MissionSummary::new(
            outcome,
            &state.tally,
            state.defending_steps,
            state.reopen_count,
            state.defenders.len(),
            state.attackers.len(),
            state.params,
        ),
        command_misses: state.command_misses.len() as u64,
        command_missed_steps: state.command_misses.clone(),
        clock_misses: clock_misses.0,
        clock_missed_steps: clock_misses.1,
    };
    let path = out.join("plant.json");
    std::fs::write(&path, serde_json::to_string_pretty(&summary)? + "\n")
        .with_context(|| format!("cannot write {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::constellation::Constellation;
    use herding::world::SensingStage;

    #[test]
    fn a_plant_step_moves_the_world_and_measures_it_as_the_world_does() {
        let c = Constellation::default_embedded();
        let mission = c.mission().unwrap();
        let start = mission.start.clone();
        let n = start.defenders.len();
        let mut state = PlantState::new(&mission, c.seed);
        let mut sensing = SensingStage::new(&mission.context, start.attackers.len(), c.seed);
        let (observation, _) = sensing.observe(0, &start.defenders, &start.attackers, &mission.context);
        let message = ObservationMsg::from_observation(&observation).with_tracker(&sensing.tracker);
        let push = vec![Vec2::new(5.0, 0.0); n];
        let inputs = StepInputsReceived { command: push, command_held: false, received_ns: 1, observation: message };
        let record = state.advance(0, &inputs).unwrap();
        assert_eq!((record.step, state.tally.steps, state.defending_steps), (1, 1, 1));
        assert_eq!(record.estimates, state.thetas, "θ_i(k+1) of the latest decisions");
        assert!(state.defenders.iter().zip(&start.defenders).all(|(a, b)| a.position.x > b.position.x));
        assert_eq!(record.defenders, state.defenders.iter().map(|d| d.position).collect::<Vec<_>>());
        assert_eq!(state.tally.min_defender_distance, record.min_defender_distance);
        let second = state.advance(1, &inputs).unwrap();
        assert_eq!((second.step, state.tally.steps), (2, 2));
        assert!(state.tally.min_defender_distance <= record.min_defender_distance);
    }
}
