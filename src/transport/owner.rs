//! One owner per camera: before a daemon starts a camera it asks the network whether the
//! camera's liveliness token (`<prefix>/<robot>/<camera>`) already exists. If it does, another
//! daemon runs that camera and this one refuses to start it ([`OwnerError::Taken`]) rather than
//! publish a second, interleaved stream on the same key and answer half of its config queries.
//!
//! The check sees what the session's network sees when it starts: two daemons starting within
//! the same fraction of a second, or on networks not yet connected, can both pass it. After a
//! crash the token goes as soon as the router or peer sees the connection close; if the machine
//! vanished without closing it (power loss), the token lasts until the zenoh lease expires
//! (10 s by default) and a restart within that time is refused.

use std::time::Duration;

/// How long a daemon waits for liveliness replies before it declares a camera's token.
pub const OWNER_QUERY_TIMEOUT: Duration = Duration::from_secs(1);

/// Why a camera may not be started here.
#[derive(Debug, thiserror::Error)]
pub enum OwnerError {
    #[error(
        "another daemon already runs camera {key} (its liveliness token exists on the network); \
         refusing to start a second one: stop the other daemon or give this camera another \
         robot/camera name"
    )]
    Taken { key: String },
    #[error("asking the network who runs camera {key}: {reason}")]
    Query { key: String, reason: String },
}

/// `Ok` when no liveliness token matches `key` within `timeout`; [`OwnerError::Taken`] when one
/// answers.
pub async fn ensure_unowned(
    session: &zenoh::Session,
    key: &str,
    timeout: Duration,
) -> Result<(), OwnerError> {
    let query_err = |e: zenoh::Error| OwnerError::Query {
        key: key.to_string(),
        reason: e.to_string(),
    };
    let replies = session
        .liveliness()
        .get(key)
        .timeout(timeout)
        .await
        .map_err(query_err)?;
    // The channel closes when every reply is in or the query times out; the outer timeout only
    // guards against a query that never finalises.
    let taken = tokio::time::timeout(timeout + Duration::from_secs(1), async {
        while let Ok(reply) = replies.recv_async().await {
            if reply.result().is_ok() {
                return true;
            }
        }
        false
    })
    .await
    .unwrap_or(false);
    if taken {
        Err(OwnerError::Taken {
            key: key.to_string(),
        })
    } else {
        Ok(())
    }
}
