//! `hdf3d run`.

/// Arguments of `hdf3d run`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs `hdf3d run`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("hdf3d run is not built yet")
}
