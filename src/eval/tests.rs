use std::collections::BTreeMap;
use std::path::Path;

use super::*;
use crate::geometry::PoseMode;
use crate::hdf::HdfParams;
use crate::image::RgbImage;
use crate::recording::writer::{mask_box_and_count, DatasetWriter, FrameToWrite, InstanceToWrite};
use crate::recording::{GtInfo, GtPose, ModelInfo, SceneCamera};

const W: usize = 40;
const H: usize = 30;

fn k() -> Intrinsics {
    Intrinsics {
        fx: 40.0,
        fy: 40.0,
        cx: 19.5,
        cy: 14.5,
    }
}

/// A wall at 6 m and an object at 2 m on pixels x 10..=19, y 8..=17 (100 pixels); the visible
/// box is 1 pixel larger on each side (44 wall pixels, fewer than the object's 100). The kept object's box centre is (-0.25, -0.1, 2.0); the
/// ground-truth centre is put 0.3 m behind it.
fn write_dataset(root: &Path, with_gt: bool) {
    let classes = BTreeMap::from([(3, "pallet".to_string())]);
    let models = BTreeMap::from([(
        3,
        ModelInfo {
            min_mm: [-100.0, -100.0, -100.0],
            size_mm: [200.0, 200.0, 200.0],
            diameter_mm: None,
        },
    )]);
    let writer = DatasetWriter::create(root, &classes, Some(&models), None).unwrap();
    let mut scene = writer.scene("test", 1).unwrap();
    let mut raw = vec![6000u16; W * H];
    let mut mask = vec![0u8; W * H];
    for v in 8..=17 {
        for u in 10..=19 {
            raw[v * W + u] = 2000;
            mask[v * W + u] = 255;
        }
    }
    let (bbox, count) = mask_box_and_count(&mask, W);
    assert_eq!((bbox, count), ([10, 8, 10, 10], 100));
    let info = GtInfo {
        bbox_obj: bbox,
        bbox_visib: [9, 7, 12, 12],
        px_count_all: count,
        px_count_valid: count,
        px_count_visib: count,
        visib_fract: 1.0,
    };
    let hidden = GtInfo {
        px_count_visib: 0,
        bbox_visib: [-1, -1, 0, 0],
        ..info
    };
    let pose = GtPose {
        obj_id: 3,
        cam_r_m2c: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        cam_t_m2c_mm: [-250.0, -100.0, 2300.0],
        inst_id: None,
        vel_w_mps: None,
    };
    let empty = vec![0u8; W * H];
    let instances = [
        InstanceToWrite {
            pose,
            info,
            mask_visib: Some(&mask),
        },
        InstanceToWrite {
            pose,
            info: hidden,
            mask_visib: Some(&empty),
        },
    ];
    let rgb = RgbImage {
        width: W,
        height: H,
        rgb: vec![90; W * H * 3],
    };
    scene
        .write_frame(
            4,
            &FrameToWrite {
                rgb: &rgb,
                depth_raw: &raw,
                camera: SceneCamera {
                    intrinsics: k(),
                    depth_scale: 1.0,
                    cam_r_w2c: None,
                    cam_t_w2c_mm: None,
                    time_s: None,
                },
                instances: with_gt.then_some(&instances[..]),
            },
        )
        .unwrap();
    scene.finish().unwrap();
}

/// What `hdf3d eval` runs: the daemon's settings, every estimate scored.
fn eval_settings(params: HdfParams) -> Settings {
    Settings {
        pose: PoseMode::Paper,
        default: params,
        min_score: 0.0,
        min_points: 2,
        ..Settings::default()
    }
}

fn config(params: HdfParams) -> EvalConfig {
    EvalConfig {
        selection: Selection::default(),
        settings: eval_settings(params),
        ransac: RansacParams::default(),
        dump_masks: None,
    }
}

#[test]
fn scores_a_separable_object() {
    let dir = tempfile::tempdir().unwrap();
    write_dataset(dir.path(), true);
    let ds = Dataset::open(dir.path()).unwrap();
    let mut frames = 0;
    for params in crate::eval::sweep::paper_grid() {
        let (report, stats, _) = evaluate(&ds, &config(params), None, |gf, results| {
            frames += 1;
            assert_eq!((gf.scene_id, gf.im_id, results.len()), (1, 4, 1));
            Ok(())
        })
        .unwrap();
        assert_eq!(stats.skipped_invisible, 1);
        let m = &report.overall;
        assert_eq!((m.entries, m.fp, m.empty_masks), (1, 0, 0), "{params:?}");
        assert_eq!(m.mean_iou, 1.0);
        assert!((m.dist_error_m.unwrap() - 0.3).abs() < 1e-9, "{m:?}");
        assert_eq!(m.yaw_error_deg, Some(0.0));
        assert!(
            m.iou_3d.unwrap() < 0.01,
            "the estimate is a flat face 0.3 m away"
        );
        assert_eq!(report.per_class["pallet"], *m);
    }
    assert_eq!(frames, 12);
}

#[test]
fn dumps_masks_where_the_contract_says() {
    let dir = tempfile::tempdir().unwrap();
    write_dataset(dir.path(), true);
    let ds = Dataset::open(dir.path()).unwrap();
    let out = tempfile::tempdir().unwrap();
    let mut cfg = config(HdfParams::default());
    cfg.dump_masks = Some(out.path().to_path_buf());
    evaluate(&ds, &cfg, None, |_, _| Ok(())).unwrap();
    let img = image::open(out.path().join("000001/000004_000000.png"))
        .unwrap()
        .into_luma8();
    assert_eq!(img.dimensions(), (W as u32, H as u32));
    assert_eq!(img.pixels().filter(|p| p.0[0] == 255).count(), 100);
    assert_eq!(img.get_pixel(10, 8).0[0], 255);
    assert!(!out.path().join("000001/000004_000001.png").exists());
}

#[test]
fn missing_ground_truth_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    write_dataset(dir.path(), false);
    let ds = Dataset::open(dir.path()).unwrap();
    let e = evaluate(&ds, &config(HdfParams::default()), None, |_, _| Ok(())).unwrap_err();
    assert!(
        matches!(&e, EvalError::NoGroundTruth { path } if path.ends_with("scene_gt.json")),
        "{e}"
    );
    let base = eval_settings(HdfParams::default());
    let e = sweep::sweep(&ds, &Selection::default(), &base, &sweep::paper_grid()).unwrap_err();
    assert!(matches!(e, EvalError::NoGroundTruth { .. }));
}

#[test]
fn selection_errors() {
    let dir = tempfile::tempdir().unwrap();
    write_dataset(dir.path(), true);
    let ds = Dataset::open(dir.path()).unwrap();
    let mut cfg = config(HdfParams::default());
    cfg.selection.scenes = Some(vec![2]);
    assert!(matches!(
        evaluate(&ds, &cfg, None, |_, _| Ok(())),
        Err(EvalError::NoSuchScene { scene_id: 2, .. })
    ));
    cfg.selection = Selection {
        split: "train".into(),
        ..Selection::default()
    };
    assert!(matches!(
        evaluate(&ds, &cfg, None, |_, _| Ok(())),
        Err(EvalError::Recording(RecordingError::MissingFile { .. }))
    ));
    let mut bad = config(HdfParams::default());
    bad.settings.default.resolution = 0.0;
    assert!(matches!(
        evaluate(&ds, &bad, None, |_, _| Ok(())),
        Err(EvalError::Settings(e)) if e.field == "default.resolution"
    ));
}

#[test]
fn a_selected_scene_without_images_is_an_error_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    write_dataset(dir.path(), true);
    // Scene 2: every file present and valid, but scene_camera.json lists no image.
    let empty = dir.path().join("test").join("000002");
    std::fs::create_dir_all(&empty).unwrap();
    for file in ["scene_camera.json", "scene_gt.json", "scene_gt_info.json"] {
        std::fs::write(empty.join(file), "{}").unwrap();
    }
    let ds = Dataset::open(dir.path()).unwrap();
    let e = evaluate(&ds, &config(HdfParams::default()), None, |_, _| Ok(())).unwrap_err();
    assert!(
        matches!(&e, EvalError::EmptyScene { dir } if *dir == empty),
        "{e}"
    );
    assert!(e.to_string().contains("000002"), "{e}");
    let base = eval_settings(HdfParams::default());
    let e = sweep::sweep(&ds, &Selection::default(), &base, &sweep::paper_grid()).unwrap_err();
    assert!(matches!(e, EvalError::EmptyScene { .. }), "{e}");
    // Scene 1 alone still evaluates.
    let mut cfg = config(HdfParams::default());
    cfg.selection.scenes = Some(vec![1]);
    evaluate(&ds, &cfg, None, |_, _| Ok(())).unwrap();
}

#[test]
fn a_frame_errors_reason_is_printed_once() {
    let e = EvalError::Frame {
        scene_id: 1,
        im_id: 2,
        error: PerceptionError::NoIntrinsics { seq: 2 },
    };
    let chain = format!("{:#}", anyhow::Error::new(e));
    assert_eq!(chain.matches("no camera intrinsics").count(), 1, "{chain}");
    assert!(chain.starts_with("scene 000001 image 2: "), "{chain}");
}

#[test]
fn sweep_reads_each_frame_once_and_covers_the_grid() {
    let dir = tempfile::tempdir().unwrap();
    write_dataset(dir.path(), true);
    let ds = Dataset::open(dir.path()).unwrap();
    let base = Settings {
        pose: PoseMode::Oriented,
        ..eval_settings(HdfParams::default())
    };
    let (report, stats) =
        sweep::sweep(&ds, &Selection::default(), &base, &sweep::paper_grid()).unwrap();
    assert_eq!(stats.frames, 1);
    assert_eq!(report.grid.len(), 12);
    assert!(report.grid.iter().all(|r| r.report.overall.mean_iou == 1.0));
    let json = serde_json::to_value(&report).unwrap();
    assert_eq!(json["grid"][3]["ignore_bg"], true);
    assert_eq!(json["grid"][3]["overall"]["entries"], 1);
    assert!(report::sweep_table(&report).lines().count() == 13);
}

/// A camera 0.5 m above the floor, looking horizontally (extrinsics written); an object face at
/// 2 m on columns 10..=19 from the floor up to 0.4 m (rows 17..=24, 80 pixels), the floor in
/// front of it (rows >= 18 where nothing else is), a wall at 6 m elsewhere. The visible box
/// reaches down to the bottom of the image, so it holds floor pixels nearer than the object.
fn write_floor_dataset(root: &Path, extrinsics: bool) {
    let classes = BTreeMap::from([(5, "pallet_truck".to_string())]);
    let models = BTreeMap::from([(
        5,
        ModelInfo {
            min_mm: [-100.0, -100.0, -100.0],
            size_mm: [200.0, 200.0, 200.0],
            diameter_mm: None,
        },
    )]);
    let writer = DatasetWriter::create(root, &classes, Some(&models), None).unwrap();
    let mut scene = writer.scene("test", 1).unwrap();
    let mut raw = vec![6000u16; W * H];
    let mut mask = vec![0u8; W * H];
    for v in 0..H {
        for u in 0..W {
            if (10..=19).contains(&u) && (17..=24).contains(&v) {
                raw[v * W + u] = 2000;
                mask[v * W + u] = 255;
            } else if v >= 18 {
                // Floor: Y = 0.5 m, so Z = 0.5 fy / (v - cy), in mm.
                raw[v * W + u] = (500.0 * 40.0 / (v as f64 - 14.5)).round() as u16;
            }
        }
    }
    let (_, count) = mask_box_and_count(&mask, W);
    let info = GtInfo {
        bbox_obj: [10, 17, 10, 8],
        bbox_visib: [9, 16, 12, 14],
        px_count_all: count,
        px_count_valid: count,
        px_count_visib: count,
        visib_fract: 1.0,
    };
    let pose = GtPose {
        obj_id: 5,
        cam_r_m2c: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        cam_t_m2c_mm: [-250.0, 300.0, 2000.0],
        inst_id: None,
        vel_w_mps: None,
    };
    let instances = [InstanceToWrite {
        pose,
        info,
        mask_visib: Some(&mask),
    }];
    let rgb = RgbImage {
        width: W,
        height: H,
        rgb: vec![90; W * H * 3],
    };
    // World X forward, Y left, Z up -> camera X right, Y down, Z forward; camera at Z = 0.5 m.
    let r = [0.0, -1.0, 0.0, 0.0, 0.0, -1.0, 1.0, 0.0, 0.0];
    scene
        .write_frame(
            0,
            &FrameToWrite {
                rgb: &rgb,
                depth_raw: &raw,
                camera: SceneCamera {
                    intrinsics: k(),
                    depth_scale: 1.0,
                    cam_r_w2c: extrinsics.then_some(r),
                    cam_t_w2c_mm: extrinsics.then_some([0.0, 500.0, 0.0]),
                    time_s: None,
                },
                instances: Some(&instances[..]),
            },
        )
        .unwrap();
    scene.finish().unwrap();
}

fn floor_config(mode: FloorMode) -> EvalConfig {
    let mut c = config(HdfParams::default());
    c.settings.floor = crate::perception::FloorSettings {
        mode,
        margin_m: 0.02,
        ..Default::default()
    };
    c
}

#[test]
fn floor_removal_separates_an_object_from_the_floor() {
    let dir = tempfile::tempdir().unwrap();
    write_floor_dataset(dir.path(), true);
    let ds = Dataset::open(dir.path()).unwrap();
    let run = |mode| {
        let (r, s, _) = evaluate(&ds, &floor_config(mode), None, |_, _| Ok(())).unwrap();
        (r, s)
    };

    // Paper mode: the floor in front of the object shares its bin and is kept.
    let (paper, stats) = run(FloorMode::Off);
    assert_eq!(stats.frames_without_floor, 0);
    let m = &paper.per_class["pallet_truck"];
    assert!(m.mean_iou < 0.7, "{m:?}");
    assert!(m.dist_error_m.unwrap() > 0.1, "{m:?}");

    // Floor from the extrinsics: exactly the object is kept, its box centre is the truth.
    let (ext, stats) = run(FloorMode::Extrinsics);
    assert_eq!(stats.frames_without_floor, 0);
    let m = &ext.per_class["pallet_truck"];
    assert_eq!(m.mean_iou, 1.0, "{m:?}");
    assert!(m.dist_error_m.unwrap() < 1e-9, "{m:?}");

    // RANSAC finds the same floor on the depth alone (every pixel sampled: the image is tiny).
    let mut cfg = floor_config(FloorMode::Ransac);
    cfg.ransac.stride = 1;
    let (ransac, stats, _) = evaluate(&ds, &cfg, None, |_, _| Ok(())).unwrap();
    assert_eq!(stats.frames_without_floor, 0);
    let m = &ransac.per_class["pallet_truck"];
    assert!(m.mean_iou > 0.9, "{m:?}");
    assert!(m.dist_error_m.unwrap() < 0.05, "{m:?}");
}

#[test]
fn floor_removal_needs_a_plane() {
    let dir = tempfile::tempdir().unwrap();
    write_floor_dataset(dir.path(), false);
    let ds = Dataset::open(dir.path()).unwrap();
    let err = evaluate(&ds, &floor_config(FloorMode::Extrinsics), None, |_, _| {
        Ok(())
    })
    .unwrap_err();
    assert!(
        matches!(
            err,
            EvalError::NoExtrinsics {
                scene_id: 1,
                im_id: 0
            }
        ),
        "{err}"
    );
    // When RANSAC finds no plane (here: every sample must be an inlier), the frame is evaluated
    // as in paper mode and counted.
    let dir = tempfile::tempdir().unwrap();
    write_dataset(dir.path(), true);
    let ds = Dataset::open(dir.path()).unwrap();
    let (paper, _, _) = evaluate(&ds, &config(HdfParams::default()), None, |_, _| Ok(())).unwrap();
    let mut strict = floor_config(FloorMode::Ransac);
    strict.ransac.min_inlier_share = 1.0;
    strict.settings.floor.classes = vec!["pallet".into()];
    let (ransac, stats, _) = evaluate(&ds, &strict, None, |_, _| Ok(())).unwrap();
    assert_eq!(stats.frames_without_floor, 1);
    assert_eq!(paper, ransac);
    let mut bad = floor_config(FloorMode::Ransac);
    bad.settings.floor.margin_m = f64::NAN;
    assert!(matches!(
        evaluate(&ds, &bad, None, |_, _| Ok(())),
        Err(EvalError::Settings(e)) if e.field == "floor.margin_m"
    ));
}

#[test]
fn max_depth_leaves_out_farther_instances() {
    let dir = tempfile::tempdir().unwrap();
    write_dataset(dir.path(), true);
    let ds = Dataset::open(dir.path()).unwrap();
    // The visible instance's ground-truth centre is at Z = 2.3 m.
    for (max, kept, beyond) in [(None, 1, 0), (Some(2.4), 1, 0), (Some(2.2), 0, 1)] {
        let selection = Selection {
            max_depth_m: max,
            ..Selection::default()
        };
        let mut seen = 0;
        let stats = for_each_gt_frame(&ds, &selection, |gf| {
            seen += gf.instances.len();
            Ok(())
        })
        .unwrap();
        assert_eq!((seen, stats.instances), (kept, kept), "{max:?}");
        assert_eq!(stats.skipped_beyond_depth, beyond, "{max:?}");
    }
    let mut cfg = config(HdfParams::default());
    cfg.selection.max_depth_m = Some(2.2);
    assert!(matches!(
        evaluate(&ds, &cfg, None, |_, _| Ok(())),
        Err(EvalError::NoneWithinDepth { beyond: 1, .. })
    ));
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        cfg.selection.max_depth_m = Some(bad);
        assert!(matches!(
            evaluate(&ds, &cfg, None, |_, _| Ok(())),
            Err(EvalError::MaxDepth(_))
        ));
    }
}

/// The daemon's pipeline and `eval` give identical 3D detections for the same frames and
/// settings: `eval`'s scorer and the daemon's `FrameProcessor` (with the `ground_truth`
/// detector on the recorded source's frames) run the one perception core.
#[test]
fn the_daemon_and_eval_give_identical_detections() {
    use crate::daemon::pipeline::FrameProcessor;
    use crate::source::FrameSource as _;
    // A generated warehouse recording: stacked pallets, floors, every class.
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    crate::synth::dataset::write_dataset(&crate::synth::dataset::SynthConfig {
        out: root.to_path_buf(),
        scenes: 2,
        images_per_scene: 2,
        seed: 7,
        sensor: crate::synth::sensor::SensorKind::Kinect,
        width: 160,
        height: 120,
        labels: crate::synth::dataset::LabelPolicy::default_for(160, 120),
        motion: Default::default(),
    })
    .unwrap();
    let ds = Dataset::open(root).unwrap();
    let mut s = Settings {
        pose: PoseMode::Oriented,
        ..Settings::default()
    };
    s.classes.insert(
        "pallet".into(),
        HdfParams {
            resolution: 10.0,
            ..Default::default()
        },
    );
    s.height_windows.insert("pallet".into(), 0.2);
    s.floor = crate::perception::FloorSettings {
        mode: FloorMode::Ransac,
        ..Default::default()
    };
    let cfg = EvalConfig {
        selection: Selection::default(),
        settings: s,
        ransac: RansacParams::default(),
        dump_masks: None,
    };
    let compiled = cfg.compile(&gt_class_table(&ds)).unwrap();
    let mut from_eval = Vec::new();
    let mut scorer = Scorer::new();
    let mut results = Vec::new();
    for_each_gt_frame(&ds, &cfg.selection, |gf| {
        scorer.gt_detections(gf, &compiled, None)?;
        let out = scorer.run(gf, &compiled, Some, None, |i, r| {
            results.push((i, r));
        })?;
        from_eval.push(out.to_vec());
        Ok(())
    })
    .unwrap();

    let mut from_daemon = Vec::new();
    for scene in ds.scene_ids("test").unwrap() {
        let mut source =
            crate::source::recorded::RecordedSource::open(root, "test", Some(scene), 1000.0, false)
                .unwrap();
        let mut detector =
            crate::daemon::make_detector("ground_truth", source.class_names(), None, None, None)
                .unwrap();
        let daemon_cfg = Compiled::new(cfg.settings.clone(), detector.class_names()).unwrap();
        let mut p = FrameProcessor::new("r", "c");
        let mut frame = CameraFrame::default();
        while source.next_frame(&mut frame).unwrap() {
            p.process(detector.as_mut(), &frame, &daemon_cfg).unwrap();
            from_daemon.push(p.out.detections.clone());
        }
    }
    // Eval skips instances without visible pixels, the ground-truth detector boxes whatever
    // has a visible box: compare the detections eval's instances produced.
    assert!(!from_eval.is_empty());
    assert_eq!(from_eval.len(), from_daemon.len());
    let mut compared = 0;
    for (e, d) in from_eval.iter().zip(&from_daemon) {
        for det in e {
            assert!(d.contains(det), "{det:?} not in the daemon's {d:?}");
            compared += 1;
        }
    }
    assert!(compared >= 10, "{compared}");
    assert!(results.iter().any(|(_, r)| r.pose.is_some()));
}

#[test]
fn eval_scores_the_pose_published_after_the_stack_pass() {
    // A generated staging recording (ideal depth): pallet and KLT stacks, some of whose boxes
    // the stack pass turns after the inspection hook has seen them (seed 13: since stacks must
    // touch, the stack pass turns none of seed 11's). Eval must score the pose the core
    // publishes, not the one it first made.
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    crate::synth::dataset::write_family_dataset(
        &crate::synth::dataset::SynthConfig {
            out: root.to_path_buf(),
            scenes: 2,
            images_per_scene: 3,
            seed: 13,
            sensor: crate::synth::sensor::SensorKind::Ideal,
            width: 320,
            height: 240,
            labels: crate::synth::dataset::LabelPolicy::default_for(320, 240),
            motion: Default::default(),
        },
        crate::synth::scene::Family::Staging,
    )
    .unwrap();
    let ds = Dataset::open(root).unwrap();
    let cfg = EvalConfig {
        selection: Selection::default(),
        settings: Settings {
            pose: PoseMode::Amodal,
            depth_gate: crate::perception::DepthGate::Floor,
            min_score: 0.0,
            min_points: 2,
            ..Settings::default()
        },
        ransac: RansacParams::default(),
        dump_masks: None,
    };
    assert!(cfg.settings.align_stacks);
    let compiled = cfg.compile(&gt_class_table(&ds)).unwrap();
    let mut scorer = Scorer::new();
    let (mut scored, mut turned) = (0, 0);
    for_each_gt_frame(&ds, &cfg.selection, |gf| {
        scorer.gt_detections(gf, &compiled, None)?;
        let dets = scorer.detections_mut().clone();
        let mut results = Vec::new();
        let out = scorer.run(gf, &compiled, Some, None, |i, r| results.push((i, r)))?;
        let out = out.to_vec();
        for (i, r) in &results {
            let Some(pose) = r.pose else { continue };
            // A published detection of this box has the pose scored.
            assert!(
                out.iter()
                    .any(|d| d.bbox == dets[*i].bbox && d.pose == pose),
                "{:?}: {pose:?} is not published",
                dets[*i].bbox
            );
            scored += 1;
        }
        turned += scorer.core.restacked().len();
        Ok(())
    })
    .unwrap();
    assert!(scored >= 20, "{scored}");
    assert!(
        turned >= 1,
        "no box was turned: the test would not see the stack pass"
    );
}
