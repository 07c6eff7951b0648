//! `hdf3d config get ROBOT/CAMERA` and `hdf3d config set ROBOT/CAMERA key=value ...`: read or
//! change a camera's remotely changeable settings (for example
//! `classes.pallet.resolution=10`). The daemon validates the whole change, applies it from the
//! next frame, persists it and replies the new config; an invalid change is refused naming the
//! field and nothing changes.

use super::status::{pretty, query};
use super::watch::{runtime, ClientArgs};
use crate::daemon::config::change_from_pairs;
use crate::transport::keys::parse_target;

/// Arguments of `hdf3d config`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    pub action: Action,
}

/// What every `config` action takes besides its own arguments.
#[derive(Debug, clap::Args)]
pub struct Common {
    #[command(flatten)]
    pub client: ClientArgs,
    /// Seconds to wait for the reply.
    #[arg(long, default_value_t = 5.0)]
    pub timeout: f64,
}

#[derive(Debug, clap::Subcommand)]
pub enum Action {
    /// Print the camera's config as JSON.
    Get {
        /// The camera, as ROBOT/CAMERA.
        target: String,
        #[command(flatten)]
        common: Common,
    },
    /// Change settings: key=value pairs, dotted keys for nested fields.
    Set {
        /// The camera, as ROBOT/CAMERA.
        target: String,
        /// For example classes.pallet.resolution=10 pose=oriented min_score=0.5.
        #[arg(required = true)]
        changes: Vec<String>,
        #[command(flatten)]
        common: Common,
    },
}

/// Runs `hdf3d config`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let (target, payload, common) = match &args.action {
        Action::Get { target, common } => (target, None, common),
        Action::Set {
            target,
            changes,
            common,
        } => (
            target,
            Some(
                change_from_pairs(changes)
                    .map_err(|e| anyhow::anyhow!("{e}"))?
                    .to_string(),
            ),
            common,
        ),
    };
    let (robot, camera) = parse_target(target)?;
    let key = common.client.keys()?.config(&robot, &camera)?;
    runtime()?.block_on(async {
        let session = common.client.open().await?;
        let reply = query(&session, &key, payload, common.timeout).await;
        let _ = session.close().await;
        println!("{}", pretty(&reply?));
        Ok(())
    })
}
