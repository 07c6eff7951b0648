//! The daemon's frames over real Zenoh sessions on loopback (multicast scouting off, a unique
//! port per test, a timeout around every await): one robot's two cameras on the same frames,
//! one publishing in the camera frame and one asking for the map. Before the robot's pose
//! arrives the second publishes in its base (and says so); with `hdf3d.v1.RobotPose` messages
//! on `<prefix>/<robot>/pose` (or `nav_msgs/Odometry`, or `/tf` through `odom`, from an
//! independent rmw_zenoh peer, tests/py/ros2_peer.py) it publishes in the map, and every box is
//! the first camera's moved through the mounting and the pose; a remote mounting change moves
//! them, a bad one is refused. A robot that tracks `per_robot` gives an object its two cameras
//! see one track id on both.

mod daemon_common;
mod viewers_common;

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use daemon_common::*;
use hdf3d::cli::status::query;
use hdf3d::daemon::config::{
    CoordinateFrame, DaemonConfig, PoseSourceConfig, RobotConfig, Settings,
};
use hdf3d::detections::DetectionFrame;
use hdf3d::geometry::{Mounting, Rigid};
use hdf3d::pose::RobotPose;

/// The robot's pose in the tests: at (10, 5), turned 90 degrees left.
const POSE_XY: [f64; 2] = [10.0, 5.0];

fn map_from_base() -> Rigid {
    Rigid::from_rpy(
        [0.0, 0.0, std::f64::consts::FRAC_PI_2],
        [POSE_XY[0], POSE_XY[1], 0.0],
    )
}

fn mounting() -> Mounting {
    Mounting {
        translation_m: [0.5, 0.0, 1.2],
        rpy_deg: [0.0, 10.0, 0.0],
    }
}

/// Cameras `front` (camera frame) and `front_map` (map) of robot `r1` with `pose`.
fn two_cameras(dir: &std::path::Path, port: u16, pose: PoseSourceConfig) -> DaemonConfig {
    let mut cfg = config(dir, vec![ep(port)], vec![]);
    cfg.cameras[0].settings.mounting = mounting();
    let mut map = cfg.cameras[0].clone();
    map.camera = "front_map".into();
    map.output_frame = CoordinateFrame::Map;
    cfg.cameras.push(map);
    cfg.robots = vec![RobotConfig {
        robot: "r1".into(),
        base_frame_id: Some("r1/base_link".into()),
        map_frame_id: "map".into(),
        pose: Some(pose),
        tracks: Default::default(),
    }];
    cfg
}

fn close(a: [f64; 3], b: [f64; 3], tol: f64) -> bool {
    a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol)
}

/// The camera-frame detections of `front`, and a `front_map` frame satisfying `pred`.
async fn camera_and_other(
    sub: &zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
    what: &str,
    pred: impl Fn(&DetectionFrame) -> bool,
) -> (DetectionFrame, DetectionFrame) {
    let cam = frame_where(sub, "a camera-frame frame", |f| {
        f.camera == "front" && f.detections.len() == 2
    })
    .await;
    let other = frame_where(sub, what, |f| {
        f.camera == "front_map" && f.detections.len() == 2 && pred(f)
    })
    .await;
    (cam, other)
}

/// Every box of `other` is `cam`'s moved by `t` (quantised to millimetres on the wire), yawed
/// about +Z as the camera box's length axis is.
fn check_moved(cam: &DetectionFrame, other: &DetectionFrame, t: &Rigid) {
    assert_eq!(cam.frame, CoordinateFrame::Camera);
    for (c, o) in cam.detections.iter().zip(&other.detections) {
        assert_eq!(c.class_id, o.class_id);
        let want = t.apply(c.pose.center_m);
        assert!(
            close(o.pose.center_m, want, 0.003),
            "{:?} vs {want:?}",
            o.pose.center_m
        );
        let ax = t.rotate(c.pose.length_axis());
        let yaw = ax[1].atan2(ax[0]);
        assert!(
            (o.pose.yaw_rad - yaw).abs() < 0.003,
            "{} vs {yaw}",
            o.pose.yaw_rad
        );
        assert_eq!(o.pose.up, [0.0, 0.0, 1.0]);
        assert_eq!(o.pose.size_m, c.pose.size_m);
    }
}

async fn status_of(session: &zenoh::Session, camera: &str) -> serde_json::Value {
    let text = within(
        "status",
        query(session, &format!("hdf3d/r1/{camera}/status"), None, 5.0),
    )
    .await
    .unwrap();
    serde_json::from_str(&text).unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn detections_come_out_in_the_base_then_in_the_map_with_zenoh_poses() {
    let dir = tempfile::tempdir().unwrap();
    let port = free_port();
    let cfg = two_cameras(
        dir.path(),
        port,
        PoseSourceConfig::Zenoh { max_age_ms: 300.0 },
    );
    let daemon = spawn_daemon(
        cfg,
        vec![memory_source(20.0, true), memory_source(20.0, true)],
    );
    let session = client(vec![ep(port)]).await;
    ready_camera(&session, "hdf3d/r1/front_map/status").await;
    let sub = within(
        "subscribe",
        session.declare_subscriber("hdf3d/r1/*/detections"),
    )
    .await
    .unwrap();
    let base_from_camera = mounting().base_from_optical();

    // No pose yet: the map asked for is the base, and the frame says so.
    let (cam, base) = camera_and_other(&sub, "a base-frame frame", |_| true).await;
    assert_eq!(base.frame, CoordinateFrame::Base);
    assert_eq!(base.frame_id, "r1/base_link");
    check_moved(&cam, &base, &base_from_camera);
    // Paper mode's boxes lie across the view: along the base's -Y.
    assert!((base.detections[0].pose.yaw_rad + std::f64::consts::FRAC_PI_2).abs() < 0.003);
    let track = base.detections[0].track.unwrap();
    assert!(!track.in_world, "{track:?}");
    let s = status_of(&session, "front_map").await;
    assert!(s["frames_without_pose"].as_u64().unwrap() > 0, "{s}");
    assert_eq!(s["pose_source"], "zenoh hdf3d/r1/pose");

    // The robot's localisation publishes its pose, stamped now, at 50 Hz.
    let publishing = Arc::new(AtomicBool::new(true));
    let publisher = {
        let (session, publishing) = (session.clone(), Arc::clone(&publishing));
        tokio::spawn(async move {
            let mut buf = Vec::new();
            while publishing.load(Ordering::Relaxed) {
                let t = map_from_base();
                let pose =
                    RobotPose::new(hdf3d::source::unix_now_ns(), t.t_m, t.quaternion()).unwrap();
                hdf3d::wire::encode_pose(&pose, "map", "r1/base_link", &mut buf);
                session
                    .put("hdf3d/r1/pose", buf.clone())
                    .encoding(zenoh::bytes::Encoding::APPLICATION_PROTOBUF)
                    .await
                    .unwrap();
                // A malformed one now and then is refused and counted, not fatal.
                session
                    .put("hdf3d/r1/pose", vec![0xff, 0x01])
                    .await
                    .unwrap();
                tokio::time::sleep(Duration::from_millis(20)).await;
            }
        })
    };
    let (cam, map) = camera_and_other(&sub, "a map-frame frame", |f| {
        f.frame == CoordinateFrame::Map
    })
    .await;
    assert_eq!(map.frame_id, "map");
    let map_from_camera = map_from_base().compose(&base_from_camera);
    check_moved(&cam, &map, &map_from_camera);
    // Turned 90 degrees left, the robot sees the boxes' length along the map's X.
    assert!(map.detections[0].pose.yaw_rad.abs() < 0.003);
    // Tracked in the map now (tracks begin anew there).
    let tracked = frame_where(&sub, "a map frame tracked in the map", |f| {
        f.camera == "front_map"
            && f.frame == CoordinateFrame::Map
            && f.detections
                .iter()
                .all(|d| d.track.is_some_and(|t| t.in_world))
    })
    .await;
    // A standing robot's standing boxes stand still in the map.
    for d in &tracked.detections {
        let v = d.track.unwrap().velocity_mps;
        assert!(v.iter().all(|c| c.abs() < 0.2), "{v:?}");
    }
    let s = status_of(&session, "front_map").await;
    assert!(s["poses_received"].as_u64().unwrap() > 0, "{s}");
    assert!(s["poses_refused"].as_u64().unwrap() > 0, "{s}");

    // The mounting changes remotely: the camera 0.3 m higher lifts every box in the map.
    let key = "hdf3d/r1/front_map/config";
    let change =
        hdf3d::daemon::config::change_from_pairs(&["mounting.translation_m=[0.5,0,1.5]"]).unwrap();
    let reply = within("set", query(&session, key, Some(change.to_string()), 5.0))
        .await
        .unwrap();
    let after: serde_json::Value = serde_json::from_str(&reply).unwrap();
    assert_eq!(
        after["mounting"]["translation_m"],
        serde_json::json!([0.5, 0.0, 1.5])
    );
    let higher = Mounting {
        translation_m: [0.5, 0.0, 1.5],
        ..mounting()
    };
    let (cam, map) = camera_and_other(&sub, "a frame with the new mounting", |f| {
        f.frame == CoordinateFrame::Map
            && (f.detections[0].pose.center_m[2] - map.detections[0].pose.center_m[2] - 0.3).abs()
                < 0.003
    })
    .await;
    check_moved(
        &cam,
        &map,
        &map_from_base().compose(&higher.base_from_optical()),
    );
    // A bad change is refused naming the field, the running config untouched.
    for (bad, field) in [
        (
            r#"{"mounting": {"rpy_deg": [0, 90, 0]}}"#,
            "mounting.rpy_deg",
        ),
        (r#"{"floor": {"height_m": 1.0}}"#, "floor.height_m"),
    ] {
        let e = within("bad set", query(&session, key, Some(bad.into()), 5.0))
            .await
            .unwrap_err()
            .to_string();
        assert!(e.contains(field), "{e}");
    }
    let now = within("get", query(&session, key, None, 5.0))
        .await
        .unwrap();
    let now: Settings = serde_json::from_str(&now).unwrap();
    assert_eq!(now.mounting, higher);
    assert_eq!(now.output_frame, Some(CoordinateFrame::Map));

    // The output frame changes remotely: `front` (the config file's camera frame, which its
    // settings now say) publishes in its robot's base from the next frame; a frame that is not
    // one is refused naming the field.
    let front = "hdf3d/r1/front/config";
    let before = within("get front", query(&session, front, None, 5.0))
        .await
        .unwrap();
    let before: serde_json::Value = serde_json::from_str(&before).unwrap();
    assert_eq!(before["output_frame"], "camera");
    let change = hdf3d::daemon::config::change_from_pairs(&["output_frame=base"]).unwrap();
    let reply = within(
        "set output frame",
        query(&session, front, Some(change.to_string()), 5.0),
    )
    .await
    .unwrap();
    let after: serde_json::Value = serde_json::from_str(&reply).unwrap();
    assert_eq!(after["output_frame"], "base");
    frame_where(&sub, "a base frame from front", |f| {
        f.camera == "front" && f.frame == CoordinateFrame::Base && f.frame_id == "r1/base_link"
    })
    .await;
    let e = within(
        "bad output frame",
        query(
            &session,
            front,
            Some(r#"{"output_frame": "world"}"#.into()),
            5.0,
        ),
    )
    .await
    .unwrap_err()
    .to_string();
    assert!(e.contains("output_frame"), "{e}");

    // The poses stop: once they are stale the frames fall back to the base.
    publishing.store(false, Ordering::Relaxed);
    within("publisher", publisher).await.unwrap();
    frame_where(&sub, "a base frame again", |f| {
        f.camera == "front_map" && f.frame == CoordinateFrame::Base
    })
    .await;
    within("close", session.close()).await.unwrap();
    daemon.stop().await;
}

/// The robot's pose from `pose`, fed by tests/py/ros2_peer.py `peer_args` (an rmw_zenoh peer
/// publishing as rmw_zenoh_cpp would, stamped now, the base at (10, 5) turned 90 degrees left):
/// the map camera's boxes are the first camera's moved through the mounting and that pose, and
/// its status names the source `source` and counts at most `max_refused` refused poses.
async fn pose_from_a_ros2_peer(
    pose: PoseSourceConfig,
    peer_args: &[&str],
    source: &str,
    max_refused: u64,
) {
    let dir = tempfile::tempdir().unwrap();
    let port = free_port();
    let cfg = two_cameras(dir.path(), port, pose);
    let daemon = spawn_daemon(
        cfg,
        vec![memory_source(20.0, true), memory_source(20.0, true)],
    );
    let session = client(vec![ep(port)]).await;
    ready_camera(&session, "hdf3d/r1/front_map/status").await;
    let sub = within(
        "subscribe",
        session.declare_subscriber("hdf3d/r1/*/detections"),
    )
    .await
    .unwrap();
    let endpoint = ep(port);
    let args: Vec<String> = peer_args.iter().map(|a| a.to_string()).collect();
    let peer = tokio::task::spawn_blocking(move || {
        let mut py = viewers_common::python();
        py.arg(format!("{}/tests/py/ros2_peer.py", viewers_common::ROOT))
            .args(&args)
            .args(["--connect", &endpoint])
            .args(["--seconds", "6", "--x", "10", "--y", "5", "--yaw"])
            .arg(std::f64::consts::FRAC_PI_2.to_string());
        viewers_common::run_with_deadline(py, Duration::from_secs(60))
    });
    let (cam, map) = camera_and_other(&sub, "a map-frame frame", |f| {
        f.frame == CoordinateFrame::Map
    })
    .await;
    assert_eq!(map.frame_id, "map");
    check_moved(
        &cam,
        &map,
        &map_from_base().compose(&mounting().base_from_optical()),
    );
    let s = status_of(&session, "front_map").await;
    assert_eq!(s["pose_source"], source);
    assert!(s["poses_received"].as_u64().unwrap() > 0, "{s}");
    assert!(s["poses_refused"].as_u64().unwrap() <= max_refused, "{s}");
    let (ok, out, err) = peer.await.unwrap();
    assert!(ok, "{peer_args:?} failed: {err}\n{out}");
    within("close", session.close()).await.unwrap();
    daemon.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn odometry_from_an_rmw_zenoh_peer_puts_the_detections_in_the_map() {
    pose_from_a_ros2_peer(
        PoseSourceConfig::Odometry {
            topic: "/r1/odom".into(),
            max_age_ms: 300.0,
        },
        &["publish-odom", "--topic", "/r1/odom"],
        "odometry /r1/odom",
        0,
    )
    .await;
}

/// map -> r1/odom at 10 Hz, stamped ahead, and r1/odom -> r1/base_link at 50 Hz on /tf: the
/// odometry received before the first map -> odom (at most 4 messages) has no chain to the map.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn tf_from_an_rmw_zenoh_peer_puts_the_detections_in_the_map_through_odom() {
    pose_from_a_ros2_peer(
        PoseSourceConfig::Tf {
            topic: "/tf".into(),
            max_age_ms: 300.0,
        },
        &["publish-tf", "--base", "r1/base_link", "--odom", "r1/odom"],
        "tf /tf (map -> r1/base_link)",
        4,
    )
    .await;
}

/// The class -> track id of a `camera` frame whose two detections are confirmed tracks.
async fn ids_of(
    sub: &zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
    camera: &str,
) -> Vec<(u32, u32)> {
    let f = frame_where(sub, &format!("{camera}'s confirmed tracks"), |f| {
        f.camera == camera
            && f.detections.len() == 2
            && f.detections
                .iter()
                .all(|d| d.track.is_some_and(|t| t.confirmed))
    })
    .await;
    let mut ids: Vec<(u32, u32)> = f
        .detections
        .iter()
        .map(|d| (d.class_id, d.track.unwrap().id))
        .collect();
    ids.sort_unstable();
    ids
}

/// Robot `r1`'s cameras `front` and `back` on the same view (one mounting, no pose), `back`'s
/// detector listing the two objects the other way round, its tracks `per_camera` or
/// `per_robot`; the two cameras' class -> track id.
async fn two_cameras_ids(tracks: &str) -> (Vec<(u32, u32)>, Vec<(u32, u32)>) {
    let dir = tempfile::tempdir().unwrap();
    let port = free_port();
    let mut cfg = config(dir.path(), vec![ep(port)], vec![]);
    let mut back = cfg.cameras[0].clone();
    back.camera = "back".into();
    cfg.cameras.push(back);
    cfg.robots = vec![RobotConfig {
        robot: "r1".into(),
        base_frame_id: None,
        map_frame_id: "map".into(),
        pose: None,
        tracks: serde_json::from_value(serde_json::json!(tracks)).unwrap(),
    }];
    let mut reversed = test_frame();
    reversed.ground_truth.as_mut().unwrap().reverse();
    let back_source = Box::new(hdf3d::source::MemorySource::new(
        vec![reversed],
        None,
        20.0,
        true,
    ));
    let daemon = spawn_daemon(cfg, vec![memory_source(20.0, true), back_source]);
    let session = client(vec![ep(port)]).await;
    ready_camera(&session, "hdf3d/r1/back/status").await;
    let sub = within(
        "subscribe",
        session.declare_subscriber("hdf3d/r1/*/detections"),
    )
    .await
    .unwrap();
    let front = ids_of(&sub, "front").await;
    let back = ids_of(&sub, "back").await;
    // Tracks are stable: a later frame of each says the same.
    assert_eq!(ids_of(&sub, "front").await, front);
    assert_eq!(ids_of(&sub, "back").await, back);
    drop(sub);
    session.close().await.unwrap();
    daemon.stop().await;
    (front, back)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn a_robot_tracking_per_robot_gives_what_two_cameras_see_one_id() {
    let (front, back) = two_cameras_ids("per_robot").await;
    assert_eq!(
        front, back,
        "one track per object across the robot's cameras"
    );
    assert_ne!(front[0].1, front[1].1);
    // Per camera each camera numbers its own, in the order it first saw them.
    let (front, back) = two_cameras_ids("per_camera").await;
    assert_eq!(front.iter().map(|p| p.1).collect::<Vec<_>>(), [1, 2]);
    assert_eq!(back.iter().map(|p| p.1).collect::<Vec<_>>(), [2, 1]);
}
