//! Parsing, validation and `--set` overrides of scenarios.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::*;
use crate::control::ControlGains;
use crate::formation::bounds::ActionBounds;
use crate::guiding::GuidingConfig;
use crate::math::vec2;

fn train_text() -> &'static str {
    Scenario::builtin_text("train").unwrap()
}

fn with(overrides: &[&str]) -> Result<Scenario, ScenarioError> {
    let owned: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    Scenario::parse(train_text(), "train", &owned)
}

/// The field named by an `Invalid` error.
fn invalid_field(result: Result<Scenario, ScenarioError>) -> String {
    match result {
        Err(ScenarioError::Invalid { field, origin, .. }) => {
            assert_eq!(origin, "train");
            field
        }
        other => panic!("expected Invalid, got {other:?}"),
    }
}

#[test]
fn a_delay_between_swarms_needs_several_swarms_and_no_sub_groups() {
    assert_eq!(invalid_field(with(&["start.swarm_delay_s=20"])), "start.swarm_delay_s", "train has one swarm");
    assert_eq!(invalid_field(with(&["start.swarms=2", "start.swarm_delay_s=-1"])), "start.swarm_delay_s");
    // Sequential swarms meet the whole team: 3 defenders may face 2 swarms one after the other.
    let s = with(&["start.swarms=2", "start.swarm_delay_s=20", "defenders.count=3", "attackers.count=2"]).unwrap();
    assert_eq!(s.start.swarm_delay, Some(20.0));
    let start = s.sample_start(&mut ChaCha8Rng::seed_from_u64(1), None, None);
    assert_eq!((start.waves.clone(), start.groups.len()), (vec![vec![1]], 0));
    let seq = Scenario::builtin("pattern-seq").unwrap();
    assert_eq!((seq.defender_count, seq.attacker_count, seq.start.swarms), (12, 6, 2));
}

#[test]
fn every_builtin_parses_and_validates() {
    let names = Scenario::builtin_names();
    assert_eq!(names.len(), 12);
    for name in names {
        let s = Scenario::builtin(name).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(s.name, name);
        assert!(!s.description.is_empty());
        if s.lab.is_none() {
            assert_eq!(s.model, ModelParams::default(), "{name} keeps the model defaults");
            assert_eq!(s.plant, PlantModel::DoubleIntegrator, "{name}");
        } else {
            // A lab scene keeps the SPEC's times in seconds: its step is shorter.
            let (d, m) = (ModelParams::default(), &s.model);
            let seconds = |steps: u32, dt: Real| f64::from(steps) * dt;
            assert!((seconds(m.defending_limit, m.dt) - seconds(d.defending_limit, d.dt)).abs() < 1e-3, "{name}");
            assert!((seconds(m.mission_limit, m.dt) - seconds(d.mission_limit, d.dt)).abs() < 1e-3, "{name}");
            // The unicycles' formation spreads slower, their loop is guided slower, with
            // slack in its strings, and their damping is softer (the files say why). The
            // centroid's bound stays, so the starts' kinematic check is SPEC.md's.
            let bounds = ActionBounds { chord_rate: 0.2, opening_rate: 0.6, ..d.action_bounds };
            assert_eq!(m.action_bounds, bounds, "{name}");
            assert_eq!(m.guiding.speed_factor, 0.4, "{name}");
            assert_eq!(m.guiding.chord_slack, 0.8, "{name}");
            assert_eq!(m.control.k_v, 1.5, "{name}");
            let rest = ModelParams {
                dt: d.dt,
                defending_limit: d.defending_limit,
                mission_limit: d.mission_limit,
                guiding: GuidingConfig {
                    speed_factor: d.guiding.speed_factor,
                    chord_slack: d.guiding.chord_slack,
                    ..m.guiding
                },
                control: ControlGains { k_v: d.control.k_v, ..m.control },
                action_bounds: d.action_bounds,
                ..m.clone()
            };
            assert_eq!(rest, d, "{name}: the other constants at their defaults");
        }
    }
}

fn lab_text() -> &'static str {
    Scenario::builtin_text("lab-6v2").unwrap()
}

fn lab_with(overrides: &[&str]) -> Result<Scenario, ScenarioError> {
    let owned: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    Scenario::parse(lab_text(), "lab-6v2", &owned)
}

#[test]
fn the_lab_scenes_are_unicycles_at_turtlebot_limits_read_at_a_tenth_of_the_length() {
    for (name, n, m, obstacles) in [("lab-6v2", 6, 2, 2), ("lab-7v3", 7, 3, 0)] {
        let s = Scenario::builtin(name).unwrap();
        assert_eq!((s.defender_count, s.attacker_count, s.obstacles.len()), (n, m, obstacles), "{name}");
        let lab = s.lab.unwrap();
        let PlantModel::Unicycle { defenders, attackers } = s.plant else { panic!("{name}: not a unicycle") };
        // In the lab's units: the TurtleBot3 limits of SPEC.md §10.
        assert!((lab.speed_in_lab(defenders.v_max) - 0.15).abs() < 1e-9);
        assert!((lab.speed_in_lab(attackers.v_max) - 0.2).abs() < 1e-6);
        assert!((defenders.omega_max / lab.time() - 0.8).abs() < 1e-9);
        assert!((attackers.omega_max / lab.time() - 1.5).abs() < 1e-9);
        assert!((lab.length_in_lab(s.protected.radius) - 0.2).abs() < 1e-12);
        assert!((lab.seconds_in_lab(s.model.dt) - 1.0 / 15.0).abs() < 1e-9, "15 Hz");
    }
}

#[test]
fn a_lab_scene_names_what_is_inconsistent() {
    let field = |r: Result<Scenario, ScenarioError>| match r {
        Err(ScenarioError::Invalid { field, .. }) => field,
        other => panic!("expected Invalid, got {other:?}"),
    };
    assert_eq!(field(lab_with(&["attackers.v_max=2.5"])), "attackers.v_max", "not the plant's 0.2 m/s");
    assert_eq!(field(lab_with(&["model.dt=0.05"])), "model.dt", "the lab's period sets the step");
    assert_eq!(field(lab_with(&["plant.kind=\"double-integrator\""])), "lab");
    assert_eq!(field(lab_with(&["lab.length_scale=0"])), "lab.length_scale");
    assert_eq!(field(lab_with(&["plant.defenders.omega_max=-1"])), "plant.defenders.omega_max");
    let bare = lab_text().replace("defenders = { v_max = 0.15, omega_max = 0.8 }", "");
    assert_eq!(field(Scenario::parse(&bare, "lab-6v2", &[])), "plant.defenders");
    assert!(matches!(
        with(&["plant.kind=\"tank\""]),
        Err(ScenarioError::Override { .. } | ScenarioError::Parse { .. })
    ));
}

#[test]
fn a_vee_swarm_points_at_the_protected_area() {
    let s = Scenario::builtin("pattern-v").unwrap();
    assert_eq!((s.defender_count, s.attacker_count), (9, 5));
    let SwarmShape::Vee { spacing, .. } = s.start.swarm_shape else { panic!("not a V") };
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    for _ in 0..20 {
        let start = s.sample_start(&mut rng, None, None);
        let positions: Vec<Vec2> = start.attackers.iter().map(|a| a.position).collect();
        let centre = positions.iter().sum::<Vec2>() / 5.0;
        let distance = |p: &Vec2| (p - s.protected.centre).norm();
        // The apex (attacker 0) is the nearest to p_p; the arms' tips the farthest.
        assert!(positions[1..].iter().all(|p| distance(p) > distance(&positions[0])));
        assert!(distance(&positions[3]) > distance(&positions[1]) && distance(&positions[4]) > distance(&positions[2]));
        let spread = positions.iter().map(|p| (p - centre).norm()).fold(0.0, f64::max);
        assert!(spread > spacing, "the V spreads the swarm: {spread}");
        assert!((25.0 - 1.0..=30.0 + 1.0).contains(&distance(&centre)), "its mean at the drawn distance");
    }
}

#[test]
fn builtins_hold_the_spec_table() {
    let train = Scenario::builtin("train").unwrap();
    assert_eq!((train.defender_count, train.attacker_count), (8, 3));
    assert_eq!(train.attacker_limits, Limits { v_max: 2.5, u_max: 20.0 });
    assert_eq!(train.hidden, HiddenSource::Drawn);
    assert_eq!(train.hidden_ranges, HiddenRanges::default());
    assert_eq!(train.fixed_params, AttackerParams::fixed());
    assert_eq!(train.init, InitKind::Mixed);
    assert!((train.start.opening[0] - 0.45 * std::f64::consts::PI).abs() < 1e-12);
    assert!(train.obstacles.is_empty());
    let c1 = Scenario::builtin("compare-c1").unwrap();
    assert_eq!((c1.defender_count, c1.attacker_count, c1.attacker_limits.v_max), (9, 3, 1.5));
    assert_eq!(Scenario::builtin("compare-c2").unwrap().attacker_limits.v_max, 2.5);
    for (name, n, m) in
        [("scale-15v10", 15, 10), ("scale-30v15", 30, 15), ("scale-40v15", 40, 15), ("scale-50v20", 50, 20)]
    {
        let s = Scenario::builtin(name).unwrap();
        assert_eq!((s.defender_count, s.attacker_count), (n, m));
        assert!((s.start.swarm_square_side - 2.5 * (m as Real / 3.0).sqrt()).abs() < 1e-3, "{name}");
    }
}

#[test]
fn unknown_names_and_keys_are_rejected() {
    assert!(matches!(Scenario::builtin("nope"), Err(ScenarioError::Unknown { .. })));
    assert!(matches!(Scenario::resolve("/no/such/file.toml"), Err(ScenarioError::Unknown { .. })));
    let text = train_text().replace("[defenders]\n", "[defenders]\nspeed = 3.0\n");
    match Scenario::parse(&text, "edited", &[]) {
        Err(ScenarioError::Parse { origin, message }) => {
            assert_eq!(origin, "edited");
            assert!(message.contains("speed"), "{message}");
        }
        other => panic!("expected Parse, got {other:?}"),
    }
    let text = format!("{}\n[model.sensing]\nnoise = 1.0\n", train_text());
    assert!(matches!(Scenario::parse(&text, "edited", &[]), Err(ScenarioError::Parse { .. })));
}

#[test]
fn load_reads_a_file_and_resolve_prefers_builtins() {
    let dir = std::env::temp_dir().join(format!("herding-scenario-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("mine.toml");
    std::fs::write(&path, train_text().replace("name = \"train\"", "name = \"mine\"")).unwrap();
    assert_eq!(Scenario::load(&path).unwrap().name, "mine");
    assert_eq!(Scenario::resolve(path.to_str().unwrap()).unwrap().name, "mine");
    assert_eq!(Scenario::resolve("train").unwrap().name, "train");
    assert!(matches!(Scenario::load(&dir.join("missing.toml")), Err(ScenarioError::Read { .. })));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn team_sizes_outside_the_limits_are_invalid() {
    assert_eq!(invalid_field(with(&["defenders.count=100"])), "defenders.count");
    assert_eq!(invalid_field(with(&["defenders.count=2"])), "defenders.count");
    assert_eq!(invalid_field(with(&["attackers.count=0"])), "attackers.count");
    assert_eq!(invalid_field(with(&["attackers.count=33"])), "attackers.count");
    assert!(with(&["defenders.count=64", "attackers.count=32"]).is_ok());
}

#[test]
fn non_positive_radii_and_limits_are_invalid() {
    assert_eq!(invalid_field(with(&["protected.radius=-1"])), "protected.radius");
    assert_eq!(invalid_field(with(&["protected.radius=0"])), "protected.radius");
    assert_eq!(invalid_field(with(&["safe.radius=0"])), "safe.radius");
    assert_eq!(invalid_field(with(&["defenders.v_max=0"])), "defenders.v_max");
    assert_eq!(invalid_field(with(&["attackers.u_max=-5"])), "attackers.u_max");
    let text = format!("{}\n[[obstacles]]\nradius = -2.0\ncentre = [10.0, 0.0]\n", train_text());
    match Scenario::parse(&text, "train", &[]) {
        Err(ScenarioError::Invalid { field, .. }) => assert_eq!(field, "obstacles[0].radius"),
        other => panic!("{other:?}"),
    }
}

#[test]
fn inconsistent_ranges_are_invalid() {
    assert_eq!(invalid_field(with(&["attackers.ranges.k_ad=[12.0, 8.0]"])), "attackers.ranges.k_ad");
    assert_eq!(invalid_field(with(&["start.swarm_distance=[30, 25]"])), "start.swarm_distance");
    assert_eq!(invalid_field(with(&["attackers.ranges.r_aa_avo=[2.0, 2.2]"])), "attackers.ranges.r_aa_avo");
    assert_eq!(invalid_field(with(&["attackers.ranges.r_ad_safe=[0.0, 1.0]"])), "attackers.ranges.r_ad_safe");
    assert_eq!(invalid_field(with(&["attackers.fixed.r_ad_avo=0.5"])), "attackers.fixed.r_ad_avo");
    assert_eq!(invalid_field(with(&["start.opening_pi=[0.5, 2.5]"])), "start.opening_pi");
}

#[test]
fn model_values_are_checked() {
    assert_eq!(invalid_field(with(&["model.dt=0"])), "model.dt");
    assert_eq!(invalid_field(with(&["model.dt=-0.1"])), "model.dt");
    assert_eq!(invalid_field(with(&["model.dt=1e308"])), "model.dt");
    assert_eq!(invalid_field(with(&["model.dt=1.01"])), "model.dt");
    assert_eq!(with(&["model.dt=1.0"]).unwrap().model.dt, 1.0);
    assert_eq!(invalid_field(with(&["model.mission_limit=10"])), "model.mission_limit");
    assert_eq!(invalid_field(with(&["model.sensing.position_sigma_max=-1"])), "model.sensing.position_sigma_max");
    for bad in ["-1", "0", "nan", "inf", "1.5", "1e300"] {
        let field = invalid_field(with(&[&format!("model.guiding.speed_factor={bad}")]));
        assert_eq!(field, "model.guiding.speed_factor", "{bad}");
    }
    assert_eq!(invalid_field(with(&["model.guiding.lookahead=0"])), "model.guiding.lookahead");
    assert_eq!(invalid_field(with(&["model.guiding.loop_margin=-0.5"])), "model.guiding.loop_margin");
    assert_eq!(invalid_field(with(&["model.guiding.chord_slack=-0.1"])), "model.guiding.chord_slack");
    assert_eq!(invalid_field(with(&["model.guiding.reopen_margin_sigmas=-1"])), "model.guiding.reopen_margin_sigmas");
    for bad in ["-0.1", "1.5", "nan"] {
        let field = invalid_field(with(&[&format!("model.transfer.bottom_anchor={bad}")]));
        assert_eq!(field, "model.transfer.bottom_anchor", "{bad}");
    }
    assert_eq!(with(&["model.transfer.bottom_anchor=0"]).unwrap().model.transfer.bottom_anchor, 0.0);
    assert_eq!(with(&["model.guiding.speed_factor=1"]).unwrap().model.guiding.speed_factor, 1.0);
    let s = with(&["model.sensing.kalman=false", "model.dt=0.05"]).unwrap();
    assert!(!s.model.sensing.kalman);
    assert_eq!(s.model.dt, 0.05);
}

#[test]
fn safe_area_is_either_fixed_or_along_the_bearing() {
    let s = with(&["safe.centre=[35.0, 0.0]", "safe.distance=[]"]);
    assert!(s.is_err(), "an empty distance is not a range");
    let text = train_text()
        .replace("distance = [30.0, 40.0]", "centre = [35.0, 5.0]")
        .replace("bearing_spread_deg = 20.0", "");
    let s = Scenario::parse(&text, "fixed-safe", &[]).unwrap();
    assert_eq!(s.safe, SafePlacement::Fixed(Disk { centre: vec2(35.0, 5.0), radius: 2.0 }));
    let both = train_text().replace("distance = [30.0, 40.0]", "distance = [30.0, 40.0]\ncentre = [1.0, 1.0]");
    assert!(matches!(Scenario::parse(&both, "both", &[]), Err(ScenarioError::Invalid { .. })));
}

#[test]
fn set_overrides_change_values() {
    let s =
        with(&["defenders.count=12", "start.init=front", "attackers.hidden=fixed", "attackers.ranges.k_ad=[9, 10]"])
            .unwrap();
    assert_eq!(s.defender_count, 12);
    assert_eq!(s.init, InitKind::Front);
    assert_eq!(s.hidden, HiddenSource::Fixed);
    assert_eq!(s.hidden_ranges.k_ad, [9.0, 10.0]);
    let c1 = Scenario::builtin_with("compare-c1", &["obstacles.0.radius=3".into()]).unwrap();
    assert_eq!(c1.obstacles[0].radius, 3.0);
    let named = with(&["name=renamed", "description=\"two words\""]).unwrap();
    assert_eq!((named.name.as_str(), named.description.as_str()), ("renamed", "two words"));
}

#[test]
fn set_overrides_with_unknown_paths_fail_clearly() {
    for (assignment, needle) in [
        ("defenders.speed=3", "speed"),
        ("model.sensing.noise=1", "noise"),
        ("nothing.here=1", "nothing"),
        ("defenders.count.x=1", "defenders.count"),
        ("obstacles.0.radius=1", "obstacles"),
        ("justtext", "key.path=value"),
        ("a..b=1", "a..b"),
    ] {
        match with(&[assignment]) {
            Err(ScenarioError::Override { assignment: a, reason, origin }) => {
                assert_eq!((a.as_str(), origin.as_str()), (assignment, "train"));
                assert!(reason.contains(needle) || a.contains(needle), "{assignment}: {reason}");
                let shown = ScenarioError::Override { origin, assignment: a, reason }.to_string();
                assert!(shown.contains("--set"), "{shown}");
            }
            other => panic!("{assignment}: expected Override, got {other:?}"),
        }
    }
}

#[test]
fn explicit_start_is_returned_as_written() {
    let text = format!(
        "{}\n[start.explicit]\nformation = [5.0, 0.0, 0.0, 1.5, 1.6]\ndefenders = [{}]\nattackers = [[27.0, 0.0], [27.5, 1.0, -1.0, 0.0], [26.0, -1.0]]\n",
        train_text(),
        (0..8).map(|i| format!("[4.0, {}]", i as Real - 3.5)).collect::<Vec<_>>().join(", ")
    );
    let s = Scenario::parse(&text, "explicit", &[]).unwrap();
    let start = s.sample_start(&mut ChaCha8Rng::seed_from_u64(1), None, None);
    assert_eq!(start.defenders[7].position, vec2(4.0, 3.5));
    assert_eq!(start.attackers[1].velocity, vec2(-1.0, 0.0));
    assert_eq!(start.formation.centroid, vec2(5.0, 0.0));
    assert_eq!(start.init, InitKind::Front);
    let short = text.replace("[26.0, -1.0]]", "]").replace("-1.0, 0.0], ]", "-1.0, 0.0]]");
    match Scenario::parse(&short, "explicit", &[]) {
        Err(ScenarioError::Invalid { field, .. }) => assert_eq!(field, "start.explicit.attackers"),
        other => panic!("{other:?}"),
    }
}
