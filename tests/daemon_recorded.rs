//! The daemon as configured, on a real recorded scene (written by the crate's recording writer,
//! see `daemon_common::write_recording`), with the `ground_truth` detector: a subscriber on
//! loopback decodes every frame of the scene with the expected detections, and the daemon ends
//! by itself when the (non-looping) scene does.

mod daemon_common;

use daemon_common::*;
use hdf3d::daemon::config::SourceConfig;

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn a_recorded_scene_is_published_frame_by_frame() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("rec");
    write_recording(&data);
    let port = free_port();

    // The subscriber listens first so that no frame is missed; the daemon connects to it.
    let listener = {
        let opts = hdf3d::transport::SessionOptions {
            config_file: None,
            listen: Some(vec![ep(port)]),
            connect: Some(vec![]),
        };
        within(
            "listener",
            hdf3d::transport::open(&opts, hdf3d::transport::session::Role::Daemon),
        )
        .await
        .unwrap()
    };
    let sub = within(
        "subscribe",
        listener.declare_subscriber("hdf3d/*/*/detections"),
    )
    .await
    .unwrap();
    let alive = within(
        "liveliness",
        listener.liveliness().declare_subscriber("hdf3d/**"),
    )
    .await
    .unwrap();

    let mut cfg = config(dir.path(), vec![], vec![ep(port)]);
    cfg.cameras[0].source = SourceConfig::Recorded {
        dataset: data,
        split: "test".into(),
        scene: None,
        rate_hz: 5.0,
        looping: false,
    };
    let daemon = tokio::spawn(hdf3d::daemon::run(cfg, std::future::pending()));
    // Frames start once the daemon's token is visible to us.
    within("token", alive.recv_async()).await.unwrap();

    let mut seqs = Vec::new();
    while seqs.len() < 3 {
        let f = frame_where(&sub, "a recorded frame", |_| true).await;
        assert_eq!(f.detections.len(), 2, "{f:?}");
        let pallet = &f.detections[0];
        assert_eq!(pallet.class_id, 1, "LOCO id of pallet");
        assert_eq!(pallet.pose.points, 400);
        assert!((pallet.pose.center_m[2] - 2.0).abs() <= 0.001);
        let stillage = &f.detections[1];
        assert_eq!(stillage.class_id, 4, "LOCO id of stillage");
        assert!((stillage.pose.center_m[2] - 3.0).abs() <= 0.001);
        seqs.push(f.seq);
    }
    assert_eq!(seqs, vec![0, 1, 2]);
    // The scene is over: the daemon undeclares and returns.
    within("daemon ends with its scene", daemon)
        .await
        .unwrap()
        .unwrap();
    within("close", listener.close()).await.unwrap();
}

#[tokio::test]
async fn a_missing_recording_refuses_to_start_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let mut cfg = config(dir.path(), vec![], vec![]);
    cfg.cameras[0].source = SourceConfig::Recorded {
        dataset: dir.path().join("nowhere"),
        split: "test".into(),
        scene: None,
        rate_hz: 5.0,
        looping: false,
    };
    let e = within("refusal", hdf3d::daemon::run(cfg, std::future::pending()))
        .await
        .unwrap_err()
        .to_string();
    assert!(e.contains("r1/front") && e.contains("nowhere"), "{e}");
}

/// The ONNX detector in the daemon: the known-output tiny YOLO model in `models/` (see
/// the detector tests for how it was made) on the committed `tests/data/bop_small` recording.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn the_onnx_detector_runs_on_its_named_thread() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = tempfile::tempdir().unwrap();
    let port = free_port();
    let mut cfg = config(dir.path(), vec![ep(port)], vec![]);
    cfg.cameras[0].detector = root.join("models/tiny-detect.onnx").display().to_string();
    cfg.cameras[0].source = SourceConfig::Recorded {
        dataset: root.join("tests/data/bop_small"),
        split: "test".into(),
        scene: None,
        rate_hz: 20.0,
        looping: true,
    };
    let mut daemon = tokio::spawn(hdf3d::daemon::run(cfg, std::future::pending()));
    let session = client(vec![ep(port)]).await;
    // Wait until the daemon answers (loading the model takes a moment); fail with its error if
    // it stopped.
    within("daemon up", async {
        loop {
            if daemon.is_finished() {
                panic!("daemon stopped: {:?}", (&mut daemon).await);
            }
            if hdf3d::cli::status::query(&session, "hdf3d/r1/front/status", None, 0.5)
                .await
                .is_ok()
            {
                break;
            }
        }
    })
    .await;
    let sub = within(
        "subscribe",
        session.declare_subscriber("hdf3d/r1/front/detections"),
    )
    .await
    .unwrap();
    let f = frame_where(&sub, "a frame from the model", |f| {
        !f.class_names.is_empty()
    })
    .await;
    assert_eq!(f.class_names, hdf3d::detector::LOCO_CLASSES);
    let status = within("status", async {
        loop {
            if let Ok(s) =
                hdf3d::cli::status::query(&session, "hdf3d/r1/front/status", None, 2.0).await
            {
                let v: serde_json::Value = serde_json::from_str(&s).unwrap();
                if v["frames_out"].as_u64().unwrap_or(0) >= 2 {
                    break v;
                }
            }
            tokio::time::sleep(std::time::Duration::from_millis(100)).await;
        }
    })
    .await;
    assert!(
        status["model"].as_str().unwrap().contains("tiny-detect"),
        "{status}"
    );
    assert!(status["last_error"].is_null(), "{status}");
    assert!(status["latency"]["detect"]["p50_us"].as_f64().unwrap() > 0.0);
    // The detector lives on the camera's named inference thread (Linux shows thread names).
    if let Ok(tasks) = std::fs::read_dir("/proc/self/task") {
        let names: Vec<String> = tasks
            .filter_map(|t| std::fs::read_to_string(t.ok()?.path().join("comm")).ok())
            .map(|n| n.trim().to_string())
            .collect();
        assert!(names.iter().any(|n| n == "infer r1/front"), "{names:?}");
        assert!(names.iter().any(|n| n == "source r1/front"), "{names:?}");
    }
    within("close", session.close()).await.unwrap();
    daemon.abort();
}

/// The daemon runs the standard Ultralytics dynamic-input export (YOLO11n with random weights,
/// scripts/models/export_yolo11n.py) without any size in its config: at 640, the default.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn the_daemon_runs_a_dynamic_input_export() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = tempfile::tempdir().unwrap();
    let port = free_port();
    let mut cfg = config(dir.path(), vec![ep(port)], vec![]);
    cfg.cameras[0].detector = root
        .join("models/yolo11n-random-dyn.onnx")
        .display()
        .to_string();
    cfg.cameras[0].settings = Default::default();
    cfg.cameras[0].source = SourceConfig::Recorded {
        dataset: root.join("tests/data/bop_small"),
        split: "test".into(),
        scene: None,
        rate_hz: 10.0,
        looping: true,
    };
    let mut daemon = tokio::spawn(hdf3d::daemon::run(cfg, std::future::pending()));
    let session = client(vec![ep(port)]).await;
    let status = within("frames from the dynamic model", async {
        loop {
            if daemon.is_finished() {
                panic!("daemon stopped: {:?}", (&mut daemon).await);
            }
            if let Ok(s) =
                hdf3d::cli::status::query(&session, "hdf3d/r1/front/status", None, 0.5).await
            {
                let v: serde_json::Value = serde_json::from_str(&s).unwrap();
                if v["frames_out"].as_u64().unwrap_or(0) >= 2 {
                    break v;
                }
            }
            tokio::time::sleep(std::time::Duration::from_millis(100)).await;
        }
    })
    .await;
    assert!(
        status["model"]
            .as_str()
            .unwrap()
            .contains("yolo11n-random-dyn"),
        "{status}"
    );
    assert!(status["last_error"].is_null(), "{status}");
    within("close", session.close()).await.unwrap();
    daemon.abort();
}
