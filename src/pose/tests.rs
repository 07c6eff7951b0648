//! The pose buffer's choice and interpolation, the frame transforms and expressing detections,
//! on literal poses whose answers are worked out by hand.

use super::*;
use crate::detections::{Detection3D, Track};
use crate::geometry::{Mounting, Pose3D, PoseMode, CAMERA_UP};
use crate::image::PixelBox;

const MS: u64 = 1_000_000;

fn yaw_pose(stamp_ns: u64, x: f64, yaw: f64) -> RobotPose {
    let h = yaw / 2.0;
    RobotPose::new(stamp_ns, [x, 0.0, 0.0], [0.0, 0.0, h.sin(), h.cos()]).unwrap()
}

fn close(a: [f64; 3], b: [f64; 3], tol: f64) -> bool {
    a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol)
}

#[test]
fn poses_are_checked() {
    assert!(RobotPose::new(1, [0.0; 3], [0.0, 0.0, 0.0, 1.0]).is_ok());
    let bad = [
        (RobotPose::new(0, [0.0; 3], [0.0, 0.0, 0.0, 1.0]), "stamp"),
        (
            RobotPose::new(1, [f64::NAN, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]),
            "position.x",
        ),
        (
            RobotPose::new(1, [0.0, 2e6, 0.0], [0.0, 0.0, 0.0, 1.0]),
            "position.y",
        ),
        (
            RobotPose::new(1, [0.0; 3], [0.0, 0.0, 0.0, 0.0]),
            "orientation",
        ),
        (
            RobotPose::new(1, [0.0; 3], [0.0, 0.0, 0.0, 1.1]),
            "orientation",
        ),
        (
            RobotPose::new(1, [0.0; 3], [0.0, f64::INFINITY, 0.0, 1.0]),
            "orientation.y",
        ),
    ];
    for (r, field) in bad {
        let e = r.unwrap_err().to_string();
        assert!(e.starts_with(field), "{e}");
    }
    // Nearly unit: normalised.
    let p = RobotPose::new(1, [0.0; 3], [0.0, 0.0, 0.0, 1.005]).unwrap();
    assert_eq!(p.orientation, [0.0, 0.0, 0.0, 1.0]);
}

#[test]
fn the_buffer_interpolates_between_neighbours_and_refuses_stale_poses() {
    let mut b = PoseBuffer::new(100 * MS);
    assert!(b.at(1000 * MS).is_none());
    b.push(yaw_pose(1000 * MS, 0.0, 0.0));
    b.push(yaw_pose(1100 * MS, 1.0, std::f64::consts::FRAC_PI_2));
    // Halfway: half the distance, half the turn.
    let p = b.at(1050 * MS).unwrap();
    assert!(close(p.position_m, [0.5, 0.0, 0.0], 1e-12), "{p:?}");
    let x = p.map_from_base().rotate([1.0, 0.0, 0.0]);
    let s = std::f64::consts::FRAC_1_SQRT_2;
    assert!(close(x, [s, s, 0.0], 1e-12), "{x:?}");
    assert_eq!(p.stamp_ns, 1050 * MS);
    // Exactly on a pose: that pose.
    assert!(close(
        b.at(1100 * MS).unwrap().position_m,
        [1.0, 0.0, 0.0],
        1e-12
    ));
    // Past the last pose: the last one within the limit, none beyond it.
    assert!(close(
        b.at(1190 * MS).unwrap().position_m,
        [1.0, 0.0, 0.0],
        0.0
    ));
    assert!(b.at(1201 * MS).is_none());
    assert!(b.at(899 * MS).is_none());
    // Two poses too far apart are not interpolated across: the nearer one, if fresh enough.
    b.push(yaw_pose(2000 * MS, 5.0, 0.0));
    assert!(b.at(1500 * MS).is_none());
    assert!(close(
        b.at(1950 * MS).unwrap().position_m,
        [5.0, 0.0, 0.0],
        0.0
    ));
}

#[test]
fn the_buffer_is_bounded_and_keeps_stamp_order() {
    let mut b = PoseBuffer::new(10 * MS);
    // Out of order, and more than it holds.
    for i in (0..POSE_BUFFER_LEN as u64 + 10).rev() {
        b.push(yaw_pose((i + 1) * MS, i as f64, 0.0));
    }
    assert_eq!(b.len(), POSE_BUFFER_LEN);
    let stamps: Vec<u64> = b.poses.iter().map(|p| p.stamp_ns).collect();
    assert!(stamps.windows(2).all(|w| w[0] < w[1]));
    // Full, the oldest went: the newest poses are all there.
    assert_eq!(stamps.last(), Some(&((POSE_BUFFER_LEN as u64 + 10) * MS)));
    // Older than all of a full buffer: not taken.
    assert!(!b.push(yaw_pose(MS / 2, 0.0, 0.0)));
    // The same stamp again replaces the pose.
    let last = *stamps.last().unwrap();
    assert!(b.push(yaw_pose(last, -3.0, 0.0)));
    assert_eq!(b.len(), POSE_BUFFER_LEN);
    assert_eq!(b.at(last).unwrap().position_m[0], -3.0);
}

fn detection(center: [f64; 3], yaw: f64, mode: PoseMode) -> Detection3D {
    Detection3D {
        class_id: 1,
        score: 0.9,
        bbox: PixelBox {
            x1: 0,
            y1: 0,
            x2: 1,
            y2: 1,
        },
        pose: Pose3D {
            center_m: center,
            surface_m: center,
            surface: crate::geometry::SurfacePoint::Median,
            size_m: [1.2, 0.15, 0.8],
            yaw_rad: yaw,
            points: 100,
            up: CAMERA_UP,
            assumed: Default::default(),
            mode,
        },
        track: Some(Track {
            id: 1,
            confirmed: true,
            velocity_mps: [0.0; 3],
            age_frames: 1,
            in_world: false,
        }),
    }
}

#[test]
fn mounting_and_pose_compose_into_the_map() {
    // A camera 1.5 m up, 0.3 m ahead of the base's origin, looking forward; the robot at
    // (10, 5) in the map, turned 90 degrees left.
    let mounting = Mounting {
        translation_m: [0.3, 0.0, 1.5],
        rpy_deg: [0.0; 3],
    };
    let base_from_camera = mounting.base_from_optical();
    let map_from_base = yaw_pose(1, 10.0, std::f64::consts::FRAC_PI_2).map_from_base();
    let mut map_from_base = map_from_base;
    map_from_base.t_m[1] = 5.0;
    let t = FrameTransforms::new(base_from_camera, None, Some(map_from_base));
    // A point 2 m in front of the camera is 2.3 m ahead of the base: left of the robot in
    // the map, at (10, 5 + 2.3), 1.5 m up.
    let m = t.map_from_camera.unwrap();
    assert!(close(m.apply([0.0, 0.0, 2.0]), [10.0, 7.3, 1.5], 1e-12));
    // The base in the map comes back out of the composition.
    let back = t.map_from_base().unwrap();
    assert!(close(back.t_m, map_from_base.t_m, 1e-12));
    assert!(back
        .r
        .iter()
        .zip(map_from_base.r)
        .all(|(a, b)| (a - b).abs() < 1e-12));
    assert!(t.tracking().1);
    assert_eq!(t.output(CoordinateFrame::Map).0, CoordinateFrame::Map);
    // Without a pose: tracked in the base, and the map asked for is the base.
    let no_pose = FrameTransforms::new(base_from_camera, None, None);
    assert_eq!(no_pose.tracking(), (base_from_camera, false));
    assert_eq!(
        no_pose.output(CoordinateFrame::Map),
        (CoordinateFrame::Base, base_from_camera)
    );
    assert_eq!(
        no_pose.output(CoordinateFrame::Camera),
        (CoordinateFrame::Camera, Rigid::IDENTITY)
    );
    // A recording's extrinsics win over the pose.
    let ext = Rigid::from_rpy([0.0, 0.0, 1.0], [1.0, 2.0, 3.0]);
    let rec = FrameTransforms::new(base_from_camera, Some(ext), Some(map_from_base));
    assert_eq!(rec.map_from_camera, Some(ext));
}

#[test]
fn detections_are_expressed_in_the_base_with_yaw_about_up() {
    // A level camera 1 m up: an oriented box 3 m ahead, its length along the camera's X
    // (across the view, yaw 0 about the camera's -Y) is along the base's -Y: yaw -90 degrees.
    let base_from_camera = Mounting::default().base_from_optical();
    let mut out = DetectionFrame {
        detections: vec![detection([0.5, 0.4, 3.0], 0.0, PoseMode::Oriented)],
        ..Default::default()
    };
    // The track moves 1 m/s along the base's +X (away from the robot: +Z in the camera).
    out.detections[0].track.as_mut().unwrap().velocity_mps = [1.0, 0.0, 0.0];
    express(
        &mut out,
        CoordinateFrame::Base,
        &base_from_camera,
        &base_from_camera,
    );
    assert_eq!(out.frame, CoordinateFrame::Base);
    let p = out.detections[0].pose;
    assert!(close(p.center_m, [3.0, -0.5, 0.6], 1e-12), "{p:?}");
    assert!(
        (p.yaw_rad + std::f64::consts::FRAC_PI_2).abs() < 1e-12,
        "{p:?}"
    );
    assert_eq!(p.up, [0.0, 0.0, 1.0]);
    assert_eq!(p.size_m, [1.2, 0.15, 0.8]);
    let (ax, up) = p.box_axes(CoordinateFrame::Base);
    assert!(close(ax, [0.0, -1.0, 0.0], 1e-12) && up == [0.0, 0.0, 1.0]);
    let v = out.detections[0].track.unwrap().velocity_mps;
    assert!(close(v, [1.0, 0.0, 0.0], 1e-12), "{v:?}");
    // In the camera frame: the pose is untouched, the velocity along the camera's axes.
    let mut cam = DetectionFrame {
        detections: vec![detection([0.5, 0.4, 3.0], 0.3, PoseMode::Oriented)],
        ..Default::default()
    };
    cam.detections[0].track.as_mut().unwrap().velocity_mps = [1.0, 0.0, 0.0];
    let before = cam.detections[0].pose;
    express(
        &mut cam,
        CoordinateFrame::Camera,
        &Rigid::IDENTITY,
        &base_from_camera,
    );
    assert_eq!(cam.detections[0].pose, before);
    let v = cam.detections[0].track.unwrap().velocity_mps;
    assert!(close(v, [0.0, 0.0, 1.0], 1e-12), "{v:?}");
}

#[test]
fn a_pitched_camera_boxes_yaw_and_centre_round_trip_through_the_base() {
    // Pitched down 30 degrees: a paper-mode box (length along the camera's X) stays level
    // across the view in the base; its centre maps back through the inverse transform.
    let m = Mounting::height_pitch(1.2, 30.0);
    let t = m.base_from_optical();
    let d = detection([-0.2, 0.5, 2.5], 0.7, PoseMode::Paper);
    let p = d.pose.in_frame(&t);
    assert!(
        (p.yaw_rad + std::f64::consts::FRAC_PI_2).abs() < 1e-12,
        "{p:?}"
    );
    assert!(close(t.inverse().apply(p.center_m), d.pose.center_m, 1e-12));
}
