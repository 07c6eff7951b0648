//! The live Foxglove view tested with an independent client: `hdf3d run --foxglove` on a
//! recorded scene, and tests/js/foxglove_client.js (npm `@foxglove/ws-protocol`'s
//! FoxgloveClient, protobufjs decoding with the schemas the server advertises, each message
//! checked against `@foxglove/schemas`) subscribing to every channel. Its SceneUpdates' cubes
//! must be the detections the same daemon published on Zenoh for the same frame (matched by
//! capture time), in the class colours; the image, its annotations, the calibration and the
//! transform must arrive too.

mod daemon_common;
mod viewers_common;

use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use hdf3d::detections::DetectionFrame;
use hdf3d::transport::client::FrameSubscriber;
use serde_json::Value;
use viewers_common::*;

fn num(v: &Value, path: &str) -> f64 {
    // protobufjs leaves zero-valued fields out.
    v.pointer(path).and_then(Value::as_f64).unwrap_or(0.0)
}

#[test]
fn a_foxglove_client_decodes_scene_updates_whose_cubes_are_the_detections() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("rec");
    daemon_common::write_recording(&data);
    let endpoint = daemon_common::ep(free_port());
    let fox = free_port();
    let mut daemon = spawn_quick_start(
        dir.path(),
        &data,
        &endpoint,
        &["--foxglove", &format!("127.0.0.1:{fox}")],
    );
    wait_status("r1/front", &endpoint);

    // What the daemon publishes on Zenoh, by capture time.
    let rt = tokio::runtime::Runtime::new().unwrap();
    let zenoh_frames: Arc<Mutex<HashMap<u64, DetectionFrame>>> = Arc::default();
    let session = rt.block_on(daemon_common::client(vec![endpoint.clone()]));
    let sub = rt
        .block_on(FrameSubscriber::declare(&session, "hdf3d/*/*/detections"))
        .unwrap();
    let collected = Arc::clone(&zenoh_frames);
    rt.spawn(async move {
        while let Some((_, bytes)) = sub.recv().await {
            let f = hdf3d::wire::decode_frame(&bytes).unwrap();
            collected.lock().unwrap().insert(f.capture_time_ns, f);
        }
    });

    let mut cmd = node();
    cmd.arg(format!("{ROOT}/tests/js/foxglove_client.js"))
        .args([&format!("ws://127.0.0.1:{fox}"), "8", "30"]);
    let (ok, out, err) = run_with_deadline(cmd, Duration::from_secs(45));
    assert!(ok, "foxglove client failed:\n{err}\n{out}");
    std::thread::sleep(Duration::from_millis(300));

    let lines: Vec<Value> = out
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let advertised: HashMap<&str, &str> = lines
        .iter()
        .filter_map(|l| Some((l["advertised"].as_str()?, l["schema"].as_str()?)))
        .collect();
    for (topic, schema) in [
        ("/r1/front/boxes", "foxglove.SceneUpdate"),
        ("/r1/front/image", "foxglove.CompressedImage"),
        ("/r1/front/annotations", "foxglove.ImageAnnotations"),
        ("/r1/front/calibration", "foxglove.CameraCalibration"),
        ("/tf", "foxglove.FrameTransform"),
    ] {
        assert_eq!(advertised.get(topic), Some(&schema), "{advertised:?}");
    }
    let messages = |schema: &str| -> Vec<&Value> {
        lines
            .iter()
            .filter(|l| l["schema"] == schema && l.get("message").is_some())
            .map(|l| &l["message"])
            .collect()
    };

    let zenoh_frames = zenoh_frames.lock().unwrap();
    let mut matched = 0;
    for update in messages("foxglove.SceneUpdate") {
        let Some(entities) = update["entities"].as_array() else {
            continue;
        };
        let e0 = &entities[0];
        let t = num(e0, "/timestamp/seconds") as u64 * 1_000_000_000
            + num(e0, "/timestamp/nanos") as u64;
        let Some(frame) = zenoh_frames.get(&t) else {
            continue;
        };
        matched += 1;
        assert_eq!(entities.len(), frame.detections.len());
        for (e, d) in entities.iter().zip(&frame.detections) {
            assert_eq!(e["frameId"], "r1/front");
            let cube = &e["cubes"][0];
            for (i, axis) in ["x", "y", "z"].iter().enumerate() {
                let pos = num(cube, &format!("/pose/position/{axis}"));
                let size = num(cube, &format!("/size/{axis}"));
                // Zenoh carries millimetres; Foxglove the unrounded metres.
                assert!(
                    (pos - d.pose.center_m[i]).abs() <= 6e-4,
                    "{pos} vs {:?}",
                    d.pose
                );
                assert!(
                    (size - d.pose.size_m[i]).abs() <= 6e-4,
                    "{size} vs {:?}",
                    d.pose
                );
            }
            let [r, g, b] = hdf3d::viz::class_color(d.class_id);
            let c = [
                num(cube, "/color/r"),
                num(cube, "/color/g"),
                num(cube, "/color/b"),
            ];
            assert_eq!(c.map(|v| (v * 255.0).round() as u8), [r, g, b]);
            let text = e["texts"][0]["text"].as_str().unwrap();
            let class = if d.class_id == 1 {
                "pallet"
            } else {
                "stillage"
            };
            assert!(text.starts_with(&format!("{class} 1.00 ")), "{text}");
        }
    }
    assert!(
        matched >= 3,
        "only {matched} SceneUpdates matched a Zenoh frame"
    );

    let image = messages("foxglove.CompressedImage")[0];
    assert_eq!(image["format"], "jpeg");
    assert_eq!(image["data"]["jpeg"], true);
    assert_eq!(image["frameId"], "r1/front");
    let cal = messages("foxglove.CameraCalibration")[0];
    assert_eq!(
        (cal["width"].as_u64(), cal["height"].as_u64()),
        (Some(64), Some(48))
    );
    assert_eq!(num(cal, "/K/0"), 60.0);
    assert_eq!(num(cal, "/K/2"), 32.0);
    let ann = messages("foxglove.ImageAnnotations")[0];
    assert_eq!(ann["points"].as_array().unwrap().len(), 2);
    let tf = messages("foxglove.FrameTransform")[0];
    assert_eq!(
        (tf["parentFrameId"].as_str(), tf["childFrameId"].as_str()),
        (Some("r1"), Some("r1/front"))
    );

    assert!(daemon.terminate().success());
}

/// The shipped layout shows the demo camera's topics, as the daemon names them, in the robot's
/// frame that the daemon's transform defines.
#[test]
fn the_shipped_layout_names_the_daemons_topics() {
    let text = std::fs::read_to_string(format!("{ROOT}/deploy/foxglove-layout.json")).unwrap();
    let v: Value = serde_json::from_str(&text).unwrap();
    let t = hdf3d::viz::Topics::new("robot-1", "front");
    let three_d = &v["configById"]["3D!hdf3d"];
    assert_eq!(three_d["topics"][&t.boxes]["visible"], true);
    assert_eq!(three_d["followTf"], "robot-1");
    let image = &v["configById"]["Image!hdf3d"]["imageMode"];
    assert_eq!(image["imageTopic"], t.image.as_str());
    assert_eq!(image["calibrationTopic"], t.calibration.as_str());
    assert_eq!(image["annotations"][&t.annotations]["visible"], true);
    let frame = hdf3d::detections::DetectionFrame {
        robot: "robot-1".into(),
        camera: "front".into(),
        ..Default::default()
    };
    let tf = hdf3d::viz::scene::camera_transform(&frame, 0);
    assert_eq!(tf.parent_frame_id, "robot-1");
    assert_eq!(v["layout"]["first"], "3D!hdf3d");
}
