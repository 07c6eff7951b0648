//! One camera's Zenoh declarations, all made here: the detections publisher (protobuf,
//! congestion control `Drop`, express), the `config` and `status` queryables (JSON replies) and
//! the liveliness token. Queries wait in a bounded queue that never blocks the session. The
//! daemon sees them only through [`CameraEndpoints`], sends frames with
//! [`DetectionPublisher::put`] and answers queries with [`JsonQueryable::serve`].

use std::future::{Future, IntoFuture};
use std::sync::atomic::AtomicU64;
use std::sync::Arc;

use tokio::sync::watch;
use zenoh::bytes::Encoding;
use zenoh::liveliness::LivelinessToken;
use zenoh::qos::CongestionControl;
use zenoh::query::{Query, Queryable};
use zenoh::Wait;

use super::keys::{CameraId, Keys};
use super::queue;

/// A Zenoh declaration that failed, naming the camera and the key.
#[derive(Debug, thiserror::Error)]
#[error("camera {camera}: declaring {what} on {key}: {reason}")]
pub struct DeclareError {
    pub camera: String,
    pub what: &'static str,
    pub key: String,
    pub reason: String,
}

/// A Zenoh operation that failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("zenoh: {0}")]
pub struct ZenohError(pub String);

fn zenoh_err(e: impl std::fmt::Display) -> ZenohError {
    ZenohError(e.to_string())
}

/// A camera's detections publisher.
pub struct DetectionPublisher(zenoh::pubsub::Publisher<'static>);

impl DetectionPublisher {
    /// Publishes one encoded `DetectionFrame` (blocking the calling thread only until the
    /// sample is handed to Zenoh: congestion drops, it never waits for the network).
    pub fn put(&self, frame: &[u8]) -> Result<(), ZenohError> {
        self.0.put(frame.to_vec()).wait().map_err(zenoh_err)
    }

    pub async fn undeclare(self) -> Result<(), ZenohError> {
        self.0.undeclare().await.map_err(zenoh_err)
    }
}

/// A camera's image publisher (`<prefix>/<robot>/<camera>/image`): protobuf `CameraImage`s,
/// congestion control `Drop` at low priority, so images give way to detections.
pub struct ImagePublisher(zenoh::pubsub::Publisher<'static>);

impl ImagePublisher {
    /// Declares the image publisher of `camera`.
    pub async fn declare(
        session: &zenoh::Session,
        keys: &Keys,
        camera: &CameraId,
    ) -> Result<Self, DeclareError> {
        let key = keys.camera_keys(camera).image;
        declared(
            camera,
            "image publisher",
            &key,
            session
                .declare_publisher(key.clone())
                .encoding(Encoding::APPLICATION_PROTOBUF)
                .congestion_control(CongestionControl::Drop)
                .priority(zenoh::qos::Priority::DataLow)
                .into_future(),
        )
        .await
        .map(Self)
    }

    /// Publishes one encoded `CameraImage` (never waits for the network: congestion drops).
    pub fn put(&self, image: Vec<u8>) -> Result<(), ZenohError> {
        self.0.put(image).wait().map_err(zenoh_err)
    }

    pub async fn undeclare(self) -> Result<(), ZenohError> {
        self.0.undeclare().await.map_err(zenoh_err)
    }
}

/// How many queries one queryable holds while its answer is being made; past it the oldest is
/// dropped (its requester gets an empty, final reply at once) and counted.
pub const QUERY_QUEUE: usize = 64;

/// A queryable whose replies are JSON. Queries reach it through a bounded queue that never
/// blocks the session's receiving task (see [`super::queue`]).
pub struct JsonQueryable {
    queryable: Queryable<()>,
    queries: queue::Reader<Query>,
}

impl JsonQueryable {
    /// Answers queries until `stop` changes or the queryable closes: `answer(payload)` gives
    /// `Ok(json)` (a reply) or `Err(json)` (an error reply: both are JSON payloads for the
    /// client, not errors of this process). Returns the queryable for
    /// undeclaring.
    pub async fn serve(
        self,
        mut stop: watch::Receiver<bool>,
        mut answer: impl FnMut(Option<Vec<u8>>) -> Result<String, String>,
    ) -> Self {
        loop {
            tokio::select! {
                _ = stop.changed() => break,
                q = self.queries.recv() => {
                    let Some(query) = q else { break };
                    let payload = query.payload().map(|p| p.to_bytes().into_owned());
                    let result = match answer(payload) {
                        Ok(json) => query
                            .reply(query.key_expr().clone(), json)
                            .encoding(Encoding::APPLICATION_JSON)
                            .await,
                        Err(json) => query
                            .reply_err(json)
                            .encoding(Encoding::APPLICATION_JSON)
                            .await,
                    };
                    if let Err(e) = result {
                        tracing::warn!(key = %query.key_expr(), "replying to a query: {e}");
                    }
                }
            }
        }
        self
    }

    pub async fn undeclare(self) -> Result<(), ZenohError> {
        self.queryable.undeclare().await.map_err(zenoh_err)
    }

    async fn declare(
        session: &zenoh::Session,
        camera: &CameraId,
        what: &'static str,
        key: &str,
        dropped: &Arc<AtomicU64>,
    ) -> Result<Self, DeclareError> {
        let (writer, queries) = queue::bounded(QUERY_QUEUE, Arc::clone(dropped));
        let queryable = declared(
            camera,
            what,
            key,
            session
                .declare_queryable(key.to_string())
                .callback(move |q| writer.push(q))
                .into_future(),
        )
        .await?;
        Ok(Self { queryable, queries })
    }
}

/// Everything one camera declares.
pub struct CameraEndpoints {
    pub publisher: DetectionPublisher,
    pub config: JsonQueryable,
    pub status: JsonQueryable,
    pub token: Liveliness,
}

/// A camera's liveliness token, held while the camera runs.
pub struct Liveliness(LivelinessToken);

impl Liveliness {
    pub async fn undeclare(self) -> Result<(), ZenohError> {
        self.0.undeclare().await.map_err(zenoh_err)
    }
}

async fn declared<T, E: std::fmt::Display>(
    camera: &CameraId,
    what: &'static str,
    key: &str,
    fut: impl Future<Output = Result<T, E>>,
) -> Result<T, DeclareError> {
    fut.await.map_err(|e| DeclareError {
        camera: camera.to_string(),
        what,
        key: key.to_string(),
        reason: e.to_string(),
    })
}

impl CameraEndpoints {
    /// Declares the camera's publisher, queryables and liveliness token, in that order (the
    /// token last: once it is seen, the camera answers). Queries either queryable drops because
    /// more than [`QUERY_QUEUE`] were waiting are added to `queries_dropped`.
    pub async fn declare(
        session: &zenoh::Session,
        keys: &Keys,
        camera: &CameraId,
        queries_dropped: &Arc<AtomicU64>,
    ) -> Result<Self, DeclareError> {
        let k = keys.camera_keys(camera);
        let publisher = declared(
            camera,
            "publisher",
            &k.detections,
            session
                .declare_publisher(k.detections.clone())
                .encoding(Encoding::APPLICATION_PROTOBUF)
                .congestion_control(CongestionControl::Drop)
                .express(true)
                .into_future(),
        )
        .await?;
        let config = JsonQueryable::declare(
            session,
            camera,
            "config queryable",
            &k.config,
            queries_dropped,
        )
        .await?;
        let status = JsonQueryable::declare(
            session,
            camera,
            "status queryable",
            &k.status,
            queries_dropped,
        )
        .await?;
        let token = declared(
            camera,
            "liveliness token",
            &k.liveliness,
            session
                .liveliness()
                .declare_token(k.liveliness.clone())
                .into_future(),
        )
        .await?;
        Ok(Self {
            publisher: DetectionPublisher(publisher),
            config,
            status,
            token: Liveliness(token),
        })
    }
}
