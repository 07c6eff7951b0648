//! `hdf3d record --out FILE.mcap --images` against `hdf3d run --publish-images` on a recorded
//! scene, the file read back by an independent reader (Python `mcap` with
//! `mcap-protobuf-support`, tests/py/read_mcap.py): the Foxglove topics and schemas, the cubes at
//! the scene's known depths (the pallet's face at 2 m, the stillage's at 3 m) in the class
//! colours, JPEG images and the calibration.

mod daemon_common;
mod viewers_common;

use std::process::Command;
use std::time::Duration;

use serde_json::Value;
use viewers_common::*;

#[test]
fn a_recording_reads_back_with_the_foxglove_schemas() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("rec");
    daemon_common::write_recording(&data);
    let endpoint = daemon_common::ep(free_port());
    let mut daemon = spawn_quick_start(
        dir.path(),
        &data,
        &endpoint,
        &[
            "--publish-images",
            // The paper's boxes: their centres are the faces' known depths.
            "--pose",
            "paper",
        ],
    );
    wait_status("r1/front", &endpoint);

    let mcap = dir.path().join("run.mcap");
    let mut rec = Command::new(BIN);
    rec.args(["record", "--out", mcap.to_str().unwrap(), "--images"])
        .args(["--duration", "3", "--connect", &endpoint]);
    let (ok, out, err) = run_with_deadline(rec, Duration::from_secs(30));
    assert!(ok, "record failed: {err}");
    assert!(out.contains("of 1 cameras"), "{out}");
    assert!(daemon.terminate().success());

    let mut py = python();
    py.arg(format!("{ROOT}/tests/py/read_mcap.py")).arg(&mcap);
    let (ok, out, err) = run_with_deadline(py, Duration::from_secs(60));
    assert!(ok, "read_mcap.py failed: {err}");
    let v: Value = serde_json::from_str(&out).unwrap();

    for (topic, schema) in [
        ("/r1/front/boxes", "foxglove.SceneUpdate"),
        ("/r1/front/image", "foxglove.CompressedImage"),
        ("/r1/front/annotations", "foxglove.ImageAnnotations"),
        ("/r1/front/calibration", "foxglove.CameraCalibration"),
        ("/tf", "foxglove.FrameTransform"),
    ] {
        let t = &v["topics"][topic];
        assert_eq!(t["schema"], schema, "{topic}: {}", v["topics"]);
        assert_eq!(t["schema_encoding"], "protobuf");
        assert_eq!(t["message_encoding"], "protobuf");
        assert!(t["count"].as_u64().unwrap() > 0);
    }
    // 20 Hz for 3 s, and images at the default 5 Hz.
    let scenes = v["scenes"].as_array().unwrap();
    assert!(scenes.len() >= 20, "{} scenes", scenes.len());
    assert!(v["images"].as_array().unwrap().len() >= 5);
    for s in scenes {
        let entities = s["entities"].as_array().unwrap();
        assert_eq!(entities.len(), 2, "{s}");
        for e in entities {
            assert_eq!(e["frame_id"], "r1/front");
            // The log time is the capture time.
            assert_eq!(e["time_ns"], s["log_time"]);
            let cube = &e["cubes"][0];
            let z = cube["position"][2].as_f64().unwrap();
            let text = e["texts"][0].as_str().unwrap();
            let (class_id, depth) = if text.starts_with("pallet ") {
                (1, 2.0)
            } else {
                assert!(text.starts_with("stillage "), "{text}");
                (4, 3.0)
            };
            assert!((z - depth).abs() < 1e-6, "{text}: z {z}");
            let [r, g, b] = hdf3d::viz::class_color(class_id);
            let c: Vec<u8> = (0..3)
                .map(|i| (cube["color"][i].as_f64().unwrap() * 255.0).round() as u8)
                .collect();
            assert_eq!(c, [r, g, b], "{text}");
        }
    }
    for img in v["images"].as_array().unwrap() {
        assert_eq!(img["format"], "jpeg");
        assert_eq!(img["jpeg"], true);
        assert!(img["bytes"].as_u64().unwrap() > 100);
    }
    let cal = &v["calibrations"][0];
    assert_eq!(
        (cal["width"].as_u64(), cal["height"].as_u64()),
        (Some(64), Some(48))
    );
    assert_eq!(cal["K"][0], 60.0);
    assert_eq!(v["transforms"][0]["child"], "r1/front");
}
