//! One mission in process, the one way every command runs one (`herd sim`, `herd eval`,
//! the experiments and the training's evaluations): a scenario, a strategy, the start's
//! choices, the world options and the links, then [`MissionPlan::run`] with a seed.
//!
//! ```text
//! start  = scenario.sample_start(mission_rng(seed, START), init, hidden)
//! world  = World::new(scenario, start, seed, options)      (seed also seeds the sensing)
//! links  = the plan's link model for this seed              (perfect by default)
//! step until the outcome, each step's record to the caller; only World::step is timed
//! ```

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Arc;
use std::time::{Duration, Instant};

use herding::Outcome;
use herding::scenario::{HiddenSource, InitKind, InitialState, Scenario, SwarmArrival};
use herding::world::sequential::SequentialWorld;
use herding::world::split::SplitWorld;
use herding::world::{
    DefenderCrashes, DefenderStrategy, LinkDelivery, PerfectLinks, START_STREAM, StepRecord, World, WorldOptions,
    mission_rng,
};
use thiserror::Error;

use herding_baselines::{BaselineConfig, BaselineDriver, BaselineKind};

use crate::choice::Strategy;

/// The links of the mission with a given seed (e.g. the runtime's seeded packet loss).
pub type LinkModel = Arc<dyn Fn(u64) -> Box<dyn LinkDelivery + Send> + Send + Sync>;

/// Why a mission could not be run to its end.
#[derive(Debug, Error)]
pub enum MissionError {
    /// The model panicked; the seed reproduces it.
    #[error("the model panicked in the mission with seed {seed}: {message}")]
    Panicked {
        /// The mission's seed.
        seed: u64,
        /// The panic's message.
        message: String,
    },
    /// The strategy does not suit the mission's team (a baseline with too few defenders).
    #[error("{0}")]
    Unsuited(#[from] herding_baselines::BaselineError),
    /// The scenario splits its team over several swarms, and this way of running a mission
    /// takes one team ([`MissionPlan::run_split`] runs it), or the strategy cannot be split.
    #[error("{0}")]
    Split(String),
    /// The strategy of a hand-over ([`MissionPlan::hand_over`]) cannot take over mid-mission.
    #[error("{0}")]
    HandOver(String),
    /// The worker threads of an evaluation could not be started.
    #[error("cannot start {threads} worker threads: {reason}")]
    Threads {
        /// How many were asked for.
        threads: usize,
        /// What went wrong.
        reason: String,
    },
}

/// Everything that fixes a mission except its seed.
#[derive(Clone)]
pub struct MissionPlan {
    /// The scenario (with any overrides applied).
    pub scenario: Scenario,
    /// Who decides the formation in the defending phase.
    pub strategy: Strategy,
    /// Where the formation starts (`None`: the scenario's default).
    pub init: Option<InitKind>,
    /// Fixed or drawn hidden attacker parameters (`None`: the scenario's default).
    pub hidden: Option<HiddenSource>,
    /// Options of the World (end on surround, perturbed start estimates, sensor dropout).
    pub options: WorldOptions,
    /// The defender-to-defender links (`None`: every message arrives).
    pub links: Option<LinkModel>,
    /// Defender crashes to replay, as (defender, step) (`herding::world::crash`; the
    /// constellation's kills of `defender-i`); none by default.
    pub crashes: Vec<(usize, u32)>,
    /// From step K on, this strategy decides instead (reset at K; the defenders keep their
    /// estimates θ_i): `herd replay --from-step K --strategy S`. None by default.
    pub hand_over: Option<(u32, Strategy)>,
}

impl std::fmt::Debug for MissionPlan {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MissionPlan")
            .field("scenario", &self.scenario.name)
            .field("strategy", &self.strategy.kind())
            .field("init", &self.init)
            .field("hidden", &self.hidden)
            .field("options", &self.options)
            .field("lossy_links", &self.links.is_some())
            .field("crashes", &self.crashes)
            .field("hand_over", &self.hand_over.as_ref().map(|(k, s)| (k, s.kind())))
            .finish()
    }
}

/// A finished mission.
pub struct MissionRun {
    /// The world at the end.
    pub world: World,
    /// The start it ran from (its `init` is front or behind, as drawn).
    pub start: InitialState,
    /// How it ended.
    pub outcome: Outcome,
    /// Time spent inside `World::step`, summed over the mission.
    pub stepping: Duration,
    /// The part of it spent deciding (`World::decide`: the strategy, the negotiation, the
    /// transfer and the slots), summed over the mission.
    pub deciding: Duration,
}

impl MissionRun {
    /// Mean compute time of one world step, µs.
    pub fn step_time_us(&self) -> f64 {
        if self.world.step == 0 { 0.0 } else { self.stepping.as_secs_f64() * 1e6 / f64::from(self.world.step) }
    }
}

impl MissionPlan {
    /// A plan on `scenario` with `strategy`, the scenario's starts, default options and
    /// perfect links.
    pub fn new(scenario: Scenario, strategy: Strategy) -> Self {
        Self {
            scenario,
            strategy,
            init: None,
            hidden: None,
            options: WorldOptions::default(),
            links: None,
            crashes: Vec::new(),
            hand_over: None,
        }
    }

    /// The start of the mission with `seed` (drawn from the START stream of `seed`).
    pub fn start(&self, seed: u64) -> InitialState {
        self.scenario.sample_start(&mut mission_rng(seed, START_STREAM), self.init, self.hidden)
    }

    /// Runs the mission with `seed` to its end, handing every step's record to `on_step`;
    /// only the `World::step` calls are timed. A panic inside the model becomes an error
    /// that names the seed, so that it can be reproduced.
    pub fn run(&self, seed: u64, on_step: impl FnMut(&StepRecord)) -> Result<MissionRun, MissionError> {
        self.strategy.check_team(self.scenario.defender_count, self.scenario.attacker_count)?;
        if self.scenario.start.swarms > 1 {
            return Err(MissionError::Split(format!(
                "scenario {} {}: run it with `herd experiment patterns --scenes {}`",
                self.scenario.name,
                several_swarms(&self.scenario),
                self.scenario.name
            )));
        }
        if let Some((step, next)) = &self.hand_over
            && next.instance().is_none()
        {
            return Err(MissionError::HandOver(format!(
                "the {} baseline commands the defenders itself from the start; a hand-over at step {step} goes to \
                 policy or scripted",
                next.kind().name()
            )));
        }
        catch_unwind(AssertUnwindSafe(|| self.run_unguarded(seed, on_step))).map_err(|payload| panicked(seed, &payload))
    }

    fn run_unguarded(&self, seed: u64, on_step: impl FnMut(&StepRecord)) -> MissionRun {
        let start = self.start(seed);
        let mut world = World::new(&self.scenario, start.clone(), seed, self.options);
        if !self.crashes.is_empty() {
            world.crashes = DefenderCrashes::new(world.defenders.len(), self.crashes.iter().copied());
        }
        if let Strategy::Baseline(kind, config) = &self.strategy {
            return run_baseline(world, start, *kind, config.as_ref(), on_step);
        }
        let mut strategy = self.strategy.instance().expect("a formation strategy");
        let mut hand_over = self.hand_over.as_ref().map(|(k, s)| (*k, s.instance().expect("a formation strategy")));
        let mut links: Box<dyn LinkDelivery + Send> = match &self.links {
            Some(model) => model(seed),
            None => Box::new(PerfectLinks),
        };
        strategy.reset(&world.context);
        let (outcome, stepping, deciding) = run_to_end(
            &mut world,
            |world| {
                if hand_over.as_ref().is_some_and(|(k, _)| world.step == *k)
                    && let Some((_, mut next)) = hand_over.take()
                {
                    next.reset(&world.context);
                    strategy = next;
                }
                let observation = world.observe();
                let decision_clock = Instant::now();
                let decided = world.decide(&observation, strategy.as_mut(), links.as_mut());
                let deciding = decision_clock.elapsed();
                world.advance(&observation, decided);
                deciding
            },
            on_step,
        );
        MissionRun { world, start, outcome, stepping, deciding }
    }
}

/// A finished mission of a team split over several swarms.
pub struct SplitRun {
    /// The sub-groups at the end.
    pub world: SplitWorld,
    /// The start it ran from.
    pub start: InitialState,
    /// How it ended.
    pub outcome: Outcome,
    /// Time spent inside `SplitWorld::step`, summed over the mission.
    pub stepping: Duration,
}

/// What a scenario of several swarms does with them, for error messages: "splits its team
/// over K swarms, one sub-group each" or "meets K swarms one after the other".
pub fn several_swarms(scenario: &Scenario) -> String {
    let k = scenario.start.swarms;
    if scenario.start.arrival() == SwarmArrival::OneAfterAnother {
        format!("meets {k} swarms one after the other")
    } else {
        format!("splits its team over {k} swarms, one sub-group each")
    }
}

/// One finished mission of sequential swarms.
pub struct SequentialRun {
    /// The team and the merged swarms at the end.
    pub world: SequentialWorld,
    /// The start it ran from.
    pub start: InitialState,
    /// How it ended.
    pub outcome: Outcome,
    /// Time spent inside `SequentialWorld::step`, summed over the mission.
    pub stepping: Duration,
}

impl MissionPlan {
    /// Runs the mission with `seed` of a scenario whose swarms come one after the other
    /// ([`herding::world::sequential`]): one strategy for the team, reset at every merge;
    /// `on_step` sees the world after each step. A baseline does not run it (it decides no
    /// formation to re-open).
    pub fn run_sequential(
        &self,
        seed: u64,
        mut on_step: impl FnMut(&SequentialWorld),
    ) -> Result<SequentialRun, MissionError> {
        let Some(mut strategy) = self.strategy.instance() else {
            return Err(MissionError::Split(format!(
                "a baseline decides no formation and does not run the sequential swarms of {}",
                self.scenario.name
            )));
        };
        catch_unwind(AssertUnwindSafe(|| {
            let start = self.start(seed);
            let mut world = SequentialWorld::new(&self.scenario, &start, seed, self.options);
            strategy.reset(&world.world.context);
            let mut stepping = Duration::ZERO;
            let outcome = loop {
                if let Some(outcome) = world.outcome {
                    break outcome;
                }
                let clock = Instant::now();
                world.step(strategy.as_mut(), &mut PerfectLinks);
                stepping += clock.elapsed();
                on_step(&world);
            };
            SequentialRun { world, start, outcome, stepping }
        }))
        .map_err(|payload| panicked(seed, &payload))
    }

    /// Runs the mission with `seed` of a scenario that splits its team over several
    /// swarms ([`herding::world::split`]): one instance of the strategy per sub-group;
    /// `on_step` sees the whole world after each step. A baseline cannot be split (it
    /// forms its own groups).
    pub fn run_split(&self, seed: u64, mut on_step: impl FnMut(&SplitWorld)) -> Result<SplitRun, MissionError> {
        if self.strategy.instance().is_none() {
            return Err(MissionError::Split(format!(
                "a baseline forms its own groups and does not run the split team of {}",
                self.scenario.name
            )));
        }
        catch_unwind(AssertUnwindSafe(|| {
            let start = self.start(seed);
            let mut world = SplitWorld::new(&self.scenario, &start, seed, self.options);
            let mut strategies: Vec<Box<dyn DefenderStrategy>> = world
                .groups
                .iter()
                .map(|group| {
                    let mut strategy: Box<dyn DefenderStrategy> = self.strategy.instance().expect("checked above");
                    strategy.reset(&group.context);
                    strategy
                })
                .collect();
            let mut stepping = Duration::ZERO;
            let outcome = loop {
                if let Some(outcome) = world.outcome {
                    break outcome;
                }
                let clock = Instant::now();
                world.step(&mut strategies, &mut PerfectLinks);
                stepping += clock.elapsed();
                on_step(&world);
            };
            SplitRun { world, start, outcome, stepping }
        }))
        .map_err(|payload| panicked(seed, &payload))
    }
}

/// The error of a mission whose model panicked, with the panic's message.
fn panicked(seed: u64, payload: &Box<dyn std::any::Any + Send>) -> MissionError {
    let message = payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into());
    MissionError::Panicked { seed, message }
}

/// A baseline's mission (the comparison's protocol: it reads the true state, the faults and
/// the link model do not apply): [`BaselineDriver`] steps the world; its decision is timed
/// as `deciding`.
fn run_baseline(
    mut world: World,
    start: InitialState,
    kind: BaselineKind,
    config: &BaselineConfig,
    on_step: impl FnMut(&StepRecord),
) -> MissionRun {
    let mut driver = BaselineDriver::new(kind, config, &world).expect("checked by MissionPlan::run");
    let (outcome, stepping, deciding) = run_to_end(
        &mut world,
        |world| {
            let observation = world.observe();
            let decision_clock = Instant::now();
            let decided = driver.decide(world);
            let deciding = decision_clock.elapsed();
            driver.advance(world, &observation, decided);
            deciding
        },
        on_step,
    );
    MissionRun { world, start, outcome, stepping, deciding }
}

/// Steps `world` with `one_step` (which returns the time it spent deciding) until the
/// mission ends, handing each step's record to `on_step`; returns the outcome, the time
/// inside the steps and the part of it spent deciding.
fn run_to_end(
    world: &mut World,
    mut one_step: impl FnMut(&mut World) -> Duration,
    mut on_step: impl FnMut(&StepRecord),
) -> (Outcome, Duration, Duration) {
    let (mut stepping, mut deciding) = (Duration::ZERO, Duration::ZERO);
    let outcome = loop {
        if let Some(outcome) = world.outcome {
            break outcome;
        }
        let clock = Instant::now();
        deciding += one_step(world);
        stepping += clock.elapsed();
        on_step(world.last.as_ref().expect("a step was taken"));
    };
    (outcome, stepping, deciding)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every message is lost.
    struct Deaf;

    impl LinkDelivery for Deaf {
        fn delivered(&mut self, _step: u32, _from: usize, _to: usize) -> bool {
            false
        }
    }

    fn plan() -> MissionPlan {
        MissionPlan::new(Scenario::builtin("train").unwrap(), Strategy::Scripted)
    }

    #[test]
    fn the_same_seed_runs_the_same_mission_and_every_step_is_reported() {
        let (mut a, mut b) = (Vec::new(), Vec::new());
        let first = plan().run(4, |r| a.push(r.defenders.clone())).unwrap();
        let second = plan().run(4, |r| b.push(r.defenders.clone())).unwrap();
        assert_eq!(a, b);
        assert_eq!(a.len() as u32, first.world.step);
        assert_eq!((first.outcome, first.world.step), (second.outcome, second.world.step));
        assert_eq!(first.start.attacker_params, first.world.attacker_params);
    }

    #[test]
    fn the_plan_s_links_decide_which_estimates_arrive() {
        use std::sync::atomic::{AtomicU64, Ordering};
        // A perturbed start, so that the defenders must negotiate to agree.
        let options = WorldOptions { perturb_estimates: Some(0.1), ..WorldOptions::default() };
        let seen_seed = Arc::new(AtomicU64::new(0));
        let deaf: LinkModel = {
            let seen_seed = seen_seed.clone();
            Arc::new(move |seed| {
                seen_seed.store(seed, Ordering::Relaxed);
                Box::new(Deaf)
            })
        };
        let trajectory = |links: Option<LinkModel>| {
            let plan = MissionPlan { options, links, ..plan() };
            let mut estimates = Vec::new();
            plan.run(7, |r| estimates.push(r.estimates.clone())).unwrap();
            estimates
        };
        let (deaf, perfect) = (trajectory(Some(deaf)), trajectory(None));
        assert_eq!(seen_seed.load(Ordering::Relaxed), 7, "the links of the mission's seed");
        assert_eq!(deaf[0].len(), 8);
        assert_ne!(deaf[..20], perfect[..20], "without messages the estimates evolve apart");
    }

    #[test]
    fn a_hand_over_keeps_the_mission_until_its_step_and_changes_it_after() {
        let rates = |plan: &MissionPlan| {
            let mut rates = Vec::new();
            plan.run(5, |r| rates.push(r.rates.clone())).unwrap();
            rates
        };
        let shipped = Strategy::load(crate::choice::StrategyKind::Policy, None).unwrap();
        let policy = MissionPlan::new(Scenario::builtin("train").unwrap(), shipped);
        let handed = MissionPlan { hand_over: Some((40, Strategy::Scripted)), ..policy.clone() };
        let (before, after) = (rates(&policy), rates(&handed));
        assert_eq!(before[..40], after[..40], "the policy decides steps 0..40 in both");
        assert_ne!(before[40], after[40], "the script decides step 40");
        let at_start = MissionPlan { hand_over: Some((0, Strategy::Scripted)), ..policy.clone() };
        assert_eq!(rates(&at_start), rates(&plan()), "a hand-over at step 0 is the script's mission");
    }
}
