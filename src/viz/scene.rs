//! Detections and camera model as Foxglove messages: a `SceneUpdate` with one entity per
//! detection (a cube coloured by class and a text label with class, score and distance), the
//! 2D boxes as `ImageAnnotations`, the intrinsics as `CameraCalibration`, the camera's optical
//! frame in the robot's frame (its mounting) and the robot in the map (its pose, when known) as
//! `FrameTransform`s. Pure conversions, no I/O.

use foxglove::messages::{
    CameraCalibration, Color, CubePrimitive, FrameTransform, ImageAnnotations, Point2,
    PointsAnnotation, Pose, Quaternion, SceneEntity, SceneUpdate, TextAnnotation, TextPrimitive,
    Timestamp, Vector3,
};

use crate::detections::{CoordinateFrame, Detection3D, DetectionFrame};
use crate::geometry::{Intrinsics, Rigid};

/// Class colours by class id (sRGB), repeated past the end; the dashboard uses the same.
pub const CLASS_PALETTE: [[u8; 3]; 8] = [
    [230, 159, 0],   // forklift: orange
    [86, 180, 233],  // pallet: sky blue
    [0, 158, 115],   // pallet_truck: green
    [240, 228, 66],  // small_load_carrier: yellow
    [204, 121, 167], // stillage: purple
    [213, 94, 0],
    [0, 114, 178],
    [150, 150, 150],
];

/// The colour of class `id`.
pub fn class_color(id: u32) -> [u8; 3] {
    CLASS_PALETTE[id as usize % CLASS_PALETTE.len()]
}

fn color(id: u32, alpha: f64) -> Color {
    let [r, g, b] = class_color(id);
    Color {
        r: f64::from(r) / 255.0,
        g: f64::from(g) / 255.0,
        b: f64::from(b) / 255.0,
        a: alpha,
    }
}

/// A Unix-nanosecond time as a Foxglove timestamp (saturating past 2106).
pub fn timestamp(unix_ns: u64) -> Timestamp {
    let sec = u32::try_from(unix_ns / 1_000_000_000).unwrap_or(u32::MAX);
    // Below 1e9, so it fits.
    let nsec = (unix_ns % 1_000_000_000) as u32;
    Timestamp::new(sec, nsec)
}

/// The camera's optical frame id: `ROBOT/CAMERA` (X right, Y down, Z forward).
pub fn camera_frame_id(robot: &str, camera: &str) -> String {
    format!("{robot}/{camera}")
}

/// The robot's base frame id in the view: `ROBOT` (X forward, Y left, Z up).
pub fn base_frame_id(robot: &str) -> String {
    robot.to_string()
}

/// The map's frame id in the view: the frame's own id when it is in the map, else `map`.
pub fn map_frame_id(frame: &DetectionFrame) -> String {
    if frame.frame == CoordinateFrame::Map && !frame.frame_id.is_empty() {
        frame.frame_id.clone()
    } else {
        "map".to_string()
    }
}

/// The view's id of the frame a detection frame's boxes are in.
pub fn detections_frame_id(frame: &DetectionFrame) -> String {
    match frame.frame {
        CoordinateFrame::Camera => camera_frame_id(&frame.robot, &frame.camera),
        CoordinateFrame::Base => base_frame_id(&frame.robot),
        CoordinateFrame::Map => map_frame_id(frame),
    }
}

/// The name of class `id` in `classes`, or `class#ID`.
pub fn class_name(classes: &[String], id: u32) -> String {
    classes
        .get(id as usize)
        .cloned()
        .unwrap_or_else(|| format!("class#{id}"))
}

/// The label of one detection: `pallet 0.93 2.41 m` (class, score, distance to the box centre).
pub fn label(classes: &[String], d: &Detection3D) -> String {
    let [x, y, z] = d.pose.center_m;
    let distance = (x * x + y * y + z * z).sqrt();
    let track = match &d.track {
        Some(t) => {
            let [vx, vy, vz] = t.velocity_mps;
            format!(
                " #{}{} {:.1} m/s",
                t.id,
                if t.confirmed { "" } else { "?" },
                (vx * vx + vy * vy + vz * vz).sqrt()
            )
        }
        None => String::new(),
    };
    format!(
        "{} {:.2} {:.2} m{track}",
        class_name(classes, d.class_id),
        d.score,
        distance
    )
}

/// The rotation of a detection's box in its frame: its X axis along the box's length
/// ([`crate::geometry::Pose3D::box_axes`]; in the camera frame the camera's X in paper mode,
/// whose box is axis-aligned with its yaw reported beside it, yawed about the camera's -Y in
/// oriented mode, about the floor's up in amodal mode; yawed about +Z in the base and map), its
/// Y axis down (-up; the camera's Y in paper and oriented mode), Z completing them.
fn box_quaternion(pose: &crate::geometry::Pose3D, frame: CoordinateFrame) -> Quaternion {
    use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3 as V};
    let (x, up) = pose.box_axes(frame);
    let x = V::from(x);
    let down = match (frame, pose.mode) {
        (CoordinateFrame::Camera, crate::geometry::PoseMode::Amodal)
        | (CoordinateFrame::Base | CoordinateFrame::Map, _) => -V::from(up),
        _ => V::y(),
    };
    let z = x.cross(&down);
    if !(x.iter().chain(down.iter()).all(|c| c.is_finite()) && z.norm() > 1e-9) {
        return yaw_quaternion(0.0);
    }
    let y = z.cross(&x).normalize();
    let r =
        Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x.normalize(), y, z.normalize()]));
    let q = UnitQuaternion::from_rotation_matrix(&r);
    Quaternion {
        x: q.i,
        y: q.j,
        z: q.k,
        w: q.w,
    }
}

/// A rotation by `yaw` radians about the camera's Y axis.
fn yaw_quaternion(yaw: f64) -> Quaternion {
    let half = if yaw.is_finite() { yaw / 2.0 } else { 0.0 };
    Quaternion {
        x: 0.0,
        y: half.sin(),
        z: 0.0,
        w: half.cos(),
    }
}

fn finite(v: f64) -> f64 {
    if v.is_finite() {
        v
    } else {
        0.0
    }
}

/// The frame's detections as one `SceneUpdate`: one entity per detection in the frame its boxes
/// are in ([`detections_frame_id`]), `ROBOT/CAMERA/track/ID` for a tracked detection (the same entity frame to frame) and
/// `ROBOT/CAMERA/INDEX` otherwise, each with one cube and one text label, living 1 s (a stalled
/// camera's boxes fade). The entities of `previous` (the last frame's ids) that this frame does
/// not have are deleted, and `previous` becomes this frame's.
pub fn scene_update(
    frame: &DetectionFrame,
    classes: &[String],
    previous: &mut Vec<String>,
) -> SceneUpdate {
    let entity_root = camera_frame_id(&frame.robot, &frame.camera);
    let frame_id = detections_frame_id(frame);
    let ts = timestamp(frame.capture_time_ns);
    let ids: Vec<String> = frame
        .detections
        .iter()
        .enumerate()
        .map(|(i, d)| match &d.track {
            Some(t) => format!("{entity_root}/track/{}", t.id),
            None => format!("{entity_root}/{i}"),
        })
        .collect();
    let entity_id = |i: usize| ids[i].clone();
    let entities = frame
        .detections
        .iter()
        .enumerate()
        .map(|(i, d)| {
            let [x, y, z] = d.pose.center_m.map(finite);
            let [sx, sy, sz] = d.pose.size_m.map(finite);
            let pose = Pose {
                position: Some(Vector3 { x, y, z }),
                orientation: Some(box_quaternion(&d.pose, frame.frame)),
            };
            // The label floats just above the box (camera Y points down; the base's and map's
            // Z up).
            let label_at = match frame.frame {
                CoordinateFrame::Camera => Vector3 {
                    x,
                    y: y - sy / 2.0 - 0.1,
                    z,
                },
                _ => Vector3 {
                    x,
                    y,
                    z: z + sy / 2.0 + 0.1,
                },
            };
            let above = Pose {
                position: Some(label_at),
                orientation: Some(yaw_quaternion(0.0)),
            };
            SceneEntity {
                timestamp: Some(ts),
                frame_id: frame_id.clone(),
                id: entity_id(i),
                lifetime: Some(foxglove::messages::Duration::new(1, 0)),
                frame_locked: false,
                cubes: vec![CubePrimitive {
                    pose: Some(pose),
                    size: Some(Vector3 {
                        x: sx,
                        y: sy,
                        z: sz,
                    }),
                    color: Some(color(d.class_id, 0.5)),
                }],
                texts: vec![TextPrimitive {
                    pose: Some(above),
                    billboard: true,
                    font_size: 14.0,
                    scale_invariant: true,
                    color: Some(color(d.class_id, 1.0)),
                    text: label(classes, d),
                }],
                ..Default::default()
            }
        })
        .collect();
    let deletions = previous
        .iter()
        .filter(|p| !ids.contains(p))
        .map(|p| foxglove::messages::SceneEntityDeletion {
            timestamp: Some(ts),
            r#type: foxglove::messages::scene_entity_deletion::Type::MatchingId as i32,
            id: p.clone(),
        })
        .collect();
    *previous = ids;
    SceneUpdate {
        deletions,
        entities,
    }
}

/// The frame's 2D boxes (inclusive pixels, drawn on pixel edges) and their labels, as
/// `ImageAnnotations` over the camera's image.
pub fn image_annotations(frame: &DetectionFrame, classes: &[String]) -> ImageAnnotations {
    let ts = timestamp(frame.capture_time_ns);
    let mut points = Vec::with_capacity(frame.detections.len());
    let mut texts = Vec::with_capacity(frame.detections.len());
    for d in &frame.detections {
        let b = d.bbox;
        let (x1, y1) = (b.x1 as f64, b.y1 as f64);
        let (x2, y2) = (b.x2 as f64 + 1.0, b.y2 as f64 + 1.0);
        points.push(PointsAnnotation {
            timestamp: Some(ts),
            r#type: foxglove::messages::points_annotation::Type::LineLoop as i32,
            points: [(x1, y1), (x2, y1), (x2, y2), (x1, y2)]
                .into_iter()
                .map(|(x, y)| Point2 { x, y })
                .collect(),
            outline_color: Some(color(d.class_id, 1.0)),
            thickness: 2.0,
            ..Default::default()
        });
        texts.push(TextAnnotation {
            timestamp: Some(ts),
            position: Some(Point2 {
                x: x1,
                y: (y1 - 4.0).max(12.0),
            }),
            text: label(classes, d),
            font_size: 12.0,
            text_color: Some(Color {
                r: 0.0,
                g: 0.0,
                b: 0.0,
                a: 1.0,
            }),
            background_color: Some(color(d.class_id, 0.8)),
            ..Default::default()
        });
    }
    ImageAnnotations {
        timestamp: Some(ts),
        points,
        texts,
        ..Default::default()
    }
}

/// A pinhole camera without distortion, as `CameraCalibration` (K, R = I, P = [K | 0]).
pub fn camera_calibration(
    frame_id: &str,
    unix_ns: u64,
    width: usize,
    height: usize,
    k: &Intrinsics,
) -> CameraCalibration {
    CameraCalibration {
        timestamp: Some(timestamp(unix_ns)),
        frame_id: frame_id.to_string(),
        width: u32::try_from(width).unwrap_or(u32::MAX),
        height: u32::try_from(height).unwrap_or(u32::MAX),
        distortion_model: "plumb_bob".to_string(),
        d: vec![0.0; 5],
        k: vec![k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0],
        r: vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        p: vec![
            k.fx, 0.0, k.cx, 0.0, 0.0, k.fy, k.cy, 0.0, 0.0, 0.0, 1.0, 0.0,
        ],
    }
}

/// The camera's optical frame `ROBOT/CAMERA` (X right, Y down, Z forward) in the robot's base
/// frame `ROBOT` (X forward, Y left, Z up): the camera's mounting when the frame carries it
/// (the daemon's frames), else (frames read back from the wire) at the robot's origin, level.
pub fn camera_transform(frame: &DetectionFrame, unix_ns: u64) -> FrameTransform {
    // robot_from_optical of a level camera: optical Z -> robot X, optical X -> robot -Y,
    // optical Y -> robot -Z.
    let level = Rigid::IDENTITY.compose(&crate::geometry::mounting::BODY_FROM_OPTICAL);
    let t = frame.base_from_camera.unwrap_or(level);
    transform(
        base_frame_id(&frame.robot),
        camera_frame_id(&frame.robot, &frame.camera),
        &t,
        unix_ns,
    )
}

/// The robot's base `ROBOT` in the map, when the frame carries the robot's pose.
pub fn robot_transform(frame: &DetectionFrame, unix_ns: u64) -> Option<FrameTransform> {
    let t = frame.map_from_base?;
    Some(transform(
        map_frame_id(frame),
        base_frame_id(&frame.robot),
        &t,
        unix_ns,
    ))
}

fn transform(
    parent: String,
    child: String,
    parent_from_child: &Rigid,
    unix_ns: u64,
) -> FrameTransform {
    let [x, y, z] = parent_from_child.t_m.map(finite);
    let [qx, qy, qz, qw] = parent_from_child.quaternion();
    FrameTransform {
        timestamp: Some(timestamp(unix_ns)),
        parent_frame_id: parent,
        child_frame_id: child,
        translation: Some(Vector3 { x, y, z }),
        rotation: Some(Quaternion {
            x: qx,
            y: qy,
            z: qz,
            w: qw,
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Pose3D;
    use crate::image::PixelBox;

    fn frame(n: usize) -> DetectionFrame {
        DetectionFrame {
            robot: "r".into(),
            camera: "c".into(),
            seq: 3,
            capture_time_ns: 1_700_000_000_250_000_000,
            detections: (0..n)
                .map(|i| Detection3D {
                    class_id: i as u32,
                    score: 0.9,
                    bbox: PixelBox {
                        x1: 10,
                        y1: 20,
                        x2: 29,
                        y2: 49,
                    },
                    pose: Pose3D {
                        center_m: [0.5, -0.2, 3.0 + i as f64],
                        surface_m: [0.5, -0.2, 3.0 + i as f64],
                        surface: crate::geometry::SurfacePoint::Median,
                        size_m: [1.2, 0.15, 0.8],
                        yaw_rad: std::f64::consts::FRAC_PI_2,
                        points: 100,
                        up: crate::geometry::CAMERA_UP,
                        assumed: crate::geometry::Assumed::default(),
                        mode: crate::geometry::PoseMode::Oriented,
                    },
                    track: None,
                })
                .collect(),
            ..Default::default()
        }
    }

    #[test]
    fn one_entity_with_a_cube_and_a_label_per_detection() {
        let classes: Vec<String> = crate::detections::LOCO_CLASSES
            .iter()
            .map(|s| s.to_string())
            .collect();
        let mut previous: Vec<String> = (0..4).map(|i| format!("r/c/{i}")).collect();
        let u = scene_update(&frame(2), &classes, &mut previous);
        assert_eq!(u.entities.len(), 2);
        let e = &u.entities[1];
        assert_eq!(e.id, "r/c/1");
        assert_eq!(e.frame_id, "r/c");
        let ts = e.timestamp.unwrap();
        assert_eq!((ts.sec(), ts.nsec()), (1_700_000_000, 250_000_000));
        let cube = &e.cubes[0];
        let p = cube.pose.as_ref().unwrap().position.as_ref().unwrap();
        assert_eq!((p.x, p.y, p.z), (0.5, -0.2, 4.0));
        let s = cube.size.as_ref().unwrap();
        assert_eq!((s.x, s.y, s.z), (1.2, 0.15, 0.8));
        // An oriented box at yaw 90 degrees: its length runs along the camera's Z.
        let q = cube.pose.as_ref().unwrap().orientation.as_ref().unwrap();
        let x = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            q.w, q.x, q.y, q.z,
        )) * nalgebra::Vector3::x();
        assert!((x - nalgebra::Vector3::z()).norm() < 1e-9, "{x:?}");
        let [r, g, b] = class_color(1);
        let c = cube.color.as_ref().unwrap();
        assert_eq!(
            (
                (c.r * 255.0).round(),
                (c.g * 255.0).round(),
                (c.b * 255.0).round()
            ),
            (f64::from(r), f64::from(g), f64::from(b))
        );
        assert_eq!(e.texts[0].text, "pallet 0.90 4.04 m");
        // The previous frame's entities 2 and 3 are deleted.
        let gone: Vec<&str> = u.deletions.iter().map(|d| d.id.as_str()).collect();
        assert_eq!(gone, ["r/c/2", "r/c/3"]);
        assert_eq!(previous, ["r/c/0", "r/c/1"]);
        // A tracked detection keeps its entity; the untracked one it replaces is deleted.
        let mut f = frame(2);
        f.detections[1].track = Some(crate::detections::Track {
            id: 12,
            confirmed: false,
            velocity_mps: [0.3, 0.0, 0.4],
            age_frames: 2,
            in_world: false,
        });
        let u = scene_update(&f, &classes, &mut previous);
        assert_eq!(u.entities[1].id, "r/c/track/12");
        assert_eq!(
            u.entities[1].texts[0].text,
            "pallet 0.90 4.04 m #12? 0.5 m/s"
        );
        let gone: Vec<&str> = u.deletions.iter().map(|d| d.id.as_str()).collect();
        assert_eq!(gone, ["r/c/1"]);
    }

    #[test]
    fn boxes_are_outlined_on_pixel_edges() {
        let a = image_annotations(&frame(1), &[]);
        let pts: Vec<(f64, f64)> = a.points[0].points.iter().map(|p| (p.x, p.y)).collect();
        assert_eq!(
            pts,
            [(10.0, 20.0), (30.0, 20.0), (30.0, 50.0), (10.0, 50.0)]
        );
        assert_eq!(a.texts[0].text, "class#0 0.90 3.05 m");
    }

    #[test]
    fn calibration_and_transform() {
        let k = Intrinsics {
            fx: 500.0,
            fy: 510.0,
            cx: 320.0,
            cy: 240.0,
        };
        let c = camera_calibration("r/c", 0, 640, 480, &k);
        assert_eq!(c.k, [500.0, 0.0, 320.0, 0.0, 510.0, 240.0, 0.0, 0.0, 1.0]);
        assert_eq!(c.p.len(), 12);
        let t = camera_transform(&frame(0), 0);
        assert_eq!(
            (t.parent_frame_id.as_str(), t.child_frame_id.as_str()),
            ("r", "r/c")
        );
        let v = t.translation.unwrap();
        assert_eq!((v.x, v.y, v.z), (0.0, 0.0, 0.0));
        assert!(robot_transform(&frame(0), 0).is_none());
        // The optical Z axis (forward) is the robot's X axis.
        let q = t.rotation.unwrap();
        let v = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            q.w, q.x, q.y, q.z,
        )) * nalgebra::Vector3::z();
        assert!((v - nalgebra::Vector3::x()).norm() < 1e-12);
        let v = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            q.w, q.x, q.y, q.z,
        )) * nalgebra::Vector3::y();
        assert!((v + nalgebra::Vector3::z()).norm() < 1e-12);
    }

    #[test]
    fn boxes_in_the_base_and_map_are_drawn_there_with_the_mounting_and_pose() {
        let mounting = crate::geometry::Mounting {
            translation_m: [0.2, 0.0, 1.5],
            rpy_deg: [0.0, 10.0, 0.0],
        };
        let base_from_camera = mounting.base_from_optical();
        let mut f = frame(1);
        let cam = f.detections[0].pose;
        f.detections[0].pose = cam.in_frame(&base_from_camera);
        f.frame = CoordinateFrame::Base;
        f.frame_id = "base_link".into();
        f.base_from_camera = Some(base_from_camera);
        let u = scene_update(&f, &[], &mut Vec::new());
        let e = &u.entities[0];
        // The view names the base after the robot (its camera transform's parent).
        assert_eq!((e.frame_id.as_str(), e.id.as_str()), ("r", "r/c/0"));
        let cube = &e.cubes[0];
        let p = cube.pose.as_ref().unwrap().position.as_ref().unwrap();
        let want = base_from_camera.apply(cam.center_m);
        assert!((p.x - want[0]).abs() < 1e-12 && (p.z - want[2]).abs() < 1e-12);
        // The cube's X is the box's length axis, its Y points down (-Z).
        let q = cube.pose.as_ref().unwrap().orientation.as_ref().unwrap();
        let rot = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            q.w, q.x, q.y, q.z,
        ));
        let x = rot * nalgebra::Vector3::x();
        let in_base = base_from_camera.rotate(cam.length_axis());
        let flat = nalgebra::Vector3::new(in_base[0], in_base[1], 0.0).normalize();
        assert!((x - flat).norm() < 1e-9, "{x:?} {flat:?}");
        assert!((rot * nalgebra::Vector3::y() + nalgebra::Vector3::z()).norm() < 1e-9);
        // The label floats above it along +Z.
        let l = e.texts[0].pose.as_ref().unwrap().position.as_ref().unwrap();
        assert!((l.z - (p.z + 0.15 / 2.0 + 0.1)).abs() < 1e-12);
        // The camera's transform is its mounting.
        let t = camera_transform(&f, 0);
        let v = t.translation.unwrap();
        assert_eq!((v.x, v.y, v.z), (0.2, 0.0, 1.5));
        // In the map: the map's id, and the robot's pose as a transform.
        f.frame = CoordinateFrame::Map;
        f.frame_id = "site".into();
        f.map_from_base = Some(Rigid::from_rpy([0.0, 0.0, 1.0], [4.0, 5.0, 0.0]));
        let u = scene_update(&f, &[], &mut Vec::new());
        assert_eq!(u.entities[0].frame_id, "site");
        let r = robot_transform(&f, 0).unwrap();
        assert_eq!(
            (r.parent_frame_id.as_str(), r.child_frame_id.as_str()),
            ("site", "r")
        );
        assert_eq!(r.translation.unwrap().x, 4.0);
    }

    #[test]
    fn times_beyond_u32_seconds_saturate() {
        let t = timestamp(u64::MAX);
        assert_eq!(t.sec(), u32::MAX);
    }
}
