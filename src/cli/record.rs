//! `hdf3d record --out FILE.mcap [--images] [--duration S] [--count N]`: subscribes to every
//! camera's detections (and, with `--images`, its JPEG images) over Zenoh and writes them into
//! an MCAP file on the same Foxglove topics and schemas as the live view (`crate::viz`), so a
//! run can be replayed in Foxglove later. Ends at `--duration`, `--count` detection frames, or
//! SIGINT / SIGTERM, and closes the file properly in each case.

use std::collections::HashSet;
use std::path::PathBuf;
use std::time::Duration;

use anyhow::Context as _;

use super::watch::{classes_from_status, runtime, ClassTables, ClientArgs};
use crate::transport::client::FrameSubscriber;
use crate::viz::channels::Fleet;

/// Arguments of `hdf3d record`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The MCAP file to write (replaced if it exists).
    #[arg(long)]
    pub out: PathBuf,
    /// Also record the cameras' images (daemons publish them with `images.publish = true` or
    /// `hdf3d run --publish-images`).
    #[arg(long)]
    pub images: bool,
    /// Stop after this many seconds.
    #[arg(long)]
    pub duration: Option<f64>,
    /// Stop after this many detection frames.
    #[arg(long)]
    pub count: Option<u64>,
    #[command(flatten)]
    pub client: ClientArgs,
}

/// Runs `hdf3d record`.
pub fn run(args: Args) -> anyhow::Result<()> {
    runtime()?.block_on(record(args))
}

async fn record(args: Args) -> anyhow::Result<()> {
    let keys = args.client.keys()?;
    let deadline = args
        .duration
        .map(|d| {
            Duration::try_from_secs_f64(d)
                .map_err(|_| anyhow::anyhow!("--duration {d}: not a number of seconds"))
        })
        .transpose()?;
    let ctx = foxglove::Context::new();
    let mcap = ctx
        .mcap_writer()
        .create_new_buffered_file(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let session = args.client.open().await?;
    let frames = FrameSubscriber::declare(&session, &keys.all_detections()).await?;
    let images = if args.images {
        Some(FrameSubscriber::declare(&session, &keys.all_images()).await?)
    } else {
        None
    };
    tracing::info!(
        "recording {}{} to {}",
        keys.all_detections(),
        if args.images { " and images" } else { "" },
        args.out.display()
    );
    let sleep = tokio::time::sleep(deadline.unwrap_or(Duration::from_secs(u64::MAX / 4)));
    tokio::pin!(sleep);
    let shutdown = super::run::shutdown_signal();
    tokio::pin!(shutdown);
    let mut fleet = Fleet::new(&ctx);
    let mut tables = ClassTables::default();
    let mut asked: HashSet<(String, String)> = HashSet::new();
    let (mut n_frames, mut n_images, mut bad) = (0u64, 0u64, 0u64);
    loop {
        tokio::select! {
            _ = &mut sleep => break,
            _ = &mut shutdown => break,
            s = frames.recv() => {
                let Some((key, payload)) = s else { break };
                match crate::wire::decode_frame(&payload) {
                    Ok(frame) => {
                        let cam = (frame.robot.clone(), frame.camera.clone());
                        if !tables.knows(&frame) && frame.class_names.is_empty() && asked.insert(cam) {
                            if let Some(names) = classes_from_status(&session, &keys, &frame).await {
                                tables.set(&frame.robot, &frame.camera, names);
                            }
                        }
                        let classes = tables.update(&frame).to_vec();
                        fleet.camera(&frame.robot, &frame.camera).log_detections(&frame, &classes);
                        n_frames += 1;
                        tracing::trace!(%key, seq = frame.seq, "frame recorded");
                        if args.count.is_some_and(|n| n_frames >= n) {
                            break;
                        }
                    }
                    Err(e) => {
                        bad += 1;
                        tracing::warn!(%key, "undecodable frame not recorded: {e}");
                    }
                }
            }
            s = async { images.as_ref()?.recv().await }, if images.is_some() => {
                let Some((key, payload)) = s else { break };
                match crate::wire::decode_image(&payload) {
                    Ok(img) => {
                        fleet.camera(&img.robot, &img.camera).log_image(
                            img.capture_time_ns,
                            img.width,
                            img.height,
                            &img.jpeg,
                            img.intrinsics.as_ref(),
                        );
                        n_images += 1;
                    }
                    Err(e) => {
                        bad += 1;
                        tracing::warn!(%key, "undecodable image not recorded: {e}");
                    }
                }
            }
        }
    }
    let _ = frames.undeclare().await;
    if let Some(i) = images {
        let _ = i.undeclare().await;
    }
    let _ = session.close().await;
    mcap.close()
        .with_context(|| format!("closing {}", args.out.display()))?;
    println!(
        "recorded {n_frames} detection frames and {n_images} images of {} cameras to {}{}",
        fleet.len(),
        args.out.display(),
        if bad > 0 {
            format!(" ({bad} undecodable messages left out)")
        } else {
            String::new()
        }
    );
    Ok(())
}
