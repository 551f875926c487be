//! `herd experiment`: the paper's experiments on one harness. Every experiment runs
//! independent missions in parallel (one seed per trial, results gathered by trial
//! index so that the same seed gives the same numbers), shows a progress bar, and
//! writes a results folder: a Markdown table with the paper's numbers beside ours, a
//! CSV and figures.
//!
//! - [`comm`]: Table III, communication radius × packet loss;
//! - [`comm_constellation`]: one Table III cell through the real constellation;
//! - [`ablation`]: Fig. 7, full method, without negotiation, without velocity observation;
//! - [`rewards`]: Fig. 6, state-dependent against static reward (four training runs).

pub mod ablation;
pub mod comm;
pub mod comm_constellation;
pub mod figures;
pub mod rewards;

use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use anyhow::{Context, Result, anyhow};
use herding::Outcome;
use herding::scenario::{InitKind, Scenario};
use herding::world::{
    DefenderStrategy, LinkDelivery, PerfectLinks, START_STREAM, StepRecord, World, WorldOptions, mission_rng,
};
use herding_runtime::{LinkLoss, LossModel, StepWindow};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Packet loss on defender-to-defender links, decided at the receiver by the runtime's
/// seeded per-link model: the same code path as the constellation's defenders.
pub struct LossyLinks(pub LinkLoss);

impl LossyLinks {
    /// Bernoulli loss with probability `rate`, seeded by `seed`.
    pub fn bernoulli(rate: f64, seed: u64) -> Self {
        let model = if rate > 0.0 { LossModel::Bernoulli { rate } } else { LossModel::Lossless };
        Self(LinkLoss::new(model, seed, StepWindow::ALWAYS))
    }
}

impl LinkDelivery for LossyLinks {
    fn delivered(&mut self, step: u32, from: usize, to: usize) -> bool {
        self.0.delivered(u64::from(step), from, to)
    }
}

/// One mission of an experiment: which scenario, strategy, options and links.
pub struct MissionSpec<'a> {
    pub scenario: &'a Scenario,
    pub init: Option<InitKind>,
    pub options: WorldOptions,
    /// Packet loss rate on every link (0: perfect links).
    pub loss: f64,
    pub strategy: &'a (dyn Fn() -> Result<Box<dyn DefenderStrategy + Send>> + Sync),
}

/// What an experiment keeps of one mission.
#[derive(Clone, Debug)]
pub struct MissionResult {
    pub outcome: Outcome,
    /// Steps until the outcome.
    pub steps: u32,
    pub first_surround_step: Option<u32>,
    /// Every step's record, when asked for.
    pub records: Vec<StepRecord>,
}

impl MissionResult {
    pub fn delivered(&self) -> bool {
        self.outcome == Outcome::Delivered
    }
}

/// Runs the mission with `seed` to its end; `keep_records` keeps every step's record.
pub fn run_mission(spec: &MissionSpec<'_>, seed: u64, keep_records: bool) -> Result<MissionResult> {
    let start = spec.scenario.sample_start(&mut mission_rng(seed, START_STREAM), spec.init, None);
    let mut world = World::new(spec.scenario, start, seed, spec.options);
    let mut strategy = (spec.strategy)()?;
    strategy.reset(&world.context);
    let mut records = Vec::new();
    let mut lossy;
    let mut perfect = PerfectLinks;
    let links: &mut dyn LinkDelivery = if spec.loss > 0.0 {
        lossy = LossyLinks::bernoulli(spec.loss, seed);
        &mut lossy
    } else {
        &mut perfect
    };
    while world.outcome.is_none() {
        let record = world.step(strategy.as_mut(), links);
        if keep_records {
            records.push(record.clone());
        }
    }
    let outcome = world.outcome.context("a finished mission has an outcome")?;
    Ok(MissionResult { outcome, steps: world.step, first_surround_step: world.first_surround_step, records })
}

/// `f(0..count)` on `threads` workers pulling indices from a shared counter; results in
/// index order, or the first error by index. The bar advances once per item.
pub fn parallel_map<T: Send>(
    count: usize,
    threads: usize,
    progress: &ProgressBar,
    f: impl Fn(usize) -> Result<T> + Sync,
) -> Result<Vec<T>> {
    let next = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    let mut gathered: Vec<(usize, Result<T>)> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..threads.max(1))
            .map(|_| {
                scope.spawn(|| {
                    let mut mine = Vec::new();
                    while !failed.load(Ordering::Relaxed) {
                        let index = next.fetch_add(1, Ordering::Relaxed);
                        if index >= count {
                            break;
                        }
                        let result = f(index);
                        if result.is_err() {
                            failed.store(true, Ordering::Relaxed);
                        }
                        progress.inc(1);
                        mine.push((index, result));
                    }
                    mine
                })
            })
            .collect();
        workers.into_iter().flat_map(|w| w.join().unwrap_or_default()).collect()
    });
    gathered.sort_by_key(|(index, _)| *index);
    if gathered.len() < count && !failed.load(Ordering::Relaxed) {
        return Err(anyhow!("a worker thread died; {} of {count} items finished", gathered.len()));
    }
    gathered.into_iter().map(|(_, result)| result).collect()
}

/// A progress bar on stderr for `total` missions (hidden when `quiet`).
pub fn progress_bar(total: u64, label: &str, quiet: bool) -> ProgressBar {
    let bar = ProgressBar::with_draw_target(
        Some(total),
        if quiet { ProgressDrawTarget::hidden() } else { ProgressDrawTarget::stderr() },
    );
    if let Ok(style) =
        ProgressStyle::with_template("{prefix} [{elapsed_precise}] {wide_bar} {pos}/{len} missions ({eta} left)")
    {
        bar.set_style(style);
    }
    bar.set_prefix(label.to_string());
    bar
}

/// The number of worker threads: `requested`, or all cores.
pub fn threads(requested: Option<usize>) -> usize {
    requested.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())).max(1)
}

/// Writes `text` to `dir/name`, naming the file in the error.
pub fn write(dir: &Path, name: &str, text: &str) -> Result<std::path::PathBuf> {
    let path = dir.join(name);
    std::fs::write(&path, text).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(path)
}
