//! Ground truth of generated recordings, read back through the BOP reader: each mask's bounding
//! box is its `bbox_visib`, mask pixels are where that instance is the nearest surface (checked
//! against an independent ray caster), a pallet's ground-truth box is 1.2 x 0.8 x 0.144 m, the
//! ground-truth 3D centre projects inside `bbox_obj`, the sensor models keep their ranges, and
//! the same seed writes the same bytes. Fixtures are generated here, in a temporary directory
//! (160 x 120, a few images).

mod files_common;

use std::path::Path;

use files_common::tree;

use hdf3d::frame::CameraFrame;
use hdf3d::recording::model_box::gt_box;
use hdf3d::recording::Dataset;
use hdf3d::synth::rng::Rng;
use hdf3d::synth::{
    build_scene, write_dataset, FrameGenerator, LabelPolicy, LayoutParams, SensorKind, SynthConfig,
};

fn config(out: &Path, sensor: SensorKind, seed: u64) -> SynthConfig {
    SynthConfig {
        out: out.to_path_buf(),
        scenes: 2,
        images_per_scene: 3,
        seed,
        sensor,
        width: 160,
        height: 120,
        labels: LabelPolicy::ALL,
        motion: Default::default(),
    }
}

#[test]
fn ground_truth_is_consistent_through_the_reader() {
    let tmp = tempfile::tempdir().unwrap();
    let summary = write_dataset(&config(tmp.path(), SensorKind::Ideal, 11)).unwrap();
    assert_eq!(summary.images, 6);
    let ds = Dataset::open(tmp.path()).unwrap();
    assert_eq!(ds.class_name(1), Some("forklift"));
    assert_eq!(ds.class_name(2), Some("pallet"));
    assert_eq!(ds.class_name(3), Some("pallet_truck"));
    assert_eq!(ds.class_name(4), Some("small_load_carrier"));
    assert_eq!(ds.class_name(5), Some("stillage"));
    let models = ds.models_info().expect("models_info.json").clone();
    assert_eq!(models[&2].size_mm, [1200.0, 800.0, 144.0]);
    let cam = *ds.camera().expect("camera.json");
    assert_eq!((cam.width, cam.height), (160, 120));
    let mut frame = CameraFrame::default();
    let mut mask = Vec::new();
    let (mut checked, mut pallets, mut centres) = (0, 0, 0);
    for scene_id in ds.scene_ids("test").unwrap() {
        let mut scene = ds.open_scene("test", scene_id).unwrap();
        assert!(scene.has_gt_info());
        for im in scene.image_ids().to_vec() {
            scene.read_frame(im, &mut frame).unwrap();
            let camera = *scene.camera(im).unwrap();
            assert!(camera.cam_r_w2c.is_some() && camera.cam_t_w2c_mm.is_some());
            let intr = camera.intrinsics;
            // Ideal depth: a reading everywhere inside the hall.
            assert!(frame.depth.to_metres().iter().all(|&d| d > 0.0));
            let gts = scene.ground_truth(im).unwrap().to_vec();
            assert!(!gts.is_empty());
            let mut owner = vec![usize::MAX; 160 * 120];
            for g in &gts {
                let info = g.info.unwrap();
                scene
                    .read_mask_visib(im, g.gt_idx, 160, 120, &mut mask)
                    .unwrap();
                let (bbox, count) = hdf3d::recording::writer::mask_box_and_count(&mask, 160);
                assert_eq!(
                    bbox, info.bbox_visib,
                    "scene {scene_id} im {im} gt {}",
                    g.gt_idx
                );
                assert_eq!(count, info.px_count_visib);
                assert!(info.px_count_visib <= info.px_count_all);
                assert!(info.px_count_valid <= info.px_count_all);
                assert!(info.px_count_all > 0);
                assert!((info.visib_fract - info.visib_fract_from_counts()).abs() < 1e-12);
                for (i, &m) in mask.iter().enumerate() {
                    if m != 0 {
                        assert_eq!(owner[i], usize::MAX, "two masks share a pixel");
                        owner[i] = g.gt_idx;
                    }
                }
                let model = &models[&g.pose.obj_id];
                let b = gt_box(model, &g.pose);
                if g.class_name == "pallet" {
                    let s = b.size_m;
                    assert!((s[0] - 1.2).abs() < 1e-9 && (s[1] - 0.8).abs() < 1e-9);
                    assert!((s[2] - 0.144).abs() < 1e-9);
                    pallets += 1;
                }
                // The centre of an instance in view projects inside its bbox_obj.
                if b.center_m[2] > 0.3 && info.px_count_visib > 0 {
                    let (u, v) = intr.project(b.center_m).unwrap();
                    let [x, y, w, h] = info.bbox_obj;
                    assert!(
                        u >= x as f64 - 0.5
                            && u <= (x + w) as f64 - 0.5
                            && v >= y as f64 - 0.5
                            && v <= (y + h) as f64 - 0.5,
                        "centre ({u}, {v}) outside bbox_obj {:?} of {}",
                        info.bbox_obj,
                        g.class_name
                    );
                    let vis = info.bbox_visib;
                    assert!(vis[0] >= x && vis[1] >= y);
                    assert!(vis[0] + vis[2] <= x + w && vis[1] + vis[3] <= y + h);
                    centres += 1;
                }
                checked += 1;
            }
            // The reader's ground-truth boxes are the non-empty visible boxes.
            let boxes = frame.ground_truth.as_ref().unwrap();
            let visible = gts
                .iter()
                .filter(|g| g.info.unwrap().px_count_visib > 0)
                .count();
            assert_eq!(boxes.len(), visible);
        }
    }
    assert!(checked > 20, "{checked}");
    assert!(pallets > 0 && centres > 10, "{pallets} {centres}");
}

#[test]
fn masks_are_the_nearest_instance_by_an_independent_ray_caster() {
    let images = 12;
    let scene = build_scene(4, 1, &LayoutParams { images });
    let mut gen = FrameGenerator::new(160, 120, SensorKind::Ideal);
    let intr = gen.intrinsics();
    let (mut mismatches, mut total) = (0usize, 0usize);
    for im in [0, 5, 11] {
        gen.generate(&scene, im, images, &mut Rng::new(1));
        let cam = gen.world_to_camera;
        let inv = cam.inverse();
        let origin = inv.apply([0.0; 3]);
        for v in (0..120).step_by(3) {
            for u in (0..160).step_by(3) {
                let d_cam = [
                    (u as f64 - intr.cx) / intr.fx,
                    (v as f64 - intr.cy) / intr.fy,
                    1.0,
                ];
                let dir = inv.rotate(d_cam);
                let i = v * 160 + u;
                let hit = scene.world.raycast(origin, dir, 0.05);
                total += 1;
                let (t, id) = hit.expect("closed hall: every ray hits something");
                // With a camera-frame direction of unit Z, the ray parameter is planar depth.
                let z = gen.ideal_depth_m()[i];
                if gen.ids[i] != id || (z - t).abs() > 1e-6 * t.max(1.0) {
                    mismatches += 1;
                }
            }
        }
    }
    // Pixel centres exactly on an edge may go either way; anything more is a bug.
    assert!(
        mismatches * 1000 <= total,
        "{mismatches} of {total} pixels disagree with the ray caster"
    );
}

#[test]
fn same_seed_same_bytes_other_seed_other_bytes() {
    let (a, b, c) = (
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
    );
    for sensor in [SensorKind::Kinect] {
        write_dataset(&config(a.path(), sensor, 3)).unwrap();
        write_dataset(&config(b.path(), sensor, 3)).unwrap();
        write_dataset(&config(c.path(), sensor, 4)).unwrap();
        let (ta, tb, tc) = (tree(a.path()), tree(b.path()), tree(c.path()));
        assert!(ta.len() > 20);
        assert_eq!(ta.keys().collect::<Vec<_>>(), tb.keys().collect::<Vec<_>>());
        for (k, v) in &ta {
            assert!(tb[k] == *v, "{} differs between two runs", k);
        }
        assert_ne!(ta, tc);
    }
}

#[test]
fn sensor_sets_keep_their_ranges() {
    for (sensor, lo, hi) in [
        (SensorKind::Kinect, 500u16, 5500u16),
        (SensorKind::Stereo, 300, 15000),
    ] {
        let tmp = tempfile::tempdir().unwrap();
        let mut cfg = config(tmp.path(), sensor, 8);
        cfg.scenes = 1;
        write_dataset(&cfg).unwrap();
        let ds = Dataset::open(tmp.path()).unwrap();
        let mut scene = ds.open_scene("test", 1).unwrap();
        let mut frame = CameraFrame::default();
        let (mut zeros, mut n) = (0, 0);
        for im in scene.image_ids().to_vec() {
            scene.read_frame(im, &mut frame).unwrap();
            for d in frame.depth.to_metres() {
                n += 1;
                if d == 0.0 {
                    zeros += 1;
                } else {
                    let mm = (d * 1000.0).round() as u16;
                    assert!((lo..=hi).contains(&mm), "{sensor:?}: {mm} mm");
                }
            }
            for g in scene.ground_truth(im).unwrap() {
                let info = g.info.unwrap();
                assert!(info.px_count_valid <= info.px_count_all);
            }
        }
        assert!(
            zeros > 0 && zeros < n,
            "{sensor:?}: {zeros} of {n} without reading"
        );
    }
}

#[test]
fn label_policy_lists_only_what_it_labels() {
    let (all_dir, some_dir) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let all = config(all_dir.path(), SensorKind::Ideal, 21);
    let policy = LabelPolicy {
        min_visib_px: 60,
        min_visib_fract: 0.3,
    };
    let some = SynthConfig {
        out: some_dir.path().to_path_buf(),
        labels: policy,
        ..all.clone()
    };
    let (sa, ss) = (write_dataset(&all).unwrap(), write_dataset(&some).unwrap());
    assert!(
        ss.instances > 0 && ss.instances < sa.instances,
        "{ss:?} vs {sa:?}"
    );
    let (da, ds) = (
        Dataset::open(all_dir.path()).unwrap(),
        Dataset::open(some_dir.path()).unwrap(),
    );
    let mut kept = 0;
    for scene_id in 1..=2 {
        let (a, s) = (
            da.open_scene("test", scene_id).unwrap(),
            ds.open_scene("test", scene_id).unwrap(),
        );
        for im in a.image_ids().to_vec() {
            let labelled = s.ground_truth(im).unwrap();
            // The labelled entries are exactly the entries of the full listing that pass.
            let expected: Vec<_> = a
                .ground_truth(im)
                .unwrap()
                .iter()
                .filter(|g| {
                    let info = g.info.unwrap();
                    info.px_count_visib >= 60 && info.visib_fract >= 0.3
                })
                .map(|g| (g.pose.obj_id, g.info.unwrap().bbox_visib))
                .collect();
            let got: Vec<_> = labelled
                .iter()
                .map(|g| (g.pose.obj_id, g.info.unwrap().bbox_visib))
                .collect();
            assert_eq!(got, expected, "scene {scene_id} image {im}");
            kept += got.len();
        }
    }
    assert_eq!(kept as u64, ss.instances);
    // Same pixels: the policy changes the listing, not the images.
    let (ta, ts) = (tree(all_dir.path()), tree(some_dir.path()));
    for (k, v) in &ta {
        if k.contains("/depth/") || k.contains("/rgb/") {
            assert!(ts[k] == *v, "{} differs", k);
        }
    }
}
