//! Depth sensor models, applied to the ideal planar depth after the ground truth is fixed:
//! - [`SensorKind::Ideal`]: the rendered depth as is;
//! - [`SensorKind::Kinect`]: a time-of-flight camera like the Azure Kinect: Gaussian noise with
//!   `sigma(z) = 1.2 mm + 1.9 mm * (z - 0.4 m)^2`, readings only from 0.5 to 5.5 m, dropouts on
//!   dark (low-reflectivity) surfaces and far away, and on the background side of depth edges
//!   either dropouts or flying pixels between the two surfaces;
//! - [`SensorKind::Stereo`]: a stereo camera like the ZED2: noise in disparity (white plus
//!   spatially correlated), so the depth error grows with `z^2`; foreground fattening and smeared
//!   edges from window matching; holes where the second camera cannot see; readings from 0.3 to
//!   15 m.
//!
//! Every random draw comes from the caller's [`Rng`], in pixel order, so the output is a pure
//! function of the input and the seed. Buffers are kept in [`SensorModel`] between frames.

use super::rng::Rng;

/// Which sensor to simulate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SensorKind {
    Ideal,
    Kinect,
    Stereo,
}

impl SensorKind {
    /// Horizontal field of view of the simulated camera, degrees.
    pub fn hfov_deg(self) -> f64 {
        match self {
            SensorKind::Ideal => 70.0,
            SensorKind::Kinect => 75.0,
            SensorKind::Stereo => 90.0,
        }
    }

    /// The narrowest [`Self::hfov_deg`] of the sensor models: the field of view movers are
    /// placed in ([`super::motion::add_movers`]), so that the data sets of one seed hold the same
    /// movers whichever sensor they simulate, in view of each.
    pub fn narrowest_hfov_deg() -> f64 {
        [Self::Ideal, Self::Kinect, Self::Stereo]
            .into_iter()
            .map(Self::hfov_deg)
            .fold(f64::INFINITY, f64::min)
    }

    /// The range of depths the sensor reports, metres (`None`: everything).
    pub fn range_m(self) -> Option<(f64, f64)> {
        match self {
            SensorKind::Ideal => None,
            SensorKind::Kinect => Some((KINECT_MIN_M, KINECT_MAX_M)),
            SensorKind::Stereo => Some((STEREO_MIN_M, STEREO_MAX_M)),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            SensorKind::Ideal => "ideal",
            SensorKind::Kinect => "kinect",
            SensorKind::Stereo => "stereo",
        }
    }
}

pub const KINECT_MIN_M: f64 = 0.5;
pub const KINECT_MAX_M: f64 = 5.5;
pub const STEREO_MIN_M: f64 = 0.3;
pub const STEREO_MAX_M: f64 = 15.0;

/// The Azure Kinect's depth noise, metres, at depth `z_m`.
pub fn kinect_sigma_m(z_m: f64) -> f64 {
    0.0012 + 0.0019 * (z_m - 0.4) * (z_m - 0.4)
}

/// Focal length times baseline of the simulated stereo pair in its native resolution (ZED2 at
/// HD720: fx about 530 px, baseline 120 mm), px * m. Disparity noise is stated in those pixels
/// so that the error in metres does not depend on the output resolution.
const STEREO_FB_PX_M: f64 = 530.0 * 0.12;
/// White disparity noise, native pixels.
const STEREO_SIGMA_WHITE_PX: f64 = 0.08;
/// Spatially correlated disparity noise, native pixels.
const STEREO_SIGMA_CORR_PX: f64 = 0.14;

/// A sensor model with its reusable buffers.
#[derive(Debug, Clone)]
pub struct SensorModel {
    pub kind: SensorKind,
    tmp: Vec<f64>,
    near: Vec<f64>,
    grid: Vec<f64>,
}

impl SensorModel {
    pub fn new(kind: SensorKind) -> Self {
        Self {
            kind,
            tmp: Vec::new(),
            near: Vec::new(),
            grid: Vec::new(),
        }
    }

    /// Simulates the sensor: from the ideal planar depth `ideal_m` (0 = no surface) and the
    /// surface reflectivity `ir` (0-255) of a `w` x `h` image with focal length `fx` px, writes
    /// the measured depth (metres, 0 = no reading) to `out`.
    pub fn apply(
        &mut self,
        ideal_m: &[f64],
        ir: &[u8],
        (w, h): (usize, usize),
        fx: f64,
        rng: &mut Rng,
        out: &mut Vec<f64>,
    ) {
        out.clear();
        out.extend_from_slice(ideal_m);
        if ideal_m.len() != w * h || ir.len() != w * h {
            // Inconsistent buffers: report nothing rather than index out of bounds.
            out.iter_mut().for_each(|v| *v = 0.0);
            return;
        }
        match self.kind {
            SensorKind::Ideal => {}
            SensorKind::Kinect => kinect(ideal_m, ir, w, h, rng, out),
            SensorKind::Stereo => self.stereo(ideal_m, w, h, fx, rng, out),
        }
    }

    fn stereo(
        &mut self,
        ideal: &[f64],
        w: usize,
        h: usize,
        fx: f64,
        rng: &mut Rng,
        out: &mut [f64],
    ) {
        // 1. Foreground fattening: window matching drags a near surface's depth over the
        //    background for about half a window (radius scaled with the image width).
        let r = ((3.0 * w as f64 / 640.0).round() as usize).max(1);
        min_filter(ideal, w, h, r, &mut self.tmp, &mut self.near);
        for i in 0..w * h {
            let z = ideal[i];
            let zn = self.near[i];
            if z > 0.0 && zn > 0.0 && zn < z * 0.97 - 0.02 {
                let u = rng.f64();
                if u < 0.55 {
                    out[i] = zn;
                } else if u < 0.8 {
                    out[i] = zn + (z - zn) * rng.f64();
                }
            }
        }
        // 2. Occlusion holes: background the right camera cannot see, left of near objects.
        //    Disparities in this image's pixels.
        let fb = fx * 0.12;
        for v in 0..h {
            let row = &ideal[v * w..(v + 1) * w];
            let mut min_right = f64::INFINITY;
            for u in (0..w).rev() {
                let z = row[u];
                if z <= 0.0 {
                    continue;
                }
                let xr = u as f64 - fb / z;
                if xr > min_right + 1.0 && rng.chance(0.6) {
                    out[v * w + u] = 0.0;
                }
                min_right = min_right.min(xr);
            }
        }
        // 3. Disparity noise: white plus a smooth field (bilinear on a coarse grid).
        let cell = (w / 40).max(4);
        let gw = w / cell + 2;
        let gh = h / cell + 2;
        self.grid.clear();
        self.grid.extend((0..gw * gh).map(|_| rng.normal()));
        for v in 0..h {
            let gy = v as f64 / cell as f64;
            let (y0, ty) = (gy.floor() as usize, gy.fract());
            for u in 0..w {
                let i = v * w + u;
                let z_ideal = ideal[i];
                let z = out[i];
                if z <= 0.0 || !(STEREO_MIN_M..=STEREO_MAX_M).contains(&z_ideal) {
                    out[i] = 0.0;
                    continue;
                }
                let gx = u as f64 / cell as f64;
                let (x0, tx) = (gx.floor() as usize, gx.fract());
                let g = |x: usize, y: usize| self.grid[(y.min(gh - 1)) * gw + x.min(gw - 1)];
                let corr = (1.0 - ty) * ((1.0 - tx) * g(x0, y0) + tx * g(x0 + 1, y0))
                    + ty * ((1.0 - tx) * g(x0, y0 + 1) + tx * g(x0 + 1, y0 + 1));
                let d = STEREO_FB_PX_M / z
                    + STEREO_SIGMA_WHITE_PX * rng.normal()
                    + STEREO_SIGMA_CORR_PX * corr;
                let zm = if d > 0.5 { STEREO_FB_PX_M / d } else { 0.0 };
                out[i] = if (STEREO_MIN_M..=STEREO_MAX_M).contains(&zm) {
                    zm
                } else {
                    0.0
                };
            }
        }
    }
}

fn kinect(ideal: &[f64], ir: &[u8], w: usize, h: usize, rng: &mut Rng, out: &mut [f64]) {
    for v in 0..h {
        for u in 0..w {
            let i = v * w + u;
            let z = ideal[i];
            if !(KINECT_MIN_M..=KINECT_MAX_M).contains(&z) {
                out[i] = 0.0;
                continue;
            }
            // Depth edge: the background side of a jump, where the pixel's footprint also
            // catches the nearer surface (the 4-neighbour nearest in front of this pixel).
            let mut jump = 0.0f64;
            let mut other = z;
            let mut check = |j: usize| {
                let zj = ideal[j];
                if zj > 0.0 && z - zj > jump {
                    jump = z - zj;
                    other = zj;
                }
            };
            if u > 0 {
                check(i - 1);
            }
            if u + 1 < w {
                check(i + 1);
            }
            if v > 0 {
                check(i - w);
            }
            if v + 1 < h {
                check(i + w);
            }
            let mut zm = z;
            if jump > 0.03 + 0.02 * z {
                let r = rng.f64();
                if r < 0.45 {
                    out[i] = 0.0;
                    continue;
                } else if r < 0.75 {
                    // A flying pixel: a mix of the two surfaces the pixel sees.
                    zm = z + (other - z) * rng.range(0.15, 0.85);
                }
            }
            // Dark surfaces and far ones return too little light.
            let lum = f64::from(ir[i]) / 255.0;
            let p_dark = ((0.13 - lum) / 0.09).clamp(0.0, 1.0) * 0.95;
            let far = ((z - 4.0) / 1.5).clamp(0.0, 1.0);
            let p_far = far * far * 0.4;
            if rng.chance(p_dark.max(p_far)) {
                out[i] = 0.0;
                continue;
            }
            let zn = zm + kinect_sigma_m(zm) * rng.normal();
            out[i] = if (KINECT_MIN_M..=KINECT_MAX_M).contains(&zn) {
                zn
            } else {
                0.0
            };
        }
    }
}

/// The minimum over a `(2r+1)^2` window of the valid (> 0) values, separably; 0 where the
/// window holds none.
fn min_filter(src: &[f64], w: usize, h: usize, r: usize, tmp: &mut Vec<f64>, out: &mut Vec<f64>) {
    let big = f64::INFINITY;
    tmp.clear();
    tmp.resize(w * h, big);
    out.clear();
    out.resize(w * h, big);
    for v in 0..h {
        let row = &src[v * w..(v + 1) * w];
        for u in 0..w {
            let (a, b) = (u.saturating_sub(r), (u + r).min(w - 1));
            let mut m = big;
            for &z in &row[a..=b] {
                if z > 0.0 && z < m {
                    m = z;
                }
            }
            tmp[v * w + u] = m;
        }
    }
    for v in 0..h {
        let (a, b) = (v.saturating_sub(r), (v + r).min(h - 1));
        for u in 0..w {
            let mut m = big;
            for y in a..=b {
                m = m.min(tmp[y * w + u]);
            }
            out[v * w + u] = if m.is_finite() { m } else { 0.0 };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Mean and standard deviation of the valid readings of a flat wall at `z`.
    fn stats(kind: SensorKind, z: f64, lum: u8) -> (f64, f64, f64) {
        let (w, h) = (64, 48);
        let ideal = vec![z; w * h];
        let ir = vec![lum; w * h];
        let mut m = SensorModel::new(kind);
        let mut out = Vec::new();
        m.apply(&ideal, &ir, (w, h), 50.0, &mut Rng::new(9), &mut out);
        let valid: Vec<f64> = out.iter().copied().filter(|&v| v > 0.0).collect();
        let n = valid.len() as f64;
        if valid.is_empty() {
            return (0.0, 0.0, 0.0);
        }
        let mean = valid.iter().sum::<f64>() / n;
        let var = valid.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n;
        (mean, var.sqrt(), n / (w * h) as f64)
    }

    #[test]
    fn ideal_is_exact() {
        let ideal = vec![3.3; 12];
        let mut out = Vec::new();
        SensorModel::new(SensorKind::Ideal).apply(
            &ideal,
            &[0; 12],
            (4, 3),
            50.0,
            &mut Rng::new(1),
            &mut out,
        );
        assert_eq!(out, ideal);
    }

    #[test]
    fn kinect_noise_follows_its_sigma_and_grows_with_depth() {
        let mut last = 0.0;
        for z in [1.0, 2.5, 4.0, 5.0] {
            let (mean, sd, frac) = stats(SensorKind::Kinect, z, 150);
            let want = kinect_sigma_m(z);
            assert!((mean - z).abs() < 4.0 * want, "z {z}: mean {mean}");
            assert!((sd / want - 1.0).abs() < 0.15, "z {z}: sd {sd} vs {want}");
            assert!(sd > last);
            assert!(frac > 0.5);
            last = sd;
        }
    }

    #[test]
    fn kinect_range_and_dark_dropouts() {
        assert_eq!(stats(SensorKind::Kinect, 0.45, 150).2, 0.0);
        assert_eq!(stats(SensorKind::Kinect, 5.6, 150).2, 0.0);
        assert!(stats(SensorKind::Kinect, 0.55, 150).2 > 0.99);
        let dark = stats(SensorKind::Kinect, 2.0, 8).2;
        assert!(dark < 0.15, "{dark}");
    }

    #[test]
    fn stereo_error_grows_with_depth_squared_and_range_is_kept() {
        let (_, sd2, _) = stats(SensorKind::Stereo, 2.0, 100);
        let (_, sd8, f8) = stats(SensorKind::Stereo, 8.0, 100);
        assert!(sd2 > 0.0 && f8 > 0.9);
        // 16 times the error at 4 times the depth, roughly.
        let ratio = sd8 / sd2;
        assert!(ratio > 10.0 && ratio < 25.0, "{ratio}");
        assert_eq!(stats(SensorKind::Stereo, 16.0, 100).2, 0.0);
        assert_eq!(stats(SensorKind::Stereo, 0.25, 100).2, 0.0);
        // Colour does not matter to a stereo camera.
        assert!(stats(SensorKind::Stereo, 2.0, 5).2 > 0.9);
    }

    #[test]
    fn stereo_fattens_the_foreground_and_kinect_breaks_edges() {
        let (w, h) = (64, 8);
        let mut ideal = vec![6.0; w * h];
        for v in 0..h {
            for u in 20..40 {
                ideal[v * w + u] = 2.0;
            }
        }
        let ir = vec![150; w * h];
        let mut out = Vec::new();
        let mut m = SensorModel::new(SensorKind::Stereo);
        m.apply(&ideal, &ir, (w, h), 50.0, &mut Rng::new(1), &mut out);
        // Just right of the near block (radius 1 at this width), background pixels often read
        // near depths.
        let fat = (0..h)
            .filter(|v| (out[v * w + 40] - 2.0).abs() < 0.3)
            .count();
        assert!(fat >= 2, "{fat}");
        let mut k = SensorModel::new(SensorKind::Kinect);
        k.apply(&ideal, &ir, (w, h), 50.0, &mut Rng::new(1), &mut out);
        let broken = (0..h)
            .filter(|v| {
                let z = out[v * w + 19];
                z == 0.0 || (z - 6.0).abs() > 0.1
            })
            .count();
        assert!(broken >= 2, "{broken}");
    }
}
