//! Shared set-up of the tests with independent clients (included with `mod`): where
//! scripts/test-deps.sh put Node's packages, the Python venv and Chromium, the `hdf3d` binary
//! as a child process killed on drop, and a runner for a client script with a deadline.
#![allow(dead_code)]

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

pub const BIN: &str = env!("CARGO_BIN_EXE_hdf3d");
pub const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn deps() -> PathBuf {
    Path::new(ROOT).join(".cache/test-deps")
}

fn need(path: &Path) -> PathBuf {
    assert!(
        path.exists(),
        "{} is missing: run scripts/test-deps.sh first (make test does)",
        path.display()
    );
    path.to_path_buf()
}

/// `node` with NODE_PATH set to the test packages.
pub fn node() -> Command {
    let modules = need(&deps().join("node/node_modules"));
    let mut c = Command::new("node");
    c.env("NODE_PATH", modules);
    c
}

/// The venv's Python.
pub fn python() -> Command {
    Command::new(need(&deps().join("venv/bin/python")))
}

/// Debian's Chromium.
pub fn chromium() -> PathBuf {
    let p = which("chromium").expect("chromium is missing: run scripts/test-deps.sh first");
    need(&p)
}

fn which(name: &str) -> Option<PathBuf> {
    std::env::var_os("PATH").and_then(|paths| {
        std::env::split_paths(&paths)
            .map(|d| d.join(name))
            .find(|p| p.is_file())
    })
}

/// A child process killed (and reaped) when dropped.
pub struct KillOnDrop(pub Child);

impl Drop for KillOnDrop {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

impl KillOnDrop {
    /// Sends SIGTERM and waits (at most 15 s) for the exit status.
    pub fn terminate(&mut self) -> std::process::ExitStatus {
        let _ = Command::new("kill")
            .args(["-TERM", &self.0.id().to_string()])
            .status();
        let start = Instant::now();
        loop {
            if let Some(s) = self.0.try_wait().unwrap() {
                return s;
            }
            assert!(
                start.elapsed() < Duration::from_secs(15),
                "no exit after SIGTERM"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

/// `hdf3d ARGS`, its stderr into `log`.
pub fn spawn_hdf3d(args: &[&str], log: &Path) -> KillOnDrop {
    KillOnDrop(
        Command::new(BIN)
            .args(args)
            .env("RUST_LOG", "warn,hdf3d=info")
            .stdout(Stdio::piped())
            .stderr(std::fs::File::create(log).unwrap())
            .spawn()
            .unwrap(),
    )
}

/// Runs `cmd` to its end within `limit`; returns (success, stdout, stderr).
pub fn run_with_deadline(mut cmd: Command, limit: Duration) -> (bool, String, String) {
    let out_dir = tempfile::tempdir().unwrap();
    let (o, e) = (out_dir.path().join("out"), out_dir.path().join("err"));
    let mut child = KillOnDrop(
        cmd.stdout(std::fs::File::create(&o).unwrap())
            .stderr(std::fs::File::create(&e).unwrap())
            .spawn()
            .unwrap(),
    );
    let start = Instant::now();
    let ok = loop {
        if let Some(s) = child.0.try_wait().unwrap() {
            break s.success();
        }
        if start.elapsed() > limit {
            break false;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    drop(child);
    (
        ok,
        std::fs::read_to_string(o).unwrap_or_default(),
        std::fs::read_to_string(e).unwrap_or_default(),
    )
}

/// Waits until `hdf3d status TARGET` answers through `endpoint`.
pub fn wait_status(target: &str, endpoint: &str) {
    let start = Instant::now();
    loop {
        let mut c = Command::new(BIN);
        c.args(["status", target, "--connect", endpoint, "--timeout", "0.5"]);
        if run_with_deadline(c, Duration::from_secs(10)).0 {
            return;
        }
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "{target} never answered"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// The first stdout line of `child` (within 30 s).
pub fn first_line(child: &mut KillOnDrop) -> String {
    let out = child.0.stdout.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let mut line = String::new();
        let _ = BufReader::new(out).read_line(&mut line);
        let _ = tx.send(line);
    });
    rx.recv_timeout(Duration::from_secs(30))
        .expect("no line on stdout")
}

pub fn free_port() -> u16 {
    let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    l.local_addr().unwrap().port()
}

/// `hdf3d run` on the recording `data` as camera `r1/front` (20 Hz, looping), listening on
/// `endpoint`, with its state file under `dir` and `extra` arguments; its log in
/// `dir/daemon.log`.
pub fn spawn_quick_start(dir: &Path, data: &Path, endpoint: &str, extra: &[&str]) -> KillOnDrop {
    let state = dir.join("state.json");
    let mut args = vec![
        "run",
        "--dataset",
        data.to_str().unwrap(),
        "--robot",
        "r1",
        "--camera",
        "front",
        "--rate",
        "20",
        "--loop",
        "--listen",
        endpoint,
        "--state-file",
        state.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    spawn_hdf3d(&args, &dir.join("daemon.log"))
}
