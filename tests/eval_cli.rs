//! Runs the real `hdf3d eval` and `hdf3d sweep` binaries on the committed fixture
//! `tests/data/bop_small` (made by `scripts/make_bop_fixture.py`, whose doc describes the scene)
//! and checks their JSON against numbers derived by hand from that scene.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

const FX: f64 = 64.0;
const CX: f64 = 31.5;
const CY: f64 = 23.5;

fn fixture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/bop_small")
}

fn hdf3d(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hdf3d"))
        .args(args)
        .env("RUST_LOG", "warn")
        .output()
        .expect("run hdf3d")
}

fn run_json(args: &[&str]) -> (Value, String) {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("out.json");
    let mut all: Vec<&str> = args.to_vec();
    let json_s = json.to_str().unwrap().to_string();
    all.extend(["--json", &json_s]);
    let out = hdf3d(&all);
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(
        out.status.success(),
        "hdf3d {args:?} failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    (v, stdout)
}

/// Centre of the axis-aligned box of back-projected patches `(x0, x1, y0, y1, z_m)`.
fn centre(patches: &[(f64, f64, f64, f64, f64)]) -> [f64; 3] {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for &(x0, x1, y0, y1, z) in patches {
        for (u, v) in [(x0, y0), (x1, y1)] {
            let p = [(u - CX) * z / FX, (v - CY) * z / FX, z];
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
    }
    [0, 1, 2].map(|a| (lo[a] + hi[a]) / 2.0)
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt()
}

fn close(v: &Value, expected: f64, what: &str) {
    let got = v
        .as_f64()
        .unwrap_or_else(|| panic!("{what}: {v} is not a number"));
    assert!(
        (got - expected).abs() < 1e-9,
        "{what}: got {got}, expected {expected}"
    );
}

const C_FRONT: (f64, f64, f64, f64, f64) = (36.0, 47.0, 14.0, 18.0, 2.5);
const C_TOP: (f64, f64, f64, f64, f64) = (38.0, 47.0, 11.0, 13.0, 2.9);

/// GT centre of C: its full box centre 0.2 m further back.
fn c_gt() -> [f64; 3] {
    let c = centre(&[C_FRONT, C_TOP]);
    [c[0], c[1], c[2] + 0.2]
}

#[test]
fn eval_default_parameters_match_the_hand_derived_numbers() {
    // r = 1, p = 5, ignore_bg: every object is separated from the wall (one bin holds it), so
    // every IoU is 1. Distances: A and D 0.4, B 0.3, C 0.2 (GT centres were placed that way).
    // Yaw: B's model is yawed 30 degrees and its flat face gives yaw 0; the others 0.
    // 3D IoU: A, B, D are flat faces (no volume): 0; C's kept box is its model box shifted
    // 0.2 m of 0.4 m deep: 1/3.
    let ds = fixture();
    let (v, stdout) = run_json(&["eval", "--dataset", ds.to_str().unwrap(), "--boxes", "gt"]);
    let o = &v["overall"];
    assert_eq!(o["entries"], 4);
    close(&o["mean_iou"], 1.0, "mean_iou");
    close(&o["precision50"], 1.0, "precision50");
    assert_eq!(o["fp"], 0);
    assert_eq!(o["empty_masks"], 0);
    close(
        &o["dist_error_m"],
        (0.4 + 0.3 + 0.2 + 0.4) / 4.0,
        "dist_error_m",
    );
    close(&o["yaw_error_deg"], 30.0 / 4.0, "yaw_error_deg");
    close(&o["iou_3d"], (1.0 / 3.0) / 4.0, "iou_3d");
    let pallet = &v["per_class"]["pallet"];
    assert_eq!(pallet["entries"], 3);
    close(
        &pallet["dist_error_m"],
        (0.4 + 0.2 + 0.4) / 3.0,
        "pallet dist",
    );
    close(&pallet["iou_3d"], 1.0 / 9.0, "pallet iou_3d");
    let stillage = &v["per_class"]["stillage"];
    assert_eq!(stillage["entries"], 1);
    close(&stillage["yaw_error_deg"], 30.0, "stillage yaw");
    assert_eq!(
        v.as_object().unwrap().len(),
        2,
        "only overall and per_class"
    );
    // The table is printed.
    assert!(
        stdout.contains("Overall") && stdout.contains("Mean IoU"),
        "{stdout}"
    );
    assert!(
        stdout.contains("1 without visible pixels skipped"),
        "{stdout}"
    );
}

#[test]
fn eval_flags_scenes_and_params_file() {
    let ds = fixture();
    let ds = ds.to_str().unwrap();
    // r = 10 without ignore_bg: B's wall (100 px) beats its object (40 px) and the chosen region
    // (its peak in the farthest bin) keeps nothing; C's top layer (2.9 m) falls in another bin
    // than its front (2.5 m), so only the front's 60 of 90 pixels are kept.
    let (v, _) = run_json(&[
        "eval",
        "--dataset",
        ds,
        "--boxes",
        "gt",
        "--scenes",
        "1",
        "--resolution",
        "10",
        "--height-pct",
        "5",
        "--ignore-bg",
        "false",
    ]);
    let o = &v["overall"];
    assert_eq!(o["entries"], 3, "scene 1 only: A, B, C");
    close(&o["mean_iou"], (1.0 + 0.0 + 60.0 / 90.0) / 3.0, "mean_iou");
    close(&o["precision50"], 2.0 / 3.0, "precision50");
    assert_eq!(
        (o["fp"].as_u64(), o["empty_masks"].as_u64()),
        (Some(1), Some(1))
    );
    let a = 0.4;
    let c = dist(centre(&[C_FRONT]), c_gt());
    close(
        &o["dist_error_m"],
        (a + c) / 2.0,
        "dist over the two estimates",
    );
    assert_eq!(v["per_class"]["stillage"]["dist_error_m"], Value::Null);
    // The same per class from a TOML file: stillage keeps ignore_bg, pallets use r = 10.
    let dir = tempfile::tempdir().unwrap();
    let params = dir.path().join("p.toml");
    std::fs::write(
        &params,
        "[default]\nresolution = 1.0\nmax_height_percentage = 5.0\nignore_bg = true\n\n\
         [classes.pallet]\nresolution = 10.0\nmax_height_percentage = 10.0\nignore_bg = false\n",
    )
    .unwrap();
    let (v, _) = run_json(&[
        "eval",
        "--dataset",
        ds,
        "--boxes",
        "gt",
        "--params",
        params.to_str().unwrap(),
    ]);
    close(&v["per_class"]["stillage"]["mean_iou"], 1.0, "stillage");
    close(
        &v["per_class"]["pallet"]["mean_iou"],
        (1.0 + 60.0 / 90.0 + 1.0) / 3.0,
        "pallet",
    );
    // Oriented pose runs on the same data and keeps the same masks.
    let (v, _) = run_json(&[
        "eval",
        "--dataset",
        ds,
        "--boxes",
        "gt",
        "--pose",
        "oriented",
    ]);
    close(&v["overall"]["mean_iou"], 1.0, "oriented mean_iou");
}

#[test]
fn eval_dumps_masks() {
    let ds = fixture();
    let dir = tempfile::tempdir().unwrap();
    let out = hdf3d(&[
        "eval",
        "--dataset",
        ds.to_str().unwrap(),
        "--boxes",
        "gt",
        "--dump-masks",
        dir.path().to_str().unwrap(),
    ]);
    assert!(out.status.success());
    for (rel, kept) in [
        ("000001/000000_000000.png", 96),
        ("000001/000000_000001.png", 40),
        ("000001/000001_000000.png", 90),
        ("000002/000000_000000.png", 96),
    ] {
        let img = image::open(dir.path().join(rel)).unwrap();
        assert_eq!(img.color(), image::ColorType::L8, "{rel}");
        let img = img.into_luma8();
        assert_eq!(img.dimensions(), (64, 48));
        assert_eq!(
            img.pixels().filter(|p| p.0[0] == 255).count(),
            kept,
            "{rel}"
        );
        assert!(img.pixels().all(|p| p.0[0] == 0 || p.0[0] == 255));
    }
    assert!(
        !dir.path().join("000001/000001_000001.png").exists(),
        "E is not visible"
    );
}

#[test]
fn sweep_covers_the_paper_grid() {
    let ds = fixture();
    let (v, stdout) = run_json(&["sweep", "--dataset", ds.to_str().unwrap()]);
    let grid = v["grid"].as_array().unwrap();
    assert_eq!(grid.len(), 12);
    let c10 = 60.0 / 90.0;
    for row in grid {
        let (r, ignore_bg) = (
            row["resolution"].as_f64().unwrap(),
            row["ignore_bg"].as_bool().unwrap(),
        );
        let c = if r == 1.0 { 1.0 } else { c10 };
        let b = if ignore_bg { 1.0 } else { 0.0 };
        let o = &row["overall"];
        assert_eq!(o["entries"], 4);
        close(&o["mean_iou"], (1.0 + b + c + 1.0) / 4.0, &format!("{row}"));
        assert_eq!(o["fp"], if ignore_bg { 0 } else { 1 });
        assert_eq!(o["empty_masks"], if ignore_bg { 0 } else { 1 });
        close(
            &o["precision50"],
            if ignore_bg { 1.0 } else { 0.75 },
            "precision50",
        );
    }
    let row = &grid[4]; // r = 10, p = 5, ignore_bg false
    assert_eq!(
        (row["resolution"].as_f64(), row["ignore_bg"].as_bool()),
        (Some(10.0), Some(false))
    );
    let c = dist(centre(&[C_FRONT]), c_gt());
    close(
        &row["overall"]["dist_error_m"],
        (0.4 + c + 0.4) / 3.0,
        "dist",
    );
    assert_eq!(
        stdout
            .lines()
            .filter(|l| l.contains("True") || l.contains("False"))
            .count(),
        12
    );
}

/// Runs `eval --boxes gt` on the fixture with `extra` and `--per-instance`: the CSV's header
/// and rows, each row as long as the header.
fn per_instance_rows(extra: &[&str]) -> (Vec<String>, Vec<Vec<String>>) {
    let ds = fixture();
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("rows.csv");
    let mut args = vec!["eval", "--dataset", ds.to_str().unwrap(), "--boxes", "gt"];
    args.extend_from_slice(extra);
    args.extend(["--per-instance", csv.to_str().unwrap()]);
    let out = hdf3d(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    let split = |l: &str| l.split(',').map(String::from).collect::<Vec<_>>();
    let mut lines = text.lines();
    let header = split(lines.next().unwrap());
    let rows: Vec<Vec<String>> = lines.map(split).collect();
    assert!(rows.iter().all(|r| r.len() == header.len()), "{text}");
    (header, rows)
}

#[test]
fn eval_writes_one_csv_row_per_instance_with_the_dumped_masks_counts() {
    let (header, rows) = per_instance_rows(&[]);
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    // The same instances and kept counts as the dumped masks of `eval_dumps_masks`.
    let kept: Vec<(&str, &str, &str, &str)> = rows
        .iter()
        .map(|r| {
            (
                r[col("scene_id")].as_str(),
                r[col("im_id")].as_str(),
                r[col("gt_idx")].as_str(),
                r[col("kept_px")].as_str(),
            )
        })
        .collect();
    for want in [
        ("1", "0", "0", "96"),
        ("1", "0", "1", "40"),
        ("1", "1", "0", "90"),
        ("2", "0", "0", "96"),
    ] {
        assert!(kept.contains(&want), "{want:?} not in {kept:?}");
    }
}

#[test]
fn eval_max_depth_and_floor_classes() {
    let ds = fixture();
    let d = ds.to_str().unwrap();
    // Centres at 2.4, 3.3, 2.9 and 3.4 m: three are within 3.35 m.
    let (all, _) = run_json(&["eval", "--dataset", d, "--boxes", "gt"]);
    let (near, stdout) = run_json(&[
        "eval",
        "--dataset",
        d,
        "--boxes",
        "gt",
        "--max-depth",
        "3.35",
    ]);
    assert_eq!(all["overall"]["entries"], 4);
    assert_eq!(near["overall"]["entries"], 3);
    assert!(
        stdout.contains("1 instances beyond 3.35 m left out"),
        "{stdout}"
    );
    // A height window taller than any object here changes nothing.
    let (wide, _) = run_json(&[
        "eval",
        "--dataset",
        d,
        "--boxes",
        "gt",
        "--height-window",
        "pallet=50",
    ]);
    assert_eq!(wide["overall"], all["overall"]);
    // Options of the amodal pose, each beside it: the depth gate (paper mode is never gated); a
    // mask grown along depth (ground-truth masks); the floor band kept in every read, and left
    // out of masks too; every read's points fitted, not trimmed in height to the class's
    // largest.
    for extra in [
        &["--depth-gate", "floor"][..],
        &["--roi", "mask", "--mask-depth", "grown"],
        &["--floor-band", "keep"],
        &["--floor-band", "all"],
        &["--trim-height", "false"],
        &["--align-rows", "false"],
    ] {
        let mut args = vec!["eval", "--dataset", d, "--boxes", "gt", "--pose", "amodal"];
        args.extend_from_slice(extra);
        let (out, _) = run_json(&args);
        assert_eq!(out["overall"]["entries"], 4, "{extra:?}");
    }
    for (args, needle) in [
        (
            vec!["--depth-gate", "floor"],
            "needs --pose oriented or amodal",
        ),
        (
            vec!["--mask-depth", "grown", "--roi", "mask"],
            "--mask-depth grown needs --pose amodal and --roi mask",
        ),
        (
            vec!["--mask-depth", "grown", "--pose", "amodal"],
            "--mask-depth grown needs --pose amodal and --roi mask",
        ),
        (vec!["--floor-band", "floor"], "--floor-band"),
        (vec!["--trim-height", "yes"], "--trim-height"),
        (vec!["--align-rows", "yes"], "--align-rows"),
        (vec!["--max-depth=-1"], "max depth"),
        (vec!["--max-depth", "1"], "within --max-depth 1 m"),
        (
            vec!["--floor", "ransac", "--floor-classes", "palet"],
            "palet",
        ),
        (vec!["--height-window", "palet=0.2"], "palet"),
        (vec!["--height-window", "pallet=-1"], "-1"),
        (vec!["--height-window", "pallet"], "CLASS=METRES"),
    ] {
        let mut full = vec!["eval", "--dataset", d, "--boxes", "gt"];
        full.extend(args);
        let out = hdf3d(&full);
        assert!(!out.status.success(), "{full:?}");
        assert!(
            String::from_utf8_lossy(&out.stderr).contains(needle),
            "{full:?}"
        );
    }
}

#[test]
fn clear_errors() {
    let ds = fixture();
    // --boxes model is parsed but needs a model.
    let out = hdf3d(&[
        "eval",
        "--dataset",
        ds.to_str().unwrap(),
        "--boxes",
        "model",
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--model"));
    // --params conflicts with the single-set flags.
    let out = hdf3d(&[
        "eval",
        "--dataset",
        ds.to_str().unwrap(),
        "--boxes",
        "gt",
        "--params",
        "x.toml",
        "--resolution",
        "10",
    ]);
    assert!(!out.status.success());
    // Missing ground truth names the file.
    let dir = tempfile::tempdir().unwrap();
    copy_dir(&ds, dir.path());
    std::fs::remove_file(dir.path().join("test/000002/scene_gt.json")).unwrap();
    std::fs::remove_file(dir.path().join("test/000002/scene_gt_info.json")).unwrap();
    for cmd in ["eval", "sweep"] {
        let mut args = vec![cmd, "--dataset", dir.path().to_str().unwrap()];
        if cmd == "eval" {
            args.extend(["--boxes", "gt"]);
        }
        let out = hdf3d(&args);
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("000002") && err.contains("scene_gt.json"),
            "{err}"
        );
    }
    // An unknown scene.
    let out = hdf3d(&[
        "eval",
        "--dataset",
        ds.to_str().unwrap(),
        "--boxes",
        "gt",
        "--scenes",
        "7",
    ]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("000007"));
}

/// The fixture copied into a temp dir with scene 2's `file` replaced by `edit`.
fn broken_fixture(file: &str, edit: impl FnOnce(&Path)) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    copy_dir(&fixture(), dir.path());
    let path = dir.path().join("test/000002").join(file);
    std::fs::remove_file(&path).unwrap();
    edit(&path);
    dir
}

/// stderr of a failing `hdf3d eval` / `sweep` on `dataset`.
fn failure(cmd: &str, dataset: &Path) -> String {
    let mut args = vec![cmd, "--dataset", dataset.to_str().unwrap()];
    if cmd == "eval" {
        args.extend(["--boxes", "gt"]);
    }
    let out = hdf3d(&args);
    assert!(!out.status.success(), "hdf3d {args:?} succeeded");
    String::from_utf8_lossy(&out.stderr).to_string()
}

#[test]
fn an_errors_reason_is_printed_once() {
    // Malformed JSON: serde_json's reason, once, after the file's name.
    let text = "{\"0\": [\n";
    let reason = serde_json::from_str::<Value>(text).unwrap_err().to_string();
    let dir = broken_fixture("scene_gt.json", |p| std::fs::write(p, text).unwrap());
    for cmd in ["eval", "sweep"] {
        let err = failure(cmd, dir.path());
        assert!(
            err.contains("000002/scene_gt.json: malformed JSON"),
            "{err}"
        );
        assert_eq!(err.matches(&reason).count(), 1, "{reason:?} in {err}");
    }
    // An I/O error (the file is a directory): the OS's reason, once.
    let dir = broken_fixture("scene_gt.json", |p| std::fs::create_dir(p).unwrap());
    let gt = dir.path().join("test/000002/scene_gt.json");
    let reason = std::fs::read(&gt).unwrap_err().to_string();
    let err = failure("eval", dir.path());
    assert!(err.contains("000002/scene_gt.json"), "{err}");
    assert_eq!(err.matches(&reason).count(), 1, "{reason:?} in {err}");
    // A scene with no images is refused, naming it.
    let dir = broken_fixture("scene_camera.json", |p| std::fs::write(p, "{}").unwrap());
    let err = failure("eval", dir.path());
    assert!(err.contains("000002") && err.contains("no images"), "{err}");
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_dir(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), target).unwrap();
        }
    }
}

#[test]
fn eval_writes_per_instance_rows_for_ground_truth_masks_too() {
    let (header, rows) = per_instance_rows(&["--roi", "mask"]);
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    assert_eq!(rows.len(), 4, "{rows:?}");
    for r in &rows {
        assert_eq!(r.len(), header.len());
        let px = |name: &str| r[col(name)].parse::<u64>().unwrap();
        // Read through the ground-truth mask: nothing outside it is kept.
        assert!(px("kept_px") > 0, "{r:?}");
        assert_eq!(px("overlap_px"), px("kept_px"), "{r:?}");
        assert!(px("kept_px") <= px("mask_px"), "{r:?}");
    }
}

#[test]
fn eval_refuses_dumped_masks_of_a_mask_read_before_writing_anything() {
    let ds = fixture();
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("rows.csv");
    let masks = dir.path().join("masks");
    let out = hdf3d(&[
        "eval",
        "--dataset",
        ds.to_str().unwrap(),
        "--boxes",
        "gt",
        "--roi",
        "mask",
        "--dump-masks",
        masks.to_str().unwrap(),
        "--per-instance",
        csv.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--dump-masks"), "{err}");
    assert!(!csv.exists(), "a CSV was written before the refusal");
}
