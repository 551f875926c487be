//! `herd stability`: the learner's stability criterion on training runs' `train.csv`
//! (`herding_policy::herding_training::Stability`): once the success over the last 100
//! episodes reaches 0.9, it never falls more than 10 points below its running best.

use std::path::PathBuf;

use anyhow::Result;
use herding_policy::herding_training::{Stability, read_train_csv};
use serde::Serialize;

use super::{Verdict, print};
use crate::cli::StabilityArgs;

/// One run's verdict.
#[derive(Debug, Serialize)]
struct RunStability {
    run: PathBuf,
    #[serde(flatten)]
    stability: Stability,
}

/// Runs `herd stability`.
pub fn run(args: &StabilityArgs) -> Result<Verdict> {
    let mut runs = Vec::new();
    for path in &args.runs {
        let csv = if path.is_dir() { path.join("train.csv") } else { path.clone() };
        let rows = read_train_csv(&csv)?;
        runs.push(RunStability { run: csv, stability: Stability::of_rows(&rows) });
    }
    let mut text = String::new();
    if args.json {
        for r in &runs {
            text += &(serde_json::to_string(r)? + "\n");
        }
    } else {
        text += &format!(
            "{:<8} {:>8} {:>10} {:>6} {:>14} {:>6}  run\n",
            "verdict", "episodes", "converged", "best", "largest drop", "last"
        );
        for r in &runs {
            let s = &r.stability;
            let converged = s.converged_at.map_or("never".to_string(), |k| format!("at {k}"));
            let drop = match s.largest_drop_at {
                Some(k) => format!("{:.2} at {k}", s.largest_drop),
                None => "-".to_string(),
            };
            text += &format!(
                "{:<8} {:>8} {:>10} {:>6.2} {:>14} {:>6.2}  {}\n",
                if s.holds { "holds" } else { "FAILS" },
                s.episodes,
                converged,
                s.best,
                drop,
                s.last,
                r.run.display()
            );
        }
        let failing = runs.iter().filter(|r| !r.stability.holds).count();
        text += &format!("{} of {} runs converge and stay\n", runs.len() - failing, runs.len());
    }
    print(&text)?;
    Ok(if runs.iter().all(|r| r.stability.holds) { Verdict::Success } else { Verdict::MissionFailed })
}
