//! The clients' side of the key space (`hdf3d watch`, `config`, `status`, `record`,
//! `dashboard`, dashboards embedding the library): one query with its reply, a subscriber to
//! detection frames (or images), and a watch on cameras' liveliness tokens. Like every Zenoh
//! declaration, they are made here.

use std::time::Duration;

use zenoh::handlers::FifoChannelHandler;
use zenoh::pubsub::Subscriber;
use zenoh::sample::{Sample, SampleKind};

use super::camera::ZenohError;

/// Why a query got no usable reply.
#[derive(Debug, thiserror::Error)]
pub enum QueryError {
    #[error("query {key}: {reason}")]
    Send { key: String, reason: String },
    #[error("no reply from {key} within {timeout_s} s: is the daemon running and reachable?")]
    NoReply { key: String, timeout_s: f64 },
    /// The queryable answered with an error: its message (the `error` of its JSON reply).
    #[error("{key} refused: {message}")]
    Refused { key: String, message: String },
}

/// Sends one query (with an optional payload) and returns the first reply's payload as text;
/// an error reply is [`QueryError::Refused`] with its message. `timeout` bounds the wait.
pub async fn query(
    session: &zenoh::Session,
    key: &str,
    payload: Option<String>,
    timeout: Duration,
) -> Result<String, QueryError> {
    let mut get = session.get(key).timeout(timeout);
    if let Some(p) = payload {
        get = get.payload(p);
    }
    let replies = get.await.map_err(|e| QueryError::Send {
        key: key.to_string(),
        reason: e.to_string(),
    })?;
    let reply = tokio::time::timeout(
        timeout.saturating_add(Duration::from_secs(1)),
        replies.recv_async(),
    )
    .await
    .ok()
    .and_then(Result::ok)
    .ok_or_else(|| QueryError::NoReply {
        key: key.to_string(),
        timeout_s: timeout.as_secs_f64(),
    })?;
    match reply.result() {
        Ok(sample) => Ok(String::from_utf8_lossy(&sample.payload().to_bytes()).into_owned()),
        Err(err) => {
            let text = String::from_utf8_lossy(&err.payload().to_bytes()).into_owned();
            let message = serde_json::from_str::<serde_json::Value>(&text)
                .ok()
                .and_then(|v| v.get("error").and_then(|e| e.as_str()).map(str::to_string))
                .unwrap_or(text);
            Err(QueryError::Refused {
                key: key.to_string(),
                message,
            })
        }
    }
}

/// A subscriber to encoded detection frames.
pub struct FrameSubscriber(Subscriber<FifoChannelHandler<Sample>>);

impl FrameSubscriber {
    /// Subscribes to `keyexpr` (one camera's detections, or a wildcard such as
    /// `Keys::all_detections`).
    pub async fn declare(session: &zenoh::Session, keyexpr: &str) -> Result<Self, ZenohError> {
        session
            .declare_subscriber(keyexpr.to_string())
            .await
            .map(Self)
            .map_err(|e| ZenohError(format!("subscribing to {keyexpr}: {e}")))
    }

    /// The next sample's key and payload; `None` once the subscriber is closed.
    pub async fn recv(&self) -> Option<(String, Vec<u8>)> {
        let s = self.0.recv_async().await.ok()?;
        Some((
            s.key_expr().to_string(),
            s.payload().to_bytes().into_owned(),
        ))
    }

    pub async fn undeclare(self) -> Result<(), ZenohError> {
        self.0
            .undeclare()
            .await
            .map_err(|e| ZenohError(e.to_string()))
    }
}

/// A watch on liveliness tokens: every token that exists when it is declared, then each one that
/// appears or goes.
pub struct LivelinessWatch(Subscriber<FifoChannelHandler<Sample>>);

impl LivelinessWatch {
    /// Watches the tokens matching `keyexpr` (e.g. `Keys::all_liveliness`), existing ones first.
    pub async fn declare(session: &zenoh::Session, keyexpr: &str) -> Result<Self, ZenohError> {
        session
            .liveliness()
            .declare_subscriber(keyexpr.to_string())
            .history(true)
            .await
            .map(Self)
            .map_err(|e| ZenohError(format!("watching liveliness on {keyexpr}: {e}")))
    }

    /// The next change: the token's key and whether it is alive; `None` once closed.
    pub async fn recv(&self) -> Option<(String, bool)> {
        let s = self.0.recv_async().await.ok()?;
        Some((s.key_expr().to_string(), s.kind() == SampleKind::Put))
    }

    pub async fn undeclare(self) -> Result<(), ZenohError> {
        self.0
            .undeclare()
            .await
            .map_err(|e| ZenohError(e.to_string()))
    }
}
