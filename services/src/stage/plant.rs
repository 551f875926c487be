//! The plant process: it owns the true world (defenders, attackers, the attackers'
//! hidden parameters, the outcome) and paces the constellation.
//!
//! ```text
//! step k: WorldState(k) out -> wait Command(k) (deadline; hold the last one if late)
//!         -> plant_step -> check_outcome -> decide_outcome (phase and defending steps
//!            from Observation(k)) -> trajectory row -> StepReport(k) out
//! ```
//!
//! At the end it publishes a terminal WorldState so that every stage winds down, and
//! writes `trajectory.csv` and `plant.json` into the run folder.

use std::io::{BufWriter, Write};
use std::path::Path;
use std::time::Duration;

use anyhow::{Context, Result};
use herding::connectivity::communication_graph_connected;
use herding::dynamics::Robot;
use herding::formation::Formation;
use herding::math::Vec2;
use herding::metrics::min_pairwise_distance;
use herding::sensing::SwarmEstimate;
use herding::world::stages::{check_outcome, decide_outcome, plant_step};
use herding::world::{Observation, Phase};
use herding_runtime::clock::MonotonicTime;
use herding_runtime::{Clock, HoldLast, LockstepClock, RealtimeClock, Receive};
use serde::{Deserialize, Serialize};

use crate::constellation::TimingMode;
use crate::messages::{ObservationMsg, StepReportMsg, WorldStateMsg, status};
use crate::process::{StageArgs, StageProcess};
use crate::trajectory::{self, TrajectoryRow};

/// `plant.json`: the mission as the plant saw it.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PlantSummary {
    /// "delivered", "breach", "timeout", "step-limit" or "stopped".
    pub outcome: String,
    pub steps: u32,
    pub defending_steps: u32,
    pub reopen_count: u32,
    pub first_surround_step: Option<u32>,
    pub min_defender_distance: f64,
    pub barrier_crossings: u32,
    pub obstacle_penetrations: u32,
    pub connected_fraction: f64,
    pub defenders: usize,
    pub attackers: usize,
    /// Steps whose command missed its deadline (the last command was held).
    pub command_misses: u64,
    pub command_missed_steps: Vec<u64>,
    /// Steps that overran the realtime clock's deadline.
    pub clock_misses: u64,
    pub clock_missed_steps: Vec<u64>,
}

impl PlantSummary {
    /// Reads `plant.json` of the run folder `out`.
    pub fn read(out: &Path) -> Result<Self> {
        let path = out.join("plant.json");
        let text = std::fs::read_to_string(&path).with_context(|| format!("cannot read {}", path.display()))?;
        Ok(serde_json::from_str(&text)?)
    }
}

enum StepClock {
    Lockstep(LockstepClock),
    Realtime(RealtimeClock),
}

impl StepClock {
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
}

/// The plant process's life.
pub fn run(args: &StageArgs) -> Result<()> {
    let mut p = StageProcess::start(args)?;
    let (n, m) = (p.mission.defenders(), p.mission.attackers());
    let mut commands = p.ports.command.subscriber()?;
    let mut observations = p.ports.observation.subscriber()?;
    let mut decisions = p.ports.decision.subscriber()?;
    let world_out = p.ports.world_state.publisher(0)?;
    let report_out = p.ports.step_report.publisher(0)?;
    let mut start_gate = p.child.start_gate(&p.node)?;
    if !p.connect(&[&commands, &observations, &decisions, &world_out, &report_out])? {
        return p.finish(0);
    }
    p.ready()?;
    // Every other process has connected and warmed up when the supervisor says start.
    if !start_gate.wait()? {
        return p.finish(0);
    }
    let ctx = p.mission.context.clone();
    let timing = p.constellation.timing.clone();
    let steps_limit = timing.steps;
    let mut clock = match timing.mode {
        TimingMode::Lockstep => {
            StepClock::Lockstep(LockstepClock::new(steps_limit).with_stall_timeout(timing.input_wait(0.0, 4)))
        }
        TimingMode::Realtime => StepClock::Realtime(RealtimeClock::new(timing.rate_hz, steps_limit)),
    };
    let start = p.mission.start.clone();
    let mut defenders: Vec<Robot> = start.defenders.clone();
    let mut attackers: Vec<Robot> = start.attackers.clone();
    let params = start.attacker_params;
    let initial = p.mission.initial_estimates(p.constellation.seed);
    let csv_path = p.out.join("trajectory.csv");
    let file = std::fs::File::create(&csv_path).with_context(|| format!("cannot write {}", csv_path.display()))?;
    let mut csv = BufWriter::new(file);
    writeln!(csv, "{}", trajectory::header(n, m))?;

    let mut held_command: HoldLast<Vec<Vec2>> = HoldLast::new();
    let mut held_observation: HoldLast<ObservationMsg> = HoldLast::new();
    let mut thetas: Vec<Formation> = initial.clone();
    let mut slots: Vec<Vec2> = defenders.iter().map(|d| d.position).collect();
    let mut summary = PlantSummary {
        outcome: status::name(status::RUNNING).into(),
        min_defender_distance: f64::INFINITY,
        defenders: n,
        attackers: m,
        ..PlantSummary::default()
    };
    let mut connected_steps = 0_u32;
    let mut final_status = status::STOPPED;
    let sources: Vec<u32> = (0..n as u32).collect();
    let mut step = 0;
    // A soak goes on past the outcome; the first outcome is the run's.
    let mut soak_outcome: Option<u32> = None;
    while let Some(k) = clock.next_step() {
        step = k;
        p.beat(k)?;
        let header = world_out.publish(k, &WorldStateMsg::new(&defenders, &attackers, status::RUNNING))?;
        p.injected_delay(k);
        let arrived = match commands.receive_step(k, clock.command_deadline())? {
            Receive::Message(c) => Some(c.payload.to_commands()?),
            Receive::TimedOut => None,
            Receive::Terminated => break,
        };
        let received_ns = if arrived.is_some() { MonotonicTime::now().as_nanos() } else { 0 };
        let command_held = arrived.is_none();
        if command_held {
            summary.command_misses += 1;
            summary.command_missed_steps.push(k);
        }
        let u = held_command.update(k, arrived).cloned().unwrap_or_else(|| vec![Vec2::zeros(); n]);
        // Observation(k) and the decisions came before the command; wait briefly only.
        let soon = MonotonicTime::now() + Duration::from_millis(if command_held { 1 } else { 200 });
        let observation = match observations.receive_step(k, soon)? {
            Receive::Message(o) => Some(o.payload),
            _ => None,
        };
        let observation = *held_observation.update(k, observation).context("no observation ever arrived")?;
        for d in decisions.collect_step(k, &sources, soon)?.messages {
            let d = d.payload.to_decision()?;
            thetas[d.defender] = d.theta_next;
            slots[d.defender] = d.slot;
        }
        let seen: Observation = observation.to_observation()?;

        let report = plant_step(&mut defenders, &mut attackers, &u, &params, &ctx);
        let truth = check_outcome(&defenders, &attackers, &ctx);
        let steps = k as u32 + 1;
        summary.steps = steps;
        if truth.surrounded && summary.first_surround_step.is_none() {
            summary.first_surround_step = Some(steps);
        }
        summary.barrier_crossings += report.barrier_crossings;
        summary.obstacle_penetrations += report.obstacle_penetrations;
        let positions: Vec<Vec2> = defenders.iter().map(|d| d.position).collect();
        summary.min_defender_distance = summary.min_defender_distance.min(min_pairwise_distance(&positions));
        if communication_graph_connected(&positions, ctx.model.comm_radius) {
            connected_steps += 1;
        }
        summary.defending_steps = observation.defending_steps;
        summary.reopen_count = observation.reopen_count;
        let phase = if observation.phase == 0 { Phase::Defending } else { Phase::Guiding };
        let outcome = decide_outcome(
            &truth,
            phase,
            observation.defending_steps,
            steps,
            SwarmEstimate::exact(&attackers).centre,
            false,
            &ctx,
        );
        let estimated: Vec<Vec2> = seen.swarm.attackers.iter().map(|a| a.position).collect();
        let row = TrajectoryRow {
            step: steps,
            phase,
            defenders: &defenders,
            attackers: &attackers,
            estimated: &estimated,
            estimates: &thetas,
            slots: &slots,
            surrounded_flag: seen.surrounded,
            surrounded: truth.surrounded,
            breach: truth.breach,
        };
        writeln!(csv, "{}", row.render(&ctx.protected, &ctx.safe))?;
        let mut now_status = outcome.map_or(status::RUNNING, status::of_outcome);
        if timing.soak && status::is_terminal(now_status) {
            soak_outcome.get_or_insert(now_status);
            now_status = status::RUNNING;
        }
        if now_status == status::RUNNING && steps_limit == Some(k + 1) {
            now_status = soak_outcome.unwrap_or(status::STEP_LIMIT);
        }
        report_out.publish(
            k,
            &StepReportMsg {
                status: now_status,
                command_held: u32::from(command_held),
                world_published_ns: header.publish_time_ns,
                command_received_ns: received_ns,
            },
        )?;
        if status::is_terminal(now_status) {
            final_status = now_status;
            break;
        }
    }
    if final_status == status::STOPPED {
        report_out.publish(step, &StepReportMsg { status: status::STOPPED, ..StepReportMsg::default() })?;
    }
    // Every stage winds down on the terminal world state.
    world_out.publish(step + 1, &WorldStateMsg::new(&defenders, &attackers, final_status))?;
    csv.flush()?;
    summary.outcome = status::name(final_status).into();
    summary.connected_fraction = if summary.steps == 0 { 1.0 } else { connected_steps as f64 / summary.steps as f64 };
    if let StepClock::Realtime(c) = &clock {
        summary.clock_misses = c.misses();
        summary.clock_missed_steps = c.missed_steps().to_vec();
    }
    let path = p.out.join("plant.json");
    std::fs::write(&path, serde_json::to_string_pretty(&summary)? + "\n")
        .with_context(|| format!("cannot write {}", path.display()))?;
    p.finish(step)
}
