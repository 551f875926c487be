//! The `herd` binary end to end: exit codes, error messages, the files `sim` writes and
//! the reproducibility of `eval --json`.

use crate::support::{herd_cli, out_dir, shared};
use std::path::PathBuf;
use std::process::Output;

fn herd(args: &[&str]) -> Output {
    herd_cli(args)
}

fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

/// A fresh, empty folder for one test.
fn temp_dir(test: &str) -> PathBuf {
    out_dir(&format!("cli-{test}"))
}

/// Asserts exit code 2 and a single `error: ...` line on stderr; returns that line.
fn assert_bad_input(output: &Output) -> String {
    let text = stderr(output);
    assert_eq!(output.status.code(), Some(2), "stderr: {text}");
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 1, "one line expected, got: {text}");
    assert!(lines[0].starts_with("error: "), "{text}");
    assert!(!text.contains("panicked"), "{text}");
    lines[0].to_string()
}

#[test]
fn unknown_scenario_exits_2_with_a_one_line_error() {
    let _guard = shared();
    let dir = temp_dir("unknown");
    let output = herd(&["sim", "--scenario", "no-such-name", "--out", dir.to_str().unwrap()]);
    let line = assert_bad_input(&output);
    assert!(line.contains("no-such-name"), "{line}");
    assert!(!dir.join("summary.json").exists());
}

#[test]
fn scenario_file_with_an_unknown_key_exits_2_naming_the_key() {
    let _guard = shared();
    let shown = herd(&["scenario", "show", "train"]);
    assert_eq!(shown.status.code(), Some(0), "{}", stderr(&shown));
    let dir = temp_dir("unknown-key");
    let file = dir.join("bad.toml");
    let text = format!("no_such_key_here = 1\n{}", String::from_utf8(shown.stdout).unwrap());
    std::fs::write(&file, text).unwrap();
    let output = herd(&["sim", "--scenario", file.to_str().unwrap(), "--out", dir.to_str().unwrap()]);
    // toml's message quotes the offending line under the first, so it may span lines.
    let text = stderr(&output);
    assert_eq!(output.status.code(), Some(2), "stderr: {text}");
    assert!(text.starts_with("error: ") && !text.contains("panicked"), "{text}");
    assert!(text.contains("unknown field `no_such_key_here`"), "{text}");
    assert!(text.contains("bad.toml"), "the file is named: {text}");
}

#[test]
fn too_many_defenders_exits_2_naming_the_limit() {
    let _guard = shared();
    let dir = temp_dir("too-many");
    let output = herd(&["sim", "--set", "defenders.count=100", "--out", dir.to_str().unwrap()]);
    let line = assert_bad_input(&output);
    assert!(line.contains("100"), "{line}");
    assert!(line.contains("64"), "the limit is named: {line}");
}

#[test]
fn a_malformed_override_exits_2() {
    let _guard = shared();
    let output = herd(&["eval", "--trials", "1", "--set", "model.dt", "--json"]);
    assert_bad_input(&output);
}

#[test]
fn a_missing_or_corrupt_policy_checkpoint_is_a_clear_error() {
    let _guard = shared();
    let dir = temp_dir("policy");
    let missing = dir.join("no-model");
    let output =
        herd(&["sim", "--strategy", "policy", "--model", missing.to_str().unwrap(), "--out", dir.to_str().unwrap()]);
    let line = assert_bad_input(&output);
    assert!(line.contains("no-model"), "{line}");
    let corrupt = dir.join("corrupt");
    std::fs::create_dir_all(&corrupt).unwrap();
    std::fs::write(corrupt.join("metadata.json"), "{ not json").unwrap();
    std::fs::write(corrupt.join("actor.bpk"), b"garbage").unwrap();
    let output = herd(&["eval", "--strategy", "policy", "--model", corrupt.to_str().unwrap(), "--trials", "2"]);
    let line = assert_bad_input(&output);
    assert!(line.contains("corrupt") && line.contains("metadata.json"), "{line}");
    assert!(!dir.join("summary.json").exists());
}

#[test]
fn the_shipped_policy_is_the_default_and_delivers_seed_zero() {
    let _guard = shared();
    let dir = temp_dir("shipped");
    let output = herd(&["sim", "--out", dir.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(0), "{}", stderr(&output));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["strategy"], "policy", "{summary}");
    assert_eq!(summary["outcome"], "delivered", "{summary}");
}

#[test]
fn scenario_list_names_train_and_show_prints_valid_toml() {
    let _guard = shared();
    let list = herd(&["scenario", "list"]);
    assert_eq!(list.status.code(), Some(0));
    let names = String::from_utf8(list.stdout).unwrap();
    assert!(names.lines().any(|l| l == "train"), "{names}");
    assert!(names.lines().any(|l| l == "scale-50v20"), "{names}");
    let show = herd(&["scenario", "show", "train"]);
    assert_eq!(show.status.code(), Some(0));
    let text = String::from_utf8(show.stdout).unwrap();
    text.parse::<toml::Table>().expect("show prints TOML");
    let missing = herd(&["scenario", "show", "no-such-name"]);
    assert_bad_input(&missing);
}

#[test]
fn sim_writes_summary_trajectory_and_figures() {
    let _guard = shared();
    let dir = temp_dir("sim");
    let output = herd(&["sim", "--scenario", "train", "--seed", "1", "--out", dir.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(0), "seed 1 is delivered; stderr: {}", stderr(&output));

    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["outcome"], "delivered");
    for field in ["steps", "defending_steps", "seed", "scenario", "min_defender_distance", "barrier_crossings"] {
        assert!(summary.get(field).is_some(), "summary.json lacks {field}");
    }
    let hidden = &summary["attacker_params"];
    for field in ["k_ad", "k_ap", "k_aa", "r_aa_safe", "r_aa_avo", "r_ad_safe", "r_ad_avo"] {
        assert!(hidden[field].is_f64(), "summary.json lacks the hidden {field}: {hidden}");
    }
    assert!(summary.get("time_to_surround_s").is_some());
    assert_eq!(summary["seed"], 1);
    assert_eq!(summary["scenario"], "train");
    let steps = summary["steps"].as_u64().unwrap();
    assert!(steps > 0);

    let csv = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    for column in
        ["step", "phase", "d7_x", "a2_y", "est0_x", "theta0_beta", "D_S", "D_P", "S_R", "consensus_x", "surrounded"]
    {
        assert!(header.contains(&column), "trajectory.csv lacks {column}");
    }
    assert_eq!(lines.clone().count() as u64, steps, "one row per step");
    assert!(lines.all(|l| l.split(',').count() == header.len()));

    for file in ["trajectory.png", "trajectory.svg", "metrics.png", "metrics.svg"] {
        let size = std::fs::metadata(dir.join(file)).map(|m| m.len()).unwrap_or(0);
        assert!(size > 1000, "{file}: {size} bytes");
    }
}

#[test]
fn sim_and_eval_run_the_scenes_of_several_swarms() {
    let _guard = shared();
    // pattern-seq (12 + 6, the second swarm appears later) and pattern-two (16 + 6 in two
    // sub-groups): every row of trajectory.csv has every attacker's columns, empty before
    // the later swarm appears; summary.json counts the whole team and every attacker, and
    // says what `herd eval` of the same seed says.
    for (scene, defenders) in [("pattern-seq", 12), ("pattern-two", 16)] {
        let dir = temp_dir(&format!("sim-{scene}"));
        let output = herd(&["sim", "--scenario", scene, "--seed", "0", "--out", dir.to_str().unwrap()]);
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
        let delivered = summary["outcome"] == "delivered";
        assert_eq!(output.status.code(), Some(if delivered { 0 } else { 1 }), "{scene}: {}", stderr(&output));
        assert_eq!((summary["defenders"].as_u64(), summary["attackers"].as_u64()), (Some(defenders), Some(6)));
        let csv = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
        let mut lines = csv.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        assert!(header.contains(&format!("d{}_x", defenders - 1).as_str()) && header.contains(&"a5_vy"), "{scene}");
        let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
        assert_eq!(rows.len() as u64, summary["steps"].as_u64().unwrap(), "{scene}: one row per step");
        assert!(rows.iter().all(|r| r.len() == header.len()), "{scene}: every row has every column");
        let a5 = header.iter().position(|h| *h == "a5_x").unwrap();
        if scene == "pattern-seq" {
            assert_eq!(rows[0][a5], "", "the second swarm has not appeared at the first step");
            assert!(rows.iter().any(|r| !r[a5].is_empty()), "it appears");
        } else {
            assert!(rows.iter().all(|r| !r[a5].is_empty()), "both swarms are there from the start");
        }
        for file in ["trajectory.png", "metrics.png"] {
            assert!(std::fs::metadata(dir.join(file)).map(|m| m.len()).unwrap_or(0) > 1000, "{scene}: {file}");
        }
        let eval = herd(&["eval", "--scenario", scene, "--trials", "1", "--seed", "0", "--json"]);
        assert_eq!(eval.status.code(), Some(0), "{scene}: {}", stderr(&eval));
        let report: serde_json::Value = serde_json::from_slice(&eval.stdout).unwrap();
        assert_eq!(report["delivered"].as_u64(), Some(u64::from(delivered)), "{scene}: {report}");
        assert_eq!(report["mean_steps"].as_f64(), summary["steps"].as_f64(), "{scene}: {report}");
    }
}

#[test]
fn a_failed_mission_exits_1_and_says_how_it_ended() {
    let _guard = shared();
    let dir = temp_dir("sim-timeout");
    // 20 steps are too few to surround anything: the mission times out.
    let limits = ["--set", "model.defending_limit=20", "--set", "model.mission_limit=20"];
    let mut args = vec!["sim", "--seed", "1", "--out", dir.to_str().unwrap()];
    args.extend(limits);
    let output = herd(&args);
    assert_eq!(output.status.code(), Some(1), "stderr: {}", stderr(&output));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!((summary["outcome"].as_str(), summary["steps"].as_u64()), (Some("timeout"), Some(20)));
}

#[test]
fn eval_writes_one_csv_row_per_trial_with_the_hidden_parameters() {
    let _guard = shared();
    let dir = temp_dir("trials-csv");
    let path = dir.join("trials.csv");
    let output = herd(&[
        "eval",
        "--trials",
        "3",
        "--seed",
        "5",
        "--hidden",
        "drawn",
        "--json",
        "--trials-csv",
        path.to_str().unwrap(),
    ]);
    assert_eq!(output.status.code(), Some(0), "stderr: {}", stderr(&output));
    let text = std::fs::read_to_string(&path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header[..3], ["seed", "start", "outcome"]);
    assert!(header.contains(&"k_ad") && header.contains(&"r_ad_avo"), "{header:?}");
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.iter().map(|r| r[0]).collect::<Vec<_>>(), ["5", "6", "7"]);
    let k_ad = header.iter().position(|h| *h == "k_ad").unwrap();
    let drawn: Vec<f64> = rows.iter().map(|r| r[k_ad].parse().unwrap()).collect();
    assert!(drawn.iter().all(|k| (8.0..=12.0).contains(k)), "k_ad drawn from Table II's [8, 12]: {drawn:?}");
    assert!(drawn[0] != drawn[1] && drawn[1] != drawn[2], "each trial draws its own: {drawn:?}");
}

fn eval_json(seed: &str) -> serde_json::Value {
    let output = herd(&["eval", "--trials", "4", "--seed", seed, "--json"]);
    assert_eq!(output.status.code(), Some(0), "stderr: {}", stderr(&output));
    let text = String::from_utf8(output.stdout).unwrap();
    assert_eq!(text.lines().count(), 1, "one JSON object: {text}");
    serde_json::from_str(&text).unwrap()
}

#[test]
fn eval_json_has_the_fields_and_the_same_seed_gives_the_same_numbers() {
    let _guard = shared();
    let mut first = eval_json("11");
    for field in [
        "trials",
        "delivered",
        "breach",
        "timeout",
        "success_rate",
        "success_ci95",
        "mean_steps",
        "step_time_us",
        "seed",
        "scenario",
        "surrounded_rate",
        "median_time_to_surround_s",
    ] {
        assert!(first.get(field).is_some(), "eval --json lacks {field}");
    }
    assert_eq!(first["trials"], 4);
    let counts: u64 = ["delivered", "breach", "timeout"].iter().map(|k| first[k].as_u64().unwrap()).sum();
    assert_eq!(counts, 4);
    let rate = first["success_rate"].as_f64().unwrap();
    let ci = first["success_ci95"].as_array().unwrap();
    assert!(ci[0].as_f64().unwrap() <= rate && rate <= ci[1].as_f64().unwrap());
    assert!(first["step_time_us"].as_f64().unwrap() > 0.0);

    let mut second = eval_json("11");
    for timing in ["step_time_us", "wall_time_s"] {
        first.as_object_mut().unwrap().remove(timing);
        second.as_object_mut().unwrap().remove(timing);
    }
    assert_eq!(first, second);
}

#[test]
fn eval_with_mixed_starts_breaks_results_down_by_start() {
    let _guard = shared();
    let output = herd(&["eval", "--trials", "4", "--init", "mixed", "--json"]);
    assert_eq!(output.status.code(), Some(0), "stderr: {}", stderr(&output));
    let report: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(report["init"], "mixed");
    let front = report["by_init"]["front"]["trials"].as_u64().unwrap();
    let behind = report["by_init"]["behind"]["trials"].as_u64().unwrap();
    assert_eq!(front + behind, 4);
}

#[test]
fn the_velocity_ablation_refuses_a_model_that_observed_velocity_and_the_scripted_strategy() {
    let _guard = shared();
    let dir = temp_dir("ablation-refusals");
    let out = dir.to_str().unwrap();
    let seeing = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/policy");
    let output = herd(&["experiment", "ablation", "--quick", "--quiet", "--out", out, "--no-velocity-model", seeing]);
    let line = assert_bad_input(&output);
    assert!(line.contains("velocity_observation = true") && line.contains("--no-velocity-observation"), "{line}");
    let output = herd(&["experiment", "ablation", "--quick", "--quiet", "--out", out, "--strategy", "scripted"]);
    let line = assert_bad_input(&output);
    assert!(line.contains("--strategy policy"), "{line}");
}
