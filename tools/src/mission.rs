//! What every command shares: loading a scenario (with `--set` overrides), loading the
//! strategy once, and the mission plan of the command-line mission arguments (the missions
//! themselves run in `herding_policy::mission`).

use std::path::Path;

use anyhow::{Context, Result};
use herding::scenario::sample::deciding_team_sizes;
use herding::scenario::{Scenario, SwarmArrival};
use herding::world::without_negotiation;
use herding_policy::checkpoint::SHIPPED_MODEL_NAME;
use herding_policy::choice::{Strategy, StrategyKind};
use herding_policy::mission::MissionPlan;

use crate::cli::MissionArgs;

/// A builtin scenario name or a file, with `key.path=value` overrides applied before validation.
pub fn load_scenario(name_or_path: &str, overrides: &[String]) -> Result<Scenario> {
    // The scenario's errors already start with the name or path.
    Ok(Scenario::resolve_with(name_or_path, overrides)?)
}

/// The strategy of `kind`, the policy from the checkpoint folder `model` (default: the
/// shipped model embedded in the binary), loaded and checked once.
pub fn load_strategy(kind: StrategyKind, model: Option<&Path>) -> Result<Strategy> {
    Strategy::load(kind, model).with_context(|| {
        let from = model.map_or_else(|| SHIPPED_MODEL_NAME.to_string(), |dir| dir.display().to_string());
        format!("cannot load the policy from {from}")
    })
}

/// The plan of the command-line mission arguments; the strategy is loaded here, so a bad
/// checkpoint is reported before any mission runs.
pub fn plan_of(args: &MissionArgs) -> Result<MissionPlan> {
    let mut plan = MissionPlan::new(
        load_scenario(&args.scenario, &args.overrides)?,
        load_strategy(args.strategy, args.model.as_deref())?,
    );
    if args.no_negotiation {
        without_negotiation(&mut plan.scenario, &mut plan.options);
    }
    if let Strategy::Baseline(_, config) = &mut plan.strategy {
        config.guiding = args.baseline_guiding;
    }
    plan.init = args.init;
    plan.hidden = args.hidden;
    Ok(plan)
}

/// Prints, on stderr, what the strategy's team note says (a policy on a team it was not
/// trained on; see [`Strategy::team_note`]) for every team that decides apart: the
/// sub-groups of a split team, else the whole team.
pub fn print_team_note(strategy: &Strategy, scenario: &Scenario) {
    let mut sizes = deciding_team_sizes(scenario);
    sizes.sort_unstable();
    sizes.dedup();
    let split = scenario.start.arrival() == SwarmArrival::AtOnce;
    for size in sizes {
        if let Some(note) = strategy.team_note(size, &scenario.model) {
            let whose = if split { format!("sub-group of {size} defenders: ") } else { String::new() };
            eprintln!("note: {whose}{note}");
        }
    }
}

/// The number of worker threads: `requested`, or all cores.
pub fn threads(requested: Option<u64>) -> usize {
    requested
        .and_then(|t| usize::try_from(t).ok())
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .max(1)
}
