//! The floor plane in the camera frame, and the floor mask that keeps floor pixels out of the
//! depth filter (our option, not the paper's: the paper's Section IV.C and Conclusion name the
//! floor as the reason the HDF fails on large low objects such as forklifts and pallet trucks).
//!
//! Owns: [`FloorPlane`] (`n . p + d = 0` in the camera frame, unit normal pointing up, metres)
//! from a camera's world-to-camera extrinsics (world Z up, floor at Z = 0), from a camera height
//! and pitch, or fitted to a depth frame with a bounded, deterministic RANSAC ([`FloorFitter`]);
//! and [`write_floor_mask`], the image-sized mask of pixels within a margin of the plane, for
//! the perception core (which leaves those pixels out of a box's region). Pure: no I/O. Reusable buffers, no allocation once warm.

use nalgebra::{Matrix3, SymmetricEigen, Vector3};

use crate::geometry::Intrinsics;
use crate::image::{is_valid_depth, DepthImage};

/// Why a floor plane could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FloorError {
    #[error("floor plane normal must be finite and non-zero, got {0:?}")]
    Normal([f64; 3]),
    #[error("floor plane offset must be finite, got {0}")]
    Offset(f64),
    #[error("camera height must be finite, got {0}")]
    Height(f64),
    #[error("camera pitch must be finite, got {0}")]
    Pitch(f64),
}

/// A plane in the camera frame: points `p` with `normal . p + offset_m = 0`; `normal` is a unit
/// vector. Planes built here point `normal` up (away from the floor, towards the camera side),
/// so `offset_m` is the camera's height above the floor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FloorPlane {
    pub normal: [f64; 3],
    pub offset_m: f64,
}

impl FloorPlane {
    /// A plane from any non-zero normal (normalised here) and offset (scaled with it).
    pub fn new(normal: [f64; 3], offset_m: f64) -> Result<Self, FloorError> {
        let len = (normal[0].powi(2) + normal[1].powi(2) + normal[2].powi(2)).sqrt();
        if !(len.is_finite() && len > 0.0) {
            return Err(FloorError::Normal(normal));
        }
        if !offset_m.is_finite() {
            return Err(FloorError::Offset(offset_m));
        }
        Ok(Self {
            normal: normal.map(|c| c / len),
            offset_m: offset_m / len,
        })
    }

    /// The world floor `Z = 0` (world Z up) seen by a camera with `p_cam = R p_world + t`
    /// (`R` row-major, BOP `cam_R_w2c`; `t` in metres, BOP `cam_t_w2c` / 1000). The normal is
    /// world up in the camera frame, `R e_z` (the third column), and `offset = -n . t`.
    pub fn from_world_to_camera(r_w2c: &[f64; 9], t_w2c_m: &[f64; 3]) -> Result<Self, FloorError> {
        let n = [r_w2c[2], r_w2c[5], r_w2c[8]];
        let d = -(n[0] * t_w2c_m[0] + n[1] * t_w2c_m[1] + n[2] * t_w2c_m[2]);
        Self::new(n, d)
    }

    /// The floor for a camera `height_m` above it, with no roll, pitched down by `pitch_rad`
    /// (0 = optical axis horizontal, positive = looking down). OpenCV camera frame (Y down).
    pub fn from_height_pitch(height_m: f64, pitch_rad: f64) -> Result<Self, FloorError> {
        if !height_m.is_finite() {
            return Err(FloorError::Height(height_m));
        }
        if !pitch_rad.is_finite() {
            return Err(FloorError::Pitch(pitch_rad));
        }
        Self::new([0.0, -pitch_rad.cos(), -pitch_rad.sin()], height_m)
    }

    /// Signed distance of a camera-frame point to the plane, metres (positive above the floor).
    #[inline]
    pub fn signed_distance_m(&self, p: [f64; 3]) -> f64 {
        self.normal[0] * p[0] + self.normal[1] * p[1] + self.normal[2] * p[2] + self.offset_m
    }
}

/// Writes the image-sized floor mask into `mask_out` (255 = a valid pixel whose back-projected
/// point lies within `margin_m` of the plane, 0 = not) and returns how many pixels are floor.
pub fn write_floor_mask(
    depth: &DepthImage,
    intrinsics: &Intrinsics,
    plane: &FloorPlane,
    margin_m: f64,
    mask_out: &mut Vec<u8>,
) -> usize {
    let (w, h) = (depth.width, depth.height);
    mask_out.clear();
    mask_out.resize(w * h, 0);
    if !intrinsics.is_valid() || depth.len() < w * h || !margin_m.is_finite() {
        return 0;
    }
    let mut floor = 0;
    for v in 0..h {
        let out = &mut mask_out[v * w..(v + 1) * w];
        for (u, m) in out.iter_mut().enumerate() {
            let z = depth.metres_at_index(v * w + u);
            if is_valid_depth(z) {
                let p = intrinsics.back_project(u as f64, v as f64, z);
                if plane.signed_distance_m(p).abs() <= margin_m {
                    *m = 255;
                    floor += 1;
                }
            }
        }
    }
    floor
}

/// Settings of the RANSAC floor fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RansacParams {
    /// Hypotheses tried per frame (bounded work).
    pub iterations: u32,
    /// A point is an inlier within this distance of the plane, metres.
    pub inlier_m: f64,
    /// Most angle between the plane's normal and the camera's up (`-Y`), degrees: the floor is
    /// below the camera, not a wall.
    pub max_tilt_deg: f64,
    /// Sample every `stride`-th pixel in both directions.
    pub stride: usize,
    /// The second and third point of a hypothesis are drawn within this many samples (in
    /// both directions) of the first, so that hypotheses rarely straddle a depth edge.
    pub window: usize,
    /// Fewest inliers, as a share of the sampled points, for a plane to count as the floor.
    pub min_inlier_share: f64,
    /// Seed of the hypothesis sampler (same frame and seed give the same plane).
    pub seed: u64,
}

impl Default for RansacParams {
    fn default() -> Self {
        Self {
            iterations: 200,
            inlier_m: 0.03,
            max_tilt_deg: 45.0,
            stride: 4,
            window: 8,
            min_inlier_share: 0.10,
            seed: 0x5eed_f100,
        }
    }
}

/// Reusable RANSAC state: the sampled camera-frame points, and the grid of samples (index into
/// `points`, or `usize::MAX` where the depth was invalid).
#[derive(Debug, Default, Clone)]
pub struct FloorFitter {
    points: Vec<[f64; 3]>,
    grid: Vec<usize>,
    grid_pos: Vec<(usize, usize)>,
}

impl FloorFitter {
    pub fn new() -> Self {
        Self::default()
    }

    /// Fits the floor to a depth frame: the plane, among those within `max_tilt_deg` of the
    /// camera's up, with the most inliers, refined by least squares on its inliers. `None` when
    /// there are too few points or no plane reaches `min_inlier_share`.
    pub fn fit(
        &mut self,
        depth: &DepthImage,
        intrinsics: &Intrinsics,
        params: &RansacParams,
    ) -> Option<FloorPlane> {
        let (w, h) = (depth.width, depth.height);
        if !intrinsics.is_valid() || depth.len() < w * h {
            return None;
        }
        let stride = params.stride.max(1);
        let (gw, gh) = (w.div_ceil(stride), h.div_ceil(stride));
        self.points.clear();
        self.grid.clear();
        self.grid_pos.clear();
        for (gy, v) in (0..h).step_by(stride).enumerate() {
            for (gx, u) in (0..w).step_by(stride).enumerate() {
                let z = depth.metres_at_index(v * w + u);
                if is_valid_depth(z) {
                    self.grid.push(self.points.len());
                    self.grid_pos.push((gx, gy));
                    self.points
                        .push(intrinsics.back_project(u as f64, v as f64, z));
                } else {
                    self.grid.push(usize::MAX);
                }
            }
        }
        let n = self.points.len();
        if n < 3 {
            return None;
        }
        let min_cos = params.max_tilt_deg.to_radians().cos();
        let win = params.window.max(1);
        let mut rng = SplitMix64(params.seed);
        let mut best: Option<(usize, FloorPlane)> = None;
        for _ in 0..params.iterations {
            let first = rng.below(n);
            let (gx, gy) = self.grid_pos[first];
            let mut near = || {
                let x = (gx + rng.below(2 * win + 1)).checked_sub(win)?;
                let y = (gy + rng.below(2 * win + 1)).checked_sub(win)?;
                if x >= gw || y >= gh {
                    return None;
                }
                self.points.get(self.grid[y * gw + x]).copied()
            };
            let (Some(b), Some(c)) = (near(), near()) else {
                continue;
            };
            let a = self.points[first];
            let Some(plane) = plane_through(a, b, c) else {
                continue;
            };
            // Camera up is -Y: cos(tilt) = -normal.y (normal already points up).
            if -plane.normal[1] < min_cos {
                continue;
            }
            let inliers = self
                .points
                .iter()
                .filter(|&&p| plane.signed_distance_m(p).abs() <= params.inlier_m)
                .count();
            if best.is_none_or(|(k, _)| inliers > k) {
                best = Some((inliers, plane));
            }
        }
        let (count, plane) = best?;
        if (count as f64) < params.min_inlier_share * n as f64 {
            return None;
        }
        Some(self.refine(&plane, params.inlier_m).unwrap_or(plane))
    }

    /// Least-squares plane of the inliers of `plane` (smallest eigenvector of their covariance),
    /// oriented like `plane`.
    fn refine(&self, plane: &FloorPlane, inlier_m: f64) -> Option<FloorPlane> {
        let mut sum = Vector3::zeros();
        let mut k = 0usize;
        for &p in &self.points {
            if plane.signed_distance_m(p).abs() <= inlier_m {
                sum += Vector3::from(p);
                k += 1;
            }
        }
        if k < 3 {
            return None;
        }
        let mean = sum / k as f64;
        let mut cov = Matrix3::zeros();
        for &p in &self.points {
            if plane.signed_distance_m(p).abs() <= inlier_m {
                let d = Vector3::from(p) - mean;
                cov += d * d.transpose();
            }
        }
        let eig = SymmetricEigen::new(cov);
        let i = eig.eigenvalues.imin();
        let mut nrm = eig.eigenvectors.column(i).into_owned();
        if nrm.dot(&Vector3::from(plane.normal)) < 0.0 {
            nrm = -nrm;
        }
        FloorPlane::new([nrm.x, nrm.y, nrm.z], -nrm.dot(&mean)).ok()
    }
}

/// The plane through three points, its normal oriented so the camera origin is on the positive
/// side (`offset > 0`); `None` when they are (nearly) collinear or the plane passes the origin.
fn plane_through(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> Option<FloorPlane> {
    let ab = Vector3::from(b) - Vector3::from(a);
    let ac = Vector3::from(c) - Vector3::from(a);
    let nrm = ab.cross(&ac);
    let len = nrm.norm();
    if !(len.is_finite() && len > 1e-9) {
        return None;
    }
    let nrm = nrm / len;
    let d = -nrm.dot(&Vector3::from(a));
    if d.abs() < 1e-6 {
        return None;
    }
    let (nrm, d) = if d < 0.0 { (-nrm, -d) } else { (nrm, d) };
    FloorPlane::new([nrm.x, nrm.y, nrm.z], d).ok()
}

/// A small deterministic generator (SplitMix64) for the hypothesis sampler.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform-enough index in `0..n` (`n > 0`).
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

#[cfg(test)]
mod tests;
