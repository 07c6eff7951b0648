//! Shared set-up of the daemon integration tests (included with `mod`): unique loopback ports,
//! a daemon on in-memory or recorded frames, client sessions, and a timeout around every await.
#![allow(dead_code)]

use std::future::IntoFuture;
use std::path::Path;
use std::time::Duration;

use hdf3d::daemon::config::{CameraConfig, DaemonConfig, Settings, SourceConfig};
use hdf3d::frame::{CameraFrame, GroundTruthBox};
use hdf3d::geometry::Intrinsics;
use hdf3d::image::{DepthImage, PixelBox};
use hdf3d::source::{FrameSource, MemorySource};
use hdf3d::transport::session::Role;
use hdf3d::transport::SessionOptions;

pub const T: Duration = Duration::from_secs(15);

/// Awaits `f` for at most [`T`].
pub async fn within<F: IntoFuture>(what: &str, f: F) -> F::Output {
    match tokio::time::timeout(T, f.into_future()).await {
        Ok(v) => v,
        Err(_) => panic!("timed out: {what}"),
    }
}

/// A loopback port nobody listens on right now.
pub fn free_port() -> u16 {
    let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    l.local_addr().unwrap().port()
}

pub fn ep(port: u16) -> String {
    format!("tcp/127.0.0.1:{port}")
}

/// The in-memory test frame: 64x48, background at 4 m, a "pallet" face at 2 m over columns
/// 20..=39 and rows 10..=29 (400 pixels), its ground-truth box 2 pixels wider each side; a
/// "stillage" at 3 m over columns 45..=54, rows 30..=39 (100 pixels), box exact. Built here, in
/// code; nothing is read from disk.
pub fn test_frame() -> CameraFrame {
    let (w, h) = (64, 48);
    let mut depth = DepthImage::new(w, h);
    for v in 0..h {
        for u in 0..w {
            let d = if (20..40).contains(&u) && (10..30).contains(&v) {
                2.0
            } else if (45..55).contains(&u) && (30..40).contains(&v) {
                3.0
            } else {
                4.0
            };
            depth.depth_m[v * w + u] = d;
        }
    }
    let gt = |i, class: &str, x1, y1, x2, y2| GroundTruthBox {
        gt_idx: i,
        class_name: class.into(),
        bbox: PixelBox { x1, y1, x2, y2 },
    };
    CameraFrame {
        depth,
        intrinsics: Some(Intrinsics {
            fx: 60.0,
            fy: 60.0,
            cx: 32.0,
            cy: 24.0,
        }),
        ground_truth: Some(vec![
            gt(0, "pallet", 18, 8, 41, 31),
            gt(1, "stillage", 45, 30, 54, 39),
        ]),
        ..Default::default()
    }
}

pub fn memory_source(rate_hz: f64, looping: bool) -> Box<dyn FrameSource> {
    Box::new(MemorySource::new(
        vec![test_frame()],
        None,
        rate_hz,
        looping,
    ))
}

/// A one-camera daemon config listening on `listen`, connecting to `connect`.
pub fn config(state_dir: &Path, listen: Vec<String>, connect: Vec<String>) -> DaemonConfig {
    let settings = Settings {
        default: hdf3d::hdf::HdfParams {
            resolution: 10.0,
            ..Default::default()
        },
        ..Default::default()
    };
    DaemonConfig {
        prefix: "hdf3d".into(),
        state_file: state_dir.join("state.json"),
        zenoh: SessionOptions {
            config_file: None,
            listen: Some(listen),
            connect: Some(connect),
        },
        cameras: vec![CameraConfig {
            robot: "r1".into(),
            camera: "front".into(),
            detector: "ground_truth".into(),
            source: SourceConfig::Recorded {
                dataset: "(in memory)".into(),
                split: "test".into(),
                scene: None,
                rate_hz: 20.0,
                looping: true,
            },
            settings,
        }],
    }
}

/// A running daemon and the way to stop it.
pub struct Running {
    pub stop: Option<tokio::sync::oneshot::Sender<()>>,
    pub task: tokio::task::JoinHandle<Result<(), hdf3d::daemon::DaemonError>>,
}

impl Running {
    pub async fn stop(mut self) {
        if let Some(s) = self.stop.take() {
            let _ = s.send(());
        }
        within("daemon stop", self.task).await.unwrap().unwrap();
    }
}

pub fn spawn_daemon(config: DaemonConfig, sources: Vec<Box<dyn FrameSource>>) -> Running {
    let (tx, rx) = tokio::sync::oneshot::channel::<()>();
    let task = tokio::spawn(hdf3d::daemon::run_with_sources(config, sources, async {
        let _ = rx.await;
    }));
    Running {
        stop: Some(tx),
        task,
    }
}

/// A client session connecting to `endpoints` (multicast scouting off).
pub async fn client(endpoints: Vec<String>) -> zenoh::Session {
    let opts = SessionOptions {
        config_file: None,
        listen: Some(vec![]),
        connect: Some(endpoints),
    };
    within("client open", hdf3d::transport::open(&opts, Role::Client))
        .await
        .unwrap()
}

/// An in-process zenoh router listening on `port`.
pub async fn router(port: u16) -> zenoh::Session {
    let mut c = zenoh::Config::default();
    c.insert_json5("mode", "\"router\"").unwrap();
    c.insert_json5("scouting/multicast/enabled", "false")
        .unwrap();
    c.insert_json5("listen/endpoints", &format!("[\"{}\"]", ep(port)))
        .unwrap();
    within("router open", zenoh::open(c)).await.unwrap()
}

/// Receives frames until one satisfies `pred`.
pub async fn frame_where(
    sub: &zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
    what: &str,
    pred: impl Fn(&hdf3d::detections::DetectionFrame) -> bool,
) -> hdf3d::detections::DetectionFrame {
    within(what, async {
        loop {
            let s = sub.recv_async().await.unwrap();
            assert_eq!(
                s.encoding(),
                &zenoh::bytes::Encoding::APPLICATION_PROTOBUF,
                "frames are protobuf"
            );
            let f = hdf3d::wire::decode_frame(&s.payload().to_bytes()).unwrap();
            if pred(&f) {
                return f;
            }
        }
    })
    .await
}

/// A zenoh client of the router on `port` (multicast scouting off).
pub async fn client_of_router(port: u16) -> zenoh::Session {
    let mut c = zenoh::Config::default();
    c.insert_json5("mode", "\"client\"").unwrap();
    c.insert_json5("scouting/multicast/enabled", "false")
        .unwrap();
    c.insert_json5("connect/endpoints", &format!("[\"{}\"]", ep(port)))
        .unwrap();
    within("client of router", zenoh::open(c)).await.unwrap()
}
