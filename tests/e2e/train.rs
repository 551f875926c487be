//! `herd train` end to end on a tiny budget: the files it writes, the checkpoint it
//! leaves being usable by `herd eval --strategy policy --model`, and `--resume`.

use herding_policy::herding_training::read_train_csv;

use crate::support::{herd_cli, out_dir, shared};
use std::path::PathBuf;
use std::process::Output;

fn herd(args: &[&str]) -> Output {
    herd_cli(args)
}

fn temp_dir(test: &str) -> PathBuf {
    out_dir(&format!("train-{test}"))
}

/// A few-second run: 3 demonstration episodes, 50 cloning steps, 3 RL episodes of at
/// most 40 steps, 2 evaluation episodes per start.
fn tiny_train(out: &str, extra: &[&str]) -> Output {
    let mut args = vec![
        "train",
        "--episodes",
        "3",
        "--seed",
        "1",
        "--out",
        out,
        "--demo-episodes",
        "3",
        "--bc-steps",
        "50",
        "--frozen-steps",
        "30",
        "--step-cap",
        "40",
        "--eval-episodes",
        "2",
        "--checkpoint-every",
        "2",
    ];
    args.extend_from_slice(extra);
    herd(&args)
}

#[test]
fn a_tiny_td3bc_run_writes_log_checkpoints_figure_and_evaluation() {
    let _guard = shared();
    let dir = temp_dir("td3bc");
    let out = dir.to_str().unwrap();
    let output = tiny_train(out, &[]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(0), "{stderr}");

    let csv = std::fs::read_to_string(dir.join("train.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert_eq!(
        header,
        "episode,steps,return,outcome,success,critic_loss,mean_q,actor_loss,bc_loss,start_q,discounted_return,start,\
         hidden_drawn,actor_frozen,time_s"
    );
    let rows = read_train_csv(&dir.join("train.csv")).unwrap();
    assert_eq!(rows.len(), 3, "one row per episode:\n{csv}");
    for (k, row) in rows.iter().enumerate() {
        assert_eq!(row.episode, k);
        assert!((1..=40).contains(&row.steps), "{row:?}");
        assert!(row.critic_loss.is_some() && row.mean_q.is_some(), "the critic learns from the first step: {row:?}");
        if row.actor_frozen == 1 {
            assert!(row.actor_loss.is_none(), "no actor update while frozen: {row:?}");
        }
    }
    assert!(rows[0].actor_frozen == 1 || rows[0].steps >= 30, "30 frozen steps come first: {:?}", rows[0]);
    for file in [
        "model/metadata.json",
        "model/actor.bpk",
        "checkpoints/ep000002/actor.bpk",
        "learning_curve.png",
        "learning_curve.svg",
        "eval.json",
    ] {
        assert!(dir.join(file).is_file(), "{file} missing; stderr: {stderr}");
    }
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("model/metadata.json")).unwrap()).unwrap();
    assert_eq!(meta["team_size"], 8);
    assert_eq!(meta["episodes"], 3);
    assert_eq!(meta["state_bounds"].as_array().unwrap().len(), 12);
    assert!(meta["command_line"].as_str().unwrap().contains("--episodes 3"));
    let eval: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("eval.json")).unwrap()).unwrap();
    assert_eq!(eval["eval_front"]["trials"], 2);
    assert_eq!(eval["reward_scale"], 0.01);

    // Three episodes never reach 90 % over 100: the stability check says so and exits 1.
    let check = herd(&["stability", out]);
    let text = String::from_utf8_lossy(&check.stdout);
    assert_eq!(check.status.code(), Some(1), "{text}");
    assert!(text.contains("FAILS") && text.contains("never") && text.contains("0 of 1 runs"), "{text}");

    // The model drives `herd eval`.
    let model = dir.join("model");
    let output = herd(&[
        "eval",
        "--trials",
        "2",
        "--threads",
        "1",
        "--strategy",
        "policy",
        "--model",
        model.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(output.status.code(), Some(0), "{}", String::from_utf8_lossy(&output.stderr));
    let report: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(report["strategy"], "policy");

    // And training resumes from it, counting episodes on.
    let resumed = temp_dir("resumed");
    let output = tiny_train(resumed.to_str().unwrap(), &["--resume", model.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(0), "{}", String::from_utf8_lossy(&output.stderr));
    let csv = std::fs::read_to_string(resumed.join("train.csv")).unwrap();
    assert!(csv.lines().nth(1).unwrap().starts_with("3,"), "{csv}");
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&resumed);
}

#[test]
fn a_missing_model_is_a_one_line_error() {
    let _guard = shared();
    let dir = temp_dir("missing-model");
    let output = herd(&["eval", "--trials", "1", "--strategy", "policy", "--model", dir.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("metadata.json"), "{stderr}");
}

#[test]
fn a_checkpoint_names_the_team_its_actor_saw_not_the_scenarios() {
    // 6 defenders, mapped onto the scenario's model.trained_team_size of 8 (SPEC.md §9):
    // the actor learned on 8, and a checkpoint saying 6 made every later use of it warn
    // that it meets a team it never saw.
    let _guard = shared();
    let dir = temp_dir("team-size");
    let out = dir.to_str().unwrap();
    let output = tiny_train(out, &["--set", "defenders.count=6"]);
    assert_eq!(output.status.code(), Some(0), "{}", String::from_utf8_lossy(&output.stderr));
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("model/metadata.json")).unwrap()).unwrap();
    assert_eq!(meta["team_size"], 8);
    let model = dir.join("model");
    let output = herd(&["sim", "--set", "defenders.count=6", "--model", model.to_str().unwrap(), "--out", out]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!stderr.contains("never saw"), "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn training_variants_run_and_a_bad_variant_is_a_one_line_error() {
    let _guard = shared();
    let dir = temp_dir("variants");
    let out = dir.to_str().unwrap();
    let output =
        tiny_train(out, &["--variant", "model.sensing.profile=\"slope\"", "--variant", "model.sensing.kalman=false"]);
    assert_eq!(output.status.code(), Some(0), "{}", String::from_utf8_lossy(&output.stderr));
    assert!(dir.join("model/actor.bpk").is_file());

    let output = tiny_train(out, &["--variant", "model.sensing.kalman=false; model.no_such_key=1"]);
    assert_eq!(output.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("training variant") && stderr.contains("no_such_key"), "{stderr}");
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}
