//! Sequential swarms (SPEC.md §11 pattern-seq; paper §V-F and Fig. 10 (c)): a later swarm
//! appears `[start] swarm_delay_s` after the swarm the team holds is first surrounded, at
//! its drawn place or, where the team could not stop it from there, pushed out along its
//! bearing until it passes SPEC.md §11's kinematic check ([`place_to_pass_check`]). The
//! team's guiding loop then re-opens toward it with a gap of π/3 ([`Reopening`]) and is
//! guided, carrying the swarm it holds, onto the new swarm's bearing in front of p_p
//! ([`intercept_point`]); once the swarm met is within the loop's reach ([`MERGE_STANDOFF`])
//! the two are one swarm, and the team's strategy decides again, for the merged swarm (a
//! World of the team and every swarm so far, rebuilt from the robots' states and the
//! defenders' estimates). Any number of later swarms, one after the other.
//!
//! ```text
//! hold swarm 0 --surrounded, + delay--> swarm 1 appears --team guiding--> re-opened, to meet it
//!   --swarm 1 within reach--> one World of the team and swarms 0 and 1 (defending) --> ...
//! ```
//!
//! Until it merges, a swarm that appeared flocks on its own: it reacts to the team's
//! defenders and strings as the held swarm does, and the two swarms do not see each other.

use std::f64::consts::PI;

use crate::dynamics::Robot;
use crate::formation::Formation;
use crate::geometry::Disk;
use crate::math::{Real, Vec2, bearing, unit};
use crate::outcome::breached;
use crate::plant::Headings;
use crate::scenario::{InitKind, InitialState, Scenario, barrier_can_block};

use super::stages::{self, DefenderStrategy, GuidingShape, LinkDelivery, MissionContext, Reopening};
use super::{MissionSummary, Outcome, Phase, StepRecord, World, WorldOptions};
use crate::formation::slots::SlotFrame;

/// The gap the loop re-opens to toward a swarm that appeared (paper §V-F: π/3).
pub const REOPENED_GAP: Real = PI / 3.0;

/// The re-opened chain's chord is at least this, m **(choice, RESULTS.md §10)**: the loop
/// races the later swarm at the defenders' full speed, the defenders lag their slots, and
/// the ring they form shrinks. The guiding loop of 12 has a chord of about 1.9 m; at least
/// 2.2 m gives it room. Before the team renumbered its chain ([`MissionContext::chain_start`])
/// this gained 4 points (495 against 460 of 800 missions); since, 1.7 (1187 against 1163 of
/// 1400), within two spreads of that many missions.
pub const REOPENED_MIN_CHORD: Real = 2.2;

/// The swarm met merges with the held one when its centre comes within the ring's radius
/// (the defenders' mean distance from their centre) plus this, m **(choice: the paper says
/// "once the two swarms merge")**. The swarm met is then still on its way in: it comes to
/// rest against the formation 2.6-5.6 m out (SPEC.md §3), and a merge there leaves the
/// strategy no time before both swarms press on the loop near p_p; a merge much farther
/// out hands the strategy a loop that is still on its way. Chosen by the sweep of
/// RESULTS.md §10, 800 missions a value: with the loop 7.5 m out, 9.5-10.5 m deliver
/// 83-86 %; with it 6 m out, 10-11 m 83-84 %, 9.5 and 12 m 79 %, 8 m 65 %, 5.6 m 42 %
/// and 14 m 37 %.
pub const MERGE_STANDOFF: Real = 10.0;

/// The loop goes to meet a later swarm on that swarm's bearing from p_p, this far from p_p,
/// m ([`intercept_point`]; choice, RESULTS.md §10, merging 10 m out: 7-8 m deliver 83-86 %
/// of 800 missions, 6 m 83 %, 9 m 80 % and 10 m 65 %). The protected disk, inflated by the
/// loop's radius, keeps the loop's centre clear of p_p on the way
/// ([`crate::guiding::guiding_velocity`]).
pub const INTERCEPT_DISTANCE: Real = 7.5;

/// After a merge the formation's chord changes at most this fast, m/s, or the scene's own
/// bound where that is lower **(choice, RESULTS.md §10)**. The policy meets the merged swarm
/// of two clusters, which it was never trained on, by opening the loop at its β bound and
/// shrinking its chord at SPEC.md §5's 0.4 m/s (seed 50: 3.0 to 2.24 m in 3 s, and an
/// attacker got out; 2.45 m with this bound, and the mission was delivered). Bounded from
/// the merge on, pattern-seq delivers 1,592 of 1,800 missions against 1,525. The 200 from
/// each of seeds 0, 1000, 2000, 3000 and 5000 chose it (0.15-0.35 m/s deliver 875-895 of
/// those 1,000, no bound 854); held out, the 200 from each of seeds 6000-9000 in steps of
/// 1000 give 697 against 671 of 800.
pub const MERGED_CHORD_RATE: Real = 0.25;

/// A later swarm whose drawn place fails the kinematic check from where the team is when
/// it appears is moved out along its bearing from p_p by this much at a time, m.
pub const PUSH_OUT_STEP: Real = 0.5;
/// At most this many such moves (200 m).
pub const PUSH_OUT_MAX: usize = 400;

/// Where a later swarm appears (SPEC.md §11: every start passes the kinematic check, and a
/// later swarm's start is the moment it appears): at its drawn place if, from the team's
/// centre `team` now, a barrier can stand in front of p_p before its nearest attacker
/// reaches ρ_p ([`barrier_can_block`]); otherwise moved out along its bearing from p_p
/// to the nearest place that passes (in steps of [`PUSH_OUT_STEP`]). Without this, a
/// swarm drawn 25-30 m from p_p while the team holds the first swarm in the safe area
/// 30-40 m out on another bearing cannot be stopped by any strategy.
pub fn place_to_pass_check(attackers: &mut [Robot], team: Vec2, ctx: &MissionContext) {
    let formation_speed = ctx.model.action_bounds.centroid_speed.min(ctx.defender_limits.v_max);
    let outward = unit(centre_of(attackers) - ctx.protected.centre);
    for _ in 0..PUSH_OUT_MAX {
        let positions: Vec<Vec2> = attackers.iter().map(|a| a.position).collect();
        if barrier_can_block(team, &ctx.protected, &positions, formation_speed, ctx.attacker_limits.v_max) {
            return;
        }
        for a in attackers.iter_mut() {
            a.position += outward * PUSH_OUT_STEP;
        }
    }
}

/// Where the loop is guided to meet a swarm centred at `swarm` (choice: the paper says only
/// "guide the first swarm toward the newly appearing swarm"): on its bearing from p_p,
/// `distance` from p_p, between p_p and the swarm.
///
/// ```text
/// meet = p_p + distance · unit(swarm − p_p)
/// ```
///
/// The swarm is faster than the loop and goes straight for p_p until the formation is
/// within its reach, and it appears where the team can only just block it (its place
/// passes SPEC.md §11's kinematic check with no margin, [`place_to_pass_check`]), so the
/// place where the loop can be on its way first is in front of p_p. The loop that waits
/// there has the swarm and p_p on either side: the swarm met comes to rest against its
/// far side and the swarm it holds against its near side. The first point of the swarm's
/// way that the loop could reach first (the rule until 2026-12-25) was reached late or off
/// the line, and the swarm went round the loop (0 of 50 delivered).
pub fn intercept_point(swarm: Vec2, protected: &Disk, distance: Real) -> Vec2 {
    protected.centre + unit(swarm - protected.centre) * distance
}

/// A swarm that appeared and has not merged with the one the team holds.
#[derive(Clone, Debug)]
pub struct ArrivingSwarm {
    /// Its robots' true states.
    pub attackers: Vec<Robot>,
    /// Their headings (unicycles; empty for the double integrator).
    headings: Headings,
    /// The step it appeared.
    pub appeared_at: u32,
    /// Whether the team has renumbered its chain for the loop re-opened toward it.
    renumbered: bool,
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
    /// swarm within the loop's reach merges (`strategy` is reset for the merged mission). The step's
    /// record is [`combined_record`](Self::combined_record) (on the step of a merge, the
    /// step as it was: the held swarm's record and the swarm met after it).
    pub fn step(&mut self, strategy: &mut dyn DefenderStrategy, links: &mut dyn LinkDelivery) {
        debug_assert!(self.outcome.is_none(), "stepping a finished mission");
        let due = self.surrounded_at.is_some_and(|at| self.world.step >= at.saturating_add(self.delay_steps));
        if self.arriving.is_none() && due && !self.waiting.is_empty() {
            let mut attackers = self.waiting.remove(0);
            place_to_pass_check(&mut attackers, centre_of(&self.world.defenders), &self.world.context);
            let plant = &self.world.context.plant;
            let headings = Headings::at_start(plant, 0, 0.0, &attackers, self.world.context.protected.centre);
            self.arriving =
                Some(ArrivingSwarm { attackers, headings, appeared_at: self.world.step, renumbered: false });
        }
        let reopening = self.arriving.as_ref().map(|a| self.reopening_toward(a.centre()));
        if let Some(r) = reopening.filter(|_| self.world.tracker().phase == Phase::Guiding) {
            if self.arriving.as_ref().is_some_and(|a| !a.renumbered) {
                self.world.context.chain_start = self.chain_start_for(&r);
                self.arriving.as_mut().expect("a swarm met").renumbered = true;
            }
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
                // The delivery does not end the mission, its time limits still do (the
                // World checks them only when nothing else decided the step).
                let now = self.world.step;
                if stages::timed_out(self.world.tracker().defending_steps, now, &self.world.context.model) {
                    self.outcome = Some(Outcome::Timeout);
                    return;
                }
                self.world.outcome = None;
                self.surrounded_at = Some(now.saturating_sub(self.delay_steps));
            }
            Some(outcome) => {
                self.outcome = Some(outcome);
                return;
            }
            None => {}
        }
        if self.arriving.as_ref().is_some_and(|a| self.within_merge_reach(a.centre())) {
            self.merge(strategy);
        }
    }

    /// The loop re-opened toward a swarm centred at `toward`, guided to meet it at the
    /// slower side's full speed min(v_a, v_d) **(choice: the team races the swarm to its
    /// way, and the swarm's place leaves no margin; RESULTS.md §10: at SPEC.md §12's
    /// guiding speed factor of 0.75 the loop arrives late, 1 of 50 delivered)**.
    fn reopening_toward(&self, toward: Vec2) -> Reopening {
        let ctx = &self.world.context;
        let meet = intercept_point(toward, &ctx.protected, INTERCEPT_DISTANCE);
        let speed = ctx.attacker_limits.v_max.min(ctx.defender_limits.v_max);
        Reopening { toward, meet, gap: REOPENED_GAP, speed, min_chord: REOPENED_MIN_CHORD }
    }

    /// The chain start for the loop re-opened by `reopening` ([`MissionContext::chain_start`]):
    /// of the N ways to number the chain, the one whose re-opened slots are nearest the
    /// defenders where they stand (the least sum of squared distances; the first of
    /// equals) **(choice)**. The gap faces the swarm met, and the chain that keeps SPEC.md
    /// §5's numbering must turn the whole loop to put it there: a turn of up to π at once,
    /// on which defenders cross the ring to their new slots, the ring shrinks, and the
    /// swarm it holds gets out (seed 5: from a mean radius of 3.8 m to 2.1 m, 124° turned).
    /// Renumbered, each defender keeps about its place, and the gap opens between the two
    /// that face the swarm met.
    fn chain_start_for(&self, reopening: &Reopening) -> usize {
        let w = &self.world;
        let n = w.defenders.len();
        let Some((theta, frozen)) = w.defender_stages.first().and_then(|s| s.guiding.map(|g| (s.theta, g))) else {
            return w.context.chain_start;
        };
        let reopened = GuidingShape { reopened: Some(*reopening), ..frozen };
        let deployment = stages::deployment_of(&theta, frozen.swarm_radius, Some(&reopened), n, &w.context.model);
        let frame = SlotFrame::of(&deployment, n, w.context.model.slot_spacing);
        let cost = |first: usize| {
            let frame = frame.with_chain_start(first);
            w.defenders.iter().enumerate().map(|(i, d)| (frame.slot(i) - d.position).norm_squared()).sum::<Real>()
        };
        (0..n).min_by(|&a, &b| cost(a).total_cmp(&cost(b))).unwrap_or(0)
    }

    /// Where a swarm merges with the held one: within the returned distance of the
    /// defenders' centre (the first value), their mean distance from it plus
    /// [`MERGE_STANDOFF`].
    fn merge_reach(&self) -> (Vec2, Real) {
        let d = &self.world.defenders;
        let centre = centre_of(d);
        let radius = d.iter().map(|r| (r.position - centre).norm()).sum::<Real>() / d.len().max(1) as Real;
        (centre, radius + MERGE_STANDOFF)
    }

    /// Whether a swarm centred at `point` is within the ring's [`merge_reach`](Self::merge_reach).
    fn within_merge_reach(&self, point: Vec2) -> bool {
        let (centre, reach) = self.merge_reach();
        (point - centre).norm() <= reach
    }

    /// The swarm that appeared joins the held one: one World of the team (its robots and
    /// estimates, each θ_i now facing the merged swarm) against both, defending, its step,
    /// defending steps and totals carried over.
    fn merge(&mut self, strategy: &mut dyn DefenderStrategy) {
        // The step of the merge as it was: the held swarm's World and the swarm met.
        let merge_step = self.combined_record();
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
        let mut scenario = one_swarm(&self.scenario, start.attackers.len());
        let bounds = &mut scenario.model.action_bounds;
        bounds.chord_rate = bounds.chord_rate.min(MERGED_CHORD_RATE);
        let mut merged = World::new(&scenario, start, merge_seed(self.seed, self.merges), old.options);
        for (stage, theta) in merged.defender_stages.iter_mut().zip(estimates) {
            stage.theta = theta;
        }
        merged.context.chain_start = old.context.chain_start;
        merged.step = old.step;
        merged.totals = old.totals;
        merged.sensing.tracker.defending_steps = old.tracker().defending_steps;
        merged.sensing.tracker.reopen_count = old.tracker().reopen_count;
        merged.last = merge_step;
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

    /// The mission's summary: the World of the team and the swarms it holds (it carries
    /// the steps and totals over every merge), with the mission's outcome and every
    /// attacker of the scenario, those still to come included.
    pub fn summary(&self) -> MissionSummary {
        MissionSummary {
            outcome: self.outcome.map_or("running", Outcome::name).to_string(),
            attackers: self.scenario.attacker_count,
            ..self.world.summary()
        }
    }

    /// The safe area the mission delivers into.
    pub fn safe(&self) -> Disk {
        self.world.context.safe
    }
}

#[cfg(test)]
mod tests;
