//! `herd train` end to end on a tiny budget: the files it writes, the checkpoint it
//! leaves being usable by `herd eval --strategy policy --model`, and `--resume`.

use std::path::PathBuf;
use std::process::{Command, Output};

fn herd(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_herd")).args(args).output().expect("the herd binary runs")
}

fn temp_dir(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("herd-train-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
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
    let dir = temp_dir("td3bc");
    let out = dir.to_str().unwrap();
    let output = tiny_train(out, &[]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(0), "{stderr}");

    let csv = std::fs::read_to_string(dir.join("train.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert!(lines[0].starts_with("episode,steps,return,outcome,success,critic_loss,bc_loss"));
    assert_eq!(lines.len(), 4, "a header and one row per episode:\n{csv}");
    for (k, row) in lines[1..].iter().enumerate() {
        let fields: Vec<&str> = row.split(',').collect();
        assert_eq!(fields[0], k.to_string());
        let steps: u32 = fields[1].parse().unwrap();
        assert!((1..=40).contains(&steps), "{row}");
    }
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
    assert_eq!(eval["eval_front"]["episodes"], 2);
    assert_eq!(eval["reward_scale"], 0.01);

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
    let dir = temp_dir("missing-model");
    let output = herd(&["eval", "--trials", "1", "--strategy", "policy", "--model", dir.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("metadata.json"), "{stderr}");
}
