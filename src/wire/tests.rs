use proptest::prelude::*;

use super::*;

fn detection(center_m: [f64; 3], size_m: [f64; 3], yaw_rad: f64) -> Detection3D {
    Detection3D {
        class_id: 1,
        score: 0.87,
        bbox: PixelBox {
            x1: 10,
            y1: 20,
            x2: 110,
            y2: 220,
        },
        pose: Pose3D {
            center_m,
            surface_m: center_m,
            surface: crate::geometry::SurfacePoint::Median,
            size_m,
            yaw_rad,
            points: 1234,
            up: crate::geometry::CAMERA_UP,
            assumed: crate::geometry::Assumed::default(),
            mode: crate::geometry::PoseMode::Oriented,
        },
        track: None,
    }
}

#[test]
fn the_largest_detection_takes_exactly_the_bound() {
    let d = Detection3D {
        class_id: MAX_CLASS_ID,
        score: 1.0,
        bbox: PixelBox {
            x1: MAX_PIXEL,
            y1: MAX_PIXEL,
            x2: MAX_PIXEL,
            y2: MAX_PIXEL,
        },
        pose: Pose3D {
            center_m: [-1048.575; 3],
            surface_m: [-1048.575; 3],
            surface: crate::geometry::SurfacePoint::Median,
            size_m: [2097.151; 3],
            yaw_rad: -std::f64::consts::PI,
            points: usize::MAX,
            up: crate::geometry::CAMERA_UP,
            assumed: crate::geometry::Assumed::from_bits(7),
            mode: crate::geometry::PoseMode::Amodal,
        },
        track: None,
    };
    let mut w = v1::Detection3D::default();
    detection_to_wire(&d, &mut w).unwrap();
    assert_eq!(w.point_count, MAX_POINT_COUNT);
    assert_eq!(w.yaw_mrad, -MAX_YAW_MRAD);
    let len = detection_wire_len(&w);
    // The bound is tight: the largest values in range reach it.
    assert_eq!(len, MAX_DETECTION_BYTES, "{len} bytes");
    // And the bound is what a frame really grows by.
    let empty = frame_to_wire(&DetectionFrame::default())
        .unwrap()
        .encoded_len();
    let one = frame_to_wire(&DetectionFrame {
        detections: vec![d],
        ..Default::default()
    })
    .unwrap()
    .encoded_len();
    // An amodal box brings its frame's up: 7 bytes once a frame (tag, length, 0 / -10000 / 0).
    assert_eq!(one - empty, len + 7);
}

#[test]
fn out_of_range_values_are_refused_naming_the_field() {
    let mut w = v1::Detection3D::default();
    let e = detection_to_wire(&detection([f64::NAN, 0.0, 1.0], [1.0; 3], 0.0), &mut w);
    assert!(matches!(
        e,
        Err(WireError::NonFinite {
            field: "center",
            ..
        })
    ));
    let e = detection_to_wire(&detection([0.0, 0.0, 2000.0], [1.0; 3], 0.0), &mut w);
    assert!(matches!(
        e,
        Err(WireError::OutOfRange {
            field: "center",
            ..
        })
    ));
    let e = detection_to_wire(&detection([0.0; 3], [-1.0, 1.0, 1.0], 0.0), &mut w);
    assert!(matches!(
        e,
        Err(WireError::OutOfRange { field: "size", .. })
    ));
    let mut d = detection([0.0; 3], [1.0; 3], 0.0);
    d.score = 1.5;
    assert!(matches!(
        detection_to_wire(&d, &mut w),
        Err(WireError::OutOfRange { field: "score", .. })
    ));
    d.score = 0.5;
    d.bbox.x2 = 20_000;
    assert!(matches!(
        detection_to_wire(&d, &mut w),
        Err(WireError::OutOfRange {
            field: "box_px",
            ..
        })
    ));
}

#[test]
fn malformed_wire_detections_are_refused_naming_the_field() {
    let mut w = v1::Detection3D::default();
    detection_to_wire(&detection([0.1, 0.2, 3.0], [1.0; 3], 0.5), &mut w).unwrap();
    let mut bad = w.clone();
    bad.box_px.pop();
    assert_eq!(
        detection_from_wire(&bad, CAMERA_UP),
        Err(WireError::WrongLength {
            field: "box_px",
            expected: 4,
            got: 3
        })
    );
    let mut bad = w.clone();
    bad.center_mm.clear();
    assert!(matches!(
        detection_from_wire(&bad, CAMERA_UP),
        Err(WireError::WrongLength {
            field: "center_mm",
            ..
        })
    ));
    let mut bad = w.clone();
    bad.box_px = vec![5, 5, 4, 9];
    assert!(matches!(
        detection_from_wire(&bad, CAMERA_UP),
        Err(WireError::InvalidBox { .. })
    ));
    let mut bad = w.clone();
    bad.yaw_mrad = 4000;
    assert!(matches!(
        detection_from_wire(&bad, CAMERA_UP),
        Err(WireError::OutOfRange {
            field: "yaw_mrad",
            ..
        })
    ));
    assert!(matches!(
        decode_frame(&[0xff, 0xff, 0xff]),
        Err(WireError::Decode(_))
    ));
}

#[test]
fn yaw_is_wrapped_into_a_half_turn_each_side() {
    let mut w = v1::Detection3D::default();
    detection_to_wire(
        &detection([0.0; 3], [1.0; 3], 3.0 * std::f64::consts::PI),
        &mut w,
    )
    .unwrap();
    assert!(w.yaw_mrad.abs() == 3142);
    detection_to_wire(&detection([0.0; 3], [1.0; 3], -0.25), &mut w).unwrap();
    assert_eq!(w.yaw_mrad, -250);
}

#[test]
fn the_most_negative_yaw_is_refused_not_a_panic() {
    // Found by the wire_decode fuzz target: `i32::MIN.abs()` overflowed.
    for yaw_mrad in [
        i32::MIN,
        i32::MIN + 1,
        -MAX_YAW_MRAD - 1,
        MAX_YAW_MRAD + 1,
        i32::MAX,
    ] {
        let w = v1::Detection3D {
            box_px: vec![0, 0, 1, 1],
            center_mm: vec![0, 0, 1000],
            size_mm: vec![1, 1, 1],
            yaw_mrad,
            ..v1::Detection3D::default()
        };
        let e = detection_from_wire(&w, CAMERA_UP).unwrap_err();
        assert!(
            matches!(
                e,
                WireError::OutOfRange {
                    field: "yaw_mrad",
                    ..
                }
            ),
            "{yaw_mrad}: {e}"
        );
        let frame = v1::DetectionFrame {
            detections: vec![w],
            ..v1::DetectionFrame::default()
        };
        assert!(decode_frame(&frame.encode_to_vec()).is_err());
    }
}

#[test]
fn every_wire_yaw_decodes_and_encodes_to_itself() {
    // +-3142 mrad is just beyond pi: it was wrapped to the other end (-+3141) when re-encoded.
    for yaw_mrad in [
        -MAX_YAW_MRAD,
        -MAX_YAW_MRAD + 1,
        -1,
        0,
        1,
        MAX_YAW_MRAD - 1,
        MAX_YAW_MRAD,
    ] {
        let w = v1::Detection3D {
            box_px: vec![0, 0, 1, 1],
            center_mm: vec![0, 0, 1000],
            size_mm: vec![1, 1, 1],
            yaw_mrad,
            ..v1::Detection3D::default()
        };
        let d = detection_from_wire(&w, CAMERA_UP).unwrap();
        let mut again = v1::Detection3D::default();
        detection_to_wire(&d, &mut again).unwrap();
        assert_eq!(again, w, "yaw {yaw_mrad} mrad");
    }
}

#[test]
fn encoder_skips_unrepresentable_detections_and_reuses_its_buffers() {
    let mut enc = FrameEncoder::new();
    let frame = DetectionFrame {
        robot: "r1".into(),
        camera: "front".into(),
        seq: 7,
        capture_time_ns: 1,
        publish_time_ns: 2,
        detections: vec![
            detection([0.1, 0.2, 3.0], [1.0; 3], 0.5),
            detection([0.1, f64::INFINITY, 3.0], [1.0; 3], 0.5),
        ],
        class_names: vec!["pallet".into()],
        ..Default::default()
    };
    let bytes = enc.encode(&frame).to_vec();
    assert_eq!(enc.last_skipped.len(), 1);
    let back = decode_frame(&bytes).unwrap();
    assert_eq!(back.detections.len(), 1);
    assert_eq!(back.seq, 7);
    assert_eq!(back.class_names, vec!["pallet".to_string()]);
    let again = enc.encode(&frame).to_vec();
    assert_eq!(bytes, again);
}

fn arb_detection() -> impl Strategy<Value = Detection3D> {
    (
        0..=MAX_CLASS_ID,
        0.0f32..=1.0,
        (0..=MAX_PIXEL, 0..=MAX_PIXEL, 0..=MAX_PIXEL, 0..=MAX_PIXEL),
        prop::array::uniform3(-1048.0f64..1048.0),
        prop::array::uniform3(0.0f64..2097.0),
        -10.0f64..10.0,
        0usize..5_000_000,
    )
        .prop_map(
            |(class_id, score, (a, b, c, d), center_m, size_m, yaw_rad, points)| Detection3D {
                class_id,
                score,
                bbox: PixelBox {
                    x1: a.min(c),
                    y1: b.min(d),
                    x2: a.max(c),
                    y2: b.max(d),
                },
                pose: Pose3D {
                    center_m,
                    surface_m: center_m,
                    surface: crate::geometry::SurfacePoint::Median,
                    size_m,
                    yaw_rad,
                    points,
                    up: crate::geometry::CAMERA_UP,
                    assumed: crate::geometry::Assumed::default(),
                    mode: crate::geometry::PoseMode::Oriented,
                },
                track: None,
            },
        )
}

proptest! {
    #[test]
    fn every_representable_detection_fits_the_bound(d in arb_detection()) {
        let mut w = v1::Detection3D::default();
        detection_to_wire(&d, &mut w).unwrap();
        prop_assert!(detection_wire_len(&w) <= MAX_DETECTION_BYTES);
    }

    #[test]
    fn frames_round_trip_within_quantisation(
        dets in prop::collection::vec(arb_detection(), 0..8),
        seq in any::<u64>(),
        t in any::<u64>(),
    ) {
        let frame = DetectionFrame {
            robot: "robot-7".into(),
            camera: "front".into(),
            seq,
            capture_time_ns: t,
            publish_time_ns: t.wrapping_add(5),
            detections: dets.clone(),
            class_names: vec!["pallet".into(), "forklift".into()],
            ..Default::default()
        };
        let mut enc = FrameEncoder::new();
        let back = decode_frame(enc.encode(&frame)).unwrap();
        prop_assert!(enc.last_skipped.is_empty());
        prop_assert_eq!(back.seq, seq);
        prop_assert_eq!(back.capture_time_ns, t);
        prop_assert_eq!(&back.class_names, &frame.class_names);
        prop_assert_eq!(back.detections.len(), dets.len());
        for (a, b) in dets.iter().zip(&back.detections) {
            prop_assert_eq!(a.class_id, b.class_id);
            prop_assert_eq!(a.bbox, b.bbox);
            prop_assert!((a.score - b.score).abs() <= 0.5 / SCORE_SCALE + 1e-6);
            for k in 0..3 {
                prop_assert!((a.pose.center_m[k] - b.pose.center_m[k]).abs() <= 0.0005 + 1e-9);
                prop_assert!((a.pose.size_m[k] - b.pose.size_m[k]).abs() <= 0.0005 + 1e-9);
            }
            let dyaw = wrap_angle(a.pose.yaw_rad - b.pose.yaw_rad).abs();
            prop_assert!(dyaw <= 0.0006, "yaw {} vs {}", a.pose.yaw_rad, b.pose.yaw_rad);
            prop_assert_eq!(b.pose.points, a.pose.points.min(MAX_POINT_COUNT as usize));
        }
        // The wire form itself is stable: decode(encode(w)) == w.
        let w = frame_to_wire(&back).unwrap();
        let w2 = v1::DetectionFrame::decode(w.encode_to_vec().as_slice()).unwrap();
        prop_assert_eq!(w, w2);
    }
}

/// A frame decoded from untrusted bytes: if the encoder can represent it, it encodes and
/// decodes to itself, point counts saturated at [`MAX_POINT_COUNT`] and the up vector within
/// [`UP_TOLERANCE`] (the decoder scales an `up_e4` within 1 % of unit length to unit length, and
/// that vector's components need not round to the codes it came from).
fn check_decoded(bytes: &[u8]) -> Result<(), TestCaseError> {
    let Ok(frame) = decode_frame(bytes) else {
        return Ok(());
    };
    if frame_to_wire(&frame).is_ok() {
        let mut enc = FrameEncoder::new();
        let mut again = decode_frame(enc.encode(&frame)).unwrap();
        prop_assert!(enc.last_skipped.is_empty());
        let mut expected = frame;
        for (d, a) in expected.detections.iter_mut().zip(&mut again.detections) {
            d.pose.points = d.pose.points.min(MAX_POINT_COUNT as usize);
            prop_assert!(
                up_close(d.pose.up, a.pose.up),
                "{:?} {:?}",
                d.pose.up,
                a.pose.up
            );
            a.pose.up = d.pose.up;
        }
        prop_assert_eq!(again, expected);
    }
    Ok(())
}

/// How far a decoded up vector's components may move through an encode and a decode: one
/// quantum of `up_e4`, and the renormalisation's rounding (at most `sqrt(3) / 2` quanta of
/// length).
const UP_TOLERANCE: f64 = 1.5 / UP_SCALE;

fn up_close(a: [f64; 3], b: [f64; 3]) -> bool {
    a.iter().zip(&b).all(|(x, y)| (x - y).abs() <= UP_TOLERANCE)
}

/// An `up_e4` 0.3 % short of unit length (the `wire_decode` fuzz target's find): decoded to a unit
/// vector, which encodes to other codes and decodes to within a quantum of itself, and stays
/// there.
#[test]
fn an_up_short_of_unit_length_decodes_to_unit_length_and_round_trips_within_a_quantum() {
    let bytes: [u8; 114] = [
        10, 7, 114, 111, 98, 111, 117, 45, 49, 18, 5, 102, 114, 111, 110, 116, 24, 8, 33, 124, 0,
        0, 0, 0, 0, 0, 0, 41, 129, 0, 0, 0, 0, 0, 0, 0, 50, 34, 8, 1, 16, 168, 70, 26, 4, 10, 20,
        30, 40, 34, 6, 243, 3, 200, 1, 160, 31, 42, 6, 176, 9, 144, 1, 160, 6, 48, 216, 4, 56, 96,
        64, 20, 50, 32, 8, 1, 16, 189, 68, 26, 4, 10, 20, 30, 40, 34, 6, 243, 3, 200, 1, 160, 31,
        42, 6, 176, 9, 144, 1, 160, 6, 48, 161, 12, 56, 96, 66, 6, 0, 175, 153, 1, 143, 27,
    ];
    let frame = decode_frame(&bytes).unwrap();
    assert_eq!(frame_to_wire(&frame).unwrap().up_e4.len(), 3);
    let up = frame.detections[0].pose.up;
    assert!((up.iter().map(|c| c * c).sum::<f64>().sqrt() - 1.0).abs() < 1e-12);
    let mut enc = FrameEncoder::new();
    let once = decode_frame(enc.encode(&frame)).unwrap();
    assert_ne!(once.detections[0].pose.up, up, "the codes changed");
    assert!(up_close(up, once.detections[0].pose.up));
    let twice = decode_frame(enc.encode(&once)).unwrap();
    assert!(up_close(up, twice.detections[0].pose.up));
    check_decoded(&bytes).unwrap();
}

proptest! {
    // Arbitrary bytes (the fuzz target `wire_decode` runs this for longer): a typed error or a
    // frame, never a panic.
    #[test]
    fn arbitrary_bytes_decode_or_fail_cleanly(bytes in prop::collection::vec(any::<u8>(), 0..512)) {
        check_decoded(&bytes)?;
    }

    // A valid frame with bytes overwritten and the end cut off: mostly well-formed messages
    // with bad fields, which random bytes rarely reach.
    #[test]
    fn corrupted_frames_decode_or_fail_cleanly(
        dets in prop::collection::vec(arb_detection(), 1..4),
        edits in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..6),
        keep in any::<prop::sample::Index>(),
    ) {
        let frame = DetectionFrame {
            robot: "r".into(),
            camera: "c".into(),
            seq: 3,
            capture_time_ns: 4,
            publish_time_ns: 5,
            detections: dets,
            class_names: vec!["pallet".into()],
            ..Default::default()
        };
        let mut bytes = FrameEncoder::new().encode(&frame).to_vec();
        for (at, byte) in &edits {
            let i = at.index(bytes.len());
            bytes[i] = *byte;
        }
        check_decoded(&bytes)?;
        let cut = keep.index(bytes.len());
        check_decoded(&bytes[..cut])?;
    }
}

/// The seeds of the `wire_decode` fuzz target (made by `fuzz/make_wire_seeds.py`) are what their
/// names say: `bad_*` ones are refused, the others decode and re-encode to the same bytes.
#[test]
fn the_fuzz_seeds_decode_as_named() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus/wire_decode");
    let mut seen = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let bytes = std::fs::read(&path).unwrap();
        match decode_frame(&bytes) {
            Err(e) => assert!(name.starts_with("bad_"), "{name}: {e}"),
            Ok(frame) => {
                assert!(!name.starts_with("bad_"), "{name} decoded");
                let mut enc = FrameEncoder::new();
                assert_eq!(enc.encode(&frame), bytes.as_slice(), "{name}");
            }
        }
        seen += 1;
    }
    assert!(seen >= 5, "{seen} seeds in {}", dir.display());
}

/// README, the proto and this module state one figure for the largest detection.
#[test]
fn readme_and_proto_state_the_wire_bound() {
    let bound = format!("at most {MAX_DETECTION_BYTES} bytes");
    let readme = include_str!("../../README.md");
    assert!(
        readme.contains(&format!("{bound} per detection")),
        "README must say {bound:?}"
    );
    let proto = include_str!("../../proto/hdf3d/v1/detections.proto");
    assert!(proto.contains(&bound), "the proto must say {bound:?}");
}

#[test]
fn a_camera_image_round_trips_and_bad_ones_are_refused() {
    use crate::frame::CameraImage;
    use crate::geometry::Intrinsics;
    let img = CameraImage {
        robot: "r".into(),
        camera: "c".into(),
        seq: 9,
        capture_time_ns: 123,
        width: 640,
        height: 480,
        jpeg: vec![0xFF, 0xD8, 0xFF, 0xD9],
        intrinsics: Some(Intrinsics {
            fx: 500.0,
            fy: 500.0,
            cx: 320.0,
            cy: 240.0,
        }),
    };
    let mut bytes = Vec::new();
    encode_image(&img, &mut bytes);
    assert_eq!(decode_image(&bytes).unwrap(), img);
    let none = CameraImage {
        intrinsics: None,
        ..img.clone()
    };
    encode_image(&none, &mut bytes);
    assert_eq!(decode_image(&bytes).unwrap().intrinsics, None);
    for bad in [
        CameraImage {
            width: 0,
            ..img.clone()
        },
        CameraImage {
            jpeg: b"GIF89a".to_vec(),
            ..img.clone()
        },
        CameraImage {
            intrinsics: Some(Intrinsics {
                fx: f64::NAN,
                ..img.intrinsics.unwrap()
            }),
            ..img.clone()
        },
    ] {
        encode_image(&bad, &mut bytes);
        assert!(decode_image(&bytes).is_err(), "{bad:?}");
    }
    assert!(decode_image(&[0xFF; 7]).is_err());
}

#[test]
fn a_track_takes_at_most_16_bytes_more_and_round_trips() {
    let mut d = detection([1.0, -0.5, 4.0], [1.2, 0.8, 0.15], 0.2);
    d.track = Some(crate::detections::Track {
        id: MAX_TRACK_ID,
        confirmed: true,
        velocity_mps: [-100.0, 81.91, 0.004],
        age_frames: u32::MAX,
        in_world: true,
    });
    let mut w = v1::Detection3D::default();
    detection_to_wire(&d, &mut w).unwrap();
    assert_eq!(w.velocity_cms, [-MAX_VELOCITY_CMS, 8191, 0]);
    assert_eq!(w.track_age, MAX_TRACK_AGE);
    let mut untracked = w.clone();
    untracked.track_id = 0;
    untracked.velocity_cms.clear();
    untracked.track_age = 0;
    untracked.flags &= 0b11111;
    assert!(detection_wire_len(&w) - detection_wire_len(&untracked) <= 16);
    // The largest detection with the largest track: exactly the tracked bound.
    let mut big = v1::Detection3D {
        class_id: MAX_CLASS_ID,
        score_e4: 10_000,
        box_px: vec![MAX_PIXEL as u32; 4],
        center_mm: vec![-(MAX_CENTER_MM as i32); 3],
        size_mm: vec![MAX_SIZE_MM as u32; 3],
        yaw_mrad: -MAX_YAW_MRAD,
        point_count: MAX_POINT_COUNT,
        flags: 0b111_1111 - 0b1000,
        track_id: MAX_TRACK_ID,
        velocity_cms: vec![-MAX_VELOCITY_CMS; 3],
        track_age: MAX_TRACK_AGE,
    };
    assert_eq!(detection_wire_len(&big), MAX_TRACKED_DETECTION_BYTES);
    let back = detection_from_wire(&w, crate::geometry::CAMERA_UP).unwrap();
    let t = back.track.unwrap();
    assert_eq!(
        (t.id, t.confirmed, t.in_world, t.age_frames),
        (MAX_TRACK_ID, true, true, MAX_TRACK_AGE)
    );
    assert_eq!(t.velocity_mps, [-81.91, 81.91, 0.0]);
    assert_eq!(back.pose.mode, d.pose.mode);
    // A track id without three velocities, or out-of-range values, are refused by name.
    big.velocity_cms.pop();
    let e = detection_from_wire(&big, crate::geometry::CAMERA_UP).unwrap_err();
    assert!(e.to_string().contains("velocity_cms"), "{e}");
    big.velocity_cms = vec![0, 0, 9000];
    let e = detection_from_wire(&big, crate::geometry::CAMERA_UP).unwrap_err();
    assert!(e.to_string().contains("velocity_cms"), "{e}");
    big.velocity_cms = vec![0; 3];
    big.flags = 128;
    assert!(detection_from_wire(&big, crate::geometry::CAMERA_UP).is_err());
    d.track.as_mut().unwrap().id = 0;
    assert!(detection_to_wire(&d, &mut w).is_err());
}

#[test]
fn the_frame_and_its_id_ride_along_and_a_z_up_frame_sends_no_up() {
    let mut d = detection([1.0, 2.0, 0.5], [1.2, 0.8, 0.15], -2.0);
    d.pose.mode = PoseMode::Amodal;
    d.pose.up = crate::geometry::FRAME_UP;
    let frame = DetectionFrame {
        robot: "r".into(),
        camera: "c".into(),
        detections: vec![d.clone()],
        frame: crate::geometry::CoordinateFrame::Map,
        frame_id: "map".into(),
        ..Default::default()
    };
    let w = frame_to_wire(&frame).unwrap();
    assert_eq!(w.frame, v1::Frame::Map as i32);
    assert!(w.up_e4.is_empty());
    let mut enc = FrameEncoder::new();
    let bytes = enc.encode(&frame).to_vec();
    assert!(enc.last_skipped.is_empty());
    assert_eq!(bytes, w.encode_to_vec());
    let back = decode_frame(&bytes).unwrap();
    assert_eq!(back.frame, crate::geometry::CoordinateFrame::Map);
    assert_eq!(back.frame_id, "map");
    assert_eq!(back.detections[0].pose.up, crate::geometry::FRAME_UP);
    assert_eq!(back.detections[0].pose.center_m, [1.0, 2.0, 0.5]);
    // The default is the camera frame, as before the field existed: it costs nothing.
    let cam = DetectionFrame {
        detections: vec![detection([0.1, 0.2, 3.0], [1.0; 3], 0.5)],
        ..Default::default()
    };
    let w = frame_to_wire(&cam).unwrap();
    assert_eq!(w.frame, 0);
    assert_eq!(
        decode_frame(&w.encode_to_vec()).unwrap().frame,
        crate::geometry::CoordinateFrame::Camera
    );
    // An unknown frame, or an up in a Z-up frame, is refused.
    let mut bad = w.clone();
    bad.frame = 3;
    assert_eq!(
        frame_from_wire(&bad).unwrap_err(),
        WireError::OutOfRange {
            field: "frame",
            value: 3.0,
            min: 0.0,
            max: 2.0
        }
    );
    let mut bad = w;
    bad.frame = v1::Frame::Base as i32;
    bad.up_e4 = vec![0, 0, 10_000];
    assert!(frame_from_wire(&bad)
        .unwrap_err()
        .to_string()
        .contains("up_e4"));
}

#[test]
fn robot_poses_round_trip_and_bad_ones_name_the_field() {
    let pose = crate::pose::RobotPose::new(7, [1.5, -2.0, 0.25], [0.0, 0.0, 0.6, 0.8]).unwrap();
    let mut buf = Vec::new();
    encode_pose(&pose, "map", "base_link", &mut buf);
    assert_eq!(decode_pose(&buf).unwrap(), pose);
    let w = v1::RobotPose::decode(buf.as_slice()).unwrap();
    assert_eq!(
        (w.frame_id.as_str(), w.child_frame_id.as_str()),
        ("map", "base_link")
    );
    let cases = [
        (
            v1::RobotPose {
                position_m: vec![1.0, 2.0],
                ..w.clone()
            },
            "position_m",
        ),
        (
            v1::RobotPose {
                orientation: vec![0.0; 4],
                ..w.clone()
            },
            "orientation",
        ),
        (
            v1::RobotPose {
                orientation: vec![0.0, 0.0, 1.0],
                ..w.clone()
            },
            "orientation",
        ),
        (
            v1::RobotPose {
                stamp_ns: 0,
                ..w.clone()
            },
            "stamp",
        ),
        (
            v1::RobotPose {
                position_m: vec![f64::NAN, 0.0, 0.0],
                ..w.clone()
            },
            "position.x",
        ),
    ];
    for (bad, field) in cases {
        let e = decode_pose(&bad.encode_to_vec()).unwrap_err().to_string();
        assert!(e.contains(field), "{e}");
    }
    assert!(matches!(
        decode_pose(b"\x0a\xff"),
        Err(PoseWireError::Decode(_))
    ));
    assert!(matches!(
        decode_pose(&vec![0u8; MAX_POSE_BYTES + 1]),
        Err(PoseWireError::TooLarge(_))
    ));
}
