//! A defender process: one [`DefenderStage`] with its own copy of the strategy.
//!
//! ```text
//! Observation(k) (or, if the seeded broadcast loss says it missed it, its prediction
//!                from the last one heard)
//!                -> decide: a_i, Estimate_i(k) out
//!                -> collect the neighbours' Estimate_j(k) within the negotiation window
//!                   (late ones count as lost), drop lost ones with the seeded LinkLoss
//!                   (straight from the defenders, or from the exchange's batch:
//!                   `timing.estimate_exchange`); on links d steps late (`link_delay`)
//!                   the estimate of step k − d is the one due
//!                -> negotiate: θ_i(k+1), slot -> Decision_i(k) out
//! ```
//!
//! The neighbours' messages are handed to the negotiation in sender order, as the
//! in-process World hands them, so that the sums are the same to the last bit.
//! A restarted defender rejoins at the first observation it sees: its θ_i is the mean of
//! the estimates its neighbours sent at that step (θ_i(0) if none arrived).

use std::time::Instant;

use anyhow::{Context, Result, bail};
use herding::negotiation::{EstimateMessage, neighbours_within};
use herding::world::stages::estimate_message;
use herding::world::{
    DefenderStage, DefenderStrategy, EstimateHistory, Observation, SensingStage, received_by, rejoin_estimate,
};
use herding_policy::choice::Strategy;
use herding_runtime::clock::MonotonicTime;
use herding_runtime::{BROADCAST_SENDER, Connect, LinkLoss, LossModel, Receive, TopicSubscriber};

use super::next_message;
use crate::constellation::{Constellation, EstimateExchange, Mission};
use crate::messages::{Decision, DecisionMsg, EstimateBatchMsg, EstimateMsg, status};
use crate::process::{StageArgs, StageProcess};

/// The neighbours of `i` within r_com by the observed positions (what it waits for).
pub fn neighbours(i: usize, observation: &Observation, comm_radius: f64) -> Vec<u32> {
    neighbours_within(i, observation.defenders.iter().map(|d| d.position), comm_radius).map(|j| j as u32).collect()
}

/// Where a defender's neighbours' estimates come from (`timing.estimate_exchange`).
enum EstimateInbox {
    /// Straight from every defender's Estimate_i(k).
    Direct(TopicSubscriber<EstimateMsg>),
    /// From the exchange's EstimateBatch(k).
    Relayed(TopicSubscriber<EstimateBatchMsg>),
}

impl EstimateInbox {
    fn open(p: &StageProcess) -> Result<Self> {
        let timing = &p.constellation.timing;
        // The batch topic is open exactly where the estimates are relayed.
        Ok(match &p.ports.estimate_batch {
            Some(batches) => {
                let mut batch = batches.subscriber()?;
                batch.set_wait_mode(timing.collect_wait_mode());
                Self::Relayed(batch)
            }
            None => {
                let mut estimates = p.ports.estimate.subscriber()?;
                estimates.set_wait_mode(timing.collect_wait_mode());
                Self::Direct(estimates)
            }
        })
    }

    fn port(&self) -> &dyn Connect {
        match self {
            Self::Direct(s) => s,
            Self::Relayed(s) => s,
        }
    }

    /// The estimates of `step` from `sources` that arrive before `deadline`, in sender
    /// order (the relayed batch comes sorted).
    fn collect(&mut self, step: u64, sources: &[u32], deadline: MonotonicTime) -> Result<Vec<EstimateMessage>> {
        match self {
            Self::Direct(subscriber) => {
                let collected = subscriber.collect_step(step, sources, deadline)?;
                let mut messages: Vec<EstimateMessage> =
                    collected.messages.iter().map(|m| m.payload.to_message()).collect::<Result<_, _>>()?;
                messages.sort_by_key(|m| m.sender);
                Ok(messages)
            }
            Self::Relayed(subscriber) => match subscriber.receive_step(step, deadline)? {
                Receive::Message(batch) => Ok(batch.payload.from_sources(sources)?),
                Receive::TimedOut | Receive::Terminated => Ok(Vec::new()),
            },
        }
    }
}

/// One throwaway step of defender `i` on the mission's start: a decision and a
/// negotiation with its neighbours' initial estimates, on a sensing and a stage of its
/// own and the defender's `strategy`, which the caller then `reset`s for the mission
/// (the trait's contract: `reset` starts a new mission), so that the run's trajectory
/// stays the in-process World's. It is made after the defender has connected its ports
/// and before it reports ready (the plant begins when every process is ready), so that
/// the first use of the code and data (allocations, the policy's first inference) is
/// not paid in step 0. It is cheap (0.1-0.3 ms); most of the cold first step (172 ms in
/// a 50 + 20 soak with locked memory) was the mapping of shared memory that
/// [`StageProcess::connect`] now does up front.
///
/// Returns how long it took.
pub fn warm_up(
    i: usize,
    mission: &Mission,
    c: &Constellation,
    strategy: &mut dyn DefenderStrategy,
) -> Result<std::time::Duration> {
    let began = Instant::now();
    let ctx = &mission.context;
    strategy.reset(ctx);
    let mut sensing = SensingStage::new(ctx, mission.attackers(), c.seed);
    let (observation, _) = sensing.observe(0, &mission.start.defenders, &mission.start.attackers, ctx);
    let initial = mission.initial_estimates(c.seed);
    let mut stage = DefenderStage::new(i, initial[i]);
    let own = stage.decide(&observation, strategy, ctx);
    let mut arrived = vec![own];
    for j in neighbours(i, &observation, ctx.model.comm_radius) {
        let j = j as usize;
        arrived.push(estimate_message(j, &initial[j], &observation.defenders, ctx.model.comm_radius));
    }
    let encoded: Vec<EstimateMsg> = arrived.iter().map(EstimateMsg::from_message).collect();
    let decoded: Vec<EstimateMessage> = encoded.iter().map(EstimateMsg::to_message).collect::<Result<_, _>>()?;
    let received = received_by(i, &decoded[1..], &observation, ctx.model.comm_radius, |_| true);
    let decision = Decision::from(&stage.negotiate(&received, ctx));
    std::hint::black_box(DecisionMsg::from_decision(&decision));
    Ok(began.elapsed())
}

/// The defender process's life (`--index i`).
pub fn run(args: &StageArgs) -> Result<()> {
    let Some(i) = args.index else { bail!("a defender needs --index i") };
    let mut p = StageProcess::start(args)?;
    let n = p.mission.defenders();
    if i >= n {
        bail!("--index {i} is out of range: the constellation has {n} defenders");
    }
    let c = &p.constellation;
    let model = c.model.as_deref();
    let Some(mut strategy) = Strategy::load(c.strategy, model)
        .with_context(|| format!("cannot build the {} strategy", c.strategy.name()))?
        .instance()
    else {
        bail!("the {} baseline runs in process only (herd sim, herd eval, herd experiment compare)", c.strategy.name())
    };
    let mut observations = p.ports.observation.subscriber()?;
    let mut inbox = EstimateInbox::open(&p)?;
    let estimate_out = p.ports.estimate.publisher(i as u32)?;
    let decision_out = p.ports.decision.publisher(i as u32)?;
    if !p.connect(&[&observations, inbox.port(), &estimate_out, &decision_out])? {
        return p.finish(0);
    }
    p.stats.warm_up_us = Some(warm_up(i, &p.mission, c, strategy.as_mut())?.as_micros() as u64);
    p.ready()?;
    let ctx = p.mission.context.clone();
    strategy.reset(&ctx);
    let initial = p.mission.initial_estimates(c.seed)[i];
    let timing = &p.constellation.timing;
    let window = match timing.estimate_exchange {
        EstimateExchange::Direct => timing.input_wait(timing.negotiation_window, 1),
        EstimateExchange::Relay => timing.relayed_estimates_wait(),
    };
    let faults = &p.mission.faults;
    let mut link_loss: LinkLoss = faults.link_loss().clone();
    let mut broadcast_loss: LinkLoss = faults.broadcast_loss().clone();
    let predicts = !matches!(broadcast_loss.model(), LossModel::Lossless);
    let delay = faults.link_delay();
    // With late links, the estimates of every defender are kept as far back as the
    // longest incoming delay (a sender out of range now may be in range when its
    // estimate is due).
    let horizon = (0..n).filter(|&j| j != i).map(|j| delay.steps(j, i)).max().unwrap_or(0);
    let everyone_else: Vec<u32> = (0..n as u32).filter(|&j| j as usize != i).collect();
    let mut heard = EstimateHistory::new(horizon);
    let mut last_heard: Option<Observation> = None;
    let rejoining = p.child.restarts > 0;
    let mut stage = (!rejoining).then(|| DefenderStage::new(i, initial));
    let r_com = ctx.model.comm_radius;
    let mut step = 0;
    while let Some(message) = next_message(&mut observations)? {
        step = message.header.step;
        p.beat(step)?;
        if status::is_terminal(message.payload.status) {
            break;
        }
        let broadcast = message.payload.to_observation()?;
        // A defender that missed the broadcast predicts it from the last one it heard (one
        // with nothing to predict from takes it as heard), as the World does.
        let observation = match &last_heard {
            Some(last) if !broadcast_loss.delivered(step, BROADCAST_SENDER, i) => {
                p.stats.broadcasts_missed += 1;
                last.predicted(step as u32, ctx.model.dt)
            }
            _ => {
                if predicts {
                    last_heard = Some(broadcast.clone());
                }
                broadcast
            }
        };
        let sources = neighbours(i, &observation, r_com);
        let wait_for = if horizon > 0 { &everyone_else } else { &sources };
        let deadline = MonotonicTime::now() + window;
        let (own, arrived) = match stage.as_mut() {
            Some(stage) => {
                let own = stage.decide(&observation, strategy.as_mut(), &ctx);
                p.inject_faults(step);
                estimate_out.publish(step, &EstimateMsg::from_message(&own))?;
                (stage, inbox.collect(step, wait_for, deadline)?)
            }
            None => {
                let arrived = inbox.collect(step, wait_for, deadline)?;
                p.stats.joined_at = Some(step);
                let from_neighbours: Vec<EstimateMessage> =
                    arrived.iter().filter(|m| sources.contains(&(m.sender as u32))).copied().collect();
                let joined = stage.insert(DefenderStage::new(i, rejoin_estimate(&from_neighbours, initial)));
                let own = joined.decide(&observation, strategy.as_mut(), &ctx);
                p.inject_faults(step);
                estimate_out.publish(step, &EstimateMsg::from_message(&own))?;
                (joined, arrived)
            }
        };
        for &j in &sources {
            if !arrived.iter().any(|m| m.sender == j as usize) {
                p.stats.link(j as usize, i).late += 1;
            }
        }
        // The estimates due now: each sender's of step k − d on a link d steps late (this
        // incarnation heard only what came since it started).
        heard.record(step as u32, arrived);
        let due = heard.due(i, step as u32, n, 0, |j| delay.steps(j, i));
        let stats = &mut p.stats;
        let received = received_by(i, &due, &observation, r_com, |from| {
            let delivered = link_loss.delivered(step - u64::from(delay.steps(from, i)), from, i);
            let tally = stats.link(from, i);
            if delivered {
                tally.delivered += 1
            } else {
                tally.lost += 1
            }
            delivered
        });
        let decision = Decision::from(&own.negotiate(&received, &ctx));
        decision_out.publish(step, &DecisionMsg::from_decision(&decision))?;
    }
    p.finish(step)
}

#[cfg(test)]
mod tests {
    use super::*;
    use herding::dynamics::Robot;
    use herding::formation::Formation;
    use herding::math::vec2;
    use herding::scripted::ScriptedStrategy;
    use herding::sensing::SwarmEstimate;
    use herding::world::Phase;

    #[test]
    fn a_defender_waits_for_the_neighbours_within_r_com_only() {
        let at = |x: f64| Robot { position: vec2(x, 0.0), velocity: vec2(0.0, 0.0) };
        let observation = Observation {
            step: 0,
            defenders: vec![at(0.0), at(5.0), at(5.5), at(-2.0)],
            swarm: SwarmEstimate::default(),
            surrounded: false,
            phase: Phase::Defending,
        };
        assert_eq!(neighbours(0, &observation, 5.0), vec![1, 3]);
        assert_eq!(neighbours(2, &observation, 5.0), vec![1]);
    }

    #[test]
    fn a_restarted_defender_rejoins_at_its_neighbours_mean_or_its_start() {
        let theta = |x: f64, chord: f64| Formation { centroid: vec2(x, 0.0), heading: 0.0, chord, opening: 2.0 };
        let message = |sender, t| EstimateMessage { sender, theta: t, neighbour_count: 2 };
        let joined = rejoin_estimate(&[message(1, theta(2.0, 1.0)), message(3, theta(4.0, 2.0))], theta(0.0, 3.0));
        assert!((joined.centroid - vec2(3.0, 0.0)).norm() < 1e-12 && (joined.chord - 1.5).abs() < 1e-12);
        assert_eq!(rejoin_estimate(&[], theta(0.0, 3.0)), theta(0.0, 3.0));
    }

    #[test]
    fn the_warm_up_leaves_the_strategy_as_a_fresh_mission_finds_it() {
        let c = Constellation::default_embedded();
        let mission = c.mission().unwrap();
        // The scripted strategy keeps per-defender modes: after the warm-up and a reset, the
        // first real decision equals a never-warmed copy's.
        let mut warmed = ScriptedStrategy::default();
        warm_up(2, &mission, &c, &mut warmed).unwrap();
        warmed.reset(&mission.context);
        let mut fresh = ScriptedStrategy::default();
        fresh.reset(&mission.context);
        let mut sensing = SensingStage::new(&mission.context, mission.attackers(), c.seed);
        let (observation, _) = sensing.observe(0, &mission.start.defenders, &mission.start.attackers, &mission.context);
        let own = mission.initial_estimates(c.seed)[2];
        assert_eq!(warmed.decide(2, &observation, &own), fresh.decide(2, &observation, &own));
    }
}
