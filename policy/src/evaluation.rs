//! Many missions of one plan and their statistics: the one evaluator of `herd eval`, of
//! the experiments and of the training's validation and final evaluation.
//!
//! Trial t runs the mission with seed S + t, on a pool of worker threads; the results
//! come back in trial order, so the same seed gives the same numbers on any number of
//! threads. A mission counts as a success when it ends delivered (a whole mission) or
//! surrounded (a training episode, `WorldOptions::end_on_surround`); success rates come
//! with their 95 % Wilson interval.

use std::collections::BTreeMap;
use std::time::Duration;

use herding::Outcome;
use herding::attackers::AttackerParams;
use herding::scenario::{InitKind, SwarmArrival};
use herding::world::MissionSummary;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::mission::{MissionError, MissionPlan};

/// z of the two-sided 95 % normal interval.
pub const Z_95: f64 = 1.959963984540054;

/// The Wilson score interval [lo, hi] of `successes` out of `trials` at normal quantile `z`
/// (Wilson 1927): centre (p + z²/2n)/(1 + z²/n), half-width z/(1 + z²/n)·√(p(1−p)/n + z²/4n²).
/// [0, 1] for no trials.
pub fn wilson_interval(successes: u64, trials: u64, z: f64) -> [f64; 2] {
    if trials == 0 {
        return [0.0, 1.0];
    }
    let n = trials as f64;
    let p = successes as f64 / n;
    let z2 = z * z;
    let denominator = 1.0 + z2 / n;
    let centre = (p + z2 / (2.0 * n)) / denominator;
    let half = z / denominator * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    [(centre - half).max(0.0), (centre + half).min(1.0)]
}

/// The median (mean of the middle two for an even count); `None` for no values.
pub fn median(values: &[f64]) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let mid = sorted.len() / 2;
    Some(if sorted.len().is_multiple_of(2) { 0.5 * (sorted[mid - 1] + sorted[mid]) } else { sorted[mid] })
}

/// What one trial leaves for the statistics.
#[derive(Clone, Debug, PartialEq)]
pub struct TrialResult {
    /// Its seed.
    pub seed: u64,
    /// How it ended.
    pub outcome: Outcome,
    /// Steps taken.
    pub steps: u32,
    /// Steps spent defending.
    pub defending_steps: u32,
    /// Front or behind, as drawn.
    pub init: InitKind,
    /// First step with the true state surrounded.
    pub first_surround_step: Option<u32>,
    /// Smallest inter-defender distance, m.
    pub min_defender_distance: f64,
    /// Barrier crossings.
    pub barrier_crossings: u32,
    /// The swarm's hidden parameters.
    pub attacker_params: AttackerParams,
    /// Time spent inside `World::step`.
    pub stepping: Duration,
    /// The part of it spent in `World::decide`.
    pub deciding: Duration,
}

impl TrialResult {
    /// The result of the trial with `seed` from its mission's summary.
    fn of(
        seed: u64,
        outcome: Outcome,
        init: InitKind,
        summary: &MissionSummary,
        stepping: Duration,
        deciding: Duration,
    ) -> Self {
        TrialResult {
            seed,
            outcome,
            steps: summary.steps,
            defending_steps: summary.defending_steps,
            init,
            first_surround_step: summary.first_surround_step,
            min_defender_distance: summary.min_defender_distance,
            barrier_crossings: summary.barrier_crossings,
            attacker_params: summary.attacker_params,
            stepping,
            deciding,
        }
    }

    /// Whether the trial succeeded: delivered, or surrounded where the mission ends there.
    pub fn succeeded(&self) -> bool {
        matches!(self.outcome, Outcome::Delivered | Outcome::Surrounded)
    }
}

/// Runs `trials` missions of `plan` (trial t with seed `first_seed + t`) on `threads`
/// workers, calling `progress` after each; returns the results in trial order, or the
/// error of the first failed trial by index.
pub fn run_trials(
    plan: &MissionPlan,
    first_seed: u64,
    trials: usize,
    threads: usize,
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<TrialResult>, MissionError> {
    each_seed(first_seed, trials, threads, progress, |seed| {
        let run = plan.run(seed, |_| {})?;
        Ok(TrialResult::of(seed, run.outcome, run.start.init, &run.world.summary(), run.stepping, run.deciding))
    })
}

/// `trial(seed)` for the seeds `first_seed..first_seed + trials` on `threads` workers,
/// `progress` after each; the results in trial order, or the first error by index.
fn each_seed(
    first_seed: u64,
    trials: usize,
    threads: usize,
    progress: &(dyn Fn() + Sync),
    trial: impl Fn(u64) -> Result<TrialResult, MissionError> + Sync,
) -> Result<Vec<TrialResult>, MissionError> {
    parallel_map(trials, threads, |index| {
        let result = trial(first_seed.wrapping_add(index as u64))?;
        progress();
        Ok(result)
    })
}

/// [`run_trials`] for a scenario of any [`SwarmArrival`]: one swarm as [`run_trials`];
/// swarms one after the other by [`MissionPlan::run_sequential`] (the summary is the whole
/// mission's, [`SequentialWorld::summary`](herding::world::sequential::SequentialWorld::summary));
/// swarms at once by [`MissionPlan::run_split`] (the whole team's,
/// [`SplitWorld::summary`](herding::world::split::SplitWorld::summary)). The decision time
/// is not measured apart in the last two (zero).
pub fn run_trials_of_any_arrival(
    plan: &MissionPlan,
    first_seed: u64,
    trials: usize,
    threads: usize,
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<TrialResult>, MissionError> {
    match plan.scenario.start.arrival() {
        SwarmArrival::Single => run_trials(plan, first_seed, trials, threads, progress),
        SwarmArrival::OneAfterAnother => each_seed(first_seed, trials, threads, progress, |seed| {
            let run = plan.run_sequential(seed, |_| {})?;
            Ok(TrialResult::of(seed, run.outcome, run.start.init, &run.world.summary(), run.stepping, Duration::ZERO))
        }),
        SwarmArrival::AtOnce => each_seed(first_seed, trials, threads, progress, |seed| {
            let run = plan.run_split(seed, |_| {})?;
            Ok(TrialResult::of(seed, run.outcome, run.start.init, &run.world.summary(), run.stepping, Duration::ZERO))
        }),
    }
}

/// `f(0..count)` on a pool of `threads` workers; the results in index order, or the
/// first error by index.
pub fn parallel_map<T: Send>(
    count: usize,
    threads: usize,
    f: impl Fn(usize) -> Result<T, MissionError> + Sync,
) -> Result<Vec<T>, MissionError> {
    let threads = threads.max(1);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| MissionError::Threads { threads, reason: e.to_string() })?;
    pool.install(|| (0..count).into_par_iter().map(&f).collect())
}

/// Outcome counts of a group of trials.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OutcomeCounts {
    /// Trials.
    pub trials: u64,
    /// Ended delivered.
    pub delivered: u64,
    /// Ended surrounded (training episodes only).
    pub surrounded: u64,
    /// Ended by a breach.
    pub breach: u64,
    /// Timed out.
    pub timeout: u64,
    /// (delivered + surrounded) / trials.
    pub success_rate: f64,
    /// Wilson score interval of the success rate, [lo, hi].
    pub success_ci95: [f64; 2],
}

impl OutcomeCounts {
    /// The CSV columns of [`csv_fields`](Self::csv_fields).
    pub const CSV_COLUMNS: &str = "trials,delivered,breach,timeout,success_rate,ci95_lo,ci95_hi";

    /// The counts as CSV fields, in the order of [`CSV_COLUMNS`](Self::CSV_COLUMNS).
    pub fn csv_fields(&self) -> String {
        let [lo, hi] = self.success_ci95;
        format!(
            "{},{},{},{},{:.4},{lo:.4},{hi:.4}",
            self.trials, self.delivered, self.breach, self.timeout, self.success_rate
        )
    }

    /// The counts of `results`.
    pub fn of<'a>(results: impl IntoIterator<Item = &'a TrialResult>) -> Self {
        Self::of_outcomes(results.into_iter().map(|r| r.outcome))
    }

    /// The counts of the trials that ended as `outcomes`.
    pub fn of_outcomes(outcomes: impl IntoIterator<Item = Outcome>) -> Self {
        let (mut trials, mut delivered, mut surrounded, mut breach, mut timeout) = (0, 0, 0, 0, 0);
        for outcome in outcomes {
            trials += 1;
            match outcome {
                Outcome::Delivered => delivered += 1,
                Outcome::Surrounded => surrounded += 1,
                Outcome::Breach => breach += 1,
                Outcome::Timeout => timeout += 1,
            }
        }
        let successes = delivered + surrounded;
        let success_rate = if trials == 0 { 0.0 } else { successes as f64 / trials as f64 };
        Self {
            trials,
            delivered,
            surrounded,
            breach,
            timeout,
            success_rate,
            success_ci95: wilson_interval(successes, trials, Z_95),
        }
    }
}

/// What an evaluation found (the JSON of `herd eval`, and the training's evaluations).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvaluationReport {
    /// The scenario's name.
    pub scenario: String,
    /// "policy" or "scripted".
    pub strategy: String,
    /// Seed of trial 0; trial t uses seed + t.
    pub seed: u64,
    /// "front", "behind" or "mixed".
    pub init: String,
    /// The outcome counts and the success rate.
    #[serde(flatten)]
    pub counts: OutcomeCounts,
    /// Mean steps per mission.
    pub mean_steps: f64,
    /// Mean defending steps per mission.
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
    /// Wall time of the whole evaluation, s (timing; 0 until the caller sets it).
    pub wall_time_s: f64,
    /// Per drawn start, with mixed starts.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub by_init: Option<BTreeMap<String, OutcomeCounts>>,
}

impl EvaluationReport {
    /// The report of `results` (in trial order) of `plan`; `dt` converts steps to s.
    pub fn of(plan: &MissionPlan, first_seed: u64, results: &[TrialResult]) -> Self {
        let init = plan.init.unwrap_or(plan.scenario.init);
        let n = results.len().max(1) as f64;
        let steps: u64 = results.iter().map(|r| u64::from(r.steps)).sum();
        let stepping: Duration = results.iter().map(|r| r.stepping).sum();
        let dt = plan.scenario.model.dt;
        let surround_times: Vec<f64> =
            results.iter().filter_map(|r| r.first_surround_step).map(|k| f64::from(k) * dt).collect();
        let by_init = (init == InitKind::Mixed).then(|| {
            [InitKind::Front, InitKind::Behind]
                .into_iter()
                .map(|kind| (kind.name().to_string(), OutcomeCounts::of(results.iter().filter(|r| r.init == kind))))
                .collect()
        });
        Self {
            scenario: plan.scenario.name.clone(),
            strategy: plan.strategy.kind().name().to_string(),
            seed: first_seed,
            init: init.name().to_string(),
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
}

/// Runs `trials` missions of `plan` from `first_seed`, whatever the way its swarms come
/// ([`run_trials_of_any_arrival`]), and reports on them.
pub fn evaluate(
    plan: &MissionPlan,
    first_seed: u64,
    trials: usize,
    threads: usize,
    progress: &(dyn Fn() + Sync),
) -> Result<(EvaluationReport, Vec<TrialResult>), MissionError> {
    let clock = std::time::Instant::now();
    let results = run_trials_of_any_arrival(plan, first_seed, trials, threads, progress)?;
    let mut report = EvaluationReport::of(plan, first_seed, &results);
    report.wall_time_s = clock.elapsed().as_secs_f64();
    Ok((report, results))
}

/// One row of the per-trial CSV of `herd eval` (`--trials-csv`): enough to rerun and
/// study a failing trial (`herd sim --seed S` with the same scenario and options).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrialRow {
    /// The trial's seed.
    pub seed: u64,
    /// "front" or "behind".
    pub start: String,
    /// "delivered", "breach", "timeout" or "surrounded".
    pub outcome: String,
    /// Steps taken.
    pub steps: u32,
    /// First step surrounded (empty if never).
    pub first_surround_step: Option<u32>,
    /// Smallest inter-defender distance, m.
    pub min_defender_distance: f64,
    /// Barrier crossings.
    pub barrier_crossings: u32,
    /// The hidden k_ad.
    pub k_ad: f64,
    /// The hidden k_ap.
    pub k_ap: f64,
    /// The hidden k_aa.
    pub k_aa: f64,
    /// The hidden r_aa_safe.
    pub r_aa_safe: f64,
    /// The hidden r_aa_avo.
    pub r_aa_avo: f64,
    /// The hidden r_ad_safe.
    pub r_ad_safe: f64,
    /// The hidden r_ad_avo.
    pub r_ad_avo: f64,
}

impl From<&TrialResult> for TrialRow {
    fn from(r: &TrialResult) -> Self {
        let p = &r.attacker_params;
        Self {
            seed: r.seed,
            start: r.init.name().to_string(),
            outcome: r.outcome.name().to_string(),
            steps: r.steps,
            first_surround_step: r.first_surround_step,
            min_defender_distance: r.min_defender_distance,
            barrier_crossings: r.barrier_crossings,
            k_ad: p.k_ad,
            k_ap: p.k_ap,
            k_aa: p.k_aa,
            r_aa_safe: p.r_aa_safe,
            r_aa_avo: p.r_aa_avo,
            r_ad_safe: p.r_ad_safe,
            r_ad_avo: p.r_ad_avo,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::choice::Strategy;
    use herding::scenario::Scenario;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 5e-5
    }

    #[test]
    fn wilson_of_half_matches_the_textbook_value() {
        // 5 of 10: the standard tables give [0.2366, 0.7634].
        let [lo, hi] = wilson_interval(5, 10, Z_95);
        assert!(close(lo, 0.2366) && close(hi, 0.7634), "{lo} {hi}");
    }

    #[test]
    fn wilson_of_none_and_all_touch_the_bounds() {
        // 0 of 10: [0, z²/(n + z²)] = [0, 0.2775]; 10 of 10 mirrors it.
        let [lo, hi] = wilson_interval(0, 10, Z_95);
        assert_eq!(lo, 0.0);
        assert!(close(hi, 0.2775), "{hi}");
        let [lo, hi] = wilson_interval(10, 10, Z_95);
        assert!(close(lo, 1.0 - 0.2775), "{lo}");
        assert!(close(hi, 1.0), "{hi}");
    }

    #[test]
    fn wilson_contains_the_rate_and_narrows_with_more_trials() {
        for (k, n) in [(1u64, 7u64), (30, 40), (180, 200), (3, 1000)] {
            let [lo, hi] = wilson_interval(k, n, Z_95);
            let p = k as f64 / n as f64;
            assert!(lo <= p && p <= hi, "{k}/{n}: {lo} {p} {hi}");
            let [lo10, hi10] = wilson_interval(10 * k, 10 * n, Z_95);
            assert!(hi10 - lo10 < hi - lo);
        }
    }

    #[test]
    fn median_of_odd_and_even_counts() {
        assert_eq!(median(&[]), None);
        assert_eq!(median(&[3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), Some(2.5));
    }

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
            attacker_params: AttackerParams::fixed(),
            stepping: Duration::from_micros(10 * u64::from(steps)),
            deciding: Duration::from_micros(4 * u64::from(steps)),
        }
    }

    #[test]
    fn a_report_counts_outcomes_rates_and_timing() {
        let results = vec![
            trial(5, Outcome::Delivered, 100, InitKind::Front, Some(40)),
            trial(6, Outcome::Breach, 50, InitKind::Behind, None),
            trial(7, Outcome::Delivered, 300, InitKind::Behind, Some(80)),
            trial(8, Outcome::Timeout, 2000, InitKind::Front, Some(100)),
        ];
        let mut plan = MissionPlan::new(Scenario::builtin("train").unwrap(), Strategy::Scripted);
        plan.init = Some(InitKind::Mixed);
        let r = EvaluationReport::of(&plan, 5, &results);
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
        assert_eq!((r.scenario.as_str(), r.strategy.as_str(), r.init.as_str()), ("train", "scripted", "mixed"));
    }

    #[test]
    fn surrounded_training_episodes_count_as_successes() {
        let results = vec![trial(0, Outcome::Surrounded, 90, InitKind::Front, Some(90))];
        let counts = OutcomeCounts::of(&results);
        assert_eq!((counts.surrounded, counts.success_rate, counts.timeout), (1, 1.0, 0));
    }

    #[test]
    fn trials_come_back_in_order_whatever_the_thread_count() {
        let plan = MissionPlan::new(Scenario::builtin("train").unwrap(), Strategy::Scripted);
        let plan = MissionPlan {
            options: herding::world::WorldOptions { end_on_surround: true, ..Default::default() },
            ..plan
        };
        let count = std::sync::atomic::AtomicUsize::new(0);
        let progress = || {
            count.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        };
        let one = run_trials(&plan, 40, 4, 1, &progress).unwrap();
        let two = run_trials(&plan, 40, 4, 2, &progress).unwrap();
        assert_eq!(count.load(std::sync::atomic::Ordering::Relaxed), 8);
        let key = |r: &TrialResult| (r.seed, r.outcome, r.steps, r.attacker_params);
        assert_eq!(one.iter().map(key).collect::<Vec<_>>(), two.iter().map(key).collect::<Vec<_>>());
        assert_eq!(one.iter().map(|r| r.seed).collect::<Vec<_>>(), vec![40, 41, 42, 43]);
    }
}
