//! `Connect` maps the peers' shared memory up front, not in the first send and receive.
//! (Alone in its test binary: it counts the process's mappings, which other tests in
//! the same process would change meanwhile.)

use crate::support::exclusive;
use std::time::Duration;

use super::common::{Probe, assert_no_files_left};
use herding_runtime::clock::MonotonicTime;
use herding_runtime::node::{RunPrefix, RuntimeNode};
use herding_runtime::supervisor::RunFootprint;
use herding_runtime::topic::{Connect, Receive, Topic, TopicQos};

/// This process's shared-memory mappings.
fn shared_memory_mappings() -> usize {
    std::fs::read_to_string("/proc/self/maps").unwrap().lines().filter(|l| l.contains("/dev/shm/")).count()
}

#[test]
fn connect_maps_a_new_publishers_segment_before_the_first_receive() {
    let _guard = exclusive();
    let prefix = RunPrefix::unique("connect");
    let footprint;
    {
        let node = RuntimeNode::create(&prefix, "test").unwrap();
        let topic = Topic::<Probe>::open_or_create(&node, "t", &TopicQos::for_counts(1, 1, 4)).unwrap();
        // The subscriber first: the publisher that comes later is new to it.
        let mut subscriber = topic.subscriber().unwrap();
        let publisher = topic.publisher(0).unwrap();
        footprint = RunFootprint::collect(&prefix);
        let before = shared_memory_mappings();
        publisher.connect().unwrap();
        subscriber.connect().unwrap();
        let after = shared_memory_mappings();
        assert!(after > before, "connect mapped nothing: {before} shared-memory mappings before, {after} after");
        publisher.publish(3, &Probe::new(3)).unwrap();
        let deadline = MonotonicTime::now() + Duration::from_secs(1);
        match subscriber.receive_step(3, deadline).unwrap() {
            Receive::Message(m) => assert_eq!(m.payload.value, 3),
            other => panic!("{other:?}"),
        }
        assert_eq!(shared_memory_mappings(), after, "the first send and receive had to map more");
    }
    assert_no_files_left(&footprint, &prefix);
}
