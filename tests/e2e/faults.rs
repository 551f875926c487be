//! Injected faults: lossy links and a killed defender.

use crate::support::*;

#[test]
fn forty_percent_packet_loss_drops_forty_percent_of_the_link_packets() {
    let _guard = exclusive();
    let before = iceoryx2_files();
    let out = out_dir("loss");
    // A soak of 1,000 steps: the mission of seed 0 is delivered through the lossy links (a
    // soak reports its first outcome) and goes on, for enough link decisions (about 20,000)
    // that a 4σ band is ±1.4 points.
    let summary = herd_summary(&["--loss", "0.4", "--soak", "--steps", "1000"], &out, 0);
    assert_eq!(
        (summary["outcome"].as_str(), summary["steps"].as_u64()),
        (Some("delivered"), Some(1000)),
        "{summary:#}"
    );
    let links = &summary["links"];
    let (delivered, lost) = (links["delivered"].as_u64().unwrap(), links["lost"].as_u64().unwrap());
    let n = (delivered + lost) as f64;
    assert!(n > 15_000.0, "only {n} link decisions");
    let rate = links["drop_rate"].as_f64().unwrap();
    let four_sigma = 4.0 * (0.4 * 0.6 / n).sqrt();
    assert!((rate - 0.4).abs() <= four_sigma, "measured drop rate {rate}, 4σ = {four_sigma}");
    assert!((lost as f64 / (delivered + lost) as f64 - rate).abs() < 1e-12);
    // Every link with enough traffic drops near 40 % too (binomial, n >= 200: 5 sigma < 0.18).
    for l in links["per_link"].as_array().unwrap() {
        let (d, x) = (l["delivered"].as_u64().unwrap(), l["lost"].as_u64().unwrap());
        if d + x >= 200 {
            let r = x as f64 / (d + x) as f64;
            assert!((r - 0.4).abs() < 0.18, "link {} -> {}: {r}", l["from"], l["to"]);
        }
    }
    assert_eq!(links["late"].as_u64(), Some(0), "lockstep: nothing is late without stalls");
    assert_no_new_iceoryx2_files(&before);
}

#[test]
fn killed_defender_is_restarted_counted_and_the_mission_completes() {
    let _guard = exclusive();
    let before = iceoryx2_files();
    let out = out_dir("kill");
    let file = constellation_with(&out, "[[fault]]\nkill = { process = \"defender-3\", step = 50 }\n");
    let summary = herd_summary(&[&file, "--steps", "150"], &out, 0);
    assert_restarted_and_rejoined(&summary, &out);
    assert_no_new_iceoryx2_files(&before);
}

/// The same kill with the estimates relayed by the exchange, over 40 % lossy links: the
/// loss is still drawn per link at the receiver, and the restarted defender rejoins from
/// the relayed estimates.
#[test]
fn relayed_estimates_keep_the_link_loss_and_the_restart() {
    let _guard = exclusive();
    let before = iceoryx2_files();
    let out = out_dir("kill-relay");
    let file = constellation_with(&out, "[[fault]]\nkill = { process = \"defender-3\", step = 50 }\n");
    let summary = herd_summary(&[&file, "--steps", "150", "--loss", "0.4", "--estimate-exchange", "relay"], &out, 0);
    assert_restarted_and_rejoined(&summary, &out);
    let rate = summary["links"]["drop_rate"].as_f64().unwrap();
    assert!((rate - 0.4).abs() <= 0.03, "measured drop rate {rate}");
    let exchange: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("processes/exchange.0.json")).unwrap()).unwrap();
    assert!(exchange["steps"].as_u64().unwrap() >= 150, "{exchange}");
    assert_no_new_iceoryx2_files(&before);
}

/// defender-3, killed at step 50, was restarted once, counted, rejoined from its
/// neighbours' estimates and worked to step 150.
fn assert_restarted_and_rejoined(summary: &serde_json::Value, out: &std::path::Path) {
    assert_eq!(summary["outcome"], "step-limit", "{summary:#}");
    assert_eq!(summary["steps"].as_u64(), Some(150));
    assert_eq!(summary["restart_count"].as_u64(), Some(1));
    let restart = &summary["restarts"][0];
    assert_eq!(restart["process"], "defender-3");
    assert!(restart["step"].as_u64().unwrap() >= 50, "{restart}");
    let kinds: Vec<String> = summary["faults"]["records"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| format!("{}:{}", r["kind"], r["step"]))
        .collect();
    assert!(kinds.iter().any(|k| k.starts_with("\"kill\"")), "{kinds:?}");
    assert!(kinds.iter().any(|k| k.starts_with("\"restart\"")), "{kinds:?}");
    // The new incarnation rejoined from its neighbours' estimates and worked to the end.
    let stats: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("processes/defender-3.1.json")).unwrap()).unwrap();
    let joined = stats["joined_at"].as_u64().expect("the restarted defender records where it joined");
    assert!((50..150).contains(&joined), "joined at {joined}");
    assert!(stats["steps"].as_u64().unwrap() >= 140, "{stats}");
}

/// A sensor dropout from step 20 to 40: the navigation system measures no attacker and
/// predicts them (constant velocity), while the defenders' own states, the flag and the
/// phase go on; the lockstep run equals the in-process World with the same dropout, and
/// every dropped step is logged.
#[test]
fn a_sensor_dropout_predicts_the_attackers_and_keeps_the_defenders_moving() {
    let _guard = exclusive();
    let before = iceoryx2_files();
    let out = out_dir("dropout");
    let dropout = "[[fault]]\nsensor_dropout = { start_step = 20, end_step = 40 }\n";
    let file = constellation_with(&out, dropout);
    let summary = herd_summary(&[&file, "--steps", "60"], &out, 0);
    assert_eq!(summary["steps"].as_u64(), Some(60));
    let dropped: Vec<u64> = summary["faults"]["records"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| r["kind"] == "sensor_dropout")
        .map(|r| r["step"].as_u64().unwrap())
        .collect();
    assert_eq!(dropped, (20..40).collect::<Vec<u64>>(), "{:#}", summary["faults"]);

    let constellation = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    let c = herding_services::constellation::Constellation::parse(
        &format!("{}\n{dropout}", herding_services::constellation::DEFAULT_CONSTELLATION),
        "the dropout test",
    )
    .unwrap();
    let reference = in_process_trajectory_of(&c, 60);
    assert_eq!(constellation, reference, "the run and the in-process World with the same dropout");

    // Row k is step k - 1's record: rows 21..=40 decided from predicted estimates.
    let rows: Vec<Vec<f64>> =
        constellation.lines().skip(1).map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect();
    let header: Vec<&str> = constellation.lines().next().unwrap().split(',').collect();
    let column = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (est, defender) = (column("est0_x"), column("d0_x"));
    for k in 21..39 {
        let second_difference = rows[k + 1][est] - 2.0 * rows[k][est] + rows[k - 1][est];
        assert!(second_difference.abs() < 1e-9, "step {k}: a predicted estimate moves at constant velocity");
    }
    let moved = (rows[38][defender] - rows[21][defender]).abs();
    assert!(moved > 0.1, "the defenders kept moving during the dropout (d0 moved {moved} m)");
    let measured = rows[45][est] - 2.0 * rows[44][est] + rows[43][est];
    assert!(measured.abs() > 1e-9, "after the dropout the estimates follow the measurements again");
    assert_no_new_iceoryx2_files(&before);
}
