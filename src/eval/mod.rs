//! Evaluation of the filter and the pose on recordings with ground truth, with the metrics of
//! `shared/docs/hdf-reference.md` ("Metrics"): the engine behind `hdf3d eval` (paper Tables 3, 5,
//! 7) and `hdf3d sweep` (Tables 2, 4, 6).
//!
//! Owns: walking a dataset's ground-truth frames ([`for_each_gt_frame`], each frame read once,
//! with its visible masks and ground-truth 3D boxes), scoring one instance
//! ([`InstanceEvaluator`]), accumulating per-class metrics ([`metrics`]), the 3D IoU
//! ([`iou3d`]), the parameter grid ([`sweep`]) and the printed / JSON reports ([`report`]);
//! with a 2D detector's regions instead of ground-truth boxes, [`detected`], with box and mask
//! AP@50 ([`ap`]).
//!
//! Conventions (ours, since the paper publishes no evaluation code):
//! - one estimate per ground-truth instance whose `px_count_visib > 0`, on its `bbox_visib`;
//! - mask IoU over the full image against `mask_visib`; an empty kept mask has IoU 0, counts as
//!   FP, has no 3D estimate and is left out of the distance, yaw and 3D IoU means;
//! - the ground-truth centre is the centre of the model box of `models_info.json` placed by
//!   `cam_R_m2c` / `cam_t_m2c`; without `models_info.json` the model origin (`cam_t_m2c`) stands
//!   in for it ([`GtCentre::ModelOrigin`], reported) and there is no 3D IoU;
//! - yaw: ground truth is the direction of the model's X axis in the camera's X-Z plane,
//!   `atan2(R[2][0], R[0][0])` ([`crate::recording::model_box::gt_yaw_rad`]); the error is the
//!   absolute difference folded modulo 180 degrees, so it lies in `[0, 90]`;
//! - overall numbers pool every instance (not a mean of class means).
//!
//! With a real detector instead of ground-truth boxes, a per-frame hook ([`for_each_gt_frame`]'s
//! callback sees the whole [`GtFrame`]) lets box/mask AP be computed on the same frames.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::frame::CameraFrame;
use crate::geometry::floor::{write_floor_mask, FloorFitter, FloorPlane, RansacParams};
use crate::geometry::oriented::normalize_half_turn;
use crate::geometry::stack::HeightWindow;
use crate::geometry::{Intrinsics, Pose3D, PoseEstimator, PoseMode};
use crate::hdf::{
    write_kept_mask, ClassParams, HdfDecision, HdfFilter, HdfParams, ParamsError, Roi,
};
use crate::image::PixelBox;
use crate::recording::model_box::{gt_box, gt_yaw_rad, GtBox3D};
use crate::recording::{bop_id, Dataset, RecordingError};

pub mod ap;
pub mod detected;
pub mod iou3d;
pub mod metrics;
pub mod report;
pub mod sweep;

use metrics::MetricsAccumulator;

/// Why an evaluation could not run.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    #[error(transparent)]
    Recording(#[from] RecordingError),
    #[error("{}: ground truth needed for evaluation but missing", path.display())]
    NoGroundTruth { path: PathBuf },
    #[error("split {split:?} of {} has no scene {scene_id:06}", root.display())]
    NoSuchScene {
        root: PathBuf,
        split: String,
        scene_id: u32,
    },
    #[error("split {split:?} of {} has no scenes to evaluate", root.display())]
    NoScenes { root: PathBuf, split: String },
    #[error("no ground-truth instance with visible pixels in the selected scenes of {}", root.display())]
    NoInstances { root: PathBuf },
    #[error(
        "no ground-truth instance within --max-depth {max_depth_m} m in the selected scenes of {} \
         ({beyond} beyond it)",
        root.display()
    )]
    NoneWithinDepth {
        root: PathBuf,
        max_depth_m: f64,
        beyond: usize,
    },
    #[error("{}: frame has no usable intrinsics", path.display())]
    NoIntrinsics { path: PathBuf },
    #[error("filter parameters for {class}: {source}")]
    Params { class: String, source: ParamsError },
    #[error("2D detector: {0}")]
    Detector(String),
    #[error(
        "scene {scene_id:06} image {im_id}: floor from extrinsics needs cam_R_w2c and cam_t_w2c \
         in scene_camera.json"
    )]
    NoExtrinsics { scene_id: u32, im_id: u32 },
    #[error("max depth must be a finite number > 0 metres, got {0}")]
    MaxDepth(f64),
    #[error("floor margin must be a finite number >= 0 metres, got {0}")]
    FloorMargin(f64),
    #[error("{}: cannot write mask: {reason}", path.display())]
    DumpMask { path: PathBuf, reason: String },
    #[error("{}: cannot write: {reason}", path.display())]
    Output { path: PathBuf, reason: String },
}

/// Which frames, and which instances in them, to evaluate.
#[derive(Debug, Clone, PartialEq)]
pub struct Selection {
    pub split: String,
    /// Scene ids; `None` = every scene of the split.
    pub scenes: Option<Vec<u32>>,
    /// Only instances whose ground-truth centre is at most this far (planar Z, metres): a
    /// sensor's working range. `None` = every instance.
    pub max_depth_m: Option<f64>,
}

impl Default for Selection {
    fn default() -> Self {
        Self {
            split: "test".into(),
            scenes: None,
            max_depth_m: None,
        }
    }
}

/// Where the ground-truth 3D centre comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum GtCentre {
    /// The centre of the model box of `models_info.json`, transformed.
    ModelBox,
    /// `cam_t_m2c`, the model frame's origin (no `models_info.json`).
    ModelOrigin,
}

/// One ground-truth instance of a frame, ready for scoring.
#[derive(Debug, Clone)]
pub struct GtEntry<'a> {
    pub gt_idx: usize,
    pub obj_id: u32,
    pub class_name: &'a str,
    /// `bbox_visib`, clipped to the image.
    pub bbox: PixelBox,
    /// `mask_visib`, full image, 0 or 255.
    pub mask: &'a [u8],
    /// Number of pixels in `mask`.
    pub mask_pixels: u64,
    /// Camera-frame centre, metres (see [`GtCentre`]).
    pub centre_m: [f64; 3],
    /// The ground-truth 3D box, when `models_info.json` has the model.
    pub box3d: Option<GtBox3D>,
    /// Ground-truth yaw about camera Y, radians, when defined.
    pub yaw_rad: Option<f64>,
}

/// One frame with its evaluable ground truth.
#[derive(Debug)]
pub struct GtFrame<'a> {
    pub scene_id: u32,
    pub im_id: u32,
    pub frame: &'a CameraFrame,
    pub intrinsics: Intrinsics,
    /// The floor (world `Z = 0`) in this camera's frame, from `cam_R_w2c` / `cam_t_w2c` when the
    /// recording has them.
    pub floor_from_extrinsics: Option<FloorPlane>,
    /// Instances with `px_count_visib > 0` and a non-empty visible box, in `GTIDX` order.
    pub instances: &'a [GtEntry<'a>],
}

/// Counts from a walk over a dataset.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct WalkStats {
    pub scenes: usize,
    pub frames: usize,
    pub instances: usize,
    /// Instances left out because `px_count_visib == 0` or their visible box is empty.
    pub skipped_invisible: usize,
    /// Instances left out because their centre is beyond [`Selection::max_depth_m`].
    pub skipped_beyond_depth: usize,
    pub gt_centre_from_origin: usize,
    /// Frames where floor removal was asked for but no floor plane was found (RANSAC): they were
    /// evaluated without it.
    pub frames_without_floor: usize,
}

/// Reads every selected frame once, with its visible masks and ground-truth boxes, and calls `f`
/// on it. A selected scene without `scene_gt.json` / `scene_gt_info.json` is an error, as is a
/// selection with no scene.
pub fn for_each_gt_frame(
    dataset: &Dataset,
    selection: &Selection,
    mut f: impl FnMut(&GtFrame<'_>) -> Result<(), EvalError>,
) -> Result<WalkStats, EvalError> {
    if let Some(d) = selection.max_depth_m {
        if !(d.is_finite() && d > 0.0) {
            return Err(EvalError::MaxDepth(d));
        }
    }
    let available = dataset.scene_ids(&selection.split)?;
    let scene_ids = match &selection.scenes {
        None => available,
        Some(wanted) => {
            for &s in wanted {
                if !available.contains(&s) {
                    return Err(EvalError::NoSuchScene {
                        root: dataset.root().to_path_buf(),
                        split: selection.split.clone(),
                        scene_id: s,
                    });
                }
            }
            wanted.clone()
        }
    };
    if scene_ids.is_empty() {
        return Err(EvalError::NoScenes {
            root: dataset.root().to_path_buf(),
            split: selection.split.clone(),
        });
    }
    let mut stats = WalkStats::default();
    let mut frame = CameraFrame::default();
    let mut masks: Vec<Vec<u8>> = Vec::new();
    for scene_id in scene_ids {
        let mut scene = dataset.open_scene(&selection.split, scene_id)?;
        if !scene.has_ground_truth() {
            return Err(EvalError::NoGroundTruth {
                path: scene.dir().join("scene_gt.json"),
            });
        }
        if !scene.has_gt_info() {
            return Err(EvalError::NoGroundTruth {
                path: scene.dir().join("scene_gt_info.json"),
            });
        }
        stats.scenes += 1;
        for im_id in scene.image_ids().to_vec() {
            scene.read_frame(im_id, &mut frame)?;
            let intrinsics = frame
                .intrinsics
                .filter(Intrinsics::is_valid)
                .ok_or_else(|| EvalError::NoIntrinsics {
                    path: scene.dir().join("scene_camera.json"),
                })?;
            let (w, h) = (frame.depth.width, frame.depth.height);
            // Which instances are evaluated, and their masks (buffers reused across frames).
            let gts = scene.ground_truth(im_id)?.to_vec();
            // The instances to score and their ground-truth boxes, before any mask is read.
            let mut picked = Vec::with_capacity(gts.len());
            for inst in &gts {
                let info = inst.info.unwrap_or_default();
                let Some(bbox) = info.visible_box(w, h).filter(|_| info.px_count_visib > 0) else {
                    stats.skipped_invisible += 1;
                    continue;
                };
                let box3d = dataset
                    .models_info()
                    .and_then(|m| m.get(&inst.pose.obj_id))
                    .map(|model| gt_box(model, &inst.pose));
                let centre_m = match &box3d {
                    Some(b) => b.center_m,
                    None => {
                        let t = inst.pose.translation_m();
                        [t.x, t.y, t.z]
                    }
                };
                if selection.max_depth_m.is_some_and(|d| centre_m[2] > d) {
                    stats.skipped_beyond_depth += 1;
                    continue;
                }
                if box3d.is_none() {
                    stats.gt_centre_from_origin += 1;
                }
                picked.push((inst, bbox, box3d, centre_m));
            }
            if masks.len() < picked.len() {
                masks.resize_with(picked.len(), Vec::new);
            }
            for (slot, (inst, ..)) in masks.iter_mut().zip(&picked) {
                scene.read_mask_visib(im_id, inst.gt_idx, w, h, slot)?;
            }
            let mut entries = Vec::with_capacity(picked.len());
            for ((inst, bbox, box3d, centre_m), mask) in picked.into_iter().zip(&masks) {
                entries.push(GtEntry {
                    gt_idx: inst.gt_idx,
                    obj_id: inst.pose.obj_id,
                    class_name: &inst.class_name,
                    bbox,
                    mask,
                    mask_pixels: mask.iter().filter(|&&m| m != 0).count() as u64,
                    centre_m,
                    box3d,
                    yaw_rad: gt_yaw_rad(&inst.pose),
                });
            }
            let floor_from_extrinsics = scene.camera(im_id).and_then(|c| {
                let (r, t_mm) = (c.cam_r_w2c?, c.cam_t_w2c_mm?);
                FloorPlane::from_world_to_camera(&r, &t_mm.map(|v| v / 1000.0)).ok()
            });
            stats.frames += 1;
            stats.instances += entries.len();
            f(&GtFrame {
                scene_id,
                im_id,
                frame: &frame,
                intrinsics,
                floor_from_extrinsics,
                instances: &entries,
            })?;
        }
    }
    Ok(stats)
}

/// The score of one instance.
#[derive(Debug, Clone, PartialEq)]
pub struct InstanceResult {
    pub gt_idx: usize,
    pub decision: HdfDecision,
    /// Kept pixels (inside the box).
    pub kept_pixels: u64,
    /// Kept pixels that are in `mask_visib`.
    pub overlap_pixels: u64,
    /// Mask IoU over the full image.
    pub iou: f64,
    /// 3D estimate; `None` when nothing was kept.
    pub pose: Option<Pose3D>,
    /// Distance between estimated and ground-truth centre, metres.
    pub dist_error_m: Option<f64>,
    /// Yaw error folded modulo 180 degrees, in `[0, 90]`.
    pub yaw_error_deg: Option<f64>,
    /// 3D IoU against the ground-truth box (needs `models_info.json`).
    pub iou_3d: Option<f64>,
}

impl InstanceResult {
    pub fn is_empty(&self) -> bool {
        self.kept_pixels == 0
    }
}

/// Reusable state to score instances: filter, pose and mask buffers.
#[derive(Debug, Default, Clone)]
pub struct InstanceEvaluator {
    filter: HdfFilter,
    pose: PoseEstimator,
    mask: Vec<u8>,
    window: HeightWindow,
    /// Height windows for stacked objects, by class (see [`EvalConfig::height_windows`]).
    windows: BTreeMap<String, f64>,
}

impl InstanceEvaluator {
    /// Narrows the kept pixels of the listed classes to their height window (ours, see
    /// [`crate::geometry::stack`]).
    pub fn with_height_windows(mut self, windows: BTreeMap<String, f64>) -> Self {
        self.windows = windows;
        self
    }

    pub fn new() -> Self {
        Self::default()
    }

    /// Filters the instance's box, estimates its pose and scores both. With `want_mask`, the
    /// full-image kept mask (255 = kept) is left in [`InstanceEvaluator::last_mask`].
    pub fn evaluate(
        &mut self,
        frame: &GtFrame<'_>,
        entry: &GtEntry<'_>,
        params: &HdfParams,
        mode: PoseMode,
        want_mask: bool,
    ) -> InstanceResult {
        self.evaluate_region(
            frame,
            entry,
            &Roi::boxed(entry.bbox),
            params,
            mode,
            want_mask,
        )
    }

    /// Like [`InstanceEvaluator::evaluate`] on the instance's box without the pixels an
    /// image-sized `exclude` mask marks (the floor, see [`FloorOption`]).
    pub fn evaluate_excluding(
        &mut self,
        frame: &GtFrame<'_>,
        entry: &GtEntry<'_>,
        exclude: &[u8],
        params: &HdfParams,
        mode: PoseMode,
        want_mask: bool,
    ) -> InstanceResult {
        let roi = Roi::boxed(entry.bbox).excluding(exclude);
        self.evaluate_region(frame, entry, &roi, params, mode, want_mask)
    }

    /// Like [`InstanceEvaluator::evaluate`] on another region than the instance's box (a
    /// detector's box or mask), scored against the instance.
    pub fn evaluate_roi(
        &mut self,
        frame: &GtFrame<'_>,
        entry: &GtEntry<'_>,
        roi: &Roi<'_>,
        params: &HdfParams,
        mode: PoseMode,
    ) -> InstanceResult {
        self.evaluate_region(frame, entry, roi, params, mode, false)
    }

    fn evaluate_region(
        &mut self,
        frame: &GtFrame<'_>,
        entry: &GtEntry<'_>,
        roi: &Roi<'_>,
        params: &HdfParams,
        mode: PoseMode,
        want_mask: bool,
    ) -> InstanceResult {
        let mut roi = *roi;
        let depth = &frame.frame.depth;
        let decision = self.filter.run(depth, &roi, params);
        if let Some(&height) = self.windows.get(entry.class_name) {
            if self
                .window
                .narrow(depth, &roi, &decision, &frame.intrinsics, height)
                .is_some()
            {
                roi = Roi::masked(roi.bbox, self.window.mask());
            }
        }
        if want_mask {
            write_kept_mask(depth, &roi, &decision, &mut self.mask);
        }
        let (mut kept, mut overlap) = (0u64, 0u64);
        let w = depth.width;
        let gt = entry.mask;
        roi.for_each(depth, |u, v, d| {
            if decision.keeps(d) {
                kept += 1;
                if gt.get(v * w + u).is_some_and(|&m| m != 0) {
                    overlap += 1;
                }
            }
        });
        let union = kept + entry.mask_pixels - overlap;
        let iou = if union > 0 {
            overlap as f64 / union as f64
        } else {
            0.0
        };
        let pose = if kept > 0 {
            self.pose
                .estimate(depth, &roi, &decision, &frame.intrinsics, mode)
        } else {
            None
        };
        let dist_error_m = pose.map(|p| {
            let d: f64 = (0..3)
                .map(|a| (p.center_m[a] - entry.centre_m[a]).powi(2))
                .sum();
            d.sqrt()
        });
        let yaw_error_deg = match (pose, entry.yaw_rad) {
            (Some(p), Some(g)) => Some(normalize_half_turn(p.yaw_rad - g).abs().to_degrees()),
            _ => None,
        };
        let iou_3d = match (pose, &entry.box3d) {
            (Some(p), Some(b)) => Some(iou3d::iou(
                &iou3d::UprightBox::from_pose(&p, mode),
                &iou3d::UprightBox::from_gt(b),
            )),
            _ => None,
        };
        InstanceResult {
            gt_idx: entry.gt_idx,
            decision,
            kept_pixels: kept,
            overlap_pixels: overlap,
            iou,
            pose,
            dist_error_m: dist_error_m.filter(|d| d.is_finite()),
            yaw_error_deg: yaw_error_deg.filter(|d| d.is_finite()),
            iou_3d,
        }
    }

    /// The full-image kept mask of the last [`InstanceEvaluator::evaluate`] with `want_mask`.
    pub fn last_mask(&self) -> &[u8] {
        &self.mask
    }
}

/// Where the floor plane for floor removal comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum FloorSource {
    /// No floor removal: paper mode.
    #[default]
    None,
    /// World `Z = 0` through the recording's `cam_R_w2c` / `cam_t_w2c`.
    Extrinsics,
    /// A RANSAC plane fit on the whole depth frame, once per frame.
    Ransac,
}

/// Floor removal before the histogram (ours, off by default): pixels within `margin_m` of the
/// floor plane are left out of the filter, the kept mask and the pose.
#[derive(Debug, Clone, PartialEq)]
pub struct FloorOption {
    pub source: FloorSource,
    pub margin_m: f64,
    pub ransac: RansacParams,
    /// The classes it applies to; `None` = every class.
    pub classes: Option<Vec<String>>,
}

impl FloorOption {
    /// Whether floor removal applies to `class`.
    pub fn applies_to(&self, class: &str) -> bool {
        self.classes
            .as_ref()
            .is_none_or(|c| c.iter().any(|n| n == class))
    }
}

impl Default for FloorOption {
    fn default() -> Self {
        Self {
            source: FloorSource::None,
            margin_m: 0.03,
            ransac: RansacParams::default(),
            classes: None,
        }
    }
}

/// Reusable floor state: the RANSAC fitter and the frame's floor mask.
#[derive(Debug, Default, Clone)]
struct FloorState {
    fitter: FloorFitter,
    mask: Vec<u8>,
}

impl FloorState {
    /// Writes the frame's floor mask; `Ok(false)` when no plane was found (RANSAC).
    fn prepare(&mut self, option: &FloorOption, gf: &GtFrame<'_>) -> Result<bool, EvalError> {
        let depth = &gf.frame.depth;
        let plane = match option.source {
            FloorSource::None => return Ok(false),
            FloorSource::Extrinsics => {
                Some(gf.floor_from_extrinsics.ok_or(EvalError::NoExtrinsics {
                    scene_id: gf.scene_id,
                    im_id: gf.im_id,
                })?)
            }
            FloorSource::Ransac => self.fitter.fit(depth, &gf.intrinsics, &option.ransac),
        };
        let Some(plane) = plane else {
            return Ok(false);
        };
        let n = write_floor_mask(
            depth,
            &gf.intrinsics,
            &plane,
            option.margin_m,
            &mut self.mask,
        );
        tracing::trace!(
            scene = gf.scene_id,
            im = gf.im_id,
            floor_px = n,
            ?plane,
            "floor"
        );
        Ok(true)
    }
}

/// What `hdf3d eval` runs.
#[derive(Debug, Clone)]
pub struct EvalConfig {
    pub selection: Selection,
    pub params: ClassParams,
    pub pose: PoseMode,
    /// Floor removal (default: none, paper mode).
    pub floor: FloorOption,
    /// Write each kept mask to `DIR/SCENE_ID/IMID_GTIDX.png`.
    pub dump_masks: Option<PathBuf>,
    /// Height windows for stacked objects (ours; empty = paper mode): class name -> band of
    /// camera-frame height, metres, the kept pixels are narrowed to.
    pub height_windows: BTreeMap<String, f64>,
}

/// Per-class and overall metrics of one evaluation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EvalReport {
    pub overall: metrics::ClassMetrics,
    pub per_class: BTreeMap<String, metrics::ClassMetrics>,
}

/// Per-class accumulators, keyed by class name.
#[derive(Debug, Clone, Default)]
pub struct ClassAccumulators {
    pub overall: MetricsAccumulator,
    pub per_class: BTreeMap<String, MetricsAccumulator>,
}

impl ClassAccumulators {
    pub fn add(&mut self, class: &str, result: &InstanceResult) {
        self.overall.add(result);
        if let Some(acc) = self.per_class.get_mut(class) {
            acc.add(result);
        } else {
            let mut acc = MetricsAccumulator::default();
            acc.add(result);
            self.per_class.insert(class.to_string(), acc);
        }
    }

    pub fn report(&self) -> EvalReport {
        EvalReport {
            overall: self.overall.finish(),
            per_class: self
                .per_class
                .iter()
                .map(|(k, v)| (k.clone(), v.finish()))
                .collect(),
        }
    }
}

/// Runs the evaluation on ground-truth boxes. `on_frame` sees every frame and its results (for
/// extra metrics); pass `|_, _| Ok(())` when none are needed.
pub fn evaluate(
    dataset: &Dataset,
    config: &EvalConfig,
    mut on_frame: impl FnMut(&GtFrame<'_>, &[InstanceResult]) -> Result<(), EvalError>,
) -> Result<(EvalReport, WalkStats), EvalError> {
    config
        .params
        .validate()
        .map_err(|(class, source)| EvalError::Params { class, source })?;
    let margin = config.floor.margin_m;
    if !(margin.is_finite() && margin >= 0.0) {
        return Err(EvalError::FloorMargin(margin));
    }
    let mut evaluator = InstanceEvaluator::new().with_height_windows(config.height_windows.clone());
    let mut acc = ClassAccumulators::default();
    let mut results = Vec::new();
    let mut floor = FloorState::default();
    let mut frames_without_floor = 0;
    let mut stats = for_each_gt_frame(dataset, &config.selection, |gf| {
        results.clear();
        let floor_ready = floor.prepare(&config.floor, gf)?;
        if config.floor.source != FloorSource::None && !floor_ready {
            frames_without_floor += 1;
        }
        for entry in gf.instances {
            let params = config.params.get(entry.class_name);
            let want_mask = config.dump_masks.is_some();
            let r = if floor_ready && config.floor.applies_to(entry.class_name) {
                evaluator.evaluate_excluding(gf, entry, &floor.mask, params, config.pose, want_mask)
            } else {
                evaluator.evaluate(gf, entry, params, config.pose, want_mask)
            };
            if let Some(dir) = &config.dump_masks {
                dump_mask(dir, gf, entry.gt_idx, evaluator.last_mask())?;
            }
            tracing::trace!(
                scene = gf.scene_id,
                im = gf.im_id,
                gt = entry.gt_idx,
                iou = r.iou,
                "instance scored"
            );
            acc.add(entry.class_name, &r);
            results.push(r);
        }
        on_frame(gf, &results)
    })?;
    stats.frames_without_floor = frames_without_floor;
    if stats.instances == 0 {
        return Err(no_instances(dataset, &config.selection, &stats));
    }
    Ok((acc.report(), stats))
}

/// The error for a walk that found nothing to score: because of `--max-depth`, or at all.
pub fn no_instances(dataset: &Dataset, selection: &Selection, stats: &WalkStats) -> EvalError {
    let root = dataset.root().to_path_buf();
    match selection.max_depth_m {
        Some(max_depth_m) if stats.skipped_beyond_depth > 0 => EvalError::NoneWithinDepth {
            root,
            max_depth_m,
            beyond: stats.skipped_beyond_depth,
        },
        _ => EvalError::NoInstances { root },
    }
}

/// Writes `DIR/SCENE_ID/IMID_GTIDX.png`.
fn dump_mask(dir: &Path, gf: &GtFrame<'_>, gt_idx: usize, mask: &[u8]) -> Result<(), EvalError> {
    let scene_dir = dir.join(bop_id(gf.scene_id));
    let path = scene_dir.join(format!("{}_{:06}.png", bop_id(gf.im_id), gt_idx));
    std::fs::create_dir_all(&scene_dir).map_err(|e| EvalError::DumpMask {
        path: scene_dir.clone(),
        reason: e.to_string(),
    })?;
    let depth = &gf.frame.depth;
    crate::recording::writer::write_mask_png(&path, mask, depth.width, depth.height).map_err(|e| {
        EvalError::DumpMask {
            path: path.clone(),
            reason: e.to_string(),
        }
    })
}

#[cfg(test)]
mod tests;
