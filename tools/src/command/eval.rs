//! `herd eval`: N independent missions in parallel, their success rate with a 95 %
//! Wilson interval, steps, time to surround and the mean compute time of one step.
//!
//! Trial t uses seed S + t for its start and its world, and results are gathered by
//! trial index, so the same seed gives the same numbers on any number of threads.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, anyhow};
use herding::Outcome;
use herding::scenario::InitKind;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde::Serialize;

use super::{Verdict, print};
use crate::cli::EvalArgs;
use crate::mission::{MissionPlan, init_name};
use crate::stats::{Z_95, median, wilson_interval};

/// What one trial leaves for the statistics.
#[derive(Clone, Debug, PartialEq)]
pub struct TrialResult {
    pub seed: u64,
    pub outcome: Outcome,
    pub steps: u32,
    pub defending_steps: u32,
    /// Front or behind, as drawn.
    pub init: InitKind,
    pub first_surround_step: Option<u32>,
    pub min_defender_distance: f64,
    pub barrier_crossings: u32,
    /// Time spent inside `World::step`.
    pub stepping: Duration,
}

/// Outcome counts of a group of trials.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OutcomeCounts {
    pub trials: u64,
    pub delivered: u64,
    pub breach: u64,
    pub timeout: u64,
    /// delivered / trials.
    pub success_rate: f64,
    /// Wilson score interval of the success rate, [lo, hi].
    pub success_ci95: [f64; 2],
}

impl OutcomeCounts {
    /// The counts of `results`.
    pub fn of<'a>(results: impl IntoIterator<Item = &'a TrialResult>) -> Self {
        let (mut trials, mut delivered, mut breach, mut timeout) = (0, 0, 0, 0);
        for r in results {
            trials += 1;
            match r.outcome {
                Outcome::Delivered => delivered += 1,
                Outcome::Breach => breach += 1,
                // A mission of the evaluation does not end on "surrounded"; count it as not delivered.
                Outcome::Timeout | Outcome::Surrounded => timeout += 1,
            }
        }
        let success_rate = if trials == 0 { 0.0 } else { delivered as f64 / trials as f64 };
        Self {
            trials,
            delivered,
            breach,
            timeout,
            success_rate,
            success_ci95: wilson_interval(delivered, trials, Z_95),
        }
    }
}

/// The evaluation's result (the `--json` object).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EvalReport {
    pub scenario: String,
    pub strategy: String,
    /// Seed of trial 0; trial t uses seed + t.
    pub seed: u64,
    /// "front", "behind" or "mixed".
    pub init: String,
    #[serde(flatten)]
    pub counts: OutcomeCounts,
    pub mean_steps: f64,
    pub mean_defending_steps: f64,
    /// Fraction of missions whose true state was ever surrounded.
    pub surrounded_rate: f64,
    /// Median time to the first true surround over the missions that were surrounded, s.
    pub median_time_to_surround_s: Option<f64>,
    /// Smallest inter-defender distance over all missions, m.
    pub min_defender_distance: f64,
    /// Barrier crossings summed over all missions.
    pub barrier_crossings: u64,
    /// Mean compute time of one World::step: total stepping time / total steps, µs (timing).
    pub step_time_us: f64,
    /// Wall time of the whole evaluation, s (timing).
    pub wall_time_s: f64,
    /// Per drawn start, with `--init mixed`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub by_init: Option<BTreeMap<String, OutcomeCounts>>,
}

/// Aggregates trial results (in trial order) into the report; `dt` converts steps to s.
pub fn aggregate(results: &[TrialResult], dt: f64, mixed: bool) -> EvalReport {
    let n = results.len().max(1) as f64;
    let steps: u64 = results.iter().map(|r| u64::from(r.steps)).sum();
    let stepping: Duration = results.iter().map(|r| r.stepping).sum();
    let surround_times: Vec<f64> =
        results.iter().filter_map(|r| r.first_surround_step).map(|k| k as f64 * dt).collect();
    let by_init = mixed.then(|| {
        [InitKind::Front, InitKind::Behind]
            .into_iter()
            .map(|kind| (init_name(kind).to_string(), OutcomeCounts::of(results.iter().filter(|r| r.init == kind))))
            .collect()
    });
    EvalReport {
        scenario: String::new(),
        strategy: String::new(),
        seed: results.first().map_or(0, |r| r.seed),
        init: String::new(),
        counts: OutcomeCounts::of(results),
        mean_steps: steps as f64 / n,
        mean_defending_steps: results.iter().map(|r| f64::from(r.defending_steps)).sum::<f64>() / n,
        surrounded_rate: surround_times.len() as f64 / n,
        median_time_to_surround_s: median(&surround_times),
        min_defender_distance: results.iter().map(|r| r.min_defender_distance).fold(f64::INFINITY, f64::min),
        barrier_crossings: results.iter().map(|r| u64::from(r.barrier_crossings)).sum(),
        step_time_us: if steps == 0 { 0.0 } else { stepping.as_secs_f64() * 1e6 / steps as f64 },
        wall_time_s: 0.0,
        by_init,
    }
}

/// Runs trial `index`, with seed `first_seed + index`.
fn run_trial(plan: &MissionPlan, first_seed: u64, index: usize) -> Result<TrialResult> {
    let seed = first_seed.wrapping_add(index as u64);
    let run = plan.run(seed, |_| {}).with_context(|| format!("trial {index} failed"))?;
    let summary = run.world.summary();
    Ok(TrialResult {
        seed,
        outcome: run.outcome,
        steps: summary.steps,
        defending_steps: summary.defending_steps,
        init: run.start.init,
        first_surround_step: summary.first_surround_step,
        min_defender_distance: summary.min_defender_distance,
        barrier_crossings: summary.barrier_crossings,
        stepping: run.stepping,
    })
}

/// Runs `trials` missions on `threads` workers that pull trial indices from a shared
/// counter; returns the results in trial order, or the first error by trial index.
pub fn run_trials(
    plan: &MissionPlan,
    first_seed: u64,
    trials: usize,
    threads: usize,
    progress: &ProgressBar,
) -> Result<Vec<TrialResult>> {
    crate::experiment::parallel_map(trials, threads, progress, |index| run_trial(plan, first_seed, index))
}

/// The report as a table.
pub fn table(report: &EvalReport) -> String {
    let c = &report.counts;
    let rate = |k: u64| if c.trials == 0 { 0.0 } else { k as f64 / c.trials as f64 };
    let mut t = format!(
        "{} ({}, init {}), {} trials from seed {}\n",
        report.scenario, report.strategy, report.init, c.trials, report.seed
    );
    t += &format!("  {:<26}{:>8}{:>9}\n", "outcome", "count", "rate");
    t += &format!(
        "  {:<26}{:>8}{:>9.3}   95% CI [{:.3}, {:.3}]\n",
        "delivered", c.delivered, c.success_rate, c.success_ci95[0], c.success_ci95[1]
    );
    t += &format!("  {:<26}{:>8}{:>9.3}\n", "breach", c.breach, rate(c.breach));
    t += &format!("  {:<26}{:>8}{:>9.3}\n", "timeout", c.timeout, rate(c.timeout));
    if let Some(by_init) = &report.by_init {
        for (name, k) in by_init {
            t += &format!(
                "  {:<26}{:>8}{:>9.3}   of {} ({} breach, {} timeout)\n",
                format!("delivered from {name}"),
                k.delivered,
                k.success_rate,
                k.trials,
                k.breach,
                k.timeout
            );
        }
    }
    t += &format!(
        "  {:<26}{:>17.1}   ({:.1} defending)\n",
        "mean steps", report.mean_steps, report.mean_defending_steps
    );
    let median = report.median_time_to_surround_s.map_or("-".to_string(), |s| format!("{s:.1} s"));
    t += &format!("  {:<26}{:>17.3}   median time {median}\n", "surrounded (ever)", report.surrounded_rate);
    t += &format!("  {:<26}{:>17.3} m\n", "min defender distance", report.min_defender_distance);
    t += &format!("  {:<26}{:>17}\n", "barrier crossings", report.barrier_crossings);
    t += &format!("  {:<26}{:>17.1} us\n", "step time", report.step_time_us);
    t += &format!("  {:<26}{:>17.1} s\n", "wall time", report.wall_time_s);
    t
}

/// Runs `herd eval`.
pub fn run(args: &EvalArgs) -> Result<Verdict> {
    let plan = MissionPlan::from_args(&args.mission)?;
    let trials = usize::try_from(args.trials).map_err(|_| anyhow!("--trials {} is too large", args.trials))?;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let threads = args.threads.unwrap_or(cores).clamp(1, trials);
    let progress = if args.json {
        ProgressBar::hidden()
    } else {
        let bar = ProgressBar::with_draw_target(Some(args.trials), ProgressDrawTarget::stderr());
        bar.set_style(
            ProgressStyle::with_template("{bar:40} {pos}/{len} trials, {elapsed} elapsed, eta {eta}")
                .map_err(|e| anyhow!("progress bar template: {e}"))?,
        );
        bar
    };
    let clock = Instant::now();
    let results = run_trials(&plan, args.mission.seed, trials, threads, &progress)?;
    progress.finish_and_clear();
    let init = plan.init.unwrap_or(plan.scenario.init);
    let mut report = aggregate(&results, plan.scenario.model.dt, init == InitKind::Mixed);
    report.scenario = plan.scenario.name.clone();
    report.strategy = plan.strategy.name().to_string();
    report.seed = args.mission.seed;
    report.init = init_name(init).to_string();
    report.wall_time_s = clock.elapsed().as_secs_f64();
    if args.json {
        print(&(serde_json::to_string(&report)? + "\n"))?;
    } else {
        print(&table(&report))?;
    }
    Ok(Verdict::Success)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trial(seed: u64, outcome: Outcome, steps: u32, init: InitKind, surround: Option<u32>) -> TrialResult {
        TrialResult {
            seed,
            outcome,
            steps,
            defending_steps: steps / 2,
            init,
            first_surround_step: surround,
            min_defender_distance: 1.0 + seed as f64,
            barrier_crossings: 1,
            stepping: Duration::from_micros(10 * u64::from(steps)),
        }
    }

    #[test]
    fn aggregate_counts_outcomes_rates_and_timing() {
        let results = vec![
            trial(5, Outcome::Delivered, 100, InitKind::Front, Some(40)),
            trial(6, Outcome::Breach, 50, InitKind::Behind, None),
            trial(7, Outcome::Delivered, 300, InitKind::Behind, Some(80)),
            trial(8, Outcome::Timeout, 2000, InitKind::Front, Some(100)),
        ];
        let r = aggregate(&results, 0.1, true);
        assert_eq!((r.counts.trials, r.counts.delivered, r.counts.breach, r.counts.timeout), (4, 2, 1, 1));
        assert_eq!(r.counts.success_rate, 0.5);
        assert_eq!(r.counts.success_ci95, wilson_interval(2, 4, Z_95));
        assert_eq!(r.mean_steps, 612.5);
        assert_eq!(r.surrounded_rate, 0.75);
        // Surround times 4, 8, 10 s: the median is 8 s.
        assert!((r.median_time_to_surround_s.unwrap() - 8.0).abs() < 1e-12);
        assert_eq!(r.min_defender_distance, 6.0);
        assert_eq!(r.barrier_crossings, 4);
        assert!((r.step_time_us - 10.0).abs() < 1e-9);
        let by_init = r.by_init.unwrap();
        assert_eq!(by_init["front"].trials, 2);
        assert_eq!(by_init["front"].delivered, 1);
        assert_eq!(by_init["behind"].breach, 1);
        assert_eq!(by_init["behind"].delivered, 1);
    }

    #[test]
    fn aggregate_without_mixed_has_no_breakdown_and_no_surround_median() {
        let results = vec![trial(0, Outcome::Breach, 10, InitKind::Front, None)];
        let r = aggregate(&results, 0.1, false);
        assert!(r.by_init.is_none());
        assert_eq!(r.median_time_to_surround_s, None);
        assert_eq!(r.counts.success_rate, 0.0);
    }
}
