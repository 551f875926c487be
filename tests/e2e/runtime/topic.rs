//! Topics between processes and within one: round trip, lockstep order, cleanup.

use crate::support::exclusive;
use std::process::Command;
use std::time::Duration;

use super::common::{Probe, assert_no_files_left, eventually, testnode};
use herding_runtime::clock::{Clock, LockstepClock, MonotonicTime};
use herding_runtime::node::{RunPrefix, RuntimeNode};
use herding_runtime::supervisor::RunFootprint;
use herding_runtime::topic::{CollectEnd, Receive, Topic, TopicQos, WaitMode};

const STEPS: u64 = 200;

fn round_trip(mode: WaitMode) {
    let prefix = RunPrefix::unique("roundtrip");
    let footprint;
    {
        let node = RuntimeNode::create(&prefix, "test").unwrap();
        let qos = TopicQos::for_counts(1, 1, 4);
        let ping = Topic::<Probe>::open_or_create(&node, "ping", &qos).unwrap();
        let pong = Topic::<Probe>::open_or_create(&node, "pong", &qos).unwrap();
        let publisher = ping.publisher(0).unwrap();
        let mut replies = pong.subscriber().unwrap();
        replies.set_wait_mode(mode);
        let mut echo = Command::new(testnode())
            .args(["echo", prefix.run_id(), "ping", "pong", &STEPS.to_string()])
            .stdout(std::process::Stdio::null())
            .spawn()
            .unwrap();
        assert!(eventually(Duration::from_secs(10), || ping.subscriber_count() == 1), "echo never subscribed");
        footprint = RunFootprint::collect(&prefix);
        assert!(footprint.files().len() > 5, "{:#?}", footprint.files());
        let mut clock = LockstepClock::new(Some(STEPS));
        while let Some(k) = clock.next_step() {
            let sent = publisher.publish(k, &Probe::new(k)).unwrap();
            match replies.receive_step(k, clock.input_deadline()).unwrap() {
                Receive::Message(m) => {
                    assert_eq!(m.header.step, k);
                    assert_eq!(m.header.source, 1);
                    assert_eq!(m.header.run_id, prefix.numeric_id());
                    assert!(m.header.publish_time_ns >= sent.publish_time_ns);
                    assert_eq!(m.payload.value, 2 * k);
                    assert_eq!(m.payload.bulk[31], k as f64);
                }
                other => panic!("step {k}: {other:?}"),
            }
        }
        assert!(echo.wait().unwrap().success());
    }
    assert_no_files_left(&footprint, &prefix);
}

#[test]
fn messages_round_trip_between_two_processes_blocking() {
    let _guard = exclusive();
    round_trip(WaitMode::Block);
}

#[test]
fn messages_round_trip_between_two_processes_spin_then_block() {
    let _guard = exclusive();
    round_trip(WaitMode::SpinThenBlock(Duration::from_micros(50)));
}

#[test]
fn steps_are_delivered_in_step_order_and_stale_ones_dropped() {
    let _guard = exclusive();
    let prefix = RunPrefix::unique("order");
    let footprint;
    {
        let node = RuntimeNode::create(&prefix, "test").unwrap();
        let topic = Topic::<Probe>::open_or_create(&node, "t", &TopicQos::for_counts(1, 1, 8)).unwrap();
        let publisher = topic.publisher(0).unwrap();
        let mut subscriber = topic.subscriber().unwrap();
        footprint = RunFootprint::collect(&prefix);
        for k in [2, 0, 1, 5] {
            publisher.publish(k, &Probe::new(k)).unwrap();
        }
        let soon = || MonotonicTime::now() + Duration::from_millis(200);
        let mut got = vec![];
        for k in 0..3 {
            let Receive::Message(m) = subscriber.receive_step(k, soon()).unwrap() else { panic!("step {k} missing") };
            got.push(m.payload.value);
        }
        assert_eq!(got, [0, 1, 2]);
        // step 3 never comes: time out after the deadline, keep step 5
        let start = MonotonicTime::now();
        assert!(matches!(subscriber.receive_step(3, soon()).unwrap(), Receive::TimedOut));
        assert!(MonotonicTime::now().saturating_since(start) >= Duration::from_millis(190));
        publisher.publish(4, &Probe::new(4)).unwrap();
        let Receive::Message(m) = subscriber.receive_step(5, soon()).unwrap() else { panic!("step 5 missing") };
        assert_eq!(m.payload.value, 5);
        assert_eq!(subscriber.stale_discarded(), 1, "step 4 arrived after step 5 was asked for");
    }
    assert_no_files_left(&footprint, &prefix);
}

#[test]
fn collect_step_gathers_one_message_per_source_until_the_deadline() {
    let _guard = exclusive();
    let prefix = RunPrefix::unique("collect");
    let footprint;
    {
        let node = RuntimeNode::create(&prefix, "test").unwrap();
        let topic = Topic::<Probe>::open_or_create(&node, "estimates", &TopicQos::for_counts(3, 1, 4)).unwrap();
        let publishers: Vec<_> = (0..3).map(|i| topic.publisher(i).unwrap()).collect();
        let mut subscriber = topic.subscriber().unwrap();
        footprint = RunFootprint::collect(&prefix);
        publishers[2].publish(7, &Probe::new(72)).unwrap();
        publishers[0].publish(7, &Probe::new(70)).unwrap();
        publishers[0].publish(7, &Probe::new(99)).unwrap(); // duplicate: ignored
        let deadline = MonotonicTime::now() + Duration::from_millis(100);
        let partial = subscriber.collect_step(7, &[0, 1, 2], deadline).unwrap();
        assert_eq!(partial.end, CollectEnd::TimedOut);
        let mut values: Vec<u64> = partial.messages.iter().map(|m| m.payload.value).collect();
        values.sort();
        assert_eq!(values, [70, 72]);
        for p in &publishers {
            p.publish(8, &Probe::new(80 + u64::from(p.source()))).unwrap();
        }
        let full = subscriber.collect_step(8, &[0, 1, 2], MonotonicTime::now() + Duration::from_secs(1)).unwrap();
        assert_eq!(full.end, CollectEnd::Complete);
        assert_eq!(full.messages.len(), 3);
    }
    assert_no_files_left(&footprint, &prefix);
}

#[test]
fn too_many_publishers_is_an_error_not_a_panic() {
    let _guard = exclusive();
    let prefix = RunPrefix::unique("limits");
    let node = RuntimeNode::create(&prefix, "test").unwrap();
    let topic = Topic::<Probe>::open_or_create(&node, "t", &TopicQos::for_counts(1, 1, 2)).unwrap();
    let _first = topic.publisher(0).unwrap();
    assert!(topic.publisher(1).is_err());
}

#[test]
fn a_runs_services_are_listed_under_its_prefix_while_they_exist() {
    let _guard = exclusive();
    let prefix = RunPrefix::unique("listed");
    let other = RunPrefix::unique("listed");
    {
        let node = RuntimeNode::create(&prefix, "test").unwrap();
        let other_node = RuntimeNode::create(&other, "test").unwrap();
        let qos = TopicQos::for_counts(1, 1, 4);
        let _reading = Topic::<Probe>::open_or_create(&node, "reading", &qos).unwrap();
        let _not_ours = Topic::<Probe>::open_or_create(&other_node, "reading", &qos).unwrap();
        let reading = prefix.service_name("reading");
        assert_eq!(prefix.live_services().unwrap(), vec![reading.clone(), format!("{reading}.event")]);
    }
    assert_eq!(prefix.live_services().unwrap(), Vec::<String>::new());
}
