//! `herd train`: trains a formation policy with one of the pipelines of
//! `herding_policy::pipeline` and writes, into the output folder, as it goes:
//!
//! ```text
//! train.csv                one row per episode (flushed every episode)
//! checkpoints/epNNNNNN/    a policy checkpoint every --checkpoint-every episodes
//! model/                   the final checkpoint (metadata.json, actor.bpk, critics.bpk)
//! learning_curve.png|svg   return and success rate against the episode (paper Fig. 6)
//! eval.json                deterministic evaluation on fresh seeds, front and behind
//! ```
//! `--minutes` stops cleanly after the episode that crosses the budget; everything above
//! is still written.

pub mod curve;

use std::collections::VecDeque;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, anyhow};
use herding::scenario::{InitKind, Scenario};
use herding_policy::checkpoint::{CHECKPOINT_FORMAT_VERSION, CheckpointMetadata, load_checkpoint, save_checkpoint};
use herding_policy::herding_env::{HerdingEnv, HerdingEnvConfig};
use herding_policy::herding_eval::{EvaluationSummary, evaluate_herding};
use herding_policy::inference::ActorInference;
use herding_policy::learner::Algorithm;
use herding_policy::network::ComputeBackend;
use herding_policy::pipeline::{EpisodeLog, Pipeline, PipelineConfig, PipelineRun};
use herding_policy::reward::RewardVariant;
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;

use super::Verdict;
use crate::cli::{AlgoArg, PipelineArg, RewardArg, TrainArgs};
use crate::figures;
use crate::mission::{init_name, load_scenario};
use curve::{LearningCurve, WINDOW};

/// First seed of the final evaluation (far from the training episodes' seeds).
pub const EVAL_FIRST_SEED: u64 = 1_000_000;
/// First seed of the validation at checkpoints (apart from evaluation and `herd eval`'s 0..).
pub const VALIDATION_FIRST_SEED: u64 = 2_000_000;

/// A checkpoint's validation, front and behind.
#[derive(Clone, Debug, Serialize)]
pub struct Validation {
    /// Episodes done at the checkpoint.
    pub episode: usize,
    pub front: EvaluationSummary,
    pub behind: EvaluationSummary,
}

impl Validation {
    /// Higher is better: the worse start's success rate, then the mean, then a shorter
    /// mean median time to surround.
    fn score(&self) -> (f64, f64, f64) {
        let (f, b) = (self.front.success_rate, self.behind.success_rate);
        let time = |e: &EvaluationSummary| e.median_surround_time_s.unwrap_or(f64::INFINITY);
        (f.min(b), f + b, -(time(&self.front) + time(&self.behind)))
    }
}

/// The best validated checkpoint and its final evaluation.
#[derive(Debug, Serialize)]
pub struct BestCheckpoint {
    pub validation: Validation,
    pub eval_front: EvaluationSummary,
    pub eval_behind: EvaluationSummary,
}

/// `eval.json`.
#[derive(Debug, Serialize)]
pub struct TrainReport {
    pub command_line: String,
    pub pipeline: String,
    pub algorithm: Algorithm,
    pub reward: RewardVariant,
    pub init: String,
    pub seed: u64,
    pub reward_scale: f64,
    pub episodes: usize,
    pub env_steps: u64,
    pub wall_time_s: f64,
    /// Scripted demonstrations: episodes, surrounded, pairs, transitions.
    pub demonstrations: Option<herding_policy::pipeline::DemonstrationStats>,
    /// Behaviour-cloning MSE (first 100 steps, last 100 steps).
    pub behaviour_cloning_mse: Option<(f32, f32)>,
    /// Success rate of the last 100 training episodes (with exploration noise).
    pub training_success_last_100: f64,
    /// Deterministic evaluation of the final networks from the front and from behind.
    pub eval_front: EvaluationSummary,
    pub eval_behind: EvaluationSummary,
    /// The best validated checkpoint (`best/`), with `--validation-episodes`.
    pub best: Option<BestCheckpoint>,
}

fn reward_variant(arg: RewardArg) -> RewardVariant {
    match arg {
        RewardArg::StateDependent => RewardVariant::StateDependent,
        RewardArg::Static => RewardVariant::StaticWeight,
        RewardArg::DistanceKept => RewardVariant::DistanceKept,
    }
}

fn algorithm(arg: AlgoArg) -> Algorithm {
    match arg {
        AlgoArg::Ddpg => Algorithm::Ddpg,
        AlgoArg::Td3 => Algorithm::Td3,
    }
}

fn pipeline(arg: PipelineArg) -> Pipeline {
    match arg {
        PipelineArg::Pure => Pipeline::Pure,
        PipelineArg::Bc => Pipeline::Bc,
        PipelineArg::Td3bc => Pipeline::Td3bc,
    }
}

/// `git rev-parse HEAD`, or "unknown" outside a repository.
fn git_revision() -> String {
    std::process::Command::new("git")
        .args(["rev-parse", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .map(|s| s.trim().to_string())
        .unwrap_or_else(|| "unknown".into())
}

/// The command line, arguments with spaces quoted.
fn command_line() -> String {
    std::env::args().map(|a| if a.contains(' ') { format!("'{a}'") } else { a }).collect::<Vec<_>>().join(" ")
}

/// Writes the run's current networks as a policy checkpoint.
fn save(run: &PipelineRun, dir: &Path, base: &CheckpointMetadata) -> Result<()> {
    let metadata = CheckpointMetadata { episodes: run.episodes_done(), ..base.clone() };
    let learner = run.learner();
    save_checkpoint(dir, &metadata, &learner.actor(), Some(&learner.critics()))
        .with_context(|| format!("cannot write the checkpoint {}", dir.display()))
}

/// The current actor on `episodes` validation missions from each start.
fn validate(run: &PipelineRun, scenario: &Scenario, reward: RewardVariant, episodes: usize) -> Validation {
    let actor = ActorInference::from_actor(&run.learner().actor());
    let eval = |init| evaluate_herding(scenario, Some(init), reward, &actor, episodes, VALIDATION_FIRST_SEED);
    Validation { episode: run.episodes_done(), front: eval(InitKind::Front), behind: eval(InitKind::Behind) }
}

/// One CSV row of an episode.
fn csv_row(log: &EpisodeLog, elapsed_s: f64) -> String {
    let outcome = log.info.outcome.map_or("cut", |o| o.name());
    let opt = |v: Option<f32>| v.map(|x| format!("{x:.6}")).unwrap_or_default();
    format!(
        "{},{},{:.3},{},{},{},{},{},{},{:.2}\n",
        log.episode,
        log.steps,
        log.episode_return,
        outcome,
        u8::from(log.info.surrounded()),
        opt(log.critic_loss),
        opt(log.behaviour_cloning_loss),
        init_name(log.info.start),
        u8::from(log.info.hidden_drawn),
        elapsed_s
    )
}

const CSV_HEADER: &str = "episode,steps,return,outcome,success,critic_loss,bc_loss,start,hidden_drawn,time_s\n";

/// Builds the run (fresh or resumed) and the checkpoint metadata it will write.
fn prepare(args: &TrainArgs, scenario: &Scenario) -> Result<(PipelineRun, CheckpointMetadata)> {
    let reward = reward_variant(args.reward);
    let env_config = HerdingEnvConfig {
        init: Some(InitKind::from(args.init)),
        reward,
        fixed_hidden_episodes: args.fixed_hidden_episodes,
        step_cap: args.step_cap.max(1),
        ..HerdingEnvConfig::default()
    };
    let env = HerdingEnv::new(scenario.clone(), env_config);
    let mut config = PipelineConfig::new(pipeline(args.pipeline), algorithm(args.algorithm), args.seed);
    config.demo_episodes = args.demo_episodes;
    config.behaviour_cloning.steps = args.bc_steps;
    config.actor_frozen_steps = args.frozen_steps;
    config.actor_learning_rate = args.actor_lr;
    let base = CheckpointMetadata {
        format_version: CHECKPOINT_FORMAT_VERSION,
        network: herding_policy::network::NetworkShape::default(),
        state_bounds: env.encoder().bounds.features.to_vec(),
        action_scale: env.action_map().bounds.scale().to_vec(),
        team_size: scenario.defender_count,
        reward_variant: reward,
        algorithm: config.algorithm,
        seed: args.seed,
        command_line: command_line(),
        git_revision: git_revision(),
        episodes: 0,
        velocity_observation: env.encoder().velocity_observation,
        notes: format!(
            "pipeline {}; reward scale {}; actor lr {}; {}",
            config.pipeline.name(),
            config.reward_scale,
            config.actor_learning_rate,
            match config.pipeline {
                Pipeline::Pure => "no demonstrations".to_string(),
                Pipeline::Bc => format!("bc from scripted ({} demo episodes), plain fine-tuning", config.demo_episodes),
                Pipeline::Td3bc => format!(
                    "bc from scripted ({} demo episodes), td3+bc alpha {}",
                    config.demo_episodes, config.behaviour_cloning_alpha
                ),
            }
        ),
    };
    let run = match &args.resume {
        Some(dir) => {
            let checkpoint = load_checkpoint(dir, ComputeBackend::default())
                .with_context(|| format!("cannot resume from {}", dir.display()))?;
            let done = checkpoint.metadata.episodes;
            PipelineRun::resume(config, env, checkpoint.actor, checkpoint.critics, done)
        }
        None => PipelineRun::new(config, env),
    };
    Ok((run, base))
}

/// Runs `herd train`.
pub fn run(args: &TrainArgs) -> Result<Verdict> {
    let clock = Instant::now();
    let scenario = load_scenario(&args.scenario, &args.overrides)?;
    let out = &args.out;
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let (mut run, base) = prepare(args, &scenario)?;
    let csv_path = out.join("train.csv");
    let mut csv =
        BufWriter::new(File::create(&csv_path).with_context(|| format!("cannot create {}", csv_path.display()))?);
    csv.write_all(CSV_HEADER.as_bytes())?;

    let bar = ProgressBar::new(args.episodes as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} episodes {elapsed} {msg}")
            .map_err(|e| anyhow!("progress bar template: {e}"))?,
    );
    let say = |line: String| if bar.is_hidden() { eprintln!("{line}") } else { bar.println(line) };
    if let Some(stats) = run.demonstration_stats {
        say(format!(
            "demonstrations: {} episodes, {} surrounded, {} pairs, {} transitions ({:.1} s)",
            stats.episodes,
            stats.surrounded,
            stats.pairs,
            stats.transitions,
            clock.elapsed().as_secs_f64()
        ));
    }
    if let Some((first, last)) = run.behaviour_cloning_loss {
        say(format!("behaviour cloning MSE {first:.4} -> {last:.5}"));
    }

    let mut curve = LearningCurve { title: format!("herd train: {}", base.notes), ..LearningCurve::default() };
    let mut recent: VecDeque<(bool, f64)> = VecDeque::with_capacity(WINDOW);
    let rl_clock = Instant::now();
    let budget_s = args.minutes.map(|m| m * 60.0);
    let (mut best, mut validations): (Option<Validation>, Vec<Validation>) = (None, Vec::new());
    for k in 0..args.episodes {
        let log = run.run_episode();
        let elapsed = clock.elapsed().as_secs_f64();
        csv.write_all(csv_row(&log, elapsed).as_bytes())?;
        csv.flush().with_context(|| format!("cannot write {}", csv_path.display()))?;
        curve.returns.push(log.episode_return);
        curve.successes.push(log.info.surrounded());
        if recent.len() == WINDOW {
            recent.pop_front();
        }
        recent.push_back((log.info.surrounded(), log.episode_return));
        let success = recent.iter().filter(|r| r.0).count() as f64 / recent.len() as f64;
        let mean_return = recent.iter().map(|r| r.1).sum::<f64>() / recent.len() as f64;
        let rate = run.total_steps() as f64 / rl_clock.elapsed().as_secs_f64().max(1e-9);
        let message = format!("success {success:.2} return {mean_return:.0} {rate:.0} steps/s");
        bar.set_message(message.clone());
        bar.inc(1);
        if (k + 1) % 100 == 0 {
            say(format!(
                "episode {} ({:.0} s): {message}{}",
                log.episode + 1,
                elapsed,
                if log.actor_frozen { " (actor frozen)" } else { "" }
            ));
        }
        if args.checkpoint_every > 0 && (k + 1) % args.checkpoint_every == 0 {
            save(&run, &out.join("checkpoints").join(format!("ep{:06}", run.episodes_done())), &base)?;
            if args.validation_episodes > 0 {
                let validation = validate(&run, &scenario, base.reward_variant, args.validation_episodes);
                say(format!(
                    "validation at {}: front {:.3} behind {:.3}, median surround {:?} / {:?} s",
                    validation.episode,
                    validation.front.success_rate,
                    validation.behind.success_rate,
                    validation.front.median_surround_time_s,
                    validation.behind.median_surround_time_s
                ));
                if best.as_ref().is_none_or(|b: &Validation| validation.score() > b.score()) {
                    save(&run, &out.join("best"), &base)?;
                    best = Some(validation.clone());
                }
                validations.push(validation);
                let path = out.join("validation.json");
                std::fs::write(&path, serde_json::to_string_pretty(&validations)? + "\n")
                    .with_context(|| format!("cannot write {}", path.display()))?;
            }
        }
        if budget_s.is_some_and(|b| elapsed >= b) {
            say(format!("--minutes budget reached after {} episodes", k + 1));
            break;
        }
    }
    bar.finish_and_clear();
    let model_dir = out.join("model");
    save(&run, &model_dir, &base)?;
    figures::save(&curve, out, "learning_curve")?;

    let actor = ActorInference::from_actor(&run.learner().actor());
    let reward = base.reward_variant;
    let eval = |init| evaluate_herding(&scenario, Some(init), reward, &actor, args.eval_episodes, EVAL_FIRST_SEED);
    let (eval_front, eval_behind) = (eval(InitKind::Front), eval(InitKind::Behind));
    let best = match best {
        Some(validation) => {
            let checkpoint = load_checkpoint(&out.join("best"), ComputeBackend::default())?;
            let actor = ActorInference::from_actor(&checkpoint.actor);
            let eval =
                |init| evaluate_herding(&scenario, Some(init), reward, &actor, args.eval_episodes, EVAL_FIRST_SEED);
            Some(BestCheckpoint { validation, eval_front: eval(InitKind::Front), eval_behind: eval(InitKind::Behind) })
        }
        None => None,
    };
    let report = TrainReport {
        command_line: base.command_line.clone(),
        pipeline: run.config().pipeline.name().to_string(),
        algorithm: base.algorithm,
        reward,
        init: init_name(InitKind::from(args.init)).to_string(),
        seed: args.seed,
        reward_scale: run.config().reward_scale,
        episodes: run.episodes_done(),
        env_steps: run.total_steps(),
        wall_time_s: clock.elapsed().as_secs_f64(),
        demonstrations: run.demonstration_stats,
        behaviour_cloning_mse: run.behaviour_cloning_loss,
        training_success_last_100: recent.iter().filter(|r| r.0).count() as f64 / recent.len().max(1) as f64,
        eval_front,
        eval_behind,
        best,
    };
    let path: PathBuf = out.join("eval.json");
    std::fs::write(&path, serde_json::to_string_pretty(&report)? + "\n")
        .with_context(|| format!("cannot write {}", path.display()))?;
    eprintln!(
        "done in {:.0} s: {} episodes, {} steps; eval front {:.3} behind {:.3}; model in {}",
        report.wall_time_s,
        report.episodes,
        report.env_steps,
        report.eval_front.success_rate,
        report.eval_behind.success_rate,
        model_dir.display()
    );
    Ok(Verdict::Success)
}
