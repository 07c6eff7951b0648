//! `hdf3d detect` on a PNG with the tiny known-output model (see tests/detector.rs for how its
//! detections follow from scripts/models/make_tiny_models.py), through the real ONNX Runtime.

use std::path::Path;
use std::process::Command;

#[test]
fn detect_prints_json_boxes_in_original_pixels_highest_score_first() {
    assert!(
        std::env::var_os("ORT_DYLIB_PATH").is_some_and(|p| !p.is_empty()),
        "ORT_DYLIB_PATH is not set: run `make test` or export ORT_DYLIB_PATH=$(scripts/fetch-ort.sh)"
    );
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("grey.png");
    image::RgbImage::from_pixel(128, 96, image::Rgb([200, 200, 200]))
        .save(&png)
        .unwrap();
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/tiny-detect.onnx");
    let out = Command::new(env!("CARGO_BIN_EXE_hdf3d"))
        .args(["detect", "--json", "--conf", "0.5", "--model"])
        .arg(&model)
        .arg("--image")
        .arg(&png)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let a = v.as_array().unwrap();
    assert_eq!(a.len(), 4, "{v}");
    assert_eq!(
        a[0],
        serde_json::json!({"class": "forklift", "class_id": 0, "score": 0.9, "box": [30.0, 36.0, 50.0, 52.0]})
    );
    let classes: Vec<&str> = a.iter().map(|d| d["class"].as_str().unwrap()).collect();
    assert_eq!(classes, ["forklift", "pallet", "pallet", "pallet_truck"]);
    assert_eq!(a[3]["box"], serde_json::json!([100.0, 84.0, 128.0, 96.0]));

    // A missing image is an error naming it, not a panic.
    let out = Command::new(env!("CARGO_BIN_EXE_hdf3d"))
        .args(["detect", "--model"])
        .arg(&model)
        .args(["--image", "/nonexistent.png"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent.png"));
}

#[test]
fn detect_refuses_an_input_size_too_large_to_allocate() {
    assert!(
        std::env::var_os("ORT_DYLIB_PATH").is_some_and(|p| !p.is_empty()),
        "ORT_DYLIB_PATH is not set: run `make test` or export ORT_DYLIB_PATH=$(scripts/fetch-ort.sh)"
    );
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("grey.png");
    image::RgbImage::from_pixel(64, 48, image::Rgb([200, 200, 200]))
        .save(&png)
        .unwrap();
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/yolo11n-random-dyn.onnx");
    let out = Command::new(env!("CARGO_BIN_EXE_hdf3d"))
        .args(["detect", "--imgsz", "100000", "--model"])
        .arg(&model)
        .arg("--image")
        .arg(&png)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    // A clear error and exit status 1, not an allocation failure's abort (134).
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("100000x100000") && stderr.contains("4096"),
        "{stderr}"
    );
}
