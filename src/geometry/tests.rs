//! Pose tests: the paper mode as `shared/docs/hdf-reference.md` pins it down (axis-aligned box,
//! Point I / Point II tie rules, signed atan2), and the oriented mode on a rotated box.

use super::*;
use crate::image::PixelBox;

fn whole(depth: &DepthImage) -> Roi<'static> {
    Roi::boxed(PixelBox {
        x1: 0,
        y1: 0,
        x2: depth.width - 1,
        y2: depth.height - 1,
    })
}

/// Every reading kept.
fn keep_all(_depth: &DepthImage) -> DepthRange {
    DepthRange::ALL
}

/// Nothing kept.
const NONE: DepthRange = DepthRange {
    lo_m: 5.0,
    hi_m: 4.0,
};

/// Metric depth from rows of values.
fn metres(width: usize, height: usize, m: &[f32]) -> DepthImage {
    DepthImage::from_metres(width, height, m.to_vec()).unwrap()
}

#[test]
fn paper_pose_of_a_flat_patch() {
    let k = Intrinsics {
        fx: 100.0,
        fy: 100.0,
        cx: 1.0,
        cy: 1.0,
    };
    let depth = DepthImage::metres_from_fn(3, 3, |_, _| 2.0);
    let pose = PoseEstimator::new()
        .estimate(
            &depth,
            &whole(&depth),
            &keep_all(&depth),
            &k,
            PoseMode::Paper,
        )
        .unwrap();
    assert_eq!(pose.points, 9);
    assert_eq!(pose.center_m, [0.0, 0.0, 2.0]);
    assert!((pose.size_m[0] - 0.04).abs() < 1e-12);
    // Point I is (-0.02, 2), Point II the first of the equally close points, the same one.
    assert_eq!(pose.yaw_rad, 0.0);
}

/// fx = fy = 1, cx = 2, cy = 1, so X = (u - 2) Z and Y = (v - 1) Z exactly.
fn unit_k() -> Intrinsics {
    Intrinsics {
        fx: 1.0,
        fy: 1.0,
        cx: 2.0,
        cy: 1.0,
    }
}

/// A 4 x 3 image with ties for Point I and Point II:
/// - X = -2 at (1, 0) with Z = 2 and at (0, 1) with Z = 1: Point I is (1, 0), first in row order;
/// - Z = 1 at (0, 1) with X = -2 and at (1, 1) with X = -1: Point II is (0, 1).
fn tie_image() -> DepthImage {
    metres(
        4,
        3,
        &[
            0.0, 2.0, 3.0, 1.5, //
            1.0, 1.0, 3.0, 2.0, //
            0.0, 0.0, 1.5, 0.0,
        ],
    )
}

#[test]
fn paper_pose_box_ties_and_signed_yaw() {
    let depth = tie_image();
    let pose = PoseEstimator::new()
        .estimate(
            &depth,
            &whole(&depth),
            &keep_all(&depth),
            &unit_k(),
            PoseMode::Paper,
        )
        .unwrap();
    assert_eq!(pose.points, 8);
    // X in [-2, 2], Y in [-3, 1.5], Z in [1, 3].
    assert_eq!(pose.center_m, [0.0, -0.75, 2.0]);
    assert_eq!(pose.size_m, [4.0, 4.5, 2.0]);
    // Point I = (-2, 2), Point II = (-2, 1): atan2(1 - 2, -2 + 2) = -pi/2, signed (the paper's
    // printed |.| would give +pi/2; a later tie candidate, (0, 1) as Point I, would give 0).
    assert_eq!(pose.yaw_rad, -std::f64::consts::FRAC_PI_2);
}

#[test]
fn paper_yaw_is_the_signed_angle_from_point_i_to_point_ii() {
    // Row 0: leftmost point far, row 1: closest point to its right and nearer: positive slope
    // towards the camera means negative dz.
    let k = Intrinsics {
        fx: 1.0,
        fy: 1.0,
        cx: 0.0,
        cy: 0.0,
    };
    // X = u Z. Point I: (0, 0) at Z = 4 -> (0, 4). Point II: (2, 0) at Z = 1 -> (2, 1).
    let depth = metres(3, 1, &[4.0, 3.0, 1.0]);
    let pose = PoseEstimator::new()
        .estimate(
            &depth,
            &whole(&depth),
            &keep_all(&depth),
            &k,
            PoseMode::Paper,
        )
        .unwrap();
    assert_eq!(pose.yaw_rad, (1.0f64 - 4.0).atan2(2.0 - 0.0));
    assert!(pose.yaw_rad < 0.0);
    // Mirror it: the closest point now left of a far right end, positive yaw.
    let depth = metres(3, 1, &[1.0, 3.0, 4.0]);
    let pose = PoseEstimator::new()
        .estimate(
            &depth,
            &whole(&depth),
            &keep_all(&depth),
            &k,
            PoseMode::Paper,
        )
        .unwrap();
    // Point I = (0, 1) is also Point II: yaw 0.
    assert_eq!(pose.yaw_rad, 0.0);
}

#[test]
fn paper_pose_uses_only_kept_pixels() {
    let depth = tie_image();
    let decision = DepthRange {
        lo_m: 1.5,
        hi_m: 2.0,
    };
    let pose = PoseEstimator::new()
        .estimate(
            &depth,
            &whole(&depth),
            &decision,
            &unit_k(),
            PoseMode::Paper,
        )
        .unwrap();
    // Kept: Z in [1.5, 2]: (1,0) Z=2, (3,0) Z=1.5, (3,1) Z=2, (2,2) Z=1.5.
    assert_eq!(pose.points, 4);
    assert_eq!(pose.size_m[2], 0.5);
    // Nothing kept, or unusable intrinsics: no pose.
    assert!(PoseEstimator::new()
        .estimate(&depth, &whole(&depth), &NONE, &unit_k(), PoseMode::Paper)
        .is_none());
    let bad = Intrinsics {
        fx: 0.0,
        ..unit_k()
    };
    assert!(PoseEstimator::new()
        .estimate(
            &depth,
            &whole(&depth),
            &keep_all(&depth),
            &bad,
            PoseMode::Oriented
        )
        .is_none());
}

/// The top face of a box (length 1.2 m along its yaw direction, width 0.8 m), yawed by `yaw`
/// about the camera Y axis, centred at `(cx_m, cz_m)`, lying 1 m below the camera (`Y = 1`), seen
/// by a 640 x 480 camera: each pixel ray below the horizon meets the plane `Y = 1` at
/// `Z = fy / (v - cy)`, and is kept where that point falls inside the rotated rectangle.
fn top_face(yaw: f64, cx_m: f64, cz_m: f64) -> (DepthImage, Intrinsics) {
    let k = Intrinsics {
        fx: 500.0,
        fy: 500.0,
        cx: 319.5,
        cy: 239.5,
    };
    let (w, h) = (640, 480);
    let mut m = vec![0.0f32; w * h];
    let (c, s) = (yaw.cos(), yaw.sin());
    for v in 0..h {
        let dv = v as f64 - k.cy;
        if dv <= 0.0 {
            continue;
        }
        let z = k.fy / dv;
        for u in 0..w {
            let x = (u as f64 - k.cx) * z / k.fx;
            let (dx, dz) = (x - cx_m, z - cz_m);
            // Coordinates along the box's axes.
            let along = dx * c + dz * s;
            let across = -dx * s + dz * c;
            if along.abs() <= 0.6 && across.abs() <= 0.4 {
                m[v * w + u] = z as f32;
            }
        }
    }
    (DepthImage::from_metres(w, h, m).unwrap(), k)
}

#[test]
fn oriented_pose_recovers_a_rotated_box() {
    for yaw_deg in [-60.0f64, -25.0, 0.0, 30.0, 75.0] {
        let yaw = yaw_deg.to_radians();
        let (depth, k) = top_face(yaw, 0.3, 3.0);
        let pose = PoseEstimator::new()
            .estimate(
                &depth,
                &whole(&depth),
                &keep_all(&depth),
                &k,
                PoseMode::Oriented,
            )
            .unwrap();
        let err = (oriented::normalize_half_turn(pose.yaw_rad - yaw))
            .abs()
            .to_degrees();
        assert!(
            err < 2.0,
            "yaw {yaw_deg}: got {} deg",
            pose.yaw_rad.to_degrees()
        );
        assert!(
            (pose.size_m[0] - 1.2).abs() < 0.05,
            "{yaw_deg}: {:?}",
            pose.size_m
        );
        assert!(
            (pose.size_m[2] - 0.8).abs() < 0.05,
            "{yaw_deg}: {:?}",
            pose.size_m
        );
        assert!((pose.center_m[0] - 0.3).abs() < 0.03 && (pose.center_m[2] - 3.0).abs() < 0.03);
        // f32 depth: the face's points lie within a few f32 roundings of Y = 1.
        assert!(pose.size_m[1].abs() < 1e-6, "a flat face has no height");
        // The paper's axis-aligned box on the same points is as large as the rotated footprint.
        let paper = PoseEstimator::new()
            .estimate(
                &depth,
                &whole(&depth),
                &keep_all(&depth),
                &k,
                PoseMode::Paper,
            )
            .unwrap();
        assert_eq!(paper.points, pose.points);
        let (c, s) = (yaw.cos().abs(), yaw.sin().abs());
        assert!(
            (paper.size_m[0] - (1.2 * c + 0.8 * s)).abs() < 0.05,
            "{:?}",
            paper.size_m
        );
    }
}

/// The paper's pose written the obvious way: every kept pixel converted to metres as the
/// reference converts it and back-projected with two divisions, NaN-aware min / max, strict
/// comparisons for the tie rules.
fn naive_paper_pose(
    depth: &DepthImage,
    roi: &Roi<'_>,
    kept: &DepthRange,
    k: &Intrinsics,
) -> Option<Pose3D> {
    let (mut min, mut max) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    let (mut left, mut close) = ([f64::INFINITY, 0.0], [0.0, f64::INFINITY]);
    let mut points = 0;
    let b = roi.bbox;
    for v in b.y1..=b.y2 {
        for u in b.x1..=b.x2 {
            let inside = roi
                .mask
                .is_none_or(|m| m[(v - b.y1) * b.width() + (u - b.x1)] != 0);
            let z = depth.get(u, v).unwrap();
            if !(inside && kept.keeps(z)) {
                continue;
            }
            let p = k.back_project(u as f64, v as f64, z);
            for a in 0..3 {
                min[a] = min[a].min(p[a]);
                max[a] = max[a].max(p[a]);
            }
            if p[0] < left[0] {
                left = [p[0], p[2]];
            }
            if p[2] < close[1] {
                close = [p[0], p[2]];
            }
            points += 1;
        }
    }
    (points > 0).then(|| Pose3D {
        center_m: [0, 1, 2].map(|a| (min[a] + max[a]) / 2.0),
        surface_m: [0, 1, 2].map(|a| (min[a] + max[a]) / 2.0),
        surface: crate::geometry::SurfacePoint::Median,
        size_m: [0, 1, 2].map(|a| max[a] - min[a]),
        yaw_rad: (close[1] - left[1]).atan2(close[0] - left[0]),
        points,
        up: crate::geometry::CAMERA_UP,
        assumed: crate::geometry::Assumed::default(),
        mode: crate::geometry::PoseMode::Paper,
    })
}

proptest::proptest! {
    /// Bit for bit the obvious computation, on raw and metric depth, boxes and masks, any kept
    /// range, ties included (few distinct depths).
    #[test]
    fn paper_pose_from_extremes_is_bit_exact(
        w in 1usize..12,
        h in 1usize..9,
        levels in proptest::collection::vec(0u16..6, 96),
        fx in 0.3f64..900.0,
        fy in 0.3f64..900.0,
        cx in -5.0f64..15.0,
        cy in -5.0f64..10.0,
        step in 1u16..700,
        scale in proptest::prop_oneof![proptest::strategy::Just(1.0), 0.01f64..3.0],
        range in proptest::prop_oneof![
            proptest::strategy::Just(None),
            proptest::strategy::Strategy::prop_map((0.0f64..3.0, 0.0f64..3.0), Some),
        ],
        masked in proptest::bool::ANY,
        metric in proptest::bool::ANY,
        sub in (0usize..3, 0usize..3),
    ) {
        let raw: Vec<u16> = (0..w * h).map(|i| levels[i % levels.len()] * step).collect();
        let depth = if metric {
            let m = raw.iter().map(|&r| (f64::from(r) * scale / 1000.0) as f32).collect();
            DepthImage::from_metres(w, h, m).unwrap()
        } else {
            DepthImage::from_raw_u16(w, h, raw, scale).unwrap()
        };
        let k = Intrinsics { fx, fy, cx, cy };
        let bbox = PixelBox { x1: sub.0.min(w - 1), y1: sub.1.min(h - 1), x2: w - 1, y2: h - 1 };
        let mask: Vec<u8> = (0..bbox.area()).map(|i| if i % 4 == 2 { 0 } else { 1 }).collect();
        let roi = if masked { Roi::masked(bbox, &mask) } else { Roi::boxed(bbox) };
        let kept = range.map_or(DepthRange::ALL, |(a, b): (f64, f64)| DepthRange { lo_m: a.min(b), hi_m: a.max(b) });
        let fast = PoseEstimator::new().estimate(&depth, &roi, &kept, &k, PoseMode::Paper);
        let slow = naive_paper_pose(&depth, &roi, &kept, &k);
        let bits = |p: Option<Pose3D>| p.map(|p| {
            (p.center_m.map(f64::to_bits), p.size_m.map(f64::to_bits), p.yaw_rad.to_bits(), p.points)
        });
        proptest::prop_assert_eq!(bits(fast), bits(slow));
        // The oriented mode's vertical extent is the same box's, bit for bit.
        let oriented = PoseEstimator::new().estimate(&depth, &roi, &kept, &k, PoseMode::Oriented);
        proptest::prop_assert_eq!(oriented.map(|p| (p.center_m[1].to_bits(), p.size_m[1].to_bits(), p.points)),
            slow.map(|p| (p.center_m[1].to_bits(), p.size_m[1].to_bits(), p.points)));
    }
}

mod rigid {
    use crate::geometry::Rigid;

    fn close(a: &Rigid, b: &Rigid) -> bool {
        a.r.iter().zip(&b.r).all(|(x, y)| (x - y).abs() < 1e-12)
            && a.t_m.iter().zip(&b.t_m).all(|(x, y)| (x - y).abs() < 1e-12)
    }

    #[test]
    fn compose_inverse_and_quaternions_round_trip() {
        let a = Rigid::from_rpy([0.3, -0.2, 2.5], [1.0, -2.0, 0.5]);
        let b = Rigid::from_rpy([-1.1, 0.4, -0.7], [0.2, 0.3, 1.1]);
        assert!(close(&a.compose(&a.inverse()), &Rigid::IDENTITY));
        assert!(close(&a.inverse().compose(&a), &Rigid::IDENTITY));
        // compose applies the right-hand side first.
        let p = [0.4, -1.3, 2.2];
        let ab = a.compose(&b).apply(p);
        let want = a.apply(b.apply(p));
        assert!(ab.iter().zip(want).all(|(x, y)| (x - y).abs() < 1e-12));
        // unrotate is the inverse rotation.
        let v = a.unrotate(a.rotate(p));
        assert!(v.iter().zip(p).all(|(x, y)| (x - y).abs() < 1e-12));
        // Quaternion out and back in.
        let q = a.quaternion();
        assert!(q[3] >= 0.0);
        let back = Rigid::from_quaternion(q, a.t_m).unwrap();
        assert!(close(&back, &a), "{back:?} {a:?}");
        // Yaw 90 degrees about Z is the quaternion (0, 0, sin 45, cos 45).
        let s = std::f64::consts::FRAC_1_SQRT_2;
        let yaw = Rigid::from_quaternion([0.0, 0.0, s, s], [0.0; 3]).unwrap();
        let x = yaw.rotate([1.0, 0.0, 0.0]);
        assert!((x[0]).abs() < 1e-12 && (x[1] - 1.0).abs() < 1e-12);
        assert!(close(
            &yaw,
            &Rigid::from_rpy([0.0, 0.0, std::f64::consts::FRAC_PI_2], [0.0; 3])
        ));
    }

    #[test]
    fn a_quaternion_far_from_unit_or_not_finite_is_refused() {
        assert!(Rigid::from_quaternion([0.0, 0.0, 0.0, 0.0], [0.0; 3]).is_none());
        assert!(Rigid::from_quaternion([0.0, 0.0, 0.0, 1.2], [0.0; 3]).is_none());
        assert!(Rigid::from_quaternion([0.0, 0.0, 0.0, f64::NAN], [0.0; 3]).is_none());
        assert!(Rigid::from_quaternion([0.0, 0.0, 0.0, 1.0], [f64::INFINITY, 0.0, 0.0]).is_none());
        // Within 1% of unit: normalised.
        let r = Rigid::from_quaternion([0.0, 0.0, 0.0, 1.005], [0.0; 3]).unwrap();
        assert!(close(&r, &Rigid::IDENTITY));
    }
}

#[test]
fn the_surface_point_is_the_median_of_the_points_clear_of_the_floor() {
    // A level camera 1 m up (camera Y down: the floor at Y = 1). A vertical face 4 m ahead,
    // 0.5 m wide and from 0.2 m to 1.2 m above the floor, and twice as many floor points
    // around its foot, 3.5-4.5 m ahead: a box read whole keeps them at the face's depth.
    let g = Gravity {
        up: CAMERA_UP,
        offset_m: Some(1.0),
    };
    let mut pts = Vec::new();
    for i in 0..20 {
        for j in 0..20 {
            let (a, b) = (f64::from(i) / 19.0, f64::from(j) / 19.0);
            pts.push([-0.25 + 0.5 * a, 1.0 - (0.2 + b), 4.0]);
            for k in 0..2 {
                let d = 3.5 + f64::from(2 * j + k) / 39.0;
                pts.push([-1.0 + a * 0.8, 1.0, d]);
            }
        }
    }
    let mut scratch = Default::default();
    let s = median_point(&pts, &g, &mut scratch).unwrap();
    // The face's middle: x 0, 0.7 m above the floor, 4 m ahead (the upper of an even count).
    assert!(
        s[0].abs() < 0.02 && (s[1] + 0.7 - 1.0).abs() < 0.03,
        "{s:?}"
    );
    assert!((s[2] - 4.0).abs() < 1e-9, "{s:?}");
    // Without the floor known every point counts, and the floor pulls it down and aside.
    let s = median_point(&pts, &Gravity::CAMERA, &mut scratch).unwrap();
    assert!((s[1] - 1.0).abs() < 1e-9 && s[0] < -0.2, "{s:?}");
    // Only floor points: all of them, not none.
    let floor: Vec<[f64; 3]> = pts.iter().copied().filter(|p| p[1] == 1.0).collect();
    let s = median_point(&floor, &g, &mut scratch).unwrap();
    assert!((s[1] - 1.0).abs() < 1e-9, "{s:?}");
    assert_eq!(median_point(&[], &g, &mut scratch), None);
}

#[test]
fn the_height_trim_keeps_the_densest_stretch_of_the_class_height() {
    // Up along camera -Y, the floor 1.5 m below. A pallet's points every 2 cm from 0 to 14 cm
    // above the floor (8 rows of 20), a beam's below it from -12 to -2 cm (6 rows of 10), and a
    // wall's above from 40 to 60 cm (11 rows of 5): trimmed to 0.225 m, the pallet and the
    // beam's top 8 cm stay (a stretch from -8 to 14.5 cm).
    let gravity = Gravity {
        up: CAMERA_UP,
        offset_m: Some(1.5),
    };
    let at = |h: f64, n: usize| (0..n).map(move |i| [i as f64 * 0.05, -(h - 1.5), 5.0]);
    let rows = |from: i32, to: i32, n: usize| {
        (from..=to)
            .step_by(2)
            .flat_map(move |cm| at(f64::from(cm) / 100.0, n))
    };
    let mut points: Vec<[f64; 3]> = rows(0, 14, 20)
        .chain(rows(-12, -2, 10))
        .chain(rows(40, 60, 5))
        .collect();
    let mut open: Vec<i8> = (0..points.len()).map(|i| (i % 3) as i8 - 1).collect();
    let before: Vec<([f64; 3], i8)> = points.iter().copied().zip(open.iter().copied()).collect();
    let mut sorted = Vec::new();
    trim_height(&mut points, &mut open, &gravity, 0.225, &mut sorted);
    let height = |p: &[f64; 3]| 1.5 - p[1];
    let expected: Vec<([f64; 3], i8)> = before
        .iter()
        .copied()
        .filter(|(p, _)| (-0.081..=0.141).contains(&height(p)))
        .collect();
    assert_eq!(points.len(), 8 * 20 + 4 * 10);
    assert_eq!(
        points
            .iter()
            .copied()
            .zip(open.iter().copied())
            .collect::<Vec<_>>(),
        expected,
        "the points kept, in order, with their cut-off marks"
    );
    // Every point within the class's height: nothing to trim.
    let mut pallet: Vec<[f64; 3]> = rows(0, 14, 20).collect();
    let mut open: Vec<i8> = vec![0; pallet.len()];
    let copy = pallet.clone();
    trim_height(&mut pallet, &mut open, &gravity, 0.22, &mut sorted);
    assert_eq!(pallet, copy);
    // Fewer than FLOOR_BAND_MIN_POINTS would stay: every point stays.
    let mut few: Vec<[f64; 3]> = at(0.0, 5).chain(at(1.0, 4)).chain(at(2.0, 4)).collect();
    let mut open: Vec<i8> = vec![0; few.len()];
    let copy = few.clone();
    trim_height(&mut few, &mut open, &gravity, 0.22, &mut sorted);
    assert_eq!(few, copy);
    // No points: nothing happens.
    trim_height(
        &mut Vec::new(),
        &mut Vec::new(),
        &gravity,
        0.22,
        &mut sorted,
    );
}
