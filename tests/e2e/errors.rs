//! Bad input gets a clear error and exit code 2.

use crate::support::*;

#[test]
fn a_bad_constellation_file_is_a_clear_error_with_exit_2() {
    let _guard = exclusive();
    let out = out_dir("bad");
    let path = out.join("bad.toml");
    std::fs::write(&path, "scenario = \"train\"\nspeed_of_light = 3\n").unwrap();
    let output = herd(&[&path.display().to_string(), "--out", &out.display().to_string()]);
    assert_eq!(output.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.starts_with("error: "), "{stderr}");
    assert!(stderr.contains("bad.toml") && stderr.contains("speed_of_light"), "{stderr}");
    let missing = herd(&[&out.join("nope.toml").display().to_string()]);
    assert_eq!(missing.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("nope.toml"));
}

#[test]
fn a_missing_stage_program_is_named_in_the_error() {
    let _guard = exclusive();
    let dir = out_dir("lonely-herd");
    std::fs::copy(programs().join("herd"), dir.join("herd")).unwrap();
    let output = std::process::Command::new(dir.join("herd"))
        .args(["run", "--steps", "5", "--out", &dir.join("out").display().to_string()])
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("`plant`") && stderr.contains("missing"), "{stderr}");
}

#[test]
fn herd_sim_of_a_constellation_names_a_bad_file_and_refuses_mission_flags_beside_it() {
    let _guard = shared();
    let out = out_dir("sim-constellation-errors");
    let path = out.join("bad.toml");
    std::fs::write(&path, "scenario = \"train\"\n[[fault]]\nlink_delay = { max_steps = 3, min_steps = 5 }\n").unwrap();
    let bad = herd_cli(&["sim", "--constellation", &path.display().to_string(), "--out", &out.display().to_string()]);
    assert_eq!(bad.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&bad.stderr);
    assert!(stderr.contains("bad.toml") && stderr.contains("link_delay"), "{stderr}");
    let both = herd_cli(&["sim", "--constellation", &path.display().to_string(), "--seed", "3"]);
    assert_eq!(both.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&both.stderr).contains("cannot be used with"));
}

#[test]
fn a_baseline_on_a_team_too_small_or_in_a_constellation_is_a_clear_error() {
    let _guard = shared();
    let out = out_dir("baseline-errors");
    // The MPC builds a triangle per attacker: 8 defenders cannot hold 3.
    let small = herd_cli(&["sim", "--strategy", "mpc", "--out", &out.display().to_string()]);
    assert_eq!(small.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&small.stderr);
    assert!(
        stderr.contains("mpc baseline needs at least 3 defenders per attacker") && stderr.contains("has 8"),
        "{stderr}"
    );
    // The baselines command the defenders on the true state, in process only.
    let path = out.join("mpc.toml");
    std::fs::write(&path, "scenario = \"compare-c1\"\nstrategy = \"mpc\"\n").unwrap();
    let run = herd(&[&path.display().to_string(), "--out", &out.display().to_string()]);
    assert_eq!(run.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(stderr.contains("mpc.toml") && stderr.contains("in process only"), "{stderr}");
}

#[test]
fn a_constellation_of_several_swarms_is_a_clear_error() {
    let _guard = shared();
    let out = out_dir("split-errors");
    // A constellation runs one team against one swarm: pattern-two's split team and
    // pattern-seq's later swarm run in process only, and the error says where.
    for scene in ["pattern-two", "pattern-seq"] {
        let run = herd(&["--scenario", scene, "--out", &out.display().to_string()]);
        assert_eq!(run.status.code(), Some(2), "{scene}");
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert!(stderr.contains("in process only") && stderr.contains("herd sim"), "{scene}: {stderr}");
    }
    // A baseline forms its own groups: it does not run a split team.
    let sim = herd_cli(&["sim", "--scenario", "pattern-two", "--strategy", "mpc", "--out", &out.display().to_string()]);
    assert_eq!(sim.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&sim.stderr).contains("does not run the split team"));
}
