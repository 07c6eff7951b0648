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
