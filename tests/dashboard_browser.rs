//! `hdf3d dashboard` in a real headless Chromium (Debian's `chromium`, driven over the DevTools
//! protocol by npm `puppeteer-core`, tests/js/dashboard_check.js) against one daemon running two
//! cameras of a recorded scene: the fleet table lists both, alive, with their status; both
//! bird's-eye views draw their boxes in the class colours; a change the daemon refuses shows the
//! daemon's own error (the one `hdf3d config set` prints), and an accepted one the new settings.

mod daemon_common;
mod viewers_common;

use std::process::Command;
use std::time::Duration;

use serde_json::Value;
use viewers_common::*;

#[test]
fn the_dashboard_shows_two_cameras_their_boxes_and_a_refused_change() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("rec");
    daemon_common::write_recording(&data);
    let endpoint = daemon_common::ep(free_port());
    let camera = |robot: &str| {
        format!(
            "[[cameras]]\nrobot = \"{robot}\"\ncamera = \"front\"\n\
             source = {{ type = \"recorded\", dataset = {:?}, rate_hz = 10, loop = true }}\n",
            data.to_str().unwrap()
        )
    };
    let config = dir.path().join("hdf3d.toml");
    std::fs::write(
        &config,
        format!(
            "state_file = {:?}\n[zenoh]\nlisten = [{endpoint:?}]\n{}{}",
            dir.path().join("state.json").to_str().unwrap(),
            camera("r1"),
            camera("r2")
        ),
    )
    .unwrap();
    let mut daemon = spawn_hdf3d(
        &["run", "--config", config.to_str().unwrap()],
        &dir.path().join("daemon.log"),
    );
    wait_status("r1/front", &endpoint);
    wait_status("r2/front", &endpoint);

    // The daemon's own words for the refused change.
    let mut set = Command::new(BIN);
    set.args(["config", "set", "r1/front", "classes.pallet.resolution=-1"])
        .args(["--connect", &endpoint]);
    let (ok, _, err) = run_with_deadline(set, Duration::from_secs(20));
    assert!(!ok);
    let message = err
        .split_once("refused: ")
        .map(|(_, m)| m.trim().to_string())
        .unwrap_or_else(|| panic!("no refusal in {err:?}"));
    assert!(message.contains("resolution"), "{message}");

    let mut dash = spawn_hdf3d(
        &[
            "dashboard",
            "--listen",
            "127.0.0.1:0",
            "--connect",
            &endpoint,
        ],
        &dir.path().join("dashboard.log"),
    );
    let line = first_line(&mut dash);
    let url = line
        .trim()
        .strip_prefix("dashboard on ")
        .unwrap_or_else(|| panic!("{line:?}"))
        .to_string();

    let mut cmd = node();
    cmd.arg(format!("{ROOT}/tests/js/dashboard_check.js"))
        .args([
            url.as_str(),
            chromium().to_str().unwrap(),
            "2",
            "r1/front",
            "classes.pallet.resolution=-1",
            "classes.pallet.resolution=10",
        ]);
    let (ok, out, err) = run_with_deadline(cmd, Duration::from_secs(90));
    assert!(ok, "dashboard_check failed:\n{err}\n{out}");
    let v: Value = serde_json::from_str(out.trim()).unwrap();

    let rows: Vec<Vec<String>> = serde_json::from_value(v["rows"].clone()).unwrap();
    let names: Vec<(&str, &str)> = rows
        .iter()
        .map(|r| (r[0].as_str(), r[1].as_str()))
        .collect();
    assert_eq!(names, [("r1", "front"), ("r2", "front")]);
    for r in &rows {
        assert_eq!(r[2], "yes");
        let fps: f64 = r[3].parse().unwrap();
        assert!(fps > 0.0, "{r:?}");
        assert!(r[4].ends_with(" ms") && r[5].ends_with(" ms"), "{r:?}");
        assert_eq!(r[8], "ground_truth");
    }
    for view in v["views"].as_array().unwrap() {
        assert_eq!(view["boxes"], 2, "{view}");
        for class in ["pallet", "stillage"] {
            assert!(view["pixels"][class].as_u64().unwrap() > 0, "{view}");
        }
    }
    assert_eq!(v["config"]["pose"], "amodal", "{}", v["config"]);
    assert_eq!(
        v["refused"].as_str().unwrap(),
        format!("refused: {message}")
    );
    assert_eq!(v["accepted"]["classes"]["pallet"]["resolution"], 10.0);
    assert_eq!(v["errors"].as_array().unwrap().len(), 0, "{}", v["errors"]);

    assert!(dash.terminate().success());
    assert!(daemon.terminate().success());
}
