//! `herd train` as a library call: the herding task ([`HerdingEnv`]) on the training loop
//! ([`TrainingRun`]), with everything around it, written into one output folder as it goes:
//!
//! ```text
//! train.csv                one row per episode (TrainRow; flushed every episode)
//! checkpoints/epNNNNNN/    a checkpoint every `checkpoint_every` episodes
//! validation.json, best/   with `validation_episodes`: the validation at every checkpoint
//!                          and the best one so far (the worse start's success first)
//! model/                   the final checkpoint (metadata.json, actor.bpk, critics.bpk)
//! eval.json                TrainReport: the final evaluation, front and behind, on fresh seeds
//! ```
//! `minutes` stops cleanly after the episode that crosses the budget; everything above is
//! still written. The caller watches through a [`TrainingObserver`] (the command line draws
//! a progress bar and the learning curve from the rows).
//!
//! Evaluations run whole missions with [`crate::evaluation`] (the evaluator of `herd eval`),
//! ended at the first true surround as training episodes are: success = surrounded.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::time::Instant;

use herding::scenario::{HiddenSource, InitKind, Scenario, SwarmArrival};
use herding::world::WorldOptions;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::checkpoint::{
    CHECKPOINT_FORMAT_VERSION, CheckpointError, CheckpointMetadata, load_checkpoint, load_shipped, save_checkpoint,
};
use crate::choice::Strategy;
use crate::demonstrations::DemonstrationStats;
use crate::evaluation::{EvaluationReport, evaluate};
use crate::herding_env::{HerdingEnv, HerdingEnvConfig, HerdingStepInfo, Teacher};
use crate::inference::ActorInference;
use crate::learner::Algorithm;
use crate::mission::{MissionError, MissionPlan};
use crate::network::{ComputeBackend, NetworkShape};
use crate::reward::RewardVariant;
use crate::strategy::PolicyStrategy;
use crate::training::{EpisodeReport, Pipeline, TrainingConfig, TrainingRun};

/// First seed of the final evaluation (far from the training episodes' seeds).
pub const EVAL_FIRST_SEED: u64 = 1_000_000;
/// First seed of the validation at checkpoints (apart from evaluation and `herd eval`'s 0..).
pub const VALIDATION_FIRST_SEED: u64 = 2_000_000;
/// Window of the running success rate and return (the paper's Fig. 6 uses 100).
pub const WINDOW: usize = 100;

/// Why a training run stopped with an error.
#[derive(Debug, Error)]
pub enum TrainingError {
    /// A file or folder could not be written or read.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// What went wrong.
        source: std::io::Error,
    },
    /// A CSV file could not be written or read.
    #[error("{path}: {source}")]
    Csv {
        /// The file.
        path: PathBuf,
        /// What went wrong (csv names the line and field).
        source: csv::Error,
    },
    /// A JSON file could not be written.
    #[error("{path}: {source}")]
    Json {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        source: serde_json::Error,
    },
    /// A checkpoint could not be saved or loaded.
    #[error(transparent)]
    Checkpoint(#[from] CheckpointError),
    /// An evaluation mission failed.
    #[error(transparent)]
    Mission(#[from] MissionError),
    /// The scenario variants cannot be trained on (together).
    #[error("the training scenarios cannot be trained on: {0}")]
    Variants(String),
}

/// Who demonstrates in the `bc` and `td3bc` pipelines (`herd train --teacher`).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub enum TeacherSource {
    /// The scripted strategy (`herding::scripted`).
    #[default]
    Scripted,
    /// The shipped policy (embedded, `models/policy`).
    Shipped,
    /// The policy of this model folder.
    Model(PathBuf),
}

impl TeacherSource {
    /// `scripted`, `shipped` or a model folder.
    pub fn parse(text: &str) -> Self {
        match text {
            "scripted" => TeacherSource::Scripted,
            "shipped" => TeacherSource::Shipped,
            dir => TeacherSource::Model(PathBuf::from(dir)),
        }
    }

    /// How the checkpoint notes name it.
    pub fn name(&self) -> String {
        match self {
            TeacherSource::Scripted => "scripted".into(),
            TeacherSource::Shipped => "the shipped policy".into(),
            TeacherSource::Model(dir) => format!("the policy of {}", dir.display()),
        }
    }
}

/// Everything a training run needs (the flags of `herd train`).
#[derive(Clone, Debug)]
pub struct TrainingPlan {
    /// The scenario of the training episodes (normally the builtin `train`); validation
    /// and the final evaluation run on it.
    pub scenario: Scenario,
    /// More scenarios the training episodes are drawn from beside `scenario`, each episode
    /// by its seed (a curriculum over noise or team size; empty: `scenario` only).
    pub variants: Vec<Scenario>,
    /// Where the episodes start.
    pub init: InitKind,
    /// The reward form (SPEC.md §7).
    pub reward: RewardVariant,
    /// Whether the state observes the relative velocity (false: the ablation, trained so).
    pub velocity_observation: bool,
    /// The loop's settings (pipeline, learner, seed, demonstrations, ...).
    pub training: TrainingConfig,
    /// Training episodes (after the demonstrations).
    pub episodes: usize,
    /// Episodes are truncated (bootstrapped) after this many steps.
    pub step_cap: u32,
    /// Episodes with the fixed attacker set before they are drawn (the curriculum).
    pub fixed_hidden_episodes: usize,
    /// A checkpoint every this many episodes (0: none).
    pub checkpoint_every: usize,
    /// Final evaluation missions per start (front and behind).
    pub eval_episodes: usize,
    /// Validation missions per start at every checkpoint; the best checkpoint is kept (0: off).
    pub validation_episodes: usize,
    /// Stop cleanly after this many minutes of wall time.
    pub minutes: Option<f64>,
    /// Continue from this checkpoint folder (no cloning, no warm-up; the frozen phase only
    /// when the folder holds no critics).
    pub resume: Option<PathBuf>,
    /// Who demonstrates (bc, td3bc).
    pub teacher: TeacherSource,
    /// The output folder.
    pub out: PathBuf,
    /// The command line that asked for it (stored in the checkpoints).
    pub command_line: String,
    /// The source revision (stored in the checkpoints).
    pub git_revision: String,
    /// Worker threads of the evaluations.
    pub threads: usize,
}

impl TrainingPlan {
    /// A plan on `scenario` with the defaults of `herd train` (mixed starts, the paper's
    /// reward, `training`'s loop, 3000 episodes, a checkpoint every 200, 200 evaluation
    /// missions per start, no validation) into `out`.
    pub fn new(scenario: Scenario, training: TrainingConfig, out: PathBuf) -> Self {
        Self {
            scenario,
            variants: Vec::new(),
            init: InitKind::Mixed,
            reward: RewardVariant::StateDependent,
            velocity_observation: true,
            training,
            episodes: 3000,
            step_cap: crate::herding_env::TRAINING_STEP_CAP,
            fixed_hidden_episodes: crate::herding_env::FIXED_HIDDEN_EPISODES,
            checkpoint_every: 200,
            eval_episodes: 200,
            validation_episodes: 0,
            minutes: None,
            resume: None,
            teacher: TeacherSource::Scripted,
            out,
            command_line: String::new(),
            git_revision: String::new(),
            threads: 1,
        }
    }
}

/// One row of `train.csv`: one training episode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainRow {
    /// 0-based episode index (continuing across a resume).
    pub episode: usize,
    /// Steps.
    pub steps: u32,
    /// Undiscounted, unscaled return.
    #[serde(rename = "return")]
    pub episode_return: f64,
    /// "surrounded", "breach", "timeout", or "cut" (the step cap).
    pub outcome: String,
    /// 1 when surrounded.
    pub success: u8,
    /// Mean critic loss of the episode's updates (empty without updates).
    pub critic_loss: Option<f32>,
    /// Mean Q_1(s, a) of the update batches (scaled reward units).
    pub mean_q: Option<f32>,
    /// Mean actor loss of the episode's actor updates.
    pub actor_loss: Option<f32>,
    /// Mean cloning term of the episode's TD3+BC actor updates.
    pub bc_loss: Option<f32>,
    /// Q_1(s_0, a_0) before the episode (scaled reward units; empty in files written
    /// before 2026-12-18).
    #[serde(default)]
    pub start_q: Option<f32>,
    /// The episode's discounted scaled return from s_0 (what `start_q` estimates when the
    /// episode ends terminal; empty in older files).
    #[serde(default)]
    pub discounted_return: Option<f64>,
    /// "front" or "behind".
    pub start: String,
    /// 1 when the attacker parameters were drawn (0: the fixed set).
    pub hidden_drawn: u8,
    /// Whether the actor was still frozen (1) at the episode's end.
    pub actor_frozen: u8,
    /// Wall time since the start of the run, s.
    pub time_s: f64,
}

impl TrainRow {
    /// The row of `report`, `elapsed_s` into the run.
    pub fn of(report: &EpisodeReport<HerdingStepInfo>, elapsed_s: f64) -> Self {
        let info = &report.info;
        Self {
            episode: report.episode,
            steps: report.steps,
            episode_return: report.episode_return,
            outcome: info.outcome.map_or("cut", |o| o.name()).to_string(),
            success: u8::from(info.surrounded()),
            critic_loss: report.critic_loss,
            mean_q: report.mean_q,
            actor_loss: report.actor_loss,
            bc_loss: report.behaviour_cloning_loss,
            start_q: Some(report.start_q),
            discounted_return: Some(report.discounted_return),
            start: info.start.name().to_string(),
            hidden_drawn: u8::from(info.hidden_drawn),
            actor_frozen: u8::from(report.actor_frozen),
            time_s: (elapsed_s * 100.0).round() / 100.0,
        }
    }

    /// Whether the episode ended surrounded.
    pub fn succeeded(&self) -> bool {
        self.success == 1
    }
}

/// Reads the rows of a `train.csv`, naming the file and the line of a bad row.
pub fn read_train_csv(path: &Path) -> Result<Vec<TrainRow>, TrainingError> {
    let csv_error = |source| TrainingError::Csv { path: path.to_path_buf(), source };
    let mut reader = csv::Reader::from_path(path).map_err(csv_error)?;
    reader.deserialize().collect::<Result<Vec<TrainRow>, _>>().map_err(csv_error)
}

/// Success over the last [`WINDOW`] episodes that counts as converged (the learner issue's
/// criterion).
pub const CONVERGED_SUCCESS: f64 = 0.9;
/// How far below its running best a converged run's success may fall.
pub const ALLOWED_DROP: f64 = 0.10;

/// Whether a run converged and stayed: once its success over the last [`WINDOW`] episodes
/// reaches [`CONVERGED_SUCCESS`], it never falls more than [`ALLOWED_DROP`] below the best
/// it reached so far. A run that never reaches it did not converge.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Stability {
    /// Episodes in the run.
    pub episodes: usize,
    /// The first episode (0-based) at which the trailing success reached the threshold.
    pub converged_at: Option<usize>,
    /// The best trailing success of the run.
    pub best: f64,
    /// The largest fall of the trailing success below its running best after converging.
    pub largest_drop: f64,
    /// The episode of that fall's bottom.
    pub largest_drop_at: Option<usize>,
    /// The trailing success at the end.
    pub last: f64,
    /// Converged, and never fell more than the allowed drop.
    pub holds: bool,
}

impl Stability {
    /// The criterion on a run's episode successes, in order.
    pub fn of(successes: &[bool]) -> Self {
        let mut window = RunningWindow::default();
        let (mut best, mut converged_at, mut largest_drop, mut largest_drop_at) = (0.0_f64, None, 0.0_f64, None);
        for (k, &success) in successes.iter().enumerate() {
            window.push(success, 0.0);
            let rate = window.success_rate();
            // The trailing window is only a rate once it holds WINDOW episodes.
            if k + 1 < WINDOW {
                continue;
            }
            best = best.max(rate);
            if converged_at.is_none() && rate >= CONVERGED_SUCCESS {
                converged_at = Some(k);
            }
            if converged_at.is_some() && best - rate > largest_drop {
                largest_drop = best - rate;
                largest_drop_at = Some(k);
            }
        }
        let holds = converged_at.is_some() && largest_drop <= ALLOWED_DROP + 1e-12;
        Self {
            episodes: successes.len(),
            converged_at,
            best,
            largest_drop,
            largest_drop_at,
            last: window.success_rate(),
            holds,
        }
    }

    /// The criterion on a run's `train.csv` rows.
    pub fn of_rows(rows: &[TrainRow]) -> Self {
        Self::of(&rows.iter().map(TrainRow::succeeded).collect::<Vec<_>>())
    }
}

/// The running success rate and mean return over the last [`WINDOW`] episodes.
#[derive(Clone, Debug, Default)]
pub struct RunningWindow {
    recent: VecDeque<(bool, f64)>,
}

impl RunningWindow {
    /// Adds an episode.
    pub fn push(&mut self, succeeded: bool, episode_return: f64) {
        if self.recent.len() == WINDOW {
            self.recent.pop_front();
        }
        self.recent.push_back((succeeded, episode_return));
    }

    /// Success rate over the window (0 when empty).
    pub fn success_rate(&self) -> f64 {
        self.recent.iter().filter(|r| r.0).count() as f64 / self.recent.len().max(1) as f64
    }

    /// Mean return over the window (0 when empty).
    pub fn mean_return(&self) -> f64 {
        self.recent.iter().map(|r| r.1).sum::<f64>() / self.recent.len().max(1) as f64
    }
}

/// A checkpoint's validation, front and behind.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Validation {
    /// Episodes done at the checkpoint.
    pub episode: usize,
    /// From the front.
    pub front: EvaluationReport,
    /// From behind.
    pub behind: EvaluationReport,
}

impl Validation {
    /// Higher is better: the worse start's success rate, then the mean, then a shorter
    /// median time to surround.
    fn score(&self) -> (f64, f64, f64) {
        let (f, b) = (self.front.counts.success_rate, self.behind.counts.success_rate);
        let time = |e: &EvaluationReport| e.median_time_to_surround_s.unwrap_or(f64::INFINITY);
        (f.min(b), f + b, -(time(&self.front) + time(&self.behind)))
    }
}

/// The best validated checkpoint and its final evaluation.
#[derive(Debug, Serialize, Deserialize)]
pub struct BestCheckpoint {
    /// Its validation.
    pub validation: Validation,
    /// Its evaluation from the front.
    pub eval_front: EvaluationReport,
    /// Its evaluation from behind.
    pub eval_behind: EvaluationReport,
}

/// `eval.json`: how the run went and its final evaluation.
#[derive(Debug, Serialize, Deserialize)]
pub struct TrainReport {
    /// The command line.
    pub command_line: String,
    /// "pure", "bc" or "td3bc".
    pub pipeline: String,
    /// DDPG or TD3.
    pub algorithm: Algorithm,
    /// The reward form.
    pub reward: RewardVariant,
    /// "front", "behind" or "mixed".
    pub init: String,
    /// The training seed.
    pub seed: u64,
    /// Rewards were stored times this.
    pub reward_scale: f64,
    /// Episodes done.
    pub episodes: usize,
    /// Environment steps of RL.
    pub env_steps: u64,
    /// Wall time, s.
    pub wall_time_s: f64,
    /// Environment steps of RL per second of the RL phase.
    pub env_steps_per_s: f64,
    /// The teacher's demonstrations: episodes, surrounded, pairs, transitions.
    pub demonstrations: Option<DemonstrationStats>,
    /// Behaviour-cloning MSE (first 100 steps, last 100 steps).
    pub behaviour_cloning_mse: Option<(f32, f32)>,
    /// Success rate of the last 100 training episodes (with exploration noise).
    pub training_success_last_100: f64,
    /// Deterministic evaluation of the final networks from the front.
    pub eval_front: EvaluationReport,
    /// From behind.
    pub eval_behind: EvaluationReport,
    /// The best validated checkpoint (`best/`), with validation on.
    pub best: Option<BestCheckpoint>,
}

/// What a training run tells its caller as it goes.
pub trait TrainingObserver {
    /// A line worth printing (demonstrations, cloning, validations, every 100 episodes).
    fn say(&mut self, line: &str);
    /// An episode finished; `window` holds the last 100.
    fn episode(&mut self, row: &TrainRow, window: &RunningWindow, steps_per_s: f64);
}

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> TrainingError + '_ {
    move |source| TrainingError::Io { path: path.to_path_buf(), source }
}

/// Writes `value` as pretty JSON to `path`.
fn write_json(path: &Path, value: &impl Serialize) -> Result<(), TrainingError> {
    let text = serde_json::to_string_pretty(value)
        .map_err(|source| TrainingError::Json { path: path.to_path_buf(), source })?;
    std::fs::write(path, text + "\n").map_err(io_error(path))
}

/// The notes of the checkpoints of `config`.
fn notes(config: &TrainingConfig, teacher: &TeacherSource) -> String {
    let demos = config.demonstrations.episodes;
    let teacher = teacher.name();
    let route = match config.pipeline {
        Pipeline::Pure => "no demonstrations".to_string(),
        Pipeline::Bc => format!("bc from {teacher} ({demos} demo episodes), plain fine-tuning"),
        Pipeline::Td3bc => format!(
            "bc from {teacher} ({demos} demo episodes), td3+bc alpha {}",
            config.learner.behaviour_cloning_alpha.unwrap_or_default()
        ),
    };
    format!(
        "pipeline {}; reward scale {}; actor lr {}; {route}",
        config.pipeline.name(),
        config.reward_scale,
        config.learner.actor_learning_rate
    )
}

/// A training run in progress with its bookkeeping.
struct Trainer<'a> {
    plan: &'a TrainingPlan,
    run: TrainingRun<HerdingEnv>,
    base: CheckpointMetadata,
}

impl Trainer<'_> {
    /// Writes the run's current networks as a checkpoint into `dir`.
    fn save(&self, dir: &Path) -> Result<(), TrainingError> {
        let metadata = CheckpointMetadata { episodes: self.run.episodes_done(), ..self.base.clone() };
        let learner = self.run.learner();
        Ok(save_checkpoint(dir, &metadata, &learner.actor(), Some(&learner.critics()))?)
    }

    /// `actor` as the strategy of the task's evaluation missions.
    fn strategy(&self, actor: ActorInference) -> Strategy {
        Strategy::Policy(Box::new(PolicyStrategy::new(actor, *self.run.env().encoder())))
    }

    /// `episodes` missions per start of `strategy` from `first_seed`, ended at the first
    /// true surround (training's success), attackers drawn. A scenario whose swarms come
    /// one after the other runs its missions whole, to delivery: its first surround comes
    /// before the merge its episodes train ([`HerdingEnv`]).
    fn evaluate(
        &self,
        strategy: Strategy,
        episodes: usize,
        first_seed: u64,
    ) -> Result<(EvaluationReport, EvaluationReport), TrainingError> {
        let mut plan = MissionPlan::new(self.plan.scenario.clone(), strategy);
        plan.hidden = Some(HiddenSource::Drawn);
        let sequential = self.plan.scenario.start.arrival() == SwarmArrival::OneAfterAnother;
        plan.options = WorldOptions { end_on_surround: !sequential, ..WorldOptions::default() };
        let mut at = |init| -> Result<EvaluationReport, TrainingError> {
            plan.init = Some(init);
            Ok(evaluate(&plan, first_seed, episodes, self.plan.threads, &|| {})?.0)
        };
        Ok((at(InitKind::Front)?, at(InitKind::Behind)?))
    }

    fn validate(&self) -> Result<Validation, TrainingError> {
        let strategy = self.strategy(self.run.policy().clone());
        let (front, behind) = self.evaluate(strategy, self.plan.validation_episodes, VALIDATION_FIRST_SEED)?;
        Ok(Validation { episode: self.run.episodes_done(), front, behind })
    }
}

/// Builds the run (fresh or resumed) and the checkpoint metadata it will write.
fn prepare(plan: &TrainingPlan) -> Result<(TrainingRun<HerdingEnv>, CheckpointMetadata), TrainingError> {
    let env_config = HerdingEnvConfig {
        init: Some(plan.init),
        reward: plan.reward,
        fixed_hidden_episodes: plan.fixed_hidden_episodes,
        step_cap: plan.step_cap.max(1),
        velocity_observation: plan.velocity_observation,
        ..HerdingEnvConfig::default()
    };
    let scenarios = std::iter::once(plan.scenario.clone()).chain(plan.variants.iter().cloned()).collect();
    let mut env = HerdingEnv::with_variants(scenarios, env_config).map_err(TrainingError::Variants)?;
    let teacher = match &plan.teacher {
        TeacherSource::Scripted => None,
        TeacherSource::Shipped => Some(load_shipped(ComputeBackend::default())?),
        TeacherSource::Model(dir) => Some(load_checkpoint(dir, ComputeBackend::default())?),
    };
    if let Some(checkpoint) = teacher {
        env.set_teacher(Teacher::Policy(Box::new(PolicyStrategy::from_checkpoint(&checkpoint)?)));
    }
    let config = plan.training;
    let base = CheckpointMetadata {
        format_version: CHECKPOINT_FORMAT_VERSION,
        network: NetworkShape { hidden: config.hidden, ..NetworkShape::default() },
        state_bounds: env.encoder().bounds.features.to_vec(),
        action_scale: env.action_map().bounds.scale().to_vec(),
        // The team the actor saw: every episode's state and action pass through the
        // formation transfer onto N_π (SPEC.md §9), whatever team the scenario fields.
        team_size: plan.scenario.model.trained_team_size,
        reward_variant: plan.reward,
        algorithm: config.learner.algorithm,
        seed: config.seed,
        command_line: plan.command_line.clone(),
        git_revision: plan.git_revision.clone(),
        episodes: 0,
        velocity_observation: plan.velocity_observation,
        notes: notes(&config, &plan.teacher),
    };
    let run = match &plan.resume {
        Some(dir) => {
            let checkpoint = load_checkpoint(dir, ComputeBackend::default())?;
            let done = checkpoint.metadata.episodes;
            TrainingRun::resume(config, env, checkpoint.actor, checkpoint.critics, done)
        }
        None => TrainingRun::new(config, env),
    };
    Ok((run, base))
}

/// Runs the training of `plan`, telling `observer` as it goes; returns the final report
/// (also written as `eval.json`) and the episodes' rows (also in `train.csv`).
pub fn train(
    plan: &TrainingPlan,
    observer: &mut dyn TrainingObserver,
) -> Result<(TrainReport, Vec<TrainRow>), TrainingError> {
    let clock = Instant::now();
    let out = &plan.out;
    std::fs::create_dir_all(out).map_err(io_error(out))?;
    let (run, base) = prepare(plan)?;
    let mut trainer = Trainer { plan, run, base };
    let csv_path = out.join("train.csv");
    let csv_error = |source| TrainingError::Csv { path: csv_path.clone(), source };
    let mut csv = csv::Writer::from_path(&csv_path).map_err(csv_error)?;
    if let Some(stats) = trainer.run.demonstration_stats {
        observer.say(&format!(
            "demonstrations: {} episodes, {} surrounded, {} pairs, {} transitions ({:.1} s)",
            stats.episodes,
            stats.succeeded,
            stats.pairs,
            stats.transitions,
            clock.elapsed().as_secs_f64()
        ));
    }
    if let Some((first, last)) = trainer.run.behaviour_cloning_loss {
        observer.say(&format!("behaviour cloning MSE {first:.4} -> {last:.5}"));
    }

    let mut rows = Vec::with_capacity(plan.episodes);
    let mut window = RunningWindow::default();
    let rl_clock = Instant::now();
    let budget_s = plan.minutes.map(|m| m * 60.0);
    let (mut best, mut validations): (Option<Validation>, Vec<Validation>) = (None, Vec::new());
    for k in 0..plan.episodes {
        let report = trainer.run.run_episode();
        let row = TrainRow::of(&report, clock.elapsed().as_secs_f64());
        csv.serialize(&row).map_err(csv_error)?;
        csv.flush().map_err(io_error(&csv_path))?;
        window.push(row.succeeded(), row.episode_return);
        let rate = trainer.run.total_steps() as f64 / rl_clock.elapsed().as_secs_f64().max(1e-9);
        observer.episode(&row, &window, rate);
        if (k + 1) % 100 == 0 {
            observer.say(&format!(
                "episode {} ({:.0} s): success {:.2} return {:.0} {rate:.0} steps/s{}",
                report.episode + 1,
                row.time_s,
                window.success_rate(),
                window.mean_return(),
                if report.actor_frozen { " (actor frozen)" } else { "" }
            ));
        }
        rows.push(row);
        if plan.checkpoint_every > 0 && (k + 1) % plan.checkpoint_every == 0 {
            trainer.save(&out.join("checkpoints").join(format!("ep{:06}", trainer.run.episodes_done())))?;
            if plan.validation_episodes > 0 {
                let validation = trainer.validate()?;
                observer.say(&format!(
                    "validation at {}: front {:.3} behind {:.3}, median surround {:?} / {:?} s",
                    validation.episode,
                    validation.front.counts.success_rate,
                    validation.behind.counts.success_rate,
                    validation.front.median_time_to_surround_s,
                    validation.behind.median_time_to_surround_s
                ));
                if best.as_ref().is_none_or(|b: &Validation| validation.score() > b.score()) {
                    trainer.save(&out.join("best"))?;
                    best = Some(validation.clone());
                }
                validations.push(validation);
                write_json(&out.join("validation.json"), &validations)?;
            }
        }
        if budget_s.is_some_and(|b| clock.elapsed().as_secs_f64() >= b) {
            observer.say(&format!("--minutes budget reached after {} episodes", k + 1));
            break;
        }
    }
    let rl_seconds = rl_clock.elapsed().as_secs_f64();
    trainer.save(&out.join("model"))?;

    let final_strategy = trainer.strategy(trainer.run.policy().clone());
    let (eval_front, eval_behind) = trainer.evaluate(final_strategy, plan.eval_episodes, EVAL_FIRST_SEED)?;
    let best = match best {
        Some(validation) => {
            let checkpoint = load_checkpoint(&out.join("best"), ComputeBackend::default())?;
            let strategy = trainer.strategy(ActorInference::from_actor(&checkpoint.actor));
            let (eval_front, eval_behind) = trainer.evaluate(strategy, plan.eval_episodes, EVAL_FIRST_SEED)?;
            Some(BestCheckpoint { validation, eval_front, eval_behind })
        }
        None => None,
    };
    let run = &trainer.run;
    let report = TrainReport {
        command_line: plan.command_line.clone(),
        pipeline: run.config().pipeline.name().to_string(),
        algorithm: run.config().learner.algorithm,
        reward: plan.reward,
        init: plan.init.name().to_string(),
        seed: run.config().seed,
        reward_scale: run.config().reward_scale,
        episodes: run.episodes_done(),
        env_steps: run.total_steps(),
        wall_time_s: clock.elapsed().as_secs_f64(),
        env_steps_per_s: run.total_steps() as f64 / rl_seconds.max(1e-9),
        demonstrations: run.demonstration_stats,
        behaviour_cloning_mse: run.behaviour_cloning_loss,
        training_success_last_100: window.success_rate(),
        eval_front,
        eval_behind,
        best,
    };
    write_json(&out.join("eval.json"), &report)?;
    Ok((report, rows))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_train_csv_row_reads_back_as_written_and_a_bad_row_names_its_line() {
        let dir = std::env::temp_dir().join(format!("herding-train-csv-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("train.csv");
        let row = TrainRow {
            episode: 3,
            steps: 120,
            episode_return: -12.5,
            outcome: "surrounded".into(),
            success: 1,
            critic_loss: Some(0.25),
            mean_q: Some(-1.5),
            actor_loss: None,
            bc_loss: None,
            start_q: Some(4.5),
            discounted_return: Some(3.25),
            start: "behind".into(),
            hidden_drawn: 0,
            actor_frozen: 1,
            time_s: 4.5,
        };
        let mut writer = csv::Writer::from_path(&path).unwrap();
        writer.serialize(&row).unwrap();
        writer.flush().unwrap();
        drop(writer);
        assert_eq!(read_train_csv(&path).unwrap(), vec![row]);
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(
            text.starts_with("episode,steps,return,outcome,success,critic_loss,mean_q,actor_loss,bc_loss,"),
            "{text}"
        );
        std::fs::write(&path, text + "4,x,1.0,breach,0,,,,,0.5,0.5,front,0,0,5.0\n").unwrap();
        let err = read_train_csv(&path).unwrap_err().to_string();
        assert!(err.contains("train.csv") && err.contains("line: 3"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_run_that_converges_and_stays_holds_and_one_that_collapses_does_not() {
        // 150 failures, then successes: converged at the 90th success of a window.
        let steady: Vec<bool> = (0..600).map(|k| k >= 150).collect();
        let s = Stability::of(&steady);
        assert_eq!((s.converged_at, s.best, s.largest_drop, s.holds), (Some(239), 1.0, 0.0, true));
        // The same, with 30 failures in a row after converging: a 30-point fall.
        let collapsing: Vec<bool> = (0..600).map(|k| k >= 150 && !(400..430).contains(&k)).collect();
        let s = Stability::of(&collapsing);
        assert!(!s.holds && (s.largest_drop - 0.30).abs() < 1e-12 && s.largest_drop_at == Some(429), "{s:?}");
        // 10 failures in a row: exactly the allowed drop.
        let wobbling: Vec<bool> = (0..600).map(|k| k >= 150 && !(400..410).contains(&k)).collect();
        assert!(Stability::of(&wobbling).holds);
        // Never 90 %: not converged.
        let never: Vec<bool> = (0..600).map(|k| k % 2 == 0).collect();
        let s = Stability::of(&never);
        assert_eq!((s.converged_at, s.holds), (None, false));
    }

    #[test]
    fn the_running_window_keeps_the_last_hundred() {
        let mut window = RunningWindow::default();
        assert_eq!(window.success_rate(), 0.0);
        for k in 0..200 {
            window.push(k >= 150, k as f64);
        }
        assert_eq!(window.success_rate(), 0.5);
        assert_eq!(window.mean_return(), 149.5);
    }
}
