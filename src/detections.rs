//! Detections in domain units, plain data: the 2D detections a detector gives the perception
//! core ([`Detection2D`]), the 3D detections the core makes of them ([`Detection3D`]) and one
//! processed frame of them with the frame its poses are in, and the class table of the LOCO classes. The wire format and its
//! quantisation live in the `wire` module.

pub use crate::geometry::CoordinateFrame;
use crate::geometry::{Pose3D, Rigid};
use crate::image::PixelBox;

/// The LOCO classes in the order the paper's models use (class id = index).
pub const LOCO_CLASSES: [&str; 5] = [
    "forklift",
    "pallet",
    "pallet_truck",
    "small_load_carrier",
    "stillage",
];

/// A mask of one detection's box: `bbox.area()` bytes, row-major within the box, non-zero =
/// object.
#[derive(Debug, Clone, PartialEq)]
pub struct BoxMask {
    pub data: Vec<u8>,
}

/// One 2D detection in original-image pixels.
#[derive(Debug, Clone, PartialEq)]
pub struct Detection2D {
    /// Index into the detector's class names.
    pub class_id: u32,
    pub score: f32,
    /// Box corners `[x1, y1, x2, y2]` in original-image pixels, as the model gives them.
    pub box_xyxy: [f32; 4],
    /// The box as inclusive pixels clipped to the image: the filter's region of interest.
    pub bbox: PixelBox,
    /// Instance mask within `bbox`, for segmentation models.
    pub mask: Option<BoxMask>,
}

impl Detection2D {
    /// A ground-truth box as a detection: score 1, corners the box's inclusive pixels.
    pub fn ground_truth(class_id: u32, bbox: PixelBox, mask: Option<BoxMask>) -> Self {
        Self {
            class_id,
            score: 1.0,
            box_xyxy: [
                bbox.x1 as f32,
                bbox.y1 as f32,
                bbox.x2 as f32,
                bbox.y2 as f32,
            ],
            bbox,
            mask,
        }
    }
}

/// One object found in a frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Detection3D {
    /// Index into the frame's class table (the detector's class names).
    pub class_id: u32,
    /// Detector confidence in `[0, 1]`.
    pub score: f32,
    /// The 2D box, inclusive pixels.
    pub bbox: PixelBox,
    /// The 3D box (metres, radians) in its frame's [`DetectionFrame::frame`] (the camera's
    /// out of the perception core).
    pub pose: Pose3D,
    /// Its track, when the camera tracks (`tracking`).
    pub track: Option<Track>,
}

/// A detection's track.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Track {
    /// Unique within the camera's run, from 1, never reused.
    pub id: u32,
    /// Confirmed (seen often enough), else tentative.
    pub confirmed: bool,
    /// The centre's velocity, m/s, along the axes of the detection's frame
    /// ([`DetectionFrame::frame`]): over the ground when `in_world`, else relative to the
    /// robot's base.
    pub velocity_mps: [f64; 3],
    /// Frames since the track began (1 on its first).
    pub age_frames: u32,
    /// Tracked in the map (world) frame (the robot's pose or the recording's extrinsics were
    /// known), not in the robot's base frame.
    pub in_world: bool,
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
    /// The frame the detections' poses and velocities are in: the camera's output frame, or
    /// the base when it asked for the map and no pose was known.
    pub frame: CoordinateFrame,
    /// That frame's id (a ROS 2 `frame_id`); empty when not known.
    pub frame_id: String,
    /// The camera's mounting this frame used (camera optical frame -> base), for viewers; not
    /// on the wire.
    pub base_from_camera: Option<Rigid>,
    /// The robot's pose this frame used (base -> map), for viewers; not on the wire.
    pub map_from_base: Option<Rigid>,
}
