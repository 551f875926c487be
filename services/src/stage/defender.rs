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
use herding::formation::Formation;
use herding::negotiation::{EstimateMessage, neighbours_within};
use herding::world::stages::estimate_message;
use herding::world::{
    DefenderStage, DefenderStrategy, EstimateHistory, MissionContext, Observation, SensingStage, received_by,
    rejoin_estimate,
};
use herding_policy::choice::Strategy;
use herding_runtime::clock::MonotonicTime;
use herding_runtime::{BROADCAST_SENDER, Connect, LinkDelay, LinkLoss, LossModel, Receive, TopicSubscriber};

use super::next_message;
use crate::constellation::{Constellation, EstimateExchange, Mission};
use crate::messages::{Decision, DecisionMsg, EstimateBatchMsg, EstimateMsg, status};
use crate::process::{StageArgs, StageProcess};
use crate::stats::ProcessStats;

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

/// Defender i's step logic between its inputs and its outputs, without the ports: what
/// the defender process runs each step, and what `herd replay` runs on a recording's
/// inputs. Per step k: [`Self::observe`] the broadcast (or predict it from the last one
/// heard, where the seeded broadcast loss says it was missed), [`Self::decide`] (the
/// strategy and Estimate_i(k)), then [`Self::negotiate`] with the estimates that arrived
/// (the seeded link loss and link delay applied here, at the receiver).
pub struct DefenderLoop {
    i: usize,
    n: usize,
    ctx: MissionContext,
    strategy: Box<dyn DefenderStrategy>,
    initial: Formation,
    link_loss: LinkLoss,
    broadcast_loss: LinkLoss,
    predicts: bool,
    delay: LinkDelay,
    /// The longest incoming link delay, steps.
    horizon: u32,
    everyone_else: Vec<u32>,
    heard: EstimateHistory,
    last_heard: Option<Observation>,
    /// `None` until a restarted defender has rejoined.
    stage: Option<DefenderStage>,
}

/// One step's observation as defender i uses it, and whom it waits for.
pub struct Observed {
    /// The broadcast, or its prediction where it was missed.
    pub observation: Observation,
    /// The neighbours within r_com by the observed positions.
    pub sources: Vec<u32>,
    /// The senders whose estimates it collects (everyone else on late links).
    pub wait_for: Vec<u32>,
}

impl DefenderLoop {
    /// Defender `i` of `mission` with its own `strategy` (reset here for the mission); a
    /// `rejoining` defender (a restarted process) has no θ_i until [`Self::join`].
    pub fn new(
        i: usize,
        mission: &Mission,
        c: &Constellation,
        mut strategy: Box<dyn DefenderStrategy>,
        rejoining: bool,
    ) -> Self {
        let ctx = mission.context.clone();
        strategy.reset(&ctx);
        let n = mission.defenders();
        let initial = mission.initial_estimates(c.seed)[i];
        let faults = &mission.faults;
        let broadcast_loss = faults.broadcast_loss().clone();
        let predicts = !matches!(broadcast_loss.model(), LossModel::Lossless);
        let delay = faults.link_delay();
        // With late links, the estimates of every defender are kept as far back as the
        // longest incoming delay (a sender out of range now may be in range when its
        // estimate is due).
        let horizon = (0..n).filter(|&j| j != i).map(|j| delay.steps(j, i)).max().unwrap_or(0);
        Self {
            i,
            n,
            ctx,
            strategy,
            initial,
            link_loss: faults.link_loss().clone(),
            broadcast_loss,
            predicts,
            delay,
            horizon,
            everyone_else: (0..n as u32).filter(|&j| j as usize != i).collect(),
            heard: EstimateHistory::new(horizon),
            last_heard: None,
            stage: (!rejoining).then(|| DefenderStage::new(i, initial)),
        }
    }

    /// From now on `strategy` decides (reset for the mission first); θ_i and the
    /// negotiation's state are kept (`herd replay --from-step`).
    pub fn hand_over(&mut self, mut strategy: Box<dyn DefenderStrategy>) {
        strategy.reset(&self.ctx);
        self.strategy = strategy;
    }

    /// Whether the defender has a θ_i (false for a restarted one before it rejoined).
    pub fn joined(&self) -> bool {
        self.stage.is_some()
    }

    /// The observation of `step` as the defender uses it: the `broadcast`, or, if the
    /// seeded broadcast loss says it missed it, its prediction from the last one heard
    /// (one with nothing to predict from takes it as heard), as the World does.
    pub fn observe(&mut self, step: u64, broadcast: Observation, stats: &mut ProcessStats) -> Observed {
        let observation = match &self.last_heard {
            Some(last) if !self.broadcast_loss.delivered(step, BROADCAST_SENDER, self.i) => {
                stats.broadcasts_missed += 1;
                last.predicted(step as u32, self.ctx.model.dt)
            }
            _ => {
                if self.predicts {
                    self.last_heard = Some(broadcast.clone());
                }
                broadcast
            }
        };
        let sources = neighbours(self.i, &observation, self.ctx.model.comm_radius);
        let wait_for = if self.horizon > 0 { self.everyone_else.clone() } else { sources.clone() };
        Observed { observation, sources, wait_for }
    }

    /// A restarted defender's rejoin: θ_i is the mean of the estimates its neighbours
    /// sent at this step (θ_i(0) if none arrived).
    pub fn join(&mut self, observed: &Observed, arrived: &[EstimateMessage]) {
        let from_neighbours: Vec<EstimateMessage> =
            arrived.iter().filter(|m| observed.sources.contains(&(m.sender as u32))).copied().collect();
        self.stage = Some(DefenderStage::new(self.i, rejoin_estimate(&from_neighbours, self.initial)));
    }

    /// The strategy's decision: Estimate_i(k) (θ_i(k) and the neighbour count).
    ///
    /// # Panics
    ///
    /// Before a restarted defender has [`Self::join`]ed.
    pub fn decide(&mut self, observed: &Observed) -> EstimateMessage {
        let stage = self.stage.as_mut().expect("a defender decides once it has joined");
        stage.decide(&observed.observation, self.strategy.as_mut(), &self.ctx)
    }

    /// The negotiation of `step` with the neighbours' estimates that `arrived` (in
    /// sender order): those due now (each sender's of step k − d on a link d steps late;
    /// this incarnation heard only what came since it started), less the ones the
    /// seeded link loss drops, tallied per link in `stats` (late ones too).
    pub fn negotiate(
        &mut self,
        step: u64,
        observed: &Observed,
        arrived: Vec<EstimateMessage>,
        stats: &mut ProcessStats,
    ) -> Decision {
        let i = self.i;
        for &j in &observed.sources {
            if !arrived.iter().any(|m| m.sender == j as usize) {
                stats.link(j as usize, i).late += 1;
            }
        }
        self.heard.record(step as u32, arrived);
        let delay = self.delay;
        let due = self.heard.due(i, step as u32, self.n, 0, |j| delay.steps(j, i));
        let link_loss = &mut self.link_loss;
        let received = received_by(i, &due, &observed.observation, self.ctx.model.comm_radius, |from| {
            let delivered = link_loss.delivered(step - u64::from(delay.steps(from, i)), from, i);
            let tally = stats.link(from, i);
            if delivered {
                tally.delivered += 1
            } else {
                tally.lost += 1
            }
            delivered
        });
        let stage = self.stage.as_mut().expect("a defender negotiates once it has joined");
        Decision::from(&stage.negotiate(&received, &self.ctx))
    }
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
    let mut strategy = defender_strategy(c)?;
    let mut observations = p.ports.observation.subscriber()?;
    let mut inbox = EstimateInbox::open(&p)?;
    let estimate_out = p.ports.estimate.publisher(i as u32)?;
    let decision_out = p.ports.decision.publisher(i as u32)?;
    if !p.connect(&[&observations, inbox.port(), &estimate_out, &decision_out])? {
        return p.finish(0);
    }
    p.stats.warm_up_us = Some(warm_up(i, &p.mission, c, strategy.as_mut())?.as_micros() as u64);
    p.ready()?;
    let timing = &p.constellation.timing;
    let window = match timing.estimate_exchange {
        EstimateExchange::Direct => timing.input_wait(timing.negotiation_window, 1),
        EstimateExchange::Relay => timing.relayed_estimates_wait(),
    };
    let mut defender = DefenderLoop::new(i, &p.mission, &p.constellation, strategy, p.child.restarts > 0);
    let mut step = 0;
    while let Some(message) = next_message(&mut observations)? {
        step = message.header.step;
        p.beat(step)?;
        if status::is_terminal(message.payload.status) {
            break;
        }
        let observed = defender.observe(step, message.payload.to_observation()?, &mut p.stats);
        let deadline = MonotonicTime::now() + window;
        let arrived = if defender.joined() {
            let own = defender.decide(&observed);
            p.inject_faults(step);
            estimate_out.publish(step, &EstimateMsg::from_message(&own))?;
            inbox.collect(step, &observed.wait_for, deadline)?
        } else {
            let arrived = inbox.collect(step, &observed.wait_for, deadline)?;
            p.stats.joined_at = Some(step);
            defender.join(&observed, &arrived);
            let own = defender.decide(&observed);
            p.inject_faults(step);
            estimate_out.publish(step, &EstimateMsg::from_message(&own))?;
            arrived
        };
        let decision = defender.negotiate(step, &observed, arrived, &mut p.stats);
        decision_out.publish(step, &DecisionMsg::from_decision(&decision))?;
    }
    p.finish(step)
}

/// A defender's strategy as the constellation names it (the baselines run in process only).
pub fn defender_strategy(c: &Constellation) -> Result<Box<dyn DefenderStrategy>> {
    let model = c.model.as_deref();
    let Some(strategy) = Strategy::load(c.strategy, model)
        .with_context(|| format!("cannot build the {} strategy", c.strategy.name()))?
        .instance()
    else {
        bail!("the {} baseline runs in process only (herd sim, herd eval, herd experiment compare)", c.strategy.name())
    };
    Ok(strategy)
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
