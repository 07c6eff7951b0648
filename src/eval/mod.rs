//! Evaluation of the filter and the pose on recordings with ground truth, with the metrics of
//! `shared/docs/hdf-reference.md` ("Metrics"): the engine behind `hdf3d eval` (paper Tables 3, 5,
//! 7) and `hdf3d sweep` (Tables 2, 4, 6).
//!
//! Owns: walking a dataset's ground-truth frames ([`for_each_gt_frame`], each frame read once,
//! with its visible masks and ground-truth 3D boxes), running the perception core on it and
//! scoring what it kept ([`Scorer`]: the daemon's own per-box chain, with the same
//! [`Settings`]), the core's timing (`--timing`), accumulating per-class metrics ([`metrics`]),
//! the 3D IoU
//! ([`iou3d`]), the parameter grid ([`sweep`]) and the printed / JSON reports ([`report`]);
//! with a 2D detector's regions instead of ground-truth boxes, [`detected`], with box and mask
//! AP@50 ([`ap`]).
//!
//! Conventions (ours, since the paper publishes no evaluation code):
//! - one estimate per ground-truth instance whose `px_count_visib > 0`, on its `bbox_visib`
//!   (as the `ground_truth` detector gives it to the daemon: score 1, class ids from the same
//!   table);
//! - an estimate the daemon would not publish (fewer kept points than `min_points`) is no
//!   estimate; `hdf3d eval` sets `min_points` 2 (the fewest a box with a size needs) unless
//!   told otherwise;
//! - mask IoU over the full image against `mask_visib`; an empty kept mask has IoU 0, counts as
//!   FP, has no 3D estimate and is left out of the distance, yaw and 3D IoU means;
//! - the ground-truth centre is the centre of the model box of `models_info.json` placed by
//!   `cam_R_m2c` / `cam_t_m2c`; without `models_info.json` the model origin (`cam_t_m2c`) stands
//!   in for it ([`GtCentre::ModelOrigin`], reported) and there is no 3D IoU;
//! - the evaluation's floor frame is the recording's floor (from its extrinsics), else the
//!   camera's -Y as up ([`crate::geometry::Gravity`]); for a level camera it is the camera's
//!   X-Z plane;
//! - yaw: ground truth is the direction of the model's X axis (`R`'s first column) on that
//!   floor, the estimate's that of [`Pose3D::yaw_direction`]; the error is the absolute
//!   difference folded modulo 180 degrees, so it lies in `[0, 90]`;
//! - 3D IoU: gravity-aligned, both boxes as prisms over their footprints on that floor
//!   ([`iou3d`]);
//! - overall numbers pool every instance (not a mean of class means).
//!
//! With a real detector instead of ground-truth boxes, a per-frame hook ([`for_each_gt_frame`]'s
//! callback sees the whole [`GtFrame`]) lets box/mask AP be computed on the same frames.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::detections::{BoxMask, Detection2D, Detection3D};
use crate::detector::ground_truth::GroundTruthDetector;
use crate::frame::CameraFrame;
use crate::geometry::amodal::dot;
use crate::geometry::floor::RansacParams;
use crate::geometry::oriented::normalize_half_turn;
use crate::geometry::{Gravity, Intrinsics, Pose3D};
use crate::hdf::HdfDecision;
use crate::image::PixelBox;
use crate::perception::{
    BoxResult, ChangeError, Compiled, FloorMode, FrameReport, Perception, PerceptionError, Settings,
};
use crate::recording::model_box::{gt_box, GtBox3D};
use crate::recording::{bop_id, Dataset, RecordingError};

pub(crate) mod ap;
pub mod detected;
pub(crate) mod iou3d;
pub(crate) mod metrics;
pub(crate) mod report;
pub mod sweep;
pub mod tracks;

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
    /// A selected scene whose `scene_camera.json` lists no image (the daemon refuses it too).
    #[error("{}: the scene has no images (scene_camera.json lists none)", dir.display())]
    EmptyScene { dir: PathBuf },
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
    #[error("settings: {0}")]
    Settings(ChangeError),
    /// The perception error's message is part of this one's (not repeated as its source).
    #[error("scene {scene_id:06} image {im_id}: {error}")]
    Frame {
        scene_id: u32,
        im_id: u32,
        error: PerceptionError,
    },
    #[error("2D detector: {0}")]
    Detector(String),
    #[error(
        "scene {scene_id:06} image {im_id}: floor from extrinsics needs cam_R_w2c and cam_t_w2c \
         in scene_camera.json"
    )]
    NoExtrinsics { scene_id: u32, im_id: u32 },
    #[error("max depth must be a finite number > 0 metres, got {0}")]
    MaxDepth(f64),
    #[error("{}: cannot write mask: {reason}", path.display())]
    DumpMask { path: PathBuf, reason: String },
    #[error("{}: cannot write: {reason}", path.display())]
    Output { path: PathBuf, reason: String },
    #[error(
        "scene {scene_id} image {im_id}: no time_s in scene_camera.json, and tracking needs \
         the images' times (give --fps for a recording taken at a fixed rate)"
    )]
    NoFrameTimes { scene_id: u32, im_id: u32 },
    #[error(
        "scene {scene_id} image {im_id}: a ground-truth instance has no inst_id in \
         scene_gt.json, and tracking evaluation needs scene-stable instance ids (hdf3d synth \
         writes them)"
    )]
    NoInstanceIds { scene_id: u32, im_id: u32 },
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
    /// The model's X axis in the camera frame (the ground-truth yaw's direction).
    pub x_axis: [f64; 3],
    /// The scene-stable instance id (`inst_id`), when the recording has it.
    pub inst_id: Option<u32>,
    /// The instance's world-frame velocity, m/s (`vel_w_mps`), when the recording has it.
    pub vel_w_mps: Option<[f64; 3]>,
}

/// One frame with its evaluable ground truth.
#[derive(Debug)]
pub struct GtFrame<'a> {
    pub scene_id: u32,
    pub im_id: u32,
    pub frame: &'a CameraFrame,
    pub intrinsics: Intrinsics,
    /// When the image was taken, seconds from the scene's start (`time_s`), when known.
    pub time_s: Option<f64>,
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
/// on it. A selected scene without images or without `scene_gt.json` / `scene_gt_info.json` is
/// an error, as is a selection with no scene.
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
        if scene.image_ids().is_empty() {
            return Err(EvalError::EmptyScene {
                dir: scene.dir().to_path_buf(),
            });
        }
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
                    x_axis: {
                        let r = &inst.pose.cam_r_m2c;
                        [r[0], r[3], r[6]]
                    },
                    inst_id: inst.pose.inst_id,
                    vel_w_mps: inst.pose.vel_w_mps,
                });
            }
            stats.frames += 1;
            stats.instances += entries.len();
            f(&GtFrame {
                scene_id,
                im_id,
                frame: &frame,
                intrinsics,
                time_s: scene.camera(im_id).and_then(|c| c.time_s),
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
    /// 3D estimate; `None` when nothing was kept (or too little to publish).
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

    /// The result of an instance no region was filtered for (no detection matched it): IoU 0,
    /// no estimate.
    pub fn missed(gt_idx: usize) -> Self {
        Self {
            gt_idx,
            decision: HdfDecision::Empty,
            kept_pixels: 0,
            overlap_pixels: 0,
            iou: 0.0,
            pose: None,
            dist_error_m: None,
            yaw_error_deg: None,
            iou_3d: None,
        }
    }

    /// Scores one box the perception core filtered against its ground-truth instance.
    /// `frame` is the evaluation's floor frame.
    fn score(entry: &GtEntry<'_>, b: &BoxResult<'_>, width: usize, frame: &Gravity) -> Self {
        let (mut kept, mut overlap) = (0u64, 0u64);
        let gt = entry.mask;
        b.for_each_kept(|u, v| {
            kept += 1;
            overlap += u64::from(gt.get(v * width + u).is_some_and(|&m| m != 0));
        });
        let union = kept + entry.mask_pixels - overlap;
        let iou = if union > 0 {
            overlap as f64 / union as f64
        } else {
            0.0
        };
        let mut r = InstanceResult {
            gt_idx: entry.gt_idx,
            decision: b.decision,
            kept_pixels: kept,
            overlap_pixels: overlap,
            iou,
            pose: None,
            dist_error_m: None,
            yaw_error_deg: None,
            iou_3d: None,
        };
        r.set_pose(entry, b.pose.filter(|_| b.published), frame);
        r
    }

    /// Scores `pose` (the published one) against `entry`'s centre, yaw and box.
    fn set_pose(&mut self, entry: &GtEntry<'_>, pose: Option<Pose3D>, frame: &Gravity) {
        let dist_error_m = pose.map(|p| {
            let d: f64 = (0..3)
                .map(|a| (p.center_m[a] - entry.centre_m[a]).powi(2))
                .sum();
            d.sqrt()
        });
        let yaw_error_deg = match (pose, yaw_on_floor(entry.x_axis, frame)) {
            (Some(p), Some(g)) => yaw_on_floor(p.yaw_direction(), frame)
                .map(|e| normalize_half_turn(e - g).abs().to_degrees()),
            _ => None,
        };
        let iou_3d = match (pose, &entry.box3d) {
            (Some(p), Some(g)) => Some(iou3d::iou(
                &iou3d::UprightBox::from_pose(&p, frame),
                &iou3d::UprightBox::from_gt(g, frame),
            )),
            _ => None,
        };
        self.pose = pose;
        self.dist_error_m = dist_error_m.filter(|d| d.is_finite());
        self.yaw_error_deg = yaw_error_deg.filter(|d| d.is_finite());
        self.iou_3d = iou_3d;
    }
}

/// The angle of camera-frame direction `d` on the floor of `frame`, from `e1` towards `e2`;
/// `None` when it points along up (or the frame has no heading).
fn yaw_on_floor(d: [f64; 3], frame: &Gravity) -> Option<f64> {
    let (e1, e2) = frame.axes()?;
    let (x, y) = (dot(d, e1), dot(d, e2));
    (x.hypot(y) > 1e-6).then(|| y.atan2(x))
}

/// Time spent in the perception core (`hdf3d eval --timing`): no file reads, no decoding, no
/// scoring.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Timing {
    pub boxes: u64,
    pub pixels_per_box: f64,
    pub filter_pose_us_per_box: f64,
    pub frames: u64,
    pub core_us_per_frame: f64,
}

/// Accumulates [`Timing`].
#[derive(Debug, Clone, Copy, Default)]
pub struct TimingAccumulator {
    boxes: u64,
    pixels: u64,
    filter_pose_us: f64,
    frames: u64,
    core_us: f64,
}

impl TimingAccumulator {
    fn add(&mut self, report: &FrameReport, core_us: f64) {
        self.boxes += report.boxes as u64;
        self.pixels += report.box_pixels as u64;
        self.filter_pose_us += report.filter_us + report.pose_us;
        self.frames += 1;
        self.core_us += core_us;
    }

    pub fn finish(&self) -> Timing {
        let per = |v: f64, n: u64| if n > 0 { v / n as f64 } else { 0.0 };
        Timing {
            boxes: self.boxes,
            pixels_per_box: per(self.pixels as f64, self.boxes),
            filter_pose_us_per_box: per(self.filter_pose_us, self.boxes),
            frames: self.frames,
            core_us_per_frame: per(self.core_us, self.frames),
        }
    }
}

/// Runs the perception core on evaluation frames and scores what it kept: the same code the
/// daemon runs, with 2D detections made of ground-truth boxes (score 1) or a detector's.
#[derive(Debug, Default)]
pub struct Scorer {
    core: Perception,
    dets: Vec<Detection2D>,
    out: Vec<Detection3D>,
    /// The image-sized kept mask of a box, for `--dump-masks`.
    mask: Vec<u8>,
    /// The frame's scored boxes (detection index, result), until the stack pass is done.
    scored: Vec<(usize, InstanceResult)>,
    pub timing: TimingAccumulator,
    /// Frames where floor removal was asked for but no plane was found.
    pub frames_without_floor: usize,
}

/// The frame yaw and 3D IoU are scored in: the recording's floor (from its extrinsics), else
/// the camera's.
fn floor_frame(gf: &GtFrame<'_>) -> Gravity {
    gf.frame
        .floor_from_extrinsics
        .as_ref()
        .map_or(Gravity::CAMERA, Gravity::from_floor)
}

impl Scorer {
    pub fn new() -> Self {
        Self::default()
    }

    /// Ground-truth boxes as the frame's 2D detections (the `ground_truth` detector's), with
    /// `masks` (box-local, one per instance) narrowing them when given.
    pub fn gt_detections(
        &mut self,
        gf: &GtFrame<'_>,
        config: &Compiled,
        masks: Option<&[Vec<u8>]>,
    ) -> Result<(), EvalError> {
        self.dets.clear();
        for (i, e) in gf.instances.iter().enumerate() {
            let class_id = config.class_id(e.class_name).ok_or_else(|| {
                EvalError::Detector(format!(
                    "class {:?} is not in the class table",
                    e.class_name
                ))
            })?;
            let mask = masks
                .and_then(|m| m.get(i))
                .map(|m| BoxMask { data: m.clone() });
            self.dets
                .push(Detection2D::ground_truth(class_id, e.bbox, mask));
        }
        Ok(())
    }

    /// The 2D detections [`Scorer::run`] uses (to fill from a detector).
    pub fn detections_mut(&mut self) -> &mut Vec<Detection2D> {
        &mut self.dets
    }

    /// Runs the core on `gf` with the current detections and calls `on_box(det_index, result)`
    /// for each filtered detection that `target` maps to an instance (`target(det_index)`),
    /// scored against it. With `dump`, each scored box's kept mask goes to
    /// `DIR/SCENE_ID/IMID_GTIDX.png`. Returns the frame's 3D detections.
    pub fn run(
        &mut self,
        gf: &GtFrame<'_>,
        config: &Compiled,
        target: impl Fn(usize) -> Option<usize>,
        dump: Option<&Path>,
        mut on_box: impl FnMut(usize, InstanceResult),
    ) -> Result<&mut [Detection3D], EvalError> {
        let width = gf.frame.depth.width;
        let floor_frame = floor_frame(gf);
        let mut scoring = std::time::Duration::ZERO;
        let mut dump_err = None;
        let mask = &mut self.mask;
        let scored = &mut self.scored;
        scored.clear();
        let t0 = std::time::Instant::now();
        let report = self
            .core
            .process_with(gf.frame, &self.dets, config, &mut self.out, |b| {
                let Some(entry) = target(b.index).and_then(|i| gf.instances.get(i)) else {
                    return;
                };
                let t = std::time::Instant::now();
                let r = InstanceResult::score(entry, b, width, &floor_frame);
                if let (Some(dir), None) = (dump, &dump_err) {
                    mask.clear();
                    mask.resize(gf.frame.depth.len(), 0);
                    b.for_each_kept(|u, v| mask[v * width + u] = 255);
                    dump_err = dump_mask(dir, gf, entry.gt_idx, mask).err();
                }
                scoring += t.elapsed();
                scored.push((b.index, r));
            })
            .map_err(|e| EvalError::Frame {
                scene_id: gf.scene_id,
                im_id: gf.im_id,
                error: e,
            })?;
        let core = t0.elapsed().saturating_sub(scoring);
        // The boxes the stack pass turned after they were scored: their pose scored again.
        for &(index, pose) in self.core.restacked() {
            let entry = target(index).and_then(|i| gf.instances.get(i));
            let r = self.scored.iter_mut().find(|(i, _)| *i == index);
            if let (Some(entry), Some((_, r))) = (entry, r) {
                r.set_pose(entry, Some(pose), &floor_frame);
            }
        }
        for (index, r) in self.scored.drain(..) {
            on_box(index, r);
        }
        self.timing.add(&report, core.as_secs_f64() * 1e6);
        self.frames_without_floor += usize::from(report.no_floor);
        if let Some(e) = dump_err {
            return Err(e);
        }
        Ok(&mut self.out)
    }

    /// Scores every instance of `gf` on its ground-truth box (the `ground_truth` detector),
    /// in `GTIDX` order, into `results`. Returns the frame's 3D detections.
    pub fn score_gt_boxes(
        &mut self,
        gf: &GtFrame<'_>,
        config: &Compiled,
        dump: Option<&Path>,
        results: &mut Vec<InstanceResult>,
    ) -> Result<&mut [Detection3D], EvalError> {
        self.gt_detections(gf, config, None)?;
        results.clear();
        results.extend(
            gf.instances
                .iter()
                .map(|e| InstanceResult::missed(e.gt_idx)),
        );
        self.run(gf, config, Some, dump, |i, r| results[i] = r)
    }

    /// Tracks the 3D detections of the frame [`Scorer::run`] just processed with `tracks`
    /// (class ids into `class_names`), and scores the boxes the tracker turned to their track's
    /// length axis again: `results[target(detection)]` (`hold_length_axis`).
    pub fn track(
        &mut self,
        gf: &GtFrame<'_>,
        config: &Compiled,
        tracks: &mut tracks::TrackEval,
        class_names: &[String],
        target: impl Fn(usize) -> Option<usize>,
        results: &mut [InstanceResult],
    ) -> Result<(), EvalError> {
        let mut axes = self.core.length_axes(gf.frame, config);
        tracks.frame(gf, &mut self.out, class_names, &mut axes)?;
        let floor_frame = floor_frame(gf);
        for &(index, pose) in self.core.track_turned() {
            let Some(i) = target(index) else {
                continue;
            };
            if let (Some(entry), Some(r)) = (gf.instances.get(i), results.get_mut(i)) {
                r.set_pose(entry, Some(pose), &floor_frame);
            }
        }
        Ok(())
    }
}

/// What `hdf3d eval` runs.
#[derive(Debug, Clone)]
pub struct EvalConfig {
    pub selection: Selection,
    /// The perception settings, as a daemon's camera has them (filter parameters per class,
    /// floor removal, height windows, pose, minimum score and points).
    pub settings: Settings,
    /// RANSAC parameters for `floor.mode = ransac`.
    pub ransac: RansacParams,
    /// Write each kept mask to `DIR/SCENE_ID/IMID_GTIDX.png`.
    pub dump_masks: Option<PathBuf>,
}

impl EvalConfig {
    /// The settings compiled for `class_names`; the error names the field.
    pub fn compile(&self, class_names: &[String]) -> Result<Compiled, EvalError> {
        Compiled::new(self.settings.clone(), class_names)
            .map(|c| c.with_ransac(self.ransac))
            .map_err(EvalError::Settings)
    }
}

/// The class table of a dataset for ground-truth boxes: the `ground_truth` detector's (LOCO
/// first, then the dataset's other classes), so class ids agree with the daemon's.
pub fn gt_class_table(dataset: &Dataset) -> Vec<String> {
    GroundTruthDetector::class_table(dataset.classes().values().cloned())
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

/// Runs the evaluation on ground-truth boxes; with `tracks`, the frames' 3D detections are
/// tracked as the daemon tracks them, and the boxes its tracker turns are scored as published.
/// `on_frame` sees every frame and its instances' results (in `GTIDX` order); pass
/// `|_, _| Ok(())` when nothing more is needed.
pub fn evaluate(
    dataset: &Dataset,
    config: &EvalConfig,
    mut tracks: Option<&mut tracks::TrackEval>,
    mut on_frame: impl FnMut(&GtFrame<'_>, &[InstanceResult]) -> Result<(), EvalError>,
) -> Result<(EvalReport, WalkStats, Timing), EvalError> {
    let class_names = gt_class_table(dataset);
    let compiled = config.compile(&class_names)?;
    let floor_mode = config.settings.floor.mode;
    let mut scorer = Scorer::new();
    let mut acc = ClassAccumulators::default();
    let mut results = Vec::new();
    let mut stats = for_each_gt_frame(dataset, &config.selection, |gf| {
        if floor_mode == FloorMode::Extrinsics && gf.frame.floor_from_extrinsics.is_none() {
            return Err(EvalError::NoExtrinsics {
                scene_id: gf.scene_id,
                im_id: gf.im_id,
            });
        }
        scorer.score_gt_boxes(gf, &compiled, config.dump_masks.as_deref(), &mut results)?;
        if let Some(t) = tracks.as_deref_mut() {
            scorer.track(gf, &compiled, t, &class_names, Some, &mut results)?;
        }
        for (entry, r) in gf.instances.iter().zip(&results) {
            tracing::trace!(
                scene = gf.scene_id,
                im = gf.im_id,
                gt = entry.gt_idx,
                iou = r.iou,
                "instance scored"
            );
            acc.add(entry.class_name, r);
        }
        on_frame(gf, &results)
    })?;
    stats.frames_without_floor = scorer.frames_without_floor;
    if stats.instances == 0 {
        return Err(no_instances(dataset, &config.selection, &stats));
    }
    Ok((acc.report(), stats, scorer.timing.finish()))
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
