//! Detector speed: pre-processing (letterbox + normalise), post-processing (decode + NMS) and
//! `session.run` for YOLO11n (random weights, models/yolo11n-random-dyn.onnx) at 640 and 320 on
//! the CPU, plus the whole `detect_rgb`. Goal: everything outside `session.run` under 5 % of it.
//!
//!     ORT_DYLIB_PATH=$(scripts/fetch-ort.sh) cargo bench --bench detector
//!
//! `shipped_seg`: the shipped segment model (models/hdf3d-yolo11n-seg.onnx, skipped when absent)
//! at its own fixed input size on **one** intra-op thread: `session.run` alone, and the whole
//! `detect_rgb` (letterbox, run, decode, NMS, masks) on a 640 x 480 `hdf3d synth` frame (the
//! demo recording's image 25), so that `detect_rgb - session_run` is everything outside
//! `session.run` (goal: <= 3 % of it); and those two parts alone, `preprocess_640x480` (the
//! letterbox into the input tensor) and `postprocess_640x480` (decode, NMS and masks on the
//! frame's outputs kept from one run), whose sum does not carry `session.run`'s noise.
//!
//! `HDF3D_BENCH_THREADS` sets ONNX Runtime's intra-op threads (default 0 = one per core).
//! Post-processing is measured on two outputs: the model's own (random weights: no anchor passes
//! 0.25, so this is decode alone) and a typical one with 40 objects, each predicted by a cluster
//! of 6 overlapping anchors (240 candidates, 80 boxes survive NMS), the rest below threshold.

use std::hint::black_box;
use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion};
use hdf3d::detector::letterbox::{letterbox_chw_into, Letterbox, ResizeScratch};
use hdf3d::detector::postprocess::{decode, nms, DecodeScratch, OutputLayout};
use hdf3d::detector::runtime::{open_session, RuntimeConfig};
use hdf3d::detector::yolo::{YoloConfig, YoloDetector};
use hdf3d::image::RgbImage;
use ort::value::TensorRef;

const NC: usize = 80;

fn image(width: usize, height: usize) -> RgbImage {
    let rgb = (0..width * height * 3)
        .map(|i| ((i * 7919) % 251) as u8)
        .collect();
    RgbImage { width, height, rgb }
}

fn threads() -> usize {
    std::env::var("HDF3D_BENCH_THREADS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0)
}

/// A typical output: 40 objects x 6 shifted anchors above threshold, everything else at 0.01.
fn typical_output(n: usize, size: f32) -> Vec<f32> {
    let rows = 4 + NC;
    let mut out = vec![0.01f32; rows * n];
    for i in 0..n {
        let (x, y) = (
            (i * 37 % 97) as f32 / 97.0 * size,
            (i * 53 % 89) as f32 / 89.0 * size,
        );
        out[i] = x;
        out[n + i] = y;
        out[2 * n + i] = 20.0;
        out[3 * n + i] = 30.0;
    }
    for obj in 0..40 {
        for k in 0..6 {
            let i = (obj * 6 + k) * (n / 240);
            out[i] = 15.0 + (obj % 8) as f32 * size / 9.0 + k as f32;
            out[n + i] = 15.0 + (obj / 8) as f32 * size / 6.0 + k as f32;
            out[(4 + obj % NC) * n + i] = 0.5 + 0.05 * k as f32;
        }
    }
    out
}

fn bench(c: &mut Criterion) {
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/yolo11n-random-dyn.onnx");
    let runtime = RuntimeConfig {
        intra_threads: threads(),
        ..RuntimeConfig::default()
    };
    let camera = image(1280, 720);
    for size in [640usize, 320] {
        let n = (size / 8).pow(2) + (size / 16).pow(2) + (size / 32).pow(2);
        let mut g = c.benchmark_group(format!("yolo11n_{size}"));

        // Pre-processing.
        let lb = Letterbox::new(camera.width, camera.height, size, size).unwrap();
        let (mut scratch, mut input) = (ResizeScratch::default(), Vec::new());
        g.bench_function("preprocess_1280x720", |b| {
            b.iter(|| letterbox_chw_into(black_box(&camera), &lb, &mut scratch, &mut input))
        });

        // session.run alone, on the pre-processed input.
        let mut session = open_session(&runtime, &model).expect("ORT_DYLIB_PATH and the model");
        let mut output0 = Vec::new();
        // Once outside the measurement, so that the output is there when a filter skips it.
        letterbox_chw_into(&camera, &lb, &mut scratch, &mut input);
        let mut run = |output0: &mut Vec<f32>| {
            let t =
                TensorRef::from_array_view(([1usize, 3, size, size], input.as_slice())).unwrap();
            let outputs = session.run(ort::inputs![t]).unwrap();
            let (_, data) = outputs[0].try_extract_tensor::<f32>().unwrap();
            output0.clear();
            output0.extend_from_slice(data);
        };
        run(&mut output0);
        g.bench_function("session_run", |b| b.iter(|| run(&mut output0)));
        assert_eq!(output0.len(), (4 + NC) * n);

        // Post-processing.
        let layout = OutputLayout {
            num_classes: NC,
            num_masks: 0,
            num_anchors: n,
        };
        let thresholds = vec![0.25f32; NC];
        let (mut ds, mut cands) = (DecodeScratch::default(), Vec::new());
        decode(&output0, &layout, &thresholds, &mut ds, &mut cands);
        let random_candidates = cands.len();
        g.bench_function("postprocess_random_weights", |b| {
            b.iter(|| {
                decode(
                    black_box(&output0),
                    &layout,
                    &thresholds,
                    &mut ds,
                    &mut cands,
                );
                nms(&mut cands, 0.7, 300, true);
            })
        });
        let typical = typical_output(n, size as f32);
        g.bench_function("postprocess_typical", |b| {
            b.iter(|| {
                decode(
                    black_box(&typical),
                    &layout,
                    &thresholds,
                    &mut ds,
                    &mut cands,
                );
                nms(&mut cands, 0.7, 300, true);
            })
        });
        eprintln!(
            "yolo11n_{size}: random-weight output has {random_candidates} candidates above 0.25; typical keeps {}",
            cands.len()
        );

        // The whole detector.
        let mut config = YoloConfig::new(&model);
        config.runtime = runtime.clone();
        config.input_size = Some([size, size]);
        let mut det = YoloDetector::new(&config).unwrap();
        let mut out = Vec::new();
        g.bench_function("detect_rgb_1280x720", |b| {
            b.iter(|| det.detect_rgb(black_box(&camera), &mut out).unwrap())
        });
        g.finish();
    }
}

/// A 640 x 480 synthetic warehouse frame: what the camera gives the detector.
fn warehouse_frame() -> RgbImage {
    use hdf3d::synth::{build_family_scene, Family, FrameGenerator, LayoutParams, SensorKind};
    // The demo recording's image 25 (`hdf3d synth --scenes 1 --images 40 --seed 7 --sensor
    // kinect`): a forklift, pallets and a stillage in an aisle.
    let scene = build_family_scene(Family::Aisle, 7, 1, &LayoutParams { images: 40 });
    let mut gen = FrameGenerator::new(640, 480, SensorKind::Kinect);
    let mut rng = hdf3d::synth::rng::Rng::new(1);
    gen.generate(&scene, 25, 40, &mut rng);
    RgbImage {
        width: 640,
        height: 480,
        rgb: gen.rgb.clone(),
    }
}

fn bench_shipped(c: &mut Criterion) {
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/hdf3d-yolo11n-seg.onnx");
    if !model.exists() {
        eprintln!("shipped_seg: {} not found, skipped", model.display());
        return;
    }
    let runtime = RuntimeConfig {
        intra_threads: 1,
        ..RuntimeConfig::default()
    };
    let mut config = YoloConfig::new(&model);
    config.runtime = runtime.clone();
    let mut det = YoloDetector::new(&config).unwrap();
    let (w, h) = det.input_size();
    let frame = warehouse_frame();
    let mut out = Vec::new();
    det.detect_rgb(&frame, &mut out).unwrap();
    eprintln!(
        "shipped_seg: input {w}x{h}, {} detections on the frame, {} with masks",
        out.len(),
        out.iter().filter(|d| d.mask.is_some()).count()
    );
    let mut g = c.benchmark_group(format!("shipped_seg_{w}x{h}"));
    let lb = Letterbox::new(frame.width, frame.height, w, h).unwrap();
    let (mut scratch, mut input) = (ResizeScratch::default(), Vec::new());
    letterbox_chw_into(&frame, &lb, &mut scratch, &mut input);
    let mut session = open_session(&runtime, &model).unwrap();
    g.bench_function("session_run", |b| {
        b.iter(|| {
            let t = TensorRef::from_array_view(([1usize, 3, h, w], input.as_slice())).unwrap();
            let outputs = session.run(ort::inputs![t]).unwrap();
            black_box(outputs.len());
        })
    });
    g.bench_function("detect_rgb_640x480", |b| {
        b.iter(|| det.detect_rgb(black_box(&frame), &mut out).unwrap())
    });
    // The two parts outside `session.run`, each alone: the letterbox into the input tensor,
    // and decode + NMS + masks on this frame's outputs, kept from one run.
    g.bench_function("preprocess_640x480", |b| {
        b.iter(|| letterbox_chw_into(black_box(&frame), &lb, &mut scratch, &mut input))
    });
    let t = TensorRef::from_array_view(([1usize, 3, h, w], input.as_slice())).unwrap();
    let outputs = session.run(ort::inputs![t]).unwrap();
    let [(ps, pd), (qs, qd)] = ["output0", "output1"].map(|n| {
        let (shape, data) = outputs[n].try_extract_tensor::<f32>().unwrap();
        (shape.to_vec(), data.to_vec())
    });
    drop(outputs);
    g.bench_function("postprocess_640x480", |b| {
        b.iter(|| {
            det.decode_outputs(
                (frame.width, frame.height),
                (&ps, black_box(&pd)),
                Some((&qs, &qd)),
                &mut out,
            )
            .unwrap()
        })
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).warm_up_time(std::time::Duration::from_secs(1)).measurement_time(std::time::Duration::from_secs(4));
    targets = bench, bench_shipped
}
criterion_main!(benches);
