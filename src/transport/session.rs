//! Zenoh session configuration.
//!
//! Without a config file the session is the embedded default: a peer, multicast scouting off, the
//! daemon listening on `tcp/127.0.0.1:7447` (one machine needs no router) and clients connecting
//! to it. A zenoh json5 config file ([`SessionOptions::config_file`]) is the way to client or
//! router topologies, TLS and user-password authentication; `listen` / `connect` given here
//! override the file's endpoints.
//!
//! Connections to `connect` endpoints are retried in the background, so a daemon whose router is
//! down at start, or lost later, keeps running and reconnects (retry every 0.25 s growing to 2 s).

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

/// The daemon's default listening endpoint.
pub const DEFAULT_LISTEN: &str = "tcp/127.0.0.1:7447";

/// Why a session could not be configured or opened.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    #[error("zenoh config file {path}: {reason}")]
    ConfigFile { path: String, reason: String },
    #[error("zenoh config key {key}: {reason}")]
    ConfigKey { key: String, reason: String },
    #[error("opening the zenoh session: {0}")]
    Open(String),
}

/// How to set up a session.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SessionOptions {
    /// A zenoh json5 config file (mode, endpoints, TLS, authentication). Without one, the
    /// embedded default peer is used.
    #[serde(default)]
    pub config_file: Option<PathBuf>,
    /// Endpoints to listen on; `None` keeps the file's, or the role's default without a file.
    #[serde(default)]
    pub listen: Option<Vec<String>>,
    /// Endpoints to connect to (routers or peers); `None` keeps the file's, or the role's
    /// default without a file.
    #[serde(default)]
    pub connect: Option<Vec<String>>,
}

/// Which side of the system opens the session: it picks the endpoints used without a file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// The daemon: listens on [`DEFAULT_LISTEN`].
    Daemon,
    /// A client (`watch`, `config`, `status`): connects to [`DEFAULT_LISTEN`], listens nowhere.
    Client,
}

fn insert(config: &mut zenoh::Config, key: &str, json5: &str) -> Result<(), SessionError> {
    config
        .insert_json5(key, json5)
        .map_err(|e| SessionError::ConfigKey {
            key: key.to_string(),
            reason: e.to_string(),
        })
}

fn json_list(endpoints: &[String]) -> String {
    // A list of strings always serialises.
    serde_json::to_string(endpoints).unwrap_or_else(|_| "[]".to_string())
}

impl SessionOptions {
    /// The zenoh config these options describe for `role`.
    pub fn to_zenoh_config(&self, role: Role) -> Result<zenoh::Config, SessionError> {
        let mut config = match &self.config_file {
            Some(path) => zenoh::Config::from_file(path).map_err(|e| SessionError::ConfigFile {
                path: path.display().to_string(),
                reason: e.to_string(),
            })?,
            None => {
                let mut c = zenoh::Config::default();
                insert(&mut c, "mode", "\"peer\"")?;
                insert(&mut c, "scouting/multicast/enabled", "false")?;
                insert(
                    &mut c,
                    "connect/retry",
                    "{ period_init_ms: 250, period_max_ms: 2000, period_increase_factor: 2 }",
                )?;
                let (listen, connect): (&[&str], &[&str]) = match role {
                    Role::Daemon => (&[DEFAULT_LISTEN], &[]),
                    Role::Client => (&[], &[DEFAULT_LISTEN]),
                };
                let owned = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
                if self.listen.is_none() {
                    insert(&mut c, "listen/endpoints", &json_list(&owned(listen)))?;
                }
                if self.connect.is_none() {
                    insert(&mut c, "connect/endpoints", &json_list(&owned(connect)))?;
                }
                c
            }
        };
        if let Some(listen) = &self.listen {
            insert(&mut config, "listen/endpoints", &json_list(listen))?;
        }
        if let Some(connect) = &self.connect {
            insert(&mut config, "connect/endpoints", &json_list(connect))?;
        }
        Ok(config)
    }
}

/// Opens a session for `role` with these options.
pub async fn open(options: &SessionOptions, role: Role) -> Result<zenoh::Session, SessionError> {
    let config = options.to_zenoh_config(role)?;
    zenoh::open(config)
        .await
        .map_err(|e| SessionError::Open(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_daemon_config_is_a_loopback_peer_without_multicast() {
        let c = SessionOptions::default()
            .to_zenoh_config(Role::Daemon)
            .unwrap();
        assert_eq!(c.get_json("mode").unwrap(), "\"peer\"");
        assert_eq!(c.get_json("scouting/multicast/enabled").unwrap(), "false");
        assert!(c
            .get_json("listen/endpoints")
            .unwrap()
            .contains("tcp/127.0.0.1:7447"));
        let c = SessionOptions::default()
            .to_zenoh_config(Role::Client)
            .unwrap();
        assert!(c
            .get_json("connect/endpoints")
            .unwrap()
            .contains("tcp/127.0.0.1:7447"));
    }

    #[test]
    fn a_config_file_is_read_and_endpoints_override_it() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("z.json5");
        std::fs::write(
            &path,
            r#"{ mode: "client", connect: { endpoints: ["tcp/127.0.0.1:9"] }, scouting: { multicast: { enabled: false } } }"#,
        )
        .unwrap();
        let opts = SessionOptions {
            config_file: Some(path.clone()),
            listen: None,
            connect: Some(vec!["tcp/127.0.0.1:17000".into()]),
        };
        let c = opts.to_zenoh_config(Role::Daemon).unwrap();
        assert_eq!(c.get_json("mode").unwrap(), "\"client\"");
        assert!(c.get_json("connect/endpoints").unwrap().contains("17000"));
        std::fs::write(&path, "{ mode: ").unwrap();
        let e = opts.to_zenoh_config(Role::Daemon).unwrap_err();
        assert!(e.to_string().contains("z.json5"), "{e}");
    }
}
