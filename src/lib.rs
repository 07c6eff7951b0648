//! hdf3d: 3D detection of logistics objects from RGB-D frames with a 2D detector and the
//! Cumulative Histogram Depth Filter (HDF), published over Zenoh.
//!
//! # Layout
//! Algorithms (pure, no I/O, no transport):
//! - [`image`]: depth (metres) and RGB images, inclusive pixel boxes.
//! - [`hdf`]: the depth filter, paper mode, and its per-class parameters.
//! - [`geometry`]: intrinsics, back-projection, the paper and oriented 3D pose.
//! - [`num`]: numbers in messages (extreme magnitudes in scientific notation).
//!
//! Data:
//! - [`frame`]: one RGB-D frame as it moves through the pipeline.
//! - [`recording`]: BOP-layout recordings (read and write).
//! - [`eval`]: the paper's metrics, `eval` and `sweep`.
//! - [`synth`]: synthetic warehouse scenes with exact ground truth.
//! - [`detector`]: the 2D detector trait and its implementations (ONNX YOLO, ground truth).
//! - [`source`]: the frame source trait, the recorded-frame source, rosbag2 MCAP replay and
//!   the live ROS 2 camera source.
//! - [`ros2`]: ROS 2 messages in CDR, type hashes and rmw_zenoh names (no ROS needed).
//! - [`detections`]: the pipeline output (3D detections) in domain units.
//! - [`tracking`]: tracks of 3D detections: ids, states, velocities (Kalman + Kuhn-Munkres).
//! - [`pose`]: the robot's pose in the map (bounded buffer, staleness), a frame's transforms
//!   (mounting, pose) and its detections expressed in the output frame.
//!
//! Edge (the only modules that know tokio, Zenoh, protobuf or the network):
//! - [`wire`]: protobuf messages and their conversion from domain types.
//! - [`transport`]: Zenoh key expressions, sessions, publishers and queryables.
//! - [`daemon`]: config, per-camera pipelines, the service's `run`.
//! - [`viz`]: the Foxglove view (schemas, live WebSocket server, the channels MCAP files share).
//! - [`dashboard`]: the fleet dashboard served to a browser.
//! - [`cli`]: the `hdf3d` subcommands.
//!
//! Dependencies point inward: edge -> data -> algorithms, never the other way.

pub mod cli;
pub mod daemon;
pub mod dashboard;
pub mod detections;
pub mod detector;
pub mod eval;
pub mod frame;
pub mod geometry;
pub mod hdf;
pub mod image;
pub mod num;
pub mod perception;
pub mod pose;
pub mod recording;
pub mod ros2;
pub mod source;
pub mod synth;
pub mod tracking;
pub mod transport;
pub mod viz;
pub mod wire;
