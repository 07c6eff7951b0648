//! The one configuration of the perception core, as users write it: per-class filter
//! parameters (a default and per-class overrides), floor removal, the camera's mounting (the
//! floor's height and tilt, and the frames the daemon tracks and publishes in), height windows,
//! the depth gate, pose mode and the minimum score and points of a published detection. The daemon's TOML (`settings` of a
//! camera), its remote changes ([`Settings::apply_change`], all-or-nothing, naming the field of
//! any invalid change) and `hdf3d eval` all fill this one type; [`super::Compiled`] turns it
//! into tables by class id for the per-box path.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::geometry::{CoordinateFrame, Mounting, PoseMode, SizePrior};
use crate::hdf::{HdfParams, ParamsError};
use crate::num::{json_kind, Shown};

/// A camera's remotely changeable settings, applied from the next frame after a change.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Settings {
    /// How the 3D box and yaw are estimated: `paper`, `oriented` or `amodal` (the default: the
    /// whole object, gravity-aligned; up from the floor plane of `floor`, or with floor removal
    /// off from a RANSAC floor fitted for it alone, else the camera's -Y).
    #[serde(default = "default_pose")]
    pub pose: PoseMode,
    /// 2D detections scoring below this are dropped, in [0, 1].
    #[serde(default = "default_min_score")]
    pub min_score: f32,
    /// 3D boxes estimated from fewer kept depth points are dropped; at least [`MIN_POINTS`].
    #[serde(default = "default_min_points")]
    pub min_points: usize,
    /// HDF parameters for classes without their own entry.
    #[serde(default)]
    pub default: HdfParams,
    /// HDF parameters by class name.
    #[serde(default)]
    pub classes: BTreeMap<String, HdfParams>,
    /// Floor removal before the filter (ours; off by default, which is paper mode).
    #[serde(default)]
    pub floor: FloorSettings,
    /// The camera's mounting on the robot (camera -> base): the output and tracking frames
    /// and, with floor mode `mounting`, the floor's height and tilt derive from it.
    #[serde(default)]
    pub mounting: Mounting,
    /// Height windows for stacked objects (ours; empty by default, which is paper mode): class
    /// name -> metres; the class's kept pixels are narrowed to the band of camera-frame height
    /// that holds the most of them ([`crate::geometry::stack`]).
    #[serde(default)]
    pub height_windows: BTreeMap<String, f64>,
    /// Size priors by class name for the amodal pose: `[smallest, typical, largest]` metres for
    /// `length_m`, `width_m`, `height_m`, `on_floor`, `forks_m`, `footprints_m` and how the
    /// class moves, for the tracker, `motion` ([`SizePrior`]). Defaults: the LOCO classes'
    /// standard objects ([`crate::geometry::amodal::default_priors`]); an entry given replaces
    /// the class's default (keys it leaves out: `false`, 0, no footprints and `any`).
    #[serde(default = "default_sizes")]
    pub sizes: BTreeMap<String, SizePrior>,
    /// What the filter reads of a detection: `mask` (the default: the segment model's mask
    /// inside the box when the detection has one, else the box) or `box` (paper mode: the whole
    /// box, masks ignored).
    #[serde(default)]
    pub roi: RoiMode,
    /// Depth limits on what the filter keeps (ours; `off` is paper mode): `floor` (the
    /// default) keeps a box's kept depths to those its object can be at, from the class's
    /// largest size against the box's angular size, from where the box's bottom edge meets the
    /// floor, and, for an object seen standing on the floor, not much nearer than that
    /// ([`crate::geometry::gate`]); `floor_out` also leaves the floor's pixels out of a box read
    /// whole (without a mask). The floor is the plane of `floor`, or with floor removal
    /// off a RANSAC floor fitted for it; classes without a size prior (`sizes`) are not gated,
    /// nor is paper mode (`pose = "paper"`: the paper's filter, whatever this says).
    #[serde(default = "default_depth_gate")]
    pub depth_gate: DepthGate,
    /// What the amodal pose reads of a detection's mask along depth (ours): `grown` (the
    /// default): the filter's kept depth range grown over the mask's own readings while they
    /// stay dense, up to the class's largest size beyond it and within the depth gate's limits
    /// ([`super::grow`]), so that the whole visible object makes the box, not its dominant
    /// depth slice; `region`: the filter's kept region, as in paper mode. With the floor band
    /// left out of mask reads too ([`Self::floor_band`]), `grown` makes better boxes from
    /// ground-truth masks and from the shipped model's on both synthetic scene families and
    /// every sensor model (README, "3D boxes"). Only with `pose = "amodal"`, a mask read
    /// (`roi = "mask"` and a segmentation model) and a size prior; the 2D kept mask stays the
    /// filter's.
    #[serde(default)]
    pub mask_depth: MaskDepth,
    /// Which reads the amodal pose leaves the floor band out of (ours): the points within
    /// 2 cm of the floor plane, plus 0.5 cm a metre of depth ([`crate::geometry::FLOOR_BAND_M`]).
    /// `all` (the default): every read, a box's (whose region holds the floor around the
    /// object at its depth, which the yaw search and the extents would take for the object's)
    /// and a mask's (a segmenter's masks spill onto the floor at the object's base, and a mask
    /// grown along depth, [`Self::mask_depth`], would grow into it; a perfect mask loses a
    /// pallet's bottom boards and a forklift's lowered forks); `boxes`: a box read whole only
    /// (the default before masks were grown); `keep`: no read. Only with `pose = "amodal"` and the floor known (the plane of `floor`,
    /// or a RANSAC floor fitted for the pose); kept when fewer than 10 points would stay. The
    /// filter's decision and the 2D kept mask do not change.
    #[serde(default)]
    pub floor_band: FloorBand,
    /// Whether the amodal pose checks how far a box's assumed extents reach against what the
    /// camera sees through (ours; `true`, the default): an extent grown to the class's typical
    /// one whose grown part the depth image sees through (beyond the object's own see-through
    /// share) is grown only halfway from the class's smallest ([`crate::geometry::free_space`]).
    /// When the prior lets either horizontal axis be the length, the box may also be turned a
    /// quarter, the other axis taken for the length, when its assumed part is then seen through
    /// clearly less. Only with `pose = "amodal"` and a size prior; the measured part does not
    /// change. `false` grows every assumed extent to the typical one.
    #[serde(default = "default_free_space")]
    pub free_space: bool,
    /// Whether the amodal pose narrows a measured extent longer than the class's largest to it
    /// (ours; `true`, the default): the points beyond belong to a neighbour read with the
    /// object (a box read by its depth; a neighbour at the same depth), and the extent keeps
    /// the densest stretch of the class's largest length that holds the points' median; the
    /// box, yaw included, is then fitted again to the points within it
    /// ([`crate::geometry::amodal::fit_spans`]). Only with `pose = "amodal"` and a size prior.
    /// `false` keeps every measured extent as measured.
    #[serde(default = "default_trim_to_prior")]
    pub trim_to_prior: bool,
    /// Whether the amodal pose trims a read's points in height to the class's largest before
    /// its fit (ours; `true`, the default): no object of a class is taller, so the points above
    /// or below the densest stretch of that height holding their median height are something
    /// else read at the object's depth (the beam a racked pallet stands on, what is seen past
    /// it, a stereo camera's smear of its edges), which the yaw search would take for a face
    /// ([`crate::geometry::AmodalContext::trim_height`]). Only with `pose = "amodal"` and a
    /// size prior. `false` fits every kept point.
    #[serde(default = "default_trim_height")]
    pub trim_height: bool,
    /// Whether the amodal pose gives a stack one length axis (ours; `true`, the default): of
    /// a frame's boxes of one class lying on each other, the top one's top face is seen from
    /// above, the lower ones' front faces alone often cannot say which side is the length, so a
    /// box a quarter turn from its stack's top box is turned to it, where its class's prior
    /// allows ([`crate::geometry::stack`]). Only with `pose = "amodal"`. `false` leaves each
    /// box as its own fit made it.
    #[serde(default = "default_align_stacks")]
    pub align_stacks: bool,
    /// Whether, with `align_stacks`, goods stored side by side share a length axis too, and
    /// settled boxes lead (ours; `true`, the default): of a frame's boxes read through masks,
    /// those of one carried class (`motion = "carried"`: pallets, KLTs, stillages) lying in a
    /// row or a stack form a group, and a box of a group that holds boxes whose prior settles
    /// their axis (a side seen longer than any width of the class) takes their axis, ahead of
    /// its stack's top box ([`crate::geometry::stack::Stacks::misaligned`]). Boxes read whole keep
    /// the stack rule alone. `false`: the stack's top box alone, as before.
    #[serde(default = "default_align_rows")]
    pub align_rows: bool,
    /// Whether a box read whole keeps a depth region that reaches all four sides of the box
    /// (ours; `true`, the default): a detector draws its box around the object's visible
    /// pixels, so the object's depths are found along every side of it (in a band of 30 % of
    /// the box's extent, [`crate::perception::framing::BAND_SHARE`]), while an occluder in
    /// front of it, or what is seen past a thin object, may hold more pixels and miss a side.
    /// When the filter's region misses a side, the region with the most pixels among those that
    /// reach every side and hold at least a quarter of the filter's region's pixels is kept
    /// instead ([`crate::hdf::HdfFilter::framing`], within the depth gate's limits when it is
    /// on). Not with a detection's own mask, nor in paper mode. `false` keeps the filter's
    /// region.
    #[serde(default = "default_frame_check")]
    pub frame_check: bool,
    /// The frame the daemon publishes this camera's detections in: `camera`, `base` or `map`
    /// ([`CoordinateFrame`]). Unset, the camera's `output_frame` in the config file; the daemon
    /// fills it in from there, so a remote change (`output_frame=base`) and `config get` see the
    /// frame in use. Not read by the perception core itself.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub output_frame: Option<CoordinateFrame>,
}

/// The depth limits on what the filter keeps, for [`Settings::depth_gate`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DepthGate {
    /// None: paper mode.
    #[default]
    Off,
    /// From the class's largest size, the box's angular size and the floor below it.
    Floor,
    /// As `floor`, and the floor's own pixels (within `floor.margin_m` of the plane) left out
    /// of a box read whole (a mask is read as it is: it leaves the floor out already and keeps
    /// an object's bottom boards).
    FloorOut,
}

/// What the amodal pose reads of a mask along depth, for [`Settings::mask_depth`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MaskDepth {
    /// The filter's kept region (paper mode's).
    Region,
    /// The kept range grown over the mask's dense readings.
    #[default]
    Grown,
}

/// Which reads the amodal pose leaves the floor band out of, for [`Settings::floor_band`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FloorBand {
    /// No read: every kept point.
    Keep,
    /// A box read whole (no mask): better boxes from ground-truth and model boxes on both
    /// synthetic scene families and every sensor model (README, "3D boxes").
    Boxes,
    /// A mask read too: with masks grown along depth ([`MaskDepth::Grown`]), better boxes
    /// from ground-truth and model masks alike.
    #[default]
    All,
}

impl FloorBand {
    /// Whether a read, a mask's or a box's, leaves the band out.
    pub fn leaves_out(self, mask_read: bool) -> bool {
        match self {
            Self::Keep => false,
            Self::Boxes => !mask_read,
            Self::All => true,
        }
    }
}

/// The free-space check: on, as it improves the centre error and 3D IoU on both synthetic
/// scene families and every sensor model, with masks and with boxes, and leaves the tracks as
/// they were (README, "3D boxes").
fn default_free_space() -> bool {
    true
}

/// Narrowing an extent to the class's largest: on, as it improves the centre error, yaw and 3D
/// IoU with ground-truth boxes on both synthetic scene families (ideal; ZED2-like and
/// Kinect-like mixed, within 0.006 m and 0.4 deg), and every row of the shipped model's boxes
/// and masks (centre and 3D IoU), leaves ground-truth masks nearly as they were and lowers the
/// id switches in all (README, "3D boxes").
fn default_trim_to_prior() -> bool {
    true
}

/// Trimming a read in height to the class's largest: on, as it lowers the yaw error and raises
/// the 3D IoU with ground-truth boxes on both synthetic scene families and every sensor model
/// (the centre error within 0.005 m), leaves ideal ground-truth masks as they were and improves
/// six of the eight rows of the shipped model's (README, "3D boxes").
fn default_trim_height() -> bool {
    true
}

/// The frame check: on, as with its bands at 30 % of the box and a quarter of the filter's
/// region's pixels at least it lowers the centre error and raises the 3D IoU with ground-truth
/// boxes on both synthetic scene families and every sensor model, and the shipped model's boxes
/// on three held-out sets of four (the fourth the same), leaving masks as they are (README,
/// "3D boxes").
fn default_frame_check() -> bool {
    true
}

/// One length axis a stack: on, as it lowers the yaw error with ground-truth masks and boxes
/// on both synthetic scene families and every sensor model (README, "3D boxes").
fn default_align_stacks() -> bool {
    true
}

/// Rows and settled boxes leading: on, as with ground-truth masks they lower the yaw error (or
/// leave it) on both synthetic scene families, every sensor model and four more seeds, and
/// leave box reads as they were (README, "3D boxes").
fn default_align_rows() -> bool {
    true
}

/// The daemon's depth gate: on, as it helps with boxes on both synthetic scene families and
/// every sensor model and leaves masked detections as they were (README, "3D boxes").
fn default_depth_gate() -> DepthGate {
    DepthGate::Floor
}

/// Which pixels of a detection the filter and the pose read, for [`Settings::roi`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RoiMode {
    /// The detection's instance mask inside its box when it has one (a segment model), else
    /// the box.
    #[default]
    Mask,
    /// The whole box (the paper's mode), even when the detection has a mask.
    Box,
}

/// The default size priors, by class name.
pub fn default_sizes() -> BTreeMap<String, SizePrior> {
    crate::geometry::amodal::default_priors()
        .into_iter()
        .map(|(name, p)| (name.to_string(), p))
        .collect()
}

/// Where the floor plane comes from, for [`FloorSettings`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FloorMode {
    /// No floor removal: paper mode.
    #[default]
    Off,
    /// The plane from the camera's mounting ([`Settings::mounting`]): the base's floor seen
    /// from the camera, its height, pitch and roll.
    Mounting,
    /// The plane the frame's source knows from the camera's extrinsics (world `Z = 0` through
    /// a recording's `cam_R_w2c` / `cam_t_w2c`); frames without one are filtered without it.
    Extrinsics,
    /// A RANSAC plane fit on each frame that needs it.
    Ransac,
}

/// Floor removal: depth pixels within `margin_m` of the floor plane are left out of the filter
/// and the pose of the listed classes' boxes (the paper's named limit: forklifts and pallet
/// trucks whose boxes are mostly floor).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FloorSettings {
    #[serde(default)]
    pub mode: FloorMode,
    /// The removed `floor.height_m` and `floor.pitch_deg` (the mounting holds them now): read
    /// only to be refused with a message pointing at `mounting`, never written.
    #[serde(default, rename = "height_m", skip_serializing)]
    pub removed_height_m: Option<serde::de::IgnoredAny>,
    #[serde(default, rename = "pitch_deg", skip_serializing)]
    pub removed_pitch_deg: Option<serde::de::IgnoredAny>,
    /// Pixels within this distance of the plane are floor, metres.
    #[serde(default = "default_floor_margin")]
    pub margin_m: f64,
    /// The classes it applies to.
    #[serde(default = "default_floor_classes")]
    pub classes: Vec<String>,
}

fn default_floor_margin() -> f64 {
    0.03
}

/// The classes whose boxes hold the most floor; on the synthetic sets floor removal lowers
/// pallets' and KLTs' IoU (their bottom boards sit in the margin) and raises these.
pub fn default_floor_classes() -> Vec<String> {
    ["forklift", "pallet_truck", "stillage"]
        .map(String::from)
        .to_vec()
}

impl Default for FloorSettings {
    fn default() -> Self {
        Self {
            mode: FloorMode::Off,
            removed_height_m: None,
            removed_pitch_deg: None,
            margin_m: default_floor_margin(),
            classes: default_floor_classes(),
        }
    }
}

impl FloorSettings {
    /// Whether floor removal applies to `class`.
    pub fn applies_to(&self, class: &str) -> bool {
        self.mode != FloorMode::Off && self.classes.iter().any(|c| c == class)
    }

    fn validate(&self, class_names: Option<&[String]>) -> Result<(), ChangeError> {
        for (field, given) in [
            ("floor.height_m", self.removed_height_m.is_some()),
            ("floor.pitch_deg", self.removed_pitch_deg.is_some()),
        ] {
            if given {
                return Err(change_err(field, MOVED_TO_MOUNTING));
            }
        }
        if !(self.margin_m.is_finite() && (0.0..=1.0).contains(&self.margin_m)) {
            return Err(change_err(
                "floor.margin_m",
                format!("must be in [0, 1] metres, got {}", Shown(self.margin_m)),
            ));
        }
        // The classes are checked once floor removal is on (the defaults name LOCO classes that
        // another detector may not have).
        if self.mode != FloorMode::Off {
            for class in &self.classes {
                known_class(class, class_names).map_err(|reason| {
                    change_err("floor.classes", format!("{class:?} is {reason}"))
                })?;
            }
        }
        Ok(())
    }
}

/// Why `floor.height_m` and `floor.pitch_deg` are refused.
const MOVED_TO_MOUNTING: &str = "removed: the floor's height and pitch come from the camera's \
     mounting; give mounting.translation_m = [x, y, height] and mounting.rpy_deg = [roll, pitch, \
     yaw] instead (a [cameras.settings.mounting] table in the config file)";

/// The daemon's pose mode: amodal, the best on both synthetic scene families and every sensor
/// model (README, "3D boxes"); `paper` is the paper's.
fn default_pose() -> PoseMode {
    PoseMode::Amodal
}

fn default_min_score() -> f32 {
    0.25
}

/// The smallest `min_points`: one point makes a box of size zero on every axis.
pub const MIN_POINTS: usize = 2;

fn default_min_points() -> usize {
    10
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            pose: default_pose(),
            min_score: default_min_score(),
            min_points: default_min_points(),
            default: HdfParams::default(),
            classes: BTreeMap::new(),
            floor: FloorSettings::default(),
            mounting: Mounting::default(),
            height_windows: BTreeMap::new(),
            sizes: default_sizes(),
            roi: RoiMode::default(),
            depth_gate: default_depth_gate(),
            mask_depth: MaskDepth::default(),
            floor_band: FloorBand::default(),
            free_space: default_free_space(),
            trim_to_prior: default_trim_to_prior(),
            trim_height: default_trim_height(),
            align_stacks: default_align_stacks(),
            align_rows: default_align_rows(),
            frame_check: default_frame_check(),
            output_frame: None,
        }
    }
}

fn params_field(e: &ParamsError) -> &'static str {
    match e {
        ParamsError::Resolution(_) => "resolution",
        ParamsError::HeightPercentage(_) => "max_height_percentage",
    }
}

/// `Err(reason)` when the detector's classes are known and `class` is not one of them.
fn known_class(class: &str, class_names: Option<&[String]>) -> Result<(), String> {
    match class_names {
        Some(names) if !names.iter().any(|n| n == class) => Err(format!(
            "not a class of the detector (known: {})",
            names.join(", ")
        )),
        _ => Ok(()),
    }
}

/// A refused remote change: the field (dotted path) and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("field {field}: {reason}")]
pub struct ChangeError {
    pub field: String,
    pub reason: String,
}

fn change_err(field: impl Into<String>, reason: impl Into<String>) -> ChangeError {
    ChangeError {
        field: field.into(),
        reason: reason.into(),
    }
}

impl Settings {
    /// Whether the depth gate is on: asked for, and not in paper mode (whose filter input and
    /// decision are the paper's).
    pub fn gates(&self) -> bool {
        self.depth_gate != DepthGate::Off && self.pose != PoseMode::Paper
    }

    /// Whether a box read whole must be framed by its region: asked for, and not in paper mode.
    pub fn checks_frames(&self) -> bool {
        self.frame_check && self.pose != PoseMode::Paper
    }

    /// Whether the amodal pose reads masks grown along depth: asked for, in amodal mode.
    pub fn grows_masks(&self) -> bool {
        self.mask_depth == MaskDepth::Grown && self.pose == PoseMode::Amodal
    }

    /// The HDF parameters for `class`.
    pub fn params_for(&self, class: &str) -> &HdfParams {
        self.classes.get(class).unwrap_or(&self.default)
    }

    /// Checks every value; `class_names` (when known) are the classes `classes` may name.
    /// The error's field is the dotted path under the settings.
    pub fn validate(&self, class_names: Option<&[String]>) -> Result<(), ChangeError> {
        self.floor.validate(class_names)?;
        self.mounting
            .validate()
            .map_err(|(field, reason)| change_err(format!("mounting.{field}"), reason))?;
        for (class, &m) in &self.height_windows {
            let field = format!("height_windows.{class}");
            known_class(class, class_names).map_err(|reason| change_err(&field, reason))?;
            if !(m.is_finite() && m > 0.0 && m <= 100.0) {
                return Err(change_err(
                    field,
                    format!("must be in (0, 100] metres, got {}", Shown(m)),
                ));
            }
        }
        let defaults = default_sizes();
        for (class, prior) in &self.sizes {
            // The default table names LOCO classes another detector may not have.
            if defaults.get(class) != Some(prior) {
                known_class(class, class_names)
                    .map_err(|reason| change_err(format!("sizes.{class}"), reason))?;
            }
            prior
                .validate()
                .map_err(|(axis, reason)| change_err(format!("sizes.{class}.{axis}"), reason))?;
        }
        if self.min_points < MIN_POINTS {
            return Err(change_err(
                "min_points",
                format!(
                    "must be at least {MIN_POINTS}: a box from fewer points has no size, got {}",
                    self.min_points
                ),
            ));
        }
        if !(self.min_score.is_finite() && (0.0..=1.0).contains(&self.min_score)) {
            return Err(change_err(
                "min_score",
                format!(
                    "must be in [0, 1], got {}",
                    Shown(f64::from(self.min_score))
                ),
            ));
        }
        self.default
            .validate()
            .map_err(|e| change_err(format!("default.{}", params_field(&e)), e.to_string()))?;
        for (name, p) in &self.classes {
            known_class(name, class_names)
                .map_err(|reason| change_err(format!("classes.{name}"), reason))?;
            p.validate().map_err(|e| {
                change_err(
                    format!("classes.{name}.{}", params_field(&e)),
                    e.to_string(),
                )
            })?;
        }
        Ok(())
    }

    /// These settings with a JSON object of changes merged in (for example
    /// `{"classes": {"pallet": {"resolution": 10}}}`; a class not yet listed starts from
    /// `default`), validated. `self` is untouched; on error nothing is applied.
    pub fn apply_change(
        &self,
        change: &Value,
        class_names: Option<&[String]>,
    ) -> Result<Settings, ChangeError> {
        if !change.is_object() {
            return Err(change_err("(root)", "a change must be a JSON object"));
        }
        let mut current =
            serde_json::to_value(self).map_err(|e| change_err("(root)", e.to_string()))?;
        let default_params = current.get("default").cloned().unwrap_or(Value::Null);
        let mut changed = Vec::new();
        merge(&mut current, change, "", &default_params, &mut changed)?;
        let next: Settings = serde_json::from_value(current)
            .map_err(|e| change_err(changed.join(", "), e.to_string()))?;
        next.validate(class_names)?;
        Ok(next)
    }
}

fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

/// Merges `change` into `target`, refusing keys `target` lacks (except new classes) and values
/// of another type, naming the dotted path.
fn merge(
    target: &mut Value,
    change: &Value,
    path: &str,
    default_params: &Value,
    changed: &mut Vec<String>,
) -> Result<(), ChangeError> {
    match (target, change) {
        (Value::Object(t), Value::Object(c)) => {
            for (k, v) in c {
                let p = join(path, k);
                if !t.contains_key(k) {
                    match path {
                        "classes" => {
                            t.insert(k.clone(), default_params.clone());
                        }
                        // A new class's window or size prior: taken as given (checked by
                        // `validate`).
                        "height_windows" | "sizes" => {
                            t.insert(k.clone(), v.clone());
                        }
                        _ if p == "floor.height_m" || p == "floor.pitch_deg" => {
                            return Err(change_err(p, MOVED_TO_MOUNTING))
                        }
                        _ => return Err(change_err(p, "unknown field")),
                    }
                }
                // Present: inserted just above if it was not.
                if let Some(slot) = t.get_mut(k) {
                    merge(slot, v, &p, default_params, changed)?;
                }
            }
            Ok(())
        }
        (t, c) if std::mem::discriminant(t) == std::mem::discriminant(c) && !c.is_object() => {
            *t = c.clone();
            changed.push(path.to_string());
            Ok(())
        }
        (t, c) => Err(change_err(
            path,
            format!("expected {}, got {}", json_kind(t), json_kind(c)),
        )),
    }
}

/// Parses `key=value` pairs (as `hdf3d config set` takes them) into a JSON object of changes:
/// `classes.pallet.resolution=10` becomes `{"classes": {"pallet": {"resolution": 10}}}`. A value
/// that parses as JSON (number, boolean, array: `floor.classes=["forklift"]`) is taken as
/// such, otherwise as a string.
pub fn change_from_pairs<S: AsRef<str>>(pairs: &[S]) -> Result<Value, ChangeError> {
    let mut root = serde_json::Map::new();
    for pair in pairs {
        let pair = pair.as_ref();
        let (key, raw) = pair
            .split_once('=')
            .ok_or_else(|| change_err(pair, "expected key=value"))?;
        let value = serde_json::from_str::<Value>(raw)
            .ok()
            .filter(|v| !v.is_object())
            .unwrap_or_else(|| Value::String(raw.to_string()));
        let parts: Vec<&str> = key.split('.').collect();
        if parts.iter().any(|p| p.is_empty()) {
            return Err(change_err(key, "empty key segment"));
        }
        let mut map = &mut root;
        for (i, part) in parts.iter().enumerate() {
            if i + 1 == parts.len() {
                map.insert(part.to_string(), value.clone());
            } else {
                let entry = map
                    .entry(part.to_string())
                    .or_insert_with(|| Value::Object(serde_json::Map::new()));
                map = match entry {
                    Value::Object(m) => m,
                    _ => return Err(change_err(key, "a value and a table at the same key")),
                };
            }
        }
    }
    Ok(Value::Object(root))
}
