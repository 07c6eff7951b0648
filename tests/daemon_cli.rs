//! The `hdf3d` binary end to end on loopback: `run --dataset` on a recorded scene (written by
//! `daemon_common::write_recording`), `watch`, `config get/set`, `status`, SIGTERM; and a config
//! file with an unknown key refused naming the key.

mod daemon_common;

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use daemon_common::*;

const BIN: &str = env!("CARGO_BIN_EXE_hdf3d");

/// Kills the child if the test fails before stopping it.
struct KillOnDrop(std::process::Child);

impl Drop for KillOnDrop {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Runs a client command with a deadline; returns (success, stdout, stderr).
fn client_cmd(args: &[&str]) -> (bool, String, String) {
    let mut child = Command::new(BIN)
        .args(args)
        .env_remove("RUST_LOG")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        if start.elapsed() > T {
            let _ = child.kill();
            panic!("timed out: hdf3d {args:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let out = child.wait_with_output().unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn run_watch_config_status_and_sigterm() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("rec");
    write_recording(&data);
    let port = free_port();
    let endpoint = ep(port);
    let state = dir.path().join("state.json");
    let log = dir.path().join("daemon.log");
    let mut daemon = KillOnDrop(
        Command::new(BIN)
            .args(["run", "--dataset"])
            .arg(&data)
            .args(["--robot", "r9", "--camera", "top", "--rate", "20", "--loop"])
            .args(["--listen", &endpoint, "--state-file"])
            .arg(&state)
            .env_remove("RUST_LOG")
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(&log).unwrap())
            .spawn()
            .unwrap(),
    );

    // watch: retried until the daemon is up.
    let start = Instant::now();
    let lines = loop {
        let (ok, out, err) = client_cmd(&[
            "watch",
            "--connect",
            &endpoint,
            "--json",
            "--count",
            "3",
            "--duration",
            "5",
        ]);
        assert!(ok, "{err}");
        let lines: Vec<String> = out.lines().map(str::to_string).collect();
        if lines.len() == 3 {
            break lines;
        }
        assert!(start.elapsed() < T, "no frames in watch");
    };
    for l in &lines {
        let v: serde_json::Value = serde_json::from_str(l).unwrap();
        assert_eq!(v["robot"], "r9");
        assert_eq!(v["detections"].as_array().unwrap().len(), 2, "{l}");
    }
    let (ok, out, _) = client_cmd(&[
        "watch",
        "--connect",
        &endpoint,
        "--count",
        "1",
        "--duration",
        "5",
    ]);
    assert!(ok && out.starts_with("r9/top seq="), "{out}");

    let (ok, out, err) = client_cmd(&[
        "config",
        "set",
        "r9/top",
        "classes.pallet.resolution=10",
        "--connect",
        &endpoint,
    ]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["classes"]["pallet"]["resolution"], 10.0);
    let (ok, _, err) = client_cmd(&[
        "config",
        "set",
        "r9/top",
        "classes.pallet.resolution=0",
        "--connect",
        &endpoint,
    ]);
    assert!(!ok && err.contains("classes.pallet.resolution"), "{err}");
    let (ok, out, _) = client_cmd(&["config", "get", "r9/top", "--connect", &endpoint]);
    assert!(ok);
    let got: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(got, v);
    assert!(std::fs::read_to_string(&state).unwrap().contains("r9/top"));

    let (ok, out, err) = client_cmd(&["status", "r9/top", "--connect", &endpoint]);
    assert!(ok, "{err}");
    // A client prints its answer, not Zenoh's INFO/WARN lines.
    assert!(!err.contains("INFO") && !err.contains("WARN"), "{err}");
    let s: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(s["frames_out"].as_u64().unwrap() >= 4);
    assert_eq!(s["model"], "ground_truth");

    let (ok, _, err) = client_cmd(&[
        "status",
        "r9/none",
        "--connect",
        &endpoint,
        "--timeout",
        "1",
    ]);
    assert!(!ok && err.contains("no reply"), "{err}");

    // SIGTERM: the daemon finishes its frame, undeclares and exits cleanly.
    let pid = daemon.0.id().to_string();
    assert!(Command::new("kill")
        .args(["-TERM", &pid])
        .status()
        .unwrap()
        .success());
    let start = Instant::now();
    let status = loop {
        if let Some(s) = daemon.0.try_wait().unwrap() {
            break s;
        }
        if start.elapsed() > T {
            panic!("daemon did not stop on SIGTERM");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    assert!(status.success(), "{status}");
    // Logs to a file carry no colour codes.
    let log = std::fs::read_to_string(&log).unwrap();
    assert!(log.contains("camera started"), "{log}");
    assert!(!log.contains('\x1b'), "{log}");
}

#[test]
fn an_unknown_config_key_refuses_to_start_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.toml");
    std::fs::write(
        &path,
        "[[cameras]]\nrobot = \"r\"\ncamera = \"c\"\nsource = { type = \"recorded\", dataset = \"x\" }\n[cameras.settings]\nmin_scroe = 0.3\n",
    )
    .unwrap();
    let (ok, _, err) = client_cmd(&["run", "--config", path.to_str().unwrap()]);
    assert!(
        !ok && err.contains("min_scroe") && err.contains("bad.toml"),
        "{err}"
    );
}
