//! The clients' side of the key space (`hdf3d watch`, `config`, `status`, `record`,
//! `dashboard`, dashboards embedding the library): one query with its reply, a subscriber to
//! detection frames (or images), and a watch on cameras' liveliness tokens. Like every Zenoh
//! declaration, they are made here.

use std::sync::atomic::AtomicU64;
use std::sync::Arc;
use std::time::Duration;

use zenoh::handlers::FifoChannelHandler;
use zenoh::pubsub::Subscriber;
use zenoh::sample::{Sample, SampleKind};

use super::camera::ZenohError;
use super::queue;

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

/// How many received frames a [`FrameSubscriber`] holds for its reader (at 100 cameras x 10 Hz,
/// about a quarter of a second); past it the oldest is dropped and counted.
pub const FRAME_QUEUE: usize = 256;

/// A subscriber to encoded detection frames. It never blocks the session's receiving task: a
/// reader slower than the frames loses the oldest unread ones (latest wins, [`Self::dropped`]
/// counts them; see [`super::queue`]).
pub struct FrameSubscriber {
    subscriber: Subscriber<()>,
    queue: queue::Reader<(String, Vec<u8>)>,
}

impl FrameSubscriber {
    /// Subscribes to `keyexpr` (one camera's detections, or a wildcard such as
    /// `Keys::all_detections`).
    pub async fn declare(session: &zenoh::Session, keyexpr: &str) -> Result<Self, ZenohError> {
        let (writer, queue) = queue::bounded(FRAME_QUEUE, Arc::new(AtomicU64::new(0)));
        let subscriber = session
            .declare_subscriber(keyexpr.to_string())
            .callback(move |s: Sample| {
                writer.push((
                    s.key_expr().to_string(),
                    s.payload().to_bytes().into_owned(),
                ));
            })
            .await
            .map_err(|e| ZenohError(format!("subscribing to {keyexpr}: {e}")))?;
        Ok(Self { subscriber, queue })
    }

    /// The oldest unread sample's key and payload; `None` once the subscriber is closed and
    /// everything received has been read.
    pub async fn recv(&self) -> Option<(String, Vec<u8>)> {
        self.queue.recv().await
    }

    /// Frames dropped so far because the reader fell more than [`FRAME_QUEUE`] behind.
    pub fn dropped(&self) -> u64 {
        self.queue.dropped()
    }

    pub async fn undeclare(self) -> Result<(), ZenohError> {
        self.subscriber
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

/// Largest sample a [`PayloadSubscriber`] hands on, bytes; larger ones are counted and dropped
/// before anything is decoded.
pub const MAX_SMALL_PAYLOAD: usize = 64 * 1024;

/// A subscriber to small messages (a robot's poses) that hands each sample's payload to a
/// callback on Zenoh's receiving task: the callback must be quick and never block.
pub struct PayloadSubscriber {
    subscriber: Subscriber<()>,
}

impl PayloadSubscriber {
    /// Subscribes to `keyexpr`; `on_payload` gets every payload of at most
    /// [`MAX_SMALL_PAYLOAD`] bytes, `on_oversized` the size of every larger one.
    pub async fn declare(
        session: &zenoh::Session,
        keyexpr: &str,
        on_payload: impl Fn(&[u8]) + Send + Sync + 'static,
        on_oversized: impl Fn(usize) + Send + Sync + 'static,
    ) -> Result<Self, ZenohError> {
        let subscriber = session
            .declare_subscriber(keyexpr.to_string())
            .callback(move |s: Sample| {
                let len = s.payload().len();
                if len > MAX_SMALL_PAYLOAD {
                    on_oversized(len);
                } else {
                    on_payload(&s.payload().to_bytes());
                }
            })
            .await
            .map_err(|e| ZenohError(format!("subscribing to {keyexpr}: {e}")))?;
        Ok(Self { subscriber })
    }

    pub async fn undeclare(self) -> Result<(), ZenohError> {
        self.subscriber
            .undeclare()
            .await
            .map_err(|e| ZenohError(e.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::transport::session::{open, Role, SessionOptions};
    use zenoh::qos::CongestionControl;
    use zenoh::Wait;

    async fn within<T>(what: &str, f: impl std::future::Future<Output = T>) -> T {
        tokio::time::timeout(Duration::from_secs(15), f)
            .await
            .unwrap_or_else(|_| panic!("timed out: {what}"))
    }

    /// A reader that does not keep up loses the oldest frames, counted, and never stalls the
    /// session: a query from the same session is answered while thousands of frames wait.
    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn a_slow_reader_drops_the_oldest_frames_and_queries_still_answer() {
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        let endpoint = format!("tcp/127.0.0.1:{port}");
        let daemon = open(
            &SessionOptions {
                config_file: None,
                listen: Some(vec![endpoint.clone()]),
                connect: Some(vec![]),
            },
            Role::Daemon,
        )
        .await
        .unwrap();
        let client = open(
            &SessionOptions {
                config_file: None,
                listen: None,
                connect: Some(vec![endpoint]),
            },
            Role::Client,
        )
        .await
        .unwrap();
        let _queryable = daemon
            .declare_queryable("t/status")
            .callback(|q| {
                let _ = q.reply(q.key_expr().clone(), "pong").wait();
            })
            .await
            .unwrap();
        let publisher = daemon
            .declare_publisher("t/frames")
            .congestion_control(CongestionControl::Block)
            .await
            .unwrap();
        let sub = FrameSubscriber::declare(&client, "t/frames").await.unwrap();
        // Until the subscription has reached the publisher's side.
        within("the first frame", async {
            loop {
                publisher.put("warm-up").await.unwrap();
                let got = tokio::time::timeout(Duration::from_millis(100), sub.recv()).await;
                if let Ok(Some((_, p))) = got {
                    assert_eq!(p, b"warm-up");
                    break;
                }
            }
        })
        .await;
        while tokio::time::timeout(Duration::from_millis(200), sub.recv())
            .await
            .is_ok()
        {}
        let dropped_before = sub.dropped();
        let total = 4 * FRAME_QUEUE;
        for i in 0..total {
            publisher.put(i.to_string()).await.unwrap();
        }
        let reply = query(&client, "t/status", None, Duration::from_secs(5)).await;
        assert_eq!(reply.unwrap(), "pong");
        within("every frame received or dropped", async {
            while sub.dropped() - dropped_before < (total - FRAME_QUEUE) as u64 {
                tokio::time::sleep(Duration::from_millis(10)).await;
            }
        })
        .await;
        // The newest FRAME_QUEUE frames, in order.
        for i in total - FRAME_QUEUE..total {
            let (key, payload) = within("a queued frame", sub.recv()).await.unwrap();
            assert_eq!(key, "t/frames");
            assert_eq!(String::from_utf8(payload).unwrap(), i.to_string());
        }
        assert_eq!(sub.dropped() - dropped_before, (total - FRAME_QUEUE) as u64);
        sub.undeclare().await.unwrap();
        client.close().await.unwrap();
        daemon.close().await.unwrap();
    }
}
