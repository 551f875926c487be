//! The observer process: `herd run --record` writes every message into an MCAP file that
//! `herd replay` re-runs without a difference; `herd run --live` serves the running
//! constellation over the Foxglove WebSocket protocol.

use std::io::ErrorKind;
use std::net::TcpStream;
use std::path::Path;
use std::time::{Duration, Instant};

use herding_services::stage::observer::{LiveAddress, ObserverSummary};
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{ClientRequestBuilder, Message, WebSocket};

use crate::support::{
    assert_no_new_iceoryx2_files, exclusive, herd_cli, herd_summary, iceoryx2_files, out_dir, shared, spawn_herd,
    wait_limited,
};

fn text(output: &std::process::Output) -> String {
    format!(
        "stdout:\n{}\nstderr:\n{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    )
}

/// Every channel of an MCAP file with its schema name and message encoding.
fn channels(path: &Path) -> Vec<(String, String, String)> {
    let bytes = std::fs::read(path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().expect("the recording has a summary");
    let mut channels: Vec<(String, String, String)> = summary
        .channels
        .values()
        .map(|c| {
            let schema = c.schema.as_ref().map(|s| s.name.clone()).unwrap_or_default();
            (c.topic.clone(), schema, c.message_encoding.clone())
        })
        .collect();
    channels.sort();
    channels
}

#[test]
fn a_recorded_lockstep_run_reads_back_with_every_channel_named_and_replays_without_a_difference() {
    let _guard = exclusive();
    let before = iceoryx2_files();
    let out = out_dir("record");
    let steps = 120;
    let summary = herd_summary(&["--steps", &steps.to_string(), "--record"], &out, 0);
    assert_eq!(summary["steps"].as_u64(), Some(steps));
    let file = out.join("run.mcap");
    let seen = ObserverSummary::read(&out).unwrap();
    assert_eq!(seen.recording.as_deref(), Some(file.as_path()));
    assert!(seen.incomplete_steps.is_empty(), "every message of every step: {:?}", seen.incomplete_steps);
    assert_eq!(seen.messages["/herd/estimate"], 8 * steps, "{:?}", seen.messages);
    assert_eq!(seen.messages["/herd/decision"], 8 * steps, "{:?}", seen.messages);

    let found = channels(&file);
    let named = |topic: &str| found.iter().find(|c| c.0 == topic).cloned();
    for (topic, schema) in [
        ("/herd/world_state", "herd.WorldState"),
        ("/herd/observation", "herd.Observation"),
        ("/herd/estimate", "herd.Estimate"),
        ("/herd/decision", "herd.Decision"),
        ("/herd/command", "herd.Command"),
        ("/herd/step_report", "herd.StepReport"),
        ("/latency", "herd.Latency"),
    ] {
        assert_eq!(named(topic), Some((topic.into(), schema.into(), "json".into())), "{found:?}");
    }
    assert_eq!(named("/scene"), Some(("/scene".into(), "foxglove.SceneUpdate".into(), "protobuf".into())));

    let file_text = file.display().to_string();
    let replayed = herd_cli(&["replay", &file_text]);
    let said = text(&replayed);
    assert_eq!(replayed.status.code(), Some(0), "{said}");
    assert!(said.contains(&format!("no decision differs: {} decisions of {steps} steps", 8 * steps)), "{said}");

    // The script from step 40: its decisions depart there; the mission goes on in process.
    let continued = out.join("replay");
    let continued_text = continued.display().to_string();
    let handed =
        herd_cli(&["replay", &file_text, "--from-step", "40", "--strategy", "scripted", "--out", &continued_text]);
    let said = text(&handed);
    assert!(matches!(handed.status.code(), Some(0 | 1)), "{said}");
    assert!(said.contains("scripted decides from step 40: first difference at step 40"), "{said}");
    assert!(said.contains("the in-process twin matches the recorded world up to step 40"), "{said}");
    for name in ["trajectory.csv", "summary.json", "trajectory.png", "replay.json"] {
        assert!(continued.join(name).is_file(), "{name} missing: {said}");
    }
    assert_no_new_iceoryx2_files(&before);
}

#[test]
fn replaying_what_is_not_a_recording_is_a_clear_error() {
    let _guard = shared();
    let out = out_dir("replay-bad");
    let junk = out.join("junk.mcap");
    std::fs::write(&junk, b"not an mcap file").unwrap();
    let output = herd_cli(&["replay", &junk.display().to_string()]);
    let said = text(&output);
    assert_eq!(output.status.code(), Some(2), "{said}");
    assert!(said.contains("junk.mcap is not a readable MCAP recording"), "{said}");
    let missing = herd_cli(&["replay", &out.join("none.mcap").display().to_string()]);
    assert_eq!(missing.status.code(), Some(2));
    assert!(text(&missing).contains("cannot read the recording"), "{}", text(&missing));
}

fn live_address(out: &Path, limit: Duration) -> LiveAddress {
    let start = Instant::now();
    loop {
        if let Ok(text) = std::fs::read_to_string(out.join("live.json"))
            && let Ok(live) = serde_json::from_str(&text)
        {
            return live;
        }
        assert!(start.elapsed() < limit, "no live.json in {}", out.display());
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn read_json(socket: &mut WebSocket<MaybeTlsStream<TcpStream>>, op: &str) -> serde_json::Value {
    loop {
        match socket.read().expect("the live view answers") {
            Message::Text(t) => {
                let value: serde_json::Value = serde_json::from_str(&t).unwrap();
                if value["op"] == op {
                    return value;
                }
            }
            Message::Close(_) => panic!("the live view closed before {op}"),
            _ => {}
        }
    }
}

#[test]
fn a_client_of_the_live_view_receives_the_scene_of_the_running_steps() {
    let _guard = exclusive();
    let before = iceoryx2_files();
    let out = out_dir("live");
    let out_text = out.display().to_string();
    let child = spawn_herd(&["--mode", "realtime", "--steps", "90", "--live=127.0.0.1:0", "--out", &out_text]);
    let live = live_address(&out, Duration::from_secs(60));
    assert!(live.address.starts_with("127.0.0.1:"), "{live:?}");
    let request = ClientRequestBuilder::new(live.url.parse().unwrap()).with_sub_protocol("foxglove.sdk.v1");
    let (mut socket, _) = tungstenite::connect(request).expect("the live view accepts a Foxglove client");
    let advertised = read_json(&mut socket, "advertise");
    let channels = advertised["channels"].as_array().unwrap();
    let scene = channels.iter().find(|c| c["topic"] == "/scene").expect("a /scene channel");
    assert_eq!(scene["schemaName"], "foxglove.SceneUpdate");
    assert!(channels.iter().any(|c| c["topic"] == "/latency"), "{advertised}");
    let subscribe = serde_json::json!({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": scene["id"]}]});
    socket.send(Message::text(subscribe.to_string())).unwrap();
    if let MaybeTlsStream::Plain(stream) = socket.get_ref() {
        stream.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
    }
    let mut scenes = 0;
    while scenes < 5 {
        match socket.read() {
            // messageData: opcode 1, subscription id (u32 LE), log time (u64 LE), payload.
            Ok(Message::Binary(b)) if b.first() == Some(&1) => {
                assert_eq!(u32::from_le_bytes(b[1..5].try_into().unwrap()), 1);
                assert!(b.len() > 13, "a scene has a payload");
                scenes += 1;
            }
            Ok(_) => {}
            Err(tungstenite::Error::Io(e)) if e.kind() == ErrorKind::WouldBlock => panic!("no scene within 20 s"),
            Err(e) => panic!("the live view failed after {scenes} scenes: {e}"),
        }
    }
    // Only the team gets in: the run's shared memory is its owner's alone.
    let running: Vec<_> = iceoryx2_files().difference(&before).filter(|f| f.starts_with("/dev/shm")).cloned().collect();
    assert!(!running.is_empty(), "the running constellation has shared-memory files");
    for file in &running {
        if let Ok(meta) = std::fs::metadata(file) {
            let mode = std::os::unix::fs::PermissionsExt::mode(&meta.permissions());
            assert_eq!(mode & 0o077, 0, "{} is open to others: {mode:o}", file.display());
        }
    }
    drop(socket);
    let output = wait_limited(child, Duration::from_secs(120));
    assert_eq!(output.status.code(), Some(0), "{}", text(&output));
    let seen = ObserverSummary::read(&out).unwrap();
    assert_eq!(seen.live.as_deref(), Some(live.address.as_str()));
    assert!(seen.messages["/scene"] >= 90, "{:?}", seen.messages);
}
