//! `hdf3d synth --randomise --yolo` end to end on tiny sets: the YOLO layout, label rows that
//! parse (class ids in `LOCO_CLASSES` order, vertices in `0..=1`), one row per labelled
//! instance of the same set written as BOP, randomised output a pure function of the seed and
//! different from the plain generator's.

mod files_common;

use std::path::Path;

use files_common::tree;

use hdf3d::recording::Dataset;
use hdf3d::synth::{
    write_family_dataset, write_family_dataset_with, write_yolo_dataset, Family, LabelPolicy,
    Randomisation, SensorKind, SynthConfig, YoloSplit,
};

fn cfg(out: &Path, seed: u64) -> SynthConfig {
    SynthConfig {
        out: out.to_path_buf(),
        scenes: 2,
        images_per_scene: 3,
        seed,
        sensor: SensorKind::Kinect,
        width: 160,
        height: 120,
        labels: LabelPolicy::default_for(160, 120),
        motion: Default::default(),
    }
}

#[test]
fn yolo_export_of_a_randomised_set() {
    let r = Randomisation::broad();
    for family in [Family::Aisle, Family::Staging] {
        let dir = tempfile::tempdir().unwrap();
        let c = cfg(dir.path(), 7);
        let summary =
            write_yolo_dataset(&c, family, Some(&r), YoloSplit { val_scenes: 1 }).unwrap();
        assert_eq!(summary.images, 6);
        assert!(summary.instances > 0, "{family:?}: no labels at all");
        let yaml = std::fs::read_to_string(dir.path().join("data.yaml")).unwrap();
        assert!(yaml.contains("  0: forklift\n  1: pallet\n  2: pallet_truck\n  3: small_load_carrier\n  4: stillage\n"));
        let all = tree(dir.path());
        let train = all
            .iter()
            .filter(|(n, _)| n.starts_with("images/train/"))
            .count();
        let val = all
            .iter()
            .filter(|(n, _)| n.starts_with("images/val/"))
            .count();
        assert_eq!((train, val), (3, 3));
        let mut rows = 0;
        for (name, bytes) in all.iter().filter(|(n, _)| n.starts_with("labels/")) {
            let text = std::str::from_utf8(bytes).unwrap();
            for line in text.lines() {
                let v: Vec<&str> = line.split(' ').collect();
                let class: usize = v[0].parse().unwrap();
                assert!(class < 5, "{name}: {line}");
                assert!(v.len() >= 7 && v.len() % 2 == 1, "{name}: {line}");
                for x in &v[1..] {
                    let x: f64 = x.parse().unwrap();
                    assert!((0.0..=1.0).contains(&x), "{name}: {line}");
                }
                rows += 1;
            }
        }
        assert_eq!(rows as u64, summary.instances);
        // Images are JPEGs of the configured size.
        let (_, jpg) = all.iter().find(|(n, _)| n.ends_with(".jpg")).unwrap();
        let img = image::load_from_memory(jpg).unwrap();
        assert_eq!((img.width(), img.height()), (160, 120));
        // The same seed writes the same bytes.
        let again = tempfile::tempdir().unwrap();
        write_yolo_dataset(
            &cfg(again.path(), 7),
            family,
            Some(&r),
            YoloSplit { val_scenes: 1 },
        )
        .unwrap();
        assert!(tree(again.path()) == all, "{family:?}: not deterministic");
    }
}

#[test]
fn randomised_bop_set_reads_back_with_its_own_cameras_and_differs_from_the_plain_one() {
    let plain = tempfile::tempdir().unwrap();
    let rand = tempfile::tempdir().unwrap();
    write_family_dataset(&cfg(plain.path(), 3), Family::Aisle).unwrap();
    let r = Randomisation::broad();
    write_family_dataset_with(&cfg(rand.path(), 3), Family::Aisle, Some(&r)).unwrap();
    assert!(tree(plain.path()) != tree(rand.path()));
    let ds = Dataset::open(rand.path()).unwrap();
    let mut fx = Vec::new();
    for scene_id in ds.scene_ids("test").unwrap() {
        let scene = ds.open_scene("test", scene_id).unwrap();
        for &im in scene.image_ids() {
            fx.push(scene.camera(im).unwrap().intrinsics.fx);
        }
    }
    assert_eq!(fx.len(), 6);
    // A random field of view per frame.
    fx.dedup();
    assert!(fx.len() > 1, "{fx:?}");
}
