//! `hdf3d status ROBOT/CAMERA`: prints the camera's status (frames in / out / dropped, fps,
//! latency per stage, uptime, model, last error) as JSON.

use std::time::Duration;

use super::watch::{runtime, ClientArgs};
use crate::transport::keys::parse_target;

/// Arguments of `hdf3d status`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The camera, as ROBOT/CAMERA.
    pub target: String,
    /// Seconds to wait for the reply.
    #[arg(long, default_value_t = 5.0)]
    pub timeout: f64,
    #[command(flatten)]
    pub client: ClientArgs,
}

/// Runs `hdf3d status`.
pub fn run(args: Args) -> anyhow::Result<()> {
    runtime()?.block_on(async {
        let (robot, camera) = parse_target(&args.target)?;
        let key = args.client.keys()?.status(&robot, &camera)?;
        let session = args.client.open().await?;
        let reply = query(&session, &key, None, args.timeout).await;
        let _ = session.close().await;
        println!("{}", pretty(&reply?));
        Ok(())
    })
}

/// Pretty-prints a JSON text, or returns it unchanged if it is not JSON.
pub fn pretty(text: &str) -> String {
    serde_json::from_str::<serde_json::Value>(text)
        .ok()
        .and_then(|v| serde_json::to_string_pretty(&v).ok())
        .unwrap_or_else(|| text.to_string())
}

/// Sends one query (with an optional payload) and returns the first reply's payload as text;
/// an error reply is an error carrying its message ([`crate::transport::client::query`], with
/// the command line's timeout in seconds).
pub async fn query(
    session: &zenoh::Session,
    key: &str,
    payload: Option<String>,
    timeout_s: f64,
) -> anyhow::Result<String> {
    let timeout = Duration::try_from_secs_f64(timeout_s.clamp(0.1, 3600.0))
        .map_err(|_| anyhow::anyhow!("--timeout {timeout_s}: not a number of seconds"))?;
    Ok(crate::transport::client::query(session, key, payload, timeout).await?)
}
