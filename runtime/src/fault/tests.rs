//! Parsing, validation and logging of fault specifications.

use std::time::Duration;

use super::*;

#[derive(Debug, serde::Deserialize)]
struct File {
    fault: Vec<FaultSpec>,
}

fn parse(text: &str) -> Result<Vec<FaultSpec>, toml::de::Error> {
    toml::from_str::<File>(text).map(|f| f.fault)
}

const EXAMPLE: &str = r#"
[[fault]]
packet_loss = { model = "gilbert-elliott", p = 0.1, r = 0.5, seed = 7 }
[[fault]]
kill = { process = "defender-3", step = 120 }
[[fault]]
delay = { process = "sensing", step = 40, delay_ms = 100 }
[[fault]]
sensor_dropout = { start_step = 200, end_step = 230 }
"#;

#[test]
fn constellation_faults_parse_into_a_plan() {
    let specs = parse(EXAMPLE).unwrap();
    assert_eq!(specs.len(), 4);
    let plan = FaultPlan::new(&specs).unwrap();
    assert_eq!(
        *plan.link_loss().model(),
        LossModel::GilbertElliott { good_to_bad: 0.1, bad_to_good: 0.5, loss_in_good: 0.0, loss_in_bad: 1.0 }
    );
    assert_eq!(plan.kills_at(120).collect::<Vec<_>>(), vec!["defender-3"]);
    assert_eq!(plan.kills_at(121).count(), 0);
    assert_eq!(plan.delay_at("sensing", 40), Some(Duration::from_millis(100)));
    assert_eq!(plan.delay_at("sensing", 41), None);
    assert_eq!(plan.delay_at("plant", 40), None);
    assert!(!plan.sensor_dropout(199));
    assert!(plan.sensor_dropout(200));
    assert!(plan.sensor_dropout(229));
    assert!(!plan.sensor_dropout(230));
}

#[test]
fn unknown_keys_are_rejected() {
    assert!(parse("[[fault]]\nkill = { process = \"a\", step = 1, when = 3 }").is_err());
    assert!(parse("[[fault]]\nexplode = { step = 1 }").is_err());
    assert!(parse("[[fault]]\npacket_loss = { model = \"bernoulli\", p = 0.2, rate = 0.1 }").is_err());
}

#[test]
fn invalid_packet_loss_is_refused_with_the_value() {
    let bad_p = parse("[[fault]]\npacket_loss = { model = \"bernoulli\", p = 1.5 }").unwrap();
    assert_eq!(
        FaultPlan::new(&bad_p).unwrap_err(),
        FaultSpecError::NotAProbability { what: "packet_loss", field: "p", value: 1.5 }
    );
    let no_r = parse("[[fault]]\npacket_loss = { model = \"gilbert-elliott\", p = 0.1 }").unwrap();
    assert_eq!(FaultPlan::new(&no_r).unwrap_err(), FaultSpecError::MissingR("packet_loss"));
    let r_for_bernoulli = parse("[[fault]]\npacket_loss = { model = \"bernoulli\", p = 0.1, r = 0.2 }").unwrap();
    assert_eq!(
        FaultPlan::new(&r_for_bernoulli).unwrap_err(),
        FaultSpecError::NotForBernoulli { what: "packet_loss", key: "r" }
    );
    let two = parse(
        "[[fault]]\npacket_loss = { model = \"bernoulli\", p = 0.1 }\n[[fault]]\npacket_loss = { model = \"bernoulli\", p = 0.2 }",
    )
    .unwrap();
    assert_eq!(FaultPlan::new(&two).unwrap_err(), FaultSpecError::SeveralOf { what: "packet_loss", count: 2 });
}

#[test]
fn packet_loss_window_applies_only_inside() {
    let specs =
        parse("[[fault]]\npacket_loss = { model = \"bernoulli\", p = 1.0, start_step = 5, end_step = 7 }").unwrap();
    let mut loss = FaultPlan::new(&specs).unwrap().link_loss().clone();
    let delivered: Vec<bool> = (0..9).map(|k| loss.delivered(k, 1, 0)).collect();
    assert_eq!(delivered, [true, true, true, true, true, false, false, true, true]);
}

#[test]
fn no_faults_means_lossless() {
    let mut loss = FaultPlan::new(&[]).unwrap().link_loss().clone();
    assert!((0..100).all(|k| loss.delivered(k, 0, 1)));
}

#[test]
fn fault_log_round_trips_through_json_with_steps() {
    let mut log = FaultLog::new();
    log.record(3, FaultEvent::PacketLost { from: 1, to: 2 });
    log.record(120, FaultEvent::Kill { process: "defender-3".into() });
    log.record(121, FaultEvent::Restart { process: "defender-3".into(), attempt: 1 });
    let json = log.to_json();
    assert!(json.contains("\"kind\": \"kill\""), "{json}");
    assert!(json.contains("\"step\": 120"), "{json}");
    let back: FaultLog = serde_json::from_str(&json).unwrap();
    assert_eq!(back, log);
}

#[test]
fn a_sensor_dropout_must_start_after_the_first_measurement_and_come_alone() {
    let from_zero = parse("[[fault]]\nsensor_dropout = { start_step = 0, end_step = 10 }").unwrap();
    let err = FaultPlan::new(&from_zero).unwrap_err();
    assert_eq!(err, FaultSpecError::DropoutAtStart);
    assert!(err.to_string().contains("start_step must be 1 or later"), "{err}");
    let two = parse(
        "[[fault]]\nsensor_dropout = { start_step = 1, end_step = 3 }\n[[fault]]\nsensor_dropout = { start_step = 5, end_step = 6 }",
    )
    .unwrap();
    assert_eq!(FaultPlan::new(&two).unwrap_err(), FaultSpecError::SeveralOf { what: "sensor_dropout", count: 2 });
    let one = parse("[[fault]]\nsensor_dropout = { start_step = 4, end_step = 9 }").unwrap();
    assert_eq!(FaultPlan::new(&one).unwrap().sensor_dropout_window(), Some((4, 9)));
    assert_eq!(FaultPlan::new(&[]).unwrap().sensor_dropout_window(), None);
}

#[test]
fn broadcast_loss_and_link_delay_parse_and_are_validated_by_name() {
    let specs = parse(
        "[[fault]]\nbroadcast_loss = { model = \"gilbert-elliott\", p = 0.05, r = 0.25, seed = 2 }\n[[fault]]\nlink_delay = { min_steps = 1, max_steps = 3, seed = 4 }",
    )
    .unwrap();
    let plan = FaultPlan::new(&specs).unwrap();
    assert_eq!(
        *plan.broadcast_loss().model(),
        LossModel::GilbertElliott { good_to_bad: 0.05, bad_to_good: 0.25, loss_in_good: 0.0, loss_in_bad: 1.0 }
    );
    assert_eq!(*plan.link_loss().model(), LossModel::Lossless, "the peer links stay lossless");
    assert_eq!(plan.link_delay(), LinkDelay { min_steps: 1, max_steps: 3, seed: 4 });
    assert_eq!(FaultPlan::new(&[]).unwrap().link_delay(), LinkDelay::NONE);
    let bad_p = parse("[[fault]]\nbroadcast_loss = { model = \"bernoulli\", p = -0.1 }").unwrap();
    let err = FaultPlan::new(&bad_p).unwrap_err();
    assert_eq!(err, FaultSpecError::NotAProbability { what: "broadcast_loss", field: "p", value: -0.1 });
    assert!(err.to_string().starts_with("broadcast_loss `p`"), "{err}");
    let reversed = parse("[[fault]]\nlink_delay = { min_steps = 3, max_steps = 1 }").unwrap();
    assert!(matches!(FaultPlan::new(&reversed).unwrap_err(), FaultSpecError::BadLinkDelay { min: 3, max: 1, .. }));
    let too_long = parse("[[fault]]\nlink_delay = { max_steps = 100000 }").unwrap();
    assert!(FaultPlan::new(&too_long).unwrap_err().to_string().contains("max_steps <= 150"));
    let two = parse("[[fault]]\nlink_delay = { max_steps = 1 }\n[[fault]]\nlink_delay = { max_steps = 2 }").unwrap();
    assert_eq!(FaultPlan::new(&two).unwrap_err(), FaultSpecError::SeveralOf { what: "link_delay", count: 2 });
    assert!(parse("[[fault]]\nlink_delay = { max_steps = 1, jitter = 2 }").is_err(), "unknown keys are refused");
}
