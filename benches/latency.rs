//! Frame in -> detections received, on loopback: the real daemon (`daemon::run_with_sources`)
//! on a 640x480 in-memory frame with three ground-truth boxes played at 100 Hz, a subscriber in
//! the same process connected over tcp/127.0.0.1 (multicast scouting off). Latency is the
//! subscriber's receive time minus the frame's capture stamp (set by the source as the frame
//! enters the pipeline). Prints p50 / p99 over every received frame and the bytes per detection
//! on the wire.
//!
//! `cargo bench --bench latency`

use std::future::IntoFuture;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use hdf3d::daemon::config::{CameraConfig, DaemonConfig, Settings, SourceConfig};
use hdf3d::frame::{CameraFrame, GroundTruthBox};
use hdf3d::geometry::Intrinsics;
use hdf3d::image::{DepthImage, PixelBox};
use hdf3d::source::{unix_now_ns, FrameSource, MemorySource};
use hdf3d::transport::session::Role;
use hdf3d::transport::SessionOptions;

/// 640x480, background at 6 m, a pallet at 2 m, a stillage at 3.5 m and a small load carrier at
/// 1.5 m; each ground-truth box 8 pixels wider than the object so the filter has background to
/// remove.
fn frame() -> CameraFrame {
    let (w, h) = (640, 480);
    let objects = [
        ("pallet", (100, 300, 300, 380), 2.0),
        ("stillage", (350, 150, 550, 400), 3.5),
        ("small_load_carrier", (250, 100, 330, 160), 1.5),
    ];
    let depth = DepthImage::metres_from_fn(w, h, |u, v| {
        let mut d = 6.0 + 0.001 * (u as f64);
        for (_, (x1, y1, x2, y2), z) in objects {
            if (x1..=x2).contains(&u) && (y1..=y2).contains(&v) {
                d = z + 0.0005 * ((u + v) % 20) as f64;
            }
        }
        d as f32
    });
    CameraFrame {
        depth,
        intrinsics: Some(Intrinsics {
            fx: 525.0,
            fy: 525.0,
            cx: 319.5,
            cy: 239.5,
        }),
        ground_truth: Some(
            objects
                .iter()
                .enumerate()
                .map(|(i, (name, (x1, y1, x2, y2), _))| GroundTruthBox {
                    gt_idx: i,
                    class_name: name.to_string(),
                    bbox: PixelBox {
                        x1: x1 - 8,
                        y1: y1 - 8,
                        x2: x2 + 8,
                        y2: (y2 + 8).min(h - 1),
                    },
                })
                .collect(),
        ),
        ..Default::default()
    }
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    let i = ((p * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len()) - 1;
    sorted[i]
}

fn latency(c: &mut Criterion) {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let ep = format!("tcp/127.0.0.1:{port}");
    let state = tempfile::tempdir().unwrap();
    let config = DaemonConfig {
        prefix: "hdf3d".into(),
        state_file: state.path().join("state.json"),
        onnxruntime_library: None,
        zenoh: SessionOptions {
            config_file: None,
            listen: Some(vec![ep.clone()]),
            connect: Some(vec![]),
        },
        foxglove: None,
        images: Default::default(),
        ros2: Default::default(),
        cameras: vec![CameraConfig {
            robot: "bench".into(),
            camera: "cam".into(),
            detector: "ground_truth".into(),
            detector_input_size: None,
            yolo: None,
            source: SourceConfig::Recorded {
                dataset: "(in memory)".into(),
                split: "test".into(),
                scene: None,
                rate_hz: 100.0,
                looping: true,
            },
            settings: Settings::default(),
            ros2_output: Default::default(),
            tracking: Default::default(),
            output_frame: Default::default(),
        }],
        robots: Vec::new(),
    };
    let source: Box<dyn FrameSource> =
        Box::new(MemorySource::new(vec![frame()], None, 100.0, true));
    let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
    let daemon = rt.spawn(hdf3d::daemon::run_with_sources(
        config,
        vec![source],
        async {
            let _ = stop_rx.await;
        },
    ));
    let client = SessionOptions {
        config_file: None,
        listen: Some(vec![]),
        connect: Some(vec![ep]),
    };
    let session = rt
        .block_on(hdf3d::transport::open(&client, Role::Client))
        .unwrap();
    let sub = rt
        .block_on(
            session
                .declare_subscriber("hdf3d/bench/cam/detections")
                .into_future(),
        )
        .unwrap();
    let recv = |sub: &zenoh::pubsub::Subscriber<
        zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>,
    >|
     -> (f64, usize, usize) {
        let s: zenoh::sample::Sample = rt
            .block_on(async {
                tokio::time::timeout(Duration::from_secs(10), sub.recv_async()).await
            })
            .expect("a frame within 10 s")
            .unwrap();
        let now = unix_now_ns();
        let bytes = s.payload().to_bytes();
        let f = hdf3d::wire::decode_frame(&bytes).unwrap();
        let w = hdf3d::wire::frame_to_wire(&f).unwrap();
        let det_bytes: usize = w
            .detections
            .iter()
            .map(hdf3d::wire::detection_wire_len)
            .sum();
        (
            now.saturating_sub(f.capture_time_ns) as f64 / 1e3,
            f.detections.len(),
            det_bytes,
        )
    };
    for _ in 0..50 {
        recv(&sub);
    }
    let mut samples_us = Vec::new();
    let (mut dets, mut det_bytes) = (0usize, 0usize);
    let mut group = c.benchmark_group("daemon");
    group
        .sample_size(20)
        .measurement_time(Duration::from_secs(3));
    group.bench_function("frame_in_to_detections_received_640x480_3_boxes", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                let (us, n, bytes) = recv(&sub);
                samples_us.push(us);
                dets += n;
                det_bytes += bytes;
                total += Duration::from_secs_f64(us / 1e6);
            }
            total
        })
    });
    group.finish();
    samples_us.sort_by(f64::total_cmp);
    println!(
        "frame in -> detections received (loopback, {} frames): p50 {:.0} us, p99 {:.0} us; {:.1} bytes per detection ({} detections)",
        samples_us.len(),
        percentile(&samples_us, 0.50),
        percentile(&samples_us, 0.99),
        det_bytes as f64 / dets.max(1) as f64,
        dets
    );
    let _ = stop_tx.send(());
    rt.block_on(daemon).unwrap().unwrap();
    drop(sub);
    let _ = rt.block_on(session.close().into_future());
}

criterion_group!(benches, latency);
criterion_main!(benches);
