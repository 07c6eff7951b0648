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
    let depth = DepthImage::metres_from_fn(w, h, |u, v| {
        if (20..40).contains(&u) && (10..30).contains(&v) {
            2.0
        } else if (45..55).contains(&u) && (30..40).contains(&v) {
            3.0
        } else {
            4.0
        }
    });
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
    // Paper mode: the tests check the paper's boxes of the test frame (the daemon's default pose,
    // amodal, is covered by the library's tests).
    let settings = Settings {
        pose: hdf3d::geometry::PoseMode::Paper,
        default: hdf3d::hdf::HdfParams {
            resolution: 10.0,
            ..Default::default()
        },
        ..Default::default()
    };
    DaemonConfig {
        prefix: "hdf3d".into(),
        state_file: state_dir.join("state.json"),
        onnxruntime_library: None,
        zenoh: SessionOptions {
            config_file: None,
            listen: Some(listen),
            connect: Some(connect),
        },
        foxglove: None,
        images: Default::default(),
        ros2: Default::default(),
        cameras: vec![CameraConfig {
            robot: "r1".into(),
            camera: "front".into(),
            detector: "ground_truth".into(),
            detector_input_size: None,
            yolo: None,
            source: SourceConfig::Recorded {
                dataset: "(in memory)".into(),
                split: "test".into(),
                scene: None,
                rate_hz: 20.0,
                looping: true,
            },
            settings,
            ros2_output: Default::default(),
            tracking: Default::default(),
            output_frame: Default::default(),
        }],
        robots: Vec::new(),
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

/// Writes a three-image BOP recording of [`test_frame`] to `root` with the crate's recording
/// writer (classes 1 = pallet, 2 = stillage; depth scale 0.1 mm; ground truth with
/// `scene_gt_info.json` boxes): the fixture of the recorded-scene tests, made here in code.
pub fn write_recording(root: &Path) {
    use hdf3d::recording::writer::{depth_to_raw, DatasetWriter, FrameToWrite, InstanceToWrite};
    use hdf3d::recording::{DatasetCamera, GtInfo, GtPose, SceneCamera};
    use std::collections::BTreeMap;

    let frame = test_frame();
    let intrinsics = frame.intrinsics.unwrap();
    let (w, h) = (frame.depth.width, frame.depth.height);
    let classes: BTreeMap<u32, String> =
        [(1, "pallet".to_string()), (2, "stillage".to_string())].into();
    let camera = DatasetCamera {
        intrinsics,
        width: w,
        height: h,
        depth_scale: 0.1,
    };
    let ds = DatasetWriter::create(root, &classes, None, Some(&camera)).unwrap();
    let mut scene = ds.scene("test", 1).unwrap();
    let rgb = hdf3d::image::RgbImage {
        width: w,
        height: h,
        rgb: vec![128; w * h * 3],
    };
    let mut raw = Vec::new();
    depth_to_raw(&frame.depth, 0.1, &mut raw);
    let gt = frame.ground_truth.clone().unwrap();
    let instances: Vec<InstanceToWrite<'_>> = gt
        .iter()
        .map(|b| {
            let xywh = [
                b.bbox.x1 as i64,
                b.bbox.y1 as i64,
                b.bbox.width() as i64,
                b.bbox.height() as i64,
            ];
            let count = b.bbox.area() as u64;
            InstanceToWrite {
                pose: GtPose {
                    obj_id: if b.class_name == "pallet" { 1 } else { 2 },
                    cam_r_m2c: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
                    cam_t_m2c_mm: [0.0, 0.0, 2000.0],
                    inst_id: None,
                    vel_w_mps: None,
                },
                info: GtInfo {
                    bbox_obj: xywh,
                    bbox_visib: xywh,
                    px_count_all: count,
                    px_count_valid: count,
                    px_count_visib: count,
                    visib_fract: 1.0,
                },
                mask_visib: None,
            }
        })
        .collect();
    for im_id in 0..3 {
        scene
            .write_frame(
                im_id,
                &FrameToWrite {
                    rgb: &rgb,
                    depth_raw: &raw,
                    camera: SceneCamera {
                        intrinsics,
                        depth_scale: 0.1,
                        cam_r_w2c: None,
                        cam_t_w2c_mm: None,
                        time_s: None,
                    },
                    instances: Some(&instances),
                },
            )
            .unwrap();
    }
    scene.finish().unwrap();
}

/// Waits until camera r1/front answers a status query through `session` (the daemon is up and
/// this session connected to it).
pub async fn ready(session: &zenoh::Session) {
    ready_camera(session, "hdf3d/r1/front/status").await
}

/// Waits until the status queryable `key` answers through `session`.
pub async fn ready_camera(session: &zenoh::Session, key: &str) {
    within("daemon ready", async {
        loop {
            if hdf3d::cli::status::query(session, key, None, 0.5)
                .await
                .is_ok()
            {
                break;
            }
        }
    })
    .await
}
