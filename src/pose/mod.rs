//! The frames a camera's detections are tracked and published in: the robot's pose in the map
//! ([`RobotPose`], base -> map, checked), the small bounded buffer of the latest poses that
//! picks (or interpolates) the one at a frame's capture time with a staleness limit
//! ([`PoseBuffer`]), and a frame's transforms ([`FrameTransforms`]: camera -> base from the
//! mounting, base -> map from the pose or camera -> map from a recording's extrinsics) with
//! which its camera-frame detections are expressed in the output frame ([`express`]).
//!
//! A robot's pose may also come from its transform tree ([`tf`]: ROS 2 `/tf`, `map -> odom ->
//! base_link` composed).
//!
//! Pure: no I/O, no threads (the daemon shares a buffer between a robot's pose subscription
//! and its cameras behind a mutex).

pub mod tf;

use std::collections::VecDeque;

use nalgebra::{Quaternion, UnitQuaternion};

use crate::detections::DetectionFrame;
use crate::geometry::{CoordinateFrame, Rigid, MAX_QUATERNION_NORM, MIN_QUATERNION_NORM};

/// Largest |coordinate| of a robot's position in the map, metres (a site 2000 km across is a
/// mistake, not a warehouse).
pub const MAX_POSITION_M: f64 = 1e6;

/// Poses a [`PoseBuffer`] holds (2 s of odometry at 32 Hz, 0.6 s at 100 Hz).
pub const POSE_BUFFER_LEN: usize = 64;

/// Why a pose was refused; each names the field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PoseError {
    #[error("{field}: not a finite number ({value})")]
    NonFinite { field: &'static str, value: f64 },
    #[error("{field}: {value} m is beyond +-{MAX_POSITION_M} m")]
    Position { field: &'static str, value: f64 },
    #[error(
        "orientation: not a unit quaternion (norm {norm}, expected within \
         [{MIN_QUATERNION_NORM}, {MAX_QUATERNION_NORM}])"
    )]
    Quaternion { norm: f64 },
    #[error("stamp: a pose needs a stamp (0 given)")]
    NoStamp,
}

/// The robot's base in the map at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotPose {
    /// When the robot was there, Unix nanoseconds (the clock of the frames' capture times).
    pub stamp_ns: u64,
    /// The base's origin in the map, metres.
    pub position_m: [f64; 3],
    /// The base's orientation in the map, unit quaternion `[x, y, z, w]` (normalised).
    pub orientation: [f64; 4],
}

impl RobotPose {
    /// A checked pose: a non-zero stamp, finite values, position within [`MAX_POSITION_M`],
    /// a quaternion of norm within [[`MIN_QUATERNION_NORM`], [`MAX_QUATERNION_NORM`]]
    /// (normalised here).
    pub fn new(
        stamp_ns: u64,
        position_m: [f64; 3],
        orientation: [f64; 4],
    ) -> Result<Self, PoseError> {
        if stamp_ns == 0 {
            return Err(PoseError::NoStamp);
        }
        for (field, v) in ["position.x", "position.y", "position.z"]
            .into_iter()
            .zip(position_m)
        {
            if !v.is_finite() {
                return Err(PoseError::NonFinite { field, value: v });
            }
            if v.abs() > MAX_POSITION_M {
                return Err(PoseError::Position { field, value: v });
            }
        }
        for (field, v) in [
            "orientation.x",
            "orientation.y",
            "orientation.z",
            "orientation.w",
        ]
        .into_iter()
        .zip(orientation)
        {
            if !v.is_finite() {
                return Err(PoseError::NonFinite { field, value: v });
            }
        }
        let norm = orientation.iter().map(|v| v * v).sum::<f64>().sqrt();
        if !(MIN_QUATERNION_NORM..=MAX_QUATERNION_NORM).contains(&norm) {
            return Err(PoseError::Quaternion { norm });
        }
        Ok(Self {
            stamp_ns,
            position_m,
            orientation: orientation.map(|v| v / norm),
        })
    }

    /// The transform base -> map.
    pub fn map_from_base(&self) -> Rigid {
        // Checked (unit, finite) at construction.
        Rigid::from_quaternion(self.orientation, self.position_m).unwrap_or(Rigid::IDENTITY)
    }

    fn unit_quaternion(&self) -> UnitQuaternion<f64> {
        let [x, y, z, w] = self.orientation;
        UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z))
    }

    /// The pose a share `s` in [0, 1] of the way from `self` to `next` (position linear,
    /// orientation spherical).
    fn interpolate(&self, next: &RobotPose, s: f64, stamp_ns: u64) -> RobotPose {
        let (a, b) = (self.unit_quaternion(), next.unit_quaternion());
        // Opposite quaternions are the same rotation: slerp within a half turn.
        let q = a.try_slerp(&b, s, 1e-9).unwrap_or(a);
        let mut position_m = [0.0; 3];
        for (i, p) in position_m.iter_mut().enumerate() {
            *p = self.position_m[i] + s * (next.position_m[i] - self.position_m[i]);
        }
        let q = q.into_inner();
        let orientation = if q.w < 0.0 {
            [-q.i, -q.j, -q.k, -q.w]
        } else {
            [q.i, q.j, q.k, q.w]
        };
        RobotPose {
            stamp_ns,
            position_m,
            orientation,
        }
    }
}

/// The latest [`POSE_BUFFER_LEN`] poses of one robot, in stamp order, and the staleness limit:
/// [`PoseBuffer::at`] interpolates between the two poses around a time when they are at most
/// twice the limit apart, else takes the nearest one within the limit, else says none.
#[derive(Debug, Clone)]
pub struct PoseBuffer {
    poses: VecDeque<RobotPose>,
    max_age_ns: u64,
}

impl PoseBuffer {
    /// An empty buffer; a pose farther than `max_age_ns` from a frame's time is stale.
    pub fn new(max_age_ns: u64) -> Self {
        Self {
            poses: VecDeque::with_capacity(POSE_BUFFER_LEN),
            max_age_ns,
        }
    }

    /// Poses held.
    pub fn len(&self) -> usize {
        self.poses.len()
    }

    pub fn is_empty(&self) -> bool {
        self.poses.is_empty()
    }

    /// Adds a pose in stamp order (one with a stamp already held replaces it). When full, the
    /// oldest goes; a pose older than every one of a full buffer is not taken (false).
    pub fn push(&mut self, pose: RobotPose) -> bool {
        let i = self.poses.partition_point(|p| p.stamp_ns < pose.stamp_ns);
        if let Some(same) = self
            .poses
            .get_mut(i)
            .filter(|p| p.stamp_ns == pose.stamp_ns)
        {
            *same = pose;
            return true;
        }
        if self.poses.len() >= POSE_BUFFER_LEN {
            if i == 0 {
                return false;
            }
            self.poses.pop_front();
            self.poses.insert(i - 1, pose);
        } else {
            self.poses.insert(i, pose);
        }
        true
    }

    /// The robot's pose at `time_ns`, `None` when no pose is near enough (stale or absent).
    pub fn at(&self, time_ns: u64) -> Option<RobotPose> {
        let i = self.poses.partition_point(|p| p.stamp_ns < time_ns);
        let after = self.poses.get(i);
        let before = i.checked_sub(1).and_then(|j| self.poses.get(j));
        if let (Some(a), Some(b)) = (before, after) {
            let gap = b.stamp_ns - a.stamp_ns;
            if gap > 0 && gap <= self.max_age_ns.saturating_mul(2) {
                let s = (time_ns - a.stamp_ns) as f64 / gap as f64;
                return Some(a.interpolate(b, s, time_ns));
            }
        }
        [before, after]
            .into_iter()
            .flatten()
            .min_by_key(|p| p.stamp_ns.abs_diff(time_ns))
            .filter(|p| p.stamp_ns.abs_diff(time_ns) <= self.max_age_ns)
            .copied()
    }
}

/// The transforms of one frame: camera -> base (the mounting) always, camera -> map when the
/// robot's pose or the recording's extrinsics are known.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameTransforms {
    pub base_from_camera: Rigid,
    pub map_from_camera: Option<Rigid>,
}

impl FrameTransforms {
    /// From the mounting and, when known, the camera's pose in the map from the source (a
    /// recording's extrinsics: they win) or the robot's pose.
    pub fn new(
        base_from_camera: Rigid,
        map_from_camera: Option<Rigid>,
        map_from_base: Option<Rigid>,
    ) -> Self {
        Self {
            base_from_camera,
            map_from_camera: map_from_camera
                .or_else(|| map_from_base.map(|m| m.compose(&base_from_camera))),
        }
    }

    /// The base in the map, when the map is known.
    pub fn map_from_base(&self) -> Option<Rigid> {
        self.map_from_camera
            .map(|m| m.compose(&self.base_from_camera.inverse()))
    }

    /// Where to track: the map when known (true), else the base.
    pub fn tracking(&self) -> (Rigid, bool) {
        match self.map_from_camera {
            Some(m) => (m, true),
            None => (self.base_from_camera, false),
        }
    }

    /// The frame detections go out in when `wanted` is asked for (the map without a pose is
    /// the base: never a frame the transforms do not know), and its transform from the camera.
    pub fn output(&self, wanted: CoordinateFrame) -> (CoordinateFrame, Rigid) {
        match (wanted, self.map_from_camera) {
            (CoordinateFrame::Camera, _) => (CoordinateFrame::Camera, Rigid::IDENTITY),
            (CoordinateFrame::Map, Some(m)) => (CoordinateFrame::Map, m),
            (CoordinateFrame::Base | CoordinateFrame::Map, _) => {
                (CoordinateFrame::Base, self.base_from_camera)
            }
        }
    }
}

/// Expresses a frame's camera-frame detections in `frame` through `frame_from_camera` (poses
/// by [`crate::geometry::Pose3D::in_frame`] unless the frame is the camera's), and turns each
/// track's velocity from the tracking frame (`tracking_from_camera`) to the axes of `frame`.
/// Sets [`DetectionFrame::frame`].
pub fn express(
    out: &mut DetectionFrame,
    frame: CoordinateFrame,
    frame_from_camera: &Rigid,
    tracking_from_camera: &Rigid,
) {
    for d in &mut out.detections {
        if frame != CoordinateFrame::Camera {
            d.pose = d.pose.in_frame(frame_from_camera);
        }
        if let Some(t) = &mut d.track {
            let in_camera = tracking_from_camera.unrotate(t.velocity_mps);
            t.velocity_mps = frame_from_camera.rotate(in_camera);
        }
    }
    out.frame = frame;
}

#[cfg(test)]
mod tests;
