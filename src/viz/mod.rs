//! What a person sees: the Foxglove view of a camera. Owns the mapping of 3D detections, the
//! colour image and the camera model onto Foxglove's message schemas ([`scene`]), the channels a
//! camera logs them on, the same for the live WebSocket server and for MCAP files
//! ([`channels`]), the live server ([`server`]: the official `foxglove` SDK, subprotocol
//! `foxglove.sdk.v1`) and JPEG encoding with a size cap ([`jpeg`]); and 2D detections drawn
//! into a still image ([`draw`]: `hdf3d detect --draw`).
//!
//! Per camera `ROBOT/CAMERA` the topics are `/ROBOT/CAMERA/boxes` (`foxglove.SceneUpdate`),
//! `/ROBOT/CAMERA/image` (`foxglove.CompressedImage`), `/ROBOT/CAMERA/annotations`
//! (`foxglove.ImageAnnotations`), `/ROBOT/CAMERA/calibration` (`foxglove.CameraCalibration`),
//! and `/tf` (`foxglove.FrameTransform`, the camera's optical frame `ROBOT/CAMERA` in the
//! robot's frame `ROBOT`).

pub mod channels;
pub mod draw;
pub mod jpeg;
pub mod scene;
pub mod server;

pub use channels::{CameraChannels, Topics};
pub use scene::{class_color, CLASS_PALETTE};
pub use server::{LiveServer, ServerError};
