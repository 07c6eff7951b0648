//! The perception core: one camera frame, its 2D detections and a compiled per-camera
//! configuration in, the frame's 3D detections out. The daemon's pipeline, `hdf3d eval`,
//! `hdf3d sweep` and the benches all run this one chain per box:
//!
//! region (box, or the detection's mask) -> floor left out (listed classes; with the depth gate's
//! `floor_out` every box read whole) -> HDF -> depth gate (when on) -> a box read whole kept to a
//! region that reaches its four sides (`frame_check`, [`framing`]) -> height window (listed
//! classes) -> a mask's kept range grown along depth (`mask_depth = "grown"`, amodal pose,
//! [`grow`], within the gate's limits) -> pose (amodal: the floor band left out of a box read,
//! `floor_band`, every read trimmed to the class's largest height, `trim_height`, extents
//! trimmed to the class's largest, `trim_to_prior`, and the free-space
//! check, `free_space`) -> minimum points; then, once the
//! frame's boxes are all posed, one length axis a stack (amodal pose, `align_stacks`), and
//! for masked goods a row, settled boxes leading (`align_rows`, [`crate::geometry::stack`]).
//!
//! Owns: [`Settings`] (the one configuration type, [`settings`]), [`Compiled`] (those settings
//! turned into tables indexed by class id whenever they change, so the per-box path does no
//! string lookup and no allocation), [`Perception`] (the reusable per-camera state: filter, pose,
//! floor mask, height window, region buffer) and [`PerceptionError`] (a frame that cannot be
//! processed: every one names the frame and what was wrong). Pure: no I/O, no transport.

use std::time::Instant;

use crate::detections::{Detection2D, Detection3D};
use crate::frame::CameraFrame;
use crate::geometry::floor::{write_floor_mask, FloorFitter, FloorPlane, RansacParams};
use crate::geometry::gate;
use crate::geometry::stack::{self, HeightWindow, Placed, Stacks};
use crate::geometry::{
    amodal_pose3d, AmodalContext, AmodalFit, ClassMotion, Gravity, Intrinsics, Pose3D,
    PoseEstimator, PoseMode, SizePrior,
};
use crate::hdf::{HdfDecision, HdfFilter, HdfParams};
use crate::image::{with_depth_view, DepthImage, DepthRange, PixelBox, Roi};
use crate::tracking::{LengthAxes, LengthAxis};

pub mod framing;
pub mod grow;
pub mod settings;

pub use settings::{
    change_from_pairs, ChangeError, DepthGate, FloorBand, FloorMode, FloorSettings, MaskDepth,
    RoiMode, Settings,
};

/// Why a frame could not be processed. Each names the frame (its sequence number).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PerceptionError {
    #[error("frame {seq} has no camera intrinsics: cannot place boxes in 3D")]
    NoIntrinsics { seq: u64 },
    #[error(
        "frame {seq}: intrinsics fx={fx:e} fy={fy:e} cx={cx:e} cy={cy:e} are not a camera's \
         (focal lengths must be finite and positive, the centre finite)"
    )]
    BadIntrinsics {
        seq: u64,
        fx: f64,
        fy: f64,
        cx: f64,
        cy: f64,
    },
    #[error("frame {seq}: RGB is {rgb_w} x {rgb_h} but depth is {depth_w} x {depth_h}")]
    SizeMismatch {
        seq: u64,
        rgb_w: usize,
        rgb_h: usize,
        depth_w: usize,
        depth_h: usize,
    },
    #[error("frame {seq}: depth holds {got} pixels for {width} x {height}")]
    DepthLength {
        seq: u64,
        width: usize,
        height: usize,
        got: usize,
    },
    #[error(
        "frame {seq}, detection {index}: class id {class_id} is not in the class table of \
         {classes} classes"
    )]
    UnknownClass {
        seq: u64,
        index: usize,
        class_id: u32,
        classes: usize,
    },
    #[error(
        "frame {seq}, detection {index}: box {bbox:?} does not fit the {width} x {height} image"
    )]
    BoxOutside {
        seq: u64,
        index: usize,
        bbox: PixelBox,
        width: usize,
        height: usize,
    },
    #[error("frame {seq}, detection {index}: mask of {got} bytes for a box of {expected} pixels")]
    MaskLength {
        seq: u64,
        index: usize,
        expected: usize,
        got: usize,
    },
}

/// How objects of class `class_id` move, by its size prior ([`ClassMotion::Any`] without one).
fn class_motion(plans: &[ClassPlan], class_id: u32) -> ClassMotion {
    plans
        .get(class_id as usize)
        .and_then(|plan| plan.prior)
        .map_or(ClassMotion::Any, |prior| prior.motion)
}

/// What the per-box path needs of one class, looked up by class id.
#[derive(Debug, Clone, Copy, PartialEq)]
struct ClassPlan {
    params: HdfParams,
    floor: bool,
    window_m: Option<f64>,
    /// The class's size prior for the amodal pose.
    prior: Option<SizePrior>,
    /// The class's largest 3D diagonal, metres, when the depth gate is on and it has a prior.
    gate_diameter_m: Option<f64>,
    /// The gate leaves the floor out of a box read whole (`floor_out`).
    gate_floor_out: bool,
    /// How far a mask's kept range may grow along depth, metres (the class's largest
    /// diagonal), when masks are grown and it has a prior.
    grow_reach_m: Option<f64>,
}

/// [`Settings`] compiled for one class table: validated against it, and turned into one
/// [`ClassPlan`] per class id. Build it whenever the settings change; the per-box path reads
/// only these tables.
#[derive(Debug, Clone, PartialEq)]
pub struct Compiled {
    settings: Settings,
    class_names: Vec<String>,
    plans: Vec<ClassPlan>,
    /// The mounting plane, when floor removal uses it.
    mounting: Option<FloorPlane>,
    ransac: RansacParams,
}

impl Compiled {
    /// Validates `settings` against the class table `class_names` (class id = index) and
    /// compiles them. The error names the field.
    pub fn new(settings: Settings, class_names: &[String]) -> Result<Self, ChangeError> {
        settings.validate(Some(class_names))?;
        let floor = &settings.floor;
        let plans = class_names
            .iter()
            .map(|name| {
                let prior = settings.sizes.get(name).copied();
                let gate_diameter_m = prior
                    .filter(|_| settings.gates())
                    .map(|p| p.largest_diagonal_m());
                ClassPlan {
                    params: *settings.params_for(name),
                    floor: floor.applies_to(name),
                    window_m: settings.height_windows.get(name).copied(),
                    prior,
                    gate_diameter_m,
                    gate_floor_out: settings.depth_gate == DepthGate::FloorOut
                        && gate_diameter_m.is_some(),
                    grow_reach_m: prior
                        .filter(|_| settings.grows_masks())
                        .map(|p| p.largest_diagonal_m()),
                }
            })
            .collect();
        let mounting = match floor.mode {
            FloorMode::Mounting => Some(settings.mounting.floor().map_err(|e| ChangeError {
                field: "mounting".into(),
                reason: e.to_string(),
            })?),
            _ => None,
        };
        Ok(Self {
            settings,
            class_names: class_names.to_vec(),
            plans,
            mounting,
            ransac: RansacParams::default(),
        })
    }

    /// With other RANSAC parameters for floor fitting (`eval` exposes them).
    pub fn with_ransac(mut self, ransac: RansacParams) -> Self {
        self.ransac = ransac;
        self
    }

    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    pub fn class_names(&self) -> &[String] {
        &self.class_names
    }

    /// The class id of `name` in this table.
    pub fn class_id(&self, name: &str) -> Option<u32> {
        self.class_names
            .iter()
            .position(|n| n == name)
            .and_then(|i| u32::try_from(i).ok())
    }
}

/// What the core did with one frame, besides its detections.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FrameReport {
    /// Boxes filtered (detections at or above the minimum score).
    pub boxes: usize,
    /// Their pixels, in all.
    pub box_pixels: usize,
    /// Time in the filter (with floor removal and the height window), microseconds.
    pub filter_us: f64,
    /// Time in the pose, microseconds.
    pub pose_us: f64,
    /// Floor removal was asked for (a listed class was boxed) but no floor plane was found:
    /// the frame was filtered without it.
    pub no_floor: bool,
}

/// One filtered box, as the inspection hook of [`Perception::process_with`] sees it.
#[derive(Debug)]
pub struct BoxResult<'a> {
    /// Index of the detection in the frame's input.
    pub index: usize,
    pub decision: HdfDecision,
    /// The 3D box; `None` when nothing was kept.
    pub pose: Option<Pose3D>,
    /// Whether it was published (it has at least the minimum points).
    pub published: bool,
    depth: &'a DepthImage,
    roi: Roi<'a>,
}

impl BoxResult<'_> {
    /// Calls `f(u, v)` for every kept pixel (full-image coordinates, row-major): the pixels the
    /// pose was estimated from.
    pub fn for_each_kept(&self, mut f: impl FnMut(usize, usize)) {
        let Some(range) = self.decision.kept_range() else {
            return;
        };
        let roi = &self.roi;
        with_depth_view!(self.depth, |view| {
            if let Some(keys) = view.key_range(&range) {
                roi.for_each_kept(&view, &keys, |u, v, _| f(u, v));
            }
        });
    }
}

/// The frame's floor mask, computed on first use in a frame (only frames with a box of a
/// listed class pay for it).
#[derive(Debug, Default)]
struct FloorCache {
    fitter: FloorFitter,
    mask: Vec<u8>,
    /// `Some(plane)` once the plane is looked for in the current frame.
    plane: Option<Option<FloorPlane>>,
    /// Whether `mask` is the current frame's.
    masked: bool,
}

impl FloorCache {
    /// Forgets the last frame's plane and mask.
    fn reset(&mut self) {
        self.plane = None;
        self.masked = false;
    }

    /// The current frame's floor plane from the settings' source, looked for once a frame.
    /// With floor removal off, the amodal pose and the depth gate still fit one (RANSAC).
    fn plane(&mut self, frame: &CameraFrame, k: &Intrinsics, c: &Compiled) -> Option<FloorPlane> {
        let fitter = &mut self.fitter;
        *self
            .plane
            .get_or_insert_with(|| match c.settings.floor.mode {
                FloorMode::Off if c.settings.pose == PoseMode::Amodal || c.settings.gates() => {
                    fitter.fit(&frame.depth, k, &c.ransac)
                }
                FloorMode::Off => None,
                FloorMode::Mounting => c.mounting,
                FloorMode::Extrinsics => frame.floor_from_extrinsics,
                FloorMode::Ransac => fitter.fit(&frame.depth, k, &c.ransac),
            })
    }

    /// The current frame's floor mask, computed once a frame.
    fn get(&mut self, frame: &CameraFrame, k: &Intrinsics, c: &Compiled) -> Option<&[u8]> {
        let plane = self.plane(frame, k, c)?;
        if !self.masked {
            let margin = c.settings.floor.margin_m;
            let px = write_floor_mask(&frame.depth, k, &plane, margin, &mut self.mask);
            tracing::trace!(seq = frame.seq, floor_px = px, "floor");
            self.masked = true;
        }
        Some(&self.mask[..])
    }
}

/// The reusable per-camera state of the core. One per inference thread (or evaluation); once
/// warm it does not allocate.
#[derive(Debug, Default)]
pub struct Perception {
    filter: HdfFilter,
    pose: PoseEstimator,
    window: HeightWindow,
    floor: FloorCache,
    /// A box's region when the floor is left out of it: box-local, non-zero = read.
    region: Vec<u8>,
    growth: grow::Growth,
    /// The readings along a box's sides, for `frame_check`.
    sides: framing::Sides,
    /// The frame's published amodal boxes, for one length axis a stack and a track.
    fits: Vec<Fitted>,
    placed: Vec<Placed>,
    stacks: Stacks,
    turns: Vec<usize>,
    /// The frame's boxes turned to their stack: (detection index, new pose).
    restacked: Vec<(usize, Pose3D)>,
    /// The frame's boxes turned to their track's length axis: (detection index, new pose).
    track_turned: Vec<(usize, Pose3D)>,
}

/// One published amodal box of the frame: its detection, its place in the output and its fit.
#[derive(Debug, Clone, Copy)]
struct Fitted {
    index: usize,
    out: usize,
    class_id: u32,
    fit: AmodalFit,
    /// Its kept points.
    points: usize,
    /// Turned once already (to its stack, or to its track): not turned again.
    turned: bool,
    /// Read through the detection's mask (else its whole box: what else lies at the object's
    /// depth was read with it).
    masked: bool,
}

impl Fitted {
    /// The box turned a quarter (its other horizontal axis taken for the length), its assumed
    /// part grown again (with the free-space check when `free_space`); `None` when it cannot be.
    fn turn(&self, depth: &DepthImage, k: &Intrinsics, free_space: bool) -> Option<Pose3D> {
        let turned = with_depth_view!(depth, |view| stack::turn(&view, k, &self.fit, free_space));
        turned.and_then(|b| {
            amodal_pose3d(
                &self.fit.gravity,
                &b,
                self.points,
                (self.fit.surface_m, self.fit.surface),
            )
        })
    }
}

impl Perception {
    pub fn new() -> Self {
        Self::default()
    }

    /// The frame's 3D detections from its 2D detections, into `out` (cleared first).
    pub fn process(
        &mut self,
        frame: &CameraFrame,
        detections: &[Detection2D],
        config: &Compiled,
        out: &mut Vec<Detection3D>,
    ) -> Result<FrameReport, PerceptionError> {
        self.process_with(frame, detections, config, out, |_| {})
    }

    /// The boxes of the last frame that one length axis a stack turned (`align_stacks`): their
    /// detection index and the pose published instead of the one [`BoxResult::pose`] gave.
    pub fn restacked(&self) -> &[(usize, Pose3D)] {
        &self.restacked
    }

    /// The boxes of the last frame that the tracker turned to their track's length axis
    /// ([`Perception::length_axes`]): their detection index and their new pose.
    pub fn track_turned(&self) -> &[(usize, Pose3D)] {
        &self.track_turned
    }

    /// The last frame's 3D detections' length axes for the tracker, and their boxes turned a
    /// quarter ([`LengthAxes`]); `frame` and `config` must be the ones it was processed with.
    /// A detection is indexed by its place in the output.
    pub fn length_axes<'a>(
        &'a mut self,
        frame: &'a CameraFrame,
        config: &'a Compiled,
    ) -> FrameAxes<'a> {
        FrameAxes {
            free_space: config.settings.free_space,
            plans: &config.plans,
            core: self,
            frame,
        }
    }

    /// [`Perception::process`], calling `inspect` on every filtered box (evaluation scores the
    /// kept pixels there) as soon as it is posed: a box that the stack pass then turns is in
    /// [`Perception::restacked`]. The frame is checked whole before any box is filtered: on
    /// error `out` is empty.
    pub fn process_with(
        &mut self,
        frame: &CameraFrame,
        detections: &[Detection2D],
        config: &Compiled,
        out: &mut Vec<Detection3D>,
        mut inspect: impl FnMut(&BoxResult<'_>),
    ) -> Result<FrameReport, PerceptionError> {
        out.clear();
        self.fits.clear();
        self.restacked.clear();
        self.track_turned.clear();
        let k = check_frame(frame, detections, config)?;
        let s = &config.settings;
        let depth = &frame.depth;
        let min_points = s.min_points.max(settings::MIN_POINTS);
        let mut report = FrameReport::default();
        self.floor.reset();
        let amodal = s.pose == PoseMode::Amodal;
        for (index, d) in detections.iter().enumerate() {
            if d.score < s.min_score {
                continue;
            }
            // Checked by `check_frame`.
            let Some(plan) = config.plans.get(d.class_id as usize) else {
                continue;
            };
            let t0 = Instant::now();
            // The detection's own mask, when it is read.
            let own_mask = d.mask.as_ref().filter(|_| s.roi == settings::RoiMode::Mask);
            let mut roi = match own_mask {
                Some(m) => Roi::masked(d.bbox, &m.data),
                None => Roi::boxed(d.bbox),
            };
            // `floor_out` also leaves the floor out of a box read whole (a mask already leaves
            // it out, and keeps an object's bottom boards, which the floor margin would take).
            let gate_floor = plan.gate_floor_out && roi.mask.is_none();
            if plan.floor || gate_floor {
                match self.floor.get(frame, &k, config) {
                    Some(floor) => {
                        exclude_into(&roi, floor, depth.width, &mut self.region);
                        roi = Roi::masked(d.bbox, &self.region);
                    }
                    None => report.no_floor |= plan.floor,
                }
            }
            let mut decision = self.filter.run(depth, &roi, &plan.params);
            let mut limits = None;
            if let Some(diameter) = plan.gate_diameter_m {
                let plane = self.floor.plane(frame, &k, config);
                limits = gate::limits(depth, plane.as_ref(), &k, d.bbox, diameter);
                if let Some(range) = limits {
                    decision = self.filter.limit(decision, range, &plan.params);
                }
            }
            if s.checks_frames() && own_mask.is_none() {
                self.sides.read(depth, &roi);
                let sides = &self.sides;
                decision = self
                    .filter
                    .framing(decision, limits, &plan.params, |r| sides.frames(r));
            }
            let kept = decision.kept_range();
            if let (Some(h), Some(range)) = (plan.window_m, kept) {
                if self.window.narrow(depth, &roi, &range, &k, h).is_some() {
                    roi = Roi::masked(d.bbox, self.window.mask());
                }
            }
            let t1 = Instant::now();
            let ctx = if amodal {
                AmodalContext {
                    gravity: self
                        .floor
                        .plane(frame, &k, config)
                        .map_or(Gravity::CAMERA, |p| Gravity::from_floor(&p)),
                    prior: plan.prior.as_ref(),
                    free_space: s.free_space,
                    trim_to_prior: s.trim_to_prior,
                    mask_read: own_mask.is_some(),
                    floor_band: s.floor_band.leaves_out(own_mask.is_some()),
                    trim_height: s.trim_height,
                }
            } else {
                AmodalContext::default()
            };
            // A mask read (the detection's, not a box) grown along depth for the pose.
            let pose_range = match (kept, plan.grow_reach_m) {
                (Some(r), Some(reach)) if own_mask.is_some() => {
                    // Within the depth gate's limits, when it is on: where the object can be.
                    let g = self.growth.grow(depth, &roi, r, reach);
                    Some(match limits {
                        Some(l) => DepthRange {
                            lo_m: g.lo_m.max(l.lo_m).min(r.lo_m),
                            hi_m: g.hi_m.min(l.hi_m).max(r.hi_m),
                        },
                        None => g,
                    })
                }
                _ => kept,
            };
            let pose =
                pose_range.and_then(|r| self.pose.estimate_with(depth, &roi, &r, &k, s.pose, &ctx));
            let t2 = Instant::now();
            report.boxes += 1;
            report.box_pixels += d.bbox.area();
            report.filter_us += (t1 - t0).as_secs_f64() * 1e6;
            report.pose_us += (t2 - t1).as_secs_f64() * 1e6;
            let published = pose.is_some_and(|p| p.points >= min_points);
            if let (true, Some(pose)) = (published, pose) {
                if let (true, Some(fit)) = (amodal, self.pose.last_amodal()) {
                    self.fits.push(Fitted {
                        index,
                        out: out.len(),
                        class_id: d.class_id,
                        fit: *fit,
                        points: pose.points,
                        turned: false,
                        masked: own_mask.is_some(),
                    });
                }
                out.push(Detection3D {
                    class_id: d.class_id,
                    score: d.score,
                    bbox: d.bbox,
                    pose,
                    track: None,
                });
            }
            inspect(&BoxResult {
                index,
                decision,
                pose,
                published,
                depth,
                roi,
            });
        }
        if s.align_stacks && self.fits.len() > 1 {
            let t = Instant::now();
            self.align_stacks(depth, &k, s.free_space, (&config.plans, s.align_rows), out);
            report.pose_us += t.elapsed().as_secs_f64() * 1e6;
        }
        Ok(report)
    }

    /// One length axis a stack (and, with `align_rows`, a row of the classes `plans` say are
    /// carried): turns the frame's boxes that lie a quarter turn from their group's axis
    /// ([`Stacks::misaligned`]: with `align_rows`, the settled masked boxes of their stack or
    /// row, else their stack's top box) in `out`, and lists them in `restacked`.
    fn align_stacks(
        &mut self,
        depth: &DepthImage,
        k: &Intrinsics,
        free_space: bool,
        (plans, align_rows): (&[ClassPlan], bool),
        out: &mut [Detection3D],
    ) {
        self.placed.clear();
        self.placed.extend(self.fits.iter().map(|f| Placed {
            class_id: f.class_id,
            floor_box: f.fit.fitted,
            can_turn: f.fit.can_turn(),
            masked: f.masked,
            in_rows: class_motion(plans, f.class_id) == ClassMotion::Carried,
        }));
        self.stacks
            .misaligned(&self.placed, align_rows, &mut self.turns);
        for &i in &self.turns {
            let f = &mut self.fits[i];
            let Some(d) = out.get_mut(f.out) else {
                continue;
            };
            if let Some(pose) = f.turn(depth, k, free_space) {
                tracing::trace!(
                    detection = f.index,
                    yaw_from = d.pose.yaw_rad,
                    yaw_to = pose.yaw_rad,
                    "turned to its stack's or row's length axis"
                );
                d.pose = pose;
                f.turned = true;
                self.restacked.push((f.index, pose));
            }
        }
    }
}

/// A processed frame's amodal boxes as the tracker reads them ([`Perception::length_axes`]): a
/// box is settled when its class's size prior rules out the other length axis, else open, and
/// turnable unless it was turned already (to its stack); it moves as its class's prior says
/// ([`SizePrior::motion`]).
pub struct FrameAxes<'a> {
    core: &'a mut Perception,
    frame: &'a CameraFrame,
    free_space: bool,
    plans: &'a [ClassPlan],
}

impl FrameAxes<'_> {
    fn fitted(&self, out: usize) -> Option<usize> {
        self.core.fits.iter().position(|f| f.out == out)
    }
}

impl LengthAxes for FrameAxes<'_> {
    fn axis(&self, i: usize) -> LengthAxis {
        match self.fitted(i).map(|f| &self.core.fits[f]) {
            None => LengthAxis::Unknown,
            // A box read whole holds what else lies at the object's depth (the floor, a load,
            // a neighbour), and its faces and extents are as often theirs: no evidence.
            Some(f) if !f.masked => LengthAxis::Unknown,
            Some(f) if !f.fit.can_turn() => LengthAxis::Settled,
            Some(f) => LengthAxis::Open {
                turnable: !f.turned,
            },
        }
    }

    fn motion(&self, i: usize) -> ClassMotion {
        self.fitted(i).map_or(ClassMotion::Any, |f| {
            class_motion(self.plans, self.core.fits[f].class_id)
        })
    }

    fn turn(&mut self, i: usize) -> Option<Pose3D> {
        let fi = self.fitted(i)?;
        let k = self.frame.intrinsics.filter(Intrinsics::is_valid)?;
        let f = self.core.fits[fi];
        if f.turned || !f.fit.can_turn() {
            return None;
        }
        let pose = f.turn(&self.frame.depth, &k, self.free_space)?;
        self.core.fits[fi].turned = true;
        self.core.track_turned.push((f.index, pose));
        tracing::trace!(detection = f.index, "turned to its track's length axis");
        Some(pose)
    }
}

/// Checks what every box relies on, so that a bad frame is refused whole: usable intrinsics,
/// RGB and depth of one size, class ids in the table, boxes inside the image, masks of their
/// box's size.
fn check_frame(
    frame: &CameraFrame,
    detections: &[Detection2D],
    config: &Compiled,
) -> Result<Intrinsics, PerceptionError> {
    let seq = frame.seq;
    let k = frame
        .intrinsics
        .ok_or(PerceptionError::NoIntrinsics { seq })?;
    if !k.is_valid() {
        return Err(PerceptionError::BadIntrinsics {
            seq,
            fx: k.fx,
            fy: k.fy,
            cx: k.cx,
            cy: k.cy,
        });
    }
    let (w, h) = (frame.depth.width, frame.depth.height);
    let rgb = &frame.rgb;
    if !rgb.rgb.is_empty() && (rgb.width, rgb.height) != (w, h) {
        return Err(PerceptionError::SizeMismatch {
            seq,
            rgb_w: rgb.width,
            rgb_h: rgb.height,
            depth_w: w,
            depth_h: h,
        });
    }
    if frame.depth.len() != w * h {
        return Err(PerceptionError::DepthLength {
            seq,
            width: w,
            height: h,
            got: frame.depth.len(),
        });
    }
    for (index, d) in detections.iter().enumerate() {
        if d.class_id as usize >= config.plans.len() {
            return Err(PerceptionError::UnknownClass {
                seq,
                index,
                class_id: d.class_id,
                classes: config.plans.len(),
            });
        }
        if !d.bbox.fits(w, h) {
            return Err(PerceptionError::BoxOutside {
                seq,
                index,
                bbox: d.bbox,
                width: w,
                height: h,
            });
        }
        if let Some(m) = &d.mask {
            if m.data.len() != d.bbox.area() {
                return Err(PerceptionError::MaskLength {
                    seq,
                    index,
                    expected: d.bbox.area(),
                    got: m.data.len(),
                });
            }
        }
    }
    Ok(k)
}

/// Writes the box-local region of `roi` without the pixels an image-sized `exclude` mask marks
/// (non-zero) into `out`: 255 = read, 0 = not.
fn exclude_into(roi: &Roi<'_>, exclude: &[u8], width: usize, out: &mut Vec<u8>) {
    let b = roi.bbox;
    let bw = b.width();
    out.clear();
    out.resize(b.area(), 0);
    for (j, v) in (b.y1..=b.y2).enumerate() {
        let ex = &exclude[v * width + b.x1..=v * width + b.x2];
        let dst = &mut out[j * bw..(j + 1) * bw];
        match roi.mask {
            None => {
                for (o, &e) in dst.iter_mut().zip(ex) {
                    *o = if e == 0 { 255 } else { 0 };
                }
            }
            Some(m) => {
                let src = &m[j * bw..(j + 1) * bw];
                for ((o, &e), &mv) in dst.iter_mut().zip(ex).zip(src) {
                    *o = if e == 0 && mv != 0 { 255 } else { 0 };
                }
            }
        }
    }
}

#[cfg(test)]
pub(crate) mod tests;
