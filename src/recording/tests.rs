use std::collections::BTreeMap;
use std::path::Path;

use super::writer::{mask_box_and_count, DatasetWriter, FrameToWrite, InstanceToWrite};
use super::*;
use crate::image::{DepthImage, RgbImage};

const W: usize = 8;
const H: usize = 6;

fn intrinsics() -> Intrinsics {
    Intrinsics {
        fx: 50.0,
        fy: 51.0,
        cx: 3.5,
        cy: 2.5,
    }
}

fn camera(depth_scale: f64) -> SceneCamera {
    SceneCamera {
        intrinsics: intrinsics(),
        depth_scale,
        cam_r_w2c: Some([1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]),
        cam_t_w2c_mm: Some([0.0, -1200.0, 0.0]),
        time_s: None,
    }
}

fn rgb(seed: u8) -> RgbImage {
    RgbImage {
        width: W,
        height: H,
        rgb: (0..W * H * 3)
            .map(|i| (i as u8).wrapping_mul(seed))
            .collect(),
    }
}

fn depth_raw(seed: u16) -> Vec<u16> {
    (0..W * H)
        .map(|i| {
            if i % 7 == 0 {
                0
            } else {
                1000 + seed * 10 + i as u16
            }
        })
        .collect()
}

fn mask(x1: usize, x2: usize) -> Vec<u8> {
    (0..W * H)
        .map(|i| {
            if (x1..=x2).contains(&(i % W)) && i / W >= 1 {
                255
            } else {
                0
            }
        })
        .collect()
}

fn pose(obj_id: u32, z_mm: f64) -> GtPose {
    GtPose {
        obj_id,
        cam_r_m2c: [0.0, 0.0, 1.0, 0.0, 1.0, 0.0, -1.0, 0.0, 0.0],
        cam_t_m2c_mm: [10.0, 20.0, z_mm],
        inst_id: None,
        vel_w_mps: None,
    }
}

fn info_of(m: &[u8]) -> GtInfo {
    let (bbox, count) = mask_box_and_count(m, W);
    GtInfo {
        bbox_obj: bbox,
        bbox_visib: bbox,
        px_count_all: count,
        px_count_valid: count,
        px_count_visib: count,
        visib_fract: 1.0,
    }
}

fn classes() -> BTreeMap<u32, String> {
    BTreeMap::from([(1, "pallet".to_string()), (2, "stillage".to_string())])
}

fn models() -> BTreeMap<u32, ModelInfo> {
    BTreeMap::from([(
        1,
        ModelInfo {
            min_mm: [-600.0, -72.0, -400.0],
            size_mm: [1200.0, 144.0, 800.0],
            diameter_mm: Some(1449.5),
        },
    )])
}

/// Writes a dataset with one scene of two frames (images 0 and 3, written out of order) and
/// ground truth on both.
fn write_fixture(root: &Path) {
    let ds_camera = DatasetCamera {
        intrinsics: intrinsics(),
        width: W,
        height: H,
        depth_scale: 1.0,
    };
    let writer =
        DatasetWriter::create(root, &classes(), Some(&models()), Some(&ds_camera)).unwrap();
    let mut scene = writer.scene("test", 2).unwrap();
    let (m0, m1) = (mask(1, 3), mask(5, 6));
    for (im_id, seed) in [(3u32, 2u8), (0, 1)] {
        let (rgb, raw) = (rgb(seed), depth_raw(u16::from(seed)));
        let instances = [
            InstanceToWrite {
                pose: pose(1, 2500.0),
                info: info_of(&m0),
                mask_visib: Some(&m0),
            },
            InstanceToWrite {
                pose: pose(2, 4000.0),
                info: info_of(&m1),
                mask_visib: Some(&m1),
            },
        ];
        scene
            .write_frame(
                im_id,
                &FrameToWrite {
                    rgb: &rgb,
                    depth_raw: &raw,
                    camera: camera(0.5),
                    instances: Some(&instances),
                },
            )
            .unwrap();
    }
    scene.finish().unwrap();
}

#[test]
fn round_trip_write_then_read() {
    let dir = tempfile::tempdir().unwrap();
    write_fixture(dir.path());
    let ds = Dataset::open(dir.path()).unwrap();
    assert_eq!(ds.classes(), &classes());
    assert_eq!(ds.models_info(), Some(&models()));
    assert_eq!(ds.camera().unwrap().width, W);
    assert_eq!(ds.splits().unwrap(), vec!["test".to_string()]);
    assert_eq!(ds.scene_ids("test").unwrap(), vec![2]);
    let mut scene = ds.open_scene("test", 2).unwrap();
    assert_eq!(scene.image_ids(), &[0, 3]);
    assert_eq!(scene.camera(3), Some(&camera(0.5)));
    let mut frame = CameraFrame::default();
    for (im_id, seed) in [(0u32, 1u8), (3, 2)] {
        scene.read_frame(im_id, &mut frame).unwrap();
        assert_eq!(frame.rgb, rgb(seed));
        let expect = DepthImage::from_raw_u16(W, H, depth_raw(u16::from(seed)), 0.5).unwrap();
        assert_eq!(frame.depth, expect);
        assert_eq!(frame.intrinsics, Some(intrinsics()));
        let gt = frame.ground_truth.as_ref().unwrap();
        assert_eq!(gt.len(), 2);
        assert_eq!(gt[0].class_name, "pallet");
        assert_eq!(
            gt[0].bbox,
            PixelBox {
                x1: 1,
                y1: 1,
                x2: 3,
                y2: 5
            }
        );
        assert_eq!(gt[1].gt_idx, 1);
        let inst = scene.ground_truth(im_id).unwrap();
        assert_eq!(inst[1].pose, pose(2, 4000.0));
        assert_eq!(inst[0].info, Some(info_of(&mask(1, 3))));
        let mut m = Vec::new();
        scene.read_mask_visib(im_id, 1, W, H, &mut m).unwrap();
        assert_eq!(m, mask(5, 6));
    }
    assert_eq!(frame.seq, 1);
}

#[test]
fn writer_output_is_deterministic() {
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    write_fixture(a.path());
    write_fixture(b.path());
    for rel in [
        "classes.json",
        "models_info.json",
        "camera.json",
        "test/000002/scene_camera.json",
        "test/000002/scene_gt.json",
        "test/000002/scene_gt_info.json",
        "test/000002/rgb/000003.png",
        "test/000002/depth/000000.png",
        "test/000002/mask_visib/000003_000001.png",
    ] {
        let (x, y) = (
            std::fs::read(a.path().join(rel)).unwrap(),
            std::fs::read(b.path().join(rel)).unwrap(),
        );
        assert_eq!(x, y, "{rel}");
    }
    let gt = std::fs::read_to_string(a.path().join("test/000002/scene_gt.json")).unwrap();
    assert!(gt.find("\"0\"").unwrap() < gt.find("\"3\"").unwrap());
}

#[test]
fn recording_without_ground_truth() {
    let dir = tempfile::tempdir().unwrap();
    let writer = DatasetWriter::create(dir.path(), &classes(), None, None).unwrap();
    let mut scene = writer.scene("robot", 7).unwrap();
    let (rgb, raw) = (rgb(1), depth_raw(1));
    scene
        .write_frame(
            5,
            &FrameToWrite {
                rgb: &rgb,
                depth_raw: &raw,
                camera: camera(1.0),
                instances: None,
            },
        )
        .unwrap();
    scene.finish().unwrap();
    let ds = Dataset::open(dir.path()).unwrap();
    assert!(ds.models_info().is_none() && ds.camera().is_none());
    let mut scene = ds.open_scene("robot", 7).unwrap();
    assert!(!scene.has_ground_truth());
    assert!(matches!(
        scene.ground_truth(5),
        Err(RecordingError::NoGroundTruth { .. })
    ));
    let mut frame = CameraFrame::default();
    scene.read_frame(5, &mut frame).unwrap();
    assert!(frame.ground_truth.is_none());
    assert!(matches!(
        scene.read_frame(6, &mut frame),
        Err(RecordingError::UnknownImage { im_id: 6, .. })
    ));
}

#[test]
fn depth_conversion_to_raw() {
    let d = DepthImage::from_metres(5, 1, vec![1.2345, 0.0, f32::NAN, 100.0, -1.0]).unwrap();
    let mut raw = Vec::new();
    writer::depth_to_raw(&d, 0.1, &mut raw);
    assert_eq!(raw, vec![12345, 0, 0, 0, 0]);
}

// ---- broken fixtures: every error names the file (and the field) ----

fn fixture() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    write_fixture(dir.path());
    dir
}

fn scene_file(dir: &Path, name: &str) -> std::path::PathBuf {
    dir.join("test/000002").join(name)
}

fn open_err(dir: &Path) -> RecordingError {
    match Dataset::open(dir).and_then(|d| d.open_scene("test", 2)) {
        Ok(_) => panic!("expected an error"),
        Err(e) => e,
    }
}

fn read_err(dir: &Path, im_id: u32) -> RecordingError {
    let mut scene = Dataset::open(dir).unwrap().open_scene("test", 2).unwrap();
    let mut frame = CameraFrame::default();
    match scene.read_frame(im_id, &mut frame) {
        Ok(()) => panic!("expected an error"),
        Err(e) => e,
    }
}

fn edit_json(path: &Path, f: impl FnOnce(&mut serde_json::Value)) {
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    f(&mut v);
    std::fs::write(path, serde_json::to_string(&v).unwrap()).unwrap();
}

#[test]
fn missing_classes_json() {
    let dir = fixture();
    std::fs::remove_file(dir.path().join("classes.json")).unwrap();
    let e = open_err(dir.path());
    assert!(matches!(&e, RecordingError::MissingFile { path } if path.ends_with("classes.json")));
    assert!(e.to_string().contains("classes.json"), "{e}");
}

#[test]
fn missing_scene_camera_and_images() {
    let dir = fixture();
    std::fs::remove_file(dir.path().join("test/000002/depth/000003.png")).unwrap();
    let e = read_err(dir.path(), 3);
    assert!(
        matches!(&e, RecordingError::MissingFile { path } if path.ends_with("depth/000003.png"))
    );
    std::fs::remove_file(scene_file(dir.path(), "scene_camera.json")).unwrap();
    let e = open_err(dir.path());
    assert!(
        matches!(&e, RecordingError::MissingFile { path } if path.ends_with("scene_camera.json"))
    );
    assert!(matches!(
        Dataset::open(dir.path()).unwrap().open_scene("test", 9),
        Err(RecordingError::MissingFile { .. })
    ));
}

#[test]
fn malformed_json_names_the_file() {
    let dir = fixture();
    std::fs::write(scene_file(dir.path(), "scene_gt.json"), "{\"0\": [").unwrap();
    let e = open_err(dir.path());
    assert!(matches!(&e, RecordingError::Json { path, .. } if path.ends_with("scene_gt.json")));
    assert!(e.to_string().contains("scene_gt.json"));
    // The parser's reason is in the message, and only there: a `{:#}` chain says it once.
    let chain = format!("{:#}", anyhow::Error::new(e));
    assert_eq!(chain.matches("EOF while parsing").count(), 1, "{chain}");
}

#[test]
fn wrong_field_type_names_the_field() {
    let dir = fixture();
    edit_json(&scene_file(dir.path(), "scene_gt.json"), |v| {
        v["3"][1]["cam_t_m2c"][2] = serde_json::json!("far");
    });
    let e = open_err(dir.path());
    let msg = e.to_string();
    assert!(
        msg.contains("scene_gt.json") && msg.contains("\"3\"[1].\"cam_t_m2c\"[2]"),
        "{msg}"
    );
    let dir = fixture();
    edit_json(&scene_file(dir.path(), "scene_gt_info.json"), |v| {
        v["0"][0].as_object_mut().unwrap().remove("bbox_visib");
    });
    let msg = open_err(dir.path()).to_string();
    assert!(
        msg.contains("\"0\"[0].\"bbox_visib\"") && msg.contains("missing"),
        "{msg}"
    );
}

#[test]
fn depth_png_must_be_16_bit() {
    let dir = fixture();
    let src = dir.path().join("test/000002/mask_visib/000000_000000.png");
    std::fs::copy(src, dir.path().join("test/000002/depth/000000.png")).unwrap();
    let e = read_err(dir.path(), 0);
    assert!(
        matches!(&e, RecordingError::DepthNot16Bit { path, .. } if path.ends_with("depth/000000.png")),
        "{e}"
    );
}

#[test]
fn not_an_image_is_an_error() {
    let dir = fixture();
    std::fs::write(dir.path().join("test/000002/rgb/000000.png"), b"nope").unwrap();
    let e = read_err(dir.path(), 0);
    assert!(e.to_string().contains("rgb/000000.png"), "{e}");
}

#[test]
fn rgb_and_depth_sizes_must_agree() {
    let dir = fixture();
    let small = tempfile::tempdir().unwrap();
    let writer = DatasetWriter::create(small.path(), &classes(), None, None).unwrap();
    let mut scene = writer.scene("test", 1).unwrap();
    let img = RgbImage {
        width: 4,
        height: 3,
        rgb: vec![7; 36],
    };
    scene
        .write_frame(
            0,
            &FrameToWrite {
                rgb: &img,
                depth_raw: &[1; 12],
                camera: camera(1.0),
                instances: None,
            },
        )
        .unwrap();
    scene.finish().unwrap();
    std::fs::copy(
        small.path().join("test/000001/depth/000000.png"),
        dir.path().join("test/000002/depth/000003.png"),
    )
    .unwrap();
    let e = read_err(dir.path(), 3);
    assert!(
        matches!(&e, RecordingError::SizeMismatch { path, found_w: 4, found_h: 3, .. }
            if path.ends_with("depth/000003.png")),
        "{e}"
    );
    // An RGB image that disagrees with camera.json.
    std::fs::copy(
        small.path().join("test/000001/rgb/000000.png"),
        dir.path().join("test/000002/rgb/000000.png"),
    )
    .unwrap();
    let e = read_err(dir.path(), 0);
    assert!(
        matches!(&e, RecordingError::SizeMismatch { path, expected_from, .. }
            if path.ends_with("rgb/000000.png") && expected_from == "camera.json"),
        "{e}"
    );
    // A mask of the wrong size.
    let mut scene = Dataset::open(dir.path())
        .unwrap()
        .open_scene("test", 2)
        .unwrap();
    let mut m = Vec::new();
    assert!(matches!(
        scene.read_mask_visib(0, 0, W + 1, H, &mut m),
        Err(RecordingError::SizeMismatch { .. })
    ));
}

#[test]
fn obj_id_must_be_a_known_class() {
    let dir = fixture();
    edit_json(&scene_file(dir.path(), "scene_gt.json"), |v| {
        v["3"][0]["obj_id"] = serde_json::json!(9);
    });
    let e = open_err(dir.path());
    assert!(
        matches!(&e, RecordingError::UnknownObjId { obj_id: 9, field, path }
            if field == "\"3\"[0].\"obj_id\"" && path.ends_with("scene_gt.json")),
        "{e}"
    );
}

#[test]
fn focal_length_must_be_finite_and_non_zero() {
    let dir = fixture();
    edit_json(&scene_file(dir.path(), "scene_camera.json"), |v| {
        v["0"]["cam_K"][4] = serde_json::json!(0.0);
    });
    let msg = open_err(dir.path()).to_string();
    assert!(
        msg.contains("scene_camera.json") && msg.contains("cam_K") && msg.contains("focal"),
        "{msg}"
    );
    let dir = fixture();
    // JSON has no infinity; a huge literal overflows to it when parsed.
    let path = scene_file(dir.path(), "scene_camera.json");
    let text = std::fs::read_to_string(&path).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let fx = v["3"]["cam_K"][0].to_string();
    std::fs::write(&path, text.replacen(&fx, "1e999", 1)).unwrap();
    let e = open_err(dir.path());
    assert!(e.to_string().contains("scene_camera.json"), "{e}");
    let dir = fixture();
    edit_json(&dir.path().join("camera.json"), |v| {
        v["fx"] = serde_json::json!(0);
    });
    let msg = open_err(dir.path()).to_string();
    assert!(
        msg.contains("camera.json") && msg.contains("\"fx\""),
        "{msg}"
    );
}

#[test]
fn gt_and_gt_info_lengths_must_agree() {
    let dir = fixture();
    edit_json(&scene_file(dir.path(), "scene_gt_info.json"), |v| {
        v["0"].as_array_mut().unwrap().pop();
    });
    let msg = open_err(dir.path()).to_string();
    assert!(
        msg.contains("scene_gt_info.json") && msg.contains("\"0\""),
        "{msg}"
    );
}

#[test]
fn bad_image_id_key() {
    let dir = fixture();
    edit_json(&scene_file(dir.path(), "scene_camera.json"), |v| {
        let c = v["0"].clone();
        v.as_object_mut().unwrap().insert("x1".into(), c);
    });
    let msg = open_err(dir.path()).to_string();
    assert!(msg.contains("x1"), "{msg}");
}

#[test]
fn negative_depth_scale() {
    let dir = fixture();
    edit_json(&scene_file(dir.path(), "scene_camera.json"), |v| {
        v["3"]["depth_scale"] = serde_json::json!(-1.0);
    });
    let msg = open_err(dir.path()).to_string();
    assert!(msg.contains("\"3\".\"depth_scale\""), "{msg}");
}

// ---- bounded decoding: sizes checked from the header, before any allocation ----

/// CRC-32 (ISO-HDLC, as PNG uses), bit by bit.
fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = 0xffff_ffffu32;
    for &b in bytes {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ 0xedb8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

/// A PNG of only a header: signature, IHDR declaring `width` x `height` (`bit_depth`,
/// `color_type`: 0 gray, 2 RGB), an empty IDAT and IEND. 57 bytes, whatever size it declares.
fn header_only_png(width: u32, height: u32, bit_depth: u8, color_type: u8) -> Vec<u8> {
    let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut chunk = |kind: &[u8; 4], data: &[u8]| {
        out.extend_from_slice(&(data.len() as u32).to_be_bytes());
        let mut body = kind.to_vec();
        body.extend_from_slice(data);
        out.extend_from_slice(&body);
        out.extend_from_slice(&crc32(&body).to_be_bytes());
    };
    let mut ihdr = Vec::new();
    ihdr.extend_from_slice(&width.to_be_bytes());
    ihdr.extend_from_slice(&height.to_be_bytes());
    ihdr.extend_from_slice(&[bit_depth, color_type, 0, 0, 0]);
    chunk(b"IHDR", &ihdr);
    chunk(b"IDAT", &[]);
    chunk(b"IEND", &[]);
    out
}

#[test]
fn a_huge_declared_depth_png_is_refused_from_its_header() {
    let png = header_only_png(60000, 60000, 16, 0);
    assert_eq!(png.len(), 57);
    let dir = fixture();
    let depth = dir.path().join("test/000002/depth/000000.png");
    std::fs::write(&depth, &png).unwrap();
    let e = read_err(dir.path(), 0);
    assert!(
        matches!(&e, RecordingError::SizeMismatch { path, found_w: 60000, found_h: 60000,
            expected_w: W, expected_h: H, .. } if path.ends_with("depth/000000.png")),
        "{e:?}"
    );
    let msg = e.to_string();
    assert!(
        msg.contains("depth/000000.png") && msg.contains("60000x60000"),
        "{msg}"
    );
    // The same header on the RGB image: refused against camera.json.
    std::fs::write(
        dir.path().join("test/000002/rgb/000000.png"),
        header_only_png(60000, 60000, 8, 2),
    )
    .unwrap();
    let e = read_err(dir.path(), 0);
    assert!(
        matches!(&e, RecordingError::SizeMismatch { path, expected_from, found_w: 60000, .. }
            if path.ends_with("rgb/000000.png") && expected_from == "camera.json"),
        "{e:?}"
    );
    // A mask too.
    std::fs::write(
        dir.path().join("test/000002/mask_visib/000000_000000.png"),
        header_only_png(60000, 60000, 8, 0),
    )
    .unwrap();
    let mut scene = Dataset::open(dir.path())
        .unwrap()
        .open_scene("test", 2)
        .unwrap();
    let mut m = Vec::new();
    assert!(matches!(
        scene.read_mask_visib(0, 0, W, H, &mut m),
        Err(RecordingError::SizeMismatch { found_w: 60000, .. })
    ));
}

#[test]
fn without_camera_json_the_cap_and_the_rgb_size_bound_decoding() {
    let dir = fixture();
    std::fs::remove_file(dir.path().join("camera.json")).unwrap();
    // Within the cap but not the RGB image's size: refused from the depth PNG's header.
    std::fs::write(
        dir.path().join("test/000002/depth/000003.png"),
        header_only_png(6000, 6000, 16, 0),
    )
    .unwrap();
    let e = read_err(dir.path(), 3);
    assert!(
        matches!(&e, RecordingError::SizeMismatch { path, found_w: 6000, expected_w: W, .. }
            if path.ends_with("depth/000003.png")),
        "{e:?}"
    );
    // Nothing to compare the RGB image with: the memory cap refuses it.
    let rgb = dir.path().join("test/000002/rgb/000000.png");
    std::fs::write(&rgb, header_only_png(60000, 60000, 8, 2)).unwrap();
    let e = read_err(dir.path(), 0);
    assert!(
        matches!(&e, RecordingError::ImageTooLarge { path, width: 60000, height: 60000, .. }
            if path.ends_with("rgb/000000.png")),
        "{e:?}"
    );
    let e = read_rgb_image(&rgb).unwrap_err();
    assert!(matches!(&e, RecordingError::ImageTooLarge { .. }), "{e:?}");
    assert!(e.to_string().contains("60000x60000"), "{e}");
}

// ---- physically senseless camera values ----

#[test]
fn senseless_camera_values_are_refused_naming_file_and_field() {
    let scene_cases: [(&str, usize, serde_json::Value, &str); 6] = [
        (
            "cam_K",
            0,
            serde_json::json!(-50.0),
            "\"3\".\"cam_K\"[0] (fx)",
        ),
        (
            "cam_K",
            4,
            serde_json::json!(1e-300),
            "\"3\".\"cam_K\"[4] (fy)",
        ),
        (
            "cam_K",
            2,
            serde_json::json!(-1e6),
            "\"3\".\"cam_K\"[2] (cx)",
        ),
        (
            "cam_K",
            5,
            serde_json::json!(1e300),
            "\"3\".\"cam_K\"[5] (cy)",
        ),
        (
            "cam_K",
            0,
            serde_json::json!(5e6),
            "\"3\".\"cam_K\"[0] (fx)",
        ),
        (
            "depth_scale",
            0,
            serde_json::json!(1e305),
            "\"3\".\"depth_scale\"",
        ),
    ];
    for (key, i, value, field) in scene_cases {
        let dir = fixture();
        edit_json(&scene_file(dir.path(), "scene_camera.json"), |v| {
            if key == "cam_K" {
                v["3"]["cam_K"][i] = value.clone();
            } else {
                v["3"][key] = value.clone();
            }
        });
        let e = open_err(dir.path());
        assert!(
            matches!(&e, RecordingError::Field { path, field: f, .. }
                if path.ends_with("scene_camera.json") && f == field),
            "{value}: {e:?}"
        );
        // Extreme values print in scientific notation, not as hundreds of digits.
        assert!(e.to_string().len() < 300, "{e}");
    }
    // The principal point is checked against camera.json's size: 8 wide, so cx in [-8, 16].
    let dir = fixture();
    edit_json(&scene_file(dir.path(), "scene_camera.json"), |v| {
        v["0"]["cam_K"][2] = serde_json::json!(17.0);
    });
    let msg = open_err(dir.path()).to_string();
    assert!(
        msg.contains("\"0\".\"cam_K\"[2] (cx)") && msg.contains("17"),
        "{msg}"
    );
    // camera.json itself.
    for (key, value) in [
        ("fx", serde_json::json!(-500.0)),
        ("fy", serde_json::json!(1e-300)),
        ("cx", serde_json::json!(1e300)),
        ("cy", serde_json::json!(-100.0)),
        ("depth_scale", serde_json::json!(0.0)),
    ] {
        let dir = fixture();
        edit_json(&dir.path().join("camera.json"), |v| v[key] = value.clone());
        let e = open_err(dir.path());
        assert!(
            matches!(&e, RecordingError::Field { path, field, .. }
                if path.ends_with("camera.json") && *field == format!("\"{key}\"")),
            "{key}: {e:?}"
        );
        assert!(e.to_string().len() < 300, "{e}");
    }
}

#[test]
fn without_camera_json_the_principal_point_is_checked_per_image() {
    let dir = fixture();
    std::fs::remove_file(dir.path().join("camera.json")).unwrap();
    // Within the absolute bound (no size known when the scene opens), outside this 8x6 image.
    edit_json(&scene_file(dir.path(), "scene_camera.json"), |v| {
        v["3"]["cam_K"][5] = serde_json::json!(-1000.0);
    });
    let e = read_err(dir.path(), 3);
    assert!(
        matches!(&e, RecordingError::Field { path, field, .. }
            if path.ends_with("scene_camera.json") && field == "\"3\".\"cam_K\"[5] (cy)"),
        "{e:?}"
    );
    // The other image is fine.
    let mut scene = Dataset::open(dir.path())
        .unwrap()
        .open_scene("test", 2)
        .unwrap();
    scene.read_frame(0, &mut CameraFrame::default()).unwrap();
}

#[test]
fn tracking_extension_fields_are_checked() {
    // A negative image time names its file and field.
    let dir = fixture();
    edit_json(&scene_file(dir.path(), "scene_camera.json"), |v| {
        v["3"]["time_s"] = serde_json::json!(-1.0);
    });
    let e = open_err(dir.path());
    assert!(
        matches!(&e, RecordingError::Field { path, field, .. }
            if path.ends_with("scene_camera.json") && field == "\"3\".\"time_s\""),
        "{e:?}"
    );
    // A sensible one is read.
    let dir = fixture();
    edit_json(&scene_file(dir.path(), "scene_camera.json"), |v| {
        v["3"]["time_s"] = serde_json::json!(0.25);
    });
    let ds = Dataset::open(dir.path()).unwrap();
    let scene = ds.open_scene("test", 2).unwrap();
    assert_eq!(scene.camera(3).and_then(|c| c.time_s), Some(0.25));
}
