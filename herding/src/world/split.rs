//! A team split over several swarms (SPEC.md §11 pattern-two; paper §V-F): each
//! sub-group is a [`World`] of its own, with its formation, negotiation, transfer, phase
//! and safe area, and the sub-groups share one plant.
//!
//! ```text
//! step k: every sub-group: observe -> decide -> controller -> its defenders move
//!         then every sub-group: its attackers react to its defenders and strings and to
//!         every other sub-group's (the formation an attacker sees is the whole team's)
//!         -> outcome per sub-group -> the mission's
//! ```
//!
//! The mission: a breach in any sub-group is a breach, a time-out in any a time-out; it is
//! delivered when every sub-group has delivered its swarm. A sub-group that delivered
//! stops deciding and stands where it is (still a barrier to the others' attackers).

use crate::attackers::Barrier;
use crate::math::Vec2;
use crate::scenario::{InitialState, Scenario};
use crate::strings::Strings;

use super::{
    DefenderStrategy, LinkDelivery, MissionSummary, Outcome, StepRecord, TeamDecisions, World, WorldOptions,
    derived_seed,
};

/// One mission of a team split into sub-groups.
pub struct SplitWorld {
    /// One World per sub-group, in the order of [`InitialState::groups`].
    pub groups: Vec<World>,
    /// Steps taken so far.
    pub step: u32,
    /// How the mission ended (None while it runs).
    pub outcome: Option<Outcome>,
}

impl SplitWorld {
    /// The split mission of `scenario` from `start`, whose [`InitialState::groups`] name
    /// the sub-groups (at least one).
    pub fn new(scenario: &Scenario, start: &InitialState, seed: u64, options: WorldOptions) -> Self {
        let groups = start
            .groups
            .iter()
            .enumerate()
            .map(|(k, g)| {
                let mut sub = scenario.clone();
                sub.defender_count = g.defenders.len();
                sub.attacker_count = g.attackers.len();
                sub.start.swarms = 1;
                let part = InitialState {
                    formation: g.formation,
                    defenders: g.defenders.iter().map(|&i| start.defenders[i]).collect(),
                    attackers: g.attackers.iter().map(|&j| start.attackers[j]).collect(),
                    safe: g.safe,
                    groups: Vec::new(),
                    waves: Vec::new(),
                    ..start.clone()
                };
                World::new(&sub, part, derived_seed(seed, k as u64), options)
            })
            .collect();
        Self { groups, step: 0, outcome: None }
    }

    /// One step of every sub-group still herding; `strategies[k]` decides for sub-group
    /// k (reset by the caller with its context, [`World::context`]). Returns the records
    /// of the sub-groups that stepped (None for one that had delivered).
    pub fn step(
        &mut self,
        strategies: &mut [Box<dyn DefenderStrategy>],
        links: &mut dyn LinkDelivery,
    ) -> Vec<Option<StepRecord>> {
        debug_assert!(self.outcome.is_none(), "stepping a finished mission");
        let mut moved = Vec::with_capacity(self.groups.len());
        for (world, strategy) in self.groups.iter_mut().zip(strategies.iter_mut()) {
            moved.push(world.outcome.is_none().then(|| {
                let observation = world.observe();
                let decided = world.decide(&observation, strategy.as_mut(), links);
                let moved: TeamDecisions = world.advance_defenders(decided);
                (observation, moved)
            }));
        }
        let positions: Vec<Vec<Vec2>> = self.groups.iter().map(|w| w.defender_positions()).collect();
        let strings: Vec<Strings> = self
            .groups
            .iter()
            .zip(&positions)
            .map(|(w, p)| Strings::of(p, w.context.model.effective_barrier()))
            .collect();
        let mut records = Vec::with_capacity(self.groups.len());
        for (k, (world, step)) in self.groups.iter_mut().zip(moved).enumerate() {
            records.push(step.map(|(observation, decided)| {
                let others: Vec<Barrier<'_>> = (0..positions.len())
                    .filter(|&o| o != k)
                    .map(|o| Barrier { defenders: &positions[o], strings: &strings[o] })
                    .collect();
                world.advance_attackers(&observation, &decided, &others).clone()
            }));
        }
        self.step += 1;
        self.outcome = mission_outcome(self.groups.iter().map(|w| w.outcome));
        records
    }
}

impl SplitWorld {
    /// The whole team's latest step as one record, for figures: every sub-group's
    /// defenders in turn (sub-group 0's first), attackers and strings (each sub-group's N_k
    /// strings, its ring's), surrounded when every sub-group is, the nearest attacker to
    /// p_p (D_P the least), the swarm farthest from its safe area (D_S the largest), the
    /// least non-escape angle, guiding when every sub-group is. None before the first step.
    pub fn combined_record(&self) -> Option<StepRecord> {
        let lasts: Vec<&StepRecord> = self.groups.iter().map(|w| w.last.as_ref()).collect::<Option<_>>()?;
        let mut all = lasts[0].clone();
        all.step = self.step;
        let concat = |f: &dyn Fn(&StepRecord) -> Vec<Vec2>| lasts.iter().flat_map(|r| f(r)).collect::<Vec<Vec2>>();
        all.defenders = concat(&|r| r.defenders.clone());
        all.defender_velocities = concat(&|r| r.defender_velocities.clone());
        all.attackers = concat(&|r| r.attackers.clone());
        all.attacker_velocities = concat(&|r| r.attacker_velocities.clone());
        all.estimated_attackers = concat(&|r| r.estimated_attackers.clone());
        all.slots = concat(&|r| r.slots.clone());
        all.strings = lasts.iter().flat_map(|r| r.strings.clone()).collect();
        all.estimates = lasts.iter().flat_map(|r| r.estimates.clone()).collect();
        all.rates = lasts.iter().flat_map(|r| r.rates.clone()).collect();
        all.surrounded = lasts.iter().all(|r| r.surrounded);
        all.surrounded_flag = lasts.iter().all(|r| r.surrounded_flag);
        all.breach = lasts.iter().any(|r| r.breach);
        all.distance_to_protected = lasts.iter().map(|r| r.distance_to_protected).fold(f64::INFINITY, f64::min);
        all.distance_to_safe = lasts.iter().map(|r| r.distance_to_safe).fold(0.0, f64::max);
        all.non_escape_angle = lasts.iter().map(|r| r.non_escape_angle).fold(f64::INFINITY, f64::min);
        all.min_defender_distance = lasts.iter().map(|r| r.min_defender_distance).fold(f64::INFINITY, f64::min);
        all.tracking_error = lasts.iter().map(|r| r.tracking_error).sum::<f64>() / lasts.len() as f64;
        all.barrier_crossings = lasts.iter().map(|r| r.barrier_crossings).sum();
        all.phase = if lasts.iter().all(|r| r.phase == super::Phase::Guiding) {
            super::Phase::Guiding
        } else {
            super::Phase::Defending
        };
        Some(all)
    }

    /// The whole team's summary: the mission's outcome and steps; the defending steps and
    /// the first surround of the sub-group that took longest (the team is surrounded once
    /// every sub-group is; never while one is not); the closest defenders of any sub-group;
    /// the crossings, penetrations and re-openings of all; the least connected fraction;
    /// N and M of the whole team. The hidden parameters are sub-group 0's swarm's.
    pub fn summary(&self) -> MissionSummary {
        let groups: Vec<MissionSummary> = self.groups.iter().map(World::summary).collect();
        let first = groups.first().expect("a split mission has a sub-group");
        MissionSummary {
            outcome: self.outcome.map_or("running", Outcome::name).to_string(),
            steps: self.step,
            defending_steps: groups.iter().map(|g| g.defending_steps).max().unwrap_or(0),
            first_surround_step: groups
                .iter()
                .map(|g| g.first_surround_step)
                .collect::<Option<Vec<u32>>>()
                .and_then(|steps| steps.into_iter().max()),
            reopen_count: groups.iter().map(|g| g.reopen_count).sum(),
            min_defender_distance: groups.iter().map(|g| g.min_defender_distance).fold(f64::INFINITY, f64::min),
            barrier_crossings: groups.iter().map(|g| g.barrier_crossings).sum(),
            obstacle_penetrations: groups.iter().map(|g| g.obstacle_penetrations).sum(),
            connected_fraction: groups.iter().map(|g| g.connected_fraction).fold(1.0, f64::min),
            defenders: groups.iter().map(|g| g.defenders).sum(),
            attackers: groups.iter().map(|g| g.attackers).sum(),
            attacker_params: first.attacker_params,
        }
    }

    /// The start as the combined records order the robots: every sub-group's defenders
    /// in turn, in its ring order (the attackers keep their order: the swarms are blocks).
    pub fn combined_start(start: &InitialState) -> InitialState {
        InitialState {
            defenders: start.groups.iter().flat_map(|g| g.defenders.iter().map(|&i| start.defenders[i])).collect(),
            attackers: start.groups.iter().flat_map(|g| g.attackers.iter().map(|&j| start.attackers[j])).collect(),
            ..start.clone()
        }
    }
}

/// The mission's outcome from its sub-groups': any breach, then any time-out, then
/// delivered once all have delivered.
pub fn mission_outcome(groups: impl Iterator<Item = Option<Outcome>>) -> Option<Outcome> {
    let outcomes: Vec<Option<Outcome>> = groups.collect();
    if outcomes.contains(&Some(Outcome::Breach)) {
        Some(Outcome::Breach)
    } else if outcomes.contains(&Some(Outcome::Timeout)) {
        Some(Outcome::Timeout)
    } else if outcomes.iter().all(|o| *o == Some(Outcome::Delivered)) {
        Some(Outcome::Delivered)
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scripted::ScriptedStrategy;
    use crate::world::{PerfectLinks, START_STREAM, mission_rng};

    #[test]
    fn the_mission_is_delivered_when_every_sub_group_is_and_lost_on_any_breach() {
        use Outcome::*;
        assert_eq!(mission_outcome([Some(Delivered), None].into_iter()), None);
        assert_eq!(mission_outcome([Some(Delivered), Some(Delivered)].into_iter()), Some(Delivered));
        assert_eq!(mission_outcome([Some(Delivered), Some(Breach)].into_iter()), Some(Breach));
        assert_eq!(mission_outcome([None, Some(Timeout)].into_iter()), Some(Timeout));
    }

    #[test]
    fn two_sub_groups_share_one_plant_and_each_herds_its_own_swarm() {
        let scenario = Scenario::builtin("pattern-two").unwrap();
        let start = scenario.sample_start(&mut mission_rng(2, START_STREAM), None, None);
        assert_eq!(start.groups.len(), 2);
        let mut world = SplitWorld::new(&scenario, &start, 2, WorldOptions::default());
        let sizes: Vec<(usize, usize)> = world.groups.iter().map(|w| (w.defenders.len(), w.attackers.len())).collect();
        assert_eq!(sizes, vec![(8, 3), (8, 3)], "16 defenders in proportion to 3 + 3 attackers");
        let mut strategies: Vec<Box<dyn DefenderStrategy>> = world
            .groups
            .iter()
            .map(|w| {
                let mut s: Box<dyn DefenderStrategy> = Box::new(ScriptedStrategy::default());
                s.reset(&w.context);
                s
            })
            .collect();
        // Each sub-group's formation faces its own swarm.
        for (w, g) in world.groups.iter().zip(&start.groups) {
            let swarm = crate::world::stages::swarm_centre(&w.attackers);
            let facing =
                crate::math::heading_vector(g.formation.heading).dot(&crate::math::unit(swarm - g.formation.centroid));
            assert!(facing > 0.9, "{facing}");
        }
        for _ in 0..50 {
            let records = world.step(&mut strategies, &mut PerfectLinks);
            assert!(records.iter().all(Option::is_some), "both still herding");
        }
        assert_eq!(world.step, 50);
        assert!(world.groups.iter().all(|w| w.step == 50));
        let all = world.combined_record().unwrap();
        assert_eq!((all.defenders.len(), all.attackers.len(), all.strings.len()), (16, 6, 16));
        assert_eq!(all.defenders[8], world.groups[1].defenders[0].position, "sub-group 1 after sub-group 0");
        let combined = SplitWorld::combined_start(&start);
        assert_eq!(combined.defenders[0], start.defenders[start.groups[0].defenders[0]]);
    }
}
