//! `hdf3d eval`.

/// Arguments of `hdf3d eval`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs `hdf3d eval`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("hdf3d eval is not built yet")
}
