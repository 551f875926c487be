//! Injected faults: lossy links and a killed defender.

use crate::support::*;

#[test]
fn forty_percent_packet_loss_drops_forty_percent_of_the_link_packets() {
    let _guard = exclusive();
    let before = iceoryx2_files();
    let out = out_dir("loss");
    let summary = herd_summary(&["--loss", "0.4"], &out, 0);
    assert!(["delivered", "breach", "timeout"].contains(&summary["outcome"].as_str().unwrap()), "{summary:#}");
    let links = &summary["links"];
    let (delivered, lost) = (links["delivered"].as_u64().unwrap(), links["lost"].as_u64().unwrap());
    assert!(delivered + lost > 3_000, "only {} link decisions", delivered + lost);
    let rate = links["drop_rate"].as_f64().unwrap();
    assert!((rate - 0.4).abs() <= 0.03, "measured drop rate {rate}");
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
