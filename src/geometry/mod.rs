//! Camera geometry and 3D pose from kept depth pixels.
//!
//! Owns the pinhole intrinsics, back-projection of pixels to camera-frame points (OpenCV
//! convention: X right, Y down, Z forward, metres) and the two pose estimators:
//! - [`PoseMode::Paper`]: the paper's Section III.C as pinned down in
//!   `shared/docs/hdf-reference.md`: an axis-aligned camera-frame box and a signed yaw from
//!   Point I (leftmost) and Point II (closest);
//! - [`PoseMode::Oriented`]: ours, yaw and extents from the minimum-area rectangle of the kept
//!   points in the camera's X-Z plane;
//! - [`PoseMode::Amodal`]: ours, the whole object's gravity-aligned box, yaw from its visible
//!   faces and the extents it hides from the class's size prior ([`amodal`]);
//!
//! and the floor plane and floor mask of the floor-removal option ([`floor`], ours, off by
//! default), the depth gate from where a box's bottom edge meets the floor ([`gate`], ours, off
//! by default), stacked objects ([`stack`], ours: the height window, off by default, and one
//! length axis a stack for the amodal pose, on by default), rigid
//! transforms between frames ([`Rigid`], [`CoordinateFrame`]) and the camera's mounting on the
//! robot ([`mounting`]: camera -> base, and the floor it implies).
//!
//! Pure: no I/O, no transport.

use serde::{Deserialize, Serialize};

use std::ops::RangeInclusive;

use crate::image::{with_depth_view, DepthImage, DepthRange, DepthView, Pixel, PixelBox, Roi};

pub use amodal::{Assumed, ClassMotion, Gravity, SizePrior, CAMERA_UP};
pub use mounting::Mounting;

pub mod amodal;
pub mod floor;
pub mod free_space;
pub mod gate;
pub mod mounting;
pub(crate) mod oriented;
pub mod stack;

/// The smallest focal length [`Intrinsics::validate`] accepts, pixels.
pub const MIN_FOCAL_PX: f64 = 1.0;
/// The largest focal length [`Intrinsics::validate`] accepts, pixels.
pub const MAX_FOCAL_PX: f64 = 1e6;

/// Physically senseless intrinsics: the field (`fx`, `fy`, `cx`, `cy`), its value and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field} = {}: {reason}", crate::num::Shown(*value))]
pub struct IntrinsicsError {
    pub field: &'static str,
    pub value: f64,
    pub reason: String,
}

/// A rigid transform `p' = r * p + t` (rotation row-major, translation in metres), named
/// `a_from_b` for the transform taking frame `b`'s coordinates to frame `a`'s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rigid {
    pub r: [f64; 9],
    pub t_m: [f64; 3],
}

impl Rigid {
    /// The camera-to-world transform of a BOP world-to-camera pose (`cam_R_w2c`, `cam_t_w2c`
    /// in metres): `x_w = R^T (x_c - t)`.
    pub fn camera_to_world(r_w2c: &[f64; 9], t_w2c_m: &[f64; 3]) -> Self {
        let r = r_w2c;
        let rt = [r[0], r[3], r[6], r[1], r[4], r[7], r[2], r[5], r[8]];
        let t = t_w2c_m;
        let t_m = [
            -(rt[0] * t[0] + rt[1] * t[1] + rt[2] * t[2]),
            -(rt[3] * t[0] + rt[4] * t[1] + rt[5] * t[2]),
            -(rt[6] * t[0] + rt[7] * t[1] + rt[8] * t[2]),
        ];
        Self { r: rt, t_m }
    }

    /// Rotates a direction.
    pub fn rotate(&self, v: [f64; 3]) -> [f64; 3] {
        let r = &self.r;
        [
            r[0] * v[0] + r[1] * v[1] + r[2] * v[2],
            r[3] * v[0] + r[4] * v[1] + r[5] * v[2],
            r[6] * v[0] + r[7] * v[1] + r[8] * v[2],
        ]
    }

    /// Transforms a point.
    pub fn apply(&self, p: [f64; 3]) -> [f64; 3] {
        let q = self.rotate(p);
        [q[0] + self.t_m[0], q[1] + self.t_m[1], q[2] + self.t_m[2]]
    }

    /// The identity.
    pub const IDENTITY: Rigid = Rigid {
        r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        t_m: [0.0; 3],
    };

    /// `self` after `other`: `a_from_b.compose(&b_from_c)` is `a_from_c`.
    pub fn compose(&self, other: &Rigid) -> Rigid {
        let (a, b) = (&self.r, &other.r);
        let mut r = [0.0; 9];
        for i in 0..3 {
            for j in 0..3 {
                r[3 * i + j] = (0..3).map(|k| a[3 * i + k] * b[3 * k + j]).sum();
            }
        }
        Rigid {
            r,
            t_m: self.apply(other.t_m),
        }
    }

    /// The inverse transform: `b_from_a` of `a_from_b`.
    pub fn inverse(&self) -> Rigid {
        let r = &self.r;
        let rt = [r[0], r[3], r[6], r[1], r[4], r[7], r[2], r[5], r[8]];
        let inv = Rigid {
            r: rt,
            t_m: [0.0; 3],
        };
        let t = inv.rotate(self.t_m);
        Rigid {
            r: rt,
            t_m: [-t[0], -t[1], -t[2]],
        }
    }

    /// Rotates a direction by the inverse rotation (`R^T v`).
    pub fn unrotate(&self, v: [f64; 3]) -> [f64; 3] {
        let r = &self.r;
        [
            r[0] * v[0] + r[3] * v[1] + r[6] * v[2],
            r[1] * v[0] + r[4] * v[1] + r[7] * v[2],
            r[2] * v[0] + r[5] * v[1] + r[8] * v[2],
        ]
    }

    /// The rotation of roll, pitch and yaw about the fixed X, Y and Z axes (REP-103:
    /// `R = Rz(yaw) Ry(pitch) Rx(roll)`), radians, with translation `t_m`.
    pub fn from_rpy(rpy_rad: [f64; 3], t_m: [f64; 3]) -> Rigid {
        let (sr, cr) = rpy_rad[0].sin_cos();
        let (sp, cp) = rpy_rad[1].sin_cos();
        let (sy, cy) = rpy_rad[2].sin_cos();
        Rigid {
            r: [
                cy * cp,
                cy * sp * sr - sy * cr,
                cy * sp * cr + sy * sr,
                sy * cp,
                sy * sp * sr + cy * cr,
                sy * sp * cr - cy * sr,
                -sp,
                cp * sr,
                cp * cr,
            ],
            t_m,
        }
    }

    /// The rotation of the quaternion `[x, y, z, w]` (normalised here) with translation `t_m`;
    /// `None` when a value is not finite or the quaternion's norm is not within
    /// [[`MIN_QUATERNION_NORM`], [`MAX_QUATERNION_NORM`]] (not a rotation written down with
    /// rounding, but a mistake).
    pub fn from_quaternion(q: [f64; 4], t_m: [f64; 3]) -> Option<Rigid> {
        if !q.iter().chain(&t_m).all(|v| v.is_finite()) {
            return None;
        }
        let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
        if !(MIN_QUATERNION_NORM..=MAX_QUATERNION_NORM).contains(&n) {
            return None;
        }
        let [x, y, z, w] = q.map(|v| v / n);
        Some(Rigid {
            r: [
                1.0 - 2.0 * (y * y + z * z),
                2.0 * (x * y - z * w),
                2.0 * (x * z + y * w),
                2.0 * (x * y + z * w),
                1.0 - 2.0 * (x * x + z * z),
                2.0 * (y * z - x * w),
                2.0 * (x * z - y * w),
                2.0 * (y * z + x * w),
                1.0 - 2.0 * (x * x + y * y),
            ],
            t_m,
        })
    }

    /// The rotation as a unit quaternion `[x, y, z, w]` with `w >= 0`.
    pub fn quaternion(&self) -> [f64; 4] {
        use nalgebra::{Matrix3, Rotation3, UnitQuaternion};
        let m = Matrix3::from_row_slice(&self.r);
        let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix(&m));
        let q = if q.w < 0.0 {
            -q.into_inner()
        } else {
            q.into_inner()
        };
        [q.i, q.j, q.k, q.w]
    }
}

/// The smallest quaternion norm [`Rigid::from_quaternion`] takes (a unit quaternion written with
/// a few digits is within 1% of 1).
pub const MIN_QUATERNION_NORM: f64 = 0.99;
/// The largest quaternion norm [`Rigid::from_quaternion`] takes.
pub const MAX_QUATERNION_NORM: f64 = 1.01;

/// The frame a detection's pose is expressed in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CoordinateFrame {
    /// The camera's optical frame (X right, Y down, Z forward); yaw as [`Pose3D::yaw_rad`]
    /// says.
    #[default]
    Camera,
    /// The robot's base (REP-103: X forward, Y left, Z up, origin on the floor under the
    /// robot), through the camera's [`Mounting`]; yaw about +Z from +X towards +Y.
    Base,
    /// The map (Z up) through the robot's pose; yaw about +Z from +X towards +Y.
    Map,
}

impl CoordinateFrame {
    /// `camera`, `base` or `map`.
    pub fn name(self) -> &'static str {
        match self {
            CoordinateFrame::Camera => "camera",
            CoordinateFrame::Base => "base",
            CoordinateFrame::Map => "map",
        }
    }
}

/// Pinhole camera intrinsics in pixels.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
}

impl Intrinsics {
    /// Whether the focal lengths are finite and positive and the centre finite (so that
    /// back-projection never divides by zero or produces NaN, and X grows to the right and Y
    /// downwards, as every camera's does).
    pub fn is_valid(&self) -> bool {
        self.fx.is_finite()
            && self.fy.is_finite()
            && self.cx.is_finite()
            && self.cy.is_finite()
            && self.fx > 0.0
            && self.fy > 0.0
    }

    /// Checks that the intrinsics describe a physical pinhole camera: focal lengths finite and
    /// in [[`MIN_FOCAL_PX`], [`MAX_FOCAL_PX`]] (below 1 px a 640-pixel-wide image would see more
    /// than 179.6 degrees; 10^6 px is a 0.04-degree telephoto at 640 px); principal point finite
    /// and within `[-size, 2 size]` of the `(width, height)` image when its size is known, within
    /// `[-65536, 131072]` (the largest image a recording may declare) otherwise.
    pub fn validate(&self, size: Option<(usize, usize)>) -> Result<(), IntrinsicsError> {
        let err = |field: &'static str, value: f64, reason: String| IntrinsicsError {
            field,
            value,
            reason,
        };
        for (field, v) in [("fx", self.fx), ("fy", self.fy)] {
            if !(v.is_finite() && (MIN_FOCAL_PX..=MAX_FOCAL_PX).contains(&v)) {
                return Err(err(
                    field,
                    v,
                    format!("a focal length must be in [{MIN_FOCAL_PX}, {MAX_FOCAL_PX:e}] pixels"),
                ));
            }
        }
        let (w, h) = size.unwrap_or((1 << 16, 1 << 16));
        for (field, v, side) in [("cx", self.cx, w), ("cy", self.cy, h)] {
            let side = side as f64;
            if !(v.is_finite() && (-side..=2.0 * side).contains(&v)) {
                return Err(err(
                    field,
                    v,
                    format!(
                        "the principal point must lie within [-{side}, {}] pixels{}",
                        2.0 * side,
                        if size.is_some() {
                            " (the image's size either side of it)"
                        } else {
                            ""
                        }
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The camera-frame point of pixel `(u, v)` at planar depth `z_m`:
    /// `X = (u - cx) Z / fx`, `Y = (v - cy) Z / fy`.
    #[inline]
    pub fn back_project(&self, u: f64, v: f64, z_m: f64) -> [f64; 3] {
        [
            (u - self.cx) * z_m / self.fx,
            (v - self.cy) * z_m / self.fy,
            z_m,
        ]
    }

    /// The pixel `(u, v)` a camera-frame point projects to; `None` behind the camera.
    pub fn project(&self, p: [f64; 3]) -> Option<(f64, f64)> {
        if p[2] > 0.0 && p[2].is_finite() {
            Some((
                self.fx * p[0] / p[2] + self.cx,
                self.fy * p[1] / p[2] + self.cy,
            ))
        } else {
            None
        }
    }
}

/// How the 3D box and yaw are estimated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PoseMode {
    /// The paper's axis-aligned box and Point I / Point II yaw.
    #[default]
    Paper,
    /// Minimum-area rectangle of the kept points in the X-Z plane.
    Oriented,
    /// The whole object's box, gravity-aligned, from its visible faces and the class's size
    /// prior ([`amodal`]).
    Amodal,
}

/// Up in the base and map frames: +Z.
pub const FRAME_UP: [f64; 3] = [0.0, 0.0, 1.0];

/// A 3D box estimate in the camera frame (or, through [`Pose3D::in_frame`], in a Z-up base or
/// map frame: see [`Pose3D::box_axes`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pose3D {
    /// Box centre, metres, camera frame.
    pub center_m: [f64; 3],
    /// Box extent along its own axes, metres. In paper mode the axes are the camera's; in
    /// oriented and amodal mode `[length, height, width]`: along the yaw direction, along
    /// `up`, and across.
    pub size_m: [f64; 3],
    /// Rotation about `up`, radians: in paper and oriented mode about the camera's -Y axis
    /// (`atan2(dz, dx)` of the box's X axis), in amodal mode from the floor frame's `e1` towards
    /// `e2` ([`Gravity::axes`]; the same angle for a level camera).
    pub yaw_rad: f64,
    /// Number of kept points the estimate used.
    pub points: usize,
    /// The box's vertical axis, camera frame: [`CAMERA_UP`] in paper and oriented mode, the
    /// floor's normal in amodal mode when a floor is known.
    pub up: [f64; 3],
    /// The extents taken from the class's prior rather than measured (amodal mode only).
    pub assumed: Assumed,
    /// The mode that made it.
    pub mode: PoseMode,
    /// A point of the visible surface the estimate was read from, in the pose's frame: in amodal
    /// mode the median of the kept points the fit read (of a box read trimmed to its class's
    /// largest, the part it kept, not its neighbour's: [`amodal::Spans::points_read`]), those clear
    /// of the floor, along the floor frame's axes (`median_point`), which does not move when the
    /// box's yaw or assumed extents change between frames (what a track's fitted velocity follows,
    /// [`crate::tracking::TrackerConfig::velocity_fit`]); in paper and oriented mode, and on a pose
    /// decoded from the wire, the box centre. When the 2D box reaches the image's left or right
    /// border and not the other, the silhouette on the side still in view instead
    /// ([`Self::surface`], `edge_point`): the median slides along an object that comes into or
    /// leaves the image, while its far side's edge moves with it.
    pub surface_m: [f64; 3],
    /// Which point of the visible surface [`Self::surface_m`] is.
    #[serde(default)]
    pub surface: SurfacePoint,
}

/// Which point of the visible surface a pose's [`Pose3D::surface_m`] is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SurfacePoint {
    /// The kept points' median (amodal mode), or the box centre.
    #[default]
    Median,
    /// The visible surface's left silhouette in the image (the box reaches the right border).
    LeftEdge,
    /// Its right silhouette (the box reaches the left border).
    RightEdge,
}

impl Pose3D {
    /// The direction of the box's length axis (size X), camera frame, for the mode that made
    /// it ([`Self::mode`]; paper mode's box is axis-aligned: its yaw is reported, not applied to the box).
    pub fn length_axis(&self) -> [f64; 3] {
        match self.mode {
            PoseMode::Paper => [1.0, 0.0, 0.0],
            PoseMode::Oriented => [self.yaw_rad.cos(), 0.0, self.yaw_rad.sin()],
            PoseMode::Amodal => {
                let g = Gravity {
                    up: self.up,
                    offset_m: None,
                };
                amodal::yaw_direction(&g, self.yaw_rad).unwrap_or([1.0, 0.0, 0.0])
            }
        }
    }

    /// The box's length axis (size X) and up (size Y's direction) in `frame`, the frame the
    /// pose is in: in the camera frame those of the mode that made it ([`Self::length_axis`];
    /// up [`CAMERA_UP`] in paper and oriented mode, [`Self::up`] in amodal mode); in the base
    /// and map frames (Z up) the yaw's heading `[cos, sin, 0]` about +Z and +Z
    /// ([`Self::in_frame`]).
    pub fn box_axes(&self, frame: CoordinateFrame) -> ([f64; 3], [f64; 3]) {
        match frame {
            CoordinateFrame::Camera => (
                self.length_axis(),
                match self.mode {
                    PoseMode::Amodal => self.up,
                    _ => CAMERA_UP,
                },
            ),
            CoordinateFrame::Base | CoordinateFrame::Map => {
                let yaw = if self.yaw_rad.is_finite() {
                    self.yaw_rad
                } else {
                    0.0
                };
                ([yaw.cos(), yaw.sin(), 0.0], FRAME_UP)
            }
        }
    }

    /// This camera-frame pose in a Z-up frame (base or map), `frame_from_camera`: the centre
    /// transformed, the yaw that of the length axis about the frame's +Z (from +X towards +Y;
    /// a length axis along Z, which a gravity-aligned box never has, gives yaw 0), up +Z;
    /// the surface point transformed; size, points, assumed extents and mode kept (size stays
    /// `[length, height, width]`).
    pub fn in_frame(&self, frame_from_camera: &Rigid) -> Pose3D {
        let ax = frame_from_camera.rotate(self.length_axis());
        let yaw = if ax[0].hypot(ax[1]) > 1e-9 {
            ax[1].atan2(ax[0])
        } else {
            0.0
        };
        Pose3D {
            center_m: frame_from_camera.apply(self.center_m),
            surface_m: frame_from_camera.apply(self.surface_m),
            yaw_rad: yaw,
            up: FRAME_UP,
            ..*self
        }
    }

    /// The direction the yaw points, camera frame: `(cos, 0, sin)` of the yaw about the
    /// camera's -Y in paper and oriented mode (in paper mode Point I to Point II), the length
    /// axis in amodal mode.
    pub fn yaw_direction(&self) -> [f64; 3] {
        match self.mode {
            PoseMode::Paper | PoseMode::Oriented => [self.yaw_rad.cos(), 0.0, self.yaw_rad.sin()],
            PoseMode::Amodal => self.length_axis(),
        }
    }

    /// The box's 8 corners, camera frame (corner `i` takes the far side of axis `a`, in
    /// length / height / width order, when bit `a` of `i` is set).
    pub fn corners(&self) -> [[f64; 3]; 8] {
        let mode = self.mode;
        let ax = self.length_axis();
        let up = match mode {
            PoseMode::Paper | PoseMode::Oriented => CAMERA_UP,
            PoseMode::Amodal => self.up,
        };
        // Paper mode's second axis is camera Y (down) and third camera Z; the others are up
        // and `length x up`, so the box is the same one either way round.
        let (a1, a2) = match mode {
            PoseMode::Paper => ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0]),
            _ => (up, amodal::cross(ax, up)),
        };
        let mut out = [[0.0; 3]; 8];
        for (i, c) in out.iter_mut().enumerate() {
            let s = |bit: usize, k: usize| {
                (if i >> bit & 1 == 1 { 0.5 } else { -0.5 }) * self.size_m[k]
            };
            let (s0, s1, s2) = (s(0, 0), s(1, 1), s(2, 2));
            for d in 0..3 {
                c[d] = self.center_m[d] + s0 * ax[d] + s1 * a1[d] + s2 * a2[d];
            }
        }
        out
    }
}

/// Reusable pose state: the per-row and per-column extremes of the kept depth keys, and the
/// oriented mode's point buffers.
#[derive(Debug, Default, Clone)]
pub struct PoseEstimator {
    ext16: Extremes<i16>,
    ext32: Extremes<u32>,
    xz: Vec<[f64; 2]>,
    hull: Vec<[f64; 2]>,
    points: Vec<[f64; 3]>,
    open: Vec<i8>,
    amodal: amodal::Scratch,
    /// The coordinates of `points` along each floor axis, for their median.
    median: [Vec<f64>; 3],
    /// Points with their image column's tangent, for an edge's median (`edge_point`).
    edge: Vec<(f64, [f64; 3])>,
    /// The points a trimmed amodal fit read ([`amodal::Spans::points_read`]).
    read: Vec<[f64; 3]>,
    /// The last estimate's amodal fit, when it was an amodal one.
    last_amodal: Option<AmodalFit>,
}

/// What an amodal estimate measured and chose, for a second look at the frame's boxes together
/// ([`stack`]): the spans, the box published (floor frame) and whether the free-space check
/// turned it a quarter from the spans' own choice of length axis.
#[derive(Debug, Clone, Copy)]
pub struct AmodalFit {
    pub spans: amodal::Spans,
    pub fitted: amodal::FloorBox,
    pub turned: bool,
    pub gravity: Gravity,
    /// The surface point, camera frame ([`Pose3D::surface_m`]), and which one it is.
    pub surface_m: [f64; 3],
    pub surface: SurfacePoint,
}

impl AmodalFit {
    /// Whether the box may be turned a quarter: back to the spans' own choice when the
    /// free-space check turned it, else when the prior lets the other axis be the length.
    pub fn can_turn(&self) -> bool {
        self.turned || self.spans.swappable()
    }

    /// The spans with the length along the horizontal axis the published box took for its
    /// width, settled ([`amodal::Spans::settled`]): the free-space check may still choose how
    /// far they grow, not turn them back.
    pub fn turned_spans(&self) -> amodal::Spans {
        if self.turned {
            self.spans.settled()
        } else {
            self.spans.swapped().settled()
        }
    }
}

/// The camera-frame pose of an amodal floor-frame box read from `points` kept points whose
/// surface point ([`Pose3D::surface_m`], camera frame) and its kind are `surface`.
pub(crate) fn amodal_pose3d(
    gravity: &Gravity,
    fitted: &amodal::FloorBox,
    points: usize,
    (surface_m, surface): ([f64; 3], SurfacePoint),
) -> Option<Pose3D> {
    Some(Pose3D {
        surface_m,
        surface,
        center_m: amodal::to_camera(gravity, fitted.center)?,
        size_m: fitted.size,
        yaw_rad: fitted.yaw_rad,
        points,
        up: gravity.up,
        assumed: fitted.assumed,
        mode: PoseMode::Amodal,
    })
}

/// What the amodal pose needs beyond the kept pixels: the up direction (and floor) and the
/// class's size prior (`None`: every extent measured).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AmodalContext<'a> {
    pub gravity: Gravity,
    pub prior: Option<&'a SizePrior>,
    /// Whether how far the box's assumed extents reach is checked against what the camera
    /// sees through ([`free_space`]); with a prior only.
    pub free_space: bool,
    /// Whether a measured extent longer than the class's largest is narrowed to it
    /// and the box fitted again there ([`amodal::fit_spans`]'s `trim`); with a prior only.
    pub trim_to_prior: bool,
    /// Whether the points are a mask's (a segmenter's: the object's own) rather than a box's
    /// region, which holds neighbours, floor and background read at the object's depth. Only
    /// a mask's extents are sides of the object, for the prior's standard footprints
    /// ([`SizePrior::footprints_m`]) to choose the length axis; a box's faces are fitted past
    /// its outermost points ([`amodal::FitOptions::box_read`]).
    pub mask_read: bool,
    /// Whether the points within the floor band (nearer the floor than [`FLOOR_BAND_M`] plus
    /// [`FLOOR_BAND_PER_M`] a metre of depth) are left out of the fit: in a box's region they
    /// are the floor around the object read at its depth, which the yaw search takes for a
    /// face. With the floor known only; kept when fewer than [`FLOOR_BAND_MIN_POINTS`] would be
    /// left.
    pub floor_band: bool,
    /// Whether the points are trimmed in height to the class's largest (plus
    /// [`HEIGHT_TRIM_TOLERANCE_M`]) before the fit, keeping the densest stretch that holds
    /// their median height ([`amodal::densest_stretch`]); with a prior only.
    pub trim_height: bool,
}

impl Default for AmodalContext<'_> {
    fn default() -> Self {
        Self {
            gravity: Gravity::CAMERA,
            prior: None,
            free_space: false,
            trim_to_prior: false,
            mask_read: false,
            floor_band: false,
            trim_height: false,
        }
    }
}

/// The floor band's height above the floor plane ([`AmodalContext::floor_band`]), metres ...
pub const FLOOR_BAND_M: f64 = 0.02;
/// ... plus this much a metre of the point's depth (depth noise and the plane's error grow
/// with range).
pub const FLOOR_BAND_PER_M: f64 = 0.005;
/// The floor band is left out only when at least this many points stay: an object seen only
/// within it (a pallet truck's lowered forks) is its points.
pub const FLOOR_BAND_MIN_POINTS: usize = 10;

/// Per box row and column: the smallest and largest kept key (`MAX` / `0` where none is kept).
#[derive(Debug, Default, Clone)]
struct Extremes<K> {
    row_lo: Vec<K>,
    row_hi: Vec<K>,
    col_lo: Vec<K>,
    col_hi: Vec<K>,
}

/// The pixel types the pose reads, each with its scratch buffers.
trait PosePixel: Pixel {
    fn extremes(est: &mut PoseEstimator) -> &mut Extremes<Self::Key>;
}

impl PosePixel for u16 {
    fn extremes(est: &mut PoseEstimator) -> &mut Extremes<i16> {
        &mut est.ext16
    }
}

impl PosePixel for f32 {
    fn extremes(est: &mut PoseEstimator) -> &mut Extremes<u32> {
        &mut est.ext32
    }
}

impl<K: Copy + Ord> Extremes<K> {
    /// One pass over the region: the extremes of the keys in `keys` (and inside the mask).
    /// Returns the number of kept pixels. Branch-free per pixel, so it vectorises.
    fn fill<P: Pixel<Key = K>>(
        &mut self,
        view: &DepthView<'_, P>,
        roi: &Roi<'_>,
        keys: &RangeInclusive<K>,
    ) -> usize {
        let b = roi.bbox;
        let (none_lo, none_hi) = (P::MAX_KEY, P::NO_READING);
        for (v, fill) in [(&mut self.row_lo, none_lo), (&mut self.row_hi, none_hi)] {
            v.clear();
            v.resize(b.height(), fill);
        }
        for (v, fill) in [(&mut self.col_lo, none_lo), (&mut self.col_hi, none_hi)] {
            v.clear();
            v.resize(b.width(), fill);
        }
        let (lo, hi) = (*keys.start(), *keys.end());
        let mut points = 0usize;
        let (row_lo, row_hi) = (&mut self.row_lo, &mut self.row_hi);
        let (col_lo, col_hi) = (&mut self.col_lo[..], &mut self.col_hi[..]);
        roi.for_each_row(view, |v, row, mask| {
            let (mut rl, mut rh) = (none_lo, none_hi);
            // Counted in 16 bits per chunk, so that the count vectorises with the keys.
            const CHUNK: usize = 1 << 15;
            for (c, chunk) in row.chunks(CHUNK).enumerate() {
                let at = c * CHUNK..c * CHUNK + chunk.len();
                let (cl, ch) = (&mut col_lo[at.clone()], &mut col_hi[at.clone()]);
                let mut n = 0u16;
                let mut step = |k: K, inside: bool, l: &mut K, h: &mut K| {
                    let keep = inside & (lo <= k) & (k <= hi);
                    let kl = if keep { k } else { none_lo };
                    let kh = if keep { k } else { none_hi };
                    rl = rl.min(kl);
                    rh = rh.max(kh);
                    n += u16::from(keep);
                    *l = (*l).min(kl);
                    *h = (*h).max(kh);
                };
                match mask {
                    None => {
                        for ((&p, l), h) in chunk.iter().zip(cl.iter_mut()).zip(ch.iter_mut()) {
                            step(p.key(), true, l, h);
                        }
                    }
                    Some(m) => {
                        let m = &m[at];
                        for (((&p, &mv), l), h) in
                            chunk.iter().zip(m).zip(cl.iter_mut()).zip(ch.iter_mut())
                        {
                            step(p.key(), mv != 0, l, h);
                        }
                    }
                }
                points += usize::from(n);
            }
            row_lo[v - b.y1] = rl;
            row_hi[v - b.y1] = rh;
        });
        points
    }
}

/// The bounds of `a * z` over a set of depths whose smallest is `z_lo` and largest `z_hi`: a
/// product with a fixed factor is monotone in `z` (correctly rounded multiplication is
/// monotone), so its extremes are at the extreme depths, bit for bit the per-point ones.
#[inline]
fn product_bounds(a: f64, z_lo: f64, z_hi: f64) -> (f64, f64) {
    if a >= 0.0 {
        (a * z_lo, a * z_hi)
    } else {
        (a * z_hi, a * z_lo)
    }
}

impl PoseEstimator {
    pub fn new() -> Self {
        Self::default()
    }

    /// Estimates the pose of the pixels of `roi` whose depth lies in `kept` (the filter's
    /// decision). `None` when no pixel is kept, or the intrinsics cannot back-project. Amodal
    /// mode uses the camera's -Y as up and no size prior ([`Self::estimate_with`] gives them).
    pub fn estimate(
        &mut self,
        depth: &DepthImage,
        roi: &Roi<'_>,
        kept: &DepthRange,
        intrinsics: &Intrinsics,
        mode: PoseMode,
    ) -> Option<Pose3D> {
        self.estimate_with(
            depth,
            roi,
            kept,
            intrinsics,
            mode,
            &AmodalContext::default(),
        )
    }

    /// [`Self::estimate`], with the amodal mode's gravity and size prior.
    pub fn estimate_with(
        &mut self,
        depth: &DepthImage,
        roi: &Roi<'_>,
        kept: &DepthRange,
        intrinsics: &Intrinsics,
        mode: PoseMode,
        amodal: &AmodalContext<'_>,
    ) -> Option<Pose3D> {
        self.last_amodal = None;
        if !intrinsics.is_valid() || roi.check(depth.width, depth.height).is_err() {
            return None;
        }
        with_depth_view!(depth, |view| self
            .estimate_view(&view, roi, kept, intrinsics, mode, amodal))
    }

    fn estimate_view<P: PosePixel>(
        &mut self,
        view: &DepthView<'_, P>,
        roi: &Roi<'_>,
        kept: &DepthRange,
        k: &Intrinsics,
        mode: PoseMode,
        amodal: &AmodalContext<'_>,
    ) -> Option<Pose3D> {
        let keys = view.key_range(kept)?;
        let mut ext = std::mem::take(P::extremes(self));
        let points = ext.fill(view, roi, &keys);
        let pose = if points == 0 {
            None
        } else {
            match mode {
                PoseMode::Paper => Some(paper_pose(view, roi, &keys, &ext, k, points)),
                PoseMode::Oriented => Some(self.oriented_pose(view, roi, &ext, k, points)),
                PoseMode::Amodal => self.amodal_pose(view, roi, &keys, k, points, amodal),
            }
        };
        *P::extremes(self) = ext;
        pose
    }

    /// Ours: the amodal box ([`amodal::fit`]) of the kept points, read on a pixel grid coarse
    /// enough for at most [`amodal::MAX_POINTS`] of them.
    fn amodal_pose<P: Pixel>(
        &mut self,
        view: &DepthView<'_, P>,
        roi: &Roi<'_>,
        keys: &RangeInclusive<P::Key>,
        k: &Intrinsics,
        points: usize,
        ctx: &AmodalContext<'_>,
    ) -> Option<Pose3D> {
        let stride = ((points as f64 / amodal::MAX_POINTS as f64).sqrt().ceil() as usize).max(1);
        let (lo, hi) = (*keys.start(), *keys.end());
        let b = roi.bbox;
        let w = view.width;
        let kept_at = |u: usize, v: usize| kept_key(view, roi, keys, u, v).is_some();
        // A neighbour this far away decides whether a point is where the object is cut off.
        let reach = stride.max(2);
        self.points.clear();
        self.open.clear();
        let (pts, open) = (&mut self.points, &mut self.open);
        roi.for_each_row(view, |v, row, mask| {
            if !(v - b.y1).is_multiple_of(stride) {
                return;
            }
            let y = (v as f64 - k.cy) / k.fy;
            for i in (0..row.len()).step_by(stride) {
                let key = row[i].key();
                if !(mask.is_none_or(|m| m[i] != 0) && lo <= key && key <= hi) {
                    continue;
                }
                let u = b.x1 + i;
                let z = view.metres(key);
                let x = (u as f64 - k.cx) / k.fx;
                pts.push([x * z, y * z, z]);
                // Cut off sideways (what makes a horizontal extent unknown): a left or right
                // neighbour beyond the image (marked [`amodal::CUT_BY_BORDER`] that way), or not
                // kept and nearer (an occluder in front of the object). Cut off above or below
                // says nothing of the footprint.
                let nearer = |nu: usize, nv: usize| {
                    !kept_at(nu, nv) && {
                        let nk = view.data[nv * w + nu].key();
                        nk != P::NO_READING && view.metres(nk) < z - amodal::OCCLUDER_GAP_M
                    }
                };
                let (past_left, past_right) = (u < reach, u + reach >= w);
                let left = past_left || nearer(u - reach, v);
                let right = past_right || nearer(u + reach, v);
                let side = i8::from(right) - i8::from(left);
                let at_border = (side > 0 && past_right) || (side < 0 && past_left);
                open.push(if at_border {
                    side * amodal::CUT_BY_BORDER
                } else {
                    side
                });
            }
        });
        if ctx.floor_band {
            leave_out_floor_band(pts, open, &ctx.gravity);
        }
        if let Some(pr) = ctx.prior.filter(|_| ctx.trim_height) {
            let tallest = pr.height_m[2] + HEIGHT_TRIM_TOLERANCE_M;
            trim_height(pts, open, &ctx.gravity, tallest, &mut self.median[0]);
        }
        let prior = ctx.prior.map(|p| SizePrior {
            footprints_m: if ctx.mask_read {
                p.footprints_m
            } else {
                amodal::Footprints::default()
            },
            ..*p
        });
        let spans = amodal::fit_spans(
            &self.points,
            &self.open,
            &ctx.gravity,
            prior.as_ref(),
            amodal::FitOptions {
                trim: ctx.trim_to_prior,
                box_read: !ctx.mask_read,
                row_angle: stride as f64 / k.fy,
            },
            &mut self.amodal,
        )?;
        let (fitted, turned) = if ctx.free_space && ctx.prior.is_some() {
            free_space::choose(view, k, &ctx.gravity, &spans)?
        } else {
            (spans.reading(amodal::Growth::default()), false)
        };
        let [at_left, _, at_right, _] = borders_reached(&b, w, view.height);
        let surface = match (at_left, at_right) {
            (true, false) => SurfacePoint::RightEdge,
            (false, true) => SurfacePoint::LeftEdge,
            _ => SurfacePoint::Median,
        };
        // The surface point of the points a box read was read from: a trimmed fit's own, not
        // its neighbour's. A mask holds few of a neighbour's points, and its trim flickers on
        // and off between frames (docs/tracks-notes.md, part eleven): a mask read's is of every
        // kept point.
        let own = spans.trimmed() && !ctx.mask_read;
        if own {
            spans.points_read(&ctx.gravity, &self.points, &mut self.read);
        }
        let read = if own && !self.read.is_empty() {
            &self.read
        } else {
            &self.points
        };
        let surface_m = if surface == SurfacePoint::Median {
            median_point(read, &ctx.gravity, &mut self.median)?
        } else {
            edge_point(
                read,
                &ctx.gravity,
                surface == SurfacePoint::RightEdge,
                &mut self.edge,
                &mut self.median,
            )?
        };
        let pose = amodal_pose3d(&ctx.gravity, &fitted, points, (surface_m, surface))?;
        self.last_amodal = Some(AmodalFit {
            spans,
            fitted,
            turned,
            gravity: ctx.gravity,
            surface_m,
            surface,
        });
        Some(pose)
    }

    /// The last estimate's amodal fit: `None` when it was not an amodal one, or made no box.
    pub fn last_amodal(&self) -> Option<&AmodalFit> {
        self.last_amodal.as_ref()
    }

    /// Ours: yaw and the X-Z extents from the minimum-area rectangle of the kept points seen
    /// from above. In the X-Z plane every point of one pixel column lies on that column's ray,
    /// so only its nearest and farthest points can be hull vertices.
    fn oriented_pose<P: Pixel>(
        &mut self,
        view: &DepthView<'_, P>,
        roi: &Roi<'_>,
        ext: &Extremes<P::Key>,
        k: &Intrinsics,
        points: usize,
    ) -> Pose3D {
        let (min_y, max_y) = y_bounds(view, roi, ext, k);
        self.xz.clear();
        for (i, (&lo, &hi)) in ext.col_lo.iter().zip(&ext.col_hi).enumerate() {
            if lo <= hi {
                let u = (roi.bbox.x1 + i) as f64;
                for z in [view.metres(lo), view.metres(hi)] {
                    self.xz.push([(u - k.cx) * z / k.fx, z]);
                }
            }
        }
        let rect = oriented::min_area_rect(&mut self.xz, &mut self.hull);
        let center_m = [rect.center[0], (min_y + max_y) / 2.0, rect.center[1]];
        Pose3D {
            center_m,
            surface_m: center_m,
            surface: SurfacePoint::Median,
            size_m: [rect.length, max_y - min_y, rect.width],
            yaw_rad: rect.yaw_rad,
            points,
            up: CAMERA_UP,
            assumed: Assumed::default(),
            mode: PoseMode::Oriented,
        }
    }
}

/// A read's points are trimmed in height to the class's largest plus this, metres
/// ([`AmodalContext::trim_height`]): the allowance for the depth's noise and the fit's
/// sampling.
pub const HEIGHT_TRIM_TOLERANCE_M: f64 = 0.02;
/// The height trim places its stretch on every n-th point, at most this many.
const HEIGHT_TRIM_SAMPLES: usize = 256;

/// Drops the points of `points` (camera frame) and their entries of `open`, in place, that lie
/// outside the stretch `tallest` high along `gravity`'s up that holds their median height and,
/// of those, the most of them ([`amodal::densest_stretch`], on every n-th point, at most
/// [`HEIGHT_TRIM_SAMPLES`] of them), unless fewer than
/// [`FLOOR_BAND_MIN_POINTS`] would stay. No object of a class is taller than its largest: what
/// a read holds above or below that is something else read at the object's depth (the beam a
/// racked pallet stands on, what is seen past its top, a stereo camera's smear of its edge),
/// and the yaw search would take its points for a face. `sorted` is scratch.
fn trim_height(
    points: &mut Vec<[f64; 3]>,
    open: &mut Vec<i8>,
    gravity: &Gravity,
    tallest: f64,
    sorted: &mut Vec<f64>,
) {
    let height = |p: &[f64; 3]| amodal::dot(*p, gravity.up);
    let (lo, hi) = points
        .iter()
        .map(height)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), h| {
            (lo.min(h), hi.max(h))
        });
    if hi - lo <= tallest {
        return;
    }
    // A thinned copy places the stretch well enough (as the extents' trim's does).
    let every = points.len().div_ceil(HEIGHT_TRIM_SAMPLES).max(1);
    sorted.clear();
    sorted.extend(
        points
            .iter()
            .step_by(every)
            .map(height)
            .filter(|h| h.is_finite()),
    );
    sorted.sort_unstable_by(f64::total_cmp);
    let Some((start, _)) = amodal::densest_stretch(sorted, tallest) else {
        return;
    };
    keep_points(points, open, |p| {
        (start..=start + tallest).contains(&height(p))
    });
}

/// Keeps the points of `points` (and their entries of `open`) that `keep` says, in order,
/// unless fewer than [`FLOOR_BAND_MIN_POINTS`] would stay: then every point stays.
fn keep_points(points: &mut Vec<[f64; 3]>, open: &mut Vec<i8>, keep: impl Fn(&[f64; 3]) -> bool) {
    let held = points.iter().filter(|p| keep(p)).count();
    if held == points.len() || held < FLOOR_BAND_MIN_POINTS {
        return;
    }
    let mut kept = 0;
    for i in 0..points.len() {
        if keep(&points[i]) {
            points[kept] = points[i];
            open[kept] = open[i];
            kept += 1;
        }
    }
    points.truncate(kept);
    open.truncate(kept);
}

/// Drops the points of `points` (camera frame) within the floor band of `gravity`'s floor
/// ([`AmodalContext::floor_band`]) and their entries of `open`, in place, unless fewer than
/// [`FLOOR_BAND_MIN_POINTS`] would stay. Nothing when the floor is not known.
fn leave_out_floor_band(points: &mut Vec<[f64; 3]>, open: &mut Vec<i8>, gravity: &Gravity) {
    let Some(offset) = gravity.offset_m else {
        return;
    };
    keep_points(points, open, |p| {
        amodal::dot(*p, gravity.up) + offset >= FLOOR_BAND_M + FLOOR_BAND_PER_M * p[2]
    });
}

/// Points nearer the floor than this, plus [`SURFACE_FLOOR_PER_M`] per metre of their depth,
/// are left out of the surface point ([`median_point`]): a box read whole keeps the floor
/// around a low object (a pallet truck's forks) at its depth, and that floor does not move with
/// the object. The share per metre allows for depth noise growing with range.
const SURFACE_FLOOR_M: f64 = 0.05;
const SURFACE_FLOOR_PER_M: f64 = 0.01;

/// Whether camera-frame point `p`, at floor-frame coordinates `f`, is clear of the floor
/// ([`SURFACE_FLOOR_M`]): every point is when the floor is not known.
fn clear_of_floor(floor_known: bool, p: [f64; 3], f: [f64; 3]) -> bool {
    !floor_known || f[2] > SURFACE_FLOOR_M + SURFACE_FLOOR_PER_M * p[2]
}

/// The median of `points` (camera frame) along each axis of the floor frame of `gravity`
/// (along `e1`, along `e2`, up: a box's horizontal position apart from its height), the upper
/// one of an even count, back in the camera frame. With the floor known, of the points clear
/// of it ([`SURFACE_FLOOR_M`]), or all of them when none is. `scratch` holds each axis's
/// values. `None` when the gravity has no floor axes ([`Gravity::axes`]: no amodal fit then
/// either) or there are no points.
fn median_point(
    points: &[[f64; 3]],
    gravity: &Gravity,
    scratch: &mut [Vec<f64>; 3],
) -> Option<[f64; 3]> {
    let frame = amodal::FloorFrame::new(gravity)?;
    let floor_known = gravity.offset_m.is_some();
    // Each point's floor-frame coordinates, of those clear of the floor (all of them when the
    // floor is not known, or when none is).
    let fill = |scratch: &mut [Vec<f64>; 3], only_clear: bool| {
        for s in scratch.iter_mut() {
            s.clear();
        }
        for p in points {
            let f = frame.to_floor(*p);
            if !only_clear || clear_of_floor(floor_known, *p, f) {
                for (s, v) in scratch.iter_mut().zip(f) {
                    s.push(v);
                }
            }
        }
    };
    fill(scratch, true);
    if scratch[0].is_empty() {
        fill(scratch, false);
    }
    floor_median(scratch).map(|m| frame.to_camera(m))
}

/// The median of each floor-frame axis's values in `scratch` (the upper one of an even count);
/// `None` when there are none.
fn floor_median(scratch: &mut [Vec<f64>; 3]) -> Option<[f64; 3]> {
    let mut median = [0.0; 3];
    for (m, s) in median.iter_mut().zip(scratch.iter_mut()) {
        let mid = s.len() / 2;
        if s.is_empty() {
            return None;
        }
        *m = *s.select_nth_unstable_by(mid, f64::total_cmp).1;
    }
    Some(median)
}

/// A 2D box this close to the image's border (pixels) reaches it: the object is cut off
/// there. At the left or right border (and not both), its surface point is the silhouette on
/// the other side ([`SurfacePoint`]); the tracker reads the same margin for the top and bottom
/// ([`crate::tracking::Measurement::cut_by_image`]).
pub const IMAGE_BORDER_PX: usize = 2;

/// Which borders of a `width` x `height` image box `b` reaches (within [`IMAGE_BORDER_PX`]):
/// `[left, top, right, bottom]`.
pub fn borders_reached(b: &PixelBox, width: usize, height: usize) -> [bool; 4] {
    [
        b.x1 <= IMAGE_BORDER_PX,
        b.y1 <= IMAGE_BORDER_PX,
        b.x2.saturating_add(IMAGE_BORDER_PX + 1) >= width,
        b.y2.saturating_add(IMAGE_BORDER_PX + 1) >= height,
    ]
}

/// The share of the points (those clear of the floor, at least one) nearest the silhouette
/// whose median is an edge's surface point (`edge_point`).
const EDGE_SHARE: f64 = 0.05;

/// The surface point on the visible surface's right silhouette in the image (`right`; else its
/// left one): along the floor frame's horizontal axes, the median of the [`EDGE_SHARE`] of
/// `points` (camera frame) whose image column lies farthest that way, of those clear of the
/// floor when it is known; its height, the whole median's ([`median_point`]: the strip's own
/// height changes as more of the object comes into view). `scratch` holds the points with
/// their column's tangent, `medians` each axis's values. `None` as for [`median_point`].
fn edge_point(
    points: &[[f64; 3]],
    gravity: &Gravity,
    right: bool,
    scratch: &mut Vec<(f64, [f64; 3])>,
    medians: &mut [Vec<f64>; 3],
) -> Option<[f64; 3]> {
    let frame = amodal::FloorFrame::new(gravity)?;
    let whole = median_point(points, gravity, medians)?;
    let floor_known = gravity.offset_m.is_some();
    let sign = if right { -1.0 } else { 1.0 };
    scratch.clear();
    for p in points {
        if p[2] > 0.0 && clear_of_floor(floor_known, *p, frame.to_floor(*p)) {
            // Ascending key: the edge's points first.
            scratch.push((sign * p[0] / p[2], *p));
        }
    }
    if scratch.is_empty() {
        return Some(whole);
    }
    let n = ((scratch.len() as f64 * EDGE_SHARE).ceil() as usize).clamp(1, scratch.len());
    if n < scratch.len() {
        scratch.select_nth_unstable_by(n - 1, |a, b| a.0.total_cmp(&b.0));
    }
    for s in medians.iter_mut() {
        s.clear();
    }
    for (_, p) in &scratch[..n] {
        for (s, v) in medians.iter_mut().zip(frame.to_floor(*p)) {
            s.push(v);
        }
    }
    let [e1, e2, _] = floor_median(medians)?;
    Some(frame.to_camera([e1, e2, frame.to_floor(whole)[2]]))
}

/// The key of image pixel `(u, v)` when the region keeps it: inside the box and its mask, with
/// a key in `keys`.
#[inline]
fn kept_key<P: Pixel>(
    view: &DepthView<'_, P>,
    roi: &Roi<'_>,
    keys: &RangeInclusive<P::Key>,
    u: usize,
    v: usize,
) -> Option<P::Key> {
    let b = roi.bbox;
    if !(b.x1 <= u && u <= b.x2 && b.y1 <= v && v <= b.y2) {
        return None;
    }
    let key = view.data[v * view.width + u].key();
    let m = roi
        .mask
        .is_none_or(|m| m[(v - b.y1) * b.width() + (u - b.x1)] != 0);
    (m && keys.contains(&key)).then_some(key)
}

/// The bounds of camera Y (`(v - cy) Z / fy`) over the kept points, from each row's extremes.
fn y_bounds<P: Pixel>(
    view: &DepthView<'_, P>,
    roi: &Roi<'_>,
    ext: &Extremes<P::Key>,
    k: &Intrinsics,
) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (j, (&zl, &zh)) in ext.row_lo.iter().zip(&ext.row_hi).enumerate() {
        if zl <= zh {
            let a = (roi.bbox.y1 + j) as f64 - k.cy;
            let (l, h) = product_bounds(a, view.metres(zl), view.metres(zh));
            lo = lo.min(l);
            hi = hi.max(h);
        }
    }
    (lo / k.fy, hi / k.fy)
}

/// The paper's pose (Section III.C as `shared/docs/hdf-reference.md` pins it down) from the
/// kept points' extremes, bit for bit the per-point computation: the axis-aligned box of the
/// points `X = (u - cx) Z / fx`, `Y = (v - cy) Z / fy`, and the yaw from Point I (smallest X,
/// first in row-major order on ties) to Point II (smallest Z, likewise). Only the columns that
/// hold Point I's X and the first row that holds Point II's Z are read again.
fn paper_pose<P: Pixel>(
    view: &DepthView<'_, P>,
    roi: &Roi<'_>,
    keys: &RangeInclusive<P::Key>,
    ext: &Extremes<P::Key>,
    k: &Intrinsics,
    points: usize,
) -> Pose3D {
    let b = roi.bbox;
    let (min_y, max_y) = y_bounds(view, roi, ext, k);
    // X: per column, the numerator (u - cx) Z at the column's extreme depths.
    let (mut min_xn, mut max_xn) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut min_x = f64::INFINITY;
    for (i, (&zl, &zh)) in ext.col_lo.iter().zip(&ext.col_hi).enumerate() {
        if zl <= zh {
            let a = (b.x1 + i) as f64 - k.cx;
            let (l, h) = product_bounds(a, view.metres(zl), view.metres(zh));
            min_xn = min_xn.min(l);
            max_xn = max_xn.max(h);
            min_x = min_x.min(l / k.fx);
        }
    }
    let z_lo_key = ext.row_lo.iter().copied().min().unwrap_or(P::MAX_KEY);
    let z_hi_key = ext.row_hi.iter().copied().max().unwrap_or(P::NO_READING);
    let (min_z, max_z) = (view.metres(z_lo_key), view.metres(z_hi_key));

    // Point I: the first kept pixel in row-major order whose X is the smallest. Only columns
    // whose smallest X is it can hold one; in each, the first such pixel from the top.
    let inside = |u: usize, v: usize| kept_key(view, roi, keys, u, v);
    let mut point_i: Option<(usize, usize, f64)> = None; // (v, u, Z)
    for (i, (&zl, &zh)) in ext.col_lo.iter().zip(&ext.col_hi).enumerate() {
        if zl > zh {
            continue;
        }
        let u = b.x1 + i;
        let a = u as f64 - k.cx;
        let z_at_min = if a >= 0.0 { zl } else { zh };
        if (a * view.metres(z_at_min)) / k.fx != min_x {
            continue;
        }
        let limit = point_i.map_or(b.y2, |(v, _, _)| v);
        for v in b.y1..=limit {
            if let Some(key) = inside(u, v) {
                let z = view.metres(key);
                if (a * z) / k.fx == min_x {
                    if point_i.is_none_or(|(pv, pu, _)| (v, u) < (pv, pu)) {
                        point_i = Some((v, u, z));
                    }
                    break;
                }
            }
        }
    }
    // Point II: the first kept pixel in row-major order at the smallest Z (keys up to the last
    // one with the same metres).
    let z_tie = P::key_at_most(min_z, view.scale).unwrap_or(z_lo_key);
    let mut x2 = 0.0;
    if let Some(j) = ext.row_lo.iter().position(|&zl| zl <= z_tie) {
        let v = b.y1 + j;
        if let Some(u) = (b.x1..=b.x2).find(|&u| inside(u, v).is_some_and(|key| key <= z_tie)) {
            x2 = ((u as f64 - k.cx) * min_z) / k.fx;
        }
    }
    let (x1, z1) = point_i.map_or((min_x, min_z), |(_, _, z)| (min_x, z));
    let center_m = [
        (min_xn / k.fx + max_xn / k.fx) / 2.0,
        (min_y + max_y) / 2.0,
        (min_z + max_z) / 2.0,
    ];
    Pose3D {
        center_m,
        surface_m: center_m,
        surface: SurfacePoint::Median,
        size_m: [max_xn / k.fx - min_xn / k.fx, max_y - min_y, max_z - min_z],
        yaw_rad: (min_z - z1).atan2(x2 - x1),
        points,
        up: CAMERA_UP,
        assumed: Assumed::default(),
        mode: PoseMode::Paper,
    }
}

#[cfg(test)]
mod tests;
