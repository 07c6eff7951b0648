//! The `hdf3d` command line: one subcommand a module, each with its clap `Args` and a `run`.
//! This is the binary's edge: errors are `anyhow` here.

use clap::{Parser, Subcommand};

pub mod config;
pub mod dashboard;
pub mod detect;
pub mod eval;
pub mod record;
pub mod run;
pub mod status;
pub mod sweep;
pub mod synth;
pub mod watch;

/// hdf3d: 3D detection of logistics objects with a histogram depth filter.
#[derive(Debug, Parser)]
#[command(name = "hdf3d", version, about)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Evaluate the filter and pose on a BOP recording with ground truth (paper Tables 3, 5, 7).
    Eval(eval::Args),
    /// The paper's parameter sensitivity grid on a recording (paper Table 2).
    Sweep(sweep::Args),
    /// Generate synthetic warehouse recordings with exact ground truth.
    Synth(synth::Args),
    /// Run the 2D detector on one image.
    Detect(detect::Args),
    /// Run the edge daemon.
    Run(run::Args),
    /// Print detections published over Zenoh.
    Watch(watch::Args),
    /// Get or change a camera's configuration remotely.
    Config(config::Args),
    /// Print a camera's status.
    Status(status::Args),
    /// Record detections (and images) from Zenoh into an MCAP file for Foxglove.
    Record(record::Args),
    /// Serve the fleet dashboard to a browser.
    Dashboard(dashboard::Args),
}

impl Command {
    /// The log filter when `RUST_LOG` is not set: `info`; for the clients (`watch`, `config`,
    /// `status`) Zenoh's own crates log only errors, so that their output is the answer, not
    /// the session's INFO/WARN lines. `RUST_LOG` overrides it for every command.
    pub fn default_log_filter(&self) -> &'static str {
        match self {
            Command::Watch(_)
            | Command::Config(_)
            | Command::Status(_)
            | Command::Record(_)
            | Command::Dashboard(_) => "info,zenoh=error",
            _ => "info",
        }
    }

    /// Runs the chosen subcommand.
    pub fn run(self) -> anyhow::Result<()> {
        match self {
            Command::Eval(a) => eval::run(a),
            Command::Sweep(a) => sweep::run(a),
            Command::Synth(a) => synth::run(a),
            Command::Detect(a) => detect::run(a),
            Command::Run(a) => run::run(a),
            Command::Watch(a) => watch::run(a),
            Command::Config(a) => config::run(a),
            Command::Status(a) => status::run(a),
            Command::Record(a) => record::run(a),
            Command::Dashboard(a) => dashboard::run(a),
        }
    }
}
