//! The daemon over real Zenoh sessions on loopback (multicast scouting off, a unique port per
//! test, a timeout around every await): detections arriving and decoding, config get / set and
//! its persistence, status, liveliness, and a router restarted mid-run.

mod daemon_common;

use std::time::Duration;

use daemon_common::*;
use hdf3d::cli::status::query;
use zenoh::sample::SampleKind;

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn frames_arrive_with_the_expected_detections() {
    let dir = tempfile::tempdir().unwrap();
    let port = free_port();
    let daemon = spawn_daemon(
        config(dir.path(), vec![ep(port)], vec![]),
        vec![memory_source(20.0, true)],
    );
    let session = client(vec![ep(port)]).await;
    ready(&session).await;
    let sub = within(
        "subscribe",
        session.declare_subscriber("hdf3d/*/*/detections"),
    )
    .await
    .unwrap();
    let f = frame_where(&sub, "a frame with its class table", |f| {
        !f.class_names.is_empty()
    })
    .await;
    assert_eq!((f.robot.as_str(), f.camera.as_str()), ("r1", "front"));
    assert_eq!(f.class_names[1], "pallet");
    assert_eq!(f.detections.len(), 2, "{f:?}");
    let pallet = &f.detections[0];
    assert_eq!(f.class_names[pallet.class_id as usize], "pallet");
    assert_eq!(pallet.score, 1.0);
    // Only the 400 pallet pixels at 2 m are kept, not the background at 4 m in its box.
    assert_eq!(pallet.pose.points, 400);
    assert!((pallet.pose.center_m[2] - 2.0).abs() <= 0.001);
    // Columns 20..=39 at 2 m with fx = 60, cx = 32: x from -0.4 to 0.2333 m.
    assert!(
        (pallet.pose.size_m[0] - 0.633).abs() <= 0.002,
        "{:?}",
        pallet.pose
    );
    let stillage = &f.detections[1];
    assert_eq!(f.class_names[stillage.class_id as usize], "stillage");
    assert_eq!(stillage.pose.points, 100);
    assert!((stillage.pose.center_m[2] - 3.0).abs() <= 0.001);
    assert!(f.publish_time_ns >= f.capture_time_ns);
    // Sequence numbers rise.
    let g = frame_where(&sub, "a later frame", |g| g.seq > f.seq).await;
    assert_eq!(g.detections.len(), 2);
    within("close", session.close()).await.unwrap();
    daemon.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn config_get_set_refuse_and_survive_a_restart() {
    let dir = tempfile::tempdir().unwrap();
    let port = free_port();
    let cfg = config(dir.path(), vec![ep(port)], vec![]);
    let daemon = spawn_daemon(cfg.clone(), vec![memory_source(20.0, true)]);
    let session = client(vec![ep(port)]).await;
    ready(&session).await;
    let key = "hdf3d/r1/front/config";

    let get = |s: &zenoh::Session| {
        let s = s.clone();
        async move {
            let text = within("config get", query(&s, key, None, 5.0))
                .await
                .unwrap();
            serde_json::from_str::<serde_json::Value>(&text).unwrap()
        }
    };
    let before = get(&session).await;
    assert_eq!(before["default"]["resolution"], 10.0);
    assert!(before["classes"].as_object().unwrap().is_empty());

    let change =
        hdf3d::daemon::config::change_from_pairs(&["classes.pallet.resolution=1", "pose=oriented"])
            .unwrap();
    let reply = within(
        "config set",
        query(&session, key, Some(change.to_string()), 5.0),
    )
    .await
    .unwrap();
    let after: serde_json::Value = serde_json::from_str(&reply).unwrap();
    assert_eq!(after["classes"]["pallet"]["resolution"], 1.0);
    assert_eq!(after["pose"], "oriented");
    assert_eq!(get(&session).await, after);

    // Invalid: refused naming the field, nothing changed (not even the valid half).
    let bad = r#"{"min_score": 0.5, "classes": {"pallet": {"resolution": -3}}}"#;
    let err = within("bad set", query(&session, key, Some(bad.into()), 5.0))
        .await
        .unwrap_err()
        .to_string();
    assert!(err.contains("classes.pallet.resolution"), "{err}");
    let err = within(
        "unknown key",
        query(&session, key, Some(r#"{"colour": 1}"#.into()), 5.0),
    )
    .await
    .unwrap_err()
    .to_string();
    assert!(err.contains("colour"), "{err}");
    assert_eq!(get(&session).await, after);

    within("close", session.close()).await.unwrap();
    daemon.stop().await;

    // A new daemon on the same state file starts with the change.
    let daemon = spawn_daemon(cfg, vec![memory_source(20.0, true)]);
    let session = client(vec![ep(port)]).await;
    ready(&session).await;
    let restarted = within("get after restart", async {
        loop {
            match query(&session, key, None, 2.0).await {
                Ok(t) => break serde_json::from_str::<serde_json::Value>(&t).unwrap(),
                Err(_) => tokio::time::sleep(Duration::from_millis(100)).await,
            }
        }
    })
    .await;
    assert_eq!(restarted, after);
    within("close", session.close()).await.unwrap();
    daemon.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn a_change_applies_from_the_next_frame() {
    let dir = tempfile::tempdir().unwrap();
    let port = free_port();
    let daemon = spawn_daemon(
        config(dir.path(), vec![ep(port)], vec![]),
        vec![memory_source(20.0, true)],
    );
    let session = client(vec![ep(port)]).await;
    ready(&session).await;
    let sub = within(
        "subscribe",
        session.declare_subscriber("hdf3d/r1/front/detections"),
    )
    .await
    .unwrap();
    frame_where(&sub, "two detections", |f| f.detections.len() == 2).await;
    // Below the stillage's 100 points, above nothing else: only the pallet survives.
    within(
        "set",
        query(
            &session,
            "hdf3d/r1/front/config",
            Some(r#"{"min_points": 200}"#.into()),
            5.0,
        ),
    )
    .await
    .unwrap();
    let f = frame_where(&sub, "one detection", |f| f.detections.len() == 1).await;
    assert_eq!(f.detections[0].pose.points, 400);
    within("close", session.close()).await.unwrap();
    daemon.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn status_reports_counts_latency_and_model() {
    let dir = tempfile::tempdir().unwrap();
    let port = free_port();
    let daemon = spawn_daemon(
        config(dir.path(), vec![ep(port)], vec![]),
        vec![memory_source(50.0, true)],
    );
    let session = client(vec![ep(port)]).await;
    ready(&session).await;
    let status = within("status with frames", async {
        loop {
            if let Ok(t) = query(&session, "hdf3d/r1/front/status", None, 2.0).await {
                let v: serde_json::Value = serde_json::from_str(&t).unwrap();
                if v["frames_out"].as_u64().unwrap_or(0) >= 5 {
                    break v;
                }
            }
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    })
    .await;
    assert_eq!(status["model"], "ground_truth");
    assert_eq!(status["state"], "running");
    assert!(status["frames_in"].as_u64().unwrap() >= status["frames_out"].as_u64().unwrap());
    assert!(status["fps"].as_f64().unwrap() > 0.0);
    assert!(status["uptime_s"].as_f64().unwrap() > 0.0);
    for stage in ["detect", "filter", "pose", "publish", "total"] {
        let p = &status["latency"][stage];
        assert!(
            p["p50_us"].as_f64().unwrap() <= p["p99_us"].as_f64().unwrap(),
            "{stage}: {p}"
        );
    }
    assert!(status["last_error"].is_null(), "{status}");
    assert!(status.get("frames_dropped").is_some());
    within("close", session.close()).await.unwrap();
    daemon.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn liveliness_appears_and_disappears() {
    let dir = tempfile::tempdir().unwrap();
    let port = free_port();
    // The watcher listens; the daemon connects to it.
    let watcher = {
        let opts = hdf3d::transport::SessionOptions {
            config_file: None,
            listen: Some(vec![ep(port)]),
            connect: Some(vec![]),
        };
        within(
            "watcher",
            hdf3d::transport::open(&opts, hdf3d::transport::session::Role::Daemon),
        )
        .await
        .unwrap()
    };
    let sub = within(
        "liveliness sub",
        watcher.liveliness().declare_subscriber("hdf3d/*/*"),
    )
    .await
    .unwrap();
    let daemon = spawn_daemon(
        config(dir.path(), vec![], vec![ep(port)]),
        vec![memory_source(20.0, true)],
    );
    let s = within("token appears", sub.recv_async()).await.unwrap();
    assert_eq!(s.kind(), SampleKind::Put);
    assert_eq!(s.key_expr().as_str(), "hdf3d/r1/front");
    daemon.stop().await;
    let s = within("token disappears", sub.recv_async()).await.unwrap();
    assert_eq!(s.kind(), SampleKind::Delete);
    assert_eq!(s.key_expr().as_str(), "hdf3d/r1/front");

    // A source that ends takes its token away while the daemon finishes by itself.
    let finite = spawn_daemon(
        config(dir.path(), vec![], vec![ep(port)]),
        vec![memory_source(20.0, false)],
    );
    let s = within("token of a short run", sub.recv_async())
        .await
        .unwrap();
    assert_eq!(s.kind(), SampleKind::Put);
    let s = within("token at the end of the source", sub.recv_async())
        .await
        .unwrap();
    assert_eq!(s.kind(), SampleKind::Delete);
    within("daemon ends by itself", finite.task)
        .await
        .unwrap()
        .unwrap();
    within("close", watcher.close()).await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn publishing_resumes_after_the_router_restarts() {
    let dir = tempfile::tempdir().unwrap();
    let port = free_port();
    let r = router(port).await;
    // A fleet set-up: the daemon is a client of the router, given by a zenoh config file, and so
    // is the subscriber: every frame goes through the router.
    let zenoh_file = dir.path().join("client.json5");
    std::fs::write(
        &zenoh_file,
        format!(
            r#"{{ mode: "client", connect: {{ endpoints: ["{}"] }}, scouting: {{ multicast: {{ enabled: false }} }} }}"#,
            ep(port)
        ),
    )
    .unwrap();
    let mut cfg = config(dir.path(), vec![], vec![]);
    cfg.zenoh = hdf3d::transport::SessionOptions {
        config_file: Some(zenoh_file),
        listen: None,
        connect: None,
    };
    let daemon = spawn_daemon(cfg, vec![memory_source(20.0, true)]);
    let session = client_of_router(port).await;
    ready(&session).await;
    let sub = within(
        "subscribe",
        session.declare_subscriber("hdf3d/r1/front/detections"),
    )
    .await
    .unwrap();
    let before = frame_where(&sub, "a frame through the router", |_| true).await;

    within("router close", r.close()).await.unwrap();
    drop(r);
    tokio::time::sleep(Duration::from_millis(500)).await;
    // Drain what was in flight when the router went.
    while sub.try_recv().ok().flatten().is_some() {}
    let r = router(port).await;
    let after = frame_where(&sub, "a frame after the router restart", |f| {
        f.seq > before.seq + 5
    })
    .await;
    assert_eq!(after.detections.len(), 2);

    // The daemon kept running and counted its frames throughout.
    let status = within(
        "status",
        query(&session, "hdf3d/r1/front/status", None, 5.0),
    )
    .await
    .unwrap();
    let v: serde_json::Value = serde_json::from_str(&status).unwrap();
    assert!(v["frames_in"].as_u64().unwrap() > after.seq.saturating_sub(1));
    within("close", session.close()).await.unwrap();
    daemon.stop().await;
    within("router close", r.close()).await.unwrap();
}

/// A source far faster than the pipeline (a 640x480 frame whose one box covers it, offered at
/// 1000 Hz): frames waiting are replaced by newer ones, never queued, and every frame is
/// accounted for as published, dropped or in flight.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn a_slow_pipeline_drops_old_frames_and_counts_them() {
    use hdf3d::frame::{CameraFrame, GroundTruthBox};
    use hdf3d::image::{DepthImage, PixelBox};
    let (w, h) = (640, 480);
    let raw = (0..w * h).map(|i| 2000 + (i % 97) as u16 * 10).collect();
    let depth = DepthImage::from_raw_u16(w, h, raw, 1.0).unwrap();
    let big = CameraFrame {
        depth,
        intrinsics: test_frame().intrinsics,
        ground_truth: Some(vec![GroundTruthBox {
            gt_idx: 0,
            class_name: "pallet".into(),
            bbox: PixelBox {
                x1: 0,
                y1: 0,
                x2: w - 1,
                y2: h - 1,
            },
        }]),
        ..Default::default()
    };
    let dir = tempfile::tempdir().unwrap();
    let port = free_port();
    let source = Box::new(hdf3d::source::MemorySource::new(
        vec![big],
        None,
        1000.0,
        true,
    ));
    let daemon = spawn_daemon(config(dir.path(), vec![ep(port)], vec![]), vec![source]);
    let session = client(vec![ep(port)]).await;
    ready(&session).await;
    let status = within("drops", async {
        loop {
            if let Ok(t) = query(&session, "hdf3d/r1/front/status", None, 2.0).await {
                let v: serde_json::Value = serde_json::from_str(&t).unwrap();
                if v["frames_dropped"].as_u64().unwrap_or(0) >= 3
                    && v["frames_out"].as_u64().unwrap_or(0) >= 2
                {
                    break v;
                }
            }
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    })
    .await;
    let n = |k: &str| status[k].as_u64().unwrap();
    let accounted = n("frames_out") + n("frames_dropped") + n("frame_errors");
    // At most one frame in the slot and one in inference are not yet accounted for (the counters
    // are read at slightly different moments, hence the slack of one more).
    assert!(
        n("frames_in") >= accounted && n("frames_in") <= accounted + 3,
        "{status}"
    );
    within("close", session.close()).await.unwrap();
    daemon.stop().await;
}

/// The state file is owned by one daemon: a second one given the same file refuses to start
/// instead of rewriting the first's acknowledged changes from its own memory.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn a_second_daemon_on_the_same_state_file_refuses_to_start() {
    let dir = tempfile::tempdir().unwrap();
    let (port_a, port_b) = (free_port(), free_port());
    let first = spawn_daemon(
        config(dir.path(), vec![ep(port_a)], vec![]),
        vec![memory_source(20.0, true)],
    );
    let session = client(vec![ep(port_a)]).await;
    ready(&session).await;
    let mut cfg = config(dir.path(), vec![ep(port_b)], vec![]);
    cfg.cameras[0].camera = "rear".into();
    let second = spawn_daemon(cfg, vec![memory_source(20.0, true)]);
    let e = within("the second daemon refuses", second.task)
        .await
        .unwrap()
        .unwrap_err();
    assert!(
        matches!(
            &e,
            hdf3d::daemon::DaemonError::State(hdf3d::daemon::state::StateError::Locked { .. })
        ),
        "{e:?}"
    );
    assert!(e.to_string().contains("state.json"), "{e}");
    within("close", session.close()).await.unwrap();
    first.stop().await;
}

/// One owner per camera: a second daemon on the same network given the same robot/camera
/// refuses to start (it would publish a second stream on the same key and answer half of the
/// config queries); the same daemon with another camera name starts.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn a_second_daemon_for_the_same_camera_refuses_to_start() {
    let (dir_a, dir_b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let (port_a, port_b) = (free_port(), free_port());
    let first = spawn_daemon(
        config(dir_a.path(), vec![ep(port_a)], vec![]),
        vec![memory_source(20.0, true)],
    );
    let session = client(vec![ep(port_a)]).await;
    ready(&session).await;

    // Its own state file and port, connected to the first: only the camera is the same.
    let second = spawn_daemon(
        config(dir_b.path(), vec![ep(port_b)], vec![ep(port_a)]),
        vec![memory_source(20.0, true)],
    );
    let result = within("the second daemon refuses", second.task)
        .await
        .unwrap();
    let e = result.unwrap_err();
    assert!(
        matches!(&e, hdf3d::daemon::DaemonError::Owner(hdf3d::transport::owner::OwnerError::Taken { key }) if key == "hdf3d/r1/front"),
        "{e:?}"
    );
    assert!(e.to_string().contains("hdf3d/r1/front"), "{e}");

    // The first still answers and publishes alone.
    ready(&session).await;
    let mut other = config(dir_b.path(), vec![ep(port_b)], vec![ep(port_a)]);
    other.cameras[0].camera = "rear".into();
    let third = spawn_daemon(other, vec![memory_source(20.0, true)]);
    ready_camera(&session, "hdf3d/r1/rear/status").await;
    third.stop().await;
    within("close", session.close()).await.unwrap();
    first.stop().await;
}
