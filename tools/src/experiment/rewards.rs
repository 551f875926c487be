//! Fig. 6: the state-dependent reward against the static-weight one (paper §V-A), from
//! the front and from behind, every run trained by `herding_policy::herding_training`
//! (what `herd train` runs) with the same learner and episode budget, over several seeds.
//!
//! Output: each run's training folder (`REWARD-START/seed-S/`), the learning curves (per
//! start and reward the mean over the seeds of the return and of the success rate over the
//! last 100 episodes, shaded from the worst seed to the best), a table per cell (training
//! success, the final deterministic evaluation with its spread over the seeds and its pooled
//! 95 % interval, how many runs converge and stay) beside the paper's statements, and
//! every run's stability verdict (`herd stability`).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use herding_policy::evaluation::{Z_95, wilson_interval};
use herding_policy::herding_training::{Stability, TrainReport, WINDOW, read_train_csv};
use serde::Serialize;

use super::write;
use crate::figures::learning_curve::running_mean;
use crate::figures::panel_lines::{Band, PanelLines};

/// The starts and the rewards of the four cells, in table order.
pub const STARTS: [&str; 2] = ["front", "behind"];
/// The two reward forms compared.
pub const REWARDS: [&str; 2] = ["state-dependent", "static"];

/// The paper's statement per start (§V-A).
pub fn paper_statement(init: &str) -> &'static str {
    match init {
        "front" => "both rewards converge to ~100 %",
        _ => "state-dependent succeeds; static stays below 60 %",
    }
}

/// One training run's learning curve, final evaluation and stability.
#[derive(Clone, Debug, Serialize)]
pub struct RewardRun {
    /// "state-dependent" or "static".
    pub reward: String,
    /// "front" or "behind".
    pub init: String,
    /// The training seed.
    pub seed: u64,
    /// Its training folder.
    pub dir: PathBuf,
    /// Training episodes.
    pub episodes: usize,
    /// Environment steps of RL.
    pub env_steps: u64,
    /// Wall time, s.
    pub wall_time_s: f64,
    /// Surrounded in the last 100 training episodes.
    pub training_success_last_100: f64,
    /// Deterministic evaluation from the run's own start (front or behind).
    pub eval_success: f64,
    /// Its missions.
    pub eval_missions: u64,
    /// Converged and stayed (the learner's criterion).
    pub stability: Stability,
    /// The return of each episode.
    #[serde(skip)]
    pub returns: Vec<f64>,
    /// 1 for each surrounded episode, else 0.
    #[serde(skip)]
    pub successes: Vec<f64>,
}

/// The folder of the run of `reward` from `init` with `seed` under `out`.
pub fn run_dir(out: &Path, reward: &str, init: &str, seed: u64) -> PathBuf {
    out.join(format!("{reward}-{init}")).join(format!("seed-{seed}"))
}

/// Reads a finished `herd train` folder (train.csv and eval.json).
pub fn read_run(dir: &Path, reward: &str, init: &str, seed: u64) -> Result<RewardRun> {
    let rows = read_train_csv(&dir.join("train.csv"))?;
    let eval_path = dir.join("eval.json");
    let text = std::fs::read_to_string(&eval_path).with_context(|| format!("cannot read {}", eval_path.display()))?;
    let report: TrainReport =
        serde_json::from_str(&text).with_context(|| format!("{} is not a training report", eval_path.display()))?;
    let eval = if init == "front" { &report.eval_front } else { &report.eval_behind };
    let successes: Vec<f64> = rows.iter().map(|r| f64::from(r.success)).collect();
    let last: Vec<f64> = successes.iter().rev().take(WINDOW).copied().collect();
    Ok(RewardRun {
        reward: reward.into(),
        init: init.into(),
        seed,
        dir: dir.to_path_buf(),
        episodes: rows.len(),
        env_steps: report.env_steps,
        wall_time_s: report.wall_time_s,
        training_success_last_100: last.iter().sum::<f64>() / last.len().max(1) as f64,
        eval_success: eval.counts.success_rate,
        eval_missions: eval.counts.trials,
        stability: Stability::of_rows(&rows),
        returns: rows.iter().map(|r| r.episode_return).collect(),
        successes,
    })
}

/// Mean, least and greatest of some values (0s when there are none).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Spread {
    /// The mean.
    pub mean: f64,
    /// The least.
    pub min: f64,
    /// The greatest.
    pub max: f64,
}

impl Spread {
    /// The spread of `values`.
    pub fn of(values: impl IntoIterator<Item = f64>) -> Self {
        let values: Vec<f64> = values.into_iter().collect();
        if values.is_empty() {
            return Self { mean: 0.0, min: 0.0, max: 0.0 };
        }
        let fold = |f: fn(f64, f64) -> f64, start| values.iter().copied().fold(start, f);
        Self {
            mean: values.iter().sum::<f64>() / values.len() as f64,
            min: fold(f64::min, f64::INFINITY),
            max: fold(f64::max, f64::NEG_INFINITY),
        }
    }
}

/// One cell of the table: a start and a reward over the seeds.
#[derive(Clone, Debug, Serialize)]
pub struct RewardCell {
    /// "front" or "behind".
    pub init: String,
    /// "state-dependent" or "static".
    pub reward: String,
    /// The seeds of its runs.
    pub seeds: Vec<u64>,
    /// Training success over the last 100 episodes, over the seeds.
    pub training_success_last_100: Spread,
    /// The final evaluation's success rate, over the seeds.
    pub eval_success: Spread,
    /// Every run's evaluation missions pooled: successes / missions.
    pub pooled_eval: (u64, u64),
    /// The pooled rate's Wilson interval.
    pub pooled_eval_ci95: [f64; 2],
    /// Runs that converge and stay.
    pub stable_runs: usize,
}

/// The cells of `runs`, in table order (cells without runs are left out).
pub fn cells(runs: &[RewardRun]) -> Vec<RewardCell> {
    let mut cells = Vec::new();
    for init in STARTS {
        for reward in REWARDS {
            let mine: Vec<&RewardRun> = runs.iter().filter(|r| r.init == init && r.reward == reward).collect();
            if mine.is_empty() {
                continue;
            }
            let successes: u64 = mine.iter().map(|r| (r.eval_success * r.eval_missions as f64).round() as u64).sum();
            let missions: u64 = mine.iter().map(|r| r.eval_missions).sum();
            cells.push(RewardCell {
                init: init.into(),
                reward: reward.into(),
                seeds: mine.iter().map(|r| r.seed).collect(),
                training_success_last_100: Spread::of(mine.iter().map(|r| r.training_success_last_100)),
                eval_success: Spread::of(mine.iter().map(|r| r.eval_success)),
                pooled_eval: (successes, missions),
                pooled_eval_ci95: wilson_interval(successes, missions, Z_95),
                stable_runs: mine.iter().filter(|r| r.stability.holds).count(),
            });
        }
    }
    cells
}

/// The Markdown tables: one row per cell, then one row per run.
pub fn markdown(runs: &[RewardRun], learner: &str) -> String {
    let pct = |v: f64| format!("{:.0}", 100.0 * v);
    let spread = |s: &Spread| format!("{} % [{}, {}]", pct(s.mean), pct(s.min), pct(s.max));
    let mut s = format!(
        "Learner: {learner}.\n\n| start | reward | seeds | training success (last 100), mean [min, max] | \
         evaluation, mean [min, max] | pooled evaluation (95 % CI) | converge and stay | paper |\n\
         |---|---|---|---|---|---|---|---|\n"
    );
    for c in cells(runs) {
        s += &format!(
            "| {} | {} | {} | {} | {} | {}/{} = {:.1} % ({:.1}-{:.1} %) | {}/{} | {} |\n",
            c.init,
            c.reward,
            c.seeds.len(),
            spread(&c.training_success_last_100),
            spread(&c.eval_success),
            c.pooled_eval.0,
            c.pooled_eval.1,
            100.0 * c.pooled_eval.0 as f64 / c.pooled_eval.1.max(1) as f64,
            100.0 * c.pooled_eval_ci95[0],
            100.0 * c.pooled_eval_ci95[1],
            c.stable_runs,
            c.seeds.len(),
            paper_statement(&c.init)
        );
    }
    s += "\n| start | reward | seed | episodes | env steps | wall | training success (last 100) | \
          evaluation (missions) | converged at | largest drop | stays |\n|---|---|---|---|---|---|---|---|---|---|---|\n";
    for r in runs {
        let st = &r.stability;
        s += &format!(
            "| {} | {} | {} | {} | {} | {:.0} s | {} % | {:.1} % ({}) | {} | {} | {} |\n",
            r.init,
            r.reward,
            r.seed,
            r.episodes,
            r.env_steps,
            r.wall_time_s,
            pct(r.training_success_last_100),
            100.0 * r.eval_success,
            r.eval_missions,
            st.converged_at.map_or("never".to_string(), |k| format!("episode {k}")),
            st.largest_drop_at.map_or("-".to_string(), |k| format!("{} points at {k}", pct(st.largest_drop))),
            if st.holds { "yes" } else { "no" }
        );
    }
    s
}

/// Per episode, the mean of `curves` and its range (curves of unequal length count where
/// they have a value).
fn mean_and_band(curves: &[Vec<f64>], len: usize) -> (Vec<f64>, Band) {
    let at = |k: usize| Spread::of(curves.iter().filter_map(|c| c.get(k).copied()));
    let spreads: Vec<Spread> = (0..len).map(at).collect();
    (
        spreads.iter().map(|s| s.mean).collect(),
        (spreads.iter().map(|s| s.min).collect(), spreads.iter().map(|s| s.max).collect()),
    )
}

/// The learning curves: per start, the return (mean of the last 100) and the success rate
/// (last 100), one line per reward (the mean over its seeds), shaded over its seeds' range.
pub fn figure(runs: &[RewardRun], title: &str) -> Result<PanelLines> {
    let longest = runs.iter().map(|r| r.returns.len()).max().unwrap_or(0);
    if longest == 0 {
        bail!("no training episodes to draw");
    }
    let (mut panels, mut bands) = (Vec::new(), Vec::new());
    for init in STARTS {
        for (what, series) in [("return (mean of 100)", 0), ("success (last 100)", 1)] {
            let (mut lines, mut shades) = (Vec::new(), Vec::new());
            for reward in REWARDS {
                let curves: Vec<Vec<f64>> = runs
                    .iter()
                    .filter(|r| r.init == init && r.reward == reward)
                    .map(|r| running_mean(if series == 0 { &r.returns } else { &r.successes }, WINDOW))
                    .collect();
                if curves.is_empty() {
                    lines.push(vec![f64::NAN; longest]);
                    shades.push(None);
                    continue;
                }
                let (mean, band) = mean_and_band(&curves, longest);
                lines.push(mean);
                shades.push((curves.len() > 1).then_some(band));
            }
            panels.push((format!("{init}: {what}"), lines));
            bands.push(shades);
        }
    }
    Ok(PanelLines {
        title: title.into(),
        times: (0..longest).map(|k| k as f64).collect(),
        panels,
        bands,
        line_names: REWARDS.iter().map(|r| format!("{r} (mean over seeds, range shaded)")).collect(),
        x_desc: "episode".into(),
    })
}

/// Writes table.md, runs.json, cells.json and the figure `learning-curves` into `out`.
pub fn write_results(out: &Path, runs: &[RewardRun], learner: &str) -> Result<Vec<PathBuf>> {
    let title = format!("Fig. 6: state-dependent vs static reward ({learner})");
    let mut written = vec![
        write(out, "table.md", &format!("# {title}\n\n{}", markdown(runs, learner)))?,
        write(out, "runs.json", &serde_json::to_string_pretty(runs)?)?,
        write(out, "cells.json", &serde_json::to_string_pretty(&cells(runs))?)?,
    ];
    written.extend(crate::figures::save(&figure(runs, &title)?, out, "learning-curves")?);
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(reward: &str, init: &str, seed: u64, eval_success: f64, successes: Vec<f64>) -> RewardRun {
        RewardRun {
            reward: reward.into(),
            init: init.into(),
            seed,
            dir: PathBuf::from("x"),
            episodes: successes.len(),
            env_steps: 22,
            wall_time_s: 1.5,
            training_success_last_100: 0.5,
            eval_success,
            eval_missions: 4,
            stability: Stability::of(&successes.iter().map(|&s| s == 1.0).collect::<Vec<_>>()),
            returns: successes.iter().map(|s| 10.0 * s).collect(),
            successes,
        }
    }

    #[test]
    fn cells_pool_the_seeds_and_the_table_says_which_runs_stay() {
        let runs = [
            run("static", "behind", 0, 0.75, vec![0.0, 1.0]),
            run("static", "behind", 1, 0.25, vec![1.0, 1.0]),
            run("state-dependent", "front", 0, 1.0, vec![1.0; 300]),
        ];
        let cells = cells(&runs);
        assert_eq!(cells.len(), 2);
        assert_eq!((cells[0].init.as_str(), cells[0].reward.as_str()), ("front", "state-dependent"));
        let behind = &cells[1];
        assert_eq!((behind.seeds.clone(), behind.pooled_eval), (vec![0, 1], (4, 8)));
        assert_eq!(behind.eval_success, Spread { mean: 0.5, min: 0.25, max: 0.75 });
        assert_eq!(behind.pooled_eval_ci95, wilson_interval(4, 8, Z_95));
        assert_eq!((cells[0].stable_runs, behind.stable_runs), (1, 0), "two episodes never converge");
        let md = markdown(&runs, "td3bc");
        assert!(md.contains("| behind | static | 2 | 50 % [50, 50] | 50 % [25, 75] | 4/8 = 50.0 %"), "{md}");
        assert!(
            md.contains("| front | state-dependent | 0 | 300 |") && md.contains("| episode 99 | - | yes |"),
            "{md}"
        );
        assert!(md.contains("below 60 %"), "{md}");
    }

    #[test]
    fn the_figure_draws_each_reward_as_its_seeds_mean_and_range() {
        let runs = [run("static", "behind", 0, 0.5, vec![0.0, 0.0]), run("static", "behind", 1, 0.5, vec![1.0, 1.0])];
        let fig = figure(&runs, "t").unwrap();
        assert_eq!(fig.panels.len(), 4);
        let (_, success) = &fig.panels[3];
        assert_eq!(success[1], vec![0.5, 0.5], "the mean of the two seeds");
        assert!(success[0].iter().all(|v| v.is_nan()), "no state-dependent run from behind");
        let band = fig.bands[3][1].as_ref().unwrap();
        assert_eq!((band.0.clone(), band.1.clone()), (vec![0.0, 0.0], vec![1.0, 1.0]));
    }

    #[test]
    fn a_broken_train_csv_names_the_file_and_line() {
        let dir = std::env::temp_dir().join(format!("herd-rewards-bad-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("train.csv"), "episode,steps,return,outcome,success\n0,x,1,breach,0\n").unwrap();
        let err = format!("{:#}", read_run(&dir, "static", "front", 0).unwrap_err());
        assert!(err.contains("train.csv") && err.contains("line: 2"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
