//! Fig. 6: the state-dependent reward against the static-weight one (paper §V-A), from
//! the front and from behind, every run trained by `herding_policy::herding_training`
//! (what `herd train` runs) with the same learner, seed and episode budget. Output: each
//! run's training folder, the four learning curves in one figure (return and success rate
//! over the last 100 episodes), and a table of the final deterministic evaluation beside
//! the paper's statements.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use herding_policy::herding_training::{TrainReport, WINDOW, read_train_csv};
use serde::Serialize;

use super::write;
use crate::figures::learning_curve::running_mean;
use crate::figures::panel_lines::PanelLines;

/// The paper's statement per start (§V-A).
pub fn paper_statement(init: &str) -> &'static str {
    match init {
        "front" => "both rewards converge to ~100 %",
        _ => "state-dependent succeeds; static stays below 60 %",
    }
}

/// One training run's learning curve and final evaluation.
#[derive(Clone, Debug, Serialize)]
pub struct RewardRun {
    pub reward: String,
    pub init: String,
    pub dir: PathBuf,
    pub episodes: usize,
    pub env_steps: u64,
    pub wall_time_s: f64,
    /// Surrounded in the last 100 training episodes.
    pub training_success_last_100: f64,
    /// Deterministic evaluation from the run's own start (front or behind).
    pub eval_success: f64,
    pub eval_missions: u64,
    #[serde(skip)]
    pub returns: Vec<f64>,
    #[serde(skip)]
    pub successes: Vec<f64>,
}

/// The folder of the run of `reward` from `init` under `out`.
pub fn run_dir(out: &Path, reward: &str, init: &str) -> PathBuf {
    out.join(format!("{reward}-{init}"))
}

/// Reads a finished `herd train` folder (train.csv and eval.json).
pub fn read_run(dir: &Path, reward: &str, init: &str) -> Result<RewardRun> {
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
        dir: dir.to_path_buf(),
        episodes: rows.len(),
        env_steps: report.env_steps,
        wall_time_s: report.wall_time_s,
        training_success_last_100: last.iter().sum::<f64>() / last.len().max(1) as f64,
        eval_success: eval.counts.success_rate,
        eval_missions: eval.counts.trials,
        returns: rows.iter().map(|r| r.episode_return).collect(),
        successes,
    })
}

/// The Markdown table: one row per start, the two rewards side by side.
pub fn markdown(runs: &[RewardRun], learner: &str) -> String {
    let mut s = format!(
        "Learner: {learner}.\n\n| start | reward | episodes | env steps | wall | training success (last 100) | \
         eval success (missions) | paper |\n|---|---|---|---|---|---|---|---|\n"
    );
    for r in runs {
        s += &format!(
            "| {} | {} | {} | {} | {:.0} s | {:.0} % | {:.1} % ({}) | {} |\n",
            r.init,
            r.reward,
            r.episodes,
            r.env_steps,
            r.wall_time_s,
            100.0 * r.training_success_last_100,
            100.0 * r.eval_success,
            r.eval_missions,
            paper_statement(&r.init)
        );
    }
    s
}

/// The four learning curves: per start, the return (mean of the last 100) and the
/// success rate (last 100), one line per reward.
pub fn figure(runs: &[RewardRun], title: &str) -> Result<PanelLines> {
    let inits = ["front", "behind"];
    let rewards = ["state-dependent", "static"];
    let find = |init: &str, reward: &str| runs.iter().find(|r| r.init == init && r.reward == reward);
    let longest = runs.iter().map(|r| r.returns.len()).max().unwrap_or(0);
    if longest == 0 {
        bail!("no training episodes to draw");
    }
    let mut panels = Vec::new();
    for init in inits {
        let returns = rewards.iter().filter_map(|w| find(init, w)).map(|r| running_mean(&r.returns, WINDOW)).collect();
        panels.push((format!("{init}: return (mean of 100)"), returns));
        let success =
            rewards.iter().filter_map(|w| find(init, w)).map(|r| running_mean(&r.successes, WINDOW)).collect();
        panels.push((format!("{init}: success (last 100)"), success));
    }
    Ok(PanelLines {
        title: title.into(),
        times: (0..longest).map(|k| k as f64).collect(),
        panels,
        line_names: rewards.iter().map(|r| r.to_string()).collect(),
        x_desc: "episode".into(),
    })
}

/// Writes table.md, runs.json and the figure `learning-curves` into `out`.
pub fn write_results(out: &Path, runs: &[RewardRun], learner: &str) -> Result<Vec<PathBuf>> {
    let title = format!("Fig. 6: state-dependent vs static reward ({learner})");
    let mut written = vec![
        write(out, "table.md", &format!("# {title}\n\n{}", markdown(runs, learner)))?,
        write(out, "runs.json", &serde_json::to_string_pretty(runs)?)?,
    ];
    written.extend(crate::figures::save(&figure(runs, &title)?, out, "learning-curves")?);
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(reward: &str, init: &str) -> RewardRun {
        RewardRun {
            reward: reward.into(),
            init: init.into(),
            dir: PathBuf::from("x"),
            episodes: 2,
            env_steps: 22,
            wall_time_s: 1.5,
            training_success_last_100: 0.5,
            eval_success: 0.75,
            eval_missions: 4,
            returns: vec![-5.0, 7.5],
            successes: vec![0.0, 1.0],
        }
    }

    #[test]
    fn the_table_and_figure_hold_each_run_beside_the_paper() {
        let md = markdown(&[run("static", "behind")], "pure DDPG");
        assert!(md.contains("| behind | static | 2 | 22 |"), "{md}");
        assert!(md.contains("below 60 %"), "{md}");
        let fig = figure(&[run("static", "behind"), run("state-dependent", "front")], "t").unwrap();
        assert_eq!(fig.panels.len(), 4);
        assert_eq!(fig.panels[3].1.len(), 1, "behind success has the one run");
        assert_eq!(fig.panels[1].1[0], vec![0.0, 0.5], "the running success of the front run");
    }

    #[test]
    fn a_broken_train_csv_names_the_file_and_line() {
        let dir = std::env::temp_dir().join(format!("herd-rewards-bad-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("train.csv"), "episode,steps,return,outcome,success\n0,x,1,breach,0\n").unwrap();
        let err = format!("{:#}", read_run(&dir, "static", "front").unwrap_err());
        assert!(err.contains("train.csv") && err.contains("line: 2"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
