//! `hdf3d eval`: the filter and the pose scored against a recording's ground truth (the paper's
//! Table 3). The command line is a contract other tools call:
//!
//! ```text
//! hdf3d eval --dataset DIR [--split test] [--scenes 1,2] --boxes gt|model
//!            [--model M.onnx [--conf 0.001] [--iou 0.7] [--agnostic-nms] [--imgsz N] [--ort-library LIB]]
//!            [--roi box|mask]
//!            [--params FILE.toml | --resolution R --height-pct P --ignore-bg true|false]
//!            [--pose paper|oriented|amodal] [--json OUT.json] [--dump-masks DIR]
//!            [--floor none|extrinsics|ransac [--floor-margin 0.03] [--floor-classes A,B]]
//!            [--per-instance OUT.csv] [--max-depth M] [--height-window CLASS=METRES,...]
//!            [--min-score S] [--min-points N] [--timing] [--tracks [--fps F] [--velocity-fit B]
//!            [--hold-length-axis B]]
//!            [--depth-gate off|floor|floor-out]
//! ```
//!
//! Every option fills the daemon's own `Settings` (`perception::Settings`), and the
//! evaluation runs the daemon's perception core on them: `eval` measures what the daemon runs.
//! Two defaults differ, so that every estimate is scored as the paper scores it: `--min-score
//! 0` and `--min-points 2` (the fewest a box with a size needs; the daemon: 0.25 and 10).
//!
//! `--timing` adds a `timing` object to the JSON (and a line to the output), measured around
//! the perception core only (no file reads, decoding or scoring): `{"boxes", "pixels_per_box",
//! "filter_pose_us_per_box", "frames", "core_us_per_frame"}`.
//!
//! `--max-depth M` (with `--boxes gt`) scores only the instances whose ground-truth centre is at
//! most M metres away (planar Z): a sensor's working range (the Azure Kinect's is 5.5 m).
//!
//! `--per-instance` writes one CSV row per ground-truth instance: where it is, how far, how much
//! of its box it covers, what the filter decided and how it scored, so that failures can be
//! sorted and looked at (`--dump-masks`, with `--boxes gt --roi box`, has the masks by the same
//! ids). With `--boxes model`, an instance no detection matched has decision `empty`, nothing
//! kept and no errors.
//!
//! `--floor` (ours, default none = paper mode) leaves the pixels within `--floor-margin` metres
//! of the floor plane out of the filter and the pose of the `--floor-classes` (default, as in
//! the daemon: forklift, pallet_truck, stillage): the plane from the recording's `cam_R_w2c` /
//! `cam_t_w2c` (world Z = 0), or a RANSAC fit per frame. With `--pose amodal` the same plane gives
//! up.
//!
//! `--depth-gate floor` (ours, default off = paper mode; the daemon's default is `floor`) keeps
//! the filter's kept depths to those the box's object can be at (`geometry::gate`: from the
//! class's largest size against the box's angle, from where the box's bottom edge meets the
//! floor, the plane of `--floor` or else a RANSAC fit); `floor-out` also leaves the floor's
//! pixels out of a box read whole. Refused with `--pose paper`.
//!
//! `--tracks` runs the daemon's tracker on each scene's 3D detections and adds a `tracks` object
//! (MOTA, IDF1, id switches per 100 ground-truth track-frames, velocity error; overall and
//! `per_class`) to the JSON and a table to the output (`eval::tracks`).
//!
//! `--boxes model` runs the detector and adds box and mask AP@50 (`eval::detected`); `--roi mask`
//! runs the filter on the segment model's mask inside the box, and with `--boxes gt` on the
//! ground-truth visible mask (the oracle segmenter).

use std::path::PathBuf;

use anyhow::Context;

use std::collections::BTreeMap;

use crate::eval::tracks::TrackEval;
use crate::eval::{
    self, report, EvalConfig, EvalError, GtFrame, InstanceResult, Selection, Timing,
};
use crate::geometry::floor::RansacParams;
use crate::geometry::PoseMode;
use crate::hdf::HdfParams;
use crate::perception::{
    settings::default_floor_classes, DepthGate, FloorBand, FloorMode, FloorSettings, MaskDepth,
    Settings,
};
use crate::recording::Dataset;

/// The 3D pose estimator, as the command line names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PoseArg {
    /// The paper's axis-aligned box and Point I / Point II yaw.
    Paper,
    /// Minimum-area rectangle of the kept points in the X-Z plane.
    Oriented,
    /// The whole object's box, gravity-aligned (up from --floor's plane, else from a RANSAC
    /// floor fitted for the pose alone), yaw from its visible faces, hidden extents from the
    /// class's size prior.
    Amodal,
}

impl From<PoseArg> for PoseMode {
    fn from(p: PoseArg) -> Self {
        match p {
            PoseArg::Paper => PoseMode::Paper,
            PoseArg::Oriented => PoseMode::Oriented,
            PoseArg::Amodal => PoseMode::Amodal,
        }
    }
}

/// Where the floor plane for floor removal comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FloorArg {
    /// No floor removal: paper mode.
    None,
    /// World `Z = 0` through the recording's `cam_R_w2c` / `cam_t_w2c`.
    Extrinsics,
    /// A RANSAC plane fit on the whole depth frame, once per frame.
    Ransac,
}

impl From<FloorArg> for FloorMode {
    fn from(f: FloorArg) -> Self {
        match f {
            FloorArg::None => FloorMode::Off,
            FloorArg::Extrinsics => FloorMode::Extrinsics,
            FloorArg::Ransac => FloorMode::Ransac,
        }
    }
}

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
    #[arg(long, value_enum, default_value_t = PoseArg::Paper)]
    pub pose: PoseArg,
    /// Write the metrics as JSON: {"overall": {...}, "per_class": {...}, ...}.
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
    #[arg(long, value_enum, default_value_t = FloorArg::None)]
    pub floor: FloorArg,
    /// The classes floor removal applies to, comma-separated (default, as in the daemon:
    /// forklift, pallet_truck, stillage).
    #[arg(long = "floor-classes", value_delimiter = ',')]
    pub floor_classes: Option<Vec<String>>,
    /// Height windows for stacked objects (ours), CLASS=METRES comma-separated, e.g.
    /// `pallet=0.2`: the class's kept pixels narrowed to the band of camera-frame height that
    /// holds the most of them.
    #[arg(long = "height-window", value_delimiter = ',')]
    pub height_window: Vec<String>,
    /// Depth limits on what the filter keeps (ours; off = paper mode; the daemon's default is
    /// floor): `floor` keeps a box's depths to those its class's object can be at, from its
    /// size against the box's angle and from where the box's bottom edge meets the floor;
    /// `floor-out` also leaves the floor's pixels out of a box read whole. Refused with --pose
    /// paper (paper mode is the paper's filter).
    #[arg(long = "depth-gate", value_enum, default_value_t = DepthGateArg::Off)]
    pub depth_gate: DepthGateArg,
    /// What the amodal pose reads of a mask along depth (ours; `mask_depth` in the daemon's
    /// settings, `grown` there too): `grown` grows the filter's kept depth range over the mask's
    /// dense readings, up to the class's largest size and within the depth gate's limits;
    /// `region` is the filter's kept region, as in paper mode. Only amodal mask reads grow
    /// (default: grown where that applies); asked for explicitly, `grown` needs --pose amodal
    /// and --roi mask.
    #[arg(long = "mask-depth", value_enum)]
    pub mask_depth: Option<MaskDepthArg>,
    /// Which reads the amodal pose leaves the floor band out of: the points within 2 cm of the
    /// floor plane, plus 0.5 cm a metre of depth (ours; `floor_band` in the daemon's settings,
    /// `all` there too): `all` every read, a box's and a mask's, `boxes` a box read whole only,
    /// `keep` none. Only with --pose amodal, and where the floor is known (--floor, or a RANSAC
    /// floor fitted for the pose).
    #[arg(long = "floor-band", value_enum, default_value_t = FloorBandArg::All)]
    pub floor_band: FloorBandArg,
    /// Whether the amodal pose checks how far a box's assumed extents reach against what the
    /// camera sees through (ours; `free_space` in the daemon's settings, on there too). Only
    /// with --pose amodal; `false` grows every assumed extent to the class's typical one.
    #[arg(long = "free-space", default_value_t = true, action = clap::ArgAction::Set)]
    pub free_space: bool,
    /// Whether the amodal pose narrows a measured extent longer than the class's largest to
    /// it, keeping the densest stretch that holds the points' median, and fits the box again
    /// there (ours; `trim_to_prior` in the daemon's settings, on there too). Only with --pose
    /// amodal.
    #[arg(long = "trim-to-prior", default_value_t = true, action = clap::ArgAction::Set)]
    pub trim_to_prior: bool,
    /// Whether the amodal pose trims a read's points in height to the class's largest (plus
    /// 2 cm), keeping the densest stretch that holds their median height, before its fit
    /// (ours; `trim_height` in the daemon's settings, on there too). Only with --pose amodal.
    #[arg(long = "trim-height", default_value_t = true, action = clap::ArgAction::Set)]
    pub trim_height: bool,
    /// Whether the amodal pose turns a box a quarter to its stack's top box, of its class,
    /// when their length axes disagree (ours; `align_stacks` in the daemon's settings, on there
    /// too). Only with --pose amodal.
    #[arg(long = "align-stacks", default_value_t = true, action = clap::ArgAction::Set)]
    pub align_stacks: bool,
    /// Whether, with --align-stacks, masked boxes of a carried class lying side by side in a
    /// row share a length axis too, and boxes whose prior settles their axis lead their stack
    /// or row (ours; `align_rows` in the daemon's settings, on there too). Only with --pose
    /// amodal; boxes read whole keep the stack rule alone.
    #[arg(long = "align-rows", default_value_t = true, action = clap::ArgAction::Set)]
    pub align_rows: bool,
    /// Whether a box read whole keeps a depth region that reaches all four sides of the box,
    /// when the filter's misses one (ours; `frame_check` in the daemon's settings, on there
    /// too). Not with --roi mask and a mask, nor with --pose paper.
    #[arg(long = "frame-check", default_value_t = true, action = clap::ArgAction::Set)]
    pub frame_check: bool,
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
    /// Detections scoring below this are not filtered (the daemon's `min_score`; 0 here).
    #[arg(long = "min-score", default_value_t = 0.0)]
    pub min_score: f32,
    /// Estimates from fewer kept points are no estimate (the daemon's `min_points`, at least
    /// 2; 2 here).
    #[arg(long = "min-points", default_value_t = 2)]
    pub min_points: usize,
    /// Add the perception core's timing to the output and the JSON (`timing`).
    #[arg(long)]
    pub timing: bool,
    /// Track each scene's detections with the daemon's tracker (its default parameters) and
    /// score the tracks: MOTA, IDF1, id switches per 100 ground-truth track-frames and velocity
    /// error, overall and per class (`tracks` in the JSON). Needs `inst_id` in scene_gt.json
    /// and the images' times (`time_s`, or --fps); `vel_w_mps` for the velocity error.
    #[arg(long)]
    pub tracks: bool,
    /// With --tracks: the frame rate of a recording without `time_s` (image id / fps).
    #[arg(long, requires = "tracks")]
    pub fps: Option<f64>,
    /// With --tracks: publish the velocity of a line fitted through each track's recent
    /// surface points where one holds them (`tracking.velocity_fit` in the daemon, on there
    /// too).
    #[arg(
        long = "velocity-fit",
        default_value_t = true,
        action = clap::ArgAction::Set,
        requires = "tracks"
    )]
    pub velocity_fit: bool,
    /// With --tracks: hold each track's length axis across frames, turning a detection whose
    /// size prior allows either axis to its track's (`tracking.hold_length_axis` in the daemon,
    /// on there too). The filter and pose figures are then those of the boxes the daemon
    /// publishes, turned ones included.
    #[arg(
        long = "hold-length-axis",
        default_value_t = true,
        action = clap::ArgAction::Set,
        requires = "tracks"
    )]
    pub hold_length_axis: bool,
    #[command(flatten)]
    pub model_options: crate::cli::detect::ModelOptions,
}

/// The depth gate, as the command line names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum DepthGateArg {
    Off,
    Floor,
    FloorOut,
}

impl From<DepthGateArg> for DepthGate {
    fn from(a: DepthGateArg) -> Self {
        match a {
            DepthGateArg::Off => DepthGate::Off,
            DepthGateArg::Floor => DepthGate::Floor,
            DepthGateArg::FloorOut => DepthGate::FloorOut,
        }
    }
}

/// Which reads the amodal pose leaves the floor band out of, as the command line names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FloorBandArg {
    Keep,
    Boxes,
    All,
}

impl From<FloorBandArg> for FloorBand {
    fn from(a: FloorBandArg) -> Self {
        match a {
            FloorBandArg::Keep => FloorBand::Keep,
            FloorBandArg::Boxes => FloorBand::Boxes,
            FloorBandArg::All => FloorBand::All,
        }
    }
}

/// What the amodal pose reads of a mask along depth, as the command line names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MaskDepthArg {
    Region,
    Grown,
}

impl From<MaskDepthArg> for MaskDepth {
    fn from(m: MaskDepthArg) -> Self {
        match m {
            MaskDepthArg::Region => MaskDepth::Region,
            MaskDepthArg::Grown => MaskDepth::Grown,
        }
    }
}

/// What the filter reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum RoiArg {
    Box,
    Mask,
}

/// A `--params` file: `[default]` and `[classes.NAME]` tables of resolution /
/// max_height_percentage / ignore_bg (the daemon settings' `default` and `classes`).
#[derive(Debug, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct ParamsFile {
    #[serde(default)]
    default: HdfParams,
    #[serde(default)]
    classes: BTreeMap<String, HdfParams>,
}

/// The filter parameters from `--params FILE` or the single-set flags (defaults filled in from
/// the paper's best simulated setting, `HdfParams::default()`), into `settings`.
pub fn class_params(
    params: Option<&PathBuf>,
    resolution: Option<f64>,
    height_pct: Option<f64>,
    ignore_bg: Option<bool>,
    settings: &mut Settings,
) -> anyhow::Result<()> {
    let file = match params {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading parameters {}", path.display()))?;
            toml::from_str::<ParamsFile>(&text)
                .with_context(|| format!("parameters {}", path.display()))?
        }
        None => {
            let d = HdfParams::default();
            ParamsFile {
                default: HdfParams {
                    resolution: resolution.unwrap_or(d.resolution),
                    max_height_percentage: height_pct.unwrap_or(d.max_height_percentage),
                    ignore_bg: ignore_bg.unwrap_or(d.ignore_bg),
                },
                classes: BTreeMap::new(),
            }
        }
    };
    settings.default = file.default;
    settings.classes = file.classes;
    Ok(())
}

/// The evaluation's settings: the daemon's defaults, but every estimate scored (minimum score
/// 0, minimum points 2), with `pose` and no depth gate (paper mode's filter input).
pub fn eval_settings(pose: PoseArg) -> Settings {
    Settings {
        pose: pose.into(),
        min_score: 0.0,
        min_points: 2,
        depth_gate: DepthGate::Off,
        ..Settings::default()
    }
}

/// The end of every `eval` run: the timing line (`--timing`) and the tracking table
/// (`--tracks`) printed, and the JSON (`--json`) written with the `timing` and `tracks` objects
/// beside `overall` and `per_class` when asked.
fn finish_run(
    args: &Args,
    report: &impl serde::Serialize,
    timing: Timing,
    tracks: Option<TrackEval>,
) -> anyhow::Result<()> {
    let timing = args.timing.then_some(timing);
    if let Some(t) = &timing {
        print_timing(t);
    }
    let tracks = tracks.map(TrackEval::finish);
    if let Some(t) = &tracks {
        print!("{}", report::tracks_table(t));
    }
    let Some(path) = &args.json else {
        return Ok(());
    };
    let mut v = serde_json::to_value(report)?;
    if let Some(obj) = v.as_object_mut() {
        if let Some(t) = &timing {
            obj.insert("timing".into(), serde_json::to_value(t)?);
        }
        if let Some(t) = &tracks {
            obj.insert("tracks".into(), serde_json::to_value(t)?);
        }
    }
    write_json(path, &v)
}

/// Prints the timing line.
fn print_timing(t: &Timing) {
    println!(
        "timing (perception core only): {} boxes of {:.0} px: {:.1} us a box (filter + pose);          {} frames: {:.1} us a frame",
        t.boxes, t.pixels_per_box, t.filter_pose_us_per_box, t.frames, t.core_us_per_frame
    );
}

/// Writes `value` as pretty JSON to `path`.
pub fn write_json(path: &PathBuf, value: &impl serde::Serialize) -> anyhow::Result<()> {
    let mut text = serde_json::to_string_pretty(value)?;
    text.push('\n');
    std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))
}

/// Runs `hdf3d eval`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let mut settings = eval_settings(args.pose);
    class_params(
        args.params.as_ref(),
        args.resolution,
        args.height_pct,
        args.ignore_bg,
        &mut settings,
    )?;
    settings.min_score = args.min_score;
    settings.min_points = args.min_points;
    if args.depth_gate != DepthGateArg::Off && args.pose == PoseArg::Paper {
        anyhow::bail!(
            "--depth-gate {:?} needs --pose oriented or amodal: paper mode is the paper's filter, \
             never gated",
            args.depth_gate
        );
    }
    settings.depth_gate = args.depth_gate.into();
    if args.mask_depth == Some(MaskDepthArg::Grown)
        && (args.pose != PoseArg::Amodal || args.roi != RoiArg::Mask)
    {
        anyhow::bail!("--mask-depth grown needs --pose amodal and --roi mask");
    }
    // Unset: the daemon's default (only amodal mask reads grow).
    if let Some(m) = args.mask_depth {
        settings.mask_depth = m.into();
    }
    settings.floor_band = args.floor_band.into();
    settings.free_space = args.free_space;
    settings.trim_to_prior = args.trim_to_prior;
    settings.trim_height = args.trim_height;
    settings.align_stacks = args.align_stacks;
    settings.align_rows = args.align_rows;
    settings.frame_check = args.frame_check;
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
        settings.height_windows.insert(class.to_string(), m);
    }
    settings.floor = FloorSettings {
        mode: args.floor.into(),
        margin_m: args.floor_margin,
        // Only the dataset's classes: the default list names LOCO classes it may not have.
        classes: args.floor_classes.clone().unwrap_or_else(|| {
            default_floor_classes()
                .into_iter()
                .filter(|c| known.contains(&c.as_str()))
                .collect()
        }),
        ..FloorSettings::default()
    };
    let config = EvalConfig {
        selection: Selection {
            split: args.split.clone(),
            scenes: args.scenes.clone(),
            max_depth_m: args.max_depth,
        },
        settings,
        ransac: RansacParams::default(),
        dump_masks: args.dump_masks.clone(),
    };
    if args.boxes == BoxSource::Model && args.max_depth.is_some() {
        anyhow::bail!(
            "--max-depth works with --boxes gt only (a detector's boxes of farther objects would \
             count as false detections)"
        );
    }
    if let Some(fps) = args.fps {
        if !(fps.is_finite() && fps > 0.0 && fps <= 10_000.0) {
            anyhow::bail!("--fps {fps}: must be in (0, 10000]");
        }
    }
    let tracks = args.tracks.then(|| {
        let tracker = crate::daemon::config::TrackingConfig {
            velocity_fit: args.velocity_fit,
            hold_length_axis: args.hold_length_axis,
            ..Default::default()
        }
        .tracker()
        .unwrap_or_default();
        TrackEval::new(
            tracker,
            args.fps,
            config.settings.mounting.base_from_optical(),
        )
    });
    let detected = args.boxes == BoxSource::Model || args.roi == RoiArg::Mask;
    // Refused before any output is written.
    if detected && config.dump_masks.is_some() {
        anyhow::bail!("--dump-masks works with --boxes gt --roi box only");
    }
    let mut rows = match &args.per_instance {
        Some(path) => Some(PerInstanceCsv::create(path)?),
        None => None,
    };
    let mut on_frame = |gf: &GtFrame<'_>, results: &[InstanceResult]| match rows.as_mut() {
        Some(rows) => rows.write_frame(gf, results),
        None => Ok(()),
    };
    if detected {
        run_detected(&args, &dataset, &config, tracks, &mut on_frame)?;
        return finish_rows(rows);
    }
    let mut tracks = tracks;
    let (report, stats, timing) =
        eval::evaluate(&dataset, &config, tracks.as_mut(), &mut on_frame)?;
    finish_rows(rows)?;
    println!(
        "{} scenes, {} frames, {} instances ({} without visible pixels skipped), pose {:?}",
        stats.scenes, stats.frames, stats.instances, stats.skipped_invisible, config.settings.pose
    );
    if let Some(d) = args.max_depth {
        println!(
            "{} instances beyond {d} m left out (--max-depth)",
            stats.skipped_beyond_depth
        );
    }
    let floor = &config.settings.floor;
    if floor.mode != FloorMode::Off {
        println!(
            "floor removal: {:?} for {}, margin {} m; {} frames without a floor plane \
             (evaluated without removal)",
            floor.mode,
            floor.classes.join(", "),
            floor.margin_m,
            stats.frames_without_floor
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
    finish_run(&args, &report, timing, tracks)
}

/// Flushes the `--per-instance` CSV, when there is one.
fn finish_rows(rows: Option<PerInstanceCsv>) -> anyhow::Result<()> {
    rows.map_or(Ok(()), PerInstanceCsv::finish)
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
        gf: &GtFrame<'_>,
        results: &[InstanceResult],
    ) -> Result<(), EvalError> {
        self.write_rows(gf, results).map_err(|e| EvalError::Output {
            path: self.path.clone(),
            reason: e.to_string(),
        })
    }

    fn write_rows(&mut self, gf: &GtFrame<'_>, results: &[InstanceResult]) -> std::io::Result<()> {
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
fn run_detected(
    args: &Args,
    dataset: &Dataset,
    config: &EvalConfig,
    mut tracks: Option<TrackEval>,
    on_frame: impl FnMut(&GtFrame<'_>, &[InstanceResult]) -> Result<(), EvalError>,
) -> anyhow::Result<()> {
    use crate::detector::yolo::YoloDetector;
    use crate::eval::detected::{evaluate_detected, RoiSource};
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
    let (report, stats) = evaluate_detected(dataset, config, det, roi, tracks.as_mut(), on_frame)?;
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
    let timing = report.timing;
    finish_run(args, &report, timing, tracks)
}
