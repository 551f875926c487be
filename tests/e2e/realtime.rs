//! Realtime at 15 Hz: no misses, and an injected stall costs exactly the expected misses.

use crate::support::*;

fn misses(summary: &serde_json::Value) -> Vec<(String, u64, Vec<u64>)> {
    summary["misses"]
        .as_object()
        .unwrap()
        .iter()
        .map(|(name, m)| {
            let steps = m["steps"].as_array().unwrap().iter().map(|s| s.as_u64().unwrap()).collect();
            (name.clone(), m["count"].as_u64().unwrap(), steps)
        })
        .collect()
}

/// The plant began every step on its tick: no step of its own ran past its period.
fn assert_plant_kept_its_clock(summary: &serde_json::Value) {
    assert_eq!(summary["clock_misses"].as_u64(), Some(0), "the plant overran steps {}", summary["clock_missed_steps"]);
}

#[test]
fn realtime_at_fifteen_hz_for_150_steps_misses_no_deadline() {
    let _guard = exclusive();
    let before = iceoryx2_files();
    let out = out_dir("realtime");
    let summary = herd_summary(&["--mode", "realtime", "--rate", "15", "--steps", "150"], &out, 0);
    assert_eq!(summary["steps"].as_u64(), Some(150));
    for (name, count, steps) in misses(&summary) {
        assert_eq!(count, 0, "{name} missed steps {steps:?}");
    }
    assert_plant_kept_its_clock(&summary);
    assert_eq!(summary["latency"]["total_misses"].as_u64(), Some(0));
    assert_eq!(summary["latency"]["verdict"], "pass");
    // Every defender made its throwaway first step before it reported ready.
    for i in 0..8 {
        let path = out.join("processes").join(format!("defender-{i}.0.json"));
        let stats: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        assert!(stats["warm_up_us"].is_u64(), "{}: no warm-up recorded", path.display());
    }
    assert_no_new_iceoryx2_files(&before);
}

#[test]
fn a_100_ms_stall_of_the_controller_costs_exactly_one_held_command() {
    let _guard = exclusive();
    let before = iceoryx2_files();
    let out = out_dir("stall");
    let file = constellation_with(&out, "[[fault]]\ndelay = { process = \"controller\", step = 40, delay_ms = 100 }\n");
    // With the cores kept awake by spinning threads, which must not cost a miss either.
    let args: [&str; 9] = [&file, "--mode", "realtime", "--rate", "15", "--steps", "70", "--keep-cores-awake", "spin"];
    let summary = herd_summary(&args, &out, 0);
    // T = 66.7 ms: Command(40) comes 100 ms after WorldState(40), past its deadline at 0.9 T;
    // the plant holds Command(39) for step 40. Command(41) is on time again (33 ms late start).
    for (name, count, steps) in misses(&summary) {
        if name == "plant" {
            assert_eq!((count, steps), (1, vec![40]), "held commands");
        } else {
            assert_eq!(count, 0, "{name} missed steps {steps:?}");
        }
    }
    // The hold at 0.9 T leaves the plant 0.1 T = 6.7 ms to end step 40: a wait that
    // returned a kernel tick late (the listener's SO_RCVTIMEO, 4-8 ms at HZ = 250) made
    // step 40 itself overrun, once in CI on 2026-12-17.
    assert_plant_kept_its_clock(&summary);
    let stages = summary["latency"]["stages"].as_array().unwrap();
    let e2e = stages.iter().find(|s| s["stage"] == "end_to_end").unwrap();
    assert_eq!(e2e["misses"].as_u64(), Some(1));
    assert_eq!(e2e["count"].as_u64(), Some(69), "every other step's command arrived");
    let delays: Vec<&serde_json::Value> =
        summary["faults"]["records"].as_array().unwrap().iter().filter(|r| r["kind"] == "delay").collect();
    assert_eq!(delays.len(), 1);
    assert_eq!(delays[0]["step"].as_u64(), Some(40));
    let awake = &summary["keep_cores_awake"];
    assert_eq!(awake["method"], "spin", "{awake}");
    assert!(!awake["cores"].as_array().unwrap().is_empty(), "{awake}");
    assert!(awake["spin_cpu_s"].as_f64().unwrap() > 0.0, "the spinners never ran: {awake}");
    assert_no_new_iceoryx2_files(&before);
}
