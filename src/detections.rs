//! The pipeline's output in domain units: one 3D detection (2D box, class, score and the 3D box
//! from the filter and pose) and one processed frame of them. Plain data: the wire format and its
//! quantisation live in [`crate::wire`].

use crate::geometry::Pose3D;
use crate::image::PixelBox;

/// One object found in a frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Detection3D {
    /// Index into the frame's class table (the detector's class names).
    pub class_id: u32,
    /// Detector confidence in `[0, 1]`.
    pub score: f32,
    /// The 2D box, inclusive pixels.
    pub bbox: PixelBox,
    /// The 3D box in the camera frame (metres, radians).
    pub pose: Pose3D,
}

/// Every object found in one processed camera frame.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DetectionFrame {
    pub robot: String,
    pub camera: String,
    /// The source's frame sequence number.
    pub seq: u64,
    /// When the frame entered the pipeline, Unix nanoseconds.
    pub capture_time_ns: u64,
    /// When the frame was published, Unix nanoseconds.
    pub publish_time_ns: u64,
    pub detections: Vec<Detection3D>,
    /// Class names indexed by class id; empty when the frame does not carry the table.
    pub class_names: Vec<String>,
}
