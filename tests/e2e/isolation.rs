//! Two constellations on one host at once do not interfere.

use std::time::Duration;

use crate::support::*;

#[test]
fn two_constellations_at_once_give_the_same_results_as_alone() {
    let _guard = exclusive();
    let before = iceoryx2_files();
    let (a, b) = (out_dir("together-a"), out_dir("together-b"));
    let (a_text, b_text) = (a.display().to_string(), b.display().to_string());
    let first = spawn_herd(&["--seed", "0", "--steps", "120", "--out", &a_text]);
    let second = spawn_herd(&["--seed", "1", "--steps", "120", "--out", &b_text]);
    for (child, out, seed) in [(first, &a, 0), (second, &b, 1)] {
        let output = wait_limited(child, Duration::from_secs(120));
        assert_eq!(output.status.code(), Some(0), "{}", String::from_utf8_lossy(&output.stderr));
        let trajectory = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
        assert!(trajectory == in_process_trajectory(seed, 120), "seed {seed}: differs from the run alone");
    }
    let run_id = |dir: &std::path::Path| {
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
        s["run_id"].as_str().unwrap().to_string()
    };
    assert_ne!(run_id(&a), run_id(&b));
    assert_no_new_iceoryx2_files(&before);
}
