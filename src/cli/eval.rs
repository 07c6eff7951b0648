//! `hdf3d eval`: the filter and the pose scored against a recording's ground truth (the paper's
//! Table 3). The command line is a contract other tools call:
//!
//! ```text
//! hdf3d eval --dataset DIR [--split test] [--scenes 1,2] --boxes gt
//!            [--params FILE.toml | --resolution R --height-pct P --ignore-bg true|false]
//!            [--pose paper|oriented] [--json OUT.json] [--dump-masks DIR]
//! ```

use std::path::PathBuf;

use anyhow::Context;

use crate::eval::{self, report, EvalConfig, Selection};
use crate::geometry::PoseMode;
use crate::hdf::{ClassParams, HdfParams};
use crate::recording::Dataset;

/// Where the regions of interest come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum BoxSource {
    /// Each ground-truth instance's `bbox_visib`.
    Gt,
    /// A 2D detector model's boxes.
    Model,
}

/// Arguments of `hdf3d eval`.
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
    /// Regions of interest: ground-truth boxes, or a detector model's.
    #[arg(long, value_enum)]
    pub boxes: BoxSource,
    /// Per-class filter parameters (TOML, the `ClassParams` shape: `[default]` and
    /// `[classes.NAME]` tables of resolution / max_height_percentage / ignore_bg).
    #[arg(long, conflicts_with_all = ["resolution", "height_pct", "ignore_bg"])]
    pub params: Option<PathBuf>,
    /// Histogram bins per metre, for every class (default 1).
    #[arg(long)]
    pub resolution: Option<f64>,
    /// Region-growing threshold in percent of the highest bin, for every class (default 5).
    #[arg(long = "height-pct")]
    pub height_pct: Option<f64>,
    /// Skip regions reaching the farthest bin, for every class (default true).
    #[arg(long = "ignore-bg", action = clap::ArgAction::Set)]
    pub ignore_bg: Option<bool>,
    /// 3D pose estimator.
    #[arg(long, value_enum, default_value_t = PoseMode::Paper)]
    pub pose: PoseMode,
    /// Write the metrics as JSON: {"overall": {...}, "per_class": {...}}.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write each kept mask to DIR/SCENE_ID/IMID_GTIDX.png (8-bit, full image, 255 = kept).
    #[arg(long = "dump-masks")]
    pub dump_masks: Option<PathBuf>,
}

/// The filter parameters from `--params FILE` or the single-set flags (defaults filled in from
/// the paper's best simulated setting, `HdfParams::default()`).
pub fn class_params(
    params: Option<&PathBuf>,
    resolution: Option<f64>,
    height_pct: Option<f64>,
    ignore_bg: Option<bool>,
) -> anyhow::Result<ClassParams> {
    let cp = match params {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading parameters {}", path.display()))?;
            toml::from_str::<ClassParams>(&text)
                .with_context(|| format!("parameters {}", path.display()))?
        }
        None => {
            let d = HdfParams::default();
            ClassParams::uniform(HdfParams {
                resolution: resolution.unwrap_or(d.resolution),
                max_height_percentage: height_pct.unwrap_or(d.max_height_percentage),
                ignore_bg: ignore_bg.unwrap_or(d.ignore_bg),
            })
        }
    };
    cp.validate()
        .map_err(|(class, e)| anyhow::anyhow!("filter parameters for {class}: {e}"))?;
    Ok(cp)
}

/// Writes `value` as pretty JSON to `path`.
pub fn write_json(path: &PathBuf, value: &impl serde::Serialize) -> anyhow::Result<()> {
    let mut text = serde_json::to_string_pretty(value)?;
    text.push('\n');
    std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))
}

/// Runs `hdf3d eval`.
pub fn run(args: Args) -> anyhow::Result<()> {
    if args.boxes == BoxSource::Model {
        anyhow::bail!(
            "--boxes model needs a 2D detector model (--model M.onnx), which this build does not \
             support yet; use --boxes gt"
        );
    }
    let params = class_params(
        args.params.as_ref(),
        args.resolution,
        args.height_pct,
        args.ignore_bg,
    )?;
    let dataset = Dataset::open(&args.dataset)
        .with_context(|| format!("opening dataset {}", args.dataset.display()))?;
    let config = EvalConfig {
        selection: Selection {
            split: args.split,
            scenes: args.scenes,
        },
        params,
        pose: args.pose,
        dump_masks: args.dump_masks,
    };
    let (report, stats) = eval::evaluate(&dataset, &config, |_, _| Ok(()))?;
    println!(
        "{} scenes, {} frames, {} instances ({} without visible pixels skipped), pose {:?}",
        stats.scenes, stats.frames, stats.instances, stats.skipped_invisible, config.pose
    );
    if stats.gt_centre_from_origin > 0 {
        println!(
            "note: no models_info.json box for {} instances: their ground-truth centre is the \
             model origin (cam_t_m2c) and they have no 3D IoU",
            stats.gt_centre_from_origin
        );
    }
    print!("{}", report::eval_table(&report));
    if let Some(path) = &args.json {
        write_json(path, &report)?;
    }
    Ok(())
}
