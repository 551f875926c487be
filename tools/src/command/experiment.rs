//! `herd experiment comm|ablation`: the paper's Table III and Fig. 7 on the shared
//! experiment harness (parallel trials, progress bar, results folder, `--trials`,
//! `--quick`).

use anyhow::Result;
use herding::scenario::InitKind;
use herding::world::DefenderStrategy;

use super::{Verdict, print};
use crate::cli::{AblationArgs, CommArgs, ExperimentCommand, ExperimentCommon, RewardsArgs, StrategyKind};
use crate::experiment::{ablation, comm, comm_constellation, rewards, threads};
use crate::mission::{choice_kind, load_policy, load_scenario};

type Factory = Box<dyn Fn() -> Result<Box<dyn DefenderStrategy + Send>> + Sync>;

/// The strategy factory of the common arguments (a policy is loaded once and cloned);
/// `without_velocity` fixes the policy's velocity features.
fn factory(common: &ExperimentCommon, without_velocity: bool) -> Result<Factory> {
    Ok(match common.strategy {
        StrategyKind::Scripted => {
            Box::new(
                || Ok(Box::new(herding::scripted::ScriptedStrategy::default()) as Box<dyn DefenderStrategy + Send>),
            )
        }
        StrategyKind::Policy => {
            let mut policy = load_policy(common.model.as_deref())?;
            if without_velocity {
                policy = policy.without_velocity_observation();
            }
            Box::new(move || Ok(Box::new(policy.clone()) as Box<dyn DefenderStrategy + Send>))
        }
    })
}

fn trials(common: &ExperimentCommon, quick_trials: usize) -> usize {
    common.trials.map_or(if common.quick { quick_trials } else { 100 }, |t| t as usize)
}

/// Runs an experiment.
pub fn run(command: &ExperimentCommand) -> Result<Verdict> {
    match command {
        ExperimentCommand::Comm(args) => run_comm(args),
        ExperimentCommand::Ablation(args) => run_ablation(args),
        ExperimentCommand::Rewards(args) => run_rewards(args),
    }
}

fn run_comm(args: &CommArgs) -> Result<Verdict> {
    let common = &args.common;
    let scenario = load_scenario(&common.scenario, &common.overrides)?;
    let strategy = factory(common, false)?;
    let trials = trials(common, 3);
    if args.constellation {
        return run_comm_constellation(args, &scenario, strategy.as_ref(), trials);
    }
    let plan = comm::CommPlan {
        scenario: &scenario,
        radii: args.radii.clone(),
        losses: args.losses.clone(),
        trials,
        seed: common.seed,
        threads: threads(common.threads),
        strategy: strategy.as_ref(),
        quiet: common.quiet,
        perturb: args.perturb,
    };
    let cells = comm::run(&plan)?;
    let title = format!(
        "Table III: success rate, ours (paper): {}, {} trials per cell, {}, start estimates perturbed by {}",
        common.strategy.name(),
        trials,
        scenario.name,
        args.perturb
    );
    let out = common.out.clone().unwrap_or_else(|| "out/experiment/comm".into());
    let written = comm::write_results(&out, &cells, &args.radii, &args.losses, &title)?;
    let mut report = comm::markdown(&cells, &args.radii, &args.losses);
    for path in written {
        report += &format!("wrote {}\n", path.display());
    }
    print(&report)?;
    Ok(Verdict::Success)
}

/// `herd experiment comm --constellation`: each cell through the constellation and in
/// process, trial by trial.
fn run_comm_constellation(
    args: &CommArgs,
    scenario: &herding::scenario::Scenario,
    strategy: &(dyn Fn() -> Result<Box<dyn DefenderStrategy + Send>> + Sync),
    trials: usize,
) -> Result<Verdict> {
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
                scenario,
                strategy_kind: choice_kind(common.strategy),
                model: common.model.as_deref(),
                strategy,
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
    for path in written {
        report += &format!("wrote {}\n", path.display());
    }
    print(&report)?;
    Ok(Verdict::Success)
}

fn run_ablation(args: &AblationArgs) -> Result<Verdict> {
    let common = &args.common;
    let scenario = load_scenario(&common.scenario, &common.overrides)?;
    let full = factory(common, false)?;
    let blind: Factory = match (&args.no_velocity_model, common.strategy) {
        (Some(path), _) => {
            let policy = load_policy(Some(path))?;
            Box::new(move || Ok(Box::new(policy.clone()) as Box<dyn DefenderStrategy + Send>))
        }
        (None, _) => factory(common, true)?,
    };
    let variants = ablation::variants(&scenario, full.as_ref(), blind.as_ref());
    let trials = trials(common, 3);
    let out = common.out.clone().unwrap_or_else(|| "out/experiment/ablation".into());
    let init = args.init.map(InitKind::from);
    let (results, written) = ablation::run(
        &variants,
        init,
        args.shown_seed.unwrap_or(common.seed),
        common.seed,
        trials,
        threads(common.threads),
        &out,
        common.quiet,
    )?;
    let mut report = ablation::markdown(&results, args.shown_seed.unwrap_or(common.seed));
    for path in written {
        report += &format!("wrote {}\n", path.display());
    }
    print(&report)?;
    Ok(Verdict::Success)
}

/// `herd experiment rewards`: trains (or reuses) the four runs, then compares them.
fn run_rewards(args: &RewardsArgs) -> Result<Verdict> {
    use clap::ValueEnum;
    let name = |v: &dyn Fn() -> Option<clap::builder::PossibleValue>| {
        v().map(|p| p.get_name().to_string()).unwrap_or_default()
    };
    let pipeline = name(&|| args.pipeline.to_possible_value());
    let algorithm = name(&|| args.algorithm.to_possible_value());
    let episodes = if args.quick { 3 } else { args.episodes };
    if episodes == 0 {
        anyhow::bail!("--episodes must be at least 1 (the runs' shared budget)");
    }
    let learner = format!("--pipeline {pipeline} --algo {algorithm}, {episodes} episodes, seed {}", args.seed);
    let out = args.out.clone().unwrap_or_else(|| "out/experiment/rewards".into());
    let mut runs = Vec::new();
    for init in ["front", "behind"] {
        for reward in ["state-dependent", "static"] {
            let dir = rewards::run_dir(&out, reward, init);
            let finished = dir.join("train.csv").is_file() && dir.join("eval.json").is_file();
            if !(args.reuse && finished) {
                let mut argv: Vec<String> = [
                    "herd",
                    "train",
                    "--init",
                    init,
                    "--reward",
                    reward,
                    "--pipeline",
                    &pipeline,
                    "--algo",
                    &algorithm,
                ]
                .iter()
                .map(|s| s.to_string())
                .collect();
                argv.extend(["--episodes".into(), episodes.to_string(), "--seed".into(), args.seed.to_string()]);
                argv.extend(["--out".into(), dir.display().to_string()]);
                if args.quick {
                    argv.extend(
                        ["--eval-episodes", "3", "--demo-episodes", "3", "--bc-steps", "5", "--frozen-steps", "50"]
                            .map(String::from),
                    );
                }
                let cli = <crate::cli::Cli as clap::Parser>::try_parse_from(&argv)?;
                let crate::cli::Command::Train(train) = cli.command else { unreachable!("parsed as herd train") };
                eprintln!("training {reward} from {init} into {}", dir.display());
                super::train::run(&train)?;
            }
            runs.push(rewards::read_run(&dir, reward, init)?);
        }
    }
    let written = rewards::write_results(&out, &runs, &learner)?;
    let mut report = rewards::markdown(&runs, &learner);
    for path in written {
        report += &format!("wrote {}\n", path.display());
    }
    print(&report)?;
    Ok(Verdict::Success)
}
