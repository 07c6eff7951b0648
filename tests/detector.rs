//! The YOLO detector end to end through the real ONNX Runtime (ORT_DYLIB_PATH, as `make test`
//! sets it).
//!
//! models/tiny-*.onnx come from scripts/models/make_tiny_models.py: constant predictions (one
//! score is the mean of the input) on a 64x64 input, so every detection below is derived by hand
//! from that script's ANCHORS table. The test image is 128x96, uniform grey 200: letterboxed to
//! 64x48 at gain 0.5 with 8 rows of padding on top, so original = (input - [0, 8]) / 0.5.
//! models/yolo11n-random-dyn.onnx (scripts/models/export_yolo11n.py) is YOLO11n with random
//! weights: only shapes are checked on it.

use std::path::{Path, PathBuf};

use hdf3d::detector::yolo::{ModelKind, YoloConfig, YoloDetector};
use hdf3d::detector::{Detection2D, Detector, DetectorError, LOCO_CLASSES};
use hdf3d::image::{PixelBox, RgbImage};

fn require_ort() {
    assert!(
        std::env::var_os("ORT_DYLIB_PATH").is_some_and(|p| !p.is_empty()),
        "ORT_DYLIB_PATH is not set: these tests run against the real ONNX Runtime library; \
         run `make test` or export ORT_DYLIB_PATH=$(scripts/fetch-ort.sh)"
    );
}

fn model(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("models")
        .join(name)
}

fn config(name: &str) -> YoloConfig {
    require_ort();
    let mut c = YoloConfig::new(model(name));
    c.runtime.intra_threads = 1;
    c
}

fn grey_image() -> RgbImage {
    RgbImage {
        width: 128,
        height: 96,
        rgb: vec![200; 128 * 96 * 3],
    }
}

fn run(config: &YoloConfig, image: &RgbImage) -> Vec<Detection2D> {
    let mut det = YoloDetector::new(config).unwrap();
    let mut out = Vec::new();
    det.detect_rgb(image, &mut out).unwrap();
    out
}

/// (class, score, box) of each detection.
fn summary(d: &[Detection2D]) -> Vec<(u32, f32, [f32; 4])> {
    d.iter()
        .map(|d| (d.class_id, d.score, d.box_xyxy))
        .collect()
}

/// Mean of the letterboxed input: 48 rows of 200 and 16 of padding 114, over 255.
const MEAN_SCORE: f32 = (48.0 * 200.0 + 16.0 * 114.0) / 64.0 / 255.0;

#[test]
fn tiny_detect_gives_the_known_detections() {
    let mut det = YoloDetector::new(&config("tiny-detect.onnx")).unwrap();
    assert_eq!(det.kind(), ModelKind::Detect);
    assert_eq!(det.input_size(), (64, 64));
    assert_eq!(det.class_names(), LOCO_CLASSES);
    let mut out = Vec::new();
    det.detect_rgb(&grey_image(), &mut out).unwrap();
    let s = summary(&out);
    assert_eq!(s.len(), 5, "{s:?}");
    // Anchor 6 (forklift 0.95) lies in the padding: mapped to zero height and dropped. Anchor 1
    // is suppressed by anchor 0; anchor 4 is below 0.25.
    assert_eq!(s[0], (0, 0.9, [30.0, 36.0, 50.0, 52.0]));
    assert_eq!(s[1], (1, 0.85, [32.0, 36.0, 52.0, 52.0]));
    assert_eq!((s[2].0, s[2].2), (1, [74.0, 18.0, 86.0, 30.0]));
    assert!(
        (s[2].1 - MEAN_SCORE).abs() < 1e-5,
        "{} vs {MEAN_SCORE}",
        s[2].1
    );
    assert_eq!(s[3], (2, 0.6, [100.0, 84.0, 128.0, 96.0]));
    assert_eq!(s[4], (4, 0.3, [92.0, 56.0, 108.0, 72.0]));
    assert_eq!(
        out[0].bbox,
        PixelBox {
            x1: 30,
            y1: 36,
            x2: 49,
            y2: 51
        }
    );
    assert_eq!(
        out[3].bbox,
        PixelBox {
            x1: 100,
            y1: 84,
            x2: 127,
            y2: 95
        }
    );
    assert!(out.iter().all(|d| d.mask.is_none()));

    // The same detector again (buffers reused), through the trait.
    let frame = hdf3d::frame::CameraFrame {
        rgb: grey_image(),
        ..Default::default()
    };
    let mut again = Vec::new();
    det.detect(&frame, &mut again).unwrap();
    assert_eq!(summary(&again), s);
}

#[test]
fn thresholds_and_iou_are_configurable() {
    let ids = |c: &YoloConfig| {
        summary(&run(c, &grey_image()))
            .iter()
            .map(|d| d.0)
            .collect::<Vec<_>>()
    };
    let mut c = config("tiny-detect.onnx");
    c.confidence = 0.65;
    assert_eq!(ids(&c), vec![0, 1, 1]);
    let mut c = config("tiny-detect.onnx");
    c.class_confidence.insert("stillage".into(), 0.5);
    c.class_confidence.insert("small_load_carrier".into(), 0.1);
    // small_load_carrier 0.2 now passes; stillage 0.3 does not.
    assert_eq!(ids(&c), vec![0, 1, 1, 2, 3]);
    let mut c = config("tiny-detect.onnx");
    c.iou = 0.9; // anchor 1 (IoU 0.82 with anchor 0) survives
    assert_eq!(ids(&c), vec![0, 1, 0, 1, 2, 4]);
    let mut c = config("tiny-detect.onnx");
    c.max_detections = 2;
    // NMS keeps the two best (anchor 6 and anchor 0); anchor 6 is then dropped in the padding.
    assert_eq!(ids(&c), vec![0]);
    let mut c = config("tiny-detect.onnx");
    c.class_confidence.insert("crate".into(), 0.5);
    assert!(matches!(YoloDetector::new(&c), Err(DetectorError::UnknownClass(n)) if n == "crate"));
    let mut c = config("tiny-detect.onnx");
    c.iou = 1.5;
    assert!(matches!(
        YoloDetector::new(&c),
        Err(DetectorError::Config(_))
    ));
}

#[test]
fn class_names_can_be_overridden_and_must_fit_the_model() {
    let mut c = config("tiny-detect.onnx");
    let names: Vec<String> = ["a", "b", "c", "d", "e"].map(String::from).to_vec();
    c.class_names = Some(names.clone());
    assert_eq!(YoloDetector::new(&c).unwrap().class_names(), names);
    c.class_names = Some(names[..4].to_vec());
    let e = YoloDetector::new(&c).unwrap_err();
    assert!(matches!(e, DetectorError::Model { .. }), "{e:?}");
    assert!(e.to_string().contains("9 rows"), "{e}");
}

#[test]
fn tiny_segment_decodes_the_known_masks() {
    let mut det = YoloDetector::new(&config("tiny-segment.onnx")).unwrap();
    assert_eq!(det.kind(), ModelKind::Segment { num_masks: 32 });
    let mut out = Vec::new();
    det.detect_rgb(&grey_image(), &mut out).unwrap();
    assert_eq!(out.len(), 5);
    for d in &out {
        let m = d.mask.as_ref().expect("segment models give masks");
        assert_eq!(m.data.len(), d.bbox.area());
    }
    // Forklift: prototype 0 is on left of proto column 5 = input x 20 = original x 40.
    let d = &out[0];
    assert_eq!(
        d.bbox,
        PixelBox {
            x1: 30,
            y1: 36,
            x2: 49,
            y2: 51
        }
    );
    let m = &d.mask.as_ref().unwrap().data;
    for (r, row) in m.chunks(d.bbox.width()).enumerate() {
        for (c, &v) in row.iter().enumerate() {
            assert_eq!(
                v,
                if d.bbox.x1 + c < 40 { 255 } else { 0 },
                "forklift mask at row {r} col {c}"
            );
        }
    }
    // Pallet: prototype 1 is on above proto row 8 = input y 32 = original y 48.
    let d = &out[1];
    assert_eq!(
        d.bbox,
        PixelBox {
            x1: 32,
            y1: 36,
            x2: 51,
            y2: 51
        }
    );
    let m = &d.mask.as_ref().unwrap().data;
    for (r, row) in m.chunks(d.bbox.width()).enumerate() {
        let expected = if d.bbox.y1 + r < 48 { 255 } else { 0 };
        assert!(
            row.iter().all(|&v| v == expected),
            "pallet mask row {r}: {row:?}"
        );
    }
    // Zero coefficients: sigmoid(0) = 0.5 is not above 0.5, so the masks are empty.
    for d in &out[2..] {
        assert!(d.mask.as_ref().unwrap().data.iter().all(|&v| v == 0));
    }
    // Masks off: boxes only.
    let mut c = config("tiny-segment.onnx");
    c.masks = false;
    let boxes = run(&c, &grey_image());
    assert_eq!(summary(&boxes), summary(&out));
    assert!(boxes.iter().all(|d| d.mask.is_none()));
}

/// The segment model's raw outputs for `image`, run outside the detector: `output0` and
/// `output1`, shapes and data.
fn raw_outputs(name: &str, image: &RgbImage) -> [(Vec<i64>, Vec<f32>); 2] {
    use hdf3d::detector::letterbox::{letterbox_chw_into, Letterbox, ResizeScratch};
    use hdf3d::detector::runtime::open_session;
    let c = config(name);
    let det = YoloDetector::new(&c).unwrap();
    let (w, h) = det.input_size();
    let lb = Letterbox::new(image.width, image.height, w, h).unwrap();
    let mut input = Vec::new();
    letterbox_chw_into(image, &lb, &mut ResizeScratch::default(), &mut input);
    let mut session = open_session(&c.runtime, &model(name)).unwrap();
    let t = ort::value::TensorRef::from_array_view(([1usize, 3, h, w], input.as_slice())).unwrap();
    let outputs = session.run(ort::inputs![t]).unwrap();
    ["output0", "output1"].map(|n| {
        let (shape, data) = outputs[n].try_extract_tensor::<f32>().unwrap();
        (shape.to_vec(), data.to_vec())
    })
}

#[test]
fn decoding_kept_outputs_gives_what_detect_rgb_gives() {
    let image = grey_image();
    let [(ps, pd), (qs, qd)] = raw_outputs("tiny-segment.onnx", &image);
    let mut det = YoloDetector::new(&config("tiny-segment.onnx")).unwrap();
    let mut whole = Vec::new();
    det.detect_rgb(&image, &mut whole).unwrap();
    let mut kept = Vec::new();
    det.decode_outputs(
        (image.width, image.height),
        (&ps, &pd),
        Some((&qs, &qd)),
        &mut kept,
    )
    .unwrap();
    assert_eq!(kept.len(), 5);
    assert_eq!(summary(&kept), summary(&whole));
    let masks = |d: &[Detection2D]| d.iter().map(|d| d.mask.clone()).collect::<Vec<_>>();
    assert_eq!(masks(&kept), masks(&whole));
    // Without prototypes: boxes only. Outputs of the wrong shape are errors, not panics.
    det.decode_outputs((image.width, image.height), (&ps, &pd), None, &mut kept)
        .unwrap();
    assert_eq!(summary(&kept), summary(&whole));
    assert!(kept.iter().all(|d| d.mask.is_none()));
    let short = &pd[..pd.len() - 1];
    assert!(matches!(
        det.decode_outputs((image.width, image.height), (&ps, short), None, &mut kept),
        Err(DetectorError::Runtime(_))
    ));
    assert!(matches!(
        det.decode_outputs(
            (image.width, image.height),
            (&ps, &pd),
            Some((&qs[..3], &qd)),
            &mut kept
        ),
        Err(DetectorError::Runtime(_))
    ));
    det.decode_outputs((image.width, image.height), (&ps, &pd), None, &mut kept)
        .unwrap();
    assert!(matches!(
        det.decode_outputs((0, 0), (&ps, &pd), None, &mut kept),
        Err(DetectorError::BadInput(_))
    ));
    assert!(kept.is_empty(), "an error leaves no stale detections");
}

#[test]
fn bad_images_and_models_are_errors() {
    let mut det = YoloDetector::new(&config("tiny-detect.onnx")).unwrap();
    let mut out = Vec::new();
    let bad = RgbImage {
        width: 10,
        height: 10,
        rgb: vec![0; 10],
    };
    assert!(matches!(
        det.detect_rgb(&bad, &mut out),
        Err(DetectorError::BadInput(_))
    ));
    assert!(matches!(
        det.detect_rgb(&RgbImage::default(), &mut out),
        Err(DetectorError::BadInput(_))
    ));

    let dir = tempfile::tempdir().unwrap();
    let mut c = config("tiny-detect.onnx");
    c.model = dir.path().join("missing.onnx");
    assert!(matches!(
        YoloDetector::new(&c),
        Err(DetectorError::Model { .. })
    ));
    let garbage = dir.path().join("garbage.onnx");
    std::fs::write(&garbage, b"\x08\x07 this is not an onnx model").unwrap();
    c.model = garbage;
    let e = YoloDetector::new(&c).unwrap_err();
    assert!(matches!(e, DetectorError::Model { .. }), "{e:?}");
    assert!(e.to_string().contains("garbage.onnx"), "{e}");
}

#[test]
fn yolo11n_runs_at_640_and_320() {
    let mut c = config("yolo11n-random-dyn.onnx");
    c.runtime.intra_threads = 2;
    // The standard Ultralytics dynamic export runs without a size: at 640, its default.
    let det = YoloDetector::new(&c).unwrap();
    assert_eq!(det.input_size(), (640, 640));
    drop(det);
    c.input_size = Some([100, 100]);
    assert!(matches!(
        YoloDetector::new(&c),
        Err(DetectorError::Config(_))
    ));
    // A size whose buffers cannot be allocated is refused, not attempted.
    for side in [100_000, 4128, 0] {
        c.input_size = Some([side, side]);
        let e = YoloDetector::new(&c).unwrap_err();
        assert!(
            matches!(&e, DetectorError::Config(m) if m.contains("4096")),
            "{side}: {e}"
        );
    }
    // A textured 640x480 image.
    let (w, h) = (640, 480);
    let rgb: Vec<u8> = (0..w * h * 3).map(|i| ((i * 7919) % 251) as u8).collect();
    let image = RgbImage {
        width: w,
        height: h,
        rgb,
    };
    for size in [640, 320] {
        c.input_size = Some([size, size]);
        let mut det = YoloDetector::new(&c).unwrap();
        assert_eq!(det.input_size(), (size, size));
        assert_eq!(det.class_names().len(), 80);
        let mut out = Vec::new();
        det.detect_rgb(&image, &mut out).unwrap();
        assert!(out.len() <= 300);
        assert!(out.windows(2).all(|p| p[0].score >= p[1].score));
        for d in &out {
            assert!(d.score > 0.25 && d.score <= 1.0);
            assert!(d.bbox.fits(w, h));
            let [x1, y1, x2, y2] = d.box_xyxy;
            assert!(
                0.0 <= x1 && x1 < x2 && x2 <= w as f32 && 0.0 <= y1 && y1 < y2 && y2 <= h as f32
            );
        }
    }
}

/// tests/fixtures/boxes-only.onnx (scripts/models/make_boxes_only_model.py): `output0 [1,4,8]`,
/// the box channels and no class channel, no `names` metadata.
#[test]
fn a_model_with_too_few_output_channels_says_so() {
    let mut c = config("tiny-detect.onnx");
    c.model = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/boxes-only.onnx");
    let e = YoloDetector::new(&c).unwrap_err();
    assert!(matches!(&e, DetectorError::Model { .. }), "{e:?}");
    let msg = e.to_string();
    assert!(
        msg.contains("output0 has 4 channels") && !msg.contains("names"),
        "{msg}"
    );
}
