//! `hdf3d status`.

/// Arguments of `hdf3d status`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs `hdf3d status`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("hdf3d status is not built yet")
}
