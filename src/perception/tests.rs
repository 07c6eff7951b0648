//! Tests of the perception core: the per-box chain (filter, floor removal, height window, pose,
//! thresholds), depth in either pixel type, the compiled settings, and every frame the core
//! refuses. The daemon's pipeline and `eval` drive this same code (their identity is tested in
//! `eval::tests`).

use super::*;
use crate::detections::BoxMask;
use crate::detector::LOCO_CLASSES;
use crate::frame::GroundTruthBox;
use crate::geometry::amodal::default_priors;
use crate::geometry::amodal::tests::{
    axis_error_deg, floor_slab, own_mask, pallet_on_floor, racked_pallet, render, truth, Cam,
    Solid, K,
};
use crate::geometry::{PoseMode, HEIGHT_TRIM_TOLERANCE_M};
use crate::image::RgbImage;

pub(crate) fn loco() -> Vec<String> {
    LOCO_CLASSES.iter().map(|s| s.to_string()).collect()
}

fn compiled(s: Settings) -> Compiled {
    Compiled::new(s, &loco()).unwrap()
}

/// A 40x30 frame: background at 4 m, a 10x10 "pallet" at 2 m at columns 10..=19, rows
/// 10..=19, its ground-truth box two pixels wider on each side. Raw 16-bit millimetres.
pub(crate) fn tiny_frame() -> CameraFrame {
    let (w, h) = (40, 30);
    let raw = (0..w * h)
        .map(|i| {
            let (u, v) = (i % w, i / w);
            let inside = (10..20).contains(&u) && (10..20).contains(&v);
            if inside {
                2000
            } else {
                4000
            }
        })
        .collect();
    CameraFrame {
        seq: 0,
        capture_time_ns: 1,
        rgb: Default::default(),
        depth: DepthImage::from_raw_u16(w, h, raw, 1.0).unwrap(),
        intrinsics: Some(Intrinsics {
            fx: 50.0,
            fy: 50.0,
            cx: 20.0,
            cy: 15.0,
        }),
        frame_id: String::new(),
        world_from_camera: None,
        floor_from_extrinsics: None,
        ground_truth: Some(vec![GroundTruthBox {
            gt_idx: 0,
            class_name: "pallet".into(),
            bbox: PixelBox {
                x1: 8,
                y1: 8,
                x2: 21,
                y2: 21,
            },
        }]),
    }
}

/// One detection of `class_id` on `bbox`.
fn det(class_id: u32, bbox: PixelBox) -> Detection2D {
    Detection2D {
        class_id,
        score: 0.9,
        box_xyxy: [
            bbox.x1 as f32,
            bbox.y1 as f32,
            bbox.x2 as f32 + 1.0,
            bbox.y2 as f32 + 1.0,
        ],
        bbox,
        mask: None,
    }
}

fn pallet_box() -> PixelBox {
    PixelBox {
        x1: 8,
        y1: 8,
        x2: 21,
        y2: 21,
    }
}

fn run(frame: &CameraFrame, dets: &[Detection2D], s: Settings) -> Vec<Detection3D> {
    let mut out = Vec::new();
    Perception::new()
        .process(frame, dets, &compiled(s), &mut out)
        .unwrap();
    out
}

#[test]
fn a_box_becomes_a_filtered_3d_detection() {
    let s = Settings {
        pose: PoseMode::Paper,
        default: HdfParams {
            resolution: 10.0,
            ..Default::default()
        },
        ..Default::default()
    };
    let out = run(&tiny_frame(), &[det(1, pallet_box())], s);
    assert_eq!(out.len(), 1);
    // Only the 100 pallet pixels at 2 m survive the filter.
    assert_eq!(out[0].pose.points, 100);
    assert_eq!(out[0].pose.center_m[2], 2.0);
    assert_eq!((out[0].class_id, out[0].score), (1, 0.9));
}

#[test]
fn raw_and_metric_depth_of_one_scene_give_the_same_detections() {
    let raw = tiny_frame();
    let metres: Vec<f32> = raw
        .depth
        .to_metres()
        .into_iter()
        .map(|m| m as f32)
        .collect();
    let metric = CameraFrame {
        depth: DepthImage::from_metres(40, 30, metres).unwrap(),
        ..tiny_frame()
    };
    for pose in [PoseMode::Paper, PoseMode::Oriented] {
        for resolution in [1.0, 10.0, 100.0] {
            let s = Settings {
                pose,
                default: HdfParams {
                    resolution,
                    ..Default::default()
                },
                ..Default::default()
            };
            let d = [det(1, pallet_box())];
            assert_eq!(run(&raw, &d, s.clone()), run(&metric, &d, s));
        }
    }
}

#[test]
fn per_class_parameters_are_looked_up_by_class_id() {
    // Resolution 0.1: one bin below 5 m, everything kept; the pallet class at 10 bins a metre
    // keeps only the pallet.
    let mut s = Settings {
        default: HdfParams {
            resolution: 0.1,
            ..Default::default()
        },
        ..Settings::default()
    };
    s.classes.insert(
        "pallet".into(),
        HdfParams {
            resolution: 10.0,
            ..Default::default()
        },
    );
    let out = run(
        &tiny_frame(),
        &[det(0, pallet_box()), det(1, pallet_box())],
        s,
    );
    assert_eq!(out[0].pose.points, pallet_box().area());
    assert_eq!(out[1].pose.points, 100);
}

#[test]
fn min_score_and_min_points() {
    let frame = tiny_frame();
    let mut low = det(1, pallet_box());
    low.score = 0.1;
    assert!(run(&frame, &[low], Settings::default()).is_empty());
    let s = Settings {
        min_points: 1000,
        ..Default::default()
    };
    assert!(run(&frame, &[det(1, pallet_box())], s).is_empty());
    // Fewer than two points make no box with a size: refused.
    for min_points in [0, 1] {
        let s = Settings {
            min_points,
            ..Default::default()
        };
        assert_eq!(Compiled::new(s, &loco()).unwrap_err().field, "min_points");
    }
    // No reading in the box: nothing to publish.
    let mut hole = tiny_frame();
    hole.depth = DepthImage::from_raw_u16(40, 30, vec![0; 1200], 1.0).unwrap();
    assert!(run(&hole, &[det(1, pallet_box())], Settings::default()).is_empty());
}

#[test]
fn a_mask_narrows_the_box() {
    // The mask keeps the box's top-left 4x4 of the pallet only.
    let b = pallet_box();
    let mut mask = vec![0u8; b.area()];
    for r in 2..6 {
        for c in 2..6 {
            mask[r * b.width() + c] = 255;
        }
    }
    let mut d = det(1, b);
    d.mask = Some(BoxMask { data: mask });
    let out = run(&tiny_frame(), &[d], Settings::default());
    assert_eq!(out[0].pose.points, 16);
}

/// The intrinsics of the 40x30 frames below: f = 20 px, centre (20, 15).
fn level_camera() -> Intrinsics {
    Intrinsics {
        fx: 20.0,
        fy: 20.0,
        cx: 20.0,
        cy: 15.0,
    }
}

/// A 40x30 frame from a level camera 1 m above the floor (f = 20 px): a wall at 8 m, a
/// "forklift" face at 3 m on columns 10..=29 down to the floor (rows 0..=21), the floor in
/// front of it.
fn frame_with_floor() -> CameraFrame {
    let (w, h) = (40, 30);
    let k = level_camera();
    let depth = DepthImage::metres_from_fn(w, h, |u, v| {
        // The floor (Y = 1 m) seen at row v lies at Z = fy * 1 m / (v - cy).
        let floor = (v as f64 > k.cy).then(|| k.fy / (v as f64 - k.cy));
        let object = (10..30).contains(&u).then_some(3.0);
        [floor, object, Some(8.0)]
            .into_iter()
            .flatten()
            .fold(f64::INFINITY, f64::min) as f32
    });
    CameraFrame {
        intrinsics: Some(k),
        depth,
        ..tiny_frame()
    }
}

fn forklift_box() -> PixelBox {
    PixelBox {
        x1: 10,
        y1: 5,
        x2: 29,
        y2: 29,
    }
}

#[test]
fn floor_removal_keeps_the_object_not_the_floor() {
    let frame = frame_with_floor();
    let d = [det(0, forklift_box())];
    let mut core = Perception::new();
    let mut out = Vec::new();
    // Paper mode: the object is the farthest bin, so ignore_bg keeps the floor.
    let paper_settings = Settings {
        pose: PoseMode::Paper,
        ..Settings::default()
    };
    core.process(&frame, &d, &compiled(paper_settings), &mut out)
        .unwrap();
    let paper = out[0].pose;
    assert!(paper.center_m[2] < 2.9, "{paper:?}");
    let on = |mode: FloorMode, classes: &[&str]| {
        compiled(Settings {
            pose: PoseMode::Paper,
            floor: FloorSettings {
                mode,
                margin_m: 0.03,
                classes: classes.iter().map(|c| c.to_string()).collect(),
                ..FloorSettings::default()
            },
            mounting: crate::geometry::Mounting::height_pitch(1.0, 0.0),
            ..Settings::default()
        })
    };
    let r = core
        .process(
            &frame,
            &d,
            &on(FloorMode::Mounting, &["forklift"]),
            &mut out,
        )
        .unwrap();
    let pose = out[0].pose;
    // Rows 5..=21 of the face, 20 columns: the floor rows are left out.
    assert_eq!(pose.points, 17 * 20, "{pose:?}");
    assert!((pose.center_m[2] - 3.0).abs() < 1e-6);
    assert!(!r.no_floor);
    // The same plane from the frame's extrinsics.
    let mut with_ext = frame_with_floor();
    with_ext.floor_from_extrinsics = Some(FloorPlane::from_height_pitch(1.0, 0.0).unwrap());
    core.process(
        &with_ext,
        &d,
        &on(FloorMode::Extrinsics, &["forklift"]),
        &mut out,
    )
    .unwrap();
    assert_eq!(out[0].pose, pose);
    // Without extrinsics: filtered without floor removal, and said so.
    let r = core
        .process(
            &frame,
            &d,
            &on(FloorMode::Extrinsics, &["forklift"]),
            &mut out,
        )
        .unwrap();
    assert!(r.no_floor);
    assert_eq!(out[0].pose, paper);
    // Not for a class that is not listed.
    let r = core
        .process(
            &frame,
            &d,
            &on(FloorMode::Mounting, &["pallet_truck"]),
            &mut out,
        )
        .unwrap();
    assert_eq!(out[0].pose, paper);
    assert!(!r.no_floor);
    // RANSAC finds no floor in a frame without one: filtered without it, and said so.
    let flat = tiny_frame();
    let r = core
        .process(
            &flat,
            &[det(0, pallet_box())],
            &on(FloorMode::Ransac, &["forklift"]),
            &mut out,
        )
        .unwrap();
    assert!(r.no_floor);
    assert_eq!(out.len(), 1);
}

#[test]
fn floor_removal_with_a_mask_reads_their_intersection() {
    let frame = frame_with_floor();
    let b = forklift_box();
    // The mask: the box's left half.
    let mask: Vec<u8> = (0..b.area())
        .map(|i| if i % b.width() < 10 { 255 } else { 0 })
        .collect();
    let mut d = det(0, b);
    d.mask = Some(BoxMask { data: mask });
    let s = Settings {
        floor: FloorSettings {
            mode: FloorMode::Mounting,
            classes: vec!["forklift".into()],
            ..FloorSettings::default()
        },
        ..Settings::default()
    };
    let out = run(&frame, &[d], s);
    assert_eq!(out[0].pose.points, 17 * 10);
}

#[test]
fn a_height_window_keeps_one_pallet_of_a_stack() {
    // Three pallets at 2 m; the box is drawn around the middle one (rows 48..=55).
    let (depth, k, bbox) = crate::geometry::stack::tests::stacked_pallets();
    let frame = CameraFrame {
        depth,
        intrinsics: Some(k),
        ..tiny_frame()
    };
    let d = [det(1, bbox)];
    assert_eq!(run(&frame, &d, Settings::default())[0].pose.points, 10 * 60);
    let s = Settings {
        height_windows: [("pallet".to_string(), 0.15)].into_iter().collect(),
        ..Settings::default()
    };
    let pose = run(&frame, &d, s)[0].pose;
    assert_eq!(pose.points, 8 * 60);
    // The middle pallet's rows 48..=55: Y from -0.04 to 0.10 m.
    assert!((pose.center_m[1] - 0.03).abs() < 1e-6, "{pose:?}");
}

#[test]
fn the_inspection_hook_sees_every_filtered_box_and_its_kept_pixels() {
    let frame = tiny_frame();
    let s = compiled(Settings {
        default: HdfParams {
            resolution: 10.0,
            ..Default::default()
        },
        min_points: 150,
        ..Default::default()
    });
    let mut seen = Vec::new();
    let mut out = Vec::new();
    Perception::new()
        .process_with(&frame, &[det(1, pallet_box())], &s, &mut out, |b| {
            let mut n = 0;
            b.for_each_kept(|u, v| {
                assert!((10..20).contains(&u) && (10..20).contains(&v));
                n += 1;
            });
            seen.push((b.index, n, b.published, b.pose.map(|p| p.points)));
        })
        .unwrap();
    // 100 points: estimated, but under min_points, so not published.
    assert_eq!(seen, vec![(0, 100, false, Some(100))]);
    assert!(out.is_empty());
}

#[test]
fn bad_frames_are_refused_whole_with_the_frame_named() {
    let mut core = Perception::new();
    let s = compiled(Settings::default());
    let mut out = vec![];
    let mut err = |frame: &CameraFrame, dets: &[Detection2D]| {
        let e = core.process(frame, dets, &s, &mut out).unwrap_err();
        assert!(out.is_empty());
        assert!(e.to_string().contains("frame 5"), "{e}");
        e
    };
    let mut f = tiny_frame();
    f.seq = 5;
    let good = det(1, pallet_box());
    // A class id beyond the table, after a good detection: nothing is published.
    let e = err(&f, &[good.clone(), det(9, pallet_box())]);
    assert!(matches!(
        e,
        PerceptionError::UnknownClass {
            index: 1,
            class_id: 9,
            ..
        }
    ));
    // A mask of the wrong length.
    let mut masked = good.clone();
    masked.mask = Some(BoxMask { data: vec![255; 3] });
    let e = err(&f, &[masked]);
    assert!(matches!(
        e,
        PerceptionError::MaskLength {
            expected: 196,
            got: 3,
            ..
        }
    ));
    // A box outside the image.
    let outside = det(
        1,
        PixelBox {
            x1: 30,
            y1: 20,
            x2: 45,
            y2: 25,
        },
    );
    assert!(matches!(
        err(&f, &[outside]),
        PerceptionError::BoxOutside { .. }
    ));
    // RGB and depth of different sizes.
    let mut sized = f.clone();
    sized.rgb = RgbImage {
        width: 20,
        height: 15,
        rgb: vec![0; 20 * 15 * 3],
    };
    assert!(matches!(
        err(&sized, std::slice::from_ref(&good)),
        PerceptionError::SizeMismatch {
            rgb_w: 20,
            depth_w: 40,
            ..
        }
    ));
    // Senseless intrinsics, printed compactly.
    for bad in [-50.0, 0.0, f64::NAN, 1e-300 * 0.0] {
        let mut k = f.clone();
        k.intrinsics = Some(Intrinsics {
            fx: bad,
            ..f.intrinsics.unwrap()
        });
        let e = err(&k, std::slice::from_ref(&good));
        assert!(matches!(e, PerceptionError::BadIntrinsics { .. }), "{e}");
        assert!(e.to_string().len() < 250, "{e}");
    }
    let mut none = f.clone();
    none.intrinsics = None;
    assert!(matches!(
        err(&none, &[good]),
        PerceptionError::NoIntrinsics { seq: 5 }
    ));
}

#[test]
fn compiling_checks_the_settings_against_the_class_table() {
    let mut s = Settings::default();
    s.height_windows.insert("crate".into(), 0.2);
    let e = Compiled::new(s, &loco()).unwrap_err();
    assert_eq!(e.field, "height_windows.crate");
    let c = compiled(Settings::default());
    assert_eq!(c.class_id("stillage"), Some(4));
    assert_eq!(c.class_id("crate"), None);
}

#[test]
fn the_default_pose_is_amodal_and_paper_is_one_setting_away() {
    let s = Settings {
        default: HdfParams {
            resolution: 10.0,
            ..Default::default()
        },
        ..Default::default()
    };
    assert_eq!(s.pose, PoseMode::Amodal);
    let out = run(&tiny_frame(), &[det(1, pallet_box())], s.clone());
    assert_eq!(out[0].pose.mode, PoseMode::Amodal);
    // A pallet 2 m away, its 1.2 m typical length and 0.8 m width grown from a 10 x 10 face.
    assert!(out[0].pose.assumed.length || out[0].pose.assumed.width);
    let paper = run(
        &tiny_frame(),
        &[det(1, pallet_box())],
        Settings {
            pose: PoseMode::Paper,
            ..s
        },
    );
    assert_eq!(paper[0].pose.mode, PoseMode::Paper);
    assert_eq!(paper[0].pose.center_m[2], 2.0);
}

#[test]
fn roi_mask_reads_the_detections_mask_and_roi_box_the_whole_box() {
    // Resolution 0.1: one bin, the filter keeps everything it is given; the mask marks the
    // box's left half (7 of 14 columns).
    let b = pallet_box();
    let mut d = det(1, b);
    let (w, h) = (b.x2 - b.x1 + 1, b.y2 - b.y1 + 1);
    d.mask = Some(BoxMask {
        data: (0..w * h)
            .map(|i| if i % w < w / 2 { 1 } else { 0 })
            .collect(),
    });
    let one_bin = |roi| Settings {
        default: HdfParams {
            resolution: 0.1,
            ..Default::default()
        },
        roi,
        ..Settings::default()
    };
    let masked = run(
        &tiny_frame(),
        std::slice::from_ref(&d),
        one_bin(RoiMode::Mask),
    );
    assert_eq!(masked[0].pose.points, (w / 2) * h);
    let boxed = run(&tiny_frame(), &[d], one_bin(RoiMode::Box));
    assert_eq!(boxed[0].pose.points, b.area());
    // The default is `mask`; a change to `box` is accepted remotely, anything else refused.
    assert_eq!(Settings::default().roi, RoiMode::Mask);
    let s = Settings::default()
        .apply_change(&serde_json::json!({"roi": "box"}), None)
        .unwrap();
    assert_eq!(s.roi, RoiMode::Box);
    let e = s
        .apply_change(&serde_json::json!({"roi": "polygon"}), None)
        .unwrap_err();
    assert!(e.to_string().contains("roi"), "{e}");
}

/// A 40x30 frame from a level camera 1 m above the floor (f = 20 px): a "stillage" standing on
/// the floor 3 m away, its box rows 8..=21, columns 10..=29 (the floor below it); its mesh shows
/// a rack 8 m away on two columns of every three, and the aisle's end 12 m away above it (rows
/// 8..=9). The rack is the box's largest depth region and the aisle's end its farthest.
fn frame_with_mesh() -> (CameraFrame, PixelBox) {
    let (w, h) = (40, 30);
    let k = level_camera();
    let b = PixelBox {
        x1: 10,
        y1: 8,
        x2: 29,
        y2: 21,
    };
    let depth = DepthImage::metres_from_fn(w, h, |u, v| {
        let in_box = (b.x1..=b.x2).contains(&u) && (b.y1..=b.y2).contains(&v);
        if in_box && v <= 9 {
            12.0
        } else if in_box {
            if (u - b.x1).is_multiple_of(3) {
                3.0
            } else {
                8.0
            }
        } else if v as f64 > k.cy {
            (k.fy / (v as f64 - k.cy)) as f32
        } else {
            8.0
        }
    });
    let frame = CameraFrame {
        intrinsics: Some(k),
        depth,
        floor_from_extrinsics: Some(FloorPlane::from_height_pitch(1.0, 0.0).unwrap()),
        ..tiny_frame()
    };
    (frame, b)
}

#[test]
fn the_depth_gate_keeps_the_object_not_what_its_box_shows_past_it() {
    let (frame, b) = frame_with_mesh();
    let stillage = 4;
    let settings = |depth_gate, pose| Settings {
        depth_gate,
        pose,
        floor: FloorSettings {
            mode: FloorMode::Extrinsics,
            classes: vec![],
            ..Default::default()
        },
        ..Settings::default()
    };
    // Without the gate the filter skips the aisle's end (the farthest bin) and keeps the rack:
    // 12 rows x 13 columns.
    let off = run(
        &frame,
        &[det(stillage, b)],
        settings(DepthGate::Off, PoseMode::Amodal),
    );
    assert_eq!(off[0].pose.points, 12 * 13);
    // The gate (the default) limits the depths to those a stillage in this box can be at
    // (at most ~4 m by its size, at least ~2.5 m as it stands on the floor): its 12 x 7 mesh
    // pixels.
    assert_eq!(Settings::default().depth_gate, DepthGate::Floor);
    let on = run(
        &frame,
        &[det(stillage, b)],
        settings(DepthGate::Floor, PoseMode::Amodal),
    );
    assert_eq!(on[0].pose.points, 12 * 7);
    // Paper mode is the paper's filter whatever the gate says.
    let paper = run(
        &frame,
        &[det(stillage, b)],
        settings(DepthGate::Floor, PoseMode::Paper),
    );
    let paper_off = run(
        &frame,
        &[det(stillage, b)],
        settings(DepthGate::Off, PoseMode::Paper),
    );
    assert_eq!(paper[0].pose, paper_off[0].pose);
    assert_eq!(paper[0].pose.points, 12 * 13);
    // Changeable remotely, from the `key=value` pairs `hdf3d config set` sends.
    let change = change_from_pairs(&["depth_gate=off"]).unwrap();
    let s = Settings::default().apply_change(&change, None).unwrap();
    assert_eq!(s.depth_gate, DepthGate::Off);
    let e = s
        .apply_change(&serde_json::json!({"depth_gate": "sometimes"}), None)
        .unwrap_err();
    assert!(e.to_string().contains("depth_gate"), "{e}");
}

#[test]
fn floor_out_leaves_the_floor_out_of_a_box_read_whole() {
    // The forklift face at 3 m fills rows 5..=21 of its box (17 x 20 pixels), the floor in
    // front of it rows 22..=29; floor removal is off, the plane known.
    let frame = CameraFrame {
        floor_from_extrinsics: Some(FloorPlane::from_height_pitch(1.0, 0.0).unwrap()),
        ..frame_with_floor()
    };
    let settings = |depth_gate| Settings {
        depth_gate,
        floor: FloorSettings {
            mode: FloorMode::Extrinsics,
            classes: vec![],
            ..Default::default()
        },
        ..Settings::default()
    };
    let forklift = det(0, forklift_box());
    let on = run(
        &frame,
        std::slice::from_ref(&forklift),
        settings(DepthGate::FloorOut),
    );
    assert_eq!(on[0].pose.points, 17 * 20);
    // Without it the filter keeps the floor (the face is the farthest bin, which ignore_bg
    // skips), also with the gate's limits alone (the floor is within them).
    let off = run(
        &frame,
        std::slice::from_ref(&forklift),
        settings(DepthGate::Off),
    );
    assert_ne!(off[0].pose.points, 17 * 20);
    let limits = run(
        &frame,
        std::slice::from_ref(&forklift),
        settings(DepthGate::Floor),
    );
    assert_eq!(limits[0].pose.points, off[0].pose.points);
    // A mask is read as it is: the gate takes no floor out of it (what the pose then leaves
    // out of a mask read, `floor_band`, is the same either way).
    let b = forklift_box();
    let masked = Detection2D {
        mask: Some(BoxMask {
            data: vec![255; b.area()],
        }),
        ..forklift
    };
    let read = |gate| run(&frame, std::slice::from_ref(&masked), settings(gate))[0].pose;
    assert_eq!(read(DepthGate::FloorOut), read(DepthGate::Floor));
    let as_it_is = Settings {
        mask_depth: MaskDepth::Region,
        floor_band: FloorBand::Boxes,
        ..settings(DepthGate::FloorOut)
    };
    let read = run(&frame, &[masked], as_it_is);
    assert_eq!(read[0].pose.points, off[0].pose.points);
}

/// A level camera's view (f = 20 px, 1 m above the floor) of a forklift's face at 3 m on
/// columns 10..=19 and its side receding from 3.05 m to 3.5 m on columns 20..=29 (5 cm a
/// column), rows 5..=21, in front of a wall at 8 m; its mask covers both.
fn frame_with_receding_side() -> (CameraFrame, Detection2D) {
    let k = level_camera();
    let depth = DepthImage::metres_from_fn(40, 30, |u, v| {
        if !(5..=21).contains(&v) {
            8.0
        } else if (10..20).contains(&u) {
            3.0
        } else if (20..30).contains(&u) {
            3.0 + 0.05 * (u - 19) as f32
        } else {
            8.0
        }
    });
    let frame = CameraFrame {
        intrinsics: Some(k),
        depth,
        ..tiny_frame()
    };
    let b = PixelBox {
        x1: 10,
        y1: 5,
        x2: 29,
        y2: 21,
    };
    let d = Detection2D {
        mask: Some(BoxMask {
            data: vec![255; b.area()],
        }),
        ..det(0, b)
    };
    (frame, d)
}

#[test]
fn a_grown_mask_gives_the_amodal_pose_the_whole_visible_object() {
    let (frame, d) = frame_with_receding_side();
    let settings = |mask_depth, pose| Settings {
        mask_depth,
        pose,
        depth_gate: DepthGate::Off,
        ..Settings::default()
    };
    assert_eq!(Settings::default().mask_depth, MaskDepth::Grown);
    let region = run(
        &frame,
        std::slice::from_ref(&d),
        settings(MaskDepth::Region, PoseMode::Amodal),
    );
    let grown = run(
        &frame,
        std::slice::from_ref(&d),
        settings(MaskDepth::Grown, PoseMode::Amodal),
    );
    // The filter keeps the face and the side's near part; grown, the pose reads all of the
    // mask's 17 x 20 pixels.
    assert!(region[0].pose.points < 17 * 20, "{:?}", region[0].pose);
    assert_eq!(grown[0].pose.points, 17 * 20);
    // Paper mode, and a box read without a mask, are as they were.
    for pose in [PoseMode::Paper, PoseMode::Oriented] {
        let a = run(
            &frame,
            std::slice::from_ref(&d),
            settings(MaskDepth::Region, pose),
        );
        let b = run(
            &frame,
            std::slice::from_ref(&d),
            settings(MaskDepth::Grown, pose),
        );
        assert_eq!(a[0].pose, b[0].pose, "{pose:?}");
    }
    let boxed = Detection2D {
        mask: None,
        ..d.clone()
    };
    let a = run(
        &frame,
        std::slice::from_ref(&boxed),
        settings(MaskDepth::Region, PoseMode::Amodal),
    );
    let b = run(
        &frame,
        std::slice::from_ref(&boxed),
        settings(MaskDepth::Grown, PoseMode::Amodal),
    );
    assert_eq!(a[0].pose, b[0].pose);
    // Changeable remotely; a bad value is refused naming the field.
    let change = change_from_pairs(&["mask_depth=region"]).unwrap();
    let s = Settings::default().apply_change(&change, None).unwrap();
    assert_eq!(s.mask_depth, MaskDepth::Region);
    let e = s
        .apply_change(&serde_json::json!({"mask_depth": "deep"}), None)
        .unwrap_err();
    assert!(e.to_string().contains("mask_depth"), "{e}");
}

#[test]
fn the_free_space_check_shortens_an_assumed_extent_the_camera_sees_past() {
    // The tiny frame's pallet is a 0.4 m face at 2 m before a wall at 4 m, taken for its width
    // side (its length, 1.2 m, hidden behind it). The width is assumed, grown sideways to the
    // typical 0.8 m, where the camera sees the wall beyond the box; the check grows it only
    // halfway from the smallest (0.6 m) instead. The length, hidden, stays the typical.
    let settings = |free_space, pose| Settings {
        free_space,
        pose,
        default: HdfParams {
            resolution: 10.0,
            ..Default::default()
        },
        ..Settings::default()
    };
    assert!(Settings::default().free_space);
    let frame = tiny_frame();
    let dets = [det(1, pallet_box())];
    let off = run(&frame, &dets, settings(false, PoseMode::Amodal));
    let on = run(&frame, &dets, settings(true, PoseMode::Amodal));
    let (a, b) = (&off[0].pose, &on[0].pose);
    assert!(a.assumed.width && b.assumed.width, "{a:?} {b:?}");
    assert!((a.size_m[2] - 0.8).abs() < 1e-6, "{a:?}");
    assert!((b.size_m[2] - 0.7).abs() < 1e-6, "{b:?}");
    assert_eq!(
        (a.yaw_rad, a.size_m[0], a.size_m[1], a.assumed),
        (b.yaw_rad, b.size_m[0], b.size_m[1], b.assumed)
    );
    amodal_setting(&frame, &dets, settings, "free_space", "sometimes", |s| {
        s.free_space
    });
}

/// The amodal pose's detections of `dets` in `frame` with the setting `settings` makes off, and
/// on.
fn amodal_off_and_on(
    frame: &CameraFrame,
    dets: &[Detection2D],
    settings: impl Fn(bool, PoseMode) -> Settings,
) -> (Vec<Detection3D>, Vec<Detection3D>) {
    (
        run(frame, dets, settings(false, PoseMode::Amodal)),
        run(frame, dets, settings(true, PoseMode::Amodal)),
    )
}

/// A setting of the amodal pose that `settings` turns off and on: paper and oriented mode give
/// the same poses of `dets` in `frame` either way, and it changes remotely
/// ([`bool_setting_changes_remotely`], `bad` refused).
fn amodal_setting(
    frame: &CameraFrame,
    dets: &[Detection2D],
    settings: impl Fn(bool, PoseMode) -> Settings,
    key: &str,
    bad: &str,
    get: impl Fn(&Settings) -> bool,
) {
    assert_same_poses(
        frame,
        dets,
        &[PoseMode::Paper, PoseMode::Oriented],
        settings,
    );
    bool_setting_changes_remotely(key, serde_json::json!(bad), get);
}

/// The poses of `dets` in `frame` are the same with the setting `settings` makes off and on, in
/// each of `poses`.
fn assert_same_poses(
    frame: &CameraFrame,
    dets: &[Detection2D],
    poses: &[PoseMode],
    settings: impl Fn(bool, PoseMode) -> Settings,
) {
    let poses_of = |on, pose| {
        run(frame, dets, settings(on, pose))
            .iter()
            .map(|d| d.pose)
            .collect::<Vec<_>>()
    };
    for &pose in poses {
        assert_eq!(poses_of(false, pose), poses_of(true, pose), "{pose:?}");
    }
}

/// Boolean setting `key` is changeable remotely (`key=false` takes), and `bad` is refused
/// naming the field.
fn bool_setting_changes_remotely(
    key: &str,
    bad: serde_json::Value,
    get: impl Fn(&Settings) -> bool,
) {
    let change = change_from_pairs(&[&format!("{key}=false")]).unwrap();
    let s = Settings::default().apply_change(&change, None).unwrap();
    assert!(!get(&s), "{key}");
    let mut v = serde_json::Map::new();
    v.insert(key.to_string(), bad);
    let e = s
        .apply_change(&serde_json::Value::Object(v), None)
        .unwrap_err();
    assert!(e.to_string().contains(key), "{e}");
}

#[test]
fn trimming_to_the_class_largest_is_a_setting_that_leaves_other_modes_and_small_boxes_alone() {
    // The known answer (a neighbour read with the object) is in `geometry::amodal`'s tests;
    // here: the setting's default, its remote change, and that it touches nothing else.
    assert!(Settings::default().trim_to_prior);
    let settings = |trim_to_prior, pose| Settings {
        trim_to_prior,
        pose,
        default: HdfParams {
            resolution: 10.0,
            ..Default::default()
        },
        ..Settings::default()
    };
    let frame = tiny_frame();
    let dets = [det(1, pallet_box())];
    // The tiny frame's pallet face (0.4 m) is within the class's sizes: nothing to trim.
    let poses = [PoseMode::Paper, PoseMode::Oriented, PoseMode::Amodal];
    assert_same_poses(&frame, &dets, &poses, settings);
    bool_setting_changes_remotely("trim_to_prior", serde_json::json!(2), |s| s.trim_to_prior);
}

#[test]
fn a_masks_sides_are_matched_to_the_standard_footprints_which_change_remotely() {
    // The known answer of `geometry::amodal`'s tests, through the perception core: a EUR 2
    // pallet (1200 x 1000) end-on, a load on its far half; its 1.0 m front is its width.
    let cam = Cam {
        h: 1.2,
        pitch: 0.15,
    };
    let pallet = Solid::standing(0.2, 5.0, std::f64::consts::FRAC_PI_2, [1.2, 1.0, 0.144]);
    let load = Solid {
        y: 5.3,
        size: [0.6, 1.0, 0.8],
        z0: 0.144,
        ..pallet
    };
    let (frame, dets) = frame_of(&cam, &[pallet, load]);
    let (_, axis) = truth(&cam, &pallet);
    let s = Settings::default();
    assert_eq!((s.pose, s.roi), (PoseMode::Amodal, settings::RoiMode::Mask));
    let out = run(&frame, &dets[..1], s.clone());
    assert!(
        axis_error_deg(out[0].pose.length_axis(), axis) < 3.0,
        "{:?}",
        out[0].pose
    );
    // Without the pallet's footprints (a remote change) the ranges choose: a quarter turn.
    let bare = s
        .apply_change(
            &serde_json::json!({"sizes": {"pallet": {"footprints_m": []}}}),
            None,
        )
        .unwrap();
    assert!(bare.sizes["pallet"].footprints_m.is_empty());
    let out = run(&frame, &dets[..1], bare);
    assert!(
        axis_error_deg(out[0].pose.length_axis(), axis) > 80.0,
        "{:?}",
        out[0].pose
    );
    // A class without footprints is given some; a bad or an overlong list is refused whole.
    let change = serde_json::json!({"sizes": {"forklift": {"footprints_m": [[3.2, 1.2]]}}});
    let given = s.apply_change(&change, None).unwrap();
    assert_eq!(
        given.sizes["forklift"].footprints_m.as_slice(),
        &[[3.2, 1.2]]
    );
    let bad = serde_json::json!({"sizes": {"pallet": {"footprints_m": [[1.2, 0.8], [0.8, 1.0]]}}});
    let e = s.apply_change(&bad, None).unwrap_err();
    assert!(e.to_string().contains("sizes.pallet.footprints_m"), "{e}");
    let long = serde_json::json!({"sizes": {"pallet": {"footprints_m": vec![[1.2, 0.8]; 9]}}});
    let e = s.apply_change(&long, None).unwrap_err();
    assert!(e.to_string().contains("at most 8"), "{e}");
    // Ranges narrowed past a default footprint (the half pallet's 0.8 m length) are refused
    // naming the footprints, which then change with them in one go.
    let eur = serde_json::json!({"sizes": {"pallet": {"length_m": [1.2, 1.2, 1.2]}}});
    let e = s.apply_change(&eur, None).unwrap_err();
    assert!(e.to_string().contains("sizes.pallet.footprints_m"), "{e}");
    let eur = serde_json::json!({"sizes": {"pallet": {
        "length_m": [1.2, 1.2, 1.2], "footprints_m": [[1.2, 0.8], [1.2, 1.0]],
    }}});
    let only_eur = s.apply_change(&eur, None).unwrap();
    assert_eq!(only_eur.sizes["pallet"].footprints_m.as_slice().len(), 2);
    // The same for a footprint's standard heights: KLT heights narrowed past the 147 mm ones
    // are refused naming the footprints; with them, in one go, taken whole.
    let tall = serde_json::json!({"sizes": {"small_load_carrier": {
        "length_m": [0.3, 0.6, 0.65], "width_m": [0.2, 0.4, 0.45], "height_m": [0.2, 0.28, 0.43],
    }}});
    let e = s.apply_change(&tall, None).unwrap_err();
    assert!(
        e.to_string()
            .contains("sizes.small_load_carrier.footprints_m")
            && e.to_string().contains("height_m"),
        "{e}"
    );
    let tall = serde_json::json!({"sizes": {"small_load_carrier": {
        "length_m": [0.3, 0.6, 0.65], "width_m": [0.2, 0.4, 0.45], "height_m": [0.2, 0.28, 0.43],
        "footprints_m": [[0.6, 0.4, 0.28], [0.4, 0.3, 0.22, 0.28]],
    }}});
    let only_tall = s.apply_change(&tall, None).unwrap();
    let klts = only_tall.sizes["small_load_carrier"].footprints_m;
    assert_eq!(klts.as_slice(), &[[0.6, 0.4], [0.4, 0.3]]);
    assert_eq!(klts.heights(1), &[0.22, 0.28]);
    // How a class moves changes remotely on its own, the rest of the prior kept; a motion
    // that is none of the three is refused naming it.
    let driven = s
        .apply_change(
            &serde_json::json!({"sizes": {"pallet": {"motion": "drives"}}}),
            None,
        )
        .unwrap();
    assert_eq!(driven.sizes["pallet"].motion, ClassMotion::Drives);
    assert_eq!(
        driven.sizes["pallet"].footprints_m,
        s.sizes["pallet"].footprints_m
    );
    let e = s
        .apply_change(
            &serde_json::json!({"sizes": {"pallet": {"motion": "rolls"}}}),
            None,
        )
        .unwrap_err();
    assert!(e.to_string().contains("sizes.pallet.motion"), "{e}");
}

/// Pallet detections of each of `solids` rendered by `cam` into `depth`, each with its own
/// pixels as mask.
fn pallet_detections(cam: &Cam, depth: &DepthImage, solids: &[Solid]) -> Vec<Detection2D> {
    detections_of(cam, depth, solids, "pallet")
}

/// Detections of class `class` of each of `solids` rendered by `cam` into `depth`, each with
/// its own pixels as mask.
fn detections_of(cam: &Cam, depth: &DepthImage, solids: &[Solid], class: &str) -> Vec<Detection2D> {
    let id = loco().iter().position(|c| c == class).unwrap() as u32;
    (0..solids.len())
        .map(|i| {
            // The renderer boxes its first solid.
            let mut order = solids.to_vec();
            order.swap(0, i);
            let b = render(cam, &order).1.expect("in view");
            Detection2D {
                mask: Some(BoxMask {
                    data: own_mask(cam, depth, b, &solids[i]),
                }),
                ..det(id, b)
            }
        })
        .collect()
}

/// `solids` seen by `cam`: the frame (floor from the extrinsics) and their pallet detections.
fn frame_of(cam: &Cam, solids: &[Solid]) -> (CameraFrame, Vec<Detection2D>) {
    let (depth, _) = render(cam, solids);
    let dets = pallet_detections(cam, &depth, solids);
    (extrinsics_frame(cam, depth), dets)
}

/// The frame of `depth` rendered by `cam`, its floor from the extrinsics.
fn extrinsics_frame(cam: &Cam, depth: DepthImage) -> CameraFrame {
    CameraFrame {
        intrinsics: Some(K),
        depth,
        floor_from_extrinsics: Some(cam.floor()),
        ..tiny_frame()
    }
}

/// The daemon's default settings with the floor from the extrinsics (for [`extrinsics_frame`]).
fn extrinsics_settings() -> Settings {
    Settings {
        floor: FloorSettings {
            mode: FloorMode::Extrinsics,
            ..FloorSettings::default()
        },
        ..Settings::default()
    }
}

/// How far `p`'s centre is from `centre`, metres.
fn centre_miss(p: &Pose3D, centre: [f64; 3]) -> f64 {
    (0..3)
        .map(|a| (p.center_m[a] - centre[a]).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// A stack of two 800 x 600 half pallets, their length across the line of sight, 3.2 m before
/// a camera 1.5 m up and pitched 20 degrees down: the camera, the lower and the upper pallet.
fn half_pallet_stack() -> (Cam, Solid, Solid) {
    let cam = Cam {
        h: 1.5,
        pitch: 20f64.to_radians(),
    };
    let lower = Solid::standing(0.1, 3.2, 0.0, [0.8, 0.6, 0.144]);
    let upper = Solid { z0: 0.144, ..lower };
    (cam, lower, upper)
}

#[test]
fn a_pallet_under_another_takes_the_length_axis_of_the_top_one() {
    // A stack of two 800 x 600 half pallets, their length across the line of sight, 3.2 m
    // before a camera 1.5 m up and pitched 20 degrees down. The lower pallet shows its 0.8 m
    // front face alone (the upper one hides its top): as long as a EUR pallet's width, the
    // face is taken for the width, and the length grown behind it. The upper one shows its
    // top face too, 0.6 m deep: its length is seen.
    let (cam, lower, upper) = half_pallet_stack();
    let (frame, dets) = frame_of(&cam, &[lower, upper]);
    let settings = |align_stacks, pose| Settings {
        align_stacks,
        pose,
        ..extrinsics_settings()
    };
    assert!(Settings::default().align_stacks);
    let (off, on) = amodal_off_and_on(&frame, &dets, settings);
    assert_eq!((off.len(), on.len()), (2, 2));
    let yaw_err = |p: &Pose3D, s: &Solid| axis_error_deg(p.length_axis(), truth(&cam, s).1);
    assert!(yaw_err(&off[1].pose, &upper) < 5.0, "{:?}", off[1].pose);
    assert!(yaw_err(&off[0].pose, &lower) > 85.0, "{:?}", off[0].pose);
    // Stacked, the lower one is turned to the upper one's axis and grown behind its face.
    assert!(yaw_err(&on[0].pose, &lower) < 5.0, "{:?}", on[0].pose);
    assert_eq!(on[1].pose, off[1].pose);
    let centre = truth(&cam, &lower).0;
    let miss = |p: &Pose3D| centre_miss(p, centre);
    assert!(miss(&on[0].pose) < 0.15, "{:?} vs {centre:?}", on[0].pose);
    assert!(miss(&on[0].pose) < miss(&off[0].pose));
    // Its length is the face's; its width, hidden, is grown from the class's sizes.
    let size = on[0].pose.size_m;
    assert!(
        (size[0] - 0.8).abs() < 0.05 && !on[0].pose.assumed.length,
        "{size:?}"
    );
    assert!(
        (0.6..=0.801).contains(&size[2]) && on[0].pose.assumed.width,
        "{size:?}"
    );
    // The same two pallets side by side, on the floor: not a stack, nothing turned.
    let beside = Solid {
        x: 1.4,
        z0: 0.0,
        ..upper
    };
    let (f, d) = frame_of(&cam, &[lower, beside]);
    assert_same_poses(&f, &d, &[PoseMode::Amodal], settings);
    amodal_setting(&frame, &dets, settings, "align_stacks", "yes", |s| {
        s.align_stacks
    });
}

#[test]
fn a_row_of_crates_takes_the_axis_of_the_one_whose_side_is_seen() {
    // KLTs side by side along X, their fronts in line 2.6 m ahead of a level camera 0.2 m up
    // (below their tops): a 600 x 400 x 280 one, its 0.6 m length across the line of sight
    // (longer than any KLT's width: settled), then two 400 x 300 x 280 ones whose 0.4 m fronts
    // alone could be a 600 x 400's width or a 400 x 300's length. The masks are read as the
    // filter keeps them, floor band and all (`mask_depth = "region"`, `floor_band = "boxes"`):
    // read the daemon's default way, each crate is read right alone here.
    let cam = Cam { h: 0.2, pitch: 0.0 };
    let klt = |x: f64, size: [f64; 3]| Solid::standing(x, 2.6 + size[1] / 2.0, 0.0, size);
    let row = vec![
        klt(0.2, [0.6, 0.4, 0.28]),
        klt(0.71, [0.4, 0.3, 0.28]),
        klt(1.12, [0.4, 0.3, 0.28]),
    ];
    let (depth, _) = render(&cam, &row);
    let dets = detections_of(&cam, &depth, &row, "small_load_carrier");
    let frame = extrinsics_frame(&cam, depth);
    let settings = |align_rows, pose| Settings {
        align_rows,
        pose,
        mask_depth: MaskDepth::Region,
        floor_band: FloorBand::Boxes,
        ..extrinsics_settings()
    };
    assert!(Settings::default().align_rows);
    let (off, on) = amodal_off_and_on(&frame, &dets, settings);
    let yaw_err = |p: &Pose3D, s: &Solid| axis_error_deg(p.length_axis(), truth(&cam, s).1);
    assert_eq!((off.len(), on.len()), (3, 3));
    assert!(yaw_err(&off[0].pose, &row[0]) < 5.0, "{:?}", off[0].pose);
    for i in [1, 2] {
        // Alone, each front is taken for a 600 x 400's width ...
        assert!(yaw_err(&off[i].pose, &row[i]) > 85.0, "{:?}", off[i].pose);
        // ... in the row, for the length, as the settled one's: measured, the width grown
        // behind it.
        let p = &on[i].pose;
        assert!(yaw_err(p, &row[i]) < 5.0, "{p:?}");
        assert!(
            (p.size_m[0] - 0.4).abs() < 0.03 && !p.assumed.length,
            "{p:?}"
        );
        assert!(p.assumed.width, "{p:?}");
        let centre = truth(&cam, &row[i]).0;
        assert!(
            centre_miss(p, centre) < centre_miss(&off[i].pose, centre),
            "{p:?}"
        );
    }
    assert_eq!(on[0].pose, off[0].pose);
    // Read whole (no masks), the boxes keep the stack rule alone: nothing turned.
    let unmasked: Vec<Detection2D> = dets
        .iter()
        .map(|d| Detection2D {
            mask: None,
            ..d.clone()
        })
        .collect();
    assert_same_poses(&frame, &unmasked, &[PoseMode::Amodal], settings);
    amodal_setting(&frame, &dets, settings, "align_rows", "yes", |s| {
        s.align_rows
    });
}

#[test]
fn a_box_read_whole_keeps_the_region_that_frames_it_with_frame_check() {
    // A 36 x 24 box on an object at 6 m (a stillage's mesh, every other pixel), with a wall at
    // 12 m seen through it and a post at 3 m before the box's middle 14 columns, from the
    // image's top to its bottom: the post holds the most pixels of one depth, but only the
    // object's depths (and the wall's, the farthest) reach the box's left and right sides
    // (bands of 30 % of its width, 11 columns).
    let b = PixelBox {
        x1: 2,
        y1: 3,
        x2: 37,
        y2: 26,
    };
    let depth = DepthImage::metres_from_fn(40, 30, |u, v| {
        if (13..27).contains(&u) {
            3.0
        } else if (b.x1..=b.x2).contains(&u) && (b.y1..=b.y2).contains(&v) && (u + v) % 2 == 0 {
            6.0
        } else {
            12.0
        }
    });
    let class = loco().iter().position(|c| c == "stillage").unwrap() as u32;
    let frame = CameraFrame {
        depth,
        ..tiny_frame()
    };
    // (The tiny frame's 50 px focal length puts a stillage filling this box within 3 m: the
    // depth gate would cut everything off.)
    let settings = |frame_check, pose| Settings {
        frame_check,
        pose,
        default: HdfParams {
            resolution: 10.0,
            ..HdfParams::default()
        },
        depth_gate: DepthGate::Off,
        ..Settings::default()
    };
    assert!(Settings::default().frame_check);
    let boxed = [det(class, b)];
    let kept = |check, pose, dets: &[Detection2D]| {
        let mut ranges = Vec::new();
        Perception::new()
            .process_with(
                &frame,
                dets,
                &compiled(settings(check, pose)),
                &mut Vec::new(),
                |r| ranges.push(r.decision.kept_range()),
            )
            .unwrap();
        ranges
    };
    let range = |check, pose| kept(check, pose, &boxed)[0].expect("a region");
    // Without the check the post is kept; with it, the object, in the oriented and amodal
    // poses.
    for pose in [PoseMode::Oriented, PoseMode::Amodal] {
        let (off, on) = (range(false, pose), range(true, pose));
        assert!(off.keeps(3.0) && !off.keeps(6.0), "{off:?}");
        assert!(on.keeps(6.0) && !on.keeps(3.0) && !on.keeps(12.0), "{on:?}");
    }
    // Paper mode is the paper's; a detection's own mask is read as it is.
    assert_eq!(range(true, PoseMode::Paper), range(false, PoseMode::Paper));
    let mut masked = det(class, b);
    masked.mask = Some(BoxMask {
        data: vec![255; b.area()],
    });
    let masked = [masked];
    assert_eq!(
        kept(true, PoseMode::Amodal, &masked),
        kept(false, PoseMode::Amodal, &masked)
    );
    // Changed remotely, and refused with a value that is not a boolean.
    let change = change_from_pairs(&["frame_check=false"]).unwrap();
    let s = Settings::default().apply_change(&change, None).unwrap();
    assert!(!s.frame_check);
    let e = s
        .apply_change(&serde_json::json!({"frame_check": 1}), None)
        .unwrap_err();
    assert!(e.to_string().contains("frame_check"), "{e}");
}

#[test]
fn the_tracker_reads_each_amodal_boxes_length_axis_and_may_turn_an_open_one() {
    // The stack of two half pallets of the test above, not aligned as a stack: the lower one
    // shows its 0.8 m front alone, which the class's sizes allow as either side (open), and
    // is taken for the width (wrong). A EUR pallet beside them shows its 1.2 m front: no
    // pallet is that wide (settled).
    let (cam, lower, upper) = half_pallet_stack();
    let eur = Solid::standing(-1.6, 3.4, 0.0, [1.2, 0.8, 0.144]);
    let (frame, dets) = frame_of(&cam, &[lower, upper, eur]);
    let config = compiled(Settings {
        align_stacks: false,
        ..extrinsics_settings()
    });
    let mut core = Perception::new();
    let mut out = Vec::new();
    core.process(&frame, &dets, &config, &mut out).unwrap();
    assert_eq!(out.len(), 3);
    let yaw_err = |p: &Pose3D, s: &Solid| axis_error_deg(p.length_axis(), truth(&cam, s).1);
    assert!(yaw_err(&out[0].pose, &lower) > 85.0, "{:?}", out[0].pose);
    assert!(yaw_err(&out[2].pose, &eur) < 5.0, "{:?}", out[2].pose);
    let mut axes = core.length_axes(&frame, &config);
    let open = LengthAxis::Open { turnable: true };
    assert_eq!(axes.axis(0), open);
    assert_eq!(axes.axis(2), LengthAxis::Settled);
    assert_eq!(axes.axis(3), LengthAxis::Unknown, "no such detection");
    // How each box's class moves is its size prior's: pallets are carried.
    assert_eq!(axes.motion(0), ClassMotion::Carried);
    assert_eq!(axes.motion(3), ClassMotion::Any, "no such detection");
    assert!(axes.turn(2).is_none(), "a settled box is not turned");
    // Turned, the lower pallet's length is its face, and its centre behind it.
    let turned = axes.turn(0).expect("an open box turns");
    assert!(yaw_err(&turned, &lower) < 5.0, "{turned:?}");
    let centre = truth(&cam, &lower).0;
    let miss = |p: &Pose3D| centre_miss(p, centre);
    assert!(
        miss(&turned) < miss(&out[0].pose),
        "{turned:?} vs {centre:?}"
    );
    // Once: then it is no longer turnable.
    assert_eq!(axes.axis(0), LengthAxis::Open { turnable: false });
    assert!(axes.turn(0).is_none());
    assert_eq!(core.track_turned(), &[(0, turned)]);
    // The next frame starts afresh.
    core.process(&frame, &dets, &config, &mut out).unwrap();
    assert!(core.track_turned().is_empty());
    assert_eq!(core.length_axes(&frame, &config).axis(0), open);
    // A box read whole (no mask) gives no evidence, nor does any other pose mode.
    let unmasked: Vec<Detection2D> = dets
        .iter()
        .map(|d| Detection2D {
            mask: None,
            ..d.clone()
        })
        .collect();
    core.process(&frame, &unmasked, &config, &mut out).unwrap();
    assert_eq!(
        core.length_axes(&frame, &config).axis(0),
        LengthAxis::Unknown
    );
    let paper = compiled(Settings {
        pose: PoseMode::Paper,
        ..config.settings.clone()
    });
    core.process(&frame, &dets, &paper, &mut out).unwrap();
    let mut axes = core.length_axes(&frame, &paper);
    assert_eq!(axes.axis(0), LengthAxis::Unknown);
    assert_eq!(
        axes.motion(0),
        ClassMotion::Any,
        "a paper box's yaw is no length axis"
    );
    assert!(axes.turn(0).is_none());
    // A class's motion is set with its prior.
    let mut sizes = config.settings.sizes.clone();
    if let Some(p) = sizes.get_mut("pallet") {
        p.motion = ClassMotion::Drives;
    }
    let driven = compiled(Settings {
        sizes,
        ..config.settings.clone()
    });
    core.process(&frame, &dets, &driven, &mut out).unwrap();
    assert_eq!(
        core.length_axes(&frame, &driven).motion(0),
        ClassMotion::Drives
    );
}

#[test]
fn the_floor_band_is_left_out_of_every_read_by_default_and_of_box_reads_alone_with_boxes() {
    // The known answer (a box read's floor taken for faces) is in `geometry::amodal`'s tests;
    // here the chain: a EUR pallet turned 30 degrees on a floor, its 2D box read whole and
    // through its own mask, the floor from the extrinsics, the daemon's other defaults.
    let (cam, pallet) = pallet_on_floor();
    let (depth, b) = render(&cam, &[pallet, floor_slab()]);
    let b = b.expect("in view");
    let class = loco().iter().position(|c| c == "pallet").unwrap() as u32;
    let boxed = det(class, b);
    let masked = Detection2D {
        mask: Some(BoxMask {
            data: own_mask(&cam, &depth, b, &pallet),
        }),
        ..det(class, b)
    };
    let frame = extrinsics_frame(&cam, depth);
    let settings = |floor_band, roi, pose| Settings {
        floor_band,
        roi,
        pose,
        ..extrinsics_settings()
    };
    assert_eq!(Settings::default().floor_band, FloorBand::All);
    let pose = |band, d: &Detection2D, roi| {
        let out = run(
            &frame,
            std::slice::from_ref(d),
            settings(band, roi, PoseMode::Amodal),
        );
        assert_eq!(out.len(), 1);
        out[0].pose
    };
    let axis = truth(&cam, &pallet).1;
    let err = |p: &Pose3D| axis_error_deg(p.length_axis(), axis);
    let (keep, boxes) = (
        pose(FloorBand::Keep, &boxed, RoiMode::Box),
        pose(FloorBand::Boxes, &boxed, RoiMode::Box),
    );
    assert!(err(&boxes) < 2.0, "{boxes:?}");
    assert!(err(&keep) > 5.0, "{keep:?}");
    assert_eq!(pose(FloorBand::All, &boxed, RoiMode::Box), boxes);
    // A mask read keeps its band with `boxes`, as with `keep`; `all` leaves it out.
    let m_keep = pose(FloorBand::Keep, &masked, RoiMode::Mask);
    assert_eq!(pose(FloorBand::Boxes, &masked, RoiMode::Mask), m_keep);
    let m_all = pose(FloorBand::All, &masked, RoiMode::Mask);
    assert_ne!(m_all, m_keep);
    assert!(
        err(&m_all) < 2.0 && err(&m_keep) < 2.0,
        "{m_all:?} {m_keep:?}"
    );
    // Paper and oriented mode are as they were.
    assert_same_poses(
        &frame,
        std::slice::from_ref(&boxed),
        &[PoseMode::Paper, PoseMode::Oriented],
        |on, pose| {
            let band = if on { FloorBand::All } else { FloorBand::Keep };
            settings(band, RoiMode::Box, pose)
        },
    );
    // Changeable remotely; a bad value is refused naming the field.
    let change = change_from_pairs(&["floor_band=boxes"]).unwrap();
    let s = Settings::default().apply_change(&change, None).unwrap();
    assert_eq!(s.floor_band, FloorBand::Boxes);
    let e = s
        .apply_change(&serde_json::json!({"floor_band": "floor"}), None)
        .unwrap_err();
    assert!(e.to_string().contains("floor_band"), "{e}");
    // Which reads each value leaves the band out of.
    for (band, mask_read, out) in [
        (FloorBand::Keep, false, false),
        (FloorBand::Keep, true, false),
        (FloorBand::Boxes, false, true),
        (FloorBand::Boxes, true, false),
        (FloorBand::All, false, true),
        (FloorBand::All, true, true),
    ] {
        assert_eq!(band.leaves_out(mask_read), out, "{band:?} {mask_read}");
    }
}

#[test]
fn a_read_is_trimmed_to_its_class_height_by_default() {
    // The known answer (a rack beam fitted with its pallet) is in `geometry::amodal`'s tests;
    // here the chain: the racked pallet's 2D box read whole, the floor from the extrinsics,
    // the daemon's other defaults (which choose the region and may turn the box).
    let (cam, pallet, beam) = racked_pallet();
    let (depth, b) = render(&cam, &[pallet, beam]);
    let class = loco().iter().position(|c| c == "pallet").unwrap() as u32;
    let dets = [det(class, b.expect("in view"))];
    let frame = extrinsics_frame(&cam, depth);
    let settings = |trim_height, pose| Settings {
        trim_height,
        pose,
        ..extrinsics_settings()
    };
    assert!(Settings::default().trim_height);
    let pose = |trim| {
        let out = run(&frame, &dets, settings(trim, PoseMode::Amodal));
        assert_eq!(out.len(), 1);
        out[0].pose
    };
    // The beam's lower part is left out: the box is no taller than the class's largest (plus
    // the tolerance), where the whole read's holds the pallet and the beam together.
    let (whole, trimmed) = (pose(false), pose(true));
    let tallest = default_priors()
        .into_iter()
        .find(|(n, _)| *n == "pallet")
        .map(|(_, p)| p.height_m[2])
        .unwrap();
    assert!(
        trimmed.size_m[1] <= tallest + HEIGHT_TRIM_TOLERANCE_M,
        "{trimmed:?}"
    );
    assert!(whole.size_m[1] > 0.24, "{whole:?}");
    // Paper and oriented mode are as they were.
    let others = [PoseMode::Paper, PoseMode::Oriented];
    assert_same_poses(&frame, &dets, &others, settings);
    bool_setting_changes_remotely("trim_height", serde_json::json!("yes"), |s| s.trim_height);
}
