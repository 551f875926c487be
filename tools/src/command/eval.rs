//! `herd eval`: N independent missions in parallel (`herding_policy::evaluation`), their
//! success rate with a 95 % Wilson interval, steps, time to surround and the mean compute
//! time of one step; with `--trials-csv`, one row per trial with its hidden parameters.
//!
//! Trial t uses seed S + t for its start and its world, and results are gathered by
//! trial index, so the same seed gives the same numbers on any number of threads.

use std::path::Path;

use anyhow::{Context, Result, anyhow};
use herding_policy::evaluation::{EvaluationReport, TrialResult, TrialRow, evaluate};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use super::{Verdict, print};
use crate::cli::EvalArgs;
use crate::mission::{plan_of, print_team_note, threads};

/// The report as a table.
pub fn table(report: &EvaluationReport) -> String {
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

/// Writes one CSV row per trial to `path`.
pub fn write_trials_csv(path: &Path, results: &[TrialResult]) -> Result<()> {
    let mut writer = csv::Writer::from_path(path).with_context(|| format!("cannot write {}", path.display()))?;
    for result in results {
        writer.serialize(TrialRow::from(result)).with_context(|| format!("cannot write {}", path.display()))?;
    }
    writer.flush().with_context(|| format!("cannot write {}", path.display()))
}

/// Runs `herd eval`.
pub fn run(args: &EvalArgs) -> Result<Verdict> {
    let plan = plan_of(&args.mission)?;
    print_team_note(&plan.strategy, &plan.scenario);
    let trials = usize::try_from(args.trials).map_err(|_| anyhow!("--trials {} is too large", args.trials))?;
    let threads = threads(args.threads).min(trials);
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
    let (report, results) = evaluate(&plan, args.mission.seed, trials, threads, &|| progress.inc(1))?;
    progress.finish_and_clear();
    if let Some(path) = &args.trials_csv {
        write_trials_csv(path, &results)?;
    }
    if args.json {
        print(&(serde_json::to_string(&report)? + "\n"))?;
    } else {
        print(&table(&report))?;
    }
    Ok(Verdict::Success)
}
