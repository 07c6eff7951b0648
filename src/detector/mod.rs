//! 2D object detection: the [`Detector`] trait the pipeline calls and its implementations (the
//! detections it returns and the LOCO class table are plain data in [`crate::detections`]).
//!
//! Implementations live in submodules. The trait takes a whole [`CameraFrame`] so that a
//! `ground_truth` detector can read the boxes a recording carries.
//!
//! - [`yolo`]: YOLO11 / YOLOv8 detect and segment models on ONNX Runtime, built from the pure
//!   stages [`letterbox`], [`postprocess`] (decode, thresholds, NMS) and [`mask`];
//! - [`runtime`]: loading the ONNX Runtime library, execution providers, threads;
//! - [`names`]: class names from model metadata.

pub mod letterbox;
pub(crate) mod mask;
pub(crate) mod names;
pub mod postprocess;
pub mod runtime;
pub mod yolo;

pub mod ground_truth;

use crate::frame::CameraFrame;

pub use crate::detections::{BoxMask, Detection2D, LOCO_CLASSES};

/// Why a detector failed on a frame or could not be created.
#[derive(Debug, thiserror::Error)]
pub enum DetectorError {
    #[error("frame has no RGB image of the expected size ({0})")]
    BadInput(String),
    #[error("frame carries no ground truth, so the ground_truth detector has nothing to return")]
    NoGroundTruth,
    #[error("unknown class {0:?}: not in the detector's class table")]
    UnknownClass(String),
    #[error("ONNX Runtime: {0}")]
    Runtime(String),
    #[error("model {path}: {reason}")]
    Model { path: String, reason: String },
    #[error(transparent)]
    Library(#[from] runtime::RuntimeError),
    #[error("detector config: {0}")]
    Config(String),
}

/// A 2D detector. One instance per inference thread: `detect` takes `&mut self`.
pub trait Detector: Send {
    /// A short description for status reports (model file, or `ground_truth`).
    fn name(&self) -> &str;
    /// Class names indexed by class id.
    fn class_names(&self) -> &[String];
    /// Detects objects in `frame`, replacing the contents of `out`, highest score first.
    fn detect(
        &mut self,
        frame: &CameraFrame,
        out: &mut Vec<Detection2D>,
    ) -> Result<(), DetectorError>;
}
