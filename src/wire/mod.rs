//! The wire format: protobuf messages generated from `proto/hdf3d/v1/*.proto` at build time, and
//! every conversion between the domain types of [`crate::detections`] (and the robot's pose of
//! [`crate::pose`]) and the wire types, with a typed [`WireError`] ([`PoseWireError`]) naming
//! the field that was missing or out of range.
//!
//! Protobuf stops here. Units on the wire: millimetres, milliradians, pixels and score in 1/10000,
//! within ranges chosen so one detection is at most [`MAX_DETECTION_BYTES`] on the wire.

use prost::Message;

use crate::detections::{Detection3D, DetectionFrame};
use crate::frame::CameraImage;
use crate::geometry::{
    Assumed, CoordinateFrame, Intrinsics, Pose3D, PoseMode, SurfacePoint, CAMERA_UP, FRAME_UP,
};
use crate::image::PixelBox;
use crate::pose::{PoseError, RobotPose};

/// Generated `hdf3d.v1` messages.
pub mod v1 {
    include!(concat!(env!("OUT_DIR"), "/hdf3d.v1.rs"));
}

/// Most bytes one detection takes inside a `DetectionFrame` (its tag, length and body), reached
/// by the largest values in range: tag 1 + length 1 + class 2+1 + score 2+1 + box 8+2 +
/// centre 9+2 + size 9+2 + yaw 2+1 + points 2+1 + flags 1+1.
pub const MAX_DETECTION_BYTES: usize = 48;
/// The same for a tracked detection: a track adds at most id 4+1 + velocity 6+2 + age 2+1.
pub const MAX_TRACKED_DETECTION_BYTES: usize = 64;
/// Largest track id: a four-byte varint.
pub const MAX_TRACK_ID: u32 = (1 << 28) - 1;
/// Largest |velocity| in cm/s: a two-byte zig-zag varint.
pub const MAX_VELOCITY_CMS: i32 = (1 << 13) - 1;
/// The saturation point of a track's age: a two-byte varint.
pub const MAX_TRACK_AGE: u32 = (1 << 14) - 1;
/// `flags` bit 5: the track is confirmed; bit 6: its velocity is in the world frame.
const CONFIRMED_BIT: u32 = 1 << 5;
const WORLD_BIT: u32 = 1 << 6;
/// Largest class id, pixel coordinate: two-byte varints.
pub const MAX_CLASS_ID: u32 = (1 << 14) - 1;
pub const MAX_PIXEL: usize = (1 << 14) - 1;
/// Largest |centre| coordinate in millimetres: a three-byte zig-zag varint.
pub const MAX_CENTER_MM: i64 = (1 << 20) - 1;
/// Largest size in millimetres: a three-byte varint.
pub const MAX_SIZE_MM: i64 = (1 << 21) - 1;
/// The saturation point of the point count: a two-byte varint.
pub const MAX_POINT_COUNT: u32 = (1 << 14) - 1;
/// Units of the frame's up vector per 1.0.
pub const UP_SCALE: f64 = 10_000.0;
/// `flags` bits 3-4: the pose mode.
const MODE_SHIFT: u32 = 3;

fn mode_bits(mode: PoseMode) -> u32 {
    match mode {
        PoseMode::Paper => 0,
        PoseMode::Oriented => 1,
        PoseMode::Amodal => 2,
    }
}
/// The yaw range in milliradians: `round(pi * 1000)`.
pub const MAX_YAW_MRAD: i32 = 3142;
/// Score units per 1.0.
pub const SCORE_SCALE: f32 = 10_000.0;

/// Why a message could not be converted or decoded. Each names the field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WireError {
    #[error("field {field}: not a finite number ({value})")]
    NonFinite { field: &'static str, value: f64 },
    #[error("field {field}: {value} is outside the wire range {min}..={max}")]
    OutOfRange {
        field: &'static str,
        value: f64,
        min: f64,
        max: f64,
    },
    #[error("field {field}: expected {expected} values, got {got}")]
    WrongLength {
        field: &'static str,
        expected: usize,
        got: usize,
    },
    #[error("field box_px: corners [{x1}, {y1}, {x2}, {y2}] are not an inclusive box (x1 <= x2, y1 <= y2)")]
    InvalidBox { x1: u32, y1: u32, x2: u32, y2: u32 },
    #[error("malformed DetectionFrame: {0}")]
    Decode(String),
}

fn finite(field: &'static str, value: f64) -> Result<f64, WireError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(WireError::NonFinite { field, value })
    }
}

fn in_range(field: &'static str, value: f64, min: f64, max: f64) -> Result<f64, WireError> {
    if (min..=max).contains(&value) {
        Ok(value)
    } else {
        Err(WireError::OutOfRange {
            field,
            value,
            min,
            max,
        })
    }
}

/// Metres to rounded millimetres, checked against `±max_mm` (or `0..=max_mm` when `unsigned`).
fn mm(field: &'static str, metres: f64, max_mm: i64, unsigned: bool) -> Result<i64, WireError> {
    let v = (finite(field, metres)? * 1000.0).round();
    let min = if unsigned { 0.0 } else { -(max_mm as f64) };
    // In range of i64 after the check, so the cast is exact.
    Ok(in_range(field, v, min, max_mm as f64)? as i64)
}

/// Wraps an angle into `[-pi, pi]`.
fn wrap_angle(rad: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    let mut a = rad % two_pi;
    if a > std::f64::consts::PI {
        a -= two_pi;
    } else if a < -std::f64::consts::PI {
        a += two_pi;
    }
    a
}

/// Converts one detection into `out`, reusing its buffers.
pub fn detection_to_wire(d: &Detection3D, out: &mut v1::Detection3D) -> Result<(), WireError> {
    if d.class_id > MAX_CLASS_ID {
        return Err(WireError::OutOfRange {
            field: "class_id",
            value: f64::from(d.class_id),
            min: 0.0,
            max: f64::from(MAX_CLASS_ID),
        });
    }
    let score = finite("score", f64::from(d.score))?;
    let score_e4 = in_range(
        "score",
        (score * f64::from(SCORE_SCALE)).round(),
        0.0,
        f64::from(SCORE_SCALE),
    )? as u32;
    let b = d.bbox;
    if b.x1 > b.x2 || b.y1 > b.y2 {
        return Err(WireError::InvalidBox {
            x1: b.x1.min(u32::MAX as usize) as u32,
            y1: b.y1.min(u32::MAX as usize) as u32,
            x2: b.x2.min(u32::MAX as usize) as u32,
            y2: b.y2.min(u32::MAX as usize) as u32,
        });
    }
    let max_px = b.x1.max(b.y1).max(b.x2).max(b.y2);
    if max_px > MAX_PIXEL {
        return Err(WireError::OutOfRange {
            field: "box_px",
            value: max_px as f64,
            min: 0.0,
            max: MAX_PIXEL as f64,
        });
    }
    let p = &d.pose;
    let mut center = [0i32; 3];
    for (c, &m) in center.iter_mut().zip(&p.center_m) {
        // Within ±2^20 after the check.
        *c = mm("center", m, MAX_CENTER_MM, false)? as i32;
    }
    let mut size = [0u32; 3];
    for (s, &m) in size.iter_mut().zip(&p.size_m) {
        // Within 0..2^21 after the check.
        *s = mm("size", m, MAX_SIZE_MM, true)? as u32;
    }
    // A yaw already within the wire's range is kept as it is, so that a decoded yaw of
    // +-3142 mrad (just beyond pi) encodes to itself, not to the other end (-+3141); any
    // other is wrapped into (-pi, pi] first.
    let yaw = finite("yaw", p.yaw_rad)?;
    let yaw = if yaw.abs() <= f64::from(MAX_YAW_MRAD) / 1000.0 {
        yaw
    } else {
        wrap_angle(yaw)
    };
    // |yaw| <= 3.142, so |round(yaw * 1000)| <= 3142.
    let yaw_mrad = ((yaw * 1000.0).round() as i32).clamp(-MAX_YAW_MRAD, MAX_YAW_MRAD);

    out.class_id = d.class_id;
    out.score_e4 = score_e4;
    out.box_px.clear();
    // Each is at most MAX_PIXEL, checked above.
    out.box_px
        .extend([b.x1, b.y1, b.x2, b.y2].iter().map(|&v| v as u32));
    out.center_mm.clear();
    out.center_mm.extend_from_slice(&center);
    out.size_mm.clear();
    out.size_mm.extend_from_slice(&size);
    out.yaw_mrad = yaw_mrad;
    out.point_count = u32::try_from(p.points)
        .unwrap_or(u32::MAX)
        .min(MAX_POINT_COUNT);
    let assumed = if p.mode == PoseMode::Amodal {
        p.assumed.bits()
    } else {
        0
    };
    out.flags = assumed | mode_bits(p.mode) << MODE_SHIFT;
    out.velocity_cms.clear();
    match &d.track {
        Some(t) => {
            if t.id == 0 || t.id > MAX_TRACK_ID {
                return Err(WireError::OutOfRange {
                    field: "track_id",
                    value: f64::from(t.id),
                    min: 1.0,
                    max: f64::from(MAX_TRACK_ID),
                });
            }
            for &v in &t.velocity_mps {
                let cms = (finite("velocity", v)? * 100.0).round();
                // Saturated: within +-8191 after the clamp.
                out.velocity_cms.push(
                    cms.clamp(-f64::from(MAX_VELOCITY_CMS), f64::from(MAX_VELOCITY_CMS)) as i32,
                );
            }
            out.track_id = t.id;
            out.track_age = t.age_frames.min(MAX_TRACK_AGE);
            out.flags |= if t.confirmed { CONFIRMED_BIT } else { 0 }
                | if t.in_world { WORLD_BIT } else { 0 };
        }
        None => {
            out.track_id = 0;
            out.track_age = 0;
        }
    }
    Ok(())
}

/// The frame's up vector on the wire: that of its first amodal box (all of a frame's amodal
/// boxes share the frame's floor), empty when it has none or is not in the camera frame (up is
/// then +Z).
fn up_to_wire(frame: &DetectionFrame, out: &mut Vec<i32>) -> Result<(), WireError> {
    out.clear();
    if frame.frame != CoordinateFrame::Camera {
        return Ok(());
    }
    if let Some(d) = frame
        .detections
        .iter()
        .find(|d| d.pose.mode == PoseMode::Amodal)
    {
        for &c in &d.pose.up {
            let v = in_range(
                "up",
                (finite("up", c)? * UP_SCALE).round(),
                -UP_SCALE,
                UP_SCALE,
            )?;
            // Within +-10000 after the check.
            out.push(v as i32);
        }
    }
    Ok(())
}

/// The up vector of a wire frame's amodal boxes.
fn up_from_wire(up_e4: &[i32]) -> Result<[f64; 3], WireError> {
    if up_e4.is_empty() {
        return Ok(CAMERA_UP);
    }
    let up = exactly::<3, i32>("up_e4", up_e4)?;
    let up = up.map(|v| f64::from(v) / UP_SCALE);
    let n = (up[0] * up[0] + up[1] * up[1] + up[2] * up[2]).sqrt();
    if !(0.99..=1.01).contains(&n) {
        return Err(WireError::OutOfRange {
            field: "up_e4",
            value: n,
            min: 0.99,
            max: 1.01,
        });
    }
    Ok(up.map(|c| c / n))
}

fn exactly<const N: usize, T: Copy + Default>(
    field: &'static str,
    values: &[T],
) -> Result<[T; N], WireError> {
    if values.len() != N {
        return Err(WireError::WrongLength {
            field,
            expected: N,
            got: values.len(),
        });
    }
    let mut out = [T::default(); N];
    out.copy_from_slice(values);
    Ok(out)
}

/// Converts a wire detection back into domain units (metres, radians, score in `[0, 1]`); an
/// amodal box's up is `up` (its frame's).
pub fn detection_from_wire(w: &v1::Detection3D, up: [f64; 3]) -> Result<Detection3D, WireError> {
    let [x1, y1, x2, y2] = exactly::<4, u32>("box_px", &w.box_px)?;
    if x1 > x2 || y1 > y2 {
        return Err(WireError::InvalidBox { x1, y1, x2, y2 });
    }
    let center = exactly::<3, i32>("center_mm", &w.center_mm)?;
    let size = exactly::<3, u32>("size_mm", &w.size_mm)?;
    if w.score_e4 > SCORE_SCALE as u32 {
        return Err(WireError::OutOfRange {
            field: "score_e4",
            value: f64::from(w.score_e4),
            min: 0.0,
            max: f64::from(SCORE_SCALE),
        });
    }
    // A range check, not `abs()`: `i32::MIN.abs()` overflows (a panic with overflow checks,
    // i32::MIN itself and so accepted without).
    if !(-MAX_YAW_MRAD..=MAX_YAW_MRAD).contains(&w.yaw_mrad) {
        return Err(WireError::OutOfRange {
            field: "yaw_mrad",
            value: f64::from(w.yaw_mrad),
            min: -f64::from(MAX_YAW_MRAD),
            max: f64::from(MAX_YAW_MRAD),
        });
    }
    if w.flags >= WORLD_BIT << 1 {
        return Err(WireError::OutOfRange {
            field: "flags",
            value: f64::from(w.flags),
            min: 0.0,
            max: f64::from((WORLD_BIT << 1) - 1),
        });
    }
    let track = match w.track_id {
        0 => None,
        id => {
            let v = exactly::<3, i32>("velocity_cms", &w.velocity_cms)?;
            if v.iter()
                .any(|c| !(-MAX_VELOCITY_CMS..=MAX_VELOCITY_CMS).contains(c))
            {
                return Err(WireError::OutOfRange {
                    field: "velocity_cms",
                    value: v.iter().map(|c| f64::from(*c).abs()).fold(0.0, f64::max),
                    min: -f64::from(MAX_VELOCITY_CMS),
                    max: f64::from(MAX_VELOCITY_CMS),
                });
            }
            if id > MAX_TRACK_ID {
                return Err(WireError::OutOfRange {
                    field: "track_id",
                    value: f64::from(id),
                    min: 1.0,
                    max: f64::from(MAX_TRACK_ID),
                });
            }
            Some(crate::detections::Track {
                id,
                confirmed: w.flags & CONFIRMED_BIT != 0,
                velocity_mps: v.map(|c| f64::from(c) / 100.0),
                age_frames: w.track_age.min(MAX_TRACK_AGE),
                in_world: w.flags & WORLD_BIT != 0,
            })
        }
    };
    let mode = match (w.flags >> MODE_SHIFT) & 3 {
        0 => PoseMode::Paper,
        1 => PoseMode::Oriented,
        2 => PoseMode::Amodal,
        _ => {
            return Err(WireError::OutOfRange {
                field: "flags (pose mode)",
                value: f64::from(w.flags >> MODE_SHIFT),
                min: 0.0,
                max: 2.0,
            })
        }
    };
    let amodal = mode == PoseMode::Amodal;
    Ok(Detection3D {
        class_id: w.class_id,
        score: w.score_e4 as f32 / SCORE_SCALE,
        bbox: PixelBox {
            x1: x1 as usize,
            y1: y1 as usize,
            x2: x2 as usize,
            y2: y2 as usize,
        },
        pose: Pose3D {
            center_m: center.map(|v| f64::from(v) / 1000.0),
            surface_m: center.map(|v| f64::from(v) / 1000.0),
            surface: SurfacePoint::Median,
            size_m: size.map(|v| f64::from(v) / 1000.0),
            yaw_rad: f64::from(w.yaw_mrad) / 1000.0,
            points: w.point_count as usize,
            up: if amodal { up } else { CAMERA_UP },
            assumed: if amodal {
                Assumed::from_bits(w.flags)
            } else {
                Assumed::default()
            },
            mode,
        },
        track,
    })
}

/// Reusable state for encoding frames: the wire message and the byte buffer are kept between
/// frames, so encoding does not allocate once warm.
#[derive(Debug, Default)]
pub struct FrameEncoder {
    msg: v1::DetectionFrame,
    buf: Vec<u8>,
    /// Detections that could not be put on the wire in the last call (skipped), with why.
    pub last_skipped: Vec<WireError>,
}

impl FrameEncoder {
    pub fn new() -> Self {
        Self::default()
    }

    /// Encodes `frame` and returns the bytes. A detection that cannot be represented is left out
    /// and its error recorded in [`FrameEncoder::last_skipped`]; the rest of the frame is sent.
    pub fn encode(&mut self, frame: &DetectionFrame) -> &[u8] {
        self.last_skipped.clear();
        let m = &mut self.msg;
        m.robot.clone_from(&frame.robot);
        m.camera.clone_from(&frame.camera);
        m.seq = frame.seq;
        m.capture_time_ns = frame.capture_time_ns;
        m.publish_time_ns = frame.publish_time_ns;
        m.class_names.clone_from(&frame.class_names);
        if let Err(e) = up_to_wire(frame, &mut m.up_e4) {
            // The amodal boxes cannot say which way is up: they are left out.
            m.up_e4.clear();
            self.last_skipped.push(e);
        }
        m.frame = frame_to_wire_enum(frame.frame) as i32;
        m.frame_id.clone_from(&frame.frame_id);
        let amodal_ok = !m.up_e4.is_empty() || frame.frame != CoordinateFrame::Camera;
        // Keep the detection structs (and their Vecs) around for the next frame.
        let mut used = 0;
        for d in &frame.detections {
            if d.pose.mode == PoseMode::Amodal && !amodal_ok {
                continue;
            }
            if m.detections.len() <= used {
                m.detections.push(v1::Detection3D::default());
            }
            match detection_to_wire(d, &mut m.detections[used]) {
                Ok(()) => used += 1,
                Err(e) => self.last_skipped.push(e),
            }
        }
        let spare = m.detections.split_off(used);
        self.buf.clear();
        // Encoding into a Vec cannot run out of room: it grows.
        let _ = m.encode(&mut self.buf);
        m.detections.extend(spare);
        &self.buf
    }

    /// The bytes of the last [`Self::encode`].
    pub fn last(&self) -> &[u8] {
        &self.buf
    }
}

/// Converts a frame to its wire message, failing on the first detection that cannot be
/// represented.
pub fn frame_to_wire(frame: &DetectionFrame) -> Result<v1::DetectionFrame, WireError> {
    let mut detections = Vec::with_capacity(frame.detections.len());
    for d in &frame.detections {
        let mut w = v1::Detection3D::default();
        detection_to_wire(d, &mut w)?;
        detections.push(w);
    }
    Ok(v1::DetectionFrame {
        robot: frame.robot.clone(),
        camera: frame.camera.clone(),
        seq: frame.seq,
        capture_time_ns: frame.capture_time_ns,
        publish_time_ns: frame.publish_time_ns,
        detections,
        class_names: frame.class_names.clone(),
        up_e4: {
            let mut up = Vec::new();
            up_to_wire(frame, &mut up)?;
            up
        },
        frame: frame_to_wire_enum(frame.frame) as i32,
        frame_id: frame.frame_id.clone(),
    })
}

fn frame_to_wire_enum(frame: CoordinateFrame) -> v1::Frame {
    match frame {
        CoordinateFrame::Camera => v1::Frame::Camera,
        CoordinateFrame::Base => v1::Frame::Base,
        CoordinateFrame::Map => v1::Frame::Map,
    }
}

fn frame_from_wire_enum(frame: i32) -> Result<CoordinateFrame, WireError> {
    match v1::Frame::try_from(frame) {
        Ok(v1::Frame::Camera) => Ok(CoordinateFrame::Camera),
        Ok(v1::Frame::Base) => Ok(CoordinateFrame::Base),
        Ok(v1::Frame::Map) => Ok(CoordinateFrame::Map),
        Err(_) => Err(WireError::OutOfRange {
            field: "frame",
            value: f64::from(frame),
            min: 0.0,
            max: 2.0,
        }),
    }
}

/// Converts a wire frame to domain units; the error names the first bad field.
pub fn frame_from_wire(w: &v1::DetectionFrame) -> Result<DetectionFrame, WireError> {
    let frame = frame_from_wire_enum(w.frame)?;
    let up = match frame {
        CoordinateFrame::Camera => up_from_wire(&w.up_e4)?,
        _ if !w.up_e4.is_empty() => {
            return Err(WireError::Decode(
                "field up_e4: only sent in the camera frame (up is +Z in the base and map)".into(),
            ))
        }
        _ => FRAME_UP,
    };
    let mut detections = w
        .detections
        .iter()
        .map(|d| detection_from_wire(d, up))
        .collect::<Result<Vec<_>, _>>()?;
    if frame != CoordinateFrame::Camera {
        // Every box of a Z-up frame is yawed about +Z, whatever made it.
        for d in &mut detections {
            d.pose.up = FRAME_UP;
        }
    }
    Ok(DetectionFrame {
        robot: w.robot.clone(),
        camera: w.camera.clone(),
        seq: w.seq,
        capture_time_ns: w.capture_time_ns,
        publish_time_ns: w.publish_time_ns,
        detections,
        class_names: w.class_names.clone(),
        frame,
        frame_id: w.frame_id.clone(),
        base_from_camera: None,
        map_from_base: None,
    })
}

/// Largest `RobotPose` message taken, bytes (a pose with frame ids is under 200).
pub const MAX_POSE_BYTES: usize = 4096;

/// Why a `RobotPose` message was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PoseWireError {
    #[error("RobotPose of {0} bytes: larger than {MAX_POSE_BYTES}")]
    TooLarge(usize),
    #[error("malformed RobotPose: {0}")]
    Decode(String),
    #[error("RobotPose field {0}")]
    Field(#[from] PoseError),
    #[error("RobotPose field {field}: expected {expected} values, got {got}")]
    WrongLength {
        field: &'static str,
        expected: usize,
        got: usize,
    },
}

/// Encodes a robot's pose (map and base frame ids as given) into `out` (cleared first).
pub fn encode_pose(pose: &RobotPose, frame_id: &str, child_frame_id: &str, out: &mut Vec<u8>) {
    let w = v1::RobotPose {
        stamp_ns: pose.stamp_ns,
        frame_id: frame_id.to_string(),
        child_frame_id: child_frame_id.to_string(),
        position_m: pose.position_m.to_vec(),
        orientation: pose.orientation.to_vec(),
    };
    out.clear();
    // Encoding into a Vec grows it as needed and cannot fail.
    let _ = w.encode(out);
}

/// Decodes and checks a `RobotPose` ([`RobotPose::new`]); the frame ids are not kept.
pub fn decode_pose(bytes: &[u8]) -> Result<RobotPose, PoseWireError> {
    if bytes.len() > MAX_POSE_BYTES {
        return Err(PoseWireError::TooLarge(bytes.len()));
    }
    let w = v1::RobotPose::decode(bytes).map_err(|e| PoseWireError::Decode(e.to_string()))?;
    let len = |field: &'static str, got: usize, expected: usize| {
        if got == expected {
            Ok(())
        } else {
            Err(PoseWireError::WrongLength {
                field,
                expected,
                got,
            })
        }
    };
    len("position_m", w.position_m.len(), 3)?;
    len("orientation", w.orientation.len(), 4)?;
    let p = [w.position_m[0], w.position_m[1], w.position_m[2]];
    let q = [
        w.orientation[0],
        w.orientation[1],
        w.orientation[2],
        w.orientation[3],
    ];
    Ok(RobotPose::new(w.stamp_ns, p, q)?)
}

/// Decodes the bytes of a `DetectionFrame` into domain units.
pub fn decode_frame(bytes: &[u8]) -> Result<DetectionFrame, WireError> {
    let w = v1::DetectionFrame::decode(bytes).map_err(|e| WireError::Decode(e.to_string()))?;
    frame_from_wire(&w)
}

/// Encodes a camera image into `out` (cleared first).
pub fn encode_image(img: &CameraImage, out: &mut Vec<u8>) {
    let k = img.intrinsics;
    let w = v1::CameraImage {
        robot: img.robot.clone(),
        camera: img.camera.clone(),
        seq: img.seq,
        capture_time_ns: img.capture_time_ns,
        width: u32::try_from(img.width).unwrap_or(u32::MAX),
        height: u32::try_from(img.height).unwrap_or(u32::MAX),
        jpeg: img.jpeg.clone(),
        fx: k.map_or(0.0, |k| k.fx as f32),
        fy: k.map_or(0.0, |k| k.fy as f32),
        cx: k.map_or(0.0, |k| k.cx as f32),
        cy: k.map_or(0.0, |k| k.cy as f32),
    };
    out.clear();
    // Encoding into a Vec grows it as needed and cannot fail.
    let _ = w.encode(out);
}

/// Decodes a `CameraImage`: sizes within `1..=MAX_PIXEL + 1`, a JPEG that starts like one,
/// intrinsics valid or all zero (none).
pub fn decode_image(bytes: &[u8]) -> Result<CameraImage, WireError> {
    let w = v1::CameraImage::decode(bytes).map_err(|e| WireError::Decode(e.to_string()))?;
    let side = |field: &'static str, v: u32| -> Result<usize, WireError> {
        in_range(field, f64::from(v), 1.0, (MAX_PIXEL + 1) as f64)?;
        Ok(v as usize)
    };
    let width = side("width", w.width)?;
    let height = side("height", w.height)?;
    if !w.jpeg.starts_with(&[0xFF, 0xD8]) {
        return Err(WireError::Decode("field jpeg: not a JPEG".into()));
    }
    let intrinsics = if [w.fx, w.fy, w.cx, w.cy] == [0.0; 4] {
        None
    } else {
        let k = Intrinsics {
            fx: f64::from(w.fx),
            fy: f64::from(w.fy),
            cx: f64::from(w.cx),
            cy: f64::from(w.cy),
        };
        k.validate(Some((width, height))).map_err(|e| {
            WireError::Decode(format!("field {}: {}: {}", e.field, e.value, e.reason))
        })?;
        Some(k)
    };
    Ok(CameraImage {
        robot: w.robot,
        camera: w.camera,
        seq: w.seq,
        capture_time_ns: w.capture_time_ns,
        width,
        height,
        jpeg: w.jpeg,
        intrinsics,
    })
}

/// Bytes one wire detection takes inside a `DetectionFrame` (field tag, length and body).
pub fn detection_wire_len(w: &v1::Detection3D) -> usize {
    prost::encoding::message::encoded_len(6, w)
}

#[cfg(test)]
mod tests;
