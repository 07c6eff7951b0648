//! `hdf3d run --config FILE.toml`, or a one-camera quick start: a BOP recording
//! (`--dataset DIR [--scene N] [--detector ground_truth|MODEL.onnx] [--rate HZ] [--loop]`), a live
//! ROS 2 camera over rmw_zenoh (`--ros2 [--rgb-topic T --depth-topic T --info-topic T]
//! [--domain N] --detector MODEL.onnx [--connect tcp/127.0.0.1:7447]`) or a rosbag2 MCAP file
//! (`--bag FILE.mcap [topics] [--rate HZ] [--loop]`), the last two publishing
//! `vision_msgs/Detection3DArray` too; any of them with `--foxglove ADDR` (the live Foxglove
//! view) and `--publish-images` (JPEGs over Zenoh for `hdf3d record --images`). Runs the daemon
//! until SIGINT / SIGTERM (or until every non-looping source has ended).

use std::path::PathBuf;

use anyhow::Context;

use crate::daemon::config::{
    BagConfig, CameraConfig, CameraTopics, DaemonConfig, Distro, FoxgloveConfig, Ros2Config,
    Ros2Output, Settings, SourceConfig,
};
use crate::transport::SessionOptions;

/// Arguments of `hdf3d run`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The daemon's TOML config (every key is documented in deploy/hdf3d.toml).
    #[arg(long, conflicts_with_all = ["dataset", "ros2", "bag"])]
    pub config: Option<PathBuf>,
    /// Quick start: play this BOP recording as one camera.
    #[arg(long, required_unless_present_any = ["config", "ros2", "bag"], conflicts_with_all = ["ros2", "bag"])]
    pub dataset: Option<PathBuf>,
    /// Quick start: a live ROS 2 camera (its driver's topics over rmw_zenoh; connect to the
    /// robot's rmw_zenohd router with --connect).
    #[arg(long, conflicts_with = "bag")]
    pub ros2: bool,
    /// Quick start: play this rosbag2 MCAP file (at the recorded pace unless --rate).
    #[arg(long, value_name = "FILE.mcap")]
    pub bag: Option<PathBuf>,
    /// The colour image topic (--ros2, --bag).
    #[arg(long, default_value = "/camera/camera/color/image_raw")]
    pub rgb_topic: String,
    /// The depth topic, aligned to colour: 16UC1 millimetres or 32FC1 metres (--ros2, --bag).
    #[arg(
        long,
        default_value = "/camera/camera/aligned_depth_to_color/image_raw"
    )]
    pub depth_topic: String,
    /// The camera info topic (--ros2, --bag).
    #[arg(long, default_value = "/camera/camera/color/camera_info")]
    pub info_topic: String,
    /// The ROS 2 domain id (ROS_DOMAIN_ID).
    #[arg(long, default_value_t = 0)]
    pub domain: u32,
    /// The ROS 2 distribution of the robot's rmw_zenoh (type hashes in every key).
    #[arg(long, value_enum, default_value = "jazzy")]
    pub distro: DistroArg,
    /// Scene id (default: the first scene of the split).
    #[arg(long)]
    pub scene: Option<u32>,
    /// Split directory of the recording.
    #[arg(long, default_value = "test")]
    pub split: String,
    /// `ground_truth` or the path of a YOLO .onnx model.
    #[arg(long, default_value = "ground_truth")]
    pub detector: String,
    #[arg(long, default_value = "robot-1")]
    pub robot: String,
    #[arg(long, default_value = "front")]
    pub camera: String,
    /// Playback rate, frames per second (default 10 for --dataset, the recorded pace for --bag).
    #[arg(long)]
    pub rate: Option<f64>,
    /// Start the recording over at its end.
    #[arg(long = "loop")]
    pub looping: bool,
    /// Key prefix.
    #[arg(long, default_value = "hdf3d")]
    pub prefix: String,
    /// Where remote config changes are persisted.
    #[arg(long, default_value = "hdf3d-state.json")]
    pub state_file: PathBuf,
    /// Zenoh endpoint to listen on (repeatable; default tcp/127.0.0.1:7447).
    #[arg(long)]
    pub listen: Vec<String>,
    /// Zenoh endpoint to connect to, e.g. a router (repeatable).
    #[arg(long)]
    pub connect: Vec<String>,
    /// A zenoh json5 config file (client / router mode, TLS, user-password authentication).
    #[arg(long)]
    pub zenoh_config: Option<PathBuf>,
    /// Serve the live Foxglove view on HOST:PORT, e.g. 127.0.0.1:8765 (overrides the config
    /// file's `foxglove.listen`).
    #[arg(long, value_name = "ADDR")]
    pub foxglove: Option<String>,
    /// Publish JPEGs of the colour images over Zenoh (`images.publish`), for `hdf3d record
    /// --images`.
    #[arg(long)]
    pub publish_images: bool,
    /// The quick start camera's pose mode (`settings.pose`; default amodal, paper is the
    /// paper's).
    #[arg(long, value_enum)]
    pub pose: Option<super::eval::PoseArg>,
}

impl Args {
    /// The daemon config these arguments describe.
    pub fn to_config(&self) -> anyhow::Result<DaemonConfig> {
        let mut config = self.base_config()?;
        if let Some(listen) = &self.foxglove {
            config.foxglove = Some(FoxgloveConfig {
                listen: listen.clone(),
            });
        }
        config.images.publish |= self.publish_images;
        config.validate()?;
        Ok(config)
    }

    fn base_config(&self) -> anyhow::Result<DaemonConfig> {
        if let Some(path) = &self.config {
            return Ok(DaemonConfig::from_file(path)?);
        }
        let topics = CameraTopics {
            rgb_topic: self.rgb_topic.clone(),
            depth_topic: self.depth_topic.clone(),
            info_topic: self.info_topic.clone(),
            ..CameraTopics::default()
        };
        let source = if self.ros2 {
            SourceConfig::Ros2(topics)
        } else if let Some(path) = &self.bag {
            SourceConfig::Bag(BagConfig {
                path: path.clone(),
                rgb_topic: topics.rgb_topic,
                depth_topic: topics.depth_topic,
                info_topic: topics.info_topic,
                stamp_tolerance_ms: topics.stamp_tolerance_ms,
                rate_hz: self.rate,
                looping: self.looping,
            })
        } else {
            SourceConfig::Recorded {
                dataset: self.dataset.clone().context(
                    "one of --config FILE, --dataset DIR, --ros2 or --bag FILE is needed",
                )?,
                split: self.split.clone(),
                scene: self.scene,
                rate_hz: self.rate.unwrap_or(10.0),
                looping: self.looping,
            }
        };
        let ros2_output = Ros2Output {
            enabled: self.ros2 || self.bag.is_some(),
            ..Ros2Output::default()
        };
        let config = DaemonConfig {
            prefix: self.prefix.clone(),
            state_file: self.state_file.clone(),
            onnxruntime_library: None,
            zenoh: self.session_options(),
            foxglove: None,
            images: Default::default(),
            ros2: Ros2Config {
                domain_id: self.domain,
                distro: self.distro.into(),
            },
            cameras: vec![CameraConfig {
                robot: self.robot.clone(),
                camera: self.camera.clone(),
                detector: self.detector.clone(),
                detector_input_size: None,
                yolo: None,
                source,
                settings: Settings {
                    pose: self.pose.map_or(Settings::default().pose, Into::into),
                    ..Settings::default()
                },
                ros2_output,
                tracking: Default::default(),
                output_frame: Default::default(),
            }],
            robots: Vec::new(),
        };
        Ok(config)
    }
}

impl Args {
    /// The Zenoh endpoints. A live ROS 2 camera with none given joins the robot's ROS 2 graph
    /// the way rmw_zenoh's default session does: a peer connecting to the `rmw_zenohd` router
    /// on tcp/127.0.0.1:7447 and listening on a free loopback port.
    fn session_options(&self) -> SessionOptions {
        let given = |v: &Vec<String>| (!v.is_empty()).then(|| v.clone());
        let (mut listen, mut connect) = (given(&self.listen), given(&self.connect));
        if self.ros2 && listen.is_none() && connect.is_none() && self.zenoh_config.is_none() {
            listen = Some(vec!["tcp/127.0.0.1:0".to_string()]);
            connect = Some(vec![crate::transport::session::DEFAULT_LISTEN.to_string()]);
        }
        SessionOptions {
            config_file: self.zenoh_config.clone(),
            listen,
            connect,
        }
    }
}

/// `--distro`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum DistroArg {
    Humble,
    Jazzy,
}

impl From<DistroArg> for Distro {
    fn from(d: DistroArg) -> Self {
        match d {
            DistroArg::Humble => Distro::Humble,
            DistroArg::Jazzy => Distro::Jazzy,
        }
    }
}

/// Completes on SIGINT or SIGTERM.
pub async fn shutdown_signal() {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{signal, SignalKind};
        match signal(SignalKind::terminate()) {
            Ok(mut term) => {
                tokio::select! {
                    _ = tokio::signal::ctrl_c() => {}
                    _ = term.recv() => {}
                }
            }
            Err(e) => {
                tracing::warn!("cannot listen for SIGTERM: {e}");
                let _ = tokio::signal::ctrl_c().await;
            }
        }
    }
    #[cfg(not(unix))]
    {
        let _ = tokio::signal::ctrl_c().await;
    }
}

/// Runs `hdf3d run`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let config = args.to_config()?;
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .context("starting the tokio runtime")?;
    rt.block_on(crate::daemon::run(config, shutdown_signal()))?;
    Ok(())
}
