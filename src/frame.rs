//! One RGB-D camera frame as it moves through the pipeline, whatever its source (a recording, a
//! live camera): images, intrinsics, timing, and ground-truth boxes when the source has them;
//! and a camera's colour image as JPEG, as published for viewers ([`CameraImage`]).

use crate::geometry::floor::FloorPlane;
use crate::geometry::{Intrinsics, Rigid};
use crate::image::{DepthImage, PixelBox, RgbImage};

/// A ground-truth 2D box carried by a recorded frame (used by the `ground_truth` detector and by
/// evaluation).
#[derive(Debug, Clone, PartialEq)]
pub struct GroundTruthBox {
    /// Index of the instance in the image's ground-truth list (BOP `GTIDX`).
    pub gt_idx: usize,
    /// Class name (from `classes.json`).
    pub class_name: String,
    /// The instance's visible box (`bbox_visib`), clipped to the image.
    pub bbox: PixelBox,
}

/// One RGB-D frame.
#[derive(Debug, Clone, Default)]
pub struct CameraFrame {
    /// Sequence number from the source, counting from 0.
    pub seq: u64,
    /// Capture time, Unix nanoseconds.
    pub capture_time_ns: u64,
    pub rgb: RgbImage,
    /// Planar Z depth, registered to `rgb`, in the sensor's pixel type.
    pub depth: DepthImage,
    pub intrinsics: Option<Intrinsics>,
    /// The camera's optical frame id when the source names it (a ROS 2 `CameraInfo`'s
    /// `header.frame_id`); empty otherwise.
    pub frame_id: String,
    /// The floor (world `Z = 0`) in this camera's frame, when the source knows the camera's
    /// extrinsics (a recording's `cam_R_w2c` / `cam_t_w2c`).
    pub floor_from_extrinsics: Option<FloorPlane>,
    /// The camera's pose in the world (camera to world), when the source knows it (a
    /// recording's `cam_R_w2c` / `cam_t_w2c`): tracks are then kept in the world frame.
    pub world_from_camera: Option<Rigid>,
    /// Ground-truth boxes when the source has them.
    pub ground_truth: Option<Vec<GroundTruthBox>>,
}

/// A camera's colour image compressed as JPEG, as the daemon publishes it for viewers.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CameraImage {
    pub robot: String,
    pub camera: String,
    /// The frame's sequence number (its detections carry the same).
    pub seq: u64,
    /// Capture time, Unix nanoseconds.
    pub capture_time_ns: u64,
    pub width: usize,
    pub height: usize,
    /// Baseline JPEG, 8-bit RGB.
    pub jpeg: Vec<u8>,
    pub intrinsics: Option<Intrinsics>,
}
