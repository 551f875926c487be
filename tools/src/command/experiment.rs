//! `herd experiment comm|ablation|rewards|scale|barrier|compare|patterns`: the paper's
//! Table III, Fig. 7, Fig. 6, Table V, Table IV, Fig. 8 and Figs. 10-11 on
//! the shared harness (`herding_policy::mission` and `evaluation`: parallel trials,
//! progress bar, results folder, `--trials`, `--quick`).

use anyhow::{Result, bail};
use herding::formation::transfer::TransferMode;
use herding_policy::choice::{Strategy, StrategyKind};
use herding_policy::herding_training::TrainingPlan;
use herding_policy::mission::MissionPlan;
use herding_policy::reward::RewardVariant;
use herding_policy::training::TrainingConfig;

use super::{Verdict, print, wrote};
use crate::cli::{
    AblationArgs, BarrierArgs, CommArgs, CompareArgs, ExperimentCommand, ExperimentCommon, PatternsArgs, RewardsArgs,
    ScaleArgs,
};
use crate::experiment::{ablation, barrier, comm, comm_constellation, compare, patterns, rewards, scale};
use crate::mission::{load_scenario, load_strategy, threads};

fn trials(common: &ExperimentCommon, quick_trials: usize) -> usize {
    common.trials.map_or(if common.quick { quick_trials } else { 100 }, |t| t as usize)
}

/// The missions of the common arguments: their scenario and strategy (loaded once).
fn base_plan(common: &ExperimentCommon) -> Result<MissionPlan> {
    Ok(MissionPlan::new(
        load_scenario(&common.scenario, &common.overrides)?,
        load_strategy(common.strategy, common.model.as_deref())?,
    ))
}

/// Runs an experiment.
pub fn run(command: &ExperimentCommand) -> Result<Verdict> {
    match command {
        ExperimentCommand::Comm(args) => run_comm(args),
        ExperimentCommand::Scale(args) => run_scale(args),
        ExperimentCommand::Barrier(args) => run_barrier(args),
        ExperimentCommand::Ablation(args) => run_ablation(args),
        ExperimentCommand::Rewards(args) => run_rewards(args),
        ExperimentCommand::Compare(args) => run_compare(args),
        ExperimentCommand::Patterns(args) => run_patterns(args),
    }
}

/// `herd experiment patterns`: Figs. 10 and 11.
fn run_patterns(args: &PatternsArgs) -> Result<Verdict> {
    let common = &args.common;
    if common.scenario != "train" {
        bail!("herd experiment patterns takes its scenes from --scenes, not --scenario");
    }
    let trials = common.trials.map_or(if common.quick { 2 } else { 50 }, |t| t as usize);
    let plan = patterns::PatternsPlan {
        scenes: args.scenes.clone(),
        overrides: &common.overrides,
        strategy: load_strategy(common.strategy, common.model.as_deref())?,
        trials,
        seed: common.seed,
        threads: threads(common.threads),
        quiet: common.quiet,
        shown_seed: args.shown_seed.unwrap_or(common.seed),
    };
    let out = common.out.clone().unwrap_or_else(|| "out/experiment/patterns".into());
    let (rows, mut written) = patterns::run(&plan, &out)?;
    let title = format!(
        "Attack patterns and lab scenes: {trials} trials per scene, seeds {}-{}",
        common.seed,
        common.seed + trials as u64 - 1
    );
    written.splice(0..0, patterns::write_results(&out, &rows, &title)?);
    let mut report = patterns::markdown(&rows);
    report += &wrote(&written);
    print(&report)?;
    Ok(Verdict::Success)
}

/// `herd experiment compare`: Fig. 8.
fn run_compare(args: &CompareArgs) -> Result<Verdict> {
    let common = &args.common;
    if common.scenario != "train" {
        bail!("herd experiment compare takes its conditions from --scenarios, not --scenario");
    }
    if common.strategy.baseline().is_some() {
        bail!(
            "--strategy {} is a baseline: --strategy names the formation method compared (policy or scripted), \
             --baselines the baselines",
            common.strategy.name()
        );
    }
    let ours = load_strategy(common.strategy, common.model.as_deref())?;
    let labels = ["condition 1", "condition 2"];
    let mut cells = Vec::new();
    for (k, name) in args.scenarios.iter().enumerate() {
        let scenario = load_scenario(name, &common.overrides)?;
        let condition = labels.get(k).map_or_else(|| format!("condition {}", k + 1), |l| l.to_string());
        let mut methods = vec![(common.strategy.name().to_string(), ours.clone())];
        for &b in &args.baselines {
            let strategy = Strategy::Baseline(b, Box::default());
            strategy
                .check_team(scenario.defender_count, scenario.attacker_count)
                .map_err(|e| anyhow::anyhow!("scenario {name}: {e}"))?;
            methods.push((b.name().to_string(), strategy));
        }
        for (method, strategy) in methods {
            cells.push(compare::Cell {
                condition: condition.clone(),
                method,
                plan: MissionPlan::new(scenario.clone(), strategy),
            });
        }
    }
    let trials = trials(common, 3);
    let out = common.out.clone().unwrap_or_else(|| "out/experiment/compare".into());
    let shown_seed = args.shown_seed.unwrap_or(common.seed);
    let (results, mut written) =
        compare::run(&cells, shown_seed, common.seed, trials, threads(common.threads), &out, common.quiet)?;
    let mut report =
        format!("Fig. 8: {trials} trials per cell, seeds {}-{}\n\n", common.seed, common.seed + trials as u64 - 1);
    report += &compare::markdown(&results);
    written.sort();
    report += &wrote(&written);
    print(&report)?;
    Ok(Verdict::Success)
}

/// `herd experiment scale`: Table V.
fn run_scale(args: &ScaleArgs) -> Result<Verdict> {
    let common = &args.common;
    if common.scenario != "train" {
        bail!("herd experiment scale takes its scenarios from --scenarios, not --scenario");
    }
    let policy = load_strategy(StrategyKind::Policy, common.model.as_deref())?;
    let mut deciders =
        vec![scale::Decider::Policy(TransferMode::Paper), scale::Decider::Policy(TransferMode::Consistent)];
    if !args.no_scripted {
        deciders.push(scale::Decider::Scripted);
    }
    let trials = trials(common, 3);
    let plan = scale::ScalePlan {
        scenarios: args.scenarios.clone(),
        overrides: &common.overrides,
        policy,
        deciders,
        trials,
        seed: common.seed,
        threads: threads(common.threads),
        quiet: common.quiet,
        shown_seed: args.shown_seed.unwrap_or(common.seed),
    };
    let out = common.out.clone().unwrap_or_else(|| "out/experiment/scale".into());
    let (rows, mut written) = scale::run(&plan, &out)?;
    let title = format!("Table V: {trials} trials per row, seeds {}-{}", common.seed, common.seed + trials as u64 - 1);
    written.splice(0..0, scale::write_results(&out, &rows, &title)?);
    let mut report = scale::markdown(&rows);
    report += &wrote(&written);
    print(&report)?;
    Ok(Verdict::Success)
}

/// `herd experiment barrier`: Table IV.
fn run_barrier(args: &BarrierArgs) -> Result<Verdict> {
    let common = &args.common;
    if let Some(bad) = args.lambdas.iter().find(|l| !(l.is_finite() && **l > 0.0)) {
        bail!("--lambdas: {bad} is not a threshold coefficient (a finite number above 0)");
    }
    let trials = trials(common, 3);
    let variants = barrier::Variant::paper_rows();
    let plan = barrier::BarrierPlan {
        scenario: &common.scenario,
        overrides: &common.overrides,
        strategy: load_strategy(common.strategy, common.model.as_deref())?,
        lambdas: args.lambdas.clone(),
        variants: variants.clone(),
        trials,
        seed: common.seed,
        threads: threads(common.threads),
        quiet: common.quiet,
    };
    let cells = barrier::run(&plan)?;
    let title = format!(
        "Table IV: success rate, ours (paper): {}, {} trials per cell, {}",
        common.strategy.name(),
        trials,
        common.scenario
    );
    let out = common.out.clone().unwrap_or_else(|| "out/experiment/barrier".into());
    let written = barrier::write_results(&out, &cells, &variants, &args.lambdas, &title)?;
    let mut report = barrier::markdown(&cells, &variants, &args.lambdas);
    report += &wrote(&written);
    print(&report)?;
    Ok(Verdict::Success)
}

fn run_comm(args: &CommArgs) -> Result<Verdict> {
    let common = &args.common;
    let base = base_plan(common)?;
    let trials = trials(common, 3);
    if args.constellation {
        return run_comm_constellation(args, &base, trials);
    }
    let scenario_name = base.scenario.name.clone();
    let plan = comm::CommPlan {
        base,
        radii: args.radii.clone(),
        losses: args.losses.clone(),
        broadcast: args.broadcast.rows(),
        trials,
        seed: common.seed,
        threads: threads(common.threads),
        quiet: common.quiet,
        perturb: args.perturb,
    };
    let cells = comm::run(&plan)?;
    let title = format!(
        "Table III: success rate, ours (paper): {}, {} trials per cell, {}, start estimates perturbed by {}",
        common.strategy.name(),
        trials,
        scenario_name,
        args.perturb
    );
    let out = common.out.clone().unwrap_or_else(|| "out/experiment/comm".into());
    let rows = args.broadcast.rows();
    let written = comm::write_results(&out, &cells, &args.radii, &args.losses, &rows, &title)?;
    let mut report = comm::markdown(&cells, &args.radii, &args.losses, &rows);
    report += &wrote(&written);
    print(&report)?;
    Ok(Verdict::Success)
}

/// `herd experiment comm --constellation`: each cell through the constellation and in
/// process, trial by trial.
fn run_comm_constellation(args: &CommArgs, base: &MissionPlan, trials: usize) -> Result<Verdict> {
    let common = &args.common;
    let out = common.out.clone().unwrap_or_else(|| "out/experiment/comm-constellation".into());
    let mut report = String::new();
    let mut written = Vec::new();
    for &radius in &args.radii {
        for &loss in &args.losses {
            let dir = out.join(format!("r{radius}-loss{loss}"));
            let plan = comm_constellation::CellPlan {
                scenario_name: &common.scenario,
                overrides: &common.overrides,
                base,
                model: common.model.as_deref(),
                comm_radius: radius,
                loss,
                perturb: args.perturb,
                trials,
                seed: common.seed,
                out: &dir,
                quiet: common.quiet,
            };
            let cell = comm_constellation::run(&plan)?;
            let md = comm_constellation::markdown(&cell, comm::paper_value(radius, loss));
            written.push(crate::experiment::write(&dir, "comparison.md", &md)?);
            written.push(crate::experiment::write(&dir, "comparison.json", &serde_json::to_string_pretty(&cell)?)?);
            report += &md;
            report += "\n";
        }
    }
    report += &wrote(&written);
    print(&report)?;
    Ok(Verdict::Success)
}

/// The strategy of the "without velocity observation" variant: a policy trained without
/// it (`--no-velocity-model`, whose metadata must say so), or the full policy with its
/// velocity features fixed. The scripted strategy observes no velocity to take away.
fn no_velocity_strategy(args: &AblationArgs, full: &Strategy) -> Result<Strategy> {
    let common = &args.common;
    match (common.strategy, &args.no_velocity_model) {
        (StrategyKind::Scripted, _) => bail!(
            "the velocity ablation needs --strategy policy: the scripted strategy does not observe the swarm's \
             velocity, so its \"without velocity observation\" variant would be the full method again"
        ),
        (StrategyKind::Voronoi | StrategyKind::Satellite | StrategyKind::Mpc, _) => bail!(
            "the ablation takes the formation method apart (negotiation, velocity observation): --strategy {} is a \
             baseline of the comparison, which has neither; run `herd experiment compare` for the baselines",
            common.strategy.name()
        ),
        (StrategyKind::Policy, Some(dir)) => {
            let strategy = load_strategy(StrategyKind::Policy, Some(dir))?;
            let Strategy::Policy(policy) = &strategy else { unreachable!("a policy was loaded") };
            if policy.encoder().velocity_observation {
                bail!(
                    "--no-velocity-model {}: its metadata says velocity_observation = true, so it is not a policy \
                     trained without velocity observation (train one with `herd train --no-velocity-observation`)",
                    dir.display()
                );
            }
            Ok(strategy)
        }
        (StrategyKind::Policy, None) => match full {
            Strategy::Policy(policy) => {
                Ok(Strategy::Policy(Box::new(policy.as_ref().clone().without_velocity_observation())))
            }
            Strategy::Scripted | Strategy::Baseline(..) => unreachable!("--strategy policy loads a policy"),
        },
    }
}

fn run_ablation(args: &AblationArgs) -> Result<Verdict> {
    let common = &args.common;
    let mut full = base_plan(common)?;
    full.init = args.init;
    let variants = ablation::variants(&full, no_velocity_strategy(args, &full.strategy)?);
    let trials = trials(common, 3);
    let out = common.out.clone().unwrap_or_else(|| "out/experiment/ablation".into());
    let shown_seed = args.shown_seed.unwrap_or(common.seed);
    let (results, written) =
        ablation::run(&variants, shown_seed, common.seed, trials, threads(common.threads), &out, common.quiet)?;
    let mut report = ablation::markdown(&results, shown_seed);
    report += &wrote(&written);
    print(&report)?;
    Ok(Verdict::Success)
}

/// `herd experiment rewards`: trains (or reuses) the four runs, then compares them.
fn run_rewards(args: &RewardsArgs) -> Result<Verdict> {
    let episodes = if args.quick { 3 } else { args.episodes };
    if episodes == 0 {
        bail!("--episodes must be at least 1 (the runs' shared budget)");
    }
    let seeds: Vec<u64> = (args.seed..args.seed + args.seeds).collect();
    let learner = format!(
        "--pipeline {} --algo {}, {episodes} episodes, seeds {}-{}",
        args.pipeline.name(),
        format!("{:?}", args.algorithm).to_lowercase(),
        seeds[0],
        seeds[seeds.len() - 1]
    );
    let out = args.out.clone().unwrap_or_else(|| "out/experiment/rewards".into());
    let scenario = load_scenario("train", &[])?;
    let mut runs = Vec::new();
    for init in [herding::InitKind::Front, herding::InitKind::Behind] {
        for reward in [RewardVariant::StateDependent, RewardVariant::StaticWeight] {
            for &seed in &seeds {
                let dir = rewards::run_dir(&out, reward.name(), init.name(), seed);
                let finished = dir.join("train.csv").is_file() && dir.join("eval.json").is_file();
                if !(args.reuse && finished) {
                    let mut training = TrainingConfig::new(args.pipeline, args.algorithm, seed);
                    if args.quick {
                        training.demonstrations.episodes = 3;
                        training.behaviour_cloning.steps = 5;
                        training.actor_frozen_steps = 50;
                    }
                    let mut plan = TrainingPlan::new(scenario.clone(), training, dir.clone());
                    if args.quick {
                        plan.eval_episodes = 3;
                    }
                    plan.init = init;
                    plan.reward = reward;
                    plan.episodes = episodes;
                    plan.threads = threads(None);
                    plan.command_line =
                        format!("herd experiment rewards ({} from {}, seed {seed})", reward.name(), init.name());
                    eprintln!(
                        "training {} from {} with seed {seed} into {}",
                        reward.name(),
                        init.name(),
                        dir.display()
                    );
                    super::train::train_with_progress(&plan, false)?;
                }
                runs.push(rewards::read_run(&dir, reward.name(), init.name(), seed)?);
            }
        }
    }
    let written = rewards::write_results(&out, &runs, &learner)?;
    let mut report = rewards::markdown(&runs, &learner);
    report += &wrote(&written);
    print(&report)?;
    Ok(Verdict::Success)
}
