//! ROS 2 without ROS: the CDR codec ([`cdr`]), the messages the daemon reads and writes
//! ([`msgs`]), their REP-2016 type hashes ([`typehash`]), rmw_zenoh's names for topics, nodes
//! and endpoints ([`names`]), camera messages to frames ([`frames`]) and 3D detections to
//! `vision_msgs/Detection3DArray` ([`to_detection_array`]).
//!
//! No Zenoh, tokio or files here: `transport::ros2` makes the declarations, `source` reads
//! bags and live topics through these.

pub mod cdr;
pub mod frames;
pub mod msgs;
pub mod names;
pub mod typehash;

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

use crate::detections::DetectionFrame;
use crate::geometry::{amodal, CoordinateFrame, Pose3D, PoseMode};
use msgs::{Detection3D, Detection3DArray, Header, Time};

/// The ROS 2 message types the daemon uses.
pub const IMAGE: &str = "sensor_msgs/msg/Image";
pub const CAMERA_INFO: &str = "sensor_msgs/msg/CameraInfo";
pub const DETECTION_3D_ARRAY: &str = "vision_msgs/msg/Detection3DArray";
pub const ODOMETRY: &str = "nav_msgs/msg/Odometry";
pub const TF_MESSAGE: &str = "tf2_msgs/msg/TFMessage";

/// A box's centre, orientation (unit quaternion `[x, y, z, w]`) and size as `vision_msgs`
/// `BoundingBox3D` holds them, in `frame` (the frame the pose is in). In the camera frame paper
/// mode's box is the camera-axis-aligned one (identity orientation, size along camera X, Y, Z);
/// every other box has x along its length, z along its up (in the camera frame the floor's
/// normal in amodal mode, the camera's -Y otherwise; +Z in the base and map frames) and y
/// across: size is `[length, width, height]`.
pub fn bounding_box(pose: &Pose3D, frame: CoordinateFrame) -> ([f64; 3], [f64; 4], [f64; 3]) {
    if pose.mode == PoseMode::Paper && frame == CoordinateFrame::Camera {
        return (pose.center_m, [0.0, 0.0, 0.0, 1.0], pose.size_m);
    }
    let (x, z) = pose.box_axes(frame);
    let y = amodal::cross(z, x);
    let m = Matrix3::from_columns(&[Vector3::from(x), Vector3::from(y), Vector3::from(z)]);
    // The axes are orthonormal by construction; re-orthonormalise against rounding.
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix(&m));
    let q = if q.w < 0.0 {
        -q.into_inner()
    } else {
        q.into_inner()
    };
    let orientation = [q.i, q.j, q.k, q.w];
    let [length, height, width] = pose.size_m;
    (pose.center_m, orientation, [length, width, height])
}

/// Fills `out` with a frame's 3D detections (in the frame's [`DetectionFrame::frame`], whose
/// id `frame_id` is): stamp = the frame's capture time, `frame_id`, one
/// `Detection3D` per detection with its class name (from `classes`, by class id) and score.
/// Reuses `out`'s vectors.
pub fn to_detection_array(
    frame: &DetectionFrame,
    classes: &[String],
    frame_id: &str,
    out: &mut Detection3DArray,
) {
    out.header = Header {
        stamp: Time::from_ns(frame.capture_time_ns),
        frame_id: frame_id.to_string(),
    };
    out.detections.truncate(frame.detections.len());
    for (i, d) in frame.detections.iter().enumerate() {
        let (position, orientation, size) = bounding_box(&d.pose, frame.frame);
        let class_id = classes
            .get(d.class_id as usize)
            .cloned()
            .unwrap_or_else(|| d.class_id.to_string());
        let det = Detection3D {
            class_id,
            score: f64::from(d.score),
            position,
            orientation,
            size,
            id: d.track.map(|t| t.id.to_string()).unwrap_or_default(),
        };
        match out.detections.get_mut(i) {
            Some(slot) => *slot = det,
            None => out.detections.push(det),
        }
    }
}

/// Message payloads for the tests of the modules that read them.
#[cfg(test)]
pub(crate) mod testing {
    use super::msgs::{CameraInfo, Header, Image, Time};

    /// A 2x2 `Image` payload of `encoding` (`bpp` bytes a pixel, every byte `fill`).
    pub fn image_2x2(stamp_ns: u64, encoding: &str, bpp: u32, fill: u8) -> Vec<u8> {
        let data = vec![fill; (4 * bpp) as usize];
        let mut buf = Vec::new();
        Image {
            header: Header {
                stamp: Time::from_ns(stamp_ns),
                frame_id: "cam".into(),
            },
            height: 2,
            width: 2,
            encoding,
            is_bigendian: false,
            step: 2 * bpp,
            data: &data,
        }
        .encode(&mut buf);
        buf
    }

    /// A `CameraInfo` payload for 2x2 images.
    pub fn info_2x2() -> Vec<u8> {
        let mut buf = Vec::new();
        CameraInfo {
            width: 2,
            height: 2,
            k: [10.0, 0.0, 1.0, 0.0, 10.0, 1.0, 0.0, 0.0, 1.0],
            ..Default::default()
        }
        .encode(&mut buf);
        buf
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::CAMERA_UP;

    fn rotate(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
        let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[3], q[0], q[1], q[2]));
        let r = q * Vector3::from(v);
        [r.x, r.y, r.z]
    }

    #[test]
    fn an_amodal_box_has_x_along_its_length_and_z_up() {
        let yaw: f64 = 0.4;
        let pose = Pose3D {
            center_m: [0.5, 0.2, 3.0],
            surface_m: [0.5, 0.2, 3.0],
            surface: crate::geometry::SurfacePoint::Median,
            size_m: [1.2, 0.144, 0.8],
            yaw_rad: yaw,
            points: 100,
            up: CAMERA_UP,
            assumed: Default::default(),
            mode: PoseMode::Amodal,
        };
        let (c, q, s) = bounding_box(&pose, CoordinateFrame::Camera);
        assert_eq!(c, pose.center_m);
        assert_eq!(s, [1.2, 0.8, 0.144]);
        let norm: f64 = q.iter().map(|v| v * v).sum();
        assert!((norm - 1.0).abs() < 1e-12);
        let x = rotate(q, [1.0, 0.0, 0.0]);
        let z = rotate(q, [0.0, 0.0, 1.0]);
        let want = pose.length_axis();
        for k in 0..3 {
            assert!((x[k] - want[k]).abs() < 1e-9, "{x:?} vs {want:?}");
            assert!((z[k] - CAMERA_UP[k]).abs() < 1e-9, "{z:?}");
        }
        // The box's corners are the pose's own.
        let corners = pose.corners();
        for c in corners {
            let d = [c[0] - 0.5, c[1] - 0.2, c[2] - 3.0];
            let local = rotate([-q[0], -q[1], -q[2], q[3]], d);
            for k in 0..3 {
                assert!((local[k].abs() - s[k] / 2.0).abs() < 1e-9, "{local:?}");
            }
        }
    }

    #[test]
    fn a_paper_box_is_camera_aligned() {
        let pose = Pose3D {
            center_m: [0.0, 0.0, 2.0],
            surface_m: [0.0, 0.0, 2.0],
            surface: crate::geometry::SurfacePoint::Median,
            size_m: [1.0, 2.0, 3.0],
            yaw_rad: 0.3,
            points: 10,
            up: CAMERA_UP,
            assumed: Default::default(),
            mode: PoseMode::Paper,
        };
        assert_eq!(
            bounding_box(&pose, CoordinateFrame::Camera),
            ([0.0, 0.0, 2.0], [0.0, 0.0, 0.0, 1.0], [1.0, 2.0, 3.0])
        );
    }

    #[test]
    fn a_box_in_the_base_is_yawed_about_z() {
        // Any mode: x along the heading (yaw 90 degrees: the base's +Y), z up.
        for mode in [PoseMode::Paper, PoseMode::Oriented, PoseMode::Amodal] {
            let pose = Pose3D {
                center_m: [3.0, 1.0, 0.4],
                surface_m: [3.0, 1.0, 0.4],
                surface: crate::geometry::SurfacePoint::Median,
                size_m: [1.2, 0.8, 0.5],
                yaw_rad: std::f64::consts::FRAC_PI_2,
                points: 10,
                up: crate::geometry::FRAME_UP,
                assumed: Default::default(),
                mode,
            };
            let (c, q, s) = bounding_box(&pose, CoordinateFrame::Base);
            assert_eq!((c, s), ([3.0, 1.0, 0.4], [1.2, 0.5, 0.8]));
            let x = rotate(q, [1.0, 0.0, 0.0]);
            let z = rotate(q, [0.0, 0.0, 1.0]);
            assert!(x[0].abs() < 1e-12 && (x[1] - 1.0).abs() < 1e-12, "{x:?}");
            assert!((z[2] - 1.0).abs() < 1e-12, "{z:?}");
        }
    }
}
