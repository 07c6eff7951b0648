//! `hdf3d synth --movers` and `hdf3d eval --tracks`, through the real binary: the ground truth
//! for tracks (scene-stable `inst_id`, `vel_w_mps`, `time_s`) is written and read back, movers
//! really move, every sensor of one seed holds the same movers, and the tracking metrics come out
//! under `tracks` beside `overall`.

use std::path::Path;
use std::process::{Command, Output};

use serde_json::Value;

fn hdf3d(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hdf3d"))
        .args(args)
        .env("RUST_LOG", "warn")
        .output()
        .expect("run hdf3d")
}

fn ok(out: &Output, what: &str) -> String {
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(
        out.status.success(),
        "{what} failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

fn read_json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn synth(out: &Path, family: &str, sensor: &str) {
    synth_with(out, family, sensor, &[]);
}

fn synth_with(out: &Path, family: &str, sensor: &str, extra: &[&str]) {
    let o = out.to_str().unwrap();
    let mut args = vec![
        "synth", "--out", o, "--family", family, "--sensor", sensor, "--scenes", "1", "--images",
        "24", "--width", "320", "--height", "240", "--seed", "5", "--movers", "3",
    ];
    args.extend_from_slice(extra);
    ok(&hdf3d(&args), "synth");
}

/// The instances a data set's first scene lists moving at some image, with their velocity.
fn movers(root: &Path) -> std::collections::BTreeMap<u64, Vec<f64>> {
    let gt = read_json(&root.join("test/000001/scene_gt.json"));
    let mut out = std::collections::BTreeMap::new();
    for entries in gt.as_object().unwrap().values() {
        for e in entries.as_array().unwrap() {
            let v: Vec<f64> = serde_json::from_value(e["vel_w_mps"].clone()).unwrap();
            if v[0].hypot(v[1]) > 0.1 {
                out.insert(e["inst_id"].as_u64().unwrap(), v);
            }
        }
    }
    out
}

#[test]
fn every_sensor_of_one_seed_sees_the_same_movers() {
    // Movers are placed in the narrowest sensor's field of view, so the wider ones list every
    // mover the ideal camera does, with the same id and velocity (everything in view listed,
    // however little of it shows).
    for family in ["aisle", "staging"] {
        let all = ["--min-visib-px", "0", "--min-visib-fract", "0"];
        let sets: Vec<_> = ["ideal", "kinect", "stereo"]
            .into_iter()
            .map(|sensor| {
                let dir = tempfile::tempdir().unwrap();
                synth_with(dir.path(), family, sensor, &all);
                (sensor, movers(dir.path()))
            })
            .collect();
        let ideal = &sets[0].1;
        assert!(!ideal.is_empty(), "{family}: no movers in view");
        for (sensor, seen) in &sets[1..] {
            for (id, v) in ideal {
                assert_eq!(seen.get(id), Some(v), "{family} {sensor}: mover {id}");
            }
        }
    }
}

#[test]
fn synth_writes_track_ground_truth_and_movers_move() {
    let dir = tempfile::tempdir().unwrap();
    synth(dir.path(), "staging", "ideal");
    let scene = dir.path().join("test/000001");
    let cams = read_json(&scene.join("scene_camera.json"));
    let gt = read_json(&scene.join("scene_gt.json"));
    // Times: evenly spaced, starting at 0, at the default 1.5 m/s.
    let t0 = cams["0"]["time_s"].as_f64().unwrap();
    let t1 = cams["1"]["time_s"].as_f64().unwrap();
    let t2 = cams["2"]["time_s"].as_f64().unwrap();
    assert_eq!(t0, 0.0);
    assert!(
        t1 > 0.0 && ((t2 - t1) - (t1 - t0)).abs() < 1e-5,
        "{t0} {t1} {t2}"
    );
    // Every entry has an id and a velocity; movers have a speed, and their world position
    // (camera-to-world of cam_t_m2c) advances by v * dt.
    let world = |im: &str, e: &Value| -> [f64; 3] {
        let r: Vec<f64> = serde_json::from_value(cams[im]["cam_R_w2c"].clone()).unwrap();
        let t: Vec<f64> = serde_json::from_value(cams[im]["cam_t_w2c"].clone()).unwrap();
        let p: Vec<f64> = serde_json::from_value(e["cam_t_m2c"].clone()).unwrap();
        let d = [p[0] - t[0], p[1] - t[1], p[2] - t[2]];
        // x_w = R^T (x_c - t), millimetres to metres.
        [0, 1, 2].map(|j| (0..3).map(|i| r[3 * i + j] * d[i]).sum::<f64>() / 1000.0)
    };
    let mut moving_pairs = 0;
    let images: Vec<String> = (0..24).map(|i| i.to_string()).collect();
    for w in images.windows(2) {
        let dt = cams[&w[1]]["time_s"].as_f64().unwrap() - cams[&w[0]]["time_s"].as_f64().unwrap();
        for a in gt[&w[0]].as_array().unwrap() {
            let id = a["inst_id"].as_u64().unwrap();
            let v: Vec<f64> = serde_json::from_value(a["vel_w_mps"].clone()).unwrap();
            let Some(b) = gt[&w[1]]
                .as_array()
                .unwrap()
                .iter()
                .find(|b| b["inst_id"].as_u64() == Some(id))
            else {
                continue;
            };
            // A mover that starts or stops between the two images moved part of the time.
            if b["vel_w_mps"] != a["vel_w_mps"] {
                continue;
            }
            let (pa, pb) = (world(&w[0], a), world(&w[1], b));
            for k in 0..3 {
                assert!(
                    (pb[k] - pa[k] - v[k] * dt).abs() < 2e-3,
                    "instance {id}: moved {} in {dt} s at {v:?}",
                    pb[k] - pa[k]
                );
            }
            if v[0].hypot(v[1]) > 0.1 {
                moving_pairs += 1;
            }
        }
    }
    assert!(moving_pairs >= 5, "only {moving_pairs} moving image pairs");
}

#[test]
fn eval_tracks_scores_ground_truth_boxes_on_both_families_and_every_sensor() {
    for (family, sensor) in [
        ("aisle", "ideal"),
        ("staging", "ideal"),
        ("aisle", "kinect"),
        ("staging", "stereo"),
    ] {
        let dir = tempfile::tempdir().unwrap();
        synth(dir.path(), family, sensor);
        let json = dir.path().join("eval.json");
        let mut args = vec![
            "eval",
            "--dataset",
            dir.path().to_str().unwrap(),
            "--boxes",
            "gt",
            "--pose",
            "amodal",
            "--tracks",
            "--json",
            json.to_str().unwrap(),
        ];
        if sensor == "kinect" {
            // The sensor's working range: beyond it there is no depth, so no 3D box to track.
            args.extend(["--max-depth", "5.5"]);
        }
        let stdout = ok(&hdf3d(&args), "eval --tracks");
        assert!(stdout.contains("Tracks:"), "{stdout}");
        let v = read_json(&json);
        assert!(v["overall"].is_object());
        let t = &v["tracks"];
        for key in ["mota", "idf1", "id_switches_per_100", "velocity_error_mps"] {
            assert!(t[key].is_number(), "{family}/{sensor}: tracks.{key}: {t}");
        }
        assert!(t["per_class"].is_object());
        let idf1 = t["idf1"].as_f64().unwrap();
        let mota = t["mota"].as_f64().unwrap();
        // Ground-truth boxes: every labelled instance has a box, so the misses are the boxes
        // without a 3D estimate; what is left to lose is identities.
        assert!(idf1 > 0.8, "{family}/{sensor}: IDF1 {idf1}: {t}");
        assert!(mota > 0.5, "{family}/{sensor}: MOTA {mota}: {t}");
        let gt_frames = t["gt_track_frames"].as_u64().unwrap();
        assert!(gt_frames > 30, "{family}/{sensor}: {gt_frames}");
    }
}

#[test]
fn eval_tracks_refuses_a_recording_without_instance_ids_or_times() {
    refused_on_the_fixture(&["--tracks"], &["time_s", "inst_id"]);
    refused_on_the_fixture(&["--tracks", "--fps", "10"], &["inst_id"]);
}

/// `hdf3d eval --boxes gt` with `args` on the committed fixture (no instance ids, no times)
/// fails, its error naming one of `names`.
fn refused_on_the_fixture(args: &[&str], names: &[&str]) {
    let fixture = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/bop_small");
    let mut all = vec![
        "eval",
        "--dataset",
        fixture.to_str().unwrap(),
        "--boxes",
        "gt",
    ];
    all.extend_from_slice(args);
    let out = hdf3d(&all);
    assert!(!out.status.success(), "{args:?}");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(names.iter().any(|n| err.contains(n)), "{args:?}: {err}");
}

#[test]
fn holding_each_tracks_length_axis_turns_mask_read_boxes_and_leaves_whole_box_reads_alone() {
    let run = |dataset: &Path, roi: &str, hold: &str| {
        let json = dataset.join(format!("eval-{roi}-{hold}.json"));
        let args = [
            "eval",
            "--dataset",
            dataset.to_str().unwrap(),
            "--boxes",
            "gt",
            "--roi",
            roi,
            "--pose",
            "amodal",
            "--tracks",
            "--hold-length-axis",
            hold,
            "--json",
            json.to_str().unwrap(),
        ];
        ok(&hdf3d(&args), "eval --tracks --hold-length-axis");
        let v = read_json(&json);
        // Read through masks, the report is the detected one's (the filter's figures under
        // `filter`).
        let o = match v.get("filter") {
            Some(f) => &f["overall"],
            None => &v["overall"],
        };
        let f = |k: &str| o[k].as_f64().unwrap_or_else(|| panic!("{k}: {o}"));
        (
            f("yaw_error_deg"),
            f("iou_3d"),
            v["tracks"]["idf1"].as_f64().unwrap(),
        )
    };
    for family in ["aisle", "staging"] {
        let dir = tempfile::tempdir().unwrap();
        synth(dir.path(), family, "ideal");
        // Read through masks, the boxes whose prior allows either length axis are turned to
        // their track's: the yaw error falls, the 3D IoU does not.
        let (off, on) = (
            run(dir.path(), "mask", "false"),
            run(dir.path(), "mask", "true"),
        );
        assert!(on.0 < off.0 - 1.0, "{family}: yaw {off:?} -> {on:?}");
        assert!(on.1 >= off.1, "{family}: 3D IoU {off:?} -> {on:?}");
        // Boxes read whole give no evidence: nothing changes.
        assert_eq!(
            run(dir.path(), "box", "false"),
            run(dir.path(), "box", "true"),
            "{family}"
        );
    }
    // Without --tracks the flag is refused.
    refused_on_the_fixture(&["--hold-length-axis", "true"], &["--tracks"]);
}
