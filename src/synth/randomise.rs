//! Domain randomisation for detector training data (`hdf3d synth --randomise`).
//!
//! A detector trained on one renderer's look learns that look; these perturbations are drawn
//! wide on purpose, so that what stays constant across images is the objects' shape, not our
//! palettes or our lights. Three stages:
//!
//! - **per scene** ([`Randomisation::apply_to_scene`]): a new key / fill / ambient light (any
//!   azimuth, 10-90 degrees high, dim to harsh) and a light colour (warm to cool); every object's
//!   and surface's colour changed (HSV jitter of the object's own colours, one new hue for the
//!   whole object, or a random colour per part); distractor clutter without ground truth (boxes,
//!   standing and lying cylinders, poles, leaning boards, box piles) placed on and above the
//!   floor in the camera's view along its path, some close enough to cut objects at the border;
//! - **per frame, the camera** ([`Randomisation::camera`]): height, pitch, roll and heading
//!   around the path's pose, and the horizontal field of view and principal point;
//! - **per frame, the image** ([`Randomisation::degrade`]): image-space textures per face (value
//!   noise, stripes, checks), exposure, gamma, light tint, vignetting, box or motion blur,
//!   Gaussian sensor noise, grey images, and JPEG compression at a random quality.
//!
//! Everything is drawn from its own seeded streams (scene: `[7, scene]`, frame: `[8, scene,
//! image]`), apart from the ones the plain generator uses, so a randomised set is a pure function
//! of its seed and a data set without randomisation is unchanged byte for byte. Ground truth
//! stays exact: masks come from the instance-id buffer of the perturbed render, before the image
//! is degraded, and distractors carry no id.

use super::frame::FrameGenerator;
use super::model::{Material, Part};
use super::render::{Lighting, Rigid};
use super::rng::Rng;
use super::scene::Scene;
use super::staging::look_from_rolled;
use crate::geometry::Intrinsics;

/// How widely to randomise. [`Randomisation::broad`] is what `--randomise` uses.
#[derive(Debug, Clone, PartialEq)]
pub struct Randomisation {
    /// Distractor objects per scene, inclusive range.
    pub distractors: (usize, usize),
    /// Camera height above the floor, metres, drawn for a share [`Self::camera_redraw`] of the
    /// frames (else the path's own).
    pub height_m: (f64, f64),
    /// Downward pitch, degrees (same share).
    pub pitch_deg: (f64, f64),
    /// Share of frames whose height and pitch are drawn anew.
    pub camera_redraw: f64,
    /// Heading offset from the path's, degrees (symmetric).
    pub yaw_jitter_deg: f64,
    /// Roll, degrees (symmetric).
    pub roll_deg: f64,
    /// Horizontal field of view, degrees.
    pub hfov_deg: (f64, f64),
    /// Gaussian noise standard deviation, 8-bit levels.
    pub noise_sigma: (f64, f64),
    /// JPEG quality range (1-100).
    pub jpeg_quality: (u8, u8),
}

impl Randomisation {
    /// The wide ranges used for training data.
    pub fn broad() -> Self {
        Self {
            distractors: (4, 24),
            height_m: (0.25, 2.8),
            pitch_deg: (-5.0, 35.0),
            camera_redraw: 0.6,
            yaw_jitter_deg: 30.0,
            roll_deg: 6.0,
            hfov_deg: (50.0, 105.0),
            noise_sigma: (0.0, 12.0),
            jpeg_quality: (25, 95),
        }
    }

    /// Per-scene randomisation: relights and recolours `scene`, and adds distractors.
    /// Returns the scene's light colour (per-channel gain), which [`Self::degrade`] applies.
    pub fn apply_to_scene(
        &self,
        scene: &mut Scene,
        seed: u64,
        scene_id: u64,
        images: usize,
    ) -> [f32; 3] {
        let mut rng = Rng::for_stream(seed, &[7, scene_id]);
        let light = random_light(&mut rng);
        // Distractors first, so that they are relit and coloured like everything else.
        let n = rng.int(
            self.distractors.0,
            self.distractors.1.max(self.distractors.0),
        );
        add_distractors(scene, &mut rng, n, images);
        // Per group: 0 = jitter, 1 = one new hue, 2 = random per part.
        let groups: Vec<(u8, Hsv)> = (0..scene.world.group_count())
            .map(|_| {
                let r = rng.f64();
                let mode = if r < 0.4 {
                    0
                } else if r < 0.8 {
                    1
                } else {
                    2
                };
                let t = Hsv {
                    h: if mode == 0 {
                        rng.range(-0.08, 0.08) as f32
                    } else {
                        rng.f64() as f32
                    },
                    s: rng.range(0.5, 1.5) as f32,
                    v: rng.range(0.55, 1.45) as f32,
                };
                (mode, t)
            })
            .collect();
        scene.world.relight(&light, |g, _id, _b, old| {
            let Some(&(mode, t)) = groups.get(g) else {
                return old;
            };
            let (h, s, v) = rgb_to_hsv(old);
            match mode {
                0 => hsv_to_rgb((h + t.h).rem_euclid(1.0), s * t.s, v * t.v),
                1 => hsv_to_rgb(t.h, (s * t.s).max(rng.range(0.0, 0.8) as f32), v * t.v),
                _ => hsv_to_rgb(
                    rng.f64() as f32,
                    rng.range(0.0, 1.0) as f32,
                    rng.range(0.05, 1.0) as f32,
                ),
            }
        });
        let warmth = rng.range(-1.0, 1.0) as f32;
        [
            1.0 + 0.22 * warmth + rng.range(-0.05, 0.05) as f32,
            1.0 + rng.range(-0.06, 0.06) as f32,
            1.0 - 0.22 * warmth + rng.range(-0.05, 0.05) as f32,
        ]
    }

    /// The camera of one frame: `base` (the path's pose) with its height, pitch, heading and
    /// roll perturbed, and intrinsics with a random field of view for a `width` x `height` image.
    pub fn camera(
        &self,
        base: &Rigid,
        width: usize,
        height: usize,
        rng: &mut Rng,
    ) -> (Rigid, Intrinsics) {
        // Camera centre and viewing direction in the world.
        let inv = base.inverse();
        let pos = inv.t;
        let fwd = base.r[2];
        let base_yaw = fwd[1].atan2(fwd[0]);
        let base_pitch = (-fwd[2]).clamp(-1.0, 1.0).asin();
        let redraw = rng.chance(self.camera_redraw);
        let z = if redraw {
            rng.range(self.height_m.0, self.height_m.1)
        } else {
            pos[2]
        };
        let pitch = if redraw {
            rng.range(self.pitch_deg.0, self.pitch_deg.1).to_radians()
        } else {
            base_pitch
        };
        let yaw = base_yaw
            + rng
                .range(-self.yaw_jitter_deg, self.yaw_jitter_deg)
                .to_radians();
        let roll = rng.range(-self.roll_deg, self.roll_deg).to_radians();
        let pose = look_from_rolled([pos[0], pos[1], z], yaw, pitch, roll);
        let hfov = rng.range(self.hfov_deg.0, self.hfov_deg.1).to_radians();
        let fx = 0.5 * width as f64 / (0.5 * hfov).tan();
        let intr = Intrinsics {
            fx,
            fy: fx * rng.range(0.97, 1.03),
            cx: (width as f64 - 1.0) / 2.0 + rng.range(-0.03, 0.03) * width as f64,
            cy: (height as f64 - 1.0) / 2.0 + rng.range(-0.03, 0.03) * height as f64,
        };
        (pose, intr)
    }

    /// Degrades the generator's last RGB image in place (textures, exposure, tint, vignetting,
    /// blur, noise), and returns it JPEG-compressed at a random quality. `gen.rgb` then holds the
    /// decoded JPEG, so a BOP writer stores what a JPEG camera would deliver.
    pub fn degrade(
        &self,
        gen: &mut FrameGenerator,
        tint: [f32; 3],
        rng: &mut Rng,
        scratch: &mut Vec<f32>,
    ) -> Result<Vec<u8>, image::ImageError> {
        let (w, h) = (gen.width(), gen.height());
        let tags = gen.renderer.face_tags();
        let rgb = &mut gen.rgb;
        let n = w * h;
        if rgb.len() != 3 * n || tags.len() != n {
            return Ok(Vec::new());
        }
        scratch.clear();
        scratch.extend(rgb.iter().map(|&c| f32::from(c)));
        // Textures: a pattern per (box, face) chosen from a hash of its tag.
        let tex_seed = rng.next_u64();
        let tex_share = rng.range(0.2, 0.8);
        for (i, &tag) in tags.iter().enumerate() {
            if tag == u32::MAX {
                continue;
            }
            let hsh = mix(u64::from(tag) ^ tex_seed);
            if (hsh & 0xffff) as f64 / 65536.0 > tex_share {
                continue;
            }
            let (u, v) = ((i % w) as f32, (i / w) as f32);
            let amp = 0.1 + 0.35 * ((hsh >> 16) & 0xff) as f32 / 255.0;
            let period = 2.0 + 30.0 * ((hsh >> 24) & 0xff) as f32 / 255.0;
            let f = match (hsh >> 32) % 3 {
                0 => {
                    let (cu, cv) = ((u / period) as i64, (v / period) as i64);
                    let cell = mix(hsh ^ (cu as u64).wrapping_mul(0x9E37) ^ ((cv as u64) << 32));
                    (cell & 0xff) as f32 / 255.0 - 0.5
                }
                1 => {
                    let a = ((hsh >> 40) & 0xff) as f32 / 255.0 * std::f32::consts::PI;
                    (std::f32::consts::TAU * (u * a.cos() + v * a.sin()) / period).sin() * 0.5
                }
                _ => {
                    let c = ((u / period) as i64 + (v / period) as i64) & 1;
                    c as f32 - 0.5
                }
            };
            let k = 1.0 + amp * f;
            for c in &mut scratch[3 * i..3 * i + 3] {
                *c *= k;
            }
        }
        // Exposure, tint, gamma, vignetting, grey.
        let gain = rng.range(0.7, 1.8) as f32;
        let gamma = rng.range(0.6, 1.25) as f32;
        let vignette = rng.range(0.0, 0.5) as f32;
        let grey = rng.chance(0.07);
        let (cx, cy) = (0.5 * w as f32, 0.5 * h as f32);
        let r2max = cx * cx + cy * cy;
        for (i, px) in scratch.chunks_exact_mut(3).enumerate() {
            let (u, v) = ((i % w) as f32 - cx, (i / w) as f32 - cy);
            let fall = 1.0 - vignette * (u * u + v * v) / r2max;
            for (c, t) in px.iter_mut().zip(tint) {
                let lin = (*c / 255.0 * gain * t * fall).clamp(0.0, 1.0);
                *c = 255.0 * lin.powf(gamma);
            }
            if grey {
                let y = 0.299 * px[0] + 0.587 * px[1] + 0.114 * px[2];
                px.fill(y);
            }
        }
        // Blur.
        let r = rng.f64();
        if r < 0.3 {
            box_blur(scratch, w, h, rng.int(1, 2), true, true);
        } else if r < 0.45 {
            let horizontal = rng.chance(0.7);
            box_blur(scratch, w, h, rng.int(2, 5), horizontal, !horizontal);
        }
        // Noise.
        let sigma = rng.range(self.noise_sigma.0, self.noise_sigma.1) as f32;
        for (o, &c) in rgb.iter_mut().zip(scratch.iter()) {
            let noisy = if sigma > 0.0 {
                c + sigma * rng.normal() as f32
            } else {
                c
            };
            *o = noisy.round().clamp(0.0, 255.0) as u8;
        }
        // JPEG.
        let q = rng.int(
            usize::from(self.jpeg_quality.0.clamp(1, 100)),
            usize::from(self.jpeg_quality.1.clamp(1, 100)),
        ) as u8;
        let mut jpeg = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, q).encode(
            rgb,
            w as u32,
            h as u32,
            image::ExtendedColorType::Rgb8,
        )?;
        let decoded = image::load_from_memory_with_format(&jpeg, image::ImageFormat::Jpeg)?;
        let decoded = decoded.to_rgb8();
        if decoded.len() == rgb.len() {
            rgb.copy_from_slice(decoded.as_raw());
        }
        Ok(jpeg)
    }
}

/// A hue shift (or hue), saturation and value scale.
#[derive(Debug, Clone, Copy)]
struct Hsv {
    h: f32,
    s: f32,
    v: f32,
}

/// SplitMix64's finaliser: a well-mixed hash of `x`.
fn mix(mut x: u64) -> u64 {
    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^ (x >> 31)
}

fn random_light(rng: &mut Rng) -> Lighting {
    let elevation = rng.range(10.0, 90.0).to_radians();
    let azimuth = rng.range(0.0, 360.0).to_radians();
    let key_dir = [
        elevation.cos() * azimuth.cos(),
        elevation.cos() * azimuth.sin(),
        elevation.sin(),
    ];
    let fill_z = rng.range(-0.2, 0.8);
    let norm = key_dir[0].hypot(key_dir[1]).hypot(fill_z).max(1e-9);
    Lighting {
        key_dir,
        key: rng.range(0.15, 1.0),
        fill_dir: [-key_dir[0] / norm, -key_dir[1] / norm, fill_z / norm],
        fill: rng.range(0.0, 0.4),
        ambient: rng.range(0.05, 0.5),
    }
}

fn random_material(rng: &mut Rng) -> Material {
    let [r, g, b] = hsv_to_rgb(
        rng.f64() as f32,
        rng.range(0.0, 1.0) as f32,
        rng.range(0.05, 1.0) as f32,
    );
    Material::new(r, g, b)
}

/// Distractor clutter: `n` objects without ground truth in the camera's view along the path.
fn add_distractors(scene: &mut Scene, rng: &mut Rng, n: usize, images: usize) {
    let count = images.max(1);
    // Camera centres along the path, for placing in view and keeping the path clear.
    let poses: Vec<Rigid> = (0..count.min(64))
        .map(|k| {
            let idx = if count <= 64 { k } else { k * count / 64 };
            scene.path.world_to_camera(idx, count)
        })
        .collect();
    let centres: Vec<[f64; 3]> = poses.iter().map(|p| p.inverse().t).collect();
    let light = random_light(rng);
    for _ in 0..n {
        for _try in 0..12 {
            let Some(cam) = poses.get(rng.int(0, poses.len().saturating_sub(1))) else {
                return;
            };
            let centre = cam.inverse().t;
            let fwd = cam.r[2];
            let heading = fwd[1].atan2(fwd[0]) + rng.range(-0.7, 0.7);
            let dist = if rng.chance(0.2) {
                rng.range(0.8, 2.0)
            } else {
                rng.range(2.0, 12.0)
            };
            let x = centre[0] + dist * heading.cos();
            let y = centre[1] + dist * heading.sin();
            let (parts, radius) = distractor_parts(rng);
            let clear = centres
                .iter()
                .all(|c| (c[0] - x).hypot(c[1] - y) > radius + 0.5);
            if !clear {
                continue;
            }
            let lift = if rng.chance(0.1) {
                rng.range(0.5, 2.5)
            } else {
                0.0
            };
            let pose = Rigid::yaw_translation(rng.range(0.0, std::f64::consts::TAU), [x, y, lift]);
            scene.world.add_object(&parts, &pose, 0, &light);
            break;
        }
    }
}

/// One distractor's parts in its own frame (standing on Z = 0) and its footprint radius.
fn distractor_parts(rng: &mut Rng) -> (Vec<Part>, f64) {
    let m = random_material(rng);
    match rng.int(0, 5) {
        0 => {
            let s = [
                rng.range(0.1, 1.6),
                rng.range(0.1, 1.6),
                rng.range(0.1, 1.8),
            ];
            (
                vec![Part::cuboid(
                    [-s[0] / 2.0, -s[1] / 2.0, 0.0],
                    [s[0] / 2.0, s[1] / 2.0, s[2]],
                    m,
                )],
                0.5 * s[0].hypot(s[1]),
            )
        }
        1 => {
            // Standing cylinder (barrel, bin, column): three squares rotated by 30 degrees.
            let r = rng.range(0.1, 0.6);
            let hgt = rng.range(0.3, 1.8);
            let parts = (0..3)
                .map(|k| {
                    Part::yawed(
                        [0.0, 0.0, hgt / 2.0],
                        [2.0 * r, 2.0 * r, hgt],
                        f64::from(k) * std::f64::consts::FRAC_PI_6,
                        m,
                    )
                })
                .collect();
            (parts, r)
        }
        2 => {
            // Lying cylinder (pipe, roll, drum on its side) along X.
            let r = rng.range(0.08, 0.5);
            let len = rng.range(0.5, 2.5);
            let parts = (0..3)
                .map(|k| {
                    let a = f64::from(k) * std::f64::consts::FRAC_PI_6;
                    let (s, c) = a.sin_cos();
                    Part {
                        center: [0.0, 0.0, r],
                        axes: [[1.0, 0.0, 0.0], [0.0, c, s], [0.0, -s, c]],
                        half: [len / 2.0, r, r],
                        material: m,
                    }
                })
                .collect();
            (parts, 0.5 * len.hypot(2.0 * r))
        }
        3 => {
            // A pole or post.
            let r = rng.range(0.03, 0.1);
            let hgt = rng.range(1.0, 3.0);
            (
                vec![Part::cuboid([-r, -r, 0.0], [r, r, hgt], m)],
                r * std::f64::consts::SQRT_2,
            )
        }
        4 => {
            // A board leaning at 60-85 degrees.
            let (wd, ht, th) = (rng.range(0.4, 1.5), rng.range(0.6, 2.2), 0.03);
            let a = rng.range(60.0, 85.0).to_radians();
            let (s, c) = a.sin_cos();
            let part = Part {
                center: [0.5 * ht * c, 0.0, 0.5 * ht * s],
                axes: [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]],
                half: [ht / 2.0, wd / 2.0, th / 2.0],
                material: m,
            };
            (vec![part], 0.5 * wd.hypot(ht))
        }
        _ => {
            // A pile of 2-5 boxes, each its own colour.
            let k = rng.int(2, 5);
            let mut z = 0.0;
            let mut parts = Vec::with_capacity(k);
            let mut radius: f64 = 0.0;
            for _ in 0..k {
                let s = [
                    rng.range(0.2, 0.8),
                    rng.range(0.2, 0.8),
                    rng.range(0.15, 0.5),
                ];
                let off = [rng.range(-0.15, 0.15), rng.range(-0.15, 0.15)];
                parts.push(Part::yawed(
                    [off[0], off[1], z + s[2] / 2.0],
                    s,
                    rng.range(-0.4, 0.4),
                    random_material(rng),
                ));
                radius = radius.max(0.5 * s[0].hypot(s[1]) + off[0].hypot(off[1]));
                z += s[2];
            }
            (parts, radius)
        }
    }
}

/// Separable box blur of an interleaved RGB `f32` image, `radius` pixels, along the chosen axes.
fn box_blur(img: &mut [f32], w: usize, h: usize, radius: usize, along_x: bool, along_y: bool) {
    if radius == 0 || img.len() != 3 * w * h {
        return;
    }
    let mut line: Vec<f32> = Vec::new();
    let mut pass = |len: usize, lines: usize, at: &dyn Fn(usize, usize) -> usize| {
        for l in 0..lines {
            line.clear();
            line.extend((0..len).flat_map(|k| {
                let i = at(l, k);
                [img[3 * i], img[3 * i + 1], img[3 * i + 2]]
            }));
            for k in 0..len {
                let lo = k.saturating_sub(radius);
                let hi = (k + radius).min(len - 1);
                let inv = 1.0 / (hi - lo + 1) as f32;
                let i = at(l, k);
                for c in 0..3 {
                    let s: f32 = (lo..=hi).map(|j| line[3 * j + c]).sum();
                    img[3 * i + c] = s * inv;
                }
            }
        }
    };
    if along_x {
        pass(w, h, &|row, k| row * w + k);
    }
    if along_y {
        pass(h, w, &|col, k| k * w + col);
    }
}

fn rgb_to_hsv([r, g, b]: [f32; 3]) -> (f32, f32, f32) {
    let max = r.max(g).max(b);
    let min = r.min(g).min(b);
    let d = max - min;
    let h = if d <= 0.0 {
        0.0
    } else if max == r {
        ((g - b) / d).rem_euclid(6.0) / 6.0
    } else if max == g {
        ((b - r) / d + 2.0) / 6.0
    } else {
        ((r - g) / d + 4.0) / 6.0
    };
    let s = if max > 0.0 { d / max } else { 0.0 };
    (h, s, max)
}

fn hsv_to_rgb(h: f32, s: f32, v: f32) -> [f32; 3] {
    let (s, v) = (s.clamp(0.0, 1.0), v.clamp(0.0, 1.0));
    let h6 = h.rem_euclid(1.0) * 6.0;
    let c = v * s;
    let x = c * (1.0 - ((h6 % 2.0) - 1.0).abs());
    let (r, g, b) = match h6 as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = v - c;
    [r + m, g + m, b + m]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hsv_round_trips() {
        for rgb in [
            [0.2f32, 0.5, 0.9],
            [1.0, 0.0, 0.0],
            [0.3, 0.3, 0.3],
            [0.05, 0.9, 0.4],
        ] {
            let (h, s, v) = rgb_to_hsv(rgb);
            let back = hsv_to_rgb(h, s, v);
            for (a, b) in rgb.iter().zip(back) {
                assert!((a - b).abs() < 1e-5, "{rgb:?} -> {back:?}");
            }
        }
    }

    #[test]
    fn box_blur_keeps_a_constant_image_and_spreads_a_spike() {
        let (w, h) = (5, 4);
        let mut flat = vec![100.0f32; 3 * w * h];
        box_blur(&mut flat, w, h, 2, true, true);
        assert!(flat.iter().all(|&c| (c - 100.0).abs() < 1e-3));
        let mut spike = vec![0.0f32; 3 * w * h];
        let centre = w + 2;
        spike[3 * centre] = 90.0;
        box_blur(&mut spike, w, h, 1, true, false);
        // Along the row only: the neighbours get a third, the next row nothing.
        assert!((spike[3 * (centre - 1)] - 30.0).abs() < 1e-3);
        assert!((spike[3 * (centre + 1)] - 30.0).abs() < 1e-3);
        assert_eq!(spike[3 * (centre + w)], 0.0);
    }

    #[test]
    fn camera_keeps_position_on_the_floor_plan_and_draws_within_ranges() {
        let r = Randomisation::broad();
        let base = super::super::scene::look_from([3.0, -1.0, 1.2], 0.4, 0.1);
        let mut rng = Rng::new(5);
        for _ in 0..50 {
            let (pose, intr) = r.camera(&base, 640, 480, &mut rng);
            let c = pose.inverse().t;
            assert!((c[0] - 3.0).abs() < 1e-9 && (c[1] + 1.0).abs() < 1e-9);
            assert!(c[2] >= r.height_m.0 - 1e-9 && c[2] <= r.height_m.1.max(1.2) + 1e-9);
            let hfov = 2.0 * (320.0 / intr.fx).atan().to_degrees();
            assert!(hfov >= r.hfov_deg.0 - 1e-6 && hfov <= r.hfov_deg.1 + 1e-6);
        }
    }
}
