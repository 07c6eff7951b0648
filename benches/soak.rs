//! Fleet-scale soak on loopback: a Zenoh router (this binary re-run as `--router`, a separate
//! process), one daemon process (`hdf3d run`) with N recorded cameras looping a small generated
//! recording at R frames per second (`ground_truth` boxes), connected to the router as a client,
//! and one subscriber here. Reports the delivered rate, latency at the subscriber (publish stamp
//! to arrival, p50/p99), the daemon's and the router's memory at start and end, and the round
//! trip of every camera's status and config query (each must answer within 2 s; the bench run,
//! `--bench`, also holds each to its 100 ms goal, which the short debug-build run under
//! `cargo test` on a loaded CI machine only reports: speed goals live in benches). Half-way it
//! accepts a config change on one camera, kills the router (SIGKILL) and restarts it: every
//! camera must publish again, the daemon must still run, and the change must still be in force.
//!
//!     cargo bench --bench soak -- --cameras 100 --rate 10 --minutes 10   (the README figures)
//!     cargo bench --bench soak                     (100 cameras, 2 minutes, as `make bench`)
//!     cargo test --bench soak                      (10 cameras, 12 s: the short CI run)
//!
//! Loopback only, bounded loops, every child process killed at the end.

use std::collections::HashMap;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use hdf3d::transport::client::{query, FrameSubscriber};

const BIN: &str = env!("CARGO_BIN_EXE_hdf3d");

fn rss_kib(pid: u32) -> u64 {
    std::fs::read_to_string(format!("/proc/{pid}/status"))
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmRSS:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|v| v.parse().ok())
        })
        .unwrap_or(0)
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

/// What the frame reader saw.
#[derive(Default)]
struct Seen {
    received: u64,
    latencies: Vec<f64>,
    per_camera: HashMap<String, u64>,
    after_restart: HashMap<String, u64>,
}

struct Opts {
    /// Run as a bench (`cargo bench` passes `--bench`): the 100 ms query goal is asserted.
    long: bool,
    cameras: usize,
    rate: f64,
    seconds: u64,
    port: u16,
}

fn opts() -> Opts {
    let args: Vec<String> = std::env::args().collect();
    let get = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let long = args.iter().any(|a| a == "--bench");
    Opts {
        long,
        cameras: get("--cameras")
            .and_then(|v| v.parse().ok())
            .unwrap_or(if long { 100 } else { 10 }),
        rate: get("--rate").and_then(|v| v.parse().ok()).unwrap_or(10.0),
        seconds: get("--minutes")
            .and_then(|v| v.parse::<f64>().ok())
            .map_or(if long { 120 } else { 12 }, |m| (m * 60.0) as u64),
        port: get("--port").and_then(|v| v.parse().ok()).unwrap_or(17_447),
    }
}

/// The router: a Zenoh session in router mode on loopback, until killed.
fn router_main(port: u16) {
    let rt = tokio::runtime::Runtime::new().expect("a tokio runtime");
    rt.block_on(async {
        let mut c = zenoh::Config::default();
        let set = |c: &mut zenoh::Config, k: &str, v: &str| {
            c.insert_json5(k, v).expect("a valid router setting");
        };
        set(&mut c, "mode", "\"router\"");
        set(
            &mut c,
            "listen/endpoints",
            &format!("[\"tcp/127.0.0.1:{port}\"]"),
        );
        set(&mut c, "scouting/multicast/enabled", "false");
        let _session = zenoh::open(c).await.expect("the router session");
        loop {
            tokio::time::sleep(Duration::from_secs(3600)).await;
        }
    });
}

fn spawn_router(port: u16) -> Child {
    Command::new(std::env::current_exe().expect("this binary"))
        .args(["--router", &port.to_string()])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("the router process")
}

struct Guard(Vec<Child>);

impl Drop for Guard {
    fn drop(&mut self) {
        for c in &mut self.0 {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--router") {
        let port = args
            .get(i + 1)
            .and_then(|p| p.parse().ok())
            .unwrap_or(17_447);
        router_main(port);
        return;
    }
    let o = opts();
    let dir = tempfile::tempdir().expect("a temporary directory");
    let data = dir.path().join("data");
    let st = Command::new(BIN)
        .args(["synth", "--out"])
        .arg(&data)
        .args([
            "--scenes", "1", "--images", "8", "--width", "160", "--height", "120",
        ])
        .args(["--seed", "3", "--sensor", "kinect"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .expect("hdf3d synth");
    assert!(st.success(), "hdf3d synth failed");
    let zenoh_client = dir.path().join("client.json5");
    std::fs::write(
        &zenoh_client,
        format!(
            "{{ mode: \"client\", connect: {{ endpoints: [\"tcp/127.0.0.1:{}\"] }}, \
             scouting: {{ multicast: {{ enabled: false }} }} }}",
            o.port
        ),
    )
    .expect("the client config");
    let mut toml = format!(
        "prefix = \"soak\"\nstate_file = \"{}\"\n[zenoh]\nconfig_file = \"{}\"\n",
        dir.path().join("state.json").display(),
        zenoh_client.display()
    );
    // Four cameras a robot.
    let ids: Vec<(String, String)> = (0..o.cameras)
        .map(|i| (format!("r{:03}", i / 4), format!("c{}", i % 4)))
        .collect();
    for (robot, camera) in &ids {
        toml.push_str(&format!(
            "[[cameras]]\nrobot = \"{robot}\"\ncamera = \"{camera}\"\nsource = {{ type = \"recorded\", \
             dataset = \"{}\", rate_hz = {}, loop = true }}\n",
            data.display(),
            o.rate
        ));
    }
    let config = dir.path().join("daemon.toml");
    std::fs::write(&config, toml).expect("the daemon config");

    let mut children = Guard(vec![spawn_router(o.port)]);
    std::thread::sleep(Duration::from_millis(500));
    let daemon = Command::new(BIN)
        .args(["run", "--config"])
        .arg(&config)
        .env("RUST_LOG", "error")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("the daemon process");
    let daemon_pid = daemon.id();
    children.0.push(daemon);

    let rt = tokio::runtime::Runtime::new().expect("a tokio runtime");
    rt.block_on(async {
        let mut c = zenoh::Config::from_file(&zenoh_client).expect("the client config");
        c.insert_json5("connect/timeout_ms", "-1").ok();
        let session = zenoh::open(c).await.expect("the subscriber session");
        let sub = FrameSubscriber::declare(&session, "soak/*/*/detections")
            .await
            .expect("the subscriber");
        // Start-up: until every camera has published (at most two minutes).
        let launched = Instant::now();
        let mut up: HashMap<String, u64> = HashMap::new();
        while up.len() < o.cameras && launched.elapsed() < Duration::from_secs(120) {
            if let Ok(Some((key, _))) =
                tokio::time::timeout(Duration::from_millis(200), sub.recv()).await
            {
                *up.entry(key).or_default() += 1;
            }
        }
        let startup_s = launched.elapsed().as_secs_f64();
        assert_eq!(up.len(), o.cameras, "not every camera started within 120 s");
        // Frames are read by a task of their own, so that the queries below never hold them up.
        let sub = Arc::new(sub);
        let restarted_flag = Arc::new(AtomicBool::new(false));
        let reader_stop = Arc::new(AtomicBool::new(false));
        let reader = {
            let sub = Arc::clone(&sub);
            let restarted = Arc::clone(&restarted_flag);
            let stop = Arc::clone(&reader_stop);
            tokio::spawn(async move {
                let mut seen = Seen::default();
                while let Some((key, payload)) = sub.recv().await {
                    let now = std::time::SystemTime::now()
                        .duration_since(std::time::UNIX_EPOCH)
                        .map_or(0, |d| d.as_nanos() as u64);
                    if let Ok(f) = hdf3d::wire::decode_frame(&payload) {
                        seen.latencies
                            .push(now.saturating_sub(f.publish_time_ns) as f64 / 1e6);
                    }
                    seen.received += 1;
                    if restarted.load(Ordering::Relaxed) {
                        *seen.after_restart.entry(key.clone()).or_default() += 1;
                    }
                    *seen.per_camera.entry(key).or_default() += 1;
                    if stop.load(Ordering::Relaxed) {
                        break;
                    }
                }
                seen
            })
        };
        let started = Instant::now();
        let total = Duration::from_secs(o.seconds);
        let half = total / 2;
        let mut restarted = false;
        let mut mem_start = None;
        let mut worst_query_ms = 0.0f64;
        let (mut queries, mut slow_queries) = (0usize, 0usize);
        let mut failed_queries: Vec<String> = Vec::new();
        let mut query_rounds = 0;
        let mut next_queries = Duration::from_secs(1);
        let mut change_accepted = false;
        // The daemon's memory once a minute.
        let mut daemon_mib: Vec<f64> = Vec::new();
        let mut next_sample = Duration::ZERO;
        // The most queries any camera reported dropped.
        let mut queries_dropped = 0u64;
        while started.elapsed() < total {
            tokio::time::sleep(Duration::from_millis(100)).await;
            let t = started.elapsed();
            if mem_start.is_none() {
                mem_start = Some((rss_kib(daemon_pid), rss_kib(children.0[0].id())));
            }
            if t >= next_sample {
                next_sample += Duration::from_secs(60);
                daemon_mib.push(rss_kib(daemon_pid) as f64 / 1024.0);
            }
            if t >= next_queries && !(restarted && t < half + Duration::from_secs(5)) {
                next_queries = t + Duration::from_secs(30.min(o.seconds / 4).max(3));
                let failed_before = failed_queries.len();
                'round: for (r, cam) in &ids {
                    for what in ["status", "config"] {
                        // A bounded round: a few unanswered queries say enough.
                        if failed_queries.len() - failed_before >= 5 {
                            break 'round;
                        }
                        let q0 = Instant::now();
                        let key = format!("soak/{r}/{cam}/{what}");
                        match query(&session, &key, None, Duration::from_secs(2)).await {
                            Ok(reply) => {
                                if what == "status" {
                                    queries_dropped = queries_dropped.max(
                                        serde_json::from_str::<serde_json::Value>(&reply)
                                            .ok()
                                            .and_then(|v| v["queries_dropped"].as_u64())
                                            .unwrap_or(0),
                                    );
                                }
                                let ms = q0.elapsed().as_secs_f64() * 1e3;
                                worst_query_ms = worst_query_ms.max(ms);
                                slow_queries += usize::from(ms >= 100.0);
                            }
                            Err(e) => {
                                failed_queries.push(format!("at {:.0} s: {e}", t.as_secs_f64()))
                            }
                        }
                        queries += 1;
                    }
                }
                query_rounds += 1;
            }
            if !restarted && t >= half {
                // An accepted change, then the router killed and restarted.
                let (r, cam) = &ids[0];
                let key = format!("soak/{r}/{cam}/config");
                match query(
                    &session,
                    &key,
                    Some("{\"classes\": {\"pallet\": {\"resolution\": 10}}}".into()),
                    Duration::from_secs(10),
                )
                .await
                {
                    Ok(reply) => change_accepted = reply.contains("\"pallet\""),
                    Err(e) => failed_queries.push(format!("the config change: {e}")),
                }
                let router = &mut children.0[0];
                let _ = router.kill();
                let _ = router.wait();
                tokio::time::sleep(Duration::from_secs(2)).await;
                children.0[0] = spawn_router(o.port);
                restarted = true;
                restarted_flag.store(true, Ordering::Relaxed);
            }
        }
        let mem_end = (rss_kib(daemon_pid), rss_kib(children.0[0].id()));
        let (r, cam) = &ids[0];
        let config = match query(
            &session,
            &format!("soak/{r}/{cam}/config"),
            None,
            Duration::from_secs(10),
        )
        .await
        {
            Ok(c) => c,
            Err(e) => {
                failed_queries.push(format!("the config after the restart: {e}"));
                String::new()
            }
        };
        let frames_dropped = sub.dropped();
        // The next frame lets the reader see the stop.
        reader_stop.store(true, Ordering::Relaxed);
        let Seen {
            mut latencies,
            received,
            per_camera,
            after_restart,
        } = tokio::time::timeout(Duration::from_secs(10), reader)
            .await
            .expect("the frame reader stops")
            .expect("the frame reader");
        latencies.sort_by(f64::total_cmp);
        let expected = o.cameras as f64 * o.rate * o.seconds as f64;
        let resumed = ids
            .iter()
            .filter(|(r, c)| after_restart.contains_key(&format!("soak/{r}/{c}/detections")))
            .count();
        println!(
            "soak: {} cameras up in {startup_s:.1} s, at {} Hz for {} s through one router: {received} frames received \
             ({:.1} % of {expected:.0}; router down ~2 s of it), latency p50 {:.2} ms p99 {:.2} ms; \
             {query_rounds} rounds of status + config queries to every camera ({queries} queries: \
             {slow_queries} of them 100 ms or slower, {} unanswered within 2 s, at most \
             {queries_dropped} dropped by a camera), slowest answered {:.1} ms; {frames_dropped} \
             frames dropped by the subscriber's queue; \
             memory daemon {} -> {} KiB, router {} -> {} KiB (the router restarted half-way); \
             {resumed} of {} cameras published after the restart; change kept: {}",
            o.cameras,
            o.rate,
            o.seconds,
            100.0 * received as f64 / expected,
            percentile(&latencies, 0.5),
            percentile(&latencies, 0.99),
            failed_queries.len(),
            worst_query_ms,
            mem_start.map_or(0, |m| m.0),
            mem_end.0,
            mem_start.map_or(0, |m| m.1),
            mem_end.1,
            o.cameras,
            change_accepted && config.contains("\"pallet\""),
        );
        println!(
            "  daemon memory each minute (MiB): {}",
            daemon_mib
                .iter()
                .map(|m| format!("{m:.1}"))
                .collect::<Vec<_>>()
                .join(" ")
        );
        for f in failed_queries.iter().take(10) {
            println!("  unanswered: {f}");
        }
        assert!(failed_queries.is_empty(), "{} queries unanswered", failed_queries.len());
        assert!(change_accepted, "the change was not accepted");
        assert!(config.contains("\"pallet\""), "the accepted change was lost: {config}");
        assert_eq!(resumed, o.cameras, "not every camera resumed after the restart");
        assert!(per_camera.len() == o.cameras, "{} cameras seen", per_camera.len());
        if o.long {
            assert!(worst_query_ms < 100.0, "a query took {worst_query_ms:.1} ms");
        }
        assert_eq!(queries_dropped, 0, "a camera dropped queries");
        if let Ok(sub) = Arc::try_unwrap(sub) {
            let _ = sub.undeclare().await;
        }
        let _ = session.close().await;
    });
    let daemon = &mut children.0[1];
    assert!(
        daemon.try_wait().ok().flatten().is_none(),
        "the daemon exited during the soak"
    );
}
