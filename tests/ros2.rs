//! The daemon on a ROS 2 graph, against peers we did not write (tests/py/ros2_peer.py: rosbags,
//! mcap + mcap-ros2-support, eclipse-zenoh):
//! - camera frames published exactly as rmw_zenoh_cpp (Jazzy) would come out as 3D detections
//!   on both outputs: the protobuf `DetectionFrame` and `vision_msgs/Detection3DArray`, read
//!   back by rosbags on the key a Jazzy subscriber uses, with rmw_zenoh's attachment, and the
//!   daemon's node, subscriptions and publisher in the ROS graph's liveliness tokens;
//! - a wrong encoding is a named error in status, the daemon keeps running;
//! - bags written by rosbags (a rosbag2 directory) and by mcap-ros2-support (zstd chunks) replay.

mod daemon_common;
mod viewers_common;

use std::path::Path;
use std::process::Command;
use std::time::Duration;

use serde_json::Value;
use viewers_common::*;

const MODEL: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/models/tiny-detect.onnx");

fn peer(args: &[&str], limit_s: u64) -> Value {
    let mut py = python();
    py.arg(format!("{ROOT}/tests/py/ros2_peer.py")).args(args);
    let (ok, out, err) = run_with_deadline(py, Duration::from_secs(limit_s));
    assert!(ok, "ros2_peer.py {args:?} failed: {err}\n{out}");
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}\n{err}"))
}

fn spawn(dir: &Path, endpoint: &str, source: &[&str]) -> KillOnDrop {
    let state = dir.join("state.json");
    let mut args = vec!["run"];
    args.extend_from_slice(source);
    args.extend_from_slice(&[
        "--detector",
        MODEL,
        "--robot",
        "robot-1",
        "--camera",
        "front",
        "--listen",
        endpoint,
        "--state-file",
        state.to_str().unwrap(),
    ]);
    spawn_hdf3d(&args, &dir.join("daemon.log"))
}

fn status(endpoint: &str) -> Value {
    let mut c = Command::new(BIN);
    c.args(["status", "robot-1/front", "--connect", endpoint]);
    let (ok, out, err) = run_with_deadline(c, Duration::from_secs(20));
    assert!(ok, "status failed: {err}");
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"))
}

/// Every sample the peer received: decodable, in order, from one publisher, with detections.
fn check_samples(v: &Value, want: usize) {
    assert_eq!(v["errors"], serde_json::json!([]), "{v}");
    let samples = v["samples"].as_array().unwrap();
    assert!(samples.len() >= want, "{} samples: {v}", samples.len());
    let hash = v["hashes"]["vision_msgs/msg/Detection3DArray"]
        .as_str()
        .unwrap();
    let gid = &samples[0]["gid"];
    for pair in samples.windows(2) {
        assert!(pair[1]["seq"].as_i64() > pair[0]["seq"].as_i64(), "{v}");
    }
    for s in samples {
        assert_eq!(
            s["key"].as_str().unwrap(),
            format!(
                "0/robot_1/front/detections_3d/vision_msgs::msg::dds_::Detection3DArray_/{hash}"
            )
        );
        assert_eq!(&s["gid"], gid);
        assert!(!s["detections"].as_array().unwrap().is_empty(), "{s}");
    }
}

#[test]
fn frames_published_as_rmw_zenoh_would_come_out_on_both_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let endpoint = daemon_common::ep(free_port());
    let mut daemon = spawn(dir.path(), &endpoint, &["--ros2"]);
    wait_status("robot-1/front", &endpoint);

    // The protobuf output, read by our own client while the peer publishes.
    let rt = tokio::runtime::Runtime::new().unwrap();
    let (v, got) = rt.block_on(async {
        let session = daemon_common::client(vec![endpoint.clone()]).await;
        let keys = hdf3d::transport::Keys::new("hdf3d").unwrap();
        let sub = hdf3d::transport::client::FrameSubscriber::declare(
            &session,
            &keys.detections("robot-1", "front").unwrap(),
        )
        .await
        .unwrap();
        let ep = endpoint.clone();
        let v = tokio::task::spawn_blocking(move || {
            peer(&["live", "--connect", &ep, "--want", "5"], 120)
        })
        .await
        .unwrap();
        let mut got = Vec::new();
        while let Ok(Some((_, bytes))) =
            tokio::time::timeout(Duration::from_millis(500), sub.recv()).await
        {
            got.push(hdf3d::wire::decode_frame(&bytes).unwrap());
        }
        session.close().await.unwrap();
        (v, got)
    });
    check_samples(&v, 5);
    assert!(!got.is_empty(), "no protobuf frames");
    // Both outputs carry the same frames: the ROS 2 stamp is the protobuf capture time.
    let ros_stamps: Vec<u64> = v["samples"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["stamp"].as_u64().unwrap())
        .collect();
    assert!(
        got.iter().any(|f| ros_stamps.contains(&f.capture_time_ns)),
        "{ros_stamps:?}"
    );
    for f in &got {
        assert!(!f.detections.is_empty());
    }

    // The ROS graph: the daemon's node, its three subscriptions and its publisher.
    let tokens: Vec<&str> = v["tokens"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t.as_str().unwrap())
        .collect();
    let image = v["hashes"]["sensor_msgs/msg/Image"].as_str().unwrap();
    let info = v["hashes"]["sensor_msgs/msg/CameraInfo"].as_str().unwrap();
    let dets = v["hashes"]["vision_msgs/msg/Detection3DArray"]
        .as_str()
        .unwrap();
    let has = |kind: &str, tail: &str| {
        tokens
            .iter()
            .any(|t| t.contains(&format!("/{kind}/%/%robot_1/hdf3d_front")) && t.ends_with(tail))
    };
    assert!(has("NN", "hdf3d_front"), "{tokens:?}");
    for (topic, hash) in [
        ("%camera%camera%color%image_raw", image),
        ("%camera%camera%aligned_depth_to_color%image_raw", image),
        ("%camera%camera%color%camera_info", info),
    ] {
        let ty = if hash == info { "CameraInfo" } else { "Image" };
        let tail = format!("{topic}/sensor_msgs::msg::dds_::{ty}_/{hash}/2::,5:,:,:,,");
        assert!(has("MS", &tail), "{tail}: {tokens:?}");
    }
    let tail = format!(
        "%robot_1%front%detections_3d/vision_msgs::msg::dds_::Detection3DArray_/{dets}/::,:,:,:,,"
    );
    assert!(has("MP", &tail), "{tail}: {tokens:?}");

    // A wrong encoding: a named error in status, and the daemon keeps running.
    let v = peer(
        &[
            "live",
            "--connect",
            &endpoint,
            "--encoding",
            "yuv422",
            "--want",
            "0",
            "--seconds",
            "2",
        ],
        60,
    );
    assert_eq!(v["samples"], serde_json::json!([]), "{v}");
    let s = status(&endpoint);
    let last = s["last_error"].as_str().unwrap_or_default();
    assert!(last.contains("encoding \"yuv422\" is not supported"), "{s}");
    assert_eq!(s["state"], "running");
    assert!(daemon.terminate().success());
}

/// A bag replays through the daemon: the peer listens for its detections first.
fn replay(bag: &Path, dir: &Path) {
    let endpoint = daemon_common::ep(free_port());
    // The peer listens on its own port; the daemon connects to it.
    let mut py = python();
    py.arg(format!("{ROOT}/tests/py/ros2_peer.py")).args([
        "listen",
        "--connect",
        &endpoint,
        "--want",
        "4",
        "--seconds",
        "60",
    ]);
    let listener = std::thread::spawn(move || run_with_deadline(py, Duration::from_secs(90)));
    let mut daemon = spawn(dir, &endpoint, &["--bag", bag.to_str().unwrap(), "--loop"]);
    let (ok, out, err) = listener.join().unwrap();
    assert!(ok, "listener failed: {err}\n{out}");
    let v: Value = serde_json::from_str(&out).unwrap();
    check_samples(&v, 4);
    // The recorded stamps come out as the messages' stamps.
    for s in v["samples"].as_array().unwrap() {
        let stamp = s["stamp"].as_u64().unwrap();
        assert_eq!((stamp - 1_765_000_000_000_000_000) % 100_000_000, 0, "{s}");
    }
    assert!(daemon.terminate().success());
}

#[test]
fn bags_written_by_rosbags_and_by_mcap_ros2_replay() {
    let dir = tempfile::tempdir().unwrap();
    for writer in ["rosbags", "mcap"] {
        let bag = dir.path().join(format!("{writer}-bag"));
        let out = if writer == "mcap" {
            bag.with_extension("mcap")
        } else {
            bag.clone()
        };
        let mut py = python();
        py.arg(format!("{ROOT}/tests/py/ros2_peer.py")).args([
            "write-bag",
            out.to_str().unwrap(),
            "--writer",
            writer,
            "--frames",
            "6",
        ]);
        let (ok, _, err) = run_with_deadline(py, Duration::from_secs(60));
        assert!(ok, "write-bag {writer}: {err}");
        let run_dir = dir.path().join(writer);
        std::fs::create_dir_all(&run_dir).unwrap();
        replay(&out, &run_dir);
    }
}

/// `nav_msgs/Odometry` as rosbags serialises it: our type hash is rosbags', our decoder reads
/// its CDR field by field, our encoder writes the same bytes, and rosbags reads ours back.
#[test]
fn odometry_is_the_cdr_and_type_hash_rosbags_has() {
    use hdf3d::ros2::msgs::Odometry;
    let v = peer(&["odometry"], 60);
    assert_eq!(
        v["hash"].as_str(),
        hdf3d::ros2::typehash::rihs01(hdf3d::ros2::ODOMETRY).as_deref()
    );
    let cdr: Vec<u8> = (0..v["cdr"].as_str().unwrap().len() / 2)
        .map(|i| u8::from_str_radix(&v["cdr"].as_str().unwrap()[2 * i..2 * i + 2], 16).unwrap())
        .collect();
    let odom = Odometry::decode(&cdr).unwrap();
    // The fixed message of ros2_peer.py's odometry_message.
    assert_eq!(
        odom.header.stamp.to_ns(),
        1_765_000_000 * 1_000_000_000 + 123
    );
    assert_eq!(
        (odom.header.frame_id.as_str(), odom.child_frame_id.as_str()),
        ("map", "base_link")
    );
    assert_eq!(odom.position, [1.5, -2.0, 0.0]);
    let (s, c) = 0.25f64.sin_cos();
    assert_eq!(odom.orientation, [0.0, 0.0, s, c]);
    assert_eq!(
        (odom.linear, odom.angular),
        ([0.4, 0.0, 0.0], [0.0, 0.0, 0.1])
    );
    for i in 0..36 {
        assert_eq!(odom.pose_covariance[i], i as f64 * 0.01);
        assert_eq!(odom.twist_covariance[i], i as f64 * -0.5);
    }
    let mut ours = Vec::new();
    odom.encode(&mut ours);
    assert_eq!(ours, cdr, "our CDR differs from rosbags'");
    // Ours, changed, read by rosbags.
    let mut moved = odom.clone();
    moved.position = [-7.25, 3.5, 0.125];
    moved.child_frame_id = "r1/base".into();
    moved.encode(&mut ours);
    let hex: String = ours.iter().map(|b| format!("{b:02x}")).collect();
    let back = peer(&["odometry", "--decode", &hex], 60);
    let d = &back["decoded"];
    assert_eq!(d["child_frame_id"], "r1/base");
    assert_eq!(d["pose"]["pose"]["position"]["x"], -7.25);
    assert_eq!(d["pose"]["pose"]["position"]["z"], 0.125);
    assert_eq!(d["twist"]["covariance"][35], 35.0 * -0.5);
    // A truncated payload is an error, never a panic.
    assert!(Odometry::decode(&cdr[..cdr.len() - 8]).is_err());
}
