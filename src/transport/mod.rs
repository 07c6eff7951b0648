//! Zenoh at the edge of the daemon: the key space (every key expression is built in
//! [`keys`], nowhere else), session configuration ([`session`]: the embedded default peer,
//! a json5 config file for client / router mode, TLS and user-password authentication), every
//! declaration a camera makes ([`camera`]: publisher, queryables, liveliness token) and one
//! owner per camera ([`owner`]: a camera whose liveliness token exists is not started twice),
//! the clients' query and subscriber ([`client`]), and the bounded, never-blocking queue between
//! Zenoh's receiving task and our readers ([`queue`]), and the ROS 2 graph as rmw_zenoh speaks
//! it ([`ros2`]: node and endpoint tokens, topic keys, sample attachments).

pub mod camera;
pub mod client;
pub mod keys;
pub mod owner;
pub mod queue;
pub mod ros2;
pub mod session;

pub use camera::{
    CameraEndpoints, DeclareError, DetectionPublisher, ImagePublisher, JsonQueryable, Liveliness,
    ZenohError,
};
pub use keys::{CameraId, KeyError, Keys};
pub use session::{open, SessionError, SessionOptions};
