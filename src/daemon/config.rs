//! The daemon's typed configuration, parsed once from TOML (`deploy/hdf3d.toml` documents every
//! key) with `deny_unknown_fields`: an unknown or invalid key refuses to start with a message
//! naming it.
//!
//! [`Settings`] is the part of a camera's config that the fleet manager may change remotely
//! (filter parameters per class, pose mode, thresholds); [`Settings::apply_change`] merges a JSON
//! object of changes into it, naming the field of any invalid change.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

pub use crate::perception::settings::{
    change_from_pairs, ChangeError, FloorMode, FloorSettings, Settings,
};

use crate::detector::yolo::MAX_INPUT_SIDE;
pub use crate::geometry::CoordinateFrame;
use crate::num::Shown;
pub use crate::ros2::names::Distro;
use crate::ros2::names::{check_domain, name_token, NameError, TopicName};
use crate::source::ros2::Topics;
use crate::transport::keys::{check_name, Keys, DEFAULT_PREFIX};
use crate::transport::SessionOptions;

/// Why a config was refused. Each names the key (and the file, when it came from one).
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("config file {path}: {reason}")]
    Read { path: String, reason: String },
    #[error("config file {path}: {reason}")]
    Parse { path: String, reason: String },
    #[error("config key {key}: {reason}")]
    Invalid { key: String, reason: String },
}

fn invalid(key: impl Into<String>, reason: impl Into<String>) -> ConfigError {
    ConfigError::Invalid {
        key: key.into(),
        reason: reason.into(),
    }
}

/// The whole daemon.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DaemonConfig {
    /// First chunk(s) of every key.
    #[serde(default = "default_prefix")]
    pub prefix: String,
    /// Where remote config changes are kept so they survive a restart.
    #[serde(default = "default_state_file")]
    pub state_file: PathBuf,
    /// The ONNX Runtime shared library for `.onnx` detectors; `None` reads `ORT_DYLIB_PATH`.
    #[serde(default)]
    pub onnxruntime_library: Option<PathBuf>,
    /// The Zenoh session.
    #[serde(default)]
    pub zenoh: SessionOptions,
    /// The live Foxglove view of every camera; absent: no server.
    #[serde(default)]
    pub foxglove: Option<FoxgloveConfig>,
    /// Colour images for viewers: to the Foxglove view, and over Zenoh when `publish`.
    #[serde(default)]
    pub images: ImagesConfig,
    /// The ROS 2 graph the `ros2` sources and outputs join (over rmw_zenoh).
    #[serde(default)]
    pub ros2: Ros2Config,
    /// One entry per camera.
    pub cameras: Vec<CameraConfig>,
    /// Per robot (optional): its frame ids and where its pose in the map comes from.
    #[serde(default)]
    pub robots: Vec<RobotConfig>,
}

/// A robot's frames: the ids of its base and of the map, and its pose source (base -> map).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotConfig {
    /// The robot (the `robot` of its cameras).
    pub robot: String,
    /// The frame id of the robot's base (ROS 2 headers, the Foxglove view); default the
    /// robot's name.
    #[serde(default)]
    pub base_frame_id: Option<String>,
    /// The frame id of the map; default `map`.
    #[serde(default = "default_map_frame_id")]
    pub map_frame_id: String,
    /// Where the robot's pose in the map comes from; absent: nowhere (its cameras track and
    /// publish in the base frame at most).
    #[serde(default)]
    pub pose: Option<PoseSourceConfig>,
    /// `per_camera` (the default): each camera tracks its own detections, ids unique per
    /// camera. `per_robot`: one tracker fed by all the robot's cameras, ids unique per robot,
    /// an object that two overlapping cameras see is one track (its cameras' `tracking` tables
    /// must then be equal).
    #[serde(default)]
    pub tracks: TrackScope,
}

/// Whose tracker a camera's detections go to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TrackScope {
    #[default]
    PerCamera,
    PerRobot,
}

/// A robot's pose source.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum PoseSourceConfig {
    /// `hdf3d.v1.RobotPose` protobuf messages on `<prefix>/<robot>/pose`.
    Zenoh {
        /// A pose farther than this from a frame's capture time is stale, milliseconds, in
        /// (0, 10000]. Default 200.
        #[serde(default = "default_max_pose_age")]
        max_age_ms: f64,
    },
    /// `nav_msgs/Odometry` on a ROS 2 topic (the daemon's `[ros2]` domain): `pose.pose` is the
    /// base (`child_frame_id`) in the odometry's frame (`header.frame_id`), taken as the map.
    Odometry {
        /// The topic, e.g. `/odom`.
        topic: String,
        /// As for `zenoh`.
        #[serde(default = "default_max_pose_age")]
        max_age_ms: f64,
    },
    /// `tf2_msgs/TFMessage` on a ROS 2 topic (default `/tf`): the robot's base
    /// (`base_frame_id`) in the map (`map_frame_id`) through the transform tree (`map -> odom ->
    /// base_link`), as of each newer transform of the base. `/tf_static` is not read: the base
    /// must be reached through `/tf` alone (the camera's mounting is in its settings).
    Tf {
        #[serde(default = "default_tf_topic")]
        topic: String,
        /// As for `zenoh`.
        #[serde(default = "default_max_pose_age")]
        max_age_ms: f64,
    },
}

fn default_tf_topic() -> String {
    "/tf".into()
}

impl PoseSourceConfig {
    /// The staleness limit.
    pub fn max_age(&self) -> std::time::Duration {
        let ms = match self {
            PoseSourceConfig::Zenoh { max_age_ms }
            | PoseSourceConfig::Odometry { max_age_ms, .. }
            | PoseSourceConfig::Tf { max_age_ms, .. } => *max_age_ms,
        };
        std::time::Duration::from_secs_f64(ms.clamp(0.0, 10_000.0) / 1000.0)
    }
}

fn default_map_frame_id() -> String {
    "map".into()
}

fn default_max_pose_age() -> f64 {
    200.0
}

impl RobotConfig {
    /// The base's frame id.
    pub fn base_frame_id(&self) -> &str {
        self.base_frame_id.as_deref().unwrap_or(&self.robot)
    }
}

/// A camera name that would clash with a robot key (`<prefix>/<robot>/pose`).
pub const RESERVED_CAMERA_NAMES: [&str; 1] = ["pose"];

/// The ROS 2 graph: domain and distribution (rmw_zenoh's keys and tokens depend on both).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ros2Config {
    /// `ROS_DOMAIN_ID`, 0..=232.
    #[serde(default)]
    pub domain_id: u32,
    /// `jazzy` (REP-2016 type hashes; also Kilted and Rolling) or `humble`.
    #[serde(default)]
    pub distro: Distro,
}

/// A camera's `vision_msgs/Detection3DArray` output.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ros2Output {
    /// Publish it. Default off in a config file; on in the `--ros2` and `--bag` quick starts.
    #[serde(default)]
    pub enabled: bool,
    /// The topic; default `/<robot>/<camera>/detections_3d` (names made ROS name tokens:
    /// `robot-1` becomes `robot_1`).
    #[serde(default)]
    pub topic: Option<String>,
    /// The header's frame id; default the source's (a ROS 2 camera info's), else
    /// `<robot>/<camera>` (the Foxglove view's optical frame).
    #[serde(default)]
    pub frame_id: Option<String>,
}

impl Ros2Output {
    /// The topic to publish on, checked.
    pub fn topic_name(&self, robot: &str, camera: &str) -> Result<TopicName, NameError> {
        match &self.topic {
            Some(t) => TopicName::parse(t),
            None => TopicName::parse(&format!(
                "/{}/{}/detections_3d",
                name_token(robot),
                name_token(camera)
            )),
        }
    }
}

/// The live Foxglove WebSocket server.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FoxgloveConfig {
    /// `HOST:PORT` to listen on, e.g. `127.0.0.1:8765` (port 0: any free port).
    pub listen: String,
}

impl FoxgloveConfig {
    /// The listening address (validated with the config).
    pub fn addr(&self) -> Result<std::net::SocketAddr, ConfigError> {
        self.listen.parse().map_err(|e| {
            invalid(
                "foxglove.listen",
                format!(
                    "expected HOST:PORT such as 127.0.0.1:8765, got {:?}: {e}",
                    self.listen
                ),
            )
        })
    }
}

/// Colour images for viewers, JPEG-encoded off the inference thread.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImagesConfig {
    /// At most this many images a second per camera, in [0, 30]; 0: none.
    #[serde(default = "default_image_rate")]
    pub rate_hz: f64,
    /// JPEG quality, 1-100.
    #[serde(default = "default_jpeg_quality")]
    pub jpeg_quality: u8,
    /// Largest JPEG sent, bytes, in [4096, 8388608]: a larger one is re-encoded at lower
    /// quality, or skipped.
    #[serde(default = "default_image_bytes")]
    pub max_bytes: usize,
    /// Also publish them over Zenoh on `<prefix>/<robot>/<camera>/image` (for `hdf3d record
    /// --images`).
    #[serde(default)]
    pub publish: bool,
}

impl Default for ImagesConfig {
    fn default() -> Self {
        Self {
            rate_hz: default_image_rate(),
            jpeg_quality: default_jpeg_quality(),
            max_bytes: default_image_bytes(),
            publish: false,
        }
    }
}

fn default_image_rate() -> f64 {
    5.0
}

fn default_jpeg_quality() -> u8 {
    75
}

fn default_image_bytes() -> usize {
    256 * 1024
}

fn default_prefix() -> String {
    DEFAULT_PREFIX.to_string()
}

fn default_state_file() -> PathBuf {
    PathBuf::from("hdf3d-state.json")
}

/// One camera's pipeline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraConfig {
    pub robot: String,
    pub camera: String,
    /// `ground_truth` (the boxes a recording carries) or the path of a YOLO `.onnx` model.
    #[serde(default = "default_detector")]
    pub detector: String,
    pub source: SourceConfig,
    /// The input size of a YOLO model whose input is dynamic (the standard Ultralytics export):
    /// one side (`640`, square) or `[width, height]`, multiples of 32 up to 4096. `None`: 640.
    /// A model with a fixed input runs at its own size.
    #[serde(default)]
    pub detector_input_size: Option<InputSize>,
    /// A YOLO detector's thresholds (`[cameras.yolo]`); `None`: Ultralytics' predict defaults.
    #[serde(default)]
    pub yolo: Option<YoloThresholds>,
    /// The remotely changeable part: filter parameters, pose mode, thresholds.
    #[serde(default)]
    pub settings: Settings,
    /// The `vision_msgs/Detection3DArray` output beside the protobuf one.
    #[serde(default)]
    pub ros2_output: Ros2Output,
    /// Tracks: ids, states and velocities on every detection.
    #[serde(default)]
    pub tracking: TrackingConfig,
    /// The frame published detections are in: `camera` (the default: the optical frame),
    /// `base` (through `settings.mounting`) or `map` (through the robot's pose as well; the
    /// base while no fresh pose is known).
    #[serde(default)]
    pub output_frame: CoordinateFrame,
}

/// A camera's tracker.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrackingConfig {
    /// Track the camera's detections. Default true.
    #[serde(default = "default_true")]
    pub enabled: bool,
    /// A detection farther than this from a track's predicted centre is not its, metres, in
    /// (0, 100]. Default 1.5.
    #[serde(default = "default_gate")]
    pub gate_m: f64,
    /// Detections that confirm a track (in a row without `keep_tentative`), 1..=100. Default 3.
    #[serde(default = "default_confirm")]
    pub confirm_hits: u32,
    /// A track unseen this long is removed, seconds, in (0, 3600]. Default 3.
    #[serde(default = "default_max_lost")]
    pub max_lost_s: f64,
    /// Keep a tentative track that is missed for `max_lost_s` (unpublished while unseen), so
    /// that an object seen once or twice and then hidden keeps its id. False: a tentative track
    /// missed once is removed. Default true.
    #[serde(default = "default_true")]
    pub keep_tentative: bool,
    /// The association's gate for a track is at most this many of its footprint diagonals
    /// (length and width; no less than 0.3 m): among a stack of KLTs a centre `gate_m` away is
    /// a neighbour's. In [0, 10]; 0 gives every track `gate_m`. Default 1.0.
    #[serde(default = "default_size_gate")]
    pub size_gate_diag: f64,
    /// A second association for the detections and tracks the first left over, within this
    /// many of the track's footprint diagonals (length and width) when that is wider than
    /// `gate_m`: a forklift cut off at the image's border keeps its id though its centre
    /// jumped. In [0, 10]; 0 turns it off. Default 0.5.
    #[serde(default = "default_reacquire")]
    pub reacquire_diag: f64,
    /// The association's distance counts the vertical difference of two centres this many
    /// times: an amodal centre's height is measured while its horizontal position moves with
    /// what is assumed, and stacked objects are neighbours along up. In [1, 10]; 1 is the
    /// plain 3D distance. Default 2.0.
    #[serde(default = "default_vertical_weight")]
    pub vertical_weight: f64,
    /// Weigh a standing model of each object against its moving one (the published velocity
    /// is near zero while the object stands). False: one constant-velocity filter. Default
    /// true.
    #[serde(default = "default_true")]
    pub standing_model: bool,
    /// Publish the velocity of a line fitted through each track's recent surface points (the
    /// kept points' median, or the silhouette away from a side border of the image; one offset
    /// per run of one view) where such a line holds them and
    /// the object is likely enough to move, the motion filter's otherwise: a mover's velocity
    /// is closer and found sooner, some standing objects' a little noisier. Default true.
    #[serde(default = "default_true")]
    pub velocity_fit: bool,
    /// Hold each track's length axis across frames: a detection whose class's size prior
    /// allows either horizontal axis to be the length, and that chose the other one than its
    /// track holds, is turned a quarter to it (amodal pose). A track holds the axis of its
    /// last detection that the prior settles, else the one most of its detections chose.
    /// Default true.
    #[serde(default = "default_true")]
    pub hold_length_axis: bool,
}

impl Default for TrackingConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            gate_m: default_gate(),
            confirm_hits: default_confirm(),
            max_lost_s: default_max_lost(),
            keep_tentative: true,
            size_gate_diag: default_size_gate(),
            reacquire_diag: default_reacquire(),
            vertical_weight: default_vertical_weight(),
            standing_model: true,
            velocity_fit: true,
            hold_length_axis: true,
        }
    }
}

impl TrackingConfig {
    /// The tracker's parameters, when tracking is on.
    pub fn tracker(&self) -> Option<crate::tracking::TrackerConfig> {
        self.enabled.then(|| crate::tracking::TrackerConfig {
            gate_m: self.gate_m,
            confirm_hits: self.confirm_hits,
            max_lost_s: self.max_lost_s,
            keep_tentative: self.keep_tentative,
            size_gate_diag: self.size_gate_diag,
            reacquire_diag: self.reacquire_diag,
            vertical_weight: self.vertical_weight,
            standing_model: self.standing_model,
            velocity_fit: self.velocity_fit,
            hold_length_axis: self.hold_length_axis,
            ..Default::default()
        })
    }

    fn validate(&self, key: &dyn Fn(&str) -> String) -> Result<(), ConfigError> {
        check_positive(key("tracking.gate_m"), self.gate_m, 100.0)?;
        if !(1..=100).contains(&self.confirm_hits) {
            return Err(invalid(
                key("tracking.confirm_hits"),
                format!("must be in 1..=100, got {}", self.confirm_hits),
            ));
        }
        check_positive(key("tracking.max_lost_s"), self.max_lost_s, 3600.0)?;
        for (name, value, lo) in [
            ("tracking.size_gate_diag", self.size_gate_diag, 0.0),
            ("tracking.reacquire_diag", self.reacquire_diag, 0.0),
            ("tracking.vertical_weight", self.vertical_weight, 1.0),
        ] {
            if !(value.is_finite() && (lo..=10.0).contains(&value)) {
                return Err(invalid(
                    key(name),
                    format!("must be in [{lo}, 10], got {}", Shown(value)),
                ));
            }
        }
        Ok(())
    }
}

/// `value` in `(0, max]`, else an error naming `key`.
fn check_positive(key: String, value: f64, max: f64) -> Result<(), ConfigError> {
    if value.is_finite() && value > 0.0 && value <= max {
        Ok(())
    } else {
        Err(invalid(
            key,
            format!("must be in (0, {max}], got {}", Shown(value)),
        ))
    }
}

fn default_true() -> bool {
    true
}

fn default_gate() -> f64 {
    1.5
}

fn default_confirm() -> u32 {
    3
}

fn default_max_lost() -> f64 {
    3.0
}

fn default_reacquire() -> f64 {
    0.5
}

fn default_size_gate() -> f64 {
    1.0
}

fn default_vertical_weight() -> f64 {
    2.0
}

/// A detector input size: `640` (square) or `[width, height]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum InputSize {
    Square(usize),
    WidthHeight([usize; 2]),
}

impl InputSize {
    /// `[width, height]`.
    pub fn width_height(self) -> [usize; 2] {
        match self {
            InputSize::Square(s) => [s, s],
            InputSize::WidthHeight(wh) => wh,
        }
    }
}

/// A YOLO detector's score and NMS thresholds, from `[cameras.yolo]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct YoloThresholds {
    /// Minimum score (exclusive) of a detection, in [0, 1]. Default 0.25.
    #[serde(default = "default_confidence")]
    pub confidence: f32,
    /// Per-class minimum scores by class name, overriding `confidence`, each in [0, 1].
    #[serde(default)]
    pub class_confidence: std::collections::BTreeMap<String, f32>,
    /// NMS IoU threshold, in [0, 1]. Default 0.7.
    #[serde(default = "default_iou")]
    pub iou: f32,
    /// NMS per class (true, the default) or across classes.
    #[serde(default = "default_class_aware")]
    pub class_aware_nms: bool,
    /// Most detections a frame, at least 1. Default 300.
    #[serde(default = "default_max_detections")]
    pub max_detections: usize,
}

fn default_confidence() -> f32 {
    0.25
}
fn default_iou() -> f32 {
    0.7
}
fn default_class_aware() -> bool {
    true
}
fn default_max_detections() -> usize {
    300
}

impl Default for YoloThresholds {
    fn default() -> Self {
        Self {
            confidence: default_confidence(),
            class_confidence: Default::default(),
            iou: default_iou(),
            class_aware_nms: default_class_aware(),
            max_detections: default_max_detections(),
        }
    }
}

impl YoloThresholds {
    /// The first out-of-range value: `(key under [cameras.yolo], reason)`.
    fn check(&self) -> Result<(), (String, String)> {
        let unit = |k: String, v: f32| {
            if (0.0..=1.0).contains(&v) {
                Ok(())
            } else {
                Err((k, format!("must be in [0, 1], got {}", Shown(f64::from(v)))))
            }
        };
        unit("confidence".into(), self.confidence)?;
        unit("iou".into(), self.iou)?;
        for (name, &v) in &self.class_confidence {
            unit(format!("class_confidence.{name}"), v)?;
        }
        if self.max_detections == 0 || self.max_detections > 100_000 {
            return Err((
                "max_detections".into(),
                format!("must be in 1..=100000, got {}", self.max_detections),
            ));
        }
        Ok(())
    }
}

fn default_detector() -> String {
    "ground_truth".to_string()
}

/// Where a camera's frames come from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum SourceConfig {
    /// A BOP recording played back at a fixed rate.
    Recorded {
        /// The dataset directory (with `camera.json`, `classes.json`, `SPLIT/SCENE_ID/`).
        dataset: PathBuf,
        /// The split directory.
        #[serde(default = "default_split")]
        split: String,
        /// Scene id; the first scene of the split when absent.
        #[serde(default)]
        scene: Option<u32>,
        /// Playback rate, frames per second, in (0, 1000].
        #[serde(default = "default_rate")]
        rate_hz: f64,
        /// Start over at the end instead of stopping.
        #[serde(default, rename = "loop")]
        looping: bool,
    },
    /// A live ROS 2 camera driver's topics, over rmw_zenoh (the daemon's `[ros2]` domain).
    Ros2(CameraTopics),
    /// A rosbag2 MCAP file.
    Bag(BagConfig),
}

/// A rosbag2 MCAP file played as a camera.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BagConfig {
    pub path: PathBuf,
    #[serde(default = "default_rgb_topic")]
    pub rgb_topic: String,
    #[serde(default = "default_depth_topic")]
    pub depth_topic: String,
    #[serde(default = "default_info_topic")]
    pub info_topic: String,
    #[serde(default = "default_stamp_tolerance")]
    pub stamp_tolerance_ms: f64,
    /// Frames per second in (0, 1000]; absent: the recorded pace.
    #[serde(default)]
    pub rate_hz: Option<f64>,
    /// Start over at the end instead of stopping.
    #[serde(default, rename = "loop")]
    pub looping: bool,
}

impl BagConfig {
    /// Its topics and tolerance.
    pub fn camera_topics(&self) -> CameraTopics {
        CameraTopics {
            rgb_topic: self.rgb_topic.clone(),
            depth_topic: self.depth_topic.clone(),
            info_topic: self.info_topic.clone(),
            stamp_tolerance_ms: self.stamp_tolerance_ms,
        }
    }
}

/// A ROS 2 camera's topics (the RealSense driver's by default) and how colour and depth pair.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraTopics {
    #[serde(default = "default_rgb_topic")]
    pub rgb_topic: String,
    /// Depth aligned to the colour image (`16UC1` millimetres or `32FC1` metres).
    #[serde(default = "default_depth_topic")]
    pub depth_topic: String,
    #[serde(default = "default_info_topic")]
    pub info_topic: String,
    /// Colour and depth images pair when their stamps differ by at most this, milliseconds, in
    /// (0, 1000].
    #[serde(default = "default_stamp_tolerance")]
    pub stamp_tolerance_ms: f64,
}

impl Default for CameraTopics {
    fn default() -> Self {
        Self {
            rgb_topic: default_rgb_topic(),
            depth_topic: default_depth_topic(),
            info_topic: default_info_topic(),
            stamp_tolerance_ms: default_stamp_tolerance(),
        }
    }
}

impl CameraTopics {
    /// The topics, checked, as the sources take them.
    pub fn topics(&self) -> Result<Topics, NameError> {
        Ok(Topics {
            colour: TopicName::parse(&self.rgb_topic)?.to_string(),
            depth: TopicName::parse(&self.depth_topic)?.to_string(),
            info: TopicName::parse(&self.info_topic)?.to_string(),
        })
    }

    pub fn tolerance(&self) -> std::time::Duration {
        std::time::Duration::from_secs_f64(self.stamp_tolerance_ms.clamp(0.0, 1000.0) / 1000.0)
    }

    fn validate(&self, key: &dyn Fn(&str) -> String) -> Result<(), ConfigError> {
        for (name, topic) in [
            ("source.rgb_topic", &self.rgb_topic),
            ("source.depth_topic", &self.depth_topic),
            ("source.info_topic", &self.info_topic),
        ] {
            TopicName::parse(topic).map_err(|e| invalid(key(name), e.to_string()))?;
        }
        check_positive(
            key("source.stamp_tolerance_ms"),
            self.stamp_tolerance_ms,
            1000.0,
        )
    }
}

fn default_rgb_topic() -> String {
    "/camera/camera/color/image_raw".into()
}

fn default_depth_topic() -> String {
    "/camera/camera/aligned_depth_to_color/image_raw".into()
}

fn default_info_topic() -> String {
    "/camera/camera/color/camera_info".into()
}

fn default_stamp_tolerance() -> f64 {
    25.0
}

fn default_split() -> String {
    "test".to_string()
}

fn default_rate() -> f64 {
    10.0
}

impl DaemonConfig {
    /// Reads and validates a TOML config file.
    pub fn from_file(path: &Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|e| ConfigError::Read {
            path: path.display().to_string(),
            reason: e.to_string(),
        })?;
        let config = Self::from_toml(&text).map_err(|e| match e {
            ConfigError::Parse { reason, .. } => ConfigError::Parse {
                path: path.display().to_string(),
                reason,
            },
            other => other,
        })?;
        Ok(config)
    }

    /// Parses and validates TOML text.
    pub fn from_toml(text: &str) -> Result<Self, ConfigError> {
        let config: DaemonConfig = toml::from_str(text).map_err(|e| ConfigError::Parse {
            path: "(text)".to_string(),
            reason: e.to_string(),
        })?;
        config.validate()?;
        Ok(config)
    }

    /// Checks what types alone cannot: names, ranges, duplicates.
    pub fn validate(&self) -> Result<(), ConfigError> {
        Keys::new(&self.prefix).map_err(|e| invalid("prefix", e.to_string()))?;
        if let Some(f) = &self.foxglove {
            f.addr()?;
        }
        let im = &self.images;
        if !(im.rate_hz.is_finite() && (0.0..=30.0).contains(&im.rate_hz)) {
            return Err(invalid(
                "images.rate_hz",
                format!("must be in [0, 30], got {}", Shown(im.rate_hz)),
            ));
        }
        if !(1..=100).contains(&im.jpeg_quality) {
            return Err(invalid(
                "images.jpeg_quality",
                format!("must be in 1..=100, got {}", im.jpeg_quality),
            ));
        }
        if !(4096..=8 << 20).contains(&im.max_bytes) {
            return Err(invalid(
                "images.max_bytes",
                format!("must be in 4096..=8388608, got {}", im.max_bytes),
            ));
        }
        check_domain(self.ros2.domain_id).map_err(|e| invalid("ros2.domain_id", e.to_string()))?;
        if self.cameras.is_empty() {
            return Err(invalid("cameras", "at least one camera is needed"));
        }
        for (i, cam) in self.cameras.iter().enumerate() {
            let key = |k: &str| format!("cameras[{i}].{k}");
            check_name("robot", &cam.robot).map_err(|e| invalid(key("robot"), e.to_string()))?;
            check_name("camera", &cam.camera).map_err(|e| invalid(key("camera"), e.to_string()))?;
            if self.cameras[..i]
                .iter()
                .any(|c| c.robot == cam.robot && c.camera == cam.camera)
            {
                return Err(invalid(
                    key("camera"),
                    format!("{}/{} is configured twice", cam.robot, cam.camera),
                ));
            }
            if cam.detector != "ground_truth" && !cam.detector.ends_with(".onnx") {
                return Err(invalid(
                    key("detector"),
                    format!(
                        "expected \"ground_truth\" or a path to an .onnx model, got {:?}",
                        cam.detector
                    ),
                ));
            }
            if let Some(size) = cam.detector_input_size {
                let side_ok = |s: usize| s.is_multiple_of(32) && (32..=MAX_INPUT_SIDE).contains(&s);
                if cam.detector == "ground_truth" {
                    return Err(invalid(
                        key("detector_input_size"),
                        "only for a YOLO .onnx detector",
                    ));
                }
                if !size.width_height().into_iter().all(side_ok) {
                    return Err(invalid(
                        key("detector_input_size"),
                        format!(
                            "each side must be a multiple of 32 in 32..={MAX_INPUT_SIDE}, got {:?}",
                            size.width_height()
                        ),
                    ));
                }
            }
            if let Some(y) = &cam.yolo {
                if cam.detector == "ground_truth" {
                    return Err(invalid(key("yolo"), "only for a YOLO .onnx detector"));
                }
                y.check()
                    .map_err(|(k, reason)| invalid(key(&format!("yolo.{k}")), reason))?;
            }
            match &cam.source {
                SourceConfig::Recorded { rate_hz, .. } => {
                    check_positive(key("source.rate_hz"), *rate_hz, 1000.0)?;
                }
                SourceConfig::Ros2(topics) => topics.validate(&key)?,
                SourceConfig::Bag(bag) => {
                    bag.camera_topics().validate(&key)?;
                    if let Some(r) = bag.rate_hz {
                        check_positive(key("source.rate_hz"), r, 1000.0)?;
                    }
                }
            }
            if cam.detector == "ground_truth"
                && !matches!(cam.source, SourceConfig::Recorded { .. })
            {
                return Err(invalid(
                    key("detector"),
                    "\"ground_truth\" needs a recording with ground truth; a ROS 2 camera or bag \
                     has none: give a YOLO .onnx model",
                ));
            }
            cam.tracking.validate(&key)?;
            let out = &cam.ros2_output;
            out.topic_name(&cam.robot, &cam.camera)
                .map_err(|e| invalid(key("ros2_output.topic"), e.to_string()))?;
            if out.frame_id.as_deref() == Some("") {
                return Err(invalid(key("ros2_output.frame_id"), "must not be empty"));
            }
            cam.settings
                .validate(None)
                .map_err(|e| invalid(key(&format!("settings.{}", e.field)), e.reason))?;
            if RESERVED_CAMERA_NAMES.contains(&cam.camera.as_str()) {
                return Err(invalid(
                    key("camera"),
                    format!(
                        "{:?} is reserved (<prefix>/<robot>/pose carries the robot's pose)",
                        cam.camera
                    ),
                ));
            }
        }
        for (i, r) in self.robots.iter().enumerate() {
            let key = |k: &str| format!("robots[{i}].{k}");
            check_name("robot", &r.robot).map_err(|e| invalid(key("robot"), e.to_string()))?;
            if self.robots[..i].iter().any(|o| o.robot == r.robot) {
                return Err(invalid(
                    key("robot"),
                    format!("{} is configured twice", r.robot),
                ));
            }
            if !self.cameras.iter().any(|c| c.robot == r.robot) {
                return Err(invalid(
                    key("robot"),
                    format!("{:?} is the robot of no camera", r.robot),
                ));
            }
            for (name, id) in [
                ("base_frame_id", r.base_frame_id()),
                ("map_frame_id", r.map_frame_id.as_str()),
            ] {
                if id.is_empty() || id.len() > 256 || id.chars().any(char::is_control) {
                    return Err(invalid(
                        key(name),
                        format!(
                            "must be 1 to 256 characters without control characters, got {id:?}"
                        ),
                    ));
                }
            }
            if r.tracks == TrackScope::PerRobot {
                let mut cams = self
                    .cameras
                    .iter()
                    .enumerate()
                    .filter(|(_, c)| c.robot == r.robot);
                let first = cams.next().map(|(_, c)| c.tracking);
                for (n, (j, c)) in cams.enumerate() {
                    if Some(c.tracking) != first {
                        return Err(invalid(
                            format!("cameras[{j}].tracking"),
                            format!(
                                "robot {:?} tracks per_robot: its cameras' tracking tables must \
                                 be equal",
                                r.robot
                            ),
                        ));
                    }
                    if n + 2 > crate::tracking::MAX_SOURCES {
                        return Err(invalid(
                            key("tracks"),
                            format!(
                                "per_robot takes at most {} cameras",
                                crate::tracking::MAX_SOURCES
                            ),
                        ));
                    }
                }
            }
            if r.base_frame_id() == r.map_frame_id {
                return Err(invalid(
                    key("map_frame_id"),
                    format!(
                        "must differ from the base's frame id {:?}",
                        r.base_frame_id()
                    ),
                ));
            }
            match &r.pose {
                None => {}
                Some(PoseSourceConfig::Zenoh { max_age_ms }) => {
                    check_positive(key("pose.max_age_ms"), *max_age_ms, 10_000.0)?;
                }
                Some(
                    PoseSourceConfig::Odometry { topic, max_age_ms }
                    | PoseSourceConfig::Tf { topic, max_age_ms },
                ) => {
                    TopicName::parse(topic)
                        .map_err(|e| invalid(key("pose.topic"), e.to_string()))?;
                    check_positive(key("pose.max_age_ms"), *max_age_ms, 10_000.0)?;
                }
            }
        }
        Ok(())
    }

    /// A robot's entry, when it has one.
    pub fn robot(&self, robot: &str) -> Option<&RobotConfig> {
        self.robots.iter().find(|r| r.robot == robot)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::PoseMode;

    const MINIMAL: &str = r#"
[[cameras]]
robot = "r1"
camera = "front"
source = { type = "recorded", dataset = "data" }
"#;

    #[test]
    fn foxglove_and_images_are_checked() {
        let c = DaemonConfig::from_toml(MINIMAL).unwrap();
        assert_eq!(c.foxglove, None);
        assert_eq!(c.images, ImagesConfig::default());
        let text = format!(
            "[foxglove]\nlisten = \"127.0.0.1:8765\"\n[images]\nrate_hz = 2\npublish = true\n{MINIMAL}"
        );
        let c = DaemonConfig::from_toml(&text).unwrap();
        assert_eq!(c.foxglove.unwrap().addr().unwrap().port(), 8765);
        assert!(c.images.publish);
        for (bad, key) in [
            ("[foxglove]\nlisten = \"localhost\"", "foxglove.listen"),
            ("[images]\nrate_hz = 31", "images.rate_hz"),
            ("[images]\njpeg_quality = 0", "images.jpeg_quality"),
            ("[images]\nmax_bytes = 10", "images.max_bytes"),
            ("[images]\nsize = 10", "size"),
        ] {
            let e = DaemonConfig::from_toml(&format!("{bad}\n{MINIMAL}")).unwrap_err();
            assert!(e.to_string().contains(key), "{bad}: {e}");
        }
    }

    #[test]
    fn ros2_sources_and_outputs_are_typed_and_checked() {
        let ros2 = MINIMAL
            .replace(
                "camera = \"front\"",
                "camera = \"front\"\ndetector = \"m.onnx\"",
            )
            .replace(
                "{ type = \"recorded\", dataset = \"data\" }",
                "{ type = \"ros2\" }",
            );
        let c = DaemonConfig::from_toml(&ros2).unwrap();
        assert_eq!(c.ros2, Ros2Config::default());
        assert_eq!(c.ros2.distro, Distro::Jazzy);
        assert_eq!(
            c.cameras[0].source,
            SourceConfig::Ros2(CameraTopics::default())
        );
        assert!(!c.cameras[0].ros2_output.enabled);
        assert_eq!(
            c.cameras[0]
                .ros2_output
                .topic_name("robot-1", "front")
                .unwrap()
                .as_str(),
            "/robot_1/front/detections_3d"
        );
        let text = format!(
            "[ros2]\ndomain_id = 7\ndistro = \"humble\"\n{ros2}[cameras.ros2_output]\nenabled = true\n\
             topic = \"/fleet/dets\"\nframe_id = \"cam\"\n"
        );
        let c = DaemonConfig::from_toml(&text).unwrap();
        assert_eq!((c.ros2.domain_id, c.ros2.distro), (7, Distro::Humble));
        assert_eq!(c.cameras[0].ros2_output.frame_id.as_deref(), Some("cam"));
        let bag = ros2.replace(
            "{ type = \"ros2\" }",
            "{ type = \"bag\", path = \"run.mcap\", rgb_topic = \"/c\", rate_hz = 5, loop = true }",
        );
        match &DaemonConfig::from_toml(&bag).unwrap().cameras[0].source {
            SourceConfig::Bag(b) => {
                assert_eq!(
                    (b.rgb_topic.as_str(), b.rate_hz, b.looping),
                    ("/c", Some(5.0), true)
                );
                assert_eq!(b.depth_topic, default_depth_topic());
            }
            other => panic!("{other:?}"),
        }
        for (bad, key) in [
            (
                ros2.replace("\"ros2\" }", "\"ros2\", rgb_topic = \"camera\" }"),
                "source.rgb_topic",
            ),
            (
                ros2.replace("\"ros2\" }", "\"ros2\", depth = \"/d\" }"),
                "depth",
            ),
            (
                ros2.replace("\"ros2\" }", "\"ros2\", stamp_tolerance_ms = 0 }"),
                "source.stamp_tolerance_ms",
            ),
            (bag.replace("rate_hz = 5", "rate_hz = 0"), "source.rate_hz"),
            (format!("[ros2]\ndomain_id = 300\n{ros2}"), "ros2.domain_id"),
            (format!("[ros2]\ndistro = \"iron\"\n{ros2}"), "iron"),
            (
                format!("{ros2}[cameras.ros2_output]\ntopic = \"/a b\"\n"),
                "ros2_output.topic",
            ),
            (
                format!("{ros2}[cameras.ros2_output]\nframe_id = \"\"\n"),
                "ros2_output.frame_id",
            ),
            (
                ros2.replace("detector = \"m.onnx\"\n", ""),
                "cameras[0].detector",
            ),
        ] {
            let e = DaemonConfig::from_toml(&bad).unwrap_err();
            assert!(e.to_string().contains(key), "{bad}: {e}");
        }
    }

    #[test]
    fn output_frames_and_robots_are_typed_and_checked() {
        let c = DaemonConfig::from_toml(MINIMAL).unwrap();
        assert_eq!(c.cameras[0].output_frame, CoordinateFrame::Camera);
        assert!(c.robots.is_empty());
        let text = MINIMAL.replace(
            "camera = \"front\"",
            "camera = \"front\"\noutput_frame = \"map\"",
        ) + "[[robots]]\nrobot = \"r1\"\nbase_frame_id = \"r1/base_link\"\n\
             pose = { type = \"odometry\", topic = \"/r1/odom\", max_age_ms = 50 }\n";
        let c = DaemonConfig::from_toml(&text).unwrap();
        assert_eq!(c.cameras[0].output_frame, CoordinateFrame::Map);
        let r = c.robot("r1").unwrap();
        assert_eq!(
            (r.base_frame_id(), r.map_frame_id.as_str()),
            ("r1/base_link", "map")
        );
        assert_eq!(
            r.pose,
            Some(PoseSourceConfig::Odometry {
                topic: "/r1/odom".into(),
                max_age_ms: 50.0
            })
        );
        assert_eq!(
            r.pose.as_ref().unwrap().max_age(),
            std::time::Duration::from_millis(50)
        );
        let tf = format!("{MINIMAL}[[robots]]\nrobot = \"r1\"\npose = {{ type = \"tf\" }}\n");
        assert_eq!(
            DaemonConfig::from_toml(&tf).unwrap().robots[0].pose,
            Some(PoseSourceConfig::Tf {
                topic: "/tf".into(),
                max_age_ms: 200.0
            })
        );
        let zenoh = format!("{MINIMAL}[[robots]]\nrobot = \"r1\"\npose = {{ type = \"zenoh\" }}\n");
        let c = DaemonConfig::from_toml(&zenoh).unwrap();
        assert_eq!(c.robots[0].base_frame_id(), "r1");
        assert_eq!(
            c.robots[0].pose,
            Some(PoseSourceConfig::Zenoh { max_age_ms: 200.0 })
        );
        for (bad, key) in [
            (text.replace("\"map\"", "\"world\""), "world"),
            (
                text.replace("\"r1\"\nbase", "\"r2\"\nbase"),
                "robots[0].robot",
            ),
            (text.replace("/r1/odom", "r1 odom"), "robots[0].pose.topic"),
            (
                text.replace("max_age_ms = 50", "max_age_ms = 0"),
                "robots[0].pose.max_age_ms",
            ),
            (text.replace("r1/base_link", ""), "robots[0].base_frame_id"),
            (
                text.replace("r1/base_link", "map"),
                "robots[0].map_frame_id",
            ),
            (
                format!("{text}[[robots]]\nrobot = \"r1\"\n"),
                "robots[1].robot",
            ),
            (text.replace("\"odometry\"", "\"gps\""), "gps"),
            (
                text.replace(
                    "\"odometry\", topic = \"/r1/odom\"",
                    "\"tf\", topic = \"tf x\"",
                ),
                "robots[0].pose.topic",
            ),
            (
                MINIMAL.replace("camera = \"front\"", "camera = \"pose\""),
                "cameras[0].camera",
            ),
        ] {
            let e = DaemonConfig::from_toml(&bad).unwrap_err();
            assert!(e.to_string().contains(key), "{bad}: {e}");
        }
    }

    #[test]
    fn a_robot_tracks_per_camera_unless_told_per_robot_and_then_with_one_table() {
        let c = DaemonConfig::from_toml(&format!("{MINIMAL}[[robots]]\nrobot = \"r1\"\n")).unwrap();
        assert_eq!(c.robots[0].tracks, TrackScope::PerCamera);
        let two = format!(
            "{MINIMAL}{}[[robots]]\nrobot = \"r1\"\ntracks = \"per_robot\"\n",
            MINIMAL.replace("\"front\"", "\"back\"")
        );
        let c = DaemonConfig::from_toml(&two).unwrap();
        assert_eq!(c.robots[0].tracks, TrackScope::PerRobot);
        let unequal = two.replacen(
            "camera = \"back\"",
            "camera = \"back\"\ntracking = { gate_m = 2.0 }",
            1,
        );
        let e = DaemonConfig::from_toml(&unequal).unwrap_err().to_string();
        assert!(
            e.contains("cameras[1].tracking") && e.contains("per_robot"),
            "{e}"
        );
        // Per camera, the tables may differ.
        DaemonConfig::from_toml(&unequal.replace("per_robot", "per_camera")).unwrap();
        let e = DaemonConfig::from_toml(&two.replace("per_robot", "per_fleet")).unwrap_err();
        assert!(e.to_string().contains("per_fleet"), "{e}");
    }

    #[test]
    fn the_tracking_table_reaches_the_tracker_with_its_defaults() {
        // The tracker's share of the table, as the tracker sees it.
        let fields = |toml: &str| {
            let c = DaemonConfig::from_toml(toml).unwrap();
            let t = c.cameras[0].tracking.tracker().unwrap();
            (
                t.max_lost_s,
                t.standing_model,
                t.keep_tentative,
                t.reacquire_diag,
                t.size_gate_diag,
                t.vertical_weight,
                t.velocity_fit,
                t.hold_length_axis,
            )
        };
        assert_eq!(
            fields(MINIMAL),
            (3.0, true, true, 0.5, 1.0, 2.0, true, true)
        );
        let off = MINIMAL.replacen(
            "camera = \"front\"",
            "camera = \"front\"\ntracking = { standing_model = false, max_lost_s = 1.0, \
             keep_tentative = false, reacquire_diag = 0.0, size_gate_diag = 0.0, \
             vertical_weight = 1.0, velocity_fit = false, hold_length_axis = false }",
            1,
        );
        assert_eq!(
            fields(&off),
            (1.0, false, false, 0.0, 0.0, 1.0, false, false)
        );
        let e = DaemonConfig::from_toml(&off.replace("false", "\"no\"")).unwrap_err();
        assert!(e.to_string().contains("standing_model"), "{e}");
        for (key, good, bads) in [
            ("reacquire_diag", "0.0", &["-0.5", "11.0", "nan"][..]),
            ("size_gate_diag", "0.0", &["-0.5", "11.0", "nan"]),
            ("vertical_weight", "1.0", &["-0.5", "0.5", "11.0", "nan"]),
        ] {
            for bad in bads {
                let e = DaemonConfig::from_toml(
                    &off.replace(&format!("{key} = {good}"), &format!("{key} = {bad}")),
                )
                .unwrap_err();
                assert!(
                    e.to_string().contains(&format!("tracking.{key}")),
                    "{key} = {bad}: {e}"
                );
            }
        }
    }

    #[test]
    fn the_onnxruntime_library_reaches_the_detector() {
        assert_eq!(
            DaemonConfig::from_toml(MINIMAL)
                .unwrap()
                .onnxruntime_library,
            None
        );
        let text = format!("onnxruntime_library = \"/nonexistent/libonnxruntime.so\"\n{MINIMAL}");
        let c = DaemonConfig::from_toml(&text).unwrap();
        let lib = c.onnxruntime_library.as_deref();
        assert_eq!(
            lib,
            Some(std::path::Path::new("/nonexistent/libonnxruntime.so"))
        );
        // The model exists; the library does not: the error names the library, not the model.
        let model = concat!(env!("CARGO_MANIFEST_DIR"), "/models/tiny-detect.onnx");
        let err = crate::daemon::make_detector(model, None, None, None, lib)
            .err()
            .unwrap()
            .to_string();
        assert!(err.contains("/nonexistent/libonnxruntime.so"), "{err}");
    }

    #[test]
    fn yolo_thresholds_come_from_their_own_table_and_are_checked() {
        let onnx = format!(
            "{}yolo = {{ confidence = 0.4, iou = 0.5, class_aware_nms = false, class_confidence = {{ pallet = 0.6 }} }}\n",
            MINIMAL.replace(
                "camera = \"front\"",
                "camera = \"front\"\ndetector = \"m.onnx\"",
            )
        );
        let y = DaemonConfig::from_toml(&onnx).unwrap().cameras[0]
            .yolo
            .clone()
            .unwrap();
        assert_eq!((y.confidence, y.iou, y.class_aware_nms), (0.4, 0.5, false));
        assert_eq!(y.max_detections, 300);
        assert_eq!(y.class_confidence.get("pallet"), Some(&0.6));
        for (bad, named) in [
            ("confidence = 0.4", "confidence = 1.5"),
            ("iou = 0.5", "iou = -0.1"),
            ("pallet = 0.6", "pallet = 2"),
        ] {
            let e = DaemonConfig::from_toml(&onnx.replace(bad, named)).unwrap_err();
            let key = bad.split(' ').next().unwrap();
            assert!(e.to_string().contains("cameras[0].yolo."), "{e}");
            assert!(e.to_string().contains(key), "{e}");
        }
        let e = DaemonConfig::from_toml(&onnx.replace("iou = 0.5", "nms = 0.5")).unwrap_err();
        assert!(e.to_string().contains("nms"), "{e}");
        // Refused for the ground-truth detector, like the input size.
        let gt = format!("{MINIMAL}yolo = {{ confidence = 0.4 }}\n");
        let e = DaemonConfig::from_toml(&gt).unwrap_err();
        assert!(e.to_string().contains("cameras[0].yolo"), "{e}");
    }

    #[test]
    fn the_detector_input_size_is_a_key_of_its_own() {
        let onnx = MINIMAL.replace(
            "camera = \"front\"",
            "camera = \"front\"\ndetector = \"m.onnx\"",
        );
        assert_eq!(
            DaemonConfig::from_toml(&onnx).unwrap().cameras[0].detector_input_size,
            None
        );
        let with = |v: &str| {
            onnx.replace(
                "detector = ",
                &format!("detector_input_size = {v}\ndetector = "),
            )
        };
        let c = DaemonConfig::from_toml(&with("320")).unwrap();
        assert_eq!(
            c.cameras[0]
                .detector_input_size
                .map(InputSize::width_height),
            Some([320, 320])
        );
        let c = DaemonConfig::from_toml(&with("[640, 480]")).unwrap();
        assert_eq!(
            c.cameras[0]
                .detector_input_size
                .map(InputSize::width_height),
            Some([640, 480])
        );
        for bad in ["100", "8192", "[640, 0]", "\"big\""] {
            let e = DaemonConfig::from_toml(&with(bad)).unwrap_err();
            assert!(e.to_string().contains("detector_input_size"), "{bad}: {e}");
        }
        let gt = MINIMAL.replace(
            "camera = \"front\"",
            "camera = \"front\"\ndetector_input_size = 320",
        );
        let e = DaemonConfig::from_toml(&gt).unwrap_err();
        assert!(
            e.to_string().contains("cameras[0].detector_input_size"),
            "{e}"
        );
    }

    #[test]
    fn a_minimal_config_gets_the_documented_defaults() {
        let c = DaemonConfig::from_toml(MINIMAL).unwrap();
        assert_eq!(c.prefix, "hdf3d");
        assert_eq!(c.cameras[0].detector, "ground_truth");
        assert_eq!(c.cameras[0].settings, Settings::default());
        match &c.cameras[0].source {
            SourceConfig::Recorded {
                rate_hz,
                looping,
                split,
                ..
            } => {
                assert_eq!(*rate_hz, 10.0);
                assert!(!looping);
                assert_eq!(split, "test");
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_size_prior_with_footprints_is_read_from_toml_and_checked() {
        let prior = "[cameras.settings.sizes.pallet]\nlength_m = [1.2, 1.2, 1.2]\n\
                     width_m = [0.8, 0.8, 1.0]\nheight_m = [0.14, 0.144, 0.16]\n";
        let text = format!("{MINIMAL}{prior}footprints_m = [[1.2, 0.8], [1.2, 1.0, 0.144]]\n");
        let c = DaemonConfig::from_toml(&text).unwrap();
        let p = &c.cameras[0].settings.sizes["pallet"];
        assert_eq!(p.footprints_m.as_slice(), &[[1.2, 0.8], [1.2, 1.0]]);
        // A footprint's standard heights follow its sides.
        assert!(p.footprints_m.heights(0).is_empty());
        assert_eq!(p.footprints_m.heights(1), &[0.144]);
        // Left out: none (the other keys left out: false and 0).
        let c = DaemonConfig::from_toml(&format!("{MINIMAL}{prior}")).unwrap();
        assert!(c.cameras[0].settings.sizes["pallet"]
            .footprints_m
            .is_empty());
        for (bad, what) in [
            ("[[0.8, 0.6]]", "footprints_m"),
            ("[[1.2, 0.8, 0.1]]", "must lie within height_m"),
            (
                "[[1.2, 0.8, 0.14, 0.14, 0.15, 0.15, 0.16]]",
                "at most 4 heights",
            ),
            ("[[1.2]]", "invalid length 1"),
            (
                "[[1.2, 0.8], [1.2, 0.8], [1.2, 0.8], [1.2, 0.8], [1.2, 0.8], [1.2, 0.8], \
              [1.2, 0.8], [1.2, 0.8], [1.2, 0.8]]",
                "at most 8",
            ),
        ] {
            let text = format!("{MINIMAL}{prior}footprints_m = {bad}\n");
            let e = DaemonConfig::from_toml(&text).unwrap_err().to_string();
            assert!(e.contains(what), "{bad}: {e}");
        }
    }

    #[test]
    fn a_size_priors_motion_is_read_from_toml_and_checked() {
        let prior = "[cameras.settings.sizes.pallet]\nlength_m = [1.2, 1.2, 1.2]\n\
                     width_m = [0.8, 0.8, 1.0]\nheight_m = [0.14, 0.144, 0.16]\n";
        let motion = |text: &str| {
            DaemonConfig::from_toml(&format!("{MINIMAL}{prior}{text}"))
                .map(|c| c.cameras[0].settings.sizes["pallet"].motion)
        };
        use crate::geometry::ClassMotion;
        assert_eq!(
            motion("motion = \"drives\"\n").unwrap(),
            ClassMotion::Drives
        );
        assert_eq!(
            motion("motion = \"carried\"\n").unwrap(),
            ClassMotion::Carried
        );
        // Left out: nothing known (an entry replaces the class's default, carried).
        assert_eq!(motion("").unwrap(), ClassMotion::Any);
        let defaults = DaemonConfig::from_toml(MINIMAL).unwrap();
        let sizes = &defaults.cameras[0].settings.sizes;
        assert_eq!(sizes["pallet"].motion, ClassMotion::Carried);
        assert_eq!(sizes["forklift"].motion, ClassMotion::Drives);
        assert_eq!(sizes["pallet_truck"].motion, ClassMotion::Drives);
        let e = motion("motion = \"flies\"\n").unwrap_err().to_string();
        assert!(e.contains("flies") && e.contains("drives"), "{e}");
    }

    #[test]
    fn a_fixed_length_array_of_another_length_is_refused_not_cut() {
        // The `toml` crate leaves a fixed array's extra elements unread: without
        // `num::exact_array` the 9 below would be dropped and the config loaded.
        let prior = "[cameras.settings.sizes.pallet]\nlength_m = [1.2, 1.2, 1.2, 9]\n\
                     width_m = [0.8, 0.8, 1.0]\nheight_m = [0.14, 0.144, 0.16]\n";
        let e = DaemonConfig::from_toml(&format!("{MINIMAL}{prior}")).unwrap_err();
        let e = e.to_string();
        assert!(
            e.contains("more than 3 numbers") && e.contains("length_m"),
            "{e}"
        );
        for (bad, what) in [
            (
                "translation_m = [0.0, 0.0, 1.0, 2.0]",
                "more than 3 numbers",
            ),
            ("translation_m = [0.0, 1.0]", "invalid length 2"),
            ("rpy_deg = [0.0, 5.0, 0.0, 1.0]", "more than 3 numbers"),
        ] {
            let text = format!("{MINIMAL}[cameras.settings.mounting]\n{bad}\n");
            let e = DaemonConfig::from_toml(&text).unwrap_err().to_string();
            assert!(e.contains(what), "{bad}: {e}");
        }
        let good = format!("{MINIMAL}[cameras.settings.mounting]\nrpy_deg = [0.0, 5.0, 0.0]\n");
        let c = DaemonConfig::from_toml(&good).unwrap();
        assert_eq!(c.cameras[0].settings.mounting.rpy_deg, [0.0, 5.0, 0.0]);
        // A remote change (JSON) says the same.
        let change = serde_json::json!({"mounting": {"rpy_deg": [0.0, 5.0, 0.0, 1.0]}});
        let e = Settings::default().apply_change(&change, None).unwrap_err();
        assert!(e.to_string().contains("mounting"), "{e}");
    }

    #[test]
    fn unknown_and_invalid_keys_are_named() {
        let e = DaemonConfig::from_toml(&format!("{MINIMAL}colour = 3\n")).unwrap_err();
        assert!(e.to_string().contains("colour"), "{e}");
        let bad = MINIMAL.replace("dataset = \"data\"", "dataset = \"data\", rate = 3");
        let e = DaemonConfig::from_toml(&bad).unwrap_err();
        assert!(e.to_string().contains("rate"), "{e}");
        let bad = MINIMAL.replace("dataset = \"data\"", "dataset = \"data\", rate_hz = -1");
        let e = DaemonConfig::from_toml(&bad).unwrap_err();
        assert!(e.to_string().contains("cameras[0].source.rate_hz"), "{e}");
        let bad = format!("{MINIMAL}[cameras.settings.classes.pallet]\nresolution = 0\nmax_height_percentage = 5\nignore_bg = true\n");
        let e = DaemonConfig::from_toml(&bad).unwrap_err();
        assert!(
            e.to_string()
                .contains("cameras[0].settings.classes.pallet.resolution"),
            "{e}"
        );
        let bad = format!("{MINIMAL}[cameras.settings]\nmin_points = 0\n");
        let e = DaemonConfig::from_toml(&bad).unwrap_err();
        assert!(
            e.to_string().contains("cameras[0].settings.min_points"),
            "{e}"
        );
        let e = DaemonConfig::from_toml(&MINIMAL.replace("\"r1\"", "\"r/1\"")).unwrap_err();
        assert!(e.to_string().contains("cameras[0].robot"), "{e}");
    }

    #[test]
    fn a_change_merges_and_new_classes_start_from_the_default() {
        let s = Settings::default();
        let names: Vec<String> = ["pallet", "forklift"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let change =
            serde_json::json!({"classes": {"pallet": {"resolution": 10}}, "pose": "oriented"});
        let next = s.apply_change(&change, Some(&names)).unwrap();
        assert_eq!(next.classes["pallet"].resolution, 10.0);
        assert_eq!(
            next.classes["pallet"].max_height_percentage,
            s.default.max_height_percentage
        );
        assert_eq!(next.pose, PoseMode::Oriented);
        assert_eq!(next.default, s.default);
    }

    #[test]
    fn an_invalid_change_names_the_field() {
        let s = Settings::default();
        let names = vec!["pallet".to_string()];
        let cases = [
            (
                serde_json::json!({"classes": {"pallet": {"resolution": -1}}}),
                "classes.pallet.resolution",
            ),
            (
                serde_json::json!({"classes": {"pallet": {"colour": 1}}}),
                "classes.pallet.colour",
            ),
            (
                serde_json::json!({"classes": {"truck": {"resolution": 2}}}),
                "classes.truck",
            ),
            (serde_json::json!({"min_score": "high"}), "min_score"),
            (serde_json::json!({"min_score": 2.0}), "min_score"),
            (serde_json::json!({"min_points": 0}), "min_points"),
            (serde_json::json!({"min_points": 1}), "min_points"),
            (serde_json::json!({"pose": "sideways"}), "pose"),
            (serde_json::json!({"nope": 1}), "nope"),
            (serde_json::json!([1]), "(root)"),
            (
                serde_json::json!({"floor": {"mode": "laser"}}),
                "floor.mode",
            ),
            (
                serde_json::json!({"floor": {"margin_m": -0.1}}),
                "floor.margin_m",
            ),
            (
                serde_json::json!({"floor": {"pitch_deg": 10.0}}),
                "floor.pitch_deg",
            ),
            (
                serde_json::json!({"floor": {"height_m": 0.8}}),
                "floor.height_m",
            ),
            (
                serde_json::json!({"mounting": {"rpy_deg": [0, 95, 0]}}),
                "mounting.rpy_deg",
            ),
            (
                serde_json::json!({"mounting": {"translation_m": [0, 0, 0]}}),
                "mounting.translation_m",
            ),
            (
                serde_json::json!({"mounting": {"translation_m": [0, 1]}}),
                "mounting.translation_m",
            ),
            (
                serde_json::json!({"mounting": {"height_m": 1}}),
                "mounting.height_m",
            ),
            (
                serde_json::json!({"floor": {"classes": "pallet"}}),
                "floor.classes",
            ),
            (
                serde_json::json!({"floor": {"mode": "ransac", "classes": ["truck"]}}),
                "floor.classes",
            ),
            (
                serde_json::json!({"height_windows": {"truck": 0.2}}),
                "height_windows.truck",
            ),
            (
                serde_json::json!({"height_windows": {"pallet": -0.2}}),
                "height_windows.pallet",
            ),
            (
                serde_json::json!({"height_windows": {"pallet": "tall"}}),
                "height_windows.pallet",
            ),
        ];
        for (change, field) in cases {
            let e = s.apply_change(&change, Some(&names)).unwrap_err();
            assert_eq!(e.field, field, "{change}: {e}");
        }
    }

    #[test]
    fn floor_removal_is_off_by_default_and_changes_remotely() {
        let s = Settings::default();
        assert_eq!(s.floor.mode, FloorMode::Off);
        assert!(!s.floor.applies_to("forklift"));
        let names: Vec<String> = ["forklift", "pallet"].map(String::from).to_vec();
        let next = s
            .apply_change(
                &serde_json::json!({"floor": {"mode": "mounting", "classes": ["forklift"]},
                    "mounting": {"translation_m": [0.3, 0.0, 0.8], "rpy_deg": [0, 10, 0]}}),
                Some(&names),
            )
            .unwrap();
        assert!(next.floor.applies_to("forklift") && !next.floor.applies_to("pallet"));
        assert_eq!(next.mounting.translation_m, [0.3, 0.0, 0.8]);
        assert_eq!(next.mounting.rpy_deg, [0.0, 10.0, 0.0]);
        // The old keys are refused, pointing at the mounting; nothing is applied.
        let e = next
            .apply_change(
                &serde_json::json!({"min_score": 0.5, "floor": {"height_m": 1.2}}),
                Some(&names),
            )
            .unwrap_err();
        assert_eq!(e.field, "floor.height_m");
        assert!(e.reason.contains("mounting.translation_m"), "{e}");
        // In a config file too.
        let text =
            format!("{MINIMAL}[cameras.settings.floor]\nmode = \"mounting\"\npitch_deg = 5\n");
        let e = DaemonConfig::from_toml(&text).unwrap_err().to_string();
        assert!(
            e.contains("settings.floor.pitch_deg") && e.contains("mounting.rpy_deg"),
            "{e}"
        );
        let text = format!(
            "{MINIMAL}[cameras.settings.mounting]\ntranslation_m = [0.2, 0, 1.5]\nrpy_deg = [0, 20, 0]\n"
        );
        let m = DaemonConfig::from_toml(&text).unwrap().cameras[0]
            .settings
            .mounting;
        assert_eq!(
            (m.translation_m, m.rpy_deg),
            ([0.2, 0.0, 1.5], [0.0, 20.0, 0.0])
        );
        let bad = text.replace("1.5]", "-1]");
        let e = DaemonConfig::from_toml(&bad).unwrap_err().to_string();
        assert!(
            e.contains("cameras[0].settings.mounting.translation_m"),
            "{e}"
        );
        let windowed = s
            .apply_change(
                &serde_json::json!({"height_windows": {"pallet": 0.2}}),
                Some(&names),
            )
            .unwrap();
        assert_eq!(windowed.height_windows.get("pallet"), Some(&0.2));
        // With floor removal off, the default class list need not match the detector's.
        let other = vec!["person".to_string()];
        assert!(s
            .apply_change(&serde_json::json!({"min_score": 0.5}), Some(&other))
            .is_ok());
    }

    #[test]
    fn pairs_become_a_nested_change() {
        let v = change_from_pairs(&[
            "classes.pallet.resolution=10",
            "pose=oriented",
            "default.ignore_bg=false",
        ])
        .unwrap();
        assert_eq!(
            v,
            serde_json::json!({"classes": {"pallet": {"resolution": 10}}, "pose": "oriented", "default": {"ignore_bg": false}})
        );
        assert_eq!(
            change_from_pairs(&["floor.classes=[\"forklift\"]", "floor.mode=ransac"]).unwrap(),
            serde_json::json!({"floor": {"classes": ["forklift"], "mode": "ransac"}})
        );
        assert!(change_from_pairs(&["resolution"]).is_err());
        assert!(change_from_pairs(&["a..b=1"]).is_err());
    }

    /// Parsing untrusted config text: an error, or a config that written back as TOML parses
    /// to itself (the fuzz target `daemon_config` runs the same check for longer).
    fn check_config(text: &str) -> Result<(), proptest::test_runner::TestCaseError> {
        if let Ok(config) = DaemonConfig::from_toml(text) {
            let written = toml::to_string(&config).unwrap();
            let again = DaemonConfig::from_toml(&written).unwrap();
            proptest::prop_assert_eq!(again, config);
        }
        Ok(())
    }

    /// TOML values of every type, with the edge cases validation must catch.
    fn arb_toml_value() -> impl proptest::strategy::Strategy<Value = String> {
        use proptest::prelude::*;
        prop_oneof![
            Just("nan".to_string()),
            Just("-inf".to_string()),
            Just("-0.0".to_string()),
            Just("1e308".to_string()),
            Just("18446744073709551615".to_string()),
            Just("\"\"".to_string()),
            Just("\"a/b*\"".to_string()),
            Just("\"model.onnx\"".to_string()),
            Just("[]".to_string()),
            Just("{}".to_string()),
            Just("[640, 480, 1]".to_string()),
            any::<bool>().prop_map(|b| b.to_string()),
            any::<i64>().prop_map(|i| i.to_string()),
            any::<f64>().prop_map(|f| format!("{f:?}")),
            "[a-z_/*. ]{0,12}".prop_map(|s| format!("{s:?}")),
        ]
    }

    proptest::proptest! {
        #[test]
        fn arbitrary_text_is_parsed_or_refused(bytes in proptest::collection::vec(proptest::prelude::any::<u8>(), 0..400)) {
            check_config(&String::from_utf8_lossy(&bytes))?;
        }

        // The documented config with some values replaced by values of any type: the
        // validation paths, which random text rarely reaches.
        #[test]
        fn the_documented_config_with_values_replaced_is_parsed_or_refused(
            edits in proptest::collection::vec(
                (proptest::prelude::any::<proptest::sample::Index>(), arb_toml_value()),
                1..4,
            ),
        ) {
            let text = include_str!("../../deploy/hdf3d.toml");
            let mut lines: Vec<String> = text.lines().map(String::from).collect();
            let assignments: Vec<usize> = (0..lines.len())
                .filter(|&i| !lines[i].starts_with('#') && lines[i].contains(" = "))
                .collect();
            for (at, value) in &edits {
                let i = assignments[at.index(assignments.len())];
                let key = lines[i].split(" = ").next().unwrap_or_default().to_string();
                lines[i] = format!("{key} = {value}");
            }
            check_config(&lines.join("\n"))?;
        }

        // A remote change as the config queryable receives it: payload bytes parsed as JSON and
        // merged; refused with a field, or accepted as valid settings that round-trip.
        #[test]
        fn arbitrary_change_payloads_are_applied_or_refused(bytes in proptest::collection::vec(proptest::prelude::any::<u8>(), 0..300)) {
            if let Ok(change) = serde_json::from_slice::<serde_json::Value>(&bytes) {
                check_change(&change)?;
            }
        }

        #[test]
        fn structured_changes_are_applied_or_refused(change in arb_change()) {
            check_change(&change)?;
        }

        #[test]
        fn arbitrary_pairs_become_a_change_or_an_error(pairs in proptest::collection::vec("[a-z_.=\\[\\]\"{},0-9-]{0,24}", 0..5)) {
            if let Ok(change) = change_from_pairs(&pairs) {
                proptest::prop_assert!(change.is_object());
                check_change(&change)?;
            }
        }
    }

    /// An accepted change gives settings that are valid, survive their JSON round trip and are
    /// a no-op when applied to themselves.
    fn check_change(
        change: &serde_json::Value,
    ) -> Result<(), proptest::test_runner::TestCaseError> {
        let names: Vec<String> = ["forklift", "pallet", "pallet_truck"]
            .map(String::from)
            .to_vec();
        let _ = Settings::default().apply_change(change, None);
        if let Ok(next) = Settings::default().apply_change(change, Some(&names)) {
            proptest::prop_assert!(next.validate(Some(&names)).is_ok());
            let as_json = serde_json::to_value(&next).unwrap();
            let back: Settings = serde_json::from_value(as_json.clone()).unwrap();
            proptest::prop_assert_eq!(&back, &next);
            proptest::prop_assert_eq!(next.apply_change(&as_json, Some(&names)).unwrap(), next);
        }
        Ok(())
    }

    /// JSON changes built from the settings' own keys (and a few others), with leaves of any
    /// JSON type.
    fn arb_change() -> impl proptest::strategy::Strategy<Value = serde_json::Value> {
        use proptest::prelude::*;
        let leaf = prop_oneof![
            Just(serde_json::Value::Null),
            any::<bool>().prop_map(serde_json::Value::from),
            any::<i64>().prop_map(serde_json::Value::from),
            any::<f64>().prop_map(serde_json::Value::from),
            Just(serde_json::json!(1e300)),
            Just(serde_json::json!(-0.0)),
            Just(serde_json::json!("ransac")),
            Just(serde_json::json!("oriented")),
            Just(serde_json::json!(["forklift", "crate"])),
            "[a-z]{0,6}".prop_map(serde_json::Value::from),
        ];
        let key = prop_oneof![
            Just("pose"),
            Just("min_score"),
            Just("min_points"),
            Just("default"),
            Just("classes"),
            Just("pallet"),
            Just("crate"),
            Just("floor"),
            Just("mode"),
            Just("height_m"),
            Just("pitch_deg"),
            Just("margin_m"),
            Just("mounting"),
            Just("translation_m"),
            Just("rpy_deg"),
            Just("height_windows"),
            Just("resolution"),
            Just("max_height_percentage"),
            Just("ignore_bg"),
            Just("x"),
        ];
        leaf.prop_recursive(4, 32, 4, move |inner| {
            proptest::collection::btree_map(key.clone(), inner, 0..4).prop_map(|m| {
                serde_json::Value::Object(m.into_iter().map(|(k, v)| (k.to_string(), v)).collect())
            })
        })
    }
}
