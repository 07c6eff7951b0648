//! Fixtures are made here: depth images ray-cast in code from a camera at a known height and
//! pitch over a floor (and a box / a wall), so the true plane and each pixel's label are known.

use super::*;
use crate::hdf::{HdfDecision, HdfFilter, HdfParams};
use crate::image::PixelBox;
use crate::image::Roi;

const K: Intrinsics = Intrinsics {
    fx: 100.0,
    fy: 100.0,
    cx: 79.5,
    cy: 59.5,
};
const W: usize = 160;
const H: usize = 120;

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

/// World up and world forward (horizontal, along the optical axis) in the camera frame of a
/// camera pitched down by `pitch`.
fn up_forward(pitch: f64) -> ([f64; 3], [f64; 3]) {
    (
        [0.0, -pitch.cos(), -pitch.sin()],
        [0.0, -pitch.sin(), pitch.cos()],
    )
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// World-to-camera of a camera at world `(0, 0, height)` heading +X (world Y left, Z up),
/// pitched down by `pitch`: rows are the camera axes in world coordinates.
fn w2c(height: f64, pitch: f64) -> ([f64; 9], [f64; 3]) {
    let (s, c) = pitch.sin_cos();
    let x = [0.0, -1.0, 0.0];
    let y = [-s, 0.0, -c];
    let z = [c, 0.0, -s];
    let r = [x[0], x[1], x[2], y[0], y[1], y[2], z[0], z[1], z[2]];
    let centre = [0.0, 0.0, height];
    let t = [-dot(x, centre), -dot(y, centre), -dot(z, centre)];
    (r, t)
}

#[test]
fn plane_from_extrinsics_matches_height_and_pitch() {
    for (height, pitch_deg) in [(1.2, 0.0), (0.8, 15.0), (2.5, 40.0)] {
        let pitch = f64::to_radians(pitch_deg);
        let (r, t) = w2c(height, pitch);
        let a = FloorPlane::from_world_to_camera(&r, &t).unwrap();
        let b = FloorPlane::from_height_pitch(height, pitch).unwrap();
        for i in 0..3 {
            assert!(close(a.normal[i], b.normal[i], 1e-12), "{a:?} {b:?}");
        }
        assert!(close(a.offset_m, height, 1e-12), "{a:?}");
        assert!(close(b.offset_m, height, 1e-12), "{b:?}");
        // World points at heights 0 and 0.5 m, transformed to the camera frame.
        for (pw, want) in [([3.0, 1.0, 0.0], 0.0), ([2.0, -0.7, 0.5], 0.5)] {
            let pc = [
                dot([r[0], r[1], r[2]], pw) + t[0],
                dot([r[3], r[4], r[5]], pw) + t[1],
                dot([r[6], r[7], r[8]], pw) + t[2],
            ];
            assert!(close(a.signed_distance_m(pc), want, 1e-12));
        }
    }
    assert!(FloorPlane::from_world_to_camera(&[0.0; 9], &[0.0; 3]).is_err());
    assert!(FloorPlane::from_height_pitch(f64::NAN, 0.0).is_err());
}

#[derive(Clone, Copy, PartialEq, Debug)]
enum Label {
    None,
    Floor,
    /// A box pixel and its height above the floor.
    Box(f64),
}

/// A camera 0.8 m high pitched 15 degrees down; a box 0.4 m high spanning the image width, its
/// front face 1.2 m ahead; the floor in front of it; nothing else in range (depth 0).
fn floor_and_box() -> (DepthImage, Vec<Label>, FloorPlane) {
    let (height, pitch) = (0.8, 15f64.to_radians());
    let (up, fwd) = up_forward(pitch);
    let mut depth = vec![0.0f32; W * H];
    let mut labels = vec![Label::None; W * H];
    for v in 0..H {
        for u in 0..W {
            let ray = K.back_project(u as f64, v as f64, 1.0);
            let z_face = 1.2 / dot(fwd, ray);
            let h_face = z_face * dot(up, ray) + height;
            let i = v * W + u;
            if z_face > 0.0 && (0.0..=0.4).contains(&h_face) {
                depth[i] = z_face as f32;
                labels[i] = Label::Box(h_face);
            } else if dot(up, ray) < 0.0 {
                let z = -height / dot(up, ray);
                if z < 1.45 {
                    depth[i] = z as f32;
                    labels[i] = Label::Floor;
                }
            }
        }
    }
    let plane = FloorPlane::from_height_pitch(height, pitch).unwrap();
    (DepthImage::from_metres(W, H, depth).unwrap(), labels, plane)
}

#[test]
fn floor_removal_keeps_the_box_and_drops_the_floor() {
    let (depth, labels, plane) = floor_and_box();
    let floor_px = labels.iter().filter(|l| **l == Label::Floor).count();
    let box_px = labels.iter().filter(|l| matches!(l, Label::Box(_))).count();
    assert!(floor_px > 1000 && box_px > 1000, "{floor_px} {box_px}");

    let margin = 0.03;
    let mut floor_mask = Vec::new();
    let n = write_floor_mask(&depth, &K, &plane, margin, &mut floor_mask);
    let low_box = labels
        .iter()
        .filter(|l| matches!(l, Label::Box(h) if *h <= margin))
        .count();
    assert_eq!(n, floor_px + low_box);

    let bbox = PixelBox {
        x1: 0,
        y1: 0,
        x2: W - 1,
        y2: H - 1,
    };
    let params = HdfParams::default();
    let mut filter = HdfFilter::new();
    let kept = |roi: &Roi<'_>, d: &HdfDecision| -> Vec<bool> {
        (0..W * H)
            .map(|i| roi.mask.is_none_or(|m| m[i] != 0) && d.keeps(depth.metres_at_index(i)))
            .collect()
    };
    // Paper mode: everything nearer than 1.5 m is one bin, so every valid pixel is kept,
    // the floor included.
    let roi = Roi::boxed(bbox);
    let d = filter.run(&depth, &roi, &params);
    assert!(matches!(d, HdfDecision::KeepAll { .. }), "{d:?}");
    for (i, (l, k)) in labels.iter().zip(kept(&roi, &d)).enumerate() {
        assert_eq!(k, *l != Label::None, "pixel {i}");
    }
    // Floor left out of the region (the box is the whole image): exactly the box pixels above
    // the margin.
    let region: Vec<u8> = floor_mask
        .iter()
        .map(|&f| if f == 0 { 255 } else { 0 })
        .collect();
    let roi = Roi::masked(bbox, &region);
    let d = filter.run(&depth, &roi, &params);
    assert_eq!(d.valid(), box_px - low_box);
    for (i, (l, k)) in labels.iter().zip(kept(&roi, &d)).enumerate() {
        let want = matches!(l, Label::Box(h) if *h > margin);
        assert_eq!(k, want, "pixel {i} {l:?}");
    }
}

/// A camera `height` m high pitched `pitch` down over a floor with uniform noise of +-`noise`
/// m along the ray, a wall `wall_m` ahead and a box in the middle.
fn noisy_scene(height: f64, pitch: f64, noise: f64, wall_m: f64, seed: u64) -> DepthImage {
    let (up, fwd) = up_forward(pitch);
    let mut rng = SplitMix64(seed);
    let mut depth = vec![0.0f32; W * H];
    for v in 0..H {
        for u in 0..W {
            let ray = K.back_project(u as f64, v as f64, 1.0);
            let z_wall = wall_m / dot(fwd, ray);
            let z_floor = if dot(up, ray) < 0.0 {
                -height / dot(up, ray)
            } else {
                f64::INFINITY
            };
            let mut z = z_wall.min(z_floor);
            if (60..100).contains(&u) && (50..80).contains(&v) {
                z = z.min(2.0); // a box
            }
            let jitter = (rng.next() as f64 / u64::MAX as f64 * 2.0 - 1.0) * noise;
            depth[v * W + u] = (z * (1.0 + jitter / z)) as f32;
        }
    }
    DepthImage::from_metres(W, H, depth).unwrap()
}

#[test]
fn ransac_finds_a_noisy_floor() {
    let params = RansacParams::default();
    let mut fitter = FloorFitter::new();
    for (height, pitch_deg, wall) in [(1.0, 20.0, 6.0), (1.5, 35.0, 8.0), (0.6, 10.0, 3.0)] {
        let pitch = f64::to_radians(pitch_deg);
        let depth = noisy_scene(height, pitch, 0.01, wall, 11);
        let truth = FloorPlane::from_height_pitch(height, pitch).unwrap();
        let got = fitter.fit(&depth, &K, &params).unwrap();
        let angle = dot(got.normal, truth.normal).clamp(-1.0, 1.0).acos();
        assert!(angle.to_degrees() < 1.0, "{got:?} vs {truth:?}");
        assert!(
            close(got.offset_m, truth.offset_m, 0.02),
            "{got:?} vs {truth:?}"
        );
        // Deterministic: the same frame and seed give the same plane.
        assert_eq!(fitter.fit(&depth, &K, &params), Some(got));
    }
}

#[test]
fn ransac_refuses_frames_without_a_floor() {
    // A camera looking at a wall 2 m ahead, tilted up: no plane below the camera.
    let mut fitter = FloorFitter::new();
    let depth = DepthImage::metres_from_fn(W, H, |_, _| 2.0);
    assert_eq!(fitter.fit(&depth, &K, &RansacParams::default()), None);
    // A wall at 6 m and a box at 2 m in front of it: the planes through the depth edge do not
    // count as a floor.
    let depth = DepthImage::metres_from_fn(W, H, |u, v| {
        let box_px = (40..120).contains(&u) && (30..90).contains(&v);
        if box_px {
            2.0
        } else {
            6.0
        }
    });
    assert_eq!(fitter.fit(&depth, &K, &RansacParams::default()), None);
    let empty = DepthImage::from_raw_u16(W, H, vec![0; W * H], 1.0).unwrap();
    assert_eq!(fitter.fit(&empty, &K, &RansacParams::default()), None);
}
