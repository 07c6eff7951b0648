//! `hdf3d detect`.

/// Arguments of `hdf3d detect`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs `hdf3d detect`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("hdf3d detect is not built yet")
}
