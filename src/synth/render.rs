//! The CPU renderer: boxes rasterised face by face with a z-buffer.
//!
//! Every primitive is an oriented box. Per frame a box's centre and half-axes are moved into the
//! camera frame; each face that looks at the camera is clipped against the near plane, projected
//! and scan-converted as a convex polygon. A pixel belongs to a polygon when its centre (integer
//! pixel coordinates, OpenCV convention) lies inside, with a half-open rule on shared edges, so
//! neighbouring faces neither overlap nor leave gaps. Depth is exact planar Z: on a plane, `1/Z`
//! is affine in the pixel coordinates, so the renderer interpolates it without error beyond
//! rounding.
//!
//! Per pixel it keeps the nearest face (box and face index), from which the depth, the instance
//! id, the shaded colour and the surface reflectivity follow. Objects are culled against the view
//! frustum by their bounds before their boxes are touched. All buffers live in [`Renderer`] and
//! are reused from frame to frame.

use super::model::Part;
use crate::geometry::Intrinsics;

/// Near clipping plane, metres.
pub const NEAR_M: f64 = 0.05;

/// Where the world's light comes from, for the shading baked into each box face.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lighting {
    /// Unit direction towards the key light (world frame).
    pub key_dir: [f64; 3],
    pub key: f64,
    /// Unit direction towards the fill light.
    pub fill_dir: [f64; 3],
    pub fill: f64,
    pub ambient: f64,
}

impl Lighting {
    fn shade(&self, rgb: [f32; 3], n: [f64; 3]) -> [u8; 3] {
        let k = self.ambient
            + self.key * dot(n, self.key_dir).max(0.0)
            + self.fill * dot(n, self.fill_dir).max(0.0);
        rgb.map(|c| (f64::from(c) * k * 255.0).round().clamp(0.0, 255.0) as u8)
    }
}

/// One box in the world frame, ready to render.
#[derive(Debug, Clone, Copy)]
pub struct WorldBox {
    center: [f64; 3],
    /// Half-extent-scaled axes: the box is `center + sum(s_i * axes[i])`, `s_i` in `[-1, 1]`.
    axes: [[f64; 3]; 3],
    /// Shaded colour per face `2 * axis + (positive side)`.
    shade: [[u8; 3]; 6],
    /// Near-infrared reflectivity, 0-255.
    ir: u8,
    /// The diffuse albedo the shades were computed from (for [`World::relight`]).
    albedo: [f32; 3],
    /// Instance id: 0 for anything without ground truth, else ground-truth index + 1.
    id: u16,
}

/// A run of boxes culled together (one object), with its world bounds.
#[derive(Debug, Clone, Copy)]
pub struct Group {
    start: usize,
    end: usize,
    lo: [f64; 3],
    hi: [f64; 3],
}

/// Everything there is to render: boxes in culling groups.
#[derive(Debug, Clone, Default)]
pub struct World {
    boxes: Vec<WorldBox>,
    groups: Vec<Group>,
}

/// A rigid transform `p_out = r * p_in + t` (rows of `r`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rigid {
    pub r: [[f64; 3]; 3],
    pub t: [f64; 3],
}

impl Rigid {
    pub const IDENTITY: Rigid = Rigid {
        r: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        t: [0.0; 3],
    };

    /// A rotation by `yaw` about Z followed by a translation.
    pub fn yaw_translation(yaw: f64, t: [f64; 3]) -> Self {
        let (s, c) = yaw.sin_cos();
        Self {
            r: [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]],
            t,
        }
    }

    #[inline]
    pub fn rotate(&self, v: [f64; 3]) -> [f64; 3] {
        [dot(self.r[0], v), dot(self.r[1], v), dot(self.r[2], v)]
    }

    #[inline]
    pub fn apply(&self, p: [f64; 3]) -> [f64; 3] {
        let q = self.rotate(p);
        [q[0] + self.t[0], q[1] + self.t[1], q[2] + self.t[2]]
    }

    /// `self * other`: first `other`, then `self`.
    pub fn compose(&self, other: &Rigid) -> Rigid {
        let mut r = [[0.0; 3]; 3];
        for (i, row) in r.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v = (0..3).map(|k| self.r[i][k] * other.r[k][j]).sum();
            }
        }
        Rigid {
            r,
            t: self.apply(other.t),
        }
    }

    /// The inverse transform.
    pub fn inverse(&self) -> Rigid {
        let mut r = [[0.0; 3]; 3];
        for (i, row) in r.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v = self.r[j][i];
            }
        }
        let t = Rigid { r, t: [0.0; 3] }.rotate(self.t);
        Rigid {
            r,
            t: t.map(|v| -v),
        }
    }
}

#[inline]
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline]
fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

#[inline]
fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline]
fn scale(a: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}

impl World {
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds an object: `parts` (model frame) placed by `model_to_world`, with instance `id`
    /// (0 = no ground truth). Returns the group index.
    pub fn add_object(
        &mut self,
        parts: &[Part],
        model_to_world: &Rigid,
        id: u16,
        light: &Lighting,
    ) -> usize {
        let start = self.boxes.len();
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in parts {
            let center = model_to_world.apply(p.center);
            let mut axes = [[0.0; 3]; 3];
            let mut shade = [[0u8; 3]; 6];
            for i in 0..3 {
                let unit = model_to_world.rotate(p.axes[i]);
                axes[i] = scale(unit, p.half[i]);
                shade[2 * i] = light.shade(p.material.rgb, scale(unit, -1.0));
                shade[2 * i + 1] = light.shade(p.material.rgb, unit);
            }
            for k in 0..8 {
                let mut c = center;
                for (i, a) in axes.iter().enumerate() {
                    let s = if k & (1 << i) == 0 { -1.0 } else { 1.0 };
                    c = add(c, scale(*a, s));
                }
                for i in 0..3 {
                    lo[i] = lo[i].min(c[i]);
                    hi[i] = hi[i].max(c[i]);
                }
            }
            self.boxes.push(WorldBox {
                center,
                axes,
                shade,
                ir: (p.material.luminance() * 255.0).round().clamp(0.0, 255.0) as u8,
                albedo: p.material.rgb,
                id,
            });
        }
        self.groups.push(Group {
            start,
            end: self.boxes.len(),
            lo,
            hi,
        });
        self.groups.len() - 1
    }

    /// Number of boxes.
    pub fn box_count(&self) -> usize {
        self.boxes.len()
    }

    /// Number of groups (objects, ground truth or not).
    pub fn group_count(&self) -> usize {
        self.groups.len()
    }

    /// Recomputes every box's albedo, shades and reflectivity under `light`: `albedo(group,
    /// instance id, box index, old albedo)` gives each box's new colour (components clamped to
    /// `[0, 1]`). Geometry and instance ids are untouched.
    pub fn relight(
        &mut self,
        light: &Lighting,
        mut albedo: impl FnMut(usize, u16, usize, [f32; 3]) -> [f32; 3],
    ) {
        for (gi, g) in self.groups.iter().enumerate() {
            for bi in g.start..g.end {
                let Some(b) = self.boxes.get_mut(bi) else {
                    continue;
                };
                let rgb = albedo(gi, b.id, bi, b.albedo).map(|c| {
                    if c.is_finite() {
                        c.clamp(0.0, 1.0)
                    } else {
                        0.0
                    }
                });
                b.albedo = rgb;
                for i in 0..3 {
                    let len = dot(b.axes[i], b.axes[i]).sqrt();
                    let unit = if len > 0.0 {
                        scale(b.axes[i], 1.0 / len)
                    } else {
                        b.axes[i]
                    };
                    b.shade[2 * i] = light.shade(rgb, scale(unit, -1.0));
                    b.shade[2 * i + 1] = light.shade(rgb, unit);
                }
                let lum = super::model::Material { rgb }.luminance();
                b.ir = (lum * 255.0).round().clamp(0.0, 255.0) as u8;
            }
        }
    }

    /// The nearest surface along a world ray `origin + t * dir` with `t > t_min`: `(t, instance
    /// id)`. A plain ray caster (slab tests against every box), independent of the rasteriser;
    /// tests check the renderer against it.
    pub fn raycast(&self, origin: [f64; 3], dir: [f64; 3], t_min: f64) -> Option<(f64, u16)> {
        let mut best: Option<(f64, u16)> = None;
        for g in &self.groups {
            let far = best.map_or(f64::INFINITY, |b| b.0);
            let aabb_axes = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
            let c = scale(add(g.lo, g.hi), 0.5);
            let half = scale(sub(g.hi, g.lo), 0.5);
            if slab(origin, dir, c, &aabb_axes, half, t_min, far).is_none() {
                continue;
            }
            for b in &self.boxes[g.start..g.end] {
                let mut units = [[0.0; 3]; 3];
                let mut half = [0.0; 3];
                for i in 0..3 {
                    half[i] = dot(b.axes[i], b.axes[i]).sqrt();
                    units[i] = if half[i] > 0.0 {
                        scale(b.axes[i], 1.0 / half[i])
                    } else {
                        b.axes[i]
                    };
                }
                let far = best.map_or(f64::INFINITY, |b| b.0);
                if let Some(t) = slab(origin, dir, b.center, &units, half, t_min, far) {
                    best = Some((t, b.id));
                }
            }
        }
        best
    }

    /// A group's world bounds.
    pub fn group_bounds(&self, group: usize) -> Option<([f64; 3], [f64; 3])> {
        self.groups.get(group).map(|g| (g.lo, g.hi))
    }

    /// Moves group `group` by `d` (world frame, metres): a translation, so the baked shading
    /// stays right. An unknown group is left alone.
    pub fn translate_group(&mut self, group: usize, d: [f64; 3]) {
        let Some(g) = self.groups.get_mut(group) else {
            return;
        };
        g.lo = add(g.lo, d);
        g.hi = add(g.hi, d);
        if let Some(boxes) = self.boxes.get_mut(g.start..g.end) {
            for b in boxes {
                b.center = add(b.center, d);
            }
        }
    }

    /// The world bounds of every box that reaches into heights `[z_lo, z_hi]` (what stands in
    /// the way of something driving on the floor).
    pub fn box_bounds_between(&self, z_lo: f64, z_hi: f64) -> Vec<([f64; 3], [f64; 3])> {
        self.boxes
            .iter()
            .filter_map(|b| {
                let reach: [f64; 3] =
                    std::array::from_fn(|i| (0..3).map(|k| b.axes[k][i].abs()).sum());
                let lo = sub(b.center, reach);
                let hi = add(b.center, reach);
                (hi[2] >= z_lo && lo[2] <= z_hi).then_some((lo, hi))
            })
            .collect()
    }
}

/// The view frustum of a camera in its own frame: inward plane normals through the origin
/// (left, right, top, bottom) for the image, widened by a pixel.
struct Frustum {
    planes: [[f64; 3]; 4],
}

impl Frustum {
    fn new(intr: &Intrinsics, width: usize, height: usize) -> Self {
        let (w, h) = (width as f64, height as f64);
        // Image-border rays at u = -1 and u = w, v = -1 and v = h.
        let xl = (-1.0 - intr.cx) / intr.fx;
        let xr = (w - intr.cx) / intr.fx;
        let yt = (-1.0 - intr.cy) / intr.fy;
        let yb = (h - intr.cy) / intr.fy;
        Self {
            planes: [
                [1.0, 0.0, -xl],
                [-1.0, 0.0, xr],
                [0.0, 1.0, -yt],
                [0.0, -1.0, yb],
            ],
        }
    }

    /// Whether a set of camera-frame points lies entirely outside one plane (or the near plane).
    fn culls(&self, pts: &[[f64; 3]]) -> bool {
        if pts.iter().all(|p| p[2] < NEAR_M) {
            return true;
        }
        self.planes
            .iter()
            .any(|n| pts.iter().all(|p| dot(*n, *p) < 0.0))
    }
}

/// What [`Renderer::coverage`] finds for one object rendered alone.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Coverage {
    /// Pixels of the image the object covers (its silhouette, ignoring every other object).
    pub px_all: usize,
    /// Of those, the pixels where `valid` holds.
    pub px_valid: usize,
    /// Inclusive pixel bounds `[x1, y1, x2, y2]` of the silhouette, not clipped to the image;
    /// `None` when no part of the object is in front of the camera.
    pub bbox: Option<[i64; 4]>,
}

/// The renderer and its per-frame buffers.
#[derive(Debug, Clone)]
pub struct Renderer {
    pub width: usize,
    pub height: usize,
    pub intrinsics: Intrinsics,
    /// Nearest `1/Z` per pixel (0 = nothing).
    inv_z: Vec<f32>,
    /// Nearest face per pixel: `box index * 8 + face`, `u32::MAX` = nothing.
    face: Vec<u32>,
    stamp: Vec<u32>,
    stamp_gen: u32,
    cam_boxes: Vec<([f64; 3], [[f64; 3]; 3])>,
}

/// A face ready to scan: its polygon in pixels and the plane of `1/Z`.
struct ScreenFace {
    n: usize,
    uv: [[f64; 2]; 8],
    /// `1/Z = a * u + b * v + c`.
    plane: [f64; 3],
}

impl Renderer {
    pub fn new(width: usize, height: usize, intrinsics: Intrinsics) -> Self {
        let n = width * height;
        Self {
            width,
            height,
            intrinsics,
            inv_z: vec![0.0; n],
            face: vec![u32::MAX; n],
            stamp: vec![0; n],
            stamp_gen: 0,
            cam_boxes: Vec::new(),
        }
    }

    /// Renders `world` seen by a camera at `world_to_camera` (OpenCV camera frame).
    pub fn render(&mut self, world: &World, world_to_camera: &Rigid) {
        self.inv_z.fill(0.0);
        self.face.fill(u32::MAX);
        let frustum = Frustum::new(&self.intrinsics, self.width, self.height);
        let (w, h, intr) = (self.width, self.height, self.intrinsics);
        for g in &world.groups {
            if culls_bounds(&frustum, world_to_camera, g.lo, g.hi) {
                continue;
            }
            for bi in g.start..g.end {
                let b = &world.boxes[bi];
                let c = world_to_camera.apply(b.center);
                let a = b.axes.map(|v| world_to_camera.rotate(v));
                let inv_z = &mut self.inv_z;
                let face = &mut self.face;
                for_each_visible_face(c, &a, &intr, w, h, Some(&frustum), |fi, sf| {
                    let tag = (bi as u32) << 3 | fi as u32;
                    let [pa, pb, pc] = sf.plane;
                    scan_polygon(&sf.uv[..sf.n], w, h, |v, u0, u1| {
                        let row = v * w;
                        let mut iz = pa * u0 as f64 + pb * v as f64 + pc;
                        for u in u0..u1 {
                            let izf = iz as f32;
                            // SAFETY-free indexing: u < w and v < h by scan_polygon's contract.
                            let i = row + u;
                            if izf > inv_z[i] {
                                inv_z[i] = izf;
                                face[i] = tag;
                            }
                            iz += pa;
                        }
                    });
                });
            }
        }
    }

    /// Planar depth in metres at pixel index `i` of the last render (0 = no surface).
    #[inline]
    pub fn depth_m(&self, i: usize) -> f64 {
        let iz = self.inv_z.get(i).copied().unwrap_or(0.0);
        if iz > 0.0 {
            1.0 / f64::from(iz)
        } else {
            0.0
        }
    }

    /// Writes the last render's planar depth (metres, 0 = none) into `out`.
    pub fn depth_into(&self, out: &mut Vec<f64>) {
        out.clear();
        out.extend(
            self.inv_z
                .iter()
                .map(|&iz| if iz > 0.0 { 1.0 / f64::from(iz) } else { 0.0 }),
        );
    }

    /// The last render's nearest face per pixel: `box index * 8 + face` (`u32::MAX`: nothing),
    /// row-major.
    pub fn face_tags(&self) -> &[u32] {
        &self.face
    }

    /// Writes the last render's instance ids, colours (RGB, 3 bytes a pixel) and reflectivity.
    pub fn resolve(&self, world: &World, ids: &mut Vec<u16>, rgb: &mut Vec<u8>, ir: &mut Vec<u8>) {
        let n = self.width * self.height;
        ids.clear();
        ids.resize(n, 0);
        rgb.clear();
        rgb.resize(n * 3, 0);
        ir.clear();
        ir.resize(n, 0);
        for (i, &tag) in self.face.iter().enumerate() {
            if let Some(b) = world.boxes.get((tag >> 3) as usize) {
                let f = (tag & 7) as usize;
                ids[i] = b.id;
                rgb[3 * i..3 * i + 3].copy_from_slice(&b.shade[f.min(5)]);
                ir[i] = b.ir;
            }
        }
    }

    /// Renders group `group` alone into a coverage mask and counts its pixels; `valid(i)` says
    /// whether pixel `i` has a valid depth reading (for BOP's `px_count_valid`).
    pub fn coverage(
        &mut self,
        world: &World,
        group: usize,
        world_to_camera: &Rigid,
        valid: impl Fn(usize) -> bool,
    ) -> Coverage {
        let Some(g) = world.groups.get(group).copied() else {
            return Coverage::default();
        };
        let frustum = Frustum::new(&self.intrinsics, self.width, self.height);
        if culls_bounds(&frustum, world_to_camera, g.lo, g.hi) {
            // Nothing of it in the image; BOP's enlarged-image bbox_obj is not needed, because
            // an instance out of view is not listed.
            return Coverage::default();
        }
        if self.stamp_gen == u32::MAX {
            self.stamp.fill(0);
            self.stamp_gen = 0;
        }
        self.stamp_gen += 1;
        let gen = self.stamp_gen;
        let (w, h, intr) = (self.width, self.height, self.intrinsics);
        self.cam_boxes.clear();
        for b in &world.boxes[g.start..g.end] {
            self.cam_boxes.push((
                world_to_camera.apply(b.center),
                b.axes.map(|v| world_to_camera.rotate(v)),
            ));
        }
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        let mut px_all = 0;
        let mut px_valid = 0;
        let stamp = &mut self.stamp;
        for (c, a) in &self.cam_boxes {
            for_each_visible_face(*c, a, &intr, w, h, None, |_, sf| {
                for p in &sf.uv[..sf.n] {
                    lo[0] = lo[0].min(p[0]);
                    lo[1] = lo[1].min(p[1]);
                    hi[0] = hi[0].max(p[0]);
                    hi[1] = hi[1].max(p[1]);
                }
                scan_polygon(&sf.uv[..sf.n], w, h, |v, u0, u1| {
                    let base = v * w + u0;
                    for (k, s) in stamp[base..v * w + u1].iter_mut().enumerate() {
                        if *s != gen {
                            *s = gen;
                            px_all += 1;
                            if valid(base + k) {
                                px_valid += 1;
                            }
                        }
                    }
                });
            });
        }
        let bbox = if lo[0].is_finite() && hi[0].is_finite() {
            // Pixels whose centres the silhouette covers, by the same half-open rule as the
            // scan; an object thinner than a pixel gets the pixel it falls in.
            let lim = 1.0e6;
            let x1 = lo[0].clamp(-lim, lim).ceil() as i64;
            let y1 = lo[1].clamp(-lim, lim).ceil() as i64;
            let x2 = (hi[0].clamp(-lim, lim).ceil() as i64 - 1).max(x1);
            let y2 = (hi[1].clamp(-lim, lim).ceil() as i64 - 1).max(y1);
            Some([x1, y1, x2, y2])
        } else {
            None
        };
        Coverage {
            px_all,
            px_valid,
            bbox,
        }
    }
}

/// Entry distance of a ray into an oriented box (centre `c`, unit axes, half extents) within
/// `(t_min, t_max)`; `None` when it misses. A ray starting inside hits at its exit.
fn slab(
    o: [f64; 3],
    d: [f64; 3],
    c: [f64; 3],
    units: &[[f64; 3]; 3],
    half: [f64; 3],
    t_min: f64,
    t_max: f64,
) -> Option<f64> {
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    let oc = sub(o, c);
    for i in 0..3 {
        let p = dot(oc, units[i]);
        let q = dot(d, units[i]);
        if q.abs() < 1e-15 {
            if p.abs() > half[i] {
                return None;
            }
            continue;
        }
        let (a, b) = ((-half[i] - p) / q, (half[i] - p) / q);
        lo = lo.max(a.min(b));
        hi = hi.min(a.max(b));
    }
    if lo > hi {
        return None;
    }
    let t = if lo > t_min { lo } else { hi };
    (t > t_min && t < t_max).then_some(t)
}

/// Whether a world box `lo..hi` lies outside the camera's frustum.
fn culls_bounds(frustum: &Frustum, world_to_camera: &Rigid, lo: [f64; 3], hi: [f64; 3]) -> bool {
    let mut pts = [[0.0; 3]; 8];
    for (k, p) in pts.iter_mut().enumerate() {
        let q = [
            if k & 1 == 0 { lo[0] } else { hi[0] },
            if k & 2 == 0 { lo[1] } else { hi[1] },
            if k & 4 == 0 { lo[2] } else { hi[2] },
        ];
        *p = world_to_camera.apply(q);
    }
    frustum.culls(&pts)
}

/// Calls `f(face_index, face)` for each face of a camera-frame box (centre `c`, half-axes `a`)
/// that faces the camera and survives near clipping. With a frustum, boxes outside it are
/// skipped.
#[inline]
fn for_each_visible_face(
    c: [f64; 3],
    a: &[[f64; 3]; 3],
    intr: &Intrinsics,
    w: usize,
    h: usize,
    frustum: Option<&Frustum>,
    mut f: impl FnMut(usize, &ScreenFace),
) {
    if let Some(fr) = frustum {
        let mut pts = [[0.0; 3]; 8];
        for (k, p) in pts.iter_mut().enumerate() {
            let mut q = c;
            for (i, ai) in a.iter().enumerate() {
                q = if k & (1 << i) == 0 {
                    sub(q, *ai)
                } else {
                    add(q, *ai)
                };
            }
            *p = q;
        }
        if fr.culls(&pts) {
            return;
        }
    }
    let _ = (w, h);
    for i in 0..3 {
        let (j, k) = ((i + 1) % 3, (i + 2) % 3);
        for (side, s) in [(0usize, -1.0f64), (1, 1.0)] {
            let n = scale(a[i], s);
            let fc = add(c, n);
            let d = dot(n, fc);
            // Visible only when the face looks at the camera (at the origin): n . fc < 0.
            if d >= -1e-12 {
                continue;
            }
            let quad = [
                sub(sub(fc, a[j]), a[k]),
                sub(add(fc, a[j]), a[k]),
                add(add(fc, a[j]), a[k]),
                add(sub(fc, a[j]), a[k]),
            ];
            let mut poly = [[0.0; 3]; 8];
            let m = clip_near(&quad, &mut poly);
            if m < 3 {
                continue;
            }
            let mut sf = ScreenFace {
                n: m,
                uv: [[0.0; 2]; 8],
                plane: [
                    n[0] / (intr.fx * d),
                    n[1] / (intr.fy * d),
                    (n[2] - n[0] * intr.cx / intr.fx - n[1] * intr.cy / intr.fy) / d,
                ],
            };
            let mut ok = true;
            for (q, p) in sf.uv.iter_mut().zip(&poly[..m]) {
                let iz = 1.0 / p[2];
                *q = [intr.fx * p[0] * iz + intr.cx, intr.fy * p[1] * iz + intr.cy];
                ok &= q[0].is_finite() && q[1].is_finite();
            }
            if ok {
                f(2 * i + side, &sf);
            }
        }
    }
}

/// Clips a camera-frame quad against `z >= NEAR_M` (Sutherland-Hodgman); returns the vertex
/// count written to `out` (0 when nothing is left).
fn clip_near(quad: &[[f64; 3]; 4], out: &mut [[f64; 3]; 8]) -> usize {
    if quad.iter().all(|p| p[2] >= NEAR_M) {
        out[..4].copy_from_slice(quad);
        return 4;
    }
    let mut m = 0;
    for e in 0..4 {
        let p = quad[e];
        let q = quad[(e + 1) % 4];
        let (pin, qin) = (p[2] >= NEAR_M, q[2] >= NEAR_M);
        if pin {
            out[m] = p;
            m += 1;
        }
        if pin != qin {
            let t = (NEAR_M - p[2]) / (q[2] - p[2]);
            let mut x = add(p, scale(sub(q, p), t));
            x[2] = NEAR_M;
            out[m] = x;
            m += 1;
        }
    }
    m
}

/// Scan-converts a convex polygon (pixel coordinates): calls `span(v, u0, u1)` for each image
/// row `v` with the half-open pixel range `u0..u1` whose centres lie inside. Rows `v` with
/// `v_min <= v < v_max` and columns with `x_left <= u < x_right` are covered, so a pixel on an
/// edge shared by two polygons belongs to exactly one. Always `u1 <= w` and `v < h`.
#[inline]
fn scan_polygon(poly: &[[f64; 2]], w: usize, h: usize, mut span: impl FnMut(usize, usize, usize)) {
    let n = poly.len();
    if n < 3 || w == 0 || h == 0 {
        return;
    }
    // Edges ordered top to bottom: (u_top, v_top, v_bottom, du/dv).
    let mut edges = [[0.0f64; 4]; 8];
    let mut ne = 0;
    let (mut vmin, mut vmax) = (f64::INFINITY, f64::NEG_INFINITY);
    for e in 0..n.min(8) {
        let p = poly[e];
        let q = poly[(e + 1) % n];
        vmin = vmin.min(p[1]);
        vmax = vmax.max(p[1]);
        if p[1] == q[1] {
            continue;
        }
        let (a, b) = if p[1] < q[1] { (p, q) } else { (q, p) };
        edges[ne] = [a[0], a[1], b[1], (b[0] - a[0]) / (b[1] - a[1])];
        ne += 1;
    }
    let v0 = vmin.max(0.0).ceil();
    let v1 = vmax.min(h as f64).ceil();
    if v1 <= v0 {
        return;
    }
    let (v0, v1) = (v0 as usize, (v1 as usize).min(h));
    let wf = w as f64;
    for v in v0..v1 {
        let vf = v as f64;
        let (mut xl, mut xr) = (f64::INFINITY, f64::NEG_INFINITY);
        for e in &edges[..ne] {
            if e[1] <= vf && vf < e[2] {
                let x = e[0] + (vf - e[1]) * e[3];
                xl = xl.min(x);
                xr = xr.max(x);
            }
        }
        if xl < xr {
            let u0 = xl.max(0.0).ceil();
            let u1 = xr.min(wf).ceil();
            if u0 < u1 {
                span(v, u0 as usize, (u1 as usize).min(w));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::model::Material;

    fn intr() -> Intrinsics {
        Intrinsics {
            fx: 100.0,
            fy: 100.0,
            cx: 39.5,
            cy: 29.5,
        }
    }

    fn light() -> Lighting {
        Lighting {
            key_dir: [0.0, 0.0, 1.0],
            key: 0.5,
            fill_dir: [1.0, 0.0, 0.0],
            fill: 0.2,
            ambient: 0.3,
        }
    }

    /// The camera looks along world +X from the origin, world Z up.
    fn look_along_x() -> Rigid {
        // Camera X = -world Y, camera Y = -world Z, camera Z = world X.
        Rigid {
            r: [[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]],
            t: [0.0; 3],
        }
    }

    #[test]
    fn frontal_box_depth_and_extent_are_exact() {
        let mut world = World::new();
        let m = Material::new(0.5, 0.5, 0.5);
        // A box whose near face is the plane X = 2, spanning Y, Z in [-0.5, 0.5].
        let part = Part::cuboid([2.0, -0.5, -0.5], [3.0, 0.5, 0.5], m);
        world.add_object(&[part], &Rigid::IDENTITY, 1, &light());
        let mut r = Renderer::new(80, 60, intr());
        let cam = look_along_x();
        r.render(&world, &cam);
        let (mut ids, mut rgb, mut ir) = (vec![], vec![], vec![]);
        r.resolve(&world, &mut ids, &mut rgb, &mut ir);
        // The face spans u in [cx - 25, cx + 25): pixel centres 15..=64 (39.5 - 25 = 14.5).
        let mut cols = vec![];
        for u in 0..80 {
            let i = 30 * 80 + u;
            if ids[i] == 1 {
                cols.push(u);
                assert!((r.depth_m(i) - 2.0).abs() < 1e-6, "{}", r.depth_m(i));
            } else {
                assert_eq!(r.depth_m(i), 0.0);
            }
        }
        assert_eq!(cols.first(), Some(&15));
        assert_eq!(cols.last(), Some(&64));
        let cov = r.coverage(&world, 0, &cam, |_| true);
        assert_eq!(cov.px_all, 50 * 50);
        assert_eq!(cov.bbox, Some([15, 5, 64, 54]));
    }

    #[test]
    fn planar_depth_on_a_slanted_floor_matches_the_ray() {
        let mut world = World::new();
        let m = Material::new(0.5, 0.5, 0.5);
        let floor = Part::cuboid([0.0, -50.0, -1.1], [100.0, 50.0, -1.0], m);
        world.add_object(&[floor], &Rigid::IDENTITY, 0, &light());
        let mut r = Renderer::new(80, 60, intr());
        r.render(&world, &look_along_x());
        // The floor is 1 m below the camera: planar Z = 1 / ((v - cy) / fy).
        for v in 31..60 {
            let z = r.depth_m(v * 80 + 10);
            let want = 100.0 / (v as f64 - 29.5);
            assert!((z - want).abs() < 1e-5 * want, "v {v}: {z} vs {want}");
        }
        // Above the horizon: nothing.
        assert_eq!(r.depth_m(10 * 80 + 10), 0.0);
    }

    #[test]
    fn nearer_box_wins_and_shared_edges_have_no_gaps() {
        let mut world = World::new();
        let m = Material::new(0.5, 0.5, 0.5);
        let far = Part::cuboid([4.0, -2.0, -2.0], [4.5, 2.0, 2.0], m);
        // Two halves of one near face sharing the edge Y = 0.
        let a = Part::cuboid([2.0, -0.5, -0.5], [2.2, 0.0, 0.5], m);
        let b = Part::cuboid([2.0, 0.0, -0.5], [2.2, 0.5, 0.5], m);
        world.add_object(&[far], &Rigid::IDENTITY, 1, &light());
        world.add_object(&[a, b], &Rigid::IDENTITY, 2, &light());
        let mut r = Renderer::new(80, 60, intr());
        r.render(&world, &look_along_x());
        let (mut ids, mut rgb, mut ir) = (vec![], vec![], vec![]);
        r.resolve(&world, &mut ids, &mut rgb, &mut ir);
        for v in 5..55 {
            for u in 15..65 {
                assert_eq!(ids[v * 80 + u], 2, "({u}, {v})");
            }
        }
        assert_eq!(ids[2 * 80 + 2], 1);
    }

    #[test]
    fn a_box_crossing_the_near_plane_is_clipped_not_lost() {
        let mut world = World::new();
        let m = Material::new(0.5, 0.5, 0.5);
        // A long floor-level beam starting behind the camera.
        let beam = Part::cuboid([-3.0, -0.2, -0.8], [5.0, 0.2, -0.6], m);
        world.add_object(&[beam], &Rigid::IDENTITY, 1, &light());
        let mut r = Renderer::new(80, 60, intr());
        r.render(&world, &look_along_x());
        let (mut ids, mut rgb, mut ir) = (vec![], vec![], vec![]);
        r.resolve(&world, &mut ids, &mut rgb, &mut ir);
        let n = ids.iter().filter(|&&i| i == 1).count();
        assert!(n > 200, "{n}");
        // The bottom row centre sees the beam's top (0.6 m below) at Z = 0.6 * fy / (v - cy).
        let z = r.depth_m(59 * 80 + 40);
        assert!((z - 0.6 * 100.0 / 29.5).abs() < 1e-5, "{z}");
    }

    #[test]
    fn rigid_inverse_and_compose() {
        let a = Rigid::yaw_translation(0.7, [1.0, 2.0, 3.0]);
        let id = a.compose(&a.inverse());
        for i in 0..3 {
            for j in 0..3 {
                let want = if i == j { 1.0 } else { 0.0 };
                assert!((id.r[i][j] - want).abs() < 1e-12);
            }
            assert!(id.t[i].abs() < 1e-12);
        }
    }
}
