//! Sequential swarms (SPEC.md §11 pattern-seq; paper §V-F and Fig. 10 (c)): a later swarm
//! appears `[start] swarm_delay_s` after the swarm the team holds is first surrounded. The
//! team's guiding loop then re-opens toward it with a gap of π/3 ([`Reopening`]) and is
//! guided toward it, carrying the swarm it holds; once the swarm met is inside the ring
//! the two are one swarm, and the team's strategy decides again, for the merged swarm
//! (a World of the team and every swarm so far, rebuilt from the robots' states and the
//! defenders' estimates). Any number of later swarms, one after the other.
//!
//! ```text
//! hold swarm 0 --surrounded, + delay--> swarm 1 appears --team guiding--> re-opened toward it
//!   --swarm 1 inside the ring--> one World of the team and swarms 0 and 1 (defending) --> ...
//! ```
//!
//! Until it merges, a swarm that appeared flocks on its own: it reacts to the team's
//! defenders and strings as the held swarm does, and the two swarms do not see each other.

use std::f64::consts::PI;

use crate::dynamics::Robot;
use crate::formation::Formation;
use crate::geometry::Disk;
use crate::math::{Real, Vec2, bearing};
use crate::outcome::breached;
use crate::plant::Headings;
use crate::scenario::{InitKind, InitialState, Scenario};

use super::stages::{self, DefenderStrategy, LinkDelivery, Reopening};
use super::{Outcome, Phase, StepRecord, World, WorldOptions};

/// The gap the loop re-opens to toward a swarm that appeared (paper §V-F: π/3).
pub const REOPENED_GAP: Real = PI / 3.0;

/// The swarm met merges with the held one when its centre comes this many ring radii
/// (the defenders' mean distance from their centre) from the ring's centre
/// **(choice: the paper says "once the two swarms merge")**.
pub const MERGE_REACH: Real = 1.0;

/// A swarm that appeared and has not merged with the one the team holds.
#[derive(Clone, Debug)]
pub struct ArrivingSwarm {
    /// Its robots' true states.
    pub attackers: Vec<Robot>,
    /// Their headings (unicycles; empty for the double integrator).
    headings: Headings,
    /// The step it appeared.
    pub appeared_at: u32,
}

impl ArrivingSwarm {
    /// Its centre, m.
    pub fn centre(&self) -> Vec2 {
        centre_of(&self.attackers)
    }
}

/// A mission of one team against swarms that come one after the other.
pub struct SequentialWorld {
    /// The team and the swarms it holds (rebuilt at every merge; its `step` is the mission's).
    pub world: World,
    /// The swarm that appeared and has not merged yet.
    pub arriving: Option<ArrivingSwarm>,
    /// The later swarms that have not appeared yet, in order.
    pub waiting: Vec<Vec<Robot>>,
    /// The step the swarm held now was first surrounded (None before; again None after a merge).
    pub surrounded_at: Option<u32>,
    /// How many swarms merged into the held one.
    pub merges: u32,
    /// How the mission ended (None while it runs).
    pub outcome: Option<Outcome>,
    scenario: Scenario,
    init: InitKind,
    seed: u64,
    delay_steps: u32,
}

/// The seed of the World rebuilt at merge `k` (k ≥ 1): distinct sensing-noise streams.
fn merge_seed(seed: u64, k: u32) -> u64 {
    seed.wrapping_add(u64::from(k).wrapping_mul(0xD1B5_4A32_D192_ED03))
}

fn centre_of(robots: &[Robot]) -> Vec2 {
    robots.iter().map(|r| r.position).sum::<Vec2>() / robots.len().max(1) as Real
}

/// The scenario of the team against `attackers` attackers as one swarm.
fn one_swarm(scenario: &Scenario, attackers: usize) -> Scenario {
    let mut s = scenario.clone();
    s.attacker_count = attackers;
    s.start.swarms = 1;
    s.start.swarm_delay = None;
    s
}

impl SequentialWorld {
    /// The mission of `scenario` from `start`, whose [`InitialState::waves`] name the later
    /// swarms; the team starts against the attackers of no wave.
    pub fn new(scenario: &Scenario, start: &InitialState, seed: u64, options: WorldOptions) -> Self {
        let later = |j: usize| start.waves.iter().any(|w| w.contains(&j));
        let first: Vec<Robot> = (0..start.attackers.len()).filter(|&j| !later(j)).map(|j| start.attackers[j]).collect();
        let waiting = start.waves.iter().map(|w| w.iter().map(|&j| start.attackers[j]).collect()).collect();
        let part = InitialState { attackers: first, groups: Vec::new(), waves: Vec::new(), ..start.clone() };
        let world = World::new(&one_swarm(scenario, part.attackers.len()), part, seed, options);
        let delay = scenario.start.swarm_delay.unwrap_or(0.0);
        Self {
            world,
            arriving: None,
            waiting,
            surrounded_at: None,
            merges: 0,
            outcome: None,
            scenario: scenario.clone(),
            init: start.init,
            seed,
            delay_steps: (delay / scenario.model.dt).round() as u32,
        }
    }

    /// Steps taken so far.
    pub fn step_count(&self) -> u32 {
        self.world.step
    }

    /// One step: the next swarm appears when its time has come, the loop re-opens toward
    /// a swarm that appeared while the team guides, the team and every swarm move, and a
    /// swarm inside the ring merges (`strategy` is reset for the merged mission). The step's
    /// record is [`combined_record`](Self::combined_record) (None on the step of a merge).
    pub fn step(&mut self, strategy: &mut dyn DefenderStrategy, links: &mut dyn LinkDelivery) {
        debug_assert!(self.outcome.is_none(), "stepping a finished mission");
        let due = self.surrounded_at.is_some_and(|at| self.world.step >= at + self.delay_steps);
        if self.arriving.is_none() && due && !self.waiting.is_empty() {
            let attackers = self.waiting.remove(0);
            let plant = &self.world.context.plant;
            let headings = Headings::at_start(plant, 0, 0.0, &attackers, self.world.context.protected.centre);
            self.arriving = Some(ArrivingSwarm { attackers, headings, appeared_at: self.world.step });
        }
        let reopening = self.arriving.as_ref().map(|a| Reopening { toward: a.centre(), gap: REOPENED_GAP });
        if reopening.is_some() && self.world.tracker().phase == Phase::Guiding {
            self.world.reopen(reopening);
        }
        let observation = self.world.observe();
        let decided = self.world.decide(&observation, strategy, links);
        if let Some(arriving) = &mut self.arriving {
            let moved = self.world.advance_defenders(decided);
            let w = &self.world;
            stages::move_attackers(
                &w.defenders,
                &mut arriving.attackers,
                &mut arriving.headings,
                &w.attacker_params,
                &w.context,
                &[],
            );
            self.world.advance_attackers(&observation, &moved, &[]);
        } else {
            self.world.advance(&observation, decided);
        }
        self.settle(strategy);
    }

    /// After a step: the first surround, a breach by the swarm that appeared, the World's
    /// outcome (a delivery does not end the mission while a swarm is still to come: the
    /// next one comes at once), and the merge.
    fn settle(&mut self, strategy: &mut dyn DefenderStrategy) {
        let record = self.world.last.as_ref().expect("a World that stepped has a record");
        if record.surrounded && self.surrounded_at.is_none() {
            self.surrounded_at = Some(self.world.step);
        }
        let protected = self.world.context.protected;
        if let Some(arriving) = &self.arriving {
            let positions: Vec<Vec2> = arriving.attackers.iter().map(|a| a.position).collect();
            if breached(&positions, &protected) {
                self.outcome = Some(Outcome::Breach);
                return;
            }
        }
        let more_to_come = self.arriving.is_some() || !self.waiting.is_empty();
        match self.world.outcome {
            Some(Outcome::Delivered) if more_to_come => {
                self.world.outcome = None;
                let now = self.world.step;
                self.surrounded_at = Some(now.saturating_sub(self.delay_steps));
            }
            Some(outcome) => {
                self.outcome = Some(outcome);
                return;
            }
            None => {}
        }
        if self.arriving.as_ref().is_some_and(|a| self.inside_ring(a.centre())) {
            self.merge(strategy);
        }
    }

    /// Whether `point` lies within the ring's reach: closer to the defenders' centre than
    /// [`MERGE_REACH`] times their mean distance from it.
    fn inside_ring(&self, point: Vec2) -> bool {
        let d = &self.world.defenders;
        let centre = centre_of(d);
        let radius = d.iter().map(|r| (r.position - centre).norm()).sum::<Real>() / d.len().max(1) as Real;
        (point - centre).norm() <= MERGE_REACH * radius
    }

    /// The swarm that appeared joins the held one: one World of the team (its robots and
    /// estimates, each θ_i now facing the merged swarm) against both, defending, its step,
    /// defending steps and totals carried over.
    fn merge(&mut self, strategy: &mut dyn DefenderStrategy) {
        let arriving = self.arriving.take().expect("a swarm to merge");
        let old = &self.world;
        let mut attackers = old.attackers.clone();
        attackers.extend(arriving.attackers);
        let swarm_centre = centre_of(&attackers);
        let estimates: Vec<_> = old
            .estimates()
            .into_iter()
            .map(|theta| Formation { heading: bearing(swarm_centre - theta.centroid), ..theta })
            .collect();
        let start = InitialState {
            formation: estimates[0],
            defenders: old.defenders.clone(),
            attackers,
            attacker_params: old.attacker_params,
            safe: old.context.safe,
            obstacles: old.context.obstacles.clone(),
            init: self.init,
            groups: Vec::new(),
            waves: Vec::new(),
        };
        self.merges += 1;
        let scenario = one_swarm(&self.scenario, start.attackers.len());
        let mut merged = World::new(&scenario, start, merge_seed(self.seed, self.merges), old.options);
        for (stage, theta) in merged.defender_stages.iter_mut().zip(estimates) {
            stage.theta = theta;
        }
        merged.step = old.step;
        merged.totals = old.totals;
        merged.sensing.tracker.defending_steps = old.tracker().defending_steps;
        merged.sensing.tracker.reopen_count = old.tracker().reopen_count;
        self.world = merged;
        self.surrounded_at = None;
        strategy.reset(&self.world.context);
    }

    /// The latest step as one record, for figures: the swarm that appeared (if any) after
    /// the held one's attackers. None before the first step.
    pub fn combined_record(&self) -> Option<StepRecord> {
        let mut record = self.world.last.clone()?;
        if let Some(arriving) = &self.arriving {
            record.attackers.extend(arriving.attackers.iter().map(|a| a.position));
            record.attacker_velocities.extend(arriving.attackers.iter().map(|a| a.velocity));
        }
        Some(record)
    }

    /// The safe area the mission delivers into.
    pub fn safe(&self) -> Disk {
        self.world.context.safe
    }
}

#[cfg(test)]
mod tests;
