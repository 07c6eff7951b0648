//! Camera geometry and 3D pose from kept depth pixels.
//!
//! Owns the pinhole intrinsics, back-projection of pixels to camera-frame points (OpenCV
//! convention: X right, Y down, Z forward, metres) and the two pose estimators:
//! - [`PoseMode::Paper`]: the paper's Section III.C as pinned down in
//!   `shared/docs/hdf-reference.md`: an axis-aligned camera-frame box and a signed yaw from
//!   Point I (leftmost) and Point II (closest);
//! - [`PoseMode::Oriented`]: ours, yaw and extents from the minimum-area rectangle of the kept
//!   points in the camera's X-Z plane;
//!
//! and the floor plane and floor mask of the floor-removal option ([`floor`], ours, off by
//! default), and the height window for stacked objects ([`stack`], ours, off by default).
//!
//! Pure: no I/O, no transport.

use serde::{Deserialize, Serialize};

use crate::hdf::{HdfDecision, Roi};
use crate::image::DepthImage;

pub mod floor;
pub mod oriented;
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

/// Pinhole camera intrinsics in pixels.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
}

impl Intrinsics {
    /// Whether the focal lengths are finite and non-zero and the centre finite (so that
    /// back-projection never divides by zero or produces NaN).
    pub fn is_valid(&self) -> bool {
        self.fx.is_finite()
            && self.fy.is_finite()
            && self.cx.is_finite()
            && self.cy.is_finite()
            && self.fx != 0.0
            && self.fy != 0.0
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
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum PoseMode {
    /// The paper's axis-aligned box and Point I / Point II yaw.
    #[default]
    Paper,
    /// Minimum-area rectangle of the kept points in the X-Z plane.
    Oriented,
}

/// A 3D box estimate in the camera frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pose3D {
    /// Box centre, metres, camera frame.
    pub center_m: [f64; 3],
    /// Box extent along its own axes, metres. In paper mode the axes are the camera's; in
    /// oriented mode X and Z are the rectangle's axes (X along the yaw direction).
    pub size_m: [f64; 3],
    /// Rotation about the camera Y axis, radians.
    pub yaw_rad: f64,
    /// Number of kept points the estimate used.
    pub points: usize,
}

/// Reusable pose state (the oriented mode keeps its point buffer here).
#[derive(Debug, Default, Clone)]
pub struct PoseEstimator {
    /// Per box column: nearest and farthest kept depth.
    cols: Vec<[f64; 2]>,
    /// Per box column: its image column as `f64`.
    us: Vec<f64>,
    xz: Vec<[f64; 2]>,
    hull: Vec<[f64; 2]>,
}

/// Running axis-aligned bounds and the Point I / Point II candidates of the paper's pose.
///
/// No division per point: `X = (u - cx) Z / fx` is kept as its numerator `a = (u - cx) Z` times
/// the sign of `fx` (exact), and divided by `|fx|` only where needed. Correctly rounded
/// division by a positive number is monotone and sign-symmetric, so `min X` is `min a / |fx|`,
/// bit for bit; Point I (smallest X, first in row-major order on ties of the rounded X) is only
/// re-checked, with one division, when a point's numerator is smaller than the current Point
/// I's, since a larger numerator can never round to a smaller X.
#[derive(Debug, Clone, Copy)]
struct PaperAccumulator {
    cx: f64,
    cy: f64,
    /// Sign of fx and fy.
    sx: f64,
    sy: f64,
    fx_abs: f64,
    fy_abs: f64,
    /// Bounds of (signed X numerator, signed Y numerator, Z).
    min: [f64; 3],
    max: [f64; 3],
    /// Point I: (X, X numerator, Z).
    leftmost: [f64; 3],
    /// Point II: (X numerator, Z).
    closest: [f64; 2],
    points: usize,
}

impl PaperAccumulator {
    fn new(k: &Intrinsics) -> Self {
        Self {
            cx: k.cx,
            cy: k.cy,
            sx: k.fx.signum(),
            sy: k.fy.signum(),
            fx_abs: k.fx.abs(),
            fy_abs: k.fy.abs(),
            min: [f64::INFINITY; 3],
            max: [f64::NEG_INFINITY; 3],
            leftmost: [f64::INFINITY, f64::INFINITY, 0.0],
            closest: [0.0, f64::INFINITY],
            points: 0,
        }
    }

    /// Adds the kept pixel `(u, v)` at valid depth `z` (finite, > 0).
    #[inline]
    fn add(&mut self, u: f64, v: f64, z: f64) {
        let p = [(u - self.cx) * z * self.sx, (v - self.cy) * z * self.sy, z];
        // Plain comparisons (no NaN can occur here) compile to min/max instructions.
        for ((lo, hi), &c) in self.min.iter_mut().zip(self.max.iter_mut()).zip(&p) {
            if c < *lo {
                *lo = c;
            }
            if c > *hi {
                *hi = c;
            }
        }
        // Strict comparisons keep the first point in row-major order on ties.
        if p[0] < self.leftmost[1] {
            let x = p[0] / self.fx_abs;
            if x < self.leftmost[0] {
                self.leftmost = [x, p[0], z];
            }
        }
        if z < self.closest[1] {
            self.closest = [p[0], z];
        }
        self.points += 1;
    }

    fn finish(&self) -> Option<Pose3D> {
        if self.points == 0 {
            return None;
        }
        let scale = [self.fx_abs, self.fy_abs, 1.0];
        let mut center_m = [0.0; 3];
        let mut size_m = [0.0; 3];
        for a in 0..3 {
            let (lo, hi) = (self.min[a] / scale[a], self.max[a] / scale[a]);
            center_m[a] = (lo + hi) / 2.0;
            size_m[a] = hi - lo;
        }
        let [x1, _, z1] = self.leftmost;
        let [a2, z2] = self.closest;
        let x2 = a2 / self.fx_abs;
        Some(Pose3D {
            center_m,
            size_m,
            yaw_rad: (z2 - z1).atan2(x2 - x1),
            points: self.points,
        })
    }
}

impl PoseEstimator {
    pub fn new() -> Self {
        Self::default()
    }

    /// Estimates the pose of the pixels of `roi` that `decision` keeps. `None` when no pixel is
    /// kept (or the intrinsics cannot back-project).
    pub fn estimate(
        &mut self,
        depth: &DepthImage,
        roi: &Roi<'_>,
        decision: &HdfDecision,
        intrinsics: &Intrinsics,
        mode: PoseMode,
    ) -> Option<Pose3D> {
        if !intrinsics.is_valid() {
            return None;
        }
        let (lo, hi) = decision.kept_interval()?;
        let keeps = |d: f64| lo <= d && d <= hi;
        match mode {
            PoseMode::Paper => {
                let mut acc = PaperAccumulator::new(intrinsics);
                if roi.mask.is_none() && roi.exclude.is_none() {
                    // Plain box, row by row: the column coordinates converted once per call.
                    let (x1, y1) = (roi.bbox.x1, roi.bbox.y1);
                    self.us.clear();
                    self.us.extend((x1..=roi.bbox.x2).map(|u| u as f64));
                    let us = &self.us[..];
                    let mut v = y1 as f64;
                    roi.for_each_row(depth, |row| {
                        for (&u, &d) in us.iter().zip(row) {
                            if keeps(d) {
                                acc.add(u, v, d);
                            }
                        }
                        v += 1.0;
                    });
                } else {
                    roi.for_each(depth, |u, v, d| {
                        if keeps(d) {
                            acc.add(u as f64, v as f64, d);
                        }
                    });
                }
                acc.finish()
            }
            PoseMode::Oriented => {
                // In the X-Z plane every point of one pixel column lies on that column's ray
                // (X = (u - cx) Z / fx), so only its nearest and farthest points can be hull
                // vertices: keep those two per column instead of every point.
                let (x1, w) = (roi.bbox.x1, roi.bbox.width());
                let mut min_y = f64::INFINITY;
                let mut max_y = f64::NEG_INFINITY;
                let mut points = 0usize;
                self.cols.clear();
                self.cols.resize(w, [f64::INFINITY, f64::NEG_INFINITY]);
                let cols = &mut self.cols;
                // Y's numerator (v - cy) Z times the sign of fy, divided once at the end: the
                // same bounds bit for bit (see `PaperAccumulator`).
                let (sy, fy_abs) = (intrinsics.fy.signum(), intrinsics.fy.abs());
                roi.for_each(depth, |u, v, d| {
                    if keeps(d) {
                        let b = (v as f64 - intrinsics.cy) * d * sy;
                        if b < min_y {
                            min_y = b;
                        }
                        if b > max_y {
                            max_y = b;
                        }
                        let c = &mut cols[u - x1];
                        if d < c[0] {
                            c[0] = d;
                        }
                        if d > c[1] {
                            c[1] = d;
                        }
                        points += 1;
                    }
                });
                if points == 0 {
                    return None;
                }
                let (min_y, max_y) = (min_y / fy_abs, max_y / fy_abs);
                self.xz.clear();
                for (i, c) in self.cols.iter().enumerate() {
                    if c[0] <= c[1] {
                        let u = (x1 + i) as f64;
                        for z in [c[0], c[1]] {
                            self.xz.push([(u - intrinsics.cx) * z / intrinsics.fx, z]);
                        }
                    }
                }
                let rect = oriented::min_area_rect(&mut self.xz, &mut self.hull);
                Some(Pose3D {
                    center_m: [rect.center[0], (min_y + max_y) / 2.0, rect.center[1]],
                    size_m: [rect.length, max_y - min_y, rect.width],
                    yaw_rad: rect.yaw_rad,
                    points,
                })
            }
        }
    }
}

#[cfg(test)]
mod tests;
