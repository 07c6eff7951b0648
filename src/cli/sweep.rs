//! `hdf3d sweep`.

/// Arguments of `hdf3d sweep`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs `hdf3d sweep`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("hdf3d sweep is not built yet")
}
