//! The files in `deploy/` are what the daemon and zenoh accept, and the access-control example
//! does what it says, on loopback: an in-process router with `deploy/acl.json5` and
//! user-password authentication (dictionary written by this test); the daemon logs in as
//! `robot-1`, a dashboard reads detections and status but cannot change config, the fleet
//! manager can.

mod daemon_common;

use std::path::Path;

use daemon_common::*;
use hdf3d::cli::status::query;
use hdf3d::daemon::config::DaemonConfig;

fn deploy(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("deploy")
        .join(name)
}

#[test]
fn the_documented_config_and_zenoh_files_parse() {
    let c = DaemonConfig::from_file(&deploy("hdf3d.toml")).unwrap();
    assert_eq!(c.cameras.len(), 1);
    assert_eq!(c.cameras[0].settings.classes["pallet"].resolution, 10.0);
    let r = DaemonConfig::from_file(&deploy("hdf3d-ros2.toml")).unwrap();
    assert!(r.cameras[0].ros2_output.enabled);
    assert!(matches!(
        r.cameras[0].source,
        hdf3d::daemon::config::SourceConfig::Ros2(_)
    ));
    // The ROS 2 robot publishes in its odometry's frame, through the mounting and the odometry.
    assert_eq!(
        r.cameras[0].output_frame,
        hdf3d::daemon::config::CoordinateFrame::Map
    );
    assert_eq!(
        r.cameras[0].settings.mounting.translation_m,
        [0.25, 0.0, 0.9]
    );
    assert!(matches!(
        r.robot("robot-1").and_then(|b| b.pose.as_ref()),
        Some(hdf3d::daemon::config::PoseSourceConfig::Odometry { .. })
    ));
    assert_eq!(c.cameras[0].settings.mounting, Default::default());
    for f in [
        "zenohd.json5",
        "zenoh-client.json5",
        "acl.json5",
        "rmw_zenohd.json5",
    ] {
        zenoh::Config::from_file(deploy(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
    }
    let unit = std::fs::read_to_string(deploy("hdf3d.service")).unwrap();
    assert!(unit.contains("ExecStart=/usr/local/bin/hdf3d run --config"));
}

fn client_as(port: u16, user: &str) -> zenoh::Config {
    let mut c = zenoh::Config::default();
    c.insert_json5("mode", "\"client\"").unwrap();
    c.insert_json5("scouting/multicast/enabled", "false")
        .unwrap();
    c.insert_json5("connect/endpoints", &format!("[\"{}\"]", ep(port)))
        .unwrap();
    c.insert_json5(
        "transport/auth/usrpwd",
        &format!("{{ user: \"{user}\", password: \"pw-{user}\" }}"),
    )
    .unwrap();
    c
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn dashboards_read_only_the_fleet_manager_changes_config() {
    let dir = tempfile::tempdir().unwrap();
    let port = free_port();
    let dict = dir.path().join("credentials.txt");
    std::fs::write(
        &dict,
        "robot-1:pw-robot-1\ndashboard:pw-dashboard\nfleet-manager:pw-fleet-manager\n",
    )
    .unwrap();
    let mut rc = zenoh::Config::from_file(deploy("acl.json5")).unwrap();
    rc.insert_json5("mode", "\"router\"").unwrap();
    rc.insert_json5("scouting/multicast/enabled", "false")
        .unwrap();
    rc.insert_json5("listen/endpoints", &format!("[\"{}\"]", ep(port)))
        .unwrap();
    rc.insert_json5(
        "transport/auth/usrpwd",
        &format!(
            "{{ user: \"router\", password: \"pw-router\", dictionary_file: {:?} }}",
            dict.display().to_string()
        ),
    )
    .unwrap();
    let router = within("router", zenoh::open(rc)).await.unwrap();

    let robot_file = dir.path().join("robot.json5");
    std::fs::write(&robot_file, client_as(port, "robot-1").to_string()).unwrap();
    let mut cfg = config(dir.path(), vec![], vec![]);
    cfg.cameras[0].robot = "robot-1".into();
    cfg.zenoh = hdf3d::transport::SessionOptions {
        config_file: Some(robot_file),
        listen: None,
        connect: None,
    };
    let daemon = spawn_daemon(cfg, vec![memory_source(20.0, true)]);

    let dashboard = within("dashboard", zenoh::open(client_as(port, "dashboard")))
        .await
        .unwrap();
    let sub = within(
        "subscribe",
        dashboard.declare_subscriber("hdf3d/*/*/detections"),
    )
    .await
    .unwrap();
    let f = frame_where(&sub, "detections at the dashboard", |_| true).await;
    assert_eq!(f.robot, "robot-1");
    let status = within("dashboard status", async {
        loop {
            if let Ok(s) = query(&dashboard, "hdf3d/robot-1/front/status", None, 1.0).await {
                break s;
            }
        }
    })
    .await;
    assert!(status.contains("frames_out"));
    let change = r#"{"min_score": 0.9}"#.to_string();
    let denied = within(
        "dashboard config set",
        query(
            &dashboard,
            "hdf3d/robot-1/front/config",
            Some(change.clone()),
            1.0,
        ),
    )
    .await;
    assert!(denied.is_err(), "the dashboard changed config: {denied:?}");

    let manager = within("manager", zenoh::open(client_as(port, "fleet-manager")))
        .await
        .unwrap();
    let get = within("manager get", async {
        loop {
            if let Ok(s) = query(&manager, "hdf3d/robot-1/front/config", None, 1.0).await {
                break s;
            }
        }
    })
    .await;
    // The dashboard's attempt changed nothing.
    let v: serde_json::Value = serde_json::from_str(&get).unwrap();
    assert_eq!(v["min_score"], 0.25);
    let set = within(
        "manager config set",
        query(&manager, "hdf3d/robot-1/front/config", Some(change), 5.0),
    )
    .await
    .unwrap();
    let v: serde_json::Value = serde_json::from_str(&set).unwrap();
    assert!((v["min_score"].as_f64().unwrap() - 0.9).abs() < 1e-6);

    // A wrong password does not get in at all.
    let mut intruder = client_as(port, "dashboard");
    intruder
        .insert_json5("transport/auth/usrpwd/password", "\"guess\"")
        .unwrap();
    assert!(within("intruder", zenoh::open(intruder)).await.is_err());

    for s in [dashboard, manager] {
        within("close", s.close()).await.unwrap();
    }
    daemon.stop().await;
    within("router close", router.close()).await.unwrap();
}
