//! The fleet dashboard: a page served by the binary (`hdf3d dashboard`), its assets embedded
//! (`assets/`, plain HTML, CSS and JavaScript, no CDN, no build step). It owns the Zenoh side
//! (liveliness of every camera, every camera's detections, status polled once a second, config
//! get and change forwarded to the camera's queryable) and the HTTP side (axum): `/` and its
//! assets, `/events` (Server-Sent Events: the fleet snapshot at most [`DISPLAY_HZ`] times a
//! second, coalesced however many cameras publish), `GET /api/config/{robot}/{camera}` and
//! `POST` of a JSON change to it (the daemon's validation error comes back as 422).

pub mod fleet;

use std::convert::Infallible;
use std::future::Future;
use std::net::SocketAddr;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use axum::extract::{Path, State};
use axum::http::{header, StatusCode};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::Router;
use futures_util::StreamExt;
use tokio::sync::watch;

use crate::transport::client::{query, FrameSubscriber, LivelinessWatch, QueryError};
use crate::transport::{CameraId, Keys, ZenohError};
use fleet::Fleet;

/// Snapshots sent to the page at most this often.
pub const DISPLAY_HZ: f64 = 5.0;
/// How often every live camera's status is asked for.
pub const STATUS_EVERY: Duration = Duration::from_secs(1);
/// Status queries in flight at once.
pub const STATUS_CONCURRENCY: usize = 16;
/// How long a config or status query waits for the camera.
pub const QUERY_TIMEOUT: Duration = Duration::from_secs(2);
/// Largest config change accepted from the page, bytes.
pub const MAX_CHANGE_BYTES: usize = 64 * 1024;

const INDEX_HTML: &str = include_str!("assets/index.html");
const APP_JS: &str = include_str!("assets/app.js");
const STYLE_CSS: &str = include_str!("assets/style.css");

/// Why the dashboard could not run.
#[derive(Debug, thiserror::Error)]
pub enum DashboardError {
    #[error("dashboard: listening on {addr}: {reason}")]
    Bind { addr: String, reason: String },
    #[error("dashboard: {0}")]
    Zenoh(#[from] ZenohError),
    #[error("dashboard: serving HTTP: {0}")]
    Serve(String),
}

#[derive(Clone)]
struct AppState {
    session: zenoh::Session,
    keys: Keys,
    snapshots: watch::Receiver<Arc<str>>,
    stop: watch::Receiver<bool>,
}

fn lock(fleet: &Mutex<Fleet>) -> MutexGuard<'_, Fleet> {
    // The fleet stays usable even if a task panicked holding the lock.
    fleet.lock().unwrap_or_else(|p| p.into_inner())
}

/// A dashboard bound to its address, not yet serving.
pub struct Bound {
    listener: tokio::net::TcpListener,
    addr: SocketAddr,
}

/// Binds the dashboard's HTTP listener (port 0: any free port).
pub async fn bind(addr: SocketAddr) -> Result<Bound, DashboardError> {
    let listener = tokio::net::TcpListener::bind(addr)
        .await
        .map_err(|e| DashboardError::Bind {
            addr: addr.to_string(),
            reason: e.to_string(),
        })?;
    let addr = listener.local_addr().map_err(|e| DashboardError::Bind {
        addr: addr.to_string(),
        reason: e.to_string(),
    })?;
    Ok(Bound { listener, addr })
}

impl Bound {
    /// The address it listens on.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Serves the dashboard for the cameras under `keys` seen through `session` until
    /// `shutdown` completes.
    pub async fn serve(
        self,
        session: zenoh::Session,
        keys: Keys,
        shutdown: impl Future<Output = ()> + Send + 'static,
    ) -> Result<(), DashboardError> {
        let fleet = Arc::new(Mutex::new(Fleet::default()));
        let tokens = LivelinessWatch::declare(&session, &keys.all_liveliness()).await?;
        let frames = FrameSubscriber::declare(&session, &keys.all_detections()).await?;
        let (stop_tx, stop_rx) = watch::channel(false);
        let (snap_tx, snap_rx) = watch::channel::<Arc<str>>(Arc::from(lock(&fleet).snapshot()));

        let tasks = vec![
            tokio::spawn(watch_tokens(
                tokens,
                keys.clone(),
                Arc::clone(&fleet),
                stop_rx.clone(),
            )),
            tokio::spawn(watch_frames(
                frames,
                keys.clone(),
                Arc::clone(&fleet),
                stop_rx.clone(),
            )),
            tokio::spawn(poll_status(
                session.clone(),
                keys.clone(),
                Arc::clone(&fleet),
                stop_rx.clone(),
            )),
            tokio::spawn(publish_snapshots(
                Arc::clone(&fleet),
                snap_tx,
                stop_rx.clone(),
            )),
        ];

        let state = AppState {
            session,
            keys,
            snapshots: snap_rx,
            stop: stop_rx,
        };
        let app = Router::new()
            .route(
                "/",
                get(|| async { asset("text/html; charset=utf-8", INDEX_HTML) }),
            )
            .route(
                "/app.js",
                get(|| async { asset("text/javascript; charset=utf-8", APP_JS) }),
            )
            .route(
                "/style.css",
                get(|| async { asset("text/css; charset=utf-8", STYLE_CSS) }),
            )
            .route("/events", get(events))
            .route(
                "/api/config/{robot}/{camera}",
                get(get_config).post(set_config),
            )
            .layer(axum::extract::DefaultBodyLimit::max(MAX_CHANGE_BYTES))
            .with_state(state);
        tracing::info!("dashboard on http://{}", self.addr);
        let served = axum::serve(self.listener, app)
            .with_graceful_shutdown(async move {
                shutdown.await;
                // Ends the event streams and the Zenoh tasks, so the graceful shutdown ends.
                let _ = stop_tx.send(true);
            })
            .await
            .map_err(|e| DashboardError::Serve(e.to_string()));
        for t in tasks {
            let _ = t.await;
        }
        served
    }
}

fn asset(content_type: &'static str, body: &'static str) -> Response {
    (
        [
            (header::CONTENT_TYPE, content_type),
            (header::CACHE_CONTROL, "no-cache"),
        ],
        body,
    )
        .into_response()
}

async fn watch_tokens(
    tokens: LivelinessWatch,
    keys: Keys,
    fleet: Arc<Mutex<Fleet>>,
    mut stop: watch::Receiver<bool>,
) {
    loop {
        tokio::select! {
            _ = stop.changed() => break,
            t = tokens.recv() => {
                let Some((key, alive)) = t else { break };
                match keys.camera_of(&key) {
                    Some(id) => lock(&fleet).liveliness(&id, alive),
                    None => tracing::debug!(%key, "liveliness token of no camera"),
                }
            }
        }
    }
    let _ = tokens.undeclare().await;
}

async fn watch_frames(
    frames: FrameSubscriber,
    keys: Keys,
    fleet: Arc<Mutex<Fleet>>,
    mut stop: watch::Receiver<bool>,
) {
    let mut warned: Option<tokio::time::Instant> = None;
    loop {
        tokio::select! {
            _ = stop.changed() => break,
            s = frames.recv() => {
                let Some((key, payload)) = s else { break };
                let decoded = crate::wire::decode_frame(&payload);
                match (keys.camera_of(&key), decoded) {
                    (Some(id), Ok(f)) => {
                        tracing::trace!(%key, seq = f.seq, "frame");
                        lock(&fleet).frame(&id, &f);
                    }
                    (_, Err(e)) => {
                        let now = tokio::time::Instant::now();
                        if warned.is_none_or(|t| now - t >= Duration::from_secs(5)) {
                            warned = Some(now);
                            tracing::warn!(%key, "undecodable frame: {e}");
                        }
                    }
                    (None, Ok(_)) => {}
                }
            }
        }
    }
    let _ = frames.undeclare().await;
}

async fn poll_status(
    session: zenoh::Session,
    keys: Keys,
    fleet: Arc<Mutex<Fleet>>,
    mut stop: watch::Receiver<bool>,
) {
    let mut tick = tokio::time::interval(STATUS_EVERY);
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    loop {
        tokio::select! {
            _ = stop.changed() => break,
            _ = tick.tick() => {}
        }
        let alive = lock(&fleet).alive();
        let session = &session;
        let keys = &keys;
        let replies: Vec<(CameraId, Option<serde_json::Value>)> = futures_util::stream::iter(alive)
            .map(|id| async move {
                let key = keys.camera_keys(&id).status;
                let v = query(session, &key, None, QUERY_TIMEOUT)
                    .await
                    .ok()
                    .and_then(|t| serde_json::from_str(&t).ok());
                (id, v)
            })
            .buffer_unordered(STATUS_CONCURRENCY)
            .collect()
            .await;
        let mut f = lock(&fleet);
        for (id, v) in replies {
            if let Some(v) = v {
                f.status(&id, &v);
            }
        }
    }
}

async fn publish_snapshots(
    fleet: Arc<Mutex<Fleet>>,
    tx: watch::Sender<Arc<str>>,
    mut stop: watch::Receiver<bool>,
) {
    let mut tick = tokio::time::interval(Duration::from_secs_f64(1.0 / DISPLAY_HZ));
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let mut sent = 0u64;
    loop {
        tokio::select! {
            _ = stop.changed() => break,
            _ = tick.tick() => {}
        }
        let snapshot = {
            let f = lock(&fleet);
            if f.version() == sent {
                continue;
            }
            sent = f.version();
            f.snapshot()
        };
        tx.send_replace(Arc::from(snapshot));
    }
}

async fn events(State(state): State<AppState>) -> impl IntoResponse {
    let mut rx = state.snapshots.clone();
    rx.mark_changed();
    let stop = state.stop.clone();
    let stream = futures_util::stream::unfold((rx, stop), |(mut rx, mut stop)| async move {
        if *stop.borrow() {
            return None;
        }
        tokio::select! {
            _ = stop.changed() => None,
            changed = rx.changed() => {
                changed.ok()?;
                let data = Arc::clone(&rx.borrow_and_update());
                let event: Result<Event, Infallible> = Ok(Event::default().event("fleet").data(&*data));
                Some((event, (rx, stop)))
            }
        }
    });
    Sse::new(stream).keep_alive(KeepAlive::default())
}

fn camera(robot: &str, camera: &str) -> Result<CameraId, Response> {
    CameraId::new(robot, camera).map_err(|e| {
        (
            StatusCode::BAD_REQUEST,
            axum::Json(serde_json::json!({ "error": e.to_string() })),
        )
            .into_response()
    })
}

fn reply(result: Result<String, QueryError>) -> Response {
    let json = |code: StatusCode, v: serde_json::Value| (code, axum::Json(v)).into_response();
    match result {
        Ok(text) => match serde_json::from_str::<serde_json::Value>(&text) {
            Ok(v) => json(StatusCode::OK, v),
            Err(e) => json(
                StatusCode::BAD_GATEWAY,
                serde_json::json!({ "error": format!("the camera's reply is not JSON: {e}") }),
            ),
        },
        Err(QueryError::Refused { message, .. }) => json(
            StatusCode::UNPROCESSABLE_ENTITY,
            serde_json::json!({ "error": message }),
        ),
        Err(e @ QueryError::NoReply { .. }) => json(
            StatusCode::GATEWAY_TIMEOUT,
            serde_json::json!({ "error": e.to_string() }),
        ),
        Err(e) => json(
            StatusCode::BAD_GATEWAY,
            serde_json::json!({ "error": e.to_string() }),
        ),
    }
}

async fn get_config(
    State(state): State<AppState>,
    Path((robot, cam)): Path<(String, String)>,
) -> Response {
    let id = match camera(&robot, &cam) {
        Ok(id) => id,
        Err(r) => return r,
    };
    let key = state.keys.camera_keys(&id).config;
    reply(query(&state.session, &key, None, QUERY_TIMEOUT).await)
}

async fn set_config(
    State(state): State<AppState>,
    Path((robot, cam)): Path<(String, String)>,
    body: String,
) -> Response {
    let id = match camera(&robot, &cam) {
        Ok(id) => id,
        Err(r) => return r,
    };
    // Only a JSON object is a change; anything else is refused here, naming why.
    match serde_json::from_str::<serde_json::Value>(&body) {
        Ok(serde_json::Value::Object(_)) => {}
        _ => {
            return (
                StatusCode::BAD_REQUEST,
                axum::Json(serde_json::json!({
                    "error": "a change is a JSON object, e.g. {\"classes\": {\"pallet\": {\"resolution\": 10}}}"
                })),
            )
                .into_response()
        }
    }
    let key = state.keys.camera_keys(&id).config;
    tracing::info!(camera = %id, change = %body, "config change from the dashboard");
    reply(query(&state.session, &key, Some(body), QUERY_TIMEOUT).await)
}
