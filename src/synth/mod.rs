//! Synthetic warehouse recordings with exact ground truth (`hdf3d synth`).
//!
//! - [`model`]: the LOCO classes and distractors built from boxes at real dimensions;
//! - [`scene`]: a warehouse aisle, what stands in it, and the camera path of a driving robot;
//! - [`render`]: the CPU renderer (boxes rasterised with a z-buffer: planar depth, instance ids,
//!   shaded colour);
//! - [`sensor`]: ideal, time-of-flight (Azure Kinect-like) and stereo (ZED2-like) depth models;
//! - [`frame`]: one image and its BOP ground truth;
//! - [`dataset`]: a whole data set written in the BOP layout;
//! - [`rng`]: the seeded random numbers that make the output a pure function of the seed.
//!
//! No I/O here but through [`crate::recording`]'s writer.

pub mod dataset;
pub mod frame;
pub mod model;
pub mod render;
pub mod rng;
pub mod scene;
pub mod sensor;

pub use dataset::{write_dataset, LabelPolicy, SynthConfig, SynthError, SynthSummary};
pub use frame::{FrameGenerator, InstanceGt};
pub use scene::{build_scene, LayoutParams, Scene};
pub use sensor::SensorKind;
