//! No wake-up is lost when several publishers notify one listener at once.
//!
//! iceoryx2 0.10 coalesces notifications: a notifier that finds the listener's state
//! `NOTIFIED` sends no datagram. A listener that empties its socket while a second
//! notifier is between its send and its state change is left `NOTIFIED` with an empty
//! socket, and from then on every notification is swallowed until the listener calls
//! `try_wait` again. The subscriber resets that state before each sleep; without it
//! it would sleep until its deadline on every later step. The race needs a notifier
//! to send within the listener's few microseconds of emptying its socket, so this
//! test cannot force it; it drives the constellation's pattern (one collector, many
//! publishers answering at once) for thousands of steps and fails on any wait that
//! outlasts the answers by orders of magnitude.

use crate::support::exclusive;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use super::common::{Probe, assert_no_files_left};
use herding_runtime::clock::MonotonicTime;
use herding_runtime::node::{RunPrefix, RuntimeNode};
use herding_runtime::supervisor::RunFootprint;
use herding_runtime::topic::{Receive, Topic, TopicQos};

const WORKERS: u32 = 8;
const STEPS: u64 = 3000;
/// A wait this long, while the workers answer within microseconds, is a lost wake-up.
const SLOW_WAIT: Duration = Duration::from_millis(250);

fn qos() -> TopicQos {
    TopicQos::for_counts(WORKERS as usize + 1, WORKERS as usize + 1, 8)
}

#[test]
fn replies_of_many_publishers_wake_the_collector_every_step() {
    let _guard = exclusive();
    let prefix = RunPrefix::unique("wakeup");
    let footprint;
    {
        let node = RuntimeNode::create(&prefix, "leader").unwrap();
        let go = Topic::<Probe>::open_or_create(&node, "go", &qos()).unwrap();
        let reply = Topic::<Probe>::open_or_create(&node, "reply", &qos()).unwrap();
        let go_out = go.publisher(0).unwrap();
        let mut replies = reply.subscriber().unwrap();
        let stop = Arc::new(AtomicBool::new(false));
        let workers: Vec<_> = (0..WORKERS)
            .map(|w| {
                let (prefix, stop) = (prefix.clone(), stop.clone());
                std::thread::spawn(move || {
                    let node = RuntimeNode::create(&prefix, &format!("worker{w}")).unwrap();
                    let go = Topic::<Probe>::open_or_create(&node, "go", &qos()).unwrap();
                    let reply = Topic::<Probe>::open_or_create(&node, "reply", &qos()).unwrap();
                    let mut orders = go.subscriber().unwrap();
                    let out = reply.publisher(w).unwrap();
                    while !stop.load(Ordering::Relaxed) {
                        let soon = MonotonicTime::now() + Duration::from_millis(50);
                        match orders.receive_next(soon).unwrap() {
                            Receive::Message(m) => {
                                out.publish(m.header.step, &Probe::new(m.header.step)).unwrap();
                            }
                            Receive::TimedOut => {}
                            Receive::Terminated => break,
                        }
                    }
                })
            })
            .collect();
        while reply.publisher_count() < WORKERS as usize || go.subscriber_count() < WORKERS as usize {
            std::thread::sleep(Duration::from_millis(5));
        }
        footprint = RunFootprint::collect(&prefix);
        let mut slow_waits = 0;
        let mut step = 0;
        while step < STEPS && slow_waits < 3 {
            go_out.publish(step, &Probe::new(step)).unwrap();
            let mut answered = 0;
            while answered < WORKERS {
                let start = MonotonicTime::now();
                match replies.receive_next(start + Duration::from_secs(1)).unwrap() {
                    Receive::Message(m) if m.header.step == step => answered += 1,
                    Receive::Message(_) => {}
                    Receive::TimedOut => panic!("step {step}: a worker did not answer in 1 s"),
                    Receive::Terminated => panic!("terminated"),
                }
                if MonotonicTime::now().saturating_since(start) > SLOW_WAIT {
                    slow_waits += 1;
                }
            }
            step += 1;
        }
        stop.store(true, Ordering::Relaxed);
        for w in workers {
            w.join().unwrap();
        }
        assert!(slow_waits < 3, "{slow_waits} waits over {SLOW_WAIT:?} by step {step}: wake-ups were lost");
    }
    assert_no_files_left(&footprint, &prefix);
}
