//! Zenoh at the edge of the daemon: the key space (every key expression is built in
//! [`keys`], nowhere else) and session configuration ([`session`]: the embedded default peer,
//! a json5 config file for client / router mode, TLS and user-password authentication).

pub mod keys;
pub mod session;

pub use keys::{KeyError, Keys};
pub use session::{open, SessionError, SessionOptions};
