//! `herd train`: trains a formation policy with `herding_policy::herding_training` (the
//! one training loop), showing a progress bar, and draws the learning curve.
//!
//! Into `--out`, as it goes: `train.csv` (one row per episode), `checkpoints/epNNNNNN/`,
//! with `--validation-episodes` `validation.json` and `best/`, then `model/` (the final
//! checkpoint), `eval.json` (the final evaluation from the front and from behind) and
//! `learning_curve.png|svg` (return, success rate, Q estimate and losses per episode, like
//! the paper's Fig. 6). `--minutes` stops cleanly after the episode that crosses the
//! budget; everything above is still written.

use anyhow::{Context, Result, anyhow};
use herding_policy::herding_training::{RunningWindow, TeacherSource, TrainRow, TrainingObserver, TrainingPlan, train};
use herding_policy::training::TrainingConfig;
use indicatif::{ProgressBar, ProgressStyle};

use super::Verdict;
use crate::cli::TrainArgs;
use crate::figures::{self, learning_curve::LearningCurve};
use crate::mission::{load_scenario, threads};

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

/// The training plan of the arguments.
pub fn plan_of(args: &TrainArgs) -> Result<TrainingPlan> {
    let scenario = load_scenario(&args.scenario, &args.overrides)?;
    let mut training = TrainingConfig::new(args.pipeline, args.algorithm, args.seed);
    training.demonstrations.episodes = args.demo_episodes;
    training.behaviour_cloning.steps = args.bc_steps;
    training.actor_frozen_steps = args.frozen_steps;
    if let Some(lr) = args.actor_lr {
        training.learner.actor_learning_rate = lr;
    }
    training.learner.critic_learning_rate = args.critic_lr;
    if let (Some(alpha), Some(_)) = (args.bc_alpha, training.learner.behaviour_cloning_alpha) {
        training.learner.behaviour_cloning_alpha = Some(alpha);
    }
    training.exploration_sigma = args.exploration_sigma;
    let mut plan = TrainingPlan::new(scenario, training, args.out.clone());
    for variant in &args.variants {
        let overrides: Vec<String> = args
            .overrides
            .iter()
            .cloned()
            .chain(variant.split(';').map(str::trim).filter(|o| !o.is_empty()).map(String::from))
            .collect();
        let scenario =
            load_scenario(&args.scenario, &overrides).with_context(|| format!("training variant {variant:?}"))?;
        plan.variants.push(scenario);
    }
    plan.init = args.init;
    plan.reward = args.reward;
    plan.velocity_observation = !args.no_velocity_observation;
    plan.episodes = args.episodes;
    plan.step_cap = args.step_cap;
    plan.fixed_hidden_episodes = args.fixed_hidden_episodes;
    plan.checkpoint_every = args.checkpoint_every;
    plan.eval_episodes = args.eval_episodes;
    plan.validation_episodes = args.validation_episodes;
    plan.minutes = args.minutes;
    plan.resume = args.resume.clone();
    plan.teacher = TeacherSource::parse(&args.teacher);
    plan.command_line = command_line();
    plan.git_revision = git_revision();
    plan.threads = threads(None);
    Ok(plan)
}

/// A progress bar over the episodes, the lines above it.
pub struct ProgressObserver {
    bar: ProgressBar,
}

impl ProgressObserver {
    /// A bar for `episodes` episodes (hidden when `quiet`).
    pub fn new(episodes: usize, quiet: bool) -> Result<Self> {
        let bar = if quiet { ProgressBar::hidden() } else { ProgressBar::new(episodes as u64) };
        bar.set_style(
            ProgressStyle::with_template("{bar:30} {pos}/{len} episodes {elapsed} {msg}")
                .map_err(|e| anyhow!("progress bar template: {e}"))?,
        );
        Ok(Self { bar })
    }

    /// Clears the bar.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

impl TrainingObserver for ProgressObserver {
    fn say(&mut self, line: &str) {
        if self.bar.is_hidden() { eprintln!("{line}") } else { self.bar.println(line) }
    }

    fn episode(&mut self, _row: &TrainRow, window: &RunningWindow, steps_per_s: f64) {
        self.bar.set_message(format!(
            "success {:.2} return {:.0} {steps_per_s:.0} steps/s",
            window.success_rate(),
            window.mean_return()
        ));
        self.bar.inc(1);
    }
}

/// Trains `plan` with a progress bar (unless `quiet`) and draws its learning curve.
pub fn train_with_progress(plan: &TrainingPlan, quiet: bool) -> Result<herding_policy::herding_training::TrainReport> {
    let mut observer = ProgressObserver::new(plan.episodes, quiet)?;
    let (report, rows) = train(plan, &mut observer)?;
    observer.finish();
    let curve = LearningCurve::of(format!("herd train: {}", report_title(&report)), &rows);
    figures::save(&curve, &plan.out, "learning_curve")?;
    Ok(report)
}

/// "td3bc td3, state-dependent reward, mixed starts, seed 2".
fn report_title(report: &herding_policy::herding_training::TrainReport) -> String {
    let algorithm = format!("{:?}", report.algorithm).to_lowercase();
    format!(
        "{} {algorithm}, {} reward, {} starts, seed {}",
        report.pipeline,
        report.reward.name(),
        report.init,
        report.seed
    )
}

/// Runs `herd train`.
pub fn run(args: &TrainArgs) -> Result<Verdict> {
    let plan = plan_of(args)?;
    let report = train_with_progress(&plan, false)?;
    eprintln!(
        "done in {:.0} s: {} episodes, {} steps ({:.0} steps/s); eval front {:.3} behind {:.3}; model in {}",
        report.wall_time_s,
        report.episodes,
        report.env_steps,
        report.env_steps_per_s,
        report.eval_front.counts.success_rate,
        report.eval_behind.counts.success_rate,
        plan.out.join("model").display()
    );
    Ok(Verdict::Success)
}
