//! `hdf3d dashboard --listen 127.0.0.1:8080 [--connect ENDPOINT]`: the fleet dashboard in the
//! browser (`crate::dashboard`), until SIGINT / SIGTERM.

use std::net::SocketAddr;

use super::watch::{runtime, ClientArgs};

/// Arguments of `hdf3d dashboard`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// HOST:PORT to serve the page on (port 0: any free port).
    #[arg(long, default_value = "127.0.0.1:8080")]
    pub listen: SocketAddr,
    #[command(flatten)]
    pub client: ClientArgs,
}

/// Runs `hdf3d dashboard`.
pub fn run(args: Args) -> anyhow::Result<()> {
    runtime()?.block_on(async {
        let keys = args.client.keys()?;
        let bound = crate::dashboard::bind(args.listen).await?;
        let session = args.client.open().await?;
        // The address on stdout: scripts (make demo, the tests) read it from here.
        println!("dashboard on http://{}/", bound.addr());
        bound
            .serve(session.clone(), keys, super::run::shutdown_signal())
            .await?;
        let _ = session.close().await;
        Ok(())
    })
}
