//! Recordings Foxglove shows, and the same channels live: a `hil` patrol
//! with `--foxglove` is watched by a WebSocket client speaking Foxglove's
//! protocol (`foxglove.sdk.v1`: JSON advertisements, binary message data),
//! which subscribes to `/tf` and decodes a frame transform. The run's
//! recording is then read with the `mcap` crate: every Foxglove channel has
//! its protobuf schema and decodes, chunks are zstd, log times are on the
//! epoch. When `LHVP_PYTHON` has the `mcap` packages
//! (tools/foxglove_requirements.txt), `tools/foxglove_check.py`, a reader
//! that builds each message type from the file's schemas alone, decodes
//! one message of every channel too.

#[path = "../../../tests/support/kid.rs"]
mod kid;
#[path = "../../../tests/support/skip.rs"]
mod skip;

use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use foxglove::Decode;
use foxglove::messages::{CameraCalibration, FrameTransforms, PoseInFrame, SceneUpdate};
use kid::Kid;
use lhvp_runtime::bus::NAMESPACE_ENV;
use tungstenite::client::IntoClientRequest;
use tungstenite::{Message, WebSocket, stream::MaybeTlsStream};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .unwrap_or_else(|e| panic!("{e}"))
}

type Ws = WebSocket<MaybeTlsStream<TcpStream>>;

/// Connect as Foxglove does, retrying while the executor loads its scene.
fn connect(port: u16, limit: Duration) -> Ws {
    let t0 = Instant::now();
    loop {
        let mut req = format!("ws://127.0.0.1:{port}")
            .into_client_request()
            .unwrap_or_else(|e| panic!("{e}"));
        req.headers_mut().insert(
            "Sec-WebSocket-Protocol",
            "foxglove.sdk.v1"
                .parse()
                .unwrap_or_else(|e| panic!("{e:?}")),
        );
        match tungstenite::connect(req) {
            Ok((ws, _)) => return ws,
            Err(e) if t0.elapsed() < limit => {
                let _ = e;
                std::thread::sleep(Duration::from_millis(100));
            }
            Err(e) => panic!("no Foxglove server on port {port} after {limit:?}: {e}"),
        }
    }
}

/// Subscribe to `/tf` once it is advertised, and decode the first frame
/// transforms that come.
fn first_frame_tree(ws: &mut Ws) -> FrameTransforms {
    let mut subscribed = false;
    loop {
        match ws.read().unwrap_or_else(|e| panic!("{e}")) {
            Message::Text(t) if !subscribed => {
                let v: serde_json::Value =
                    serde_json::from_str(&t).unwrap_or_else(|e| panic!("{e}: {t}"));
                if v["op"] != "advertise" {
                    continue;
                }
                let tf = v["channels"]
                    .as_array()
                    .into_iter()
                    .flatten()
                    .find(|c| c["topic"] == "/tf");
                if let Some(c) = tf {
                    assert_eq!(c["encoding"], "protobuf", "{c}");
                    assert_eq!(c["schemaName"], "foxglove.FrameTransforms", "{c}");
                    let sub = serde_json::json!({
                        "op": "subscribe",
                        "subscriptions": [{"id": 1, "channelId": c["id"]}],
                    });
                    ws.send(Message::Text(sub.to_string().into()))
                        .unwrap_or_else(|e| panic!("{e}"));
                    subscribed = true;
                }
            }
            // Message data: opcode 1, subscription id (u32), log time
            // (u64), the payload.
            Message::Binary(b) if subscribed && b.first() == Some(&1) && b.len() > 13 => {
                assert_eq!(&b[1..5], &1u32.to_le_bytes());
                return FrameTransforms::decode(&b[13..]).unwrap_or_else(|e| panic!("{e}"));
            }
            _ => {}
        }
    }
}

#[test]
fn a_hil_patrol_is_served_live_to_foxglove_and_recorded_in_its_schemas() {
    let out = std::env::temp_dir().join(format!("lhvp-foxglove-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let port = free_port();
    let hil = Kid::new(
        Command::new(env!("CARGO_BIN_EXE_lhvp"))
            .args([
                "hil",
                "--steps",
                "4",
                "--no-coverage",
                "--candidates",
                "200",
            ])
            .arg(format!("--foxglove=127.0.0.1:{port}"))
            .arg("--out")
            .arg(&out)
            .env(NAMESPACE_ENV, format!("fox-{}", std::process::id()))
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("{e}")),
    );
    let mut ws = connect(port, Duration::from_secs(30));
    let tf = first_frame_tree(&mut ws);
    drop(ws);
    // The tree from the map to the camera's optical frame, link by link.
    let first = &tf.transforms[0];
    assert_eq!(first.parent_frame_id, "map", "{tf:?}");
    let last = tf.transforms.last().unwrap_or_else(|| panic!("empty"));
    // Spot's camera optical frame is `hand_camera_optical` (hw/spot).
    assert_eq!(last.child_frame_id, "hand_camera_optical", "{tf:?}");
    for w in tf.transforms.windows(2) {
        assert_eq!(w[0].child_frame_id, w[1].parent_frame_id, "{tf:?}");
    }
    let stamp = first.timestamp.unwrap_or_else(|| panic!("no stamp"));
    assert!(stamp.sec() > 1_600_000_000, "{stamp:?}: not on the epoch");

    let o = hil.wait_for(Duration::from_secs(120), "lhvp hil --foxglove");
    let log = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert_eq!(o.status.code(), Some(0), "{log}");

    // The recording: every Foxglove channel with its schema, decoding.
    let file = out.join("recording.mcap");
    let bytes = std::fs::read(&file).unwrap_or_else(|e| panic!("{e}"));
    let mut first_of = std::collections::BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap_or_else(|e| panic!("{e}")) {
        let m = m.unwrap_or_else(|e| panic!("{e}"));
        assert!(
            m.log_time > 1_600_000_000_000_000_000,
            "{}",
            m.channel.topic
        );
        if m.channel.message_encoding == "protobuf" {
            let s = m
                .channel
                .schema
                .as_ref()
                .unwrap_or_else(|| panic!("{} has no schema", m.channel.topic));
            assert_eq!(s.encoding, "protobuf");
            first_of
                .entry(m.channel.topic.clone())
                .or_insert((s.name.clone(), m.data.into_owned()));
        }
    }
    let topics: Vec<_> = first_of.keys().map(String::as_str).collect();
    assert_eq!(
        topics,
        lhvp_record::foxglove::TOPICS
            .iter()
            .copied()
            .collect::<std::collections::BTreeSet<_>>()
            .into_iter()
            .collect::<Vec<_>>(),
    );
    for (topic, (schema, data)) in &first_of {
        let ok = match schema.as_str() {
            "foxglove.FrameTransforms" => FrameTransforms::decode(&data[..]).is_ok(),
            "foxglove.CameraCalibration" => CameraCalibration::decode(&data[..])
                .is_ok_and(|c| c.width > 0 && c.k.len() == 9 && c.frame_id == last.child_frame_id),
            "foxglove.PoseInFrame" => {
                PoseInFrame::decode(&data[..]).is_ok_and(|p| p.frame_id == "map")
            }
            "foxglove.SceneUpdate" => {
                SceneUpdate::decode(&data[..]).is_ok_and(|u| !u.entities.is_empty())
            }
            _ => !data.is_empty(),
        };
        assert!(ok, "{topic} ({schema}) does not decode");
    }
    let summary = mcap::Summary::read(&bytes)
        .unwrap_or_else(|e| panic!("{e}"))
        .unwrap_or_else(|| panic!("no summary"));
    assert!(
        summary
            .chunk_indexes
            .iter()
            .all(|c| c.compression == "zstd")
    );

    // And by a reader outside Rust, when there is one.
    let py = std::env::var("LHVP_PYTHON").map_err(|_| "LHVP_PYTHON is not set".to_string());
    let py = py.and_then(|p| {
        let o = Command::new(&p)
            .args(["-c", "import mcap_protobuf, foxglove_schemas_protobuf"])
            .output()
            .map_err(|e| e.to_string())?;
        if o.status.success() {
            Ok(p)
        } else {
            Err(format!(
                "LHVP_PYTHON={p} lacks tools/foxglove_requirements.txt"
            ))
        }
    });
    if !skip::skipped(
        "the Python reader of the Foxglove channels",
        py.clone().map(|_| ()),
    ) {
        let py = py.unwrap_or_default();
        let mut c = Command::new(py);
        c.arg(root().join("tools/foxglove_check.py"))
            .arg(&file)
            .arg("--require");
        c.args(lhvp_record::foxglove::TOPICS);
        let o = c.output().unwrap_or_else(|e| panic!("{e}"));
        let text = format!(
            "{}{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(o.status.success(), "{text}");
        assert!(text.contains("foxglove.FrameTransforms"), "{text}");
    }
    let _ = std::fs::remove_dir_all(&out);
}
