//! `hdf3d run --config FILE.toml`, or the one-camera quick start
//! `hdf3d run --dataset DIR [--scene N] [--detector ground_truth|MODEL.onnx] [--robot R]
//! [--camera C] [--rate HZ] [--loop]`; either with `--foxglove ADDR` (the live Foxglove view)
//! and `--publish-images` (JPEGs over Zenoh for `hdf3d record --images`). Runs the daemon until SIGINT / SIGTERM (or until every
//! non-looping source has ended).

use std::path::PathBuf;

use anyhow::Context;

use crate::daemon::config::{CameraConfig, DaemonConfig, FoxgloveConfig, Settings, SourceConfig};
use crate::transport::SessionOptions;

/// Arguments of `hdf3d run`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The daemon's TOML config (every key is documented in deploy/hdf3d.toml).
    #[arg(long, conflicts_with = "dataset")]
    pub config: Option<PathBuf>,
    /// Quick start: play this BOP recording as one camera.
    #[arg(long, required_unless_present = "config")]
    pub dataset: Option<PathBuf>,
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
    /// Playback rate, frames per second.
    #[arg(long, default_value_t = 10.0)]
    pub rate: f64,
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
        let dataset = self
            .dataset
            .clone()
            .context("either --config FILE or --dataset DIR is needed")?;
        let config = DaemonConfig {
            prefix: self.prefix.clone(),
            state_file: self.state_file.clone(),
            onnxruntime_library: None,
            zenoh: SessionOptions {
                config_file: self.zenoh_config.clone(),
                listen: (!self.listen.is_empty()).then(|| self.listen.clone()),
                connect: (!self.connect.is_empty()).then(|| self.connect.clone()),
            },
            foxglove: None,
            images: Default::default(),
            cameras: vec![CameraConfig {
                robot: self.robot.clone(),
                camera: self.camera.clone(),
                detector: self.detector.clone(),
                detector_input_size: None,
                yolo: None,
                source: SourceConfig::Recorded {
                    dataset,
                    split: self.split.clone(),
                    scene: self.scene,
                    rate_hz: self.rate,
                    looping: self.looping,
                },
                settings: Settings {
                    pose: self.pose.map_or(Settings::default().pose, Into::into),
                    ..Settings::default()
                },
            }],
        };
        Ok(config)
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
