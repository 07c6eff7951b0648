//! `hdf3d synth`.

/// Arguments of `hdf3d synth`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs `hdf3d synth`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("hdf3d synth is not built yet")
}
