//! `hdf3d eval`: the filter and the pose scored against a recording's ground truth (the paper's
//! Table 3). The command line is a contract other tools call:
//!
//! ```text
//! hdf3d eval --dataset DIR [--split test] [--scenes 1,2] --boxes gt|model
//!            [--model M.onnx [--conf 0.001] [--iou 0.7] [--imgsz N] [--ort-library LIB]]
//!            [--roi box|mask]
//!            [--params FILE.toml | --resolution R --height-pct P --ignore-bg true|false]
//!            [--pose paper|oriented] [--json OUT.json] [--dump-masks DIR]
//!            [--floor none|extrinsics|ransac [--floor-margin 0.03] [--floor-classes A,B]]
//!            [--per-instance OUT.csv] [--max-depth M] [--height-window CLASS=METRES,...]
//! ```
//!
//! `--max-depth M` (with `--boxes gt`) scores only the instances whose ground-truth centre is at
//! most M metres away (planar Z): a sensor's working range (the Azure Kinect's is 5.5 m).
//!
//! `--per-instance` (with `--boxes gt --roi box`) writes one CSV row per scored instance: where it
//! is, how far, how much of its box it covers, what the filter decided and how it scored, so
//! that failures can be sorted and looked at (`--dump-masks` has the masks by the same ids).
//!
//! `--floor` (ours, default none = paper mode) leaves the pixels within `--floor-margin` metres
//! of the floor plane out of the filter and the pose: the plane from the recording's
//! `cam_R_w2c` / `cam_t_w2c` (world Z = 0), or a RANSAC fit per frame. With `--boxes gt --roi
//! box` only.
//!
//! `--boxes model` runs the detector and adds box and mask AP@50 (`eval::detected`); `--roi mask`
//! runs the filter on the segment model's mask inside the box, and with `--boxes gt` on the
//! ground-truth visible mask (the oracle segmenter).

use std::path::PathBuf;

use anyhow::Context;

use crate::eval::{self, report, EvalConfig, FloorOption, FloorSource, Selection};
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
    /// Only instances whose ground-truth centre is at most this many metres away (planar Z):
    /// a sensor's working range (with --boxes gt).
    #[arg(long = "max-depth")]
    pub max_depth: Option<f64>,
    /// Write one CSV row per scored instance (ids, class, depth, box share, decision, scores).
    #[arg(long = "per-instance")]
    pub per_instance: Option<PathBuf>,
    /// Floor removal before the histogram (ours; none = paper mode): the floor plane from the
    /// recording's extrinsics (world Z = 0) or a RANSAC fit per frame.
    #[arg(long, value_enum, default_value_t = FloorSource::None)]
    pub floor: FloorSource,
    /// The classes floor removal applies to, comma-separated (default: every class).
    #[arg(long = "floor-classes", value_delimiter = ',')]
    pub floor_classes: Option<Vec<String>>,
    /// Height windows for stacked objects (ours), CLASS=METRES comma-separated, e.g.
    /// `pallet=0.2`: the class's kept pixels narrowed to the band of camera-frame height that
    /// holds the most of them.
    #[arg(long = "height-window", value_delimiter = ',')]
    pub height_window: Vec<String>,
    /// Pixels within this many metres of the floor plane are left out (with --floor).
    #[arg(long = "floor-margin", default_value_t = 0.03)]
    pub floor_margin: f64,
    /// The detector model for `--boxes model` (YOLO ONNX, detect or segment).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// What the filter reads: the box, or the mask inside it (segment model; with `--boxes gt`
    /// the ground-truth visible mask).
    #[arg(long, value_enum, default_value_t = RoiArg::Box)]
    pub roi: RoiArg,
    /// Detector minimum score (low, as for AP).
    #[arg(long, default_value_t = 0.001)]
    pub conf: f32,
    #[command(flatten)]
    pub model_options: crate::cli::detect::ModelOptions,
}

/// What the filter reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum RoiArg {
    Box,
    Mask,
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
    let params = class_params(
        args.params.as_ref(),
        args.resolution,
        args.height_pct,
        args.ignore_bg,
    )?;
    let dataset = Dataset::open(&args.dataset)
        .with_context(|| format!("opening dataset {}", args.dataset.display()))?;
    let known: Vec<&str> = dataset
        .classes()
        .values()
        .map(String::as_str)
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .collect();
    let check_class = |flag: &str, class: &str| -> anyhow::Result<()> {
        if known.contains(&class) {
            Ok(())
        } else {
            anyhow::bail!(
                "{flag}: {class:?} is not a class of {} (known: {})",
                args.dataset.display(),
                known.join(", ")
            )
        }
    };
    for class in args.floor_classes.iter().flatten() {
        check_class("--floor-classes", class)?;
    }
    let mut height_windows = std::collections::BTreeMap::new();
    for item in &args.height_window {
        let (class, metres) = item
            .split_once('=')
            .with_context(|| format!("--height-window: {item:?} is not CLASS=METRES"))?;
        check_class("--height-window", class)?;
        let m: f64 = metres
            .parse()
            .ok()
            .filter(|m: &f64| m.is_finite() && *m > 0.0)
            .with_context(|| {
                format!("--height-window: {metres:?} for {class} is not a number of metres > 0")
            })?;
        height_windows.insert(class.to_string(), m);
    }
    let config = EvalConfig {
        selection: Selection {
            split: args.split.clone(),
            scenes: args.scenes.clone(),
            max_depth_m: args.max_depth,
        },
        params,
        pose: args.pose,
        dump_masks: args.dump_masks.clone(),
        height_windows,
        floor: FloorOption {
            source: args.floor,
            margin_m: args.floor_margin,
            classes: args.floor_classes.clone(),
            ..FloorOption::default()
        },
    };
    if args.boxes == BoxSource::Model && args.max_depth.is_some() {
        anyhow::bail!(
            "--max-depth works with --boxes gt only (a detector's boxes of farther objects would \
             count as false detections)"
        );
    }
    if args.boxes == BoxSource::Model || args.roi == RoiArg::Mask {
        return run_detected(&args, &dataset, &config);
    }
    let mut rows = match &args.per_instance {
        Some(path) => Some(PerInstanceCsv::create(path)?),
        None => None,
    };
    let (report, stats) = eval::evaluate(&dataset, &config, |gf, results| {
        if let Some(rows) = rows.as_mut() {
            rows.write_frame(gf, results)
                .map_err(|e| eval::EvalError::Output {
                    path: rows.path.clone(),
                    reason: e.to_string(),
                })?;
        }
        Ok(())
    })?;
    if let Some(rows) = rows {
        rows.finish()?;
    }
    println!(
        "{} scenes, {} frames, {} instances ({} without visible pixels skipped), pose {:?}",
        stats.scenes, stats.frames, stats.instances, stats.skipped_invisible, config.pose
    );
    if let Some(d) = args.max_depth {
        println!(
            "{} instances beyond {d} m left out (--max-depth)",
            stats.skipped_beyond_depth
        );
    }
    if config.floor.source != FloorSource::None {
        println!(
            "floor removal: {:?}, margin {} m; {} frames without a floor plane (evaluated \
             without removal)",
            config.floor.source, config.floor.margin_m, stats.frames_without_floor
        );
    }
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

/// The `--per-instance` CSV writer.
struct PerInstanceCsv {
    path: PathBuf,
    out: std::io::BufWriter<std::fs::File>,
}

impl PerInstanceCsv {
    const HEADER: &'static str = "scene_id,im_id,gt_idx,class,gt_z_m,box_px,mask_px,mask_share,\
        decision,bins,valid_px,kept_px,overlap_px,iou,dist_error_m,yaw_error_deg,iou_3d";

    fn create(path: &PathBuf) -> anyhow::Result<Self> {
        use std::io::Write;
        let file =
            std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
        let mut out = std::io::BufWriter::new(file);
        writeln!(out, "{}", Self::HEADER).with_context(|| format!("writing {}", path.display()))?;
        Ok(Self {
            path: path.clone(),
            out,
        })
    }

    fn write_frame(
        &mut self,
        gf: &eval::GtFrame<'_>,
        results: &[eval::InstanceResult],
    ) -> std::io::Result<()> {
        use crate::hdf::HdfDecision;
        use std::io::Write;
        let opt = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:.4}"));
        for (entry, r) in gf.instances.iter().zip(results) {
            let box_px = entry.bbox.area() as u64;
            let (decision, bins, valid) = match r.decision {
                HdfDecision::Empty => ("empty", 0, 0),
                HdfDecision::KeepAll { bins, valid, .. } => ("keep_all", bins, valid),
                HdfDecision::Region { bins, valid, .. } => ("region", bins, valid),
            };
            writeln!(
                self.out,
                "{},{},{},{},{:.3},{},{},{:.4},{},{},{},{},{},{:.4},{},{},{}",
                gf.scene_id,
                gf.im_id,
                entry.gt_idx,
                entry.class_name,
                entry.centre_m[2],
                box_px,
                entry.mask_pixels,
                entry.mask_pixels as f64 / box_px.max(1) as f64,
                decision,
                bins,
                valid,
                r.kept_pixels,
                r.overlap_pixels,
                r.iou,
                opt(r.dist_error_m),
                opt(r.yaw_error_deg),
                opt(r.iou_3d),
            )?;
        }
        Ok(())
    }

    fn finish(mut self) -> anyhow::Result<()> {
        use std::io::Write;
        self.out
            .flush()
            .with_context(|| format!("writing {}", self.path.display()))
    }
}

/// `--boxes model`, or `--boxes gt --roi mask` (oracle segmenter).
fn run_detected(args: &Args, dataset: &Dataset, config: &EvalConfig) -> anyhow::Result<()> {
    use crate::detector::yolo::YoloDetector;
    use crate::eval::detected::{evaluate_detected, RoiSource};
    if config.dump_masks.is_some() || args.per_instance.is_some() {
        anyhow::bail!("--dump-masks and --per-instance work with --boxes gt --roi box only");
    }
    if config.floor.source != FloorSource::None {
        anyhow::bail!("--floor works with --boxes gt --roi box only");
    }
    let mut detector = match args.boxes {
        BoxSource::Model => {
            let model = args
                .model
                .as_ref()
                .context("--boxes model needs --model M.onnx")?;
            Some(YoloDetector::new(
                &args.model_options.yolo_config(model, args.conf),
            )?)
        }
        BoxSource::Gt => None,
    };
    let roi = match (args.boxes, args.roi) {
        (BoxSource::Gt, _) => RoiSource::GroundTruthMask,
        (BoxSource::Model, RoiArg::Box) => RoiSource::Box,
        (BoxSource::Model, RoiArg::Mask) => RoiSource::Mask,
    };
    let det = detector
        .as_mut()
        .map(|d| d as &mut dyn crate::detector::Detector);
    let (report, stats) = evaluate_detected(dataset, config, det, roi)?;
    println!(
        "{} scenes, {} frames, {} instances, regions {:?}: {} detections, {} matched no instance, \
         {} instances missed",
        stats.scenes,
        stats.frames,
        stats.instances,
        roi,
        report.detections,
        report.unmatched_detections,
        report.missed_instances
    );
    print!("{}", report::eval_table(&report.filter));
    for (title, ap) in [
        ("Box AP@50", &report.box_ap50),
        ("Mask AP@50", &report.mask_ap50),
    ] {
        if let Some(ap) = ap {
            println!("{title}:");
            for (class, v) in &ap.per_class {
                println!(
                    "  {class:<20} {}",
                    v.map_or("-".into(), |v| format!("{v:.4}"))
                );
            }
            println!(
                "  {:<20} {}",
                "mean",
                ap.mean.map_or("-".into(), |v| format!("{v:.4}"))
            );
        }
    }
    if let Some(path) = &args.json {
        write_json(path, &report)?;
    }
    Ok(())
}
