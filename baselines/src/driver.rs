//! One baseline mission step by step: the baseline defends on the true state until its
//! own capture condition holds, then the captured configuration is guided to the safe
//! area ([`RigidGuiding`]). A [`PhaseTracker`] is fed the capture condition while
//! defending and the baseline's "still held" condition while guiding, so a lost swarm
//! re-opens after the same 5 steps as the formation's loop.
//!
//! ```text
//! observation = world.observe()          (the navigation system runs, for the record)
//! phase       = tracker.update(defending ? captured(true state) : holds(true state))
//! defending:  u = baseline.defend(true state)          guiding: u = rigid guiding
//! world.advance_commanded(observation, u, targets, tracker)
//! ```

use std::sync::Arc;

use herding::world::{Observation, Phase, PhaseTracker, StepRecord, World};

use crate::config::{BaselineConfig, BaselineError, BaselineKind, GuidingMode};
use crate::handover::{EscortGuiding, RigidGuiding};
use crate::{Baseline, TrueState};

/// A baseline driving one mission's world.
pub struct BaselineDriver {
    kind: BaselineKind,
    mode: GuidingMode,
    baseline: Box<dyn Baseline>,
    tracker: PhaseTracker,
    guiding: Option<RigidGuiding>,
    escort: Option<EscortGuiding>,
}

/// The distance at which a group escorts its attacker while guiding, m.
pub const ESCORT_RADIUS: herding::math::Real = 1.2;

/// What the defenders do at one step, before the plant.
#[derive(Clone, Debug, PartialEq)]
pub struct DriverDecision {
    /// u_i per defender.
    pub commands: Vec<herding::math::Vec2>,
    /// What each tracks.
    pub targets: Vec<herding::math::Vec2>,
}

impl BaselineDriver {
    /// A driver of `kind` for the mission of `world` (checked: the team must suit it).
    pub fn new(kind: BaselineKind, config: &BaselineConfig, world: &World) -> Result<Self, BaselineError> {
        kind.check_team(world.defenders.len(), world.attackers.len())?;
        let mut baseline = config.build(kind);
        baseline.reset(&world.context);
        Ok(Self {
            kind,
            mode: config.guiding,
            baseline,
            tracker: PhaseTracker::new(world.context.model.guiding.reopen_after_steps),
            guiding: None,
            escort: None,
        })
    }

    /// Which baseline.
    pub fn kind(&self) -> BaselineKind {
        self.kind
    }

    /// The phase so far.
    pub fn tracker(&self) -> &PhaseTracker {
        &self.tracker
    }

    /// Step k's decision: the capture check, the phase, and the commands of the phase.
    pub fn decide(&mut self, world: &World) -> DriverDecision {
        let state = TrueState { step: world.step, defenders: &world.defenders, attackers: &world.attackers };
        let ctx = &world.context;
        let flag = match self.tracker.phase {
            Phase::Defending => self.baseline.captured(&state, ctx),
            Phase::Guiding => self.baseline.holds(&state, ctx),
        };
        self.tracker.update(flag);
        let grouped = self.mode == GuidingMode::Escort && self.baseline.groups().is_some();
        match self.tracker.phase {
            Phase::Guiding if grouped && self.escort.is_none() => self.escort = Some(EscortGuiding::default()),
            Phase::Guiding if !grouped && self.guiding.is_none() => {
                self.guiding = Some(RigidGuiding::start(&world.defenders, &world.attackers, ctx));
            }
            Phase::Guiding => {}
            Phase::Defending => (self.guiding, self.escort) = (None, None),
        }
        match (self.escort.as_mut(), self.guiding.as_mut(), self.baseline.groups()) {
            (Some(escort), _, Some(groups)) => {
                let step = escort.step(&world.defenders, &world.attackers, groups, ESCORT_RADIUS, ctx);
                DriverDecision { commands: step.commands, targets: step.slots }
            }
            (_, Some(guiding), _) => {
                let step = guiding.step(&world.defenders, &world.attackers, ctx);
                DriverDecision { commands: step.commands, targets: step.slots }
            }
            _ => {
                let decision = self.baseline.defend(&state, ctx);
                DriverDecision { commands: decision.commands, targets: decision.targets }
            }
        }
    }

    /// The rest of step k: the plant, the outcome and the record.
    pub fn advance<'w>(
        &self,
        world: &'w mut World,
        observation: &Observation,
        decided: DriverDecision,
    ) -> &'w StepRecord {
        world.advance_commanded(observation, &decided.commands, &decided.targets, self.tracker)
    }

    /// One whole step of `world`.
    pub fn step<'w>(&mut self, world: &'w mut World) -> &'w StepRecord {
        let observation: Arc<Observation> = world.observe();
        let decided = self.decide(world);
        self.advance(world, &observation, decided)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use herding::Outcome;
    use herding::scenario::Scenario;
    use herding::world::{START_STREAM, WorldOptions, mission_rng};

    fn mission(kind: BaselineKind, scenario: &str, seed: u64) -> (Outcome, World) {
        let scenario = Scenario::builtin(scenario).unwrap();
        let start = scenario.sample_start(&mut mission_rng(seed, START_STREAM), None, None);
        let mut world = World::new(&scenario, start, seed, WorldOptions::default());
        let mut driver = BaselineDriver::new(kind, &BaselineConfig::default(), &world).unwrap();
        while world.outcome.is_none() {
            driver.step(&mut world);
        }
        (world.outcome.unwrap(), world)
    }

    #[test]
    fn the_same_seed_runs_the_same_baseline_mission() {
        for kind in BaselineKind::ALL {
            let (a, first) = mission(kind, "compare-c1", 2);
            let (b, second) = mission(kind, "compare-c1", 2);
            assert_eq!((a, first.step), (b, second.step), "{}", kind.name());
            assert_eq!(first.defender_positions(), second.defender_positions());
        }
    }

    #[test]
    fn every_baseline_delivers_a_condition_1_mission_after_guiding_it() {
        for kind in BaselineKind::ALL {
            let (outcome, world) = mission(kind, "compare-c1", 0);
            assert_eq!(outcome, Outcome::Delivered, "{}", kind.name());
            let last = world.last.as_ref().unwrap();
            assert_eq!(last.phase, Phase::Guiding, "delivered while guiding");
            assert!(last.distance_to_safe <= 0.0);
        }
    }

    #[test]
    fn a_team_too_small_for_the_method_is_refused_with_a_reason() {
        let scenario = Scenario::builtin("train").unwrap();
        let start = scenario.sample_start(&mut mission_rng(1, START_STREAM), None, None);
        let world = World::new(&scenario, start, 1, WorldOptions::default());
        let err = BaselineDriver::new(BaselineKind::Mpc, &BaselineConfig::default(), &world).err().unwrap();
        assert!(err.to_string().contains("this scenario has 8"), "{err}");
        assert!(BaselineDriver::new(BaselineKind::Voronoi, &BaselineConfig::default(), &world).is_ok());
    }
}
