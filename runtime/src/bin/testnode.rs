//! A small node the runtime's integration tests start as a separate process.
//!
//! - `testnode echo <run-id> <in-topic> <out-topic> <count>`: echoes `count`
//!   `Probe` messages from `in-topic` to `out-topic`, keeping their step;
//!   prints `ready` on stdout once its ports are open.
//! - `testnode child`: a supervised child (identity from the environment).
//!   Sends Ready, then one Alive per `HERD_TEST_PERIOD_MS` (default 20 ms)
//!   for `HERD_TEST_STEPS` steps (default: until SIGTERM), then Done.
//!   `HERD_TEST_HANG_AT=k` stops beating (but stays alive) at step k on its
//!   first start, `HERD_TEST_EXIT_CODE=c` exits with c at the end.
//!   `HERD_TEST_READY_AFTER_MS=t` reports ready only after t ms;
//!   `HERD_TEST_WAIT_START=1` waits for the supervisor's start signal after
//!   reporting ready; with `HERD_TEST_LOG_DIR=d` it writes the CLOCK_MONOTONIC
//!   time (ns) of its ready to `d/<name>.ready` and of its start to `d/<name>.start`.

use std::process::ExitCode;
use std::time::Duration;

use herding_runtime::ZeroCopySend;
use herding_runtime::clock::MonotonicTime;
use herding_runtime::node::{RunPrefix, RuntimeNode};
use herding_runtime::supervisor::ChildContext;
use herding_runtime::topic::{Receive, Topic, TopicQos};

/// The test payload: a step echo with some bulk.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("herd::test::Probe")]
struct Probe {
    value: u64,
    bulk: [f64; 32],
}

fn env_u64(name: &str) -> Option<u64> {
    std::env::var(name).ok()?.parse().ok()
}

fn echo(args: &[String]) -> Result<(), String> {
    let [run_id, in_topic, out_topic, count] = args else {
        return Err("usage: testnode echo <run-id> <in-topic> <out-topic> <count>".into());
    };
    let prefix = RunPrefix::new(run_id).map_err(|e| e.to_string())?;
    let count: u64 = count.parse().map_err(|_| "count must be a number".to_string())?;
    let node = RuntimeNode::create(&prefix, "echo").map_err(|e| e.to_string())?;
    let qos = TopicQos::for_counts(1, 1, 4);
    let input = Topic::<Probe>::open_or_create(&node, in_topic, &qos).map_err(|e| e.to_string())?;
    let output = Topic::<Probe>::open_or_create(&node, out_topic, &qos).map_err(|e| e.to_string())?;
    let mut subscriber = input.subscriber().map_err(|e| e.to_string())?;
    let publisher = output.publisher(1).map_err(|e| e.to_string())?;
    println!("ready");
    let mut echoed = 0;
    while echoed < count {
        match subscriber.receive_next(MonotonicTime::now() + Duration::from_secs(10)).map_err(|e| e.to_string())? {
            Receive::Message(m) => {
                let reply = Probe { value: m.payload.value * 2, ..m.payload };
                publisher.publish(m.header.step, &reply).map_err(|e| e.to_string())?;
                echoed += 1;
            }
            Receive::TimedOut => return Err(format!("timed out after {echoed} echoes")),
            Receive::Terminated => return Ok(()),
        }
    }
    // Let the last reply be read before the service disappears.
    std::thread::sleep(Duration::from_millis(100));
    Ok(())
}

fn child() -> Result<u8, String> {
    let ctx = ChildContext::from_env().map_err(|e| e.to_string())?;
    let node = RuntimeNode::create(&ctx.prefix, &ctx.name).map_err(|e| e.to_string())?;
    let heartbeat = ctx.heartbeat(&node).map_err(|e| e.to_string())?;
    let mut gate = ctx.start_gate(&node).map_err(|e| e.to_string())?;
    let log = |event: &str| -> Result<(), String> {
        match std::env::var("HERD_TEST_LOG_DIR") {
            Ok(dir) => std::fs::write(
                std::path::Path::new(&dir).join(format!("{}.{event}", ctx.name)),
                MonotonicTime::now().as_nanos().to_string(),
            )
            .map_err(|e| e.to_string()),
            Err(_) => Ok(()),
        }
    };
    if let Some(ms) = env_u64("HERD_TEST_READY_AFTER_MS") {
        std::thread::sleep(Duration::from_millis(ms));
    }
    log("ready")?;
    heartbeat.ready().map_err(|e| e.to_string())?;
    if env_u64("HERD_TEST_WAIT_START") == Some(1) {
        if !gate.wait().map_err(|e| e.to_string())? {
            return Ok(0);
        }
        log("start")?;
    }
    let period = Duration::from_millis(env_u64("HERD_TEST_PERIOD_MS").unwrap_or(20));
    let steps = env_u64("HERD_TEST_STEPS");
    let hang_at = env_u64("HERD_TEST_HANG_AT").filter(|_| ctx.restarts == 0);
    let mut step = ctx.start_step.unwrap_or(0);
    while steps.is_none_or(|n| step < n) {
        if hang_at != Some(step) {
            heartbeat.beat(step).map_err(|e| e.to_string())?;
            step += 1;
        }
        if !node.wait(period) {
            return Ok(0);
        }
    }
    heartbeat.done(step).map_err(|e| e.to_string())?;
    Ok(env_u64("HERD_TEST_EXIT_CODE").unwrap_or(0) as u8)
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("echo") => echo(&args[1..]).map(|()| 0),
        Some("child") => child(),
        _ => Err("usage: testnode echo|child ...".into()),
    };
    match result {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            eprintln!("testnode: {e}");
            ExitCode::from(2)
        }
    }
}
