//! The edge daemon: typed config ([`config`]), per-camera pipelines with latest-wins frame slots
//! and named inference threads ([`pipeline`]), status ([`stats`]), remote config with
//! persistence ([`state`]) and the service lifecycle ([`run`]).
//!
//! Per camera it publishes `DetectionFrame`s on `<prefix>/<robot>/<camera>/detections`, answers
//! `.../config` and `.../status` queries, and holds the liveliness token `<prefix>/<robot>/<camera>`
//! while the camera runs; a camera whose token already exists on the network is not started
//! ([`crate::transport::owner`]). With `foxglove.listen` configured it serves the live Foxglove
//! view of every camera, and with `images.publish` it publishes JPEGs of the colour images on
//! `.../image`, both from a `view` thread per camera ([`view`]). On shutdown it finishes the frame in flight, undeclares everything and
//! closes the session.

pub mod config;
pub(crate) mod pipeline;
pub(crate) mod slot;
pub mod state;
pub(crate) mod stats;
pub(crate) mod view;

use std::future::Future;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use serde_json::json;
use tokio::sync::watch;

pub use config::{
    CameraConfig, ConfigError, DaemonConfig, FoxgloveConfig, ImagesConfig, Settings, SourceConfig,
};

use crate::detector::ground_truth::GroundTruthDetector;
use crate::detector::yolo::{YoloConfig, YoloDetector};
use crate::detector::{Detector, DetectorError};
use crate::perception::Compiled;
use crate::source::recorded::RecordedSource;
use crate::source::{FrameSource, SourceError};
use crate::transport::session::Role;
use crate::transport::{
    self, CameraEndpoints, CameraId, DeclareError, DetectionPublisher, ImagePublisher,
    JsonQueryable, Keys, Liveliness,
};
use pipeline::{CameraShared, FrameSink, PipelineParts, SinkError};
use state::StateFile;
use stats::CameraStats;

/// Why the daemon could not start (or had to stop).
#[derive(Debug, thiserror::Error)]
pub enum DaemonError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    State(#[from] state::StateError),
    #[error("camera {camera}: {reason}")]
    Camera { camera: String, reason: String },
    #[error(transparent)]
    Session(#[from] transport::SessionError),
    #[error(transparent)]
    Declare(#[from] DeclareError),
    #[error(transparent)]
    Owner(#[from] transport::owner::OwnerError),
    #[error("thread: {0}")]
    Thread(String),
    #[error(transparent)]
    Foxglove(#[from] crate::viz::ServerError),
}

/// Creates a camera's detector: `ground_truth` (class table: LOCO, then the source's other
/// classes) or a YOLO `.onnx` model with Ultralytics' default thresholds, at `input_size` when
/// its input is dynamic (640 without one); its ONNX Runtime session is created here and then
/// owned by the camera's inference thread.
pub fn make_detector(
    spec: &str,
    source_classes: Option<Vec<String>>,
    input_size: Option<config::InputSize>,
    thresholds: Option<&config::YoloThresholds>,
    onnxruntime_library: Option<&std::path::Path>,
) -> Result<Box<dyn Detector>, DetectorError> {
    if spec == "ground_truth" {
        let names = GroundTruthDetector::class_table(source_classes.unwrap_or_default());
        return Ok(Box::new(GroundTruthDetector::new(names)));
    }
    let mut config = YoloConfig::new(spec);
    config.input_size = input_size.map(config::InputSize::width_height);
    if let Some(t) = thresholds {
        config.confidence = t.confidence;
        config.class_confidence = t.class_confidence.clone();
        config.iou = t.iou;
        config.class_aware_nms = t.class_aware_nms;
        config.max_detections = t.max_detections;
    }
    config.runtime.library = onnxruntime_library.map(std::path::Path::to_path_buf);
    Ok(Box::new(YoloDetector::new(&config)?))
}

/// Builds a camera's frame source from its config.
pub fn make_source(config: &SourceConfig) -> Result<Box<dyn FrameSource>, SourceError> {
    match config {
        SourceConfig::Recorded {
            dataset,
            split,
            scene,
            rate_hz,
            looping,
        } => Ok(Box::new(RecordedSource::open(
            dataset, split, *scene, *rate_hz, *looping,
        )?)),
    }
}

/// Runs the daemon until `shutdown` completes (or every camera's source has ended), with the
/// sources its config describes.
pub async fn run(
    config: DaemonConfig,
    shutdown: impl Future<Output = ()>,
) -> Result<(), DaemonError> {
    config.validate()?;
    let mut sources = Vec::with_capacity(config.cameras.len());
    for cam in &config.cameras {
        sources.push(make_source(&cam.source).map_err(|e| DaemonError::Camera {
            camera: format!("{}/{}", cam.robot, cam.camera),
            reason: e.to_string(),
        })?);
    }
    run_with_sources(config, sources, shutdown).await
}

/// A camera checked and ready to start: shared state, source, detector, compiled settings.
type Prepared = (
    Arc<CameraShared>,
    Box<dyn FrameSource>,
    Box<dyn Detector>,
    Compiled,
);

/// The frame loop's sink in the daemon: the camera's Zenoh publisher.
impl FrameSink for DetectionPublisher {
    fn send(&mut self, frame: &[u8]) -> Result<(), SinkError> {
        self.put(frame).map_err(|e| SinkError(e.to_string()))
    }
}

struct Camera {
    shared: Arc<CameraShared>,
    threads: pipeline::CameraThreads<DetectionPublisher>,
    token: Option<Liveliness>,
    servers: Vec<tokio::task::JoinHandle<JsonQueryable>>,
    view: Option<std::thread::JoinHandle<Option<ImagePublisher>>>,
}

/// What the cameras' view threads feed: the live Foxglove server, Zenoh images.
struct Viewers<'a> {
    foxglove: Option<&'a crate::viz::LiveServer>,
    images: &'a ImagesConfig,
}

/// Runs the daemon with the given frame sources, one per configured camera in order (the way
/// to plug in live cameras, and what tests use). The config's `source` entries are not read.
pub async fn run_with_sources(
    config: DaemonConfig,
    sources: Vec<Box<dyn FrameSource>>,
    shutdown: impl Future<Output = ()>,
) -> Result<(), DaemonError> {
    config.validate()?;
    if sources.len() != config.cameras.len() {
        return Err(DaemonError::Thread(format!(
            "{} sources for {} cameras",
            sources.len(),
            config.cameras.len()
        )));
    }
    // The key prefix was validated with the config.
    let keys = Keys::new(&config.prefix).map_err(|e| ConfigError::Invalid {
        key: "prefix".into(),
        reason: e.to_string(),
    })?;
    let state = Arc::new(StateFile::load(&config.state_file)?);

    // Everything that can be refused is checked before the network is touched.
    let mut prepared = Vec::new();
    for (cam, source) in config.cameras.iter().zip(sources) {
        let id = CameraId::new(&cam.robot, &cam.camera).map_err(|e| ConfigError::Invalid {
            key: "cameras".into(),
            reason: e.to_string(),
        })?;
        let camera_err = |reason: String| DaemonError::Camera {
            camera: id.to_string(),
            reason,
        };
        let detector = make_detector(
            &cam.detector,
            source.class_names(),
            cam.detector_input_size,
            cam.yolo.as_ref(),
            config.onnxruntime_library.as_deref(),
        )
        .map_err(|e| camera_err(e.to_string()))?;
        let classes = detector.class_names().to_vec();
        let compiled = match state.get(&cam.robot, &cam.camera) {
            Some(s) => Compiled::new(s, &classes)
                .map_err(|e| camera_err(format!("state file {}: {e}", state.path().display())))?,
            None => Compiled::new(cam.settings.clone(), &classes)
                .map_err(|e| camera_err(format!("settings.{}: {}", e.field, e.reason)))?,
        };
        let shared = Arc::new(CameraShared {
            id,
            model: detector.name().to_string(),
            source: source.describe(),
            classes,
            frames_in: AtomicU64::new(0),
            frames_dropped: AtomicU64::new(0),
            queries_dropped: Arc::default(),
            finished: AtomicBool::new(false),
            stats: Mutex::new(CameraStats::default()),
        });
        prepared.push((shared, source, detector, compiled));
    }

    let session = transport::open(&config.zenoh, Role::Daemon).await?;
    tracing::info!(zid = %session.zid(), cameras = prepared.len(), "daemon session open");
    let foxglove = match &config.foxglove {
        Some(f) => match crate::viz::LiveServer::start(f.addr()?, "hdf3d").await {
            Ok(server) => {
                tracing::info!(
                    "foxglove live view on ws://{} (open it in the Foxglove app)",
                    server.addr()
                );
                Some(server)
            }
            Err(e) => {
                let _ = session.close().await;
                return Err(e.into());
            }
        },
        None => None,
    };
    let viewers = Viewers {
        foxglove: foxglove.as_ref(),
        images: &config.images,
    };
    let stop = Arc::new(AtomicBool::new(false));
    let (stop_tx, stop_rx) = watch::channel(false);
    let (done_tx, mut done_rx) = tokio::sync::mpsc::unbounded_channel();
    let mut cameras: Vec<Camera> = Vec::new();

    let started = start_cameras(
        &session,
        &keys,
        &state,
        prepared,
        &stop,
        &stop_rx,
        &done_tx,
        &viewers,
        &mut cameras,
    )
    .await;
    if let Err(e) = started {
        stop_all(&session, cameras, &stop, &stop_tx).await;
        if let Some(f) = foxglove {
            f.stop().await;
        }
        return Err(e);
    }
    drop(done_tx);

    tokio::pin!(shutdown);
    let mut running = cameras.len();
    while running > 0 {
        tokio::select! {
            _ = &mut shutdown => {
                tracing::info!("shutting down");
                break;
            }
            done = done_rx.recv() => match done {
                Some(i) => {
                    running -= 1;
                    if let Some(token) = cameras.get_mut(i).and_then(|c| c.token.take()) {
                        if let Err(e) = token.undeclare().await {
                            tracing::warn!("undeclaring liveliness token: {e}");
                        }
                    }
                }
                None => break,
            }
        }
    }
    stop_all(&session, cameras, &stop, &stop_tx).await;
    if let Some(f) = foxglove {
        f.stop().await;
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
async fn start_cameras(
    session: &zenoh::Session,
    keys: &Keys,
    state: &Arc<StateFile>,
    prepared: Vec<Prepared>,
    stop: &Arc<AtomicBool>,
    stop_rx: &watch::Receiver<bool>,
    done_tx: &tokio::sync::mpsc::UnboundedSender<usize>,
    viewers: &Viewers<'_>,
    cameras: &mut Vec<Camera>,
) -> Result<(), DaemonError> {
    for (index, (shared, source, detector, compiled)) in prepared.into_iter().enumerate() {
        // One owner per camera: refused if another daemon's token for it is on the network.
        let token_key = keys.camera_keys(&shared.id).liveliness;
        transport::owner::ensure_unowned(
            session,
            &token_key,
            transport::owner::OWNER_QUERY_TIMEOUT,
        )
        .await?;
        let endpoints =
            CameraEndpoints::declare(session, keys, &shared.id, &shared.queries_dropped).await?;
        let (settings_tx, settings_rx) = watch::channel(Arc::new(compiled));
        let config_server = ConfigServer {
            shared: Arc::clone(&shared),
            settings: settings_tx,
            state: Arc::clone(state),
        };
        let status_shared = Arc::clone(&shared);
        let servers = vec![
            tokio::spawn(endpoints.config.serve(stop_rx.clone(), move |payload| {
                config_server.answer(payload)
            })),
            tokio::spawn(endpoints.status.serve(stop_rx.clone(), move |_| {
                Ok(to_json(&status_shared.status()))
            })),
        ];
        let images = if viewers.images.publish && viewers.images.rate_hz > 0.0 {
            Some(ImagePublisher::declare(session, keys, &shared.id).await?)
        } else {
            None
        };
        let fox = viewers
            .foxglove
            .map(|f| f.camera(shared.id.robot(), shared.id.camera()));
        let (view_feed, view) = if fox.is_some() || images.is_some() {
            let v = view::start(
                Arc::clone(&shared),
                viewers.images,
                view::ViewOutputs {
                    foxglove: fox,
                    images,
                },
                Arc::clone(stop),
            )
            .map_err(|e| DaemonError::Thread(e.to_string()))?;
            (Some(v.feed), Some(v.thread))
        } else {
            (None, None)
        };
        let threads = pipeline::start(PipelineParts {
            shared: Arc::clone(&shared),
            source,
            detector,
            settings: settings_rx,
            sink: endpoints.publisher,
            view: view_feed,
            stop: Arc::clone(stop),
            done: done_tx.clone(),
            index,
        })
        .map_err(|e| DaemonError::Thread(e.to_string()))?;
        tracing::info!(camera = %shared.id, model = %shared.model, source = %shared.source, "camera started");
        cameras.push(Camera {
            shared,
            threads,
            token: Some(endpoints.token),
            servers,
            view,
        });
    }
    Ok(())
}

/// Stops every camera: the source threads stop, the inference threads finish their frame in
/// flight; then publishers, queryables and tokens are undeclared and the session closed.
async fn stop_all(
    session: &zenoh::Session,
    cameras: Vec<Camera>,
    stop: &AtomicBool,
    stop_tx: &watch::Sender<bool>,
) {
    stop.store(true, Ordering::Relaxed);
    let _ = stop_tx.send(true);
    for cam in cameras {
        let name = cam.shared.id.to_string();
        let threads = cam.threads;
        let joined = tokio::task::spawn_blocking(move || {
            let _ = threads.source.join();
            threads.inference.join()
        })
        .await;
        match joined {
            Ok(Ok(publisher)) => {
                if let Err(e) = publisher.undeclare().await {
                    tracing::warn!(camera = %name, "undeclaring publisher: {e}");
                }
            }
            _ => tracing::error!(camera = %name, "inference thread panicked"),
        }
        if let Some(view) = cam.view {
            match tokio::task::spawn_blocking(move || view.join()).await {
                Ok(Ok(Some(images))) => {
                    if let Err(e) = images.undeclare().await {
                        tracing::warn!(camera = %name, "undeclaring the image publisher: {e}");
                    }
                }
                Ok(Ok(None)) => {}
                _ => tracing::error!(camera = %name, "view thread panicked"),
            }
        }
        for server in cam.servers {
            if let Ok(q) = server.await {
                if let Err(e) = q.undeclare().await {
                    tracing::warn!(camera = %name, "undeclaring queryable: {e}");
                }
            }
        }
        if let Some(token) = cam.token {
            if let Err(e) = token.undeclare().await {
                tracing::warn!(camera = %name, "undeclaring liveliness token: {e}");
            }
        }
        tracing::info!(camera = %name, "camera stopped");
    }
    if let Err(e) = session.close().await {
        tracing::warn!("closing the session: {e}");
    }
}

struct ConfigServer {
    shared: Arc<CameraShared>,
    settings: watch::Sender<Arc<Compiled>>,
    state: Arc<StateFile>,
}

fn to_json<T: serde::Serialize>(v: &T) -> String {
    // Settings and Status hold only strings, numbers, booleans and maps with string keys.
    serde_json::to_string(v).unwrap_or_else(|e| json!({ "error": e.to_string() }).to_string())
}

impl ConfigServer {
    /// The reply to a config query: `Ok(json)` or `Err(json error)`. A change is validated and
    /// compiled, stored, and only then handed to the frame loop: all or nothing.
    fn answer(&self, payload: Option<Vec<u8>>) -> Result<String, String> {
        let current = Arc::clone(&self.settings.borrow());
        let Some(bytes) = payload.filter(|b| !b.iter().all(u8::is_ascii_whitespace)) else {
            return Ok(to_json(current.settings()));
        };
        let err = |field: &str, reason: String| {
            json!({ "error": format!("field {field}: {reason}"), "field": field, "reason": reason })
                .to_string()
        };
        let change: serde_json::Value = serde_json::from_slice(&bytes)
            .map_err(|e| err("(root)", format!("payload is not JSON: {e}")))?;
        let next = current
            .settings()
            .apply_change(&change, Some(&self.shared.classes))
            .map_err(|e| err(&e.field, e.reason))?;
        let compiled =
            Compiled::new(next, &self.shared.classes).map_err(|e| err(&e.field, e.reason))?;
        let id = &self.shared.id;
        self.state
            .store(id.robot(), id.camera(), compiled.settings())
            .map_err(|e| err("(state)", e.to_string()))?;
        tracing::info!(camera = %id, change = %change, "config changed");
        let reply = to_json(compiled.settings());
        self.settings.send_replace(Arc::new(compiled));
        Ok(reply)
    }
}
