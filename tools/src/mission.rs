//! What every command shares: loading a scenario (with `--set` overrides), building
//! the defending strategy, and running one mission with its world steps timed.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::time::{Duration, Instant};

use std::path::Path;

use anyhow::{Context, Result, anyhow};
use herding::Outcome;
use herding::scenario::{HiddenSource, InitKind, InitialState, Scenario};
use herding::world::{DefenderStrategy, PerfectLinks, START_STREAM, StepRecord, World, WorldOptions, mission_rng};
use herding_policy::checkpoint::load_checkpoint;
use herding_policy::choice::{StrategyKind as ChoiceKind, build_strategy, shipped_model_dir};
use herding_policy::network::ComputeBackend;
use herding_policy::strategy::PolicyStrategy;

use crate::cli::{MissionArgs, StrategyKind};

/// A builtin scenario name or a file, with `key.path=value` overrides applied before validation.
pub fn load_scenario(name_or_path: &str, overrides: &[String]) -> Result<Scenario> {
    // The scenario's errors already start with the name or path.
    Ok(Scenario::resolve_with(name_or_path, overrides)?)
}

/// The defending-phase strategy of `kind` for missions of `scenario` (the policy from
/// the shipped model). Every trial builds its own (strategies keep per-mission state).
pub fn make_strategy(kind: StrategyKind, scenario: &Scenario) -> Result<Box<dyn DefenderStrategy + Send>> {
    let _ = scenario;
    make_strategy_from(kind, None)
}

/// As [`make_strategy`], with the policy loaded from the checkpoint folder `model`
/// (default: `models/policy`).
pub fn make_strategy_from(kind: StrategyKind, model: Option<&Path>) -> Result<Box<dyn DefenderStrategy + Send>> {
    let kind = choice_kind(kind);
    let dir = model.map(Path::to_path_buf).unwrap_or_else(shipped_model_dir);
    build_strategy(kind, Some(&dir)).with_context(|| format!("cannot load the policy from {}", dir.display()))
}

/// The policy crate's name for a command-line strategy.
pub fn choice_kind(kind: StrategyKind) -> ChoiceKind {
    match kind {
        StrategyKind::Scripted => ChoiceKind::Scripted,
        StrategyKind::Policy => ChoiceKind::Policy,
    }
}

/// The learned policy of the checkpoint folder `model` (default: `models/policy`), loaded once.
pub fn load_policy(model: Option<&Path>) -> Result<PolicyStrategy> {
    let dir = model.map(Path::to_path_buf).unwrap_or_else(shipped_model_dir);
    let checkpoint = load_checkpoint(&dir, ComputeBackend::default())
        .with_context(|| format!("cannot load the policy from {}", dir.display()))?;
    Ok(PolicyStrategy::from_checkpoint(&checkpoint)?)
}

/// Applies `--no-negotiation` (SPEC.md §9): c_theta = 0 and the start estimates perturbed
/// by +-10 % of each parameter's range.
pub fn without_negotiation(scenario: &mut Scenario, options: &mut WorldOptions) {
    scenario.model.negotiation.gain = 0.0;
    options.perturb_estimates = Some(0.1);
}

/// Everything that fixes a mission except its seed.
#[derive(Clone, Debug)]
pub struct MissionPlan {
    pub scenario: Scenario,
    pub strategy: StrategyKind,
    /// `--init`, overriding the scenario's default.
    pub init: Option<InitKind>,
    /// `--hidden`, overriding the scenario's default.
    pub hidden: Option<HiddenSource>,
    pub options: WorldOptions,
    /// The learned policy, loaded once (`--strategy policy`); each trial clones it.
    pub policy: Option<PolicyStrategy>,
}

impl MissionPlan {
    /// The plan of the command-line mission arguments; checks that the strategy can be built.
    pub fn from_args(args: &MissionArgs) -> Result<Self> {
        let mut scenario = load_scenario(&args.scenario, &args.overrides)?;
        let mut options = WorldOptions::default();
        if args.no_negotiation {
            without_negotiation(&mut scenario, &mut options);
        }
        let policy = match args.strategy {
            StrategyKind::Policy => Some(load_policy(args.model.as_deref())?),
            StrategyKind::Scripted => None,
        };
        Ok(Self {
            scenario,
            strategy: args.strategy,
            init: args.init.map(InitKind::from),
            hidden: args.hidden.map(HiddenSource::from),
            options,
            policy,
        })
    }

    /// The start of the mission with `seed` (drawn from the START stream of `seed`).
    pub fn start(&self, seed: u64) -> InitialState {
        self.scenario.sample_start(&mut mission_rng(seed, START_STREAM), self.init, self.hidden)
    }

    /// Runs the mission with `seed` (start and sensing noise) to its end, handing every
    /// step's record to `on_step`; only the `World::step` calls are timed. A panic inside
    /// the model becomes an error that names the seed (so that it can be reproduced).
    pub fn run(&self, seed: u64, on_step: impl FnMut(&StepRecord)) -> Result<MissionRun> {
        catch_unwind(AssertUnwindSafe(|| self.run_unguarded(seed, on_step))).map_err(|payload| {
            let message = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            anyhow!("the model panicked in the mission with seed {seed}: {message}")
        })?
    }

    fn run_unguarded(&self, seed: u64, mut on_step: impl FnMut(&StepRecord)) -> Result<MissionRun> {
        let start = self.start(seed);
        let mut world = World::new(&self.scenario, start.clone(), seed, self.options);
        let mut strategy: Box<dyn DefenderStrategy + Send> = match &self.policy {
            Some(policy) => Box::new(policy.clone()),
            None => make_strategy(self.strategy, &self.scenario)?,
        };
        strategy.reset(&world.context);
        let mut stepping = Duration::ZERO;
        while world.outcome.is_none() {
            let clock = Instant::now();
            let record = world.step(strategy.as_mut(), &mut PerfectLinks);
            stepping += clock.elapsed();
            on_step(record);
        }
        let outcome = world.outcome.context("a finished mission has an outcome")?;
        Ok(MissionRun { world, start, outcome, stepping })
    }
}

/// A finished mission.
pub struct MissionRun {
    pub world: World,
    /// The start it ran from (its `init` is front or behind, as drawn).
    pub start: InitialState,
    pub outcome: Outcome,
    /// Time spent inside `World::step`, summed over the mission.
    pub stepping: Duration,
}

impl MissionRun {
    /// Mean compute time of one world step, µs.
    pub fn step_time_us(&self) -> f64 {
        if self.world.step == 0 { 0.0 } else { self.stepping.as_secs_f64() * 1e6 / self.world.step as f64 }
    }
}

/// The name of a drawn start.
pub fn init_name(init: InitKind) -> &'static str {
    match init {
        InitKind::Front => "front",
        InitKind::Behind => "behind",
        InitKind::Mixed => "mixed",
    }
}
