//! Zenoh at the edge of the daemon: the key space (every key expression is built in
//! [`keys`], nowhere else), session configuration ([`session`]: the embedded default peer,
//! a json5 config file for client / router mode, TLS and user-password authentication) and
//! every declaration a camera makes ([`camera`]: publisher, queryables, liveliness token).

pub mod camera;
pub mod keys;
pub mod session;

pub use camera::{CameraEndpoints, DeclareError, DetectionPublisher, JsonQueryable, Liveliness};
pub use keys::{CameraId, KeyError, Keys};
pub use session::{open, SessionError, SessionOptions};
