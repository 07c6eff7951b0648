//! `hdf3d watch [KEYEXPR] [--json]`: prints a line per received `DetectionFrame` (or one JSON
//! object per line). Also home of the connection options every client subcommand takes.

use std::collections::HashMap;
use std::path::PathBuf;
use std::time::Duration;

use std::io::Write;

use anyhow::Context;

use crate::detections::DetectionFrame;
use crate::transport::client::FrameSubscriber;
use crate::transport::session::Role;
use crate::transport::{Keys, SessionOptions};

/// How a client reaches the daemons.
#[derive(Debug, Clone, clap::Args)]
pub struct ClientArgs {
    /// Zenoh endpoint to connect to (repeatable). Default tcp/127.0.0.1:7447 without a config
    /// file.
    #[arg(long)]
    pub connect: Vec<String>,
    /// A zenoh json5 config file (client mode, TLS, user-password authentication).
    #[arg(long)]
    pub zenoh_config: Option<PathBuf>,
    /// Key prefix of the daemons.
    #[arg(long, default_value = "hdf3d")]
    pub prefix: String,
}

impl ClientArgs {
    pub fn keys(&self) -> anyhow::Result<Keys> {
        Ok(Keys::new(&self.prefix)?)
    }

    pub fn session_options(&self) -> SessionOptions {
        SessionOptions {
            config_file: self.zenoh_config.clone(),
            listen: None,
            connect: (!self.connect.is_empty()).then(|| self.connect.clone()),
        }
    }

    /// Opens a client session.
    pub async fn open(&self) -> anyhow::Result<zenoh::Session> {
        Ok(crate::transport::open(&self.session_options(), Role::Client).await?)
    }
}

/// A tokio runtime for a client subcommand.
pub fn runtime() -> anyhow::Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("starting the tokio runtime")
}

/// Arguments of `hdf3d watch`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Key expression to subscribe to; default every camera's detections (`<prefix>/*/*/detections`).
    pub keyexpr: Option<String>,
    /// Print each frame as one JSON object per line.
    #[arg(long)]
    pub json: bool,
    /// Exit after this many frames.
    #[arg(long)]
    pub count: Option<u64>,
    /// Exit after this many seconds.
    #[arg(long)]
    pub duration: Option<f64>,
    #[command(flatten)]
    pub client: ClientArgs,
}

/// Runs `hdf3d watch`.
pub fn run(args: Args) -> anyhow::Result<()> {
    runtime()?.block_on(watch(args))
}

/// Class tables learnt from the frames that carried one, by `robot/camera`.
#[derive(Debug, Default)]
pub struct ClassTables(HashMap<String, Vec<String>>);

impl ClassTables {
    /// Remembers the frame's table if it has one; returns the camera's table.
    pub fn update(&mut self, f: &DetectionFrame) -> &[String] {
        let key = format!("{}/{}", f.robot, f.camera);
        let entry = self.0.entry(key).or_default();
        if !f.class_names.is_empty() {
            entry.clone_from(&f.class_names);
        }
        entry
    }

    /// Whether the camera's table is known.
    pub fn knows(&self, f: &DetectionFrame) -> bool {
        self.0
            .get(&format!("{}/{}", f.robot, f.camera))
            .is_some_and(|t| !t.is_empty())
    }

    /// Sets a camera's table (as learnt from its status).
    pub fn set(&mut self, robot: &str, camera: &str, names: Vec<String>) {
        self.0.insert(format!("{robot}/{camera}"), names);
    }
}

fn class_name(classes: &[String], id: u32) -> String {
    classes
        .get(id as usize)
        .cloned()
        .unwrap_or_else(|| format!("class#{id}"))
}

/// Detections spelled out on a human-readable line; `--json` prints every one.
pub const LINE_DETECTIONS: usize = 6;

/// One human-readable line for a frame (its first [`LINE_DETECTIONS`] detections).
pub fn format_line(f: &DetectionFrame, classes: &[String]) -> String {
    let latency_ms = crate::source::unix_now_ns().saturating_sub(f.capture_time_ns) as f64 / 1e6;
    let mut line = format!(
        "{}/{} seq={} latency={:.1}ms frame={} detections={}",
        f.robot,
        f.camera,
        f.seq,
        latency_ms,
        f.frame.name(),
        f.detections.len()
    );
    for d in f.detections.iter().take(LINE_DETECTIONS) {
        let p = &d.pose;
        line.push_str(&format!(
            " | {} {:.2} xyz=({:.2},{:.2},{:.2})m size=({:.2},{:.2},{:.2})m yaw={:.1}deg pts={}",
            class_name(classes, d.class_id),
            d.score,
            p.center_m[0],
            p.center_m[1],
            p.center_m[2],
            p.size_m[0],
            p.size_m[1],
            p.size_m[2],
            p.yaw_rad.to_degrees(),
            p.points
        ));
        if let Some(t) = &d.track {
            let [vx, vy, vz] = t.velocity_mps;
            line.push_str(&format!(
                " track=#{}{} v=({vx:.2},{vy:.2},{vz:.2})m/s{} age={}",
                t.id,
                if t.confirmed { "" } else { "(tentative)" },
                if t.in_world {
                    " over-ground"
                } else {
                    " robot-relative"
                },
                t.age_frames
            ));
        }
    }
    if f.detections.len() > LINE_DETECTIONS {
        line.push_str(&format!(
            " | ... {} more (--json prints all)",
            f.detections.len() - LINE_DETECTIONS
        ));
    }
    line
}

/// One JSON object for a frame.
pub fn format_json(f: &DetectionFrame, classes: &[String]) -> String {
    let detections: Vec<_> = f
        .detections
        .iter()
        .map(|d| {
            serde_json::json!({
                "class_id": d.class_id,
                "class": class_name(classes, d.class_id),
                "score": d.score,
                "box_px": [d.bbox.x1, d.bbox.y1, d.bbox.x2, d.bbox.y2],
                "center_m": d.pose.center_m,
                "size_m": d.pose.size_m,
                "yaw_rad": d.pose.yaw_rad,
                "points": d.pose.points,
                "track": d.track.map(|t| serde_json::json!({
                    "id": t.id,
                    "state": if t.confirmed { "confirmed" } else { "tentative" },
                    "velocity_mps": t.velocity_mps,
                    "velocity_frame": f.frame.name(),
                    "tracked_in": if t.in_world { "map" } else { "base" },
                    "age_frames": t.age_frames,
                })),
            })
        })
        .collect();
    serde_json::json!({
        "robot": f.robot,
        "camera": f.camera,
        "seq": f.seq,
        "capture_time_ns": f.capture_time_ns,
        "publish_time_ns": f.publish_time_ns,
        "frame": f.frame.name(),
        "frame_id": f.frame_id,
        "detections": detections,
    })
    .to_string()
}

/// The class table in a camera's status, if it answers within a second.
pub(crate) async fn classes_from_status(
    session: &zenoh::Session,
    keys: &Keys,
    f: &DetectionFrame,
) -> Option<Vec<String>> {
    let key = keys.status(&f.robot, &f.camera).ok()?;
    let text = super::status::query(session, &key, None, 1.0).await.ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    serde_json::from_value(v.get("classes")?.clone()).ok()
}

async fn watch(args: Args) -> anyhow::Result<()> {
    let keys = args.client.keys()?;
    let keyexpr = args
        .keyexpr
        .clone()
        .unwrap_or_else(|| keys.all_detections());
    let session = args.client.open().await?;
    let subscriber = FrameSubscriber::declare(&session, &keyexpr).await?;
    tracing::info!("watching {keyexpr}");
    let deadline = args
        .duration
        .map(|d| {
            Duration::try_from_secs_f64(d)
                .map_err(|_| anyhow::anyhow!("--duration {d}: not a number of seconds"))
        })
        .transpose()?;
    let sleep = tokio::time::sleep(deadline.unwrap_or(Duration::from_secs(u64::MAX / 4)));
    tokio::pin!(sleep);
    let mut tables = ClassTables::default();
    let mut seen = 0u64;
    let mut stdout = std::io::stdout().lock();
    loop {
        tokio::select! {
            _ = &mut sleep => break,
            _ = tokio::signal::ctrl_c() => break,
            s = subscriber.recv() => {
                let Some((key, payload)) = s else { break };
                match crate::wire::decode_frame(&payload) {
                    Ok(frame) => {
                        if !tables.knows(&frame) && frame.class_names.is_empty() {
                            // Joined between two frames carrying the table: ask the camera.
                            if let Some(names) = classes_from_status(&session, &keys, &frame).await {
                                tables.set(&frame.robot, &frame.camera, names);
                            }
                        }
                        let classes = tables.update(&frame);
                        let line = if args.json { format_json(&frame, classes) } else { format_line(&frame, classes) };
                        // A closed stdout (`| head`) ends the watch.
                        if writeln!(stdout, "{line}").and_then(|()| stdout.flush()).is_err() {
                            break;
                        }
                        seen += 1;
                        if args.count.is_some_and(|n| seen >= n) {
                            break;
                        }
                    }
                    Err(e) => eprintln!("{key}: undecodable frame: {e}"),
                }
            }
        }
    }
    let dropped = subscriber.dropped();
    if dropped > 0 {
        eprintln!(
            "watch: {dropped} frames dropped because this terminal fell more than {} frames behind",
            crate::transport::client::FRAME_QUEUE
        );
    }
    let _ = subscriber.undeclare().await;
    let _ = session.close().await;
    Ok(())
}
