//! One module per process of the constellation; each `run` is that process's whole life
//! (setup, ready, the step loop, the final statistics).

pub mod controller;
pub mod defender;
pub mod exchange;
pub mod monitor;
pub mod observer;
pub mod plant;
pub mod sensing;

use herding_runtime::clock::MonotonicTime;
use herding_runtime::topic::{Message, TopicError};
use herding_runtime::{Receive, Stamped, TopicSubscriber};

/// The next message in arrival order, waiting as long as it takes (`None` on SIGINT/SIGTERM).
pub fn next_message<T: Message>(subscriber: &mut TopicSubscriber<T>) -> Result<Option<Stamped<T>>, TopicError> {
    loop {
        match subscriber.receive_next(MonotonicTime::now() + std::time::Duration::from_millis(500))? {
            Receive::Message(m) => return Ok(Some(m)),
            Receive::TimedOut => {
                if herding_runtime::shutdown::termination_requested() {
                    return Ok(None);
                }
            }
            Receive::Terminated => return Ok(None),
        }
    }
}
