//! `hdf3d config`.

/// Arguments of `hdf3d config`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs `hdf3d config`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("hdf3d config is not built yet")
}
