//! `hdf3d sweep`: the paper's parameter sensitivity grid (Table 2) on a recording with ground
//! truth, each frame read once for the whole grid.
//!
//! ```text
//! hdf3d sweep --dataset DIR [--split test] [--scenes 1,2] [--pose paper|oriented] [--json OUT]
//! ```

use std::path::PathBuf;

use anyhow::Context;

use super::eval::{eval_settings, PoseArg};
use crate::eval::{report, sweep, Selection};
use crate::recording::Dataset;

/// Arguments of `hdf3d sweep`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// BOP dataset root (with classes.json).
    #[arg(long)]
    pub dataset: PathBuf,
    /// Split to evaluate.
    #[arg(long, default_value = "test")]
    pub split: String,
    /// Scene ids, comma-separated (default: every scene of the split).
    #[arg(long, value_delimiter = ',')]
    pub scenes: Option<Vec<u32>>,
    /// 3D pose estimator.
    #[arg(long, value_enum, default_value_t = PoseArg::Paper)]
    pub pose: PoseArg,
    /// Only instances whose ground-truth centre is at most this many metres away (planar Z):
    /// a sensor's working range.
    #[arg(long = "max-depth")]
    pub max_depth: Option<f64>,
    /// Write the grid as JSON: {"pose": ..., "grid": [{"resolution", "max_height_percentage",
    /// "ignore_bg", "overall", "per_class"}, ...]}.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

/// Runs `hdf3d sweep`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let dataset = Dataset::open(&args.dataset)
        .with_context(|| format!("opening dataset {}", args.dataset.display()))?;
    let selection = Selection {
        split: args.split,
        scenes: args.scenes,
        max_depth_m: args.max_depth,
    };
    let base = eval_settings(args.pose);
    let (report, stats) = sweep::sweep(&dataset, &selection, &base, &sweep::paper_grid())?;
    println!(
        "{} scenes, {} frames, {} instances, pose {:?}",
        stats.scenes, stats.frames, stats.instances, base.pose
    );
    if let Some(d) = args.max_depth {
        println!(
            "{} instances beyond {d} m left out (--max-depth)",
            stats.skipped_beyond_depth
        );
    }
    print!("{}", report::sweep_table(&report));
    if let Some(path) = &args.json {
        super::eval::write_json(path, &report)?;
    }
    Ok(())
}
