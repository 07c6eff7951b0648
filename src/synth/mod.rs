//! Synthetic warehouse recordings with exact ground truth (`hdf3d synth`).
//!
//! - [`model`]: the LOCO classes and distractors built from boxes at real dimensions;
//! - [`scene`]: the scene families ([`Family`]); the `aisle` family: a warehouse aisle, what
//!   stands in it, and the camera path of a robot driving down it;
//! - [`staging`]: the `staging` family: an open staging / block-stacking hall with the size
//!   spread of every class, crossed by a robot on a turning path;
//! - [`render`]: the CPU renderer (boxes rasterised with a z-buffer: planar depth, instance ids,
//!   shaded colour);
//! - [`sensor`]: ideal, time-of-flight (Azure Kinect-like) and stereo (ZED2-like) depth models;
//! - [`frame`]: one image and its BOP ground truth;
//! - [`dataset`]: a whole data set written in the BOP layout;
//! - [`motion`]: moving objects (forklifts and pallet trucks driving) and image times, the
//!   ground truth for tracking;
//! - [`sight`]: lines of sight through a scene's boxes (where a mover is in view);
//! - [`randomise`]: domain randomisation for detector training data (scenes, camera, image);
//! - [`rng`]: the seeded random numbers that make the output a pure function of the seed.
//!
//! No I/O here but through [`crate::recording`]'s writers (BOP, and the YOLO layout).

pub mod dataset;
pub mod frame;
pub mod model;
pub mod motion;
pub mod randomise;
pub mod render;
pub mod rng;
pub mod scene;
pub mod sensor;
pub mod sight;
pub mod staging;

pub use dataset::{
    write_dataset, write_family_dataset, write_family_dataset_with, write_yolo_dataset,
    LabelPolicy, SynthConfig, SynthError, SynthSummary, YoloSplit,
};
pub use frame::{FrameGenerator, InstanceGt};
pub use motion::Motion;
pub use randomise::Randomisation;
pub use scene::{build_family_scene, build_scene, Family, LayoutParams, Scene};
pub use sensor::SensorKind;
