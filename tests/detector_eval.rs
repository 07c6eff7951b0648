//! `eval::detected` with the tiny known-output models through the real ONNX Runtime: detector
//! regions matched to ground truth, the filter on boxes, on segment masks and on ground-truth
//! masks (oracle), and box / mask AP@50 (hand-computed below).
//!
//! The recording is written here: a 128x96 frame, RGB grey 200 (so the tiny models give the
//! detections listed in tests/detector.rs), a wall at 6 m and three instances:
//! - forklift: box x 30..=49, y 36..=51 (= the tiny model's forklift box), visible mask its left
//!   14 columns (x 30..=43, 224 px) at 2 m;
//! - pallet: box and mask x 74..=85, y 18..=29 (= the model's 0.7 pallet box) at 2.5 m;
//! - small_load_carrier: x 5..=14, y 5..=14 at 3 m; the model has no such detection.

use std::collections::BTreeMap;
use std::path::Path;

use hdf3d::detector::yolo::{YoloConfig, YoloDetector};
use hdf3d::detector::Detector;
use hdf3d::eval::detected::{evaluate_detected, RoiSource};
use hdf3d::eval::{EvalConfig, Selection};
use hdf3d::geometry::floor::RansacParams;
use hdf3d::geometry::Intrinsics;
use hdf3d::image::RgbImage;
use hdf3d::perception::Settings;
use hdf3d::recording::writer::{mask_box_and_count, DatasetWriter, FrameToWrite, InstanceToWrite};
use hdf3d::recording::{Dataset, GtInfo, GtPose, SceneCamera};

const W: usize = 128;
const H: usize = 96;

fn write_dataset(root: &Path) {
    let classes = BTreeMap::from([
        (1, "forklift".to_string()),
        (2, "pallet".to_string()),
        (4, "small_load_carrier".to_string()),
    ]);
    let writer = DatasetWriter::create(root, &classes, None, None).unwrap();
    let mut scene = writer.scene("test", 1).unwrap();
    let mut raw = vec![6000u16; W * H];
    let objects = [
        (1u32, (30, 49, 36, 51), (30, 43), 2000u16),
        (2, (74, 85, 18, 29), (74, 85), 2500),
        (4, (5, 14, 5, 14), (5, 14), 3000),
    ];
    let mut masks = Vec::new();
    for &(_, (_, _, y1, y2), (mx1, mx2), depth) in &objects {
        let mut mask = vec![0u8; W * H];
        for v in y1..=y2 {
            for u in mx1..=mx2 {
                raw[v * W + u] = depth;
                mask[v * W + u] = 255;
            }
        }
        masks.push(mask);
    }
    let instances: Vec<InstanceToWrite> = objects
        .iter()
        .zip(&masks)
        .map(|(&(obj_id, (x1, x2, y1, y2), _, depth), mask)| {
            let (bbox, count) = mask_box_and_count(mask, W);
            InstanceToWrite {
                pose: GtPose {
                    obj_id,
                    cam_r_m2c: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
                    cam_t_m2c_mm: [0.0, 0.0, f64::from(depth)],
                    inst_id: None,
                    vel_w_mps: None,
                },
                info: GtInfo {
                    bbox_obj: bbox,
                    bbox_visib: [
                        x1 as i64,
                        y1 as i64,
                        (x2 - x1 + 1) as i64,
                        (y2 - y1 + 1) as i64,
                    ],
                    px_count_all: count,
                    px_count_valid: count,
                    px_count_visib: count,
                    visib_fract: 1.0,
                },
                mask_visib: Some(mask),
            }
        })
        .collect();
    let rgb = RgbImage {
        width: W,
        height: H,
        rgb: vec![200; W * H * 3],
    };
    let camera = SceneCamera {
        intrinsics: Intrinsics {
            fx: 100.0,
            fy: 100.0,
            cx: 63.5,
            cy: 47.5,
        },
        depth_scale: 1.0,
        cam_r_w2c: None,
        cam_t_w2c_mm: None,
        time_s: None,
    };
    scene
        .write_frame(
            0,
            &FrameToWrite {
                rgb: &rgb,
                depth_raw: &raw,
                camera,
                instances: Some(&instances),
            },
        )
        .unwrap();
    scene.finish().unwrap();
}

fn detector(model: &str) -> YoloDetector {
    assert!(
        std::env::var_os("ORT_DYLIB_PATH").is_some_and(|p| !p.is_empty()),
        "ORT_DYLIB_PATH is not set: run `make test` or export ORT_DYLIB_PATH=$(scripts/fetch-ort.sh)"
    );
    let mut c = YoloConfig::new(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("models")
            .join(model),
    );
    c.runtime.intra_threads = 1;
    YoloDetector::new(&c).unwrap()
}

fn config() -> EvalConfig {
    EvalConfig {
        selection: Selection::default(),
        // What `hdf3d eval` runs: the daemon's settings, every detection and estimate scored.
        settings: Settings {
            pose: hdf3d::geometry::PoseMode::Paper,
            min_score: 0.0,
            min_points: 2,
            ..Settings::default()
        },
        ransac: RansacParams::default(),
        dump_masks: None,
    }
}

#[test]
fn detector_boxes_masks_and_ap() {
    let dir = tempfile::tempdir().unwrap();
    write_dataset(dir.path());
    let ds = Dataset::open(dir.path()).unwrap();

    // Detect model, boxes.
    let mut det = detector("tiny-detect.onnx");
    let (r, stats) = evaluate_detected(
        &ds,
        &config(),
        Some(&mut det as &mut dyn Detector),
        RoiSource::Box,
        None,
        |_, _| Ok(()),
    )
    .unwrap();
    assert_eq!(stats.instances, 3);
    assert_eq!(
        (r.detections, r.unmatched_detections, r.missed_instances),
        (5, 3, 1)
    );
    let ap = r.box_ap50.as_ref().unwrap();
    // forklift: one TP. pallet: FP (0.85, elsewhere) then TP (0.7): precision 0.5 at every
    // recall threshold. small_load_carrier: missed, 0. pallet_truck, stillage: no ground truth.
    assert_eq!(ap.per_class["forklift"], Some(1.0));
    assert_eq!(ap.per_class["pallet"], Some(0.5));
    assert_eq!(ap.per_class["small_load_carrier"], Some(0.0));
    assert_eq!(ap.per_class["pallet_truck"], None);
    assert_eq!(ap.mean, Some(0.5));
    assert!(r.mask_ap50.is_none());
    let f = &r.filter;
    assert_eq!(
        (f.overall.entries, f.overall.fp, f.overall.empty_masks),
        (3, 1, 1)
    );
    // The filter on the forklift box keeps the 2 m part (the mask) exactly; the pallet box is
    // all pallet.
    assert_eq!(f.per_class["forklift"].mean_iou, 1.0);
    assert_eq!(f.per_class["pallet"].mean_iou, 1.0);
    assert_eq!(f.per_class["small_load_carrier"].mean_iou, 0.0);

    // Segment model, filter on the masks: the forklift mask is x < 40 (160 of the 224 object
    // pixels); the pallet's is empty (zero coefficients), so nothing is kept.
    let mut det = detector("tiny-segment.onnx");
    let (r, _) = evaluate_detected(
        &ds,
        &config(),
        Some(&mut det as &mut dyn Detector),
        RoiSource::Mask,
        None,
        |_, _| Ok(()),
    )
    .unwrap();
    let m = r.mask_ap50.as_ref().unwrap();
    assert_eq!(m.per_class["forklift"], Some(1.0), "{m:?}");
    assert_eq!(m.per_class["pallet"], Some(0.0));
    assert_eq!(m.mean, Some(1.0 / 3.0));
    assert_eq!(r.box_ap50.as_ref().unwrap().mean, Some(0.5));
    let f = &r.filter;
    assert!((f.per_class["forklift"].mean_iou - 160.0 / 224.0).abs() < 1e-12);
    assert_eq!(f.per_class["pallet"].empty_masks, 1);

    // Oracle segmenter: ground-truth boxes narrowed by the ground-truth masks.
    let (r, _) = evaluate_detected(
        &ds,
        &config(),
        None,
        RoiSource::GroundTruthMask,
        None,
        |_, _| Ok(()),
    )
    .unwrap();
    assert!(r.box_ap50.is_none() && r.mask_ap50.is_none());
    assert_eq!(r.filter.overall.mean_iou, 1.0);
    assert_eq!(r.filter.overall.entries, 3);
}
