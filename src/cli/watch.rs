//! `hdf3d watch`.

/// Arguments of `hdf3d watch`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs `hdf3d watch`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("hdf3d watch is not built yet")
}
