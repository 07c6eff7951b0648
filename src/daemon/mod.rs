//! The edge daemon: typed config ([`config`]), per-camera pipelines with latest-wins frame slots
//! and named inference threads ([`pipeline`]), status ([`stats`]), remote config with
//! persistence ([`state`]) and the service lifecycle ([`run`]).
//!
//! Per camera it publishes `DetectionFrame`s on `<prefix>/<robot>/<camera>/detections`, answers
//! `.../config` and `.../status` queries, and holds the liveliness token `<prefix>/<robot>/<camera>`
//! while the camera runs; a camera whose token already exists on the network is not started
//! ([`crate::transport::owner`]). With `foxglove.listen` configured it serves the live Foxglove
//! view of every camera, and with `images.publish` it publishes JPEGs of the colour images on
//! `.../image`, both from a `view` thread per camera ([`view`]). A camera whose source is a live
//! ROS 2 camera (`type = "ros2"`) or that has `ros2_output` joins the ROS 2 graph as node
//! `/<robot>/hdf3d_<camera>` (its subscriptions feed the source's inbox; its publisher sends
//! `vision_msgs/Detection3DArray` beside the protobuf frames), and every camera tracks its
//! detections (`tracking`) unless told not to, with its own tracker or, for a robot that
//! tracks `per_robot`, the robot's. On shutdown it finishes the frame in flight,
//! undeclares everything and closes the session.

pub mod config;
pub(crate) mod pipeline;
pub(crate) mod poses;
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
use crate::ros2::frames::Stream;
use crate::ros2::msgs::Detection3DArray;
use crate::ros2::names::{name_token, Qos, TopicName};
use crate::source::bag::{BagOptions, BagSource};
use crate::source::recorded::RecordedSource;
use crate::source::ros2::{Inbox, LiveSource, Topics};
use crate::source::{FrameSource, SourceError};
use crate::transport::ros2::{Ros2Node, Ros2Publisher, Ros2Subscription};
use crate::transport::session::Role;
use crate::transport::{
    self, CameraEndpoints, CameraId, DeclareError, DetectionPublisher, ImagePublisher,
    JsonQueryable, Keys, Liveliness,
};
use pipeline::{CameraShared, FrameSink, Outgoing, OutputFrames, PipelineParts, SinkError};
use poses::RobotPoses;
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

/// A live ROS 2 source's inbox and the topics to subscribe to for it.
pub struct Ros2Input {
    pub inbox: Arc<Inbox>,
    pub topics: Topics,
}

/// Builds a camera's frame source from its config; a live ROS 2 source also gives the inbox
/// its subscriptions feed (declared once the session is open).
pub fn make_source(
    config: &SourceConfig,
    ros2: &config::Ros2Config,
) -> Result<(Box<dyn FrameSource>, Option<Ros2Input>), SourceError> {
    let topics_of =
        |t: &config::CameraTopics| t.topics().map_err(|e| SourceError::Ros2(e.to_string()));
    match config {
        SourceConfig::Recorded {
            dataset,
            split,
            scene,
            rate_hz,
            looping,
        } => Ok((
            Box::new(RecordedSource::open(
                dataset, split, *scene, *rate_hz, *looping,
            )?),
            None,
        )),
        SourceConfig::Ros2(t) => {
            let topics = topics_of(t)?;
            let inbox = Inbox::new(t.tolerance());
            let describe = format!(
                "ros2 domain {} ({} + {} + {})",
                ros2.domain_id, topics.colour, topics.depth, topics.info
            );
            let source = LiveSource::new(Arc::clone(&inbox), topics.clone(), describe);
            Ok((Box::new(source), Some(Ros2Input { inbox, topics })))
        }
        SourceConfig::Bag(bag) => {
            let t = bag.camera_topics();
            let source = BagSource::open(BagOptions {
                path: bag.path.clone(),
                topics: topics_of(&t)?,
                rate_hz: bag.rate_hz,
                looping: bag.looping,
                tolerance: t.tolerance(),
            })?;
            Ok((Box::new(source), None))
        }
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
    let mut inputs = Vec::with_capacity(config.cameras.len());
    for cam in &config.cameras {
        let (source, input) =
            make_source(&cam.source, &config.ros2).map_err(|e| DaemonError::Camera {
                camera: format!("{}/{}", cam.robot, cam.camera),
                reason: e.to_string(),
            })?;
        sources.push(source);
        inputs.push(input);
    }
    run_inner(config, sources, inputs, shutdown).await
}

/// A camera checked and ready to start.
struct Prepared {
    shared: Arc<CameraShared>,
    source: Box<dyn FrameSource>,
    detector: Box<dyn Detector>,
    compiled: Compiled,
    input: Option<Ros2Input>,
    ros2_output: config::Ros2Output,
    tracking: Option<pipeline::CameraTracker>,
    frames: OutputFrames,
}

/// A robot's pose source, once declared.
enum PoseInput {
    Zenoh(crate::transport::client::PayloadSubscriber),
    /// `nav_msgs/Odometry` or `/tf`.
    Ros2(Ros2Node, Ros2Subscription),
}

/// A camera's `vision_msgs/Detection3DArray` publisher and what it fills messages with.
struct Ros2Out {
    publisher: Ros2Publisher,
    classes: Vec<String>,
    /// The configured frame id, else the source's, else this.
    frame_id: Option<String>,
    fallback_frame_id: String,
    msg: Detection3DArray,
    buf: Vec<u8>,
}

/// The frame loop's sink in the daemon: the camera's Zenoh publisher, and its ROS 2 publisher
/// when `ros2_output` is on.
struct DaemonSink {
    zenoh: DetectionPublisher,
    ros2: Option<Ros2Out>,
}

impl FrameSink for DaemonSink {
    fn send(&mut self, out: &Outgoing<'_>) -> Result<(), SinkError> {
        let sent = self
            .zenoh
            .put(out.encoded)
            .map_err(|e| SinkError(e.to_string()));
        if let Some(r) = &mut self.ros2 {
            // In the camera frame: the configured id, else the source's, else ROBOT/CAMERA; in
            // the base or map: that frame's id.
            let frame_id = match (out.frame.frame, &r.frame_id, out.frame_id) {
                (crate::detections::CoordinateFrame::Camera, Some(f), _) => f.as_str(),
                (crate::detections::CoordinateFrame::Camera, None, "") => {
                    r.fallback_frame_id.as_str()
                }
                (crate::detections::CoordinateFrame::Camera, None, f) => f,
                _ => out.frame.frame_id.as_str(),
            };
            crate::ros2::to_detection_array(out.frame, &r.classes, frame_id, &mut r.msg);
            r.msg.encode(&mut r.buf);
            r.publisher
                .put(&r.buf)
                .map_err(|e| SinkError(format!("ROS 2 publisher: {e}")))?;
        }
        sent
    }
}

/// A camera's ROS 2 node and subscriptions (live source), with the inbox they feed.
struct Ros2Camera {
    node: Ros2Node,
    subscriptions: Vec<Ros2Subscription>,
    inbox: Option<Arc<Inbox>>,
}

struct Camera {
    shared: Arc<CameraShared>,
    threads: pipeline::CameraThreads<DaemonSink>,
    token: Option<Liveliness>,
    servers: Vec<tokio::task::JoinHandle<JsonQueryable>>,
    view: Option<std::thread::JoinHandle<Option<ImagePublisher>>>,
    ros2: Option<Ros2Camera>,
}

/// What the cameras' view threads feed (the live Foxglove server, Zenoh images), and the ROS 2
/// graph their outputs join.
struct Viewers<'a> {
    foxglove: Option<&'a crate::viz::LiveServer>,
    images: &'a ImagesConfig,
    ros2: config::Ros2Config,
}

/// Runs the daemon with the given frame sources, one per configured camera in order (the way
/// to plug in live cameras, and what tests use). The config's `source` entries are not read.
pub async fn run_with_sources(
    config: DaemonConfig,
    sources: Vec<Box<dyn FrameSource>>,
    shutdown: impl Future<Output = ()>,
) -> Result<(), DaemonError> {
    let inputs = sources.iter().map(|_| None).collect();
    run_inner(config, sources, inputs, shutdown).await
}

async fn run_inner(
    config: DaemonConfig,
    sources: Vec<Box<dyn FrameSource>>,
    mut inputs: Vec<Option<Ros2Input>>,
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
    // One pose buffer per robot with a pose source, shared by its cameras.
    let mut robot_poses: Vec<(config::RobotConfig, Arc<RobotPoses>)> = Vec::new();
    for r in &config.robots {
        let Some(source) = &r.pose else { continue };
        let what = match source {
            config::PoseSourceConfig::Zenoh { .. } => {
                let key = keys
                    .robot_pose(&r.robot)
                    .map_err(|e| ConfigError::Invalid {
                        key: "robots".into(),
                        reason: e.to_string(),
                    })?;
                format!("zenoh {key}")
            }
            config::PoseSourceConfig::Odometry { topic, .. } => format!("odometry {topic}"),
            config::PoseSourceConfig::Tf { topic, .. } => {
                format!("tf {topic} ({} -> {})", r.map_frame_id, r.base_frame_id())
            }
        };
        let poses = RobotPoses::new(&r.robot, what, source.max_age());
        robot_poses.push((r.clone(), Arc::new(poses)));
    }

    // The trackers of robots that track per robot, one handle per camera in config order.
    let mut robot_trackers: Vec<Option<pipeline::CameraTracker>> =
        config.cameras.iter().map(|_| None).collect();
    for r in config
        .robots
        .iter()
        .filter(|r| r.tracks == config::TrackScope::PerRobot)
    {
        let cams: Vec<usize> = (0..config.cameras.len())
            .filter(|&i| config.cameras[i].robot == r.robot)
            .collect();
        // Validated: the robot's cameras have one tracking table.
        let Some(tracker) = cams
            .first()
            .and_then(|&i| config.cameras[i].tracking.tracker())
        else {
            continue;
        };
        for (&i, t) in cams
            .iter()
            .zip(pipeline::CameraTracker::robot(tracker, cams.len()))
        {
            robot_trackers[i] = t;
        }
    }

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
        // The output frame in use is in the settings, so that it can be changed remotely; the
        // camera's `output_frame` is its value until then.
        let with_frame = |mut s: Settings| {
            s.output_frame.get_or_insert(cam.output_frame);
            s
        };
        let compiled = match state.get(&cam.robot, &cam.camera) {
            Some(s) => Compiled::new(with_frame(s), &classes)
                .map_err(|e| camera_err(format!("state file {}: {e}", state.path().display())))?,
            None => Compiled::new(with_frame(cam.settings.clone()), &classes)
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
            poses: robot_poses
                .iter()
                .find(|(r, _)| r.robot == cam.robot)
                .map(|(_, p)| Arc::clone(p)),
        });
        let robot = config.robot(&cam.robot);
        let frames = OutputFrames {
            wanted: cam.output_frame,
            camera_frame_id: shared.id.to_string(),
            base_frame_id: robot
                .map_or(cam.robot.as_str(), |r| r.base_frame_id())
                .to_string(),
            map_frame_id: robot.map_or("map", |r| r.map_frame_id.as_str()).to_string(),
        };
        prepared.push(Prepared {
            shared,
            source,
            detector,
            compiled,
            input: inputs.get_mut(prepared.len()).and_then(Option::take),
            ros2_output: cam.ros2_output.clone(),
            tracking: robot_trackers[prepared.len()]
                .take()
                .or_else(|| cam.tracking.tracker().map(pipeline::CameraTracker::own)),
            frames,
        });
    }

    let session = transport::open(&config.zenoh, Role::Daemon).await?;
    tracing::info!(zid = %session.zid(), cameras = prepared.len(), "daemon session open");
    let pose_inputs = match declare_pose_inputs(&session, &keys, config.ros2, &robot_poses).await {
        Ok(inputs) => inputs,
        Err(e) => {
            let _ = session.close().await;
            return Err(e);
        }
    };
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
        ros2: config.ros2,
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
        undeclare_pose_inputs(pose_inputs).await;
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
    undeclare_pose_inputs(pose_inputs).await;
    stop_all(&session, cameras, &stop, &stop_tx).await;
    if let Some(f) = foxglove {
        f.stop().await;
    }
    Ok(())
}

/// Subscribes to each robot's pose source: `<prefix>/<robot>/pose` over Zenoh, or the
/// odometry or `/tf` topic as ROS 2 node `/<robot>/hdf3d_pose`.
async fn declare_pose_inputs(
    session: &zenoh::Session,
    keys: &Keys,
    graph: config::Ros2Config,
    robots: &[(config::RobotConfig, Arc<RobotPoses>)],
) -> Result<Vec<PoseInput>, DaemonError> {
    let mut inputs = Vec::new();
    let robot_err = |robot: &str, reason: String| DaemonError::Camera {
        camera: format!("{robot} (pose)"),
        reason,
    };
    for (r, poses) in robots {
        let feed = Arc::clone(poses);
        let input = match &r.pose {
            None => continue,
            Some(config::PoseSourceConfig::Zenoh { .. }) => {
                let key = keys
                    .robot_pose(&r.robot)
                    .map_err(|e| robot_err(&r.robot, e.to_string()))?;
                let oversized = Arc::clone(poses);
                let sub = crate::transport::client::PayloadSubscriber::declare(
                    session,
                    &key,
                    move |payload| feed.on_protobuf(payload),
                    move |n| oversized.refuse(format!("a message of {n} bytes")),
                )
                .await
                .map_err(|e| robot_err(&r.robot, e.to_string()))?;
                tracing::info!(robot = %r.robot, key = %key, "robot pose from hdf3d.v1.RobotPose");
                PoseInput::Zenoh(sub)
            }
            Some(
                source @ (config::PoseSourceConfig::Odometry { topic, .. }
                | config::PoseSourceConfig::Tf { topic, .. }),
            ) => {
                let topic =
                    TopicName::parse(topic).map_err(|e| robot_err(&r.robot, e.to_string()))?;
                let node = Ros2Node::declare(
                    session,
                    graph.domain_id,
                    graph.distro,
                    &format!("/{}", name_token(&r.robot)),
                    "hdf3d_pose",
                    &r.robot,
                )
                .await?;
                let sub = if let config::PoseSourceConfig::Tf { .. } = source {
                    let tf = poses::TfFeed::new(feed, &r.map_frame_id, r.base_frame_id());
                    tracing::info!(robot = %r.robot, topic = %topic, map = %r.map_frame_id, base = %r.base_frame_id(), "robot pose from tf2_msgs/TFMessage");
                    node.subscribe(
                        &topic,
                        crate::ros2::TF_MESSAGE,
                        Qos::DEFAULT,
                        move |payload| tf.on_tf(&payload),
                    )
                    .await?
                } else {
                    tracing::info!(robot = %r.robot, topic = %topic, "robot pose from nav_msgs/Odometry");
                    node.subscribe(
                        &topic,
                        crate::ros2::ODOMETRY,
                        Qos::SENSOR_DATA,
                        move |payload| feed.on_odometry(&payload),
                    )
                    .await?
                };
                PoseInput::Ros2(node, sub)
            }
        };
        inputs.push(input);
    }
    Ok(inputs)
}

async fn undeclare_pose_inputs(inputs: Vec<PoseInput>) {
    for input in inputs {
        let result = match input {
            PoseInput::Zenoh(sub) => sub.undeclare().await,
            PoseInput::Ros2(node, sub) => match sub.undeclare().await {
                Ok(()) => node.undeclare().await,
                Err(e) => Err(e),
            },
        };
        if let Err(e) = result {
            tracing::warn!("undeclaring a pose subscription: {e}");
        }
    }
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
    for (index, p) in prepared.into_iter().enumerate() {
        let Prepared {
            shared,
            source,
            detector,
            compiled,
            input,
            ros2_output,
            tracking,
            frames,
        } = p;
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
        let (ros2, ros2_out) =
            declare_ros2(session, &shared, viewers.ros2, input, &ros2_output).await?;
        let threads = pipeline::start(PipelineParts {
            shared: Arc::clone(&shared),
            source,
            detector,
            settings: settings_rx,
            sink: DaemonSink {
                zenoh: endpoints.publisher,
                ros2: ros2_out,
            },
            tracking,
            frames,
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
            ros2,
        });
    }
    Ok(())
}

/// A camera's ROS 2 side: node `hdf3d_<camera>` in namespace `/<robot>` (names made ROS name
/// tokens), the live source's three subscriptions feeding its inbox, and the detections
/// publisher when `ros2_output` is on.
async fn declare_ros2(
    session: &zenoh::Session,
    shared: &CameraShared,
    graph: config::Ros2Config,
    input: Option<Ros2Input>,
    output: &config::Ros2Output,
) -> Result<(Option<Ros2Camera>, Option<Ros2Out>), DaemonError> {
    if input.is_none() && !output.enabled {
        return Ok((None, None));
    }
    let id = &shared.id;
    let node = Ros2Node::declare(
        session,
        graph.domain_id,
        graph.distro,
        &format!("/{}", name_token(id.robot())),
        &format!("hdf3d_{}", name_token(id.camera())),
        &id.to_string(),
    )
    .await?;
    let mut subscriptions = Vec::new();
    let bad_topic = |e: crate::ros2::names::NameError| DaemonError::Camera {
        camera: id.to_string(),
        reason: e.to_string(),
    };
    let inbox = match input {
        Some(Ros2Input { inbox, topics }) => {
            for (topic, ty, stream) in [
                (&topics.colour, crate::ros2::IMAGE, Stream::Colour),
                (&topics.depth, crate::ros2::IMAGE, Stream::Depth),
                (&topics.info, crate::ros2::CAMERA_INFO, Stream::Info),
            ] {
                let topic = TopicName::parse(topic).map_err(bad_topic)?;
                let feed = Arc::clone(&inbox);
                subscriptions.push(
                    node.subscribe(&topic, ty, Qos::SENSOR_DATA, move |payload| {
                        feed.push(stream, payload)
                    })
                    .await?,
                );
            }
            Some(inbox)
        }
        None => None,
    };
    let out = if output.enabled {
        let topic = output
            .topic_name(id.robot(), id.camera())
            .map_err(bad_topic)?;
        let publisher = node
            .publisher(&topic, crate::ros2::DETECTION_3D_ARRAY, Qos::DEFAULT)
            .await?;
        tracing::info!(camera = %id, topic = %topic, "publishing vision_msgs/Detection3DArray");
        Some(Ros2Out {
            publisher,
            classes: shared.classes.clone(),
            frame_id: output.frame_id.clone(),
            fallback_frame_id: id.to_string(),
            msg: Detection3DArray::default(),
            buf: Vec::new(),
        })
    } else {
        None
    };
    Ok((
        Some(Ros2Camera {
            node,
            subscriptions,
            inbox,
        }),
        out,
    ))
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
    for cam in &cameras {
        if let Some(inbox) = cam.ros2.as_ref().and_then(|r| r.inbox.as_ref()) {
            inbox.close();
        }
    }
    for cam in cameras {
        let name = cam.shared.id.to_string();
        let threads = cam.threads;
        let joined = tokio::task::spawn_blocking(move || {
            let _ = threads.source.join();
            threads.inference.join()
        })
        .await;
        match joined {
            Ok(Ok(sink)) => {
                if let Err(e) = sink.zenoh.undeclare().await {
                    tracing::warn!(camera = %name, "undeclaring publisher: {e}");
                }
                if let Some(r) = sink.ros2 {
                    if let Err(e) = r.publisher.undeclare().await {
                        tracing::warn!(camera = %name, "undeclaring the ROS 2 publisher: {e}");
                    }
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
        if let Some(r) = cam.ros2 {
            for sub in r.subscriptions {
                if let Err(e) = sub.undeclare().await {
                    tracing::warn!(camera = %name, "undeclaring a ROS 2 subscription: {e}");
                }
            }
            if let Err(e) = r.node.undeclare().await {
                tracing::warn!(camera = %name, "undeclaring the ROS 2 node: {e}");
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
