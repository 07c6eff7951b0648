//! The `staging` scene family: an open staging / block-stacking hall crossed by a robot on a
//! turning path, a place unlike the `aisle` family's racking aisles (see [`super::scene`]).
//!
//! - **Hall:** axis-aligned walls 6-14 m beyond the path's reach on every side, 7-12 m high,
//!   columns on a 9-13 m grid, one or two walls with dock doors (dark openings with shutters
//!   half down and yellow bumpers), painted staging lanes, concrete or epoxy floor.
//! - **Block stacks:** one to three blocks of rows of block-stacked pallets with cross aisles
//!   between groups of stacks; one pallet standard per block (EUR 1200 x 800, EUR 2 / ISO
//!   1200 x 1000 or half 800 x 600), stacks of 1-4 units of a uniform load (empty pallets,
//!   cartons, stretch-wrapped loads, or layers of KLTs that fit the pallet top).
//! - **Loose objects,** at arbitrary yaw, 1-12 m from the path: forklifts of three sizes (forks
//!   down, or raised and often carrying a loaded pallet), pallet trucks of three kinds with and
//!   without a pallet, KLT towers of 1-6 boxes of mixed heights on a common footprint, stillage
//!   stacks of 1-3, single loaded pallets, and distractors.
//! - **Camera:** a robot crossing the hall diagonally to its axes, straight and then turning
//!   (radius 12 m and up), panning; camera height uniform in 0.3-2.5 m, pitch uniform in
//!   0-25 degrees, roll within +-2.5 degrees, held within those ranges along the path.
//! - **Light and materials:** a key light 25-85 degrees high, wider brightness ranges, and the
//!   palettes of [`Look::random_staging`].
//!
//! Every model is one of [`ModelKind::ALL`] at its standard size; everything comes from one
//! seeded [`Rng`] stream per scene.

use super::model::{self, Distractor, Look, Material, ModelKind, Part};
use super::render::{Lighting, Rigid, World};
use super::rng::Rng;
use super::scene::{Builder, CameraPath, Footprint, LayoutParams, Scene};

/// The camera heights of the family, metres.
pub const HEIGHT_RANGE_M: (f64, f64) = (0.3, 2.5);
/// The camera pitches (down from horizontal) of the family, degrees.
pub const PITCH_RANGE_DEG: (f64, f64) = (0.0, 25.0);
/// The largest camera roll, degrees.
pub const MAX_ROLL_DEG: f64 = 2.5;
/// Objects stand at least this far from the robot's path (its footprint's edge), metres.
pub const MIN_DISTANCE_M: f64 = 1.0;
/// Objects stand with their centre at most this far from the path, metres.
pub const MAX_DISTANCE_M: f64 = 12.0;

/// The camera path of a `staging` scene: straight from `start` along `heading0` for `turn_at_m`,
/// then on an arc of `curvature` (1/m), the camera panning about the heading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StagingPath {
    start: [f64; 2],
    heading0: f64,
    turn_at_m: f64,
    curvature: f64,
    length_m: f64,
    height_m: f64,
    pitch_rad: f64,
    roll_rad: f64,
    pan_rad: f64,
    pan_period_m: f64,
    pan_phase: f64,
}

impl StagingPath {
    fn random(rng: &mut Rng, length_m: f64) -> Self {
        // Diagonal to the hall's axes, in any of the four quadrants.
        let quadrant = rng.int(0, 3) as f64 * std::f64::consts::FRAC_PI_2;
        let heading0 = quadrant + rng.range(20.0, 70.0).to_radians();
        let max_k = (0.8 / length_m).min(1.0 / 12.0);
        let (h_lo, h_hi) = HEIGHT_RANGE_M;
        let (p_lo, p_hi) = PITCH_RANGE_DEG;
        Self {
            start: [0.0, 0.0],
            heading0,
            turn_at_m: rng.range(0.0, 0.6) * length_m,
            curvature: rng.range(-max_k, max_k),
            length_m,
            height_m: rng.range(h_lo, h_hi),
            pitch_rad: rng.range(p_lo, p_hi).to_radians(),
            roll_rad: rng.range(-MAX_ROLL_DEG, MAX_ROLL_DEG).to_radians(),
            pan_rad: rng.range(0.0, 0.5),
            pan_period_m: rng.range(2.5, 7.0),
            pan_phase: rng.range(0.0, std::f64::consts::TAU),
        }
    }

    /// The robot's position and heading after `s` metres (`s` may run past either end).
    pub fn pose_at(&self, s: f64) -> ([f64; 2], f64) {
        let (h0, k) = (self.heading0, self.curvature);
        let straight = s.min(self.turn_at_m);
        let mut p = [
            self.start[0] + straight * h0.cos(),
            self.start[1] + straight * h0.sin(),
        ];
        let u = s - straight;
        if u <= 0.0 {
            return (p, h0);
        }
        let h = h0 + k * u;
        if k.abs() < 1e-9 {
            p[0] += u * h0.cos();
            p[1] += u * h0.sin();
        } else {
            p[0] += (h.sin() - h0.sin()) / k;
            p[1] -= (h.cos() - h0.cos()) / k;
        }
        (p, h)
    }

    /// The path's length, metres.
    pub fn length_m(&self) -> f64 {
        self.length_m
    }

    /// The world-to-camera transform (OpenCV camera frame) for image `index` of `count`.
    pub fn world_to_camera(&self, index: usize, count: usize) -> Rigid {
        let s = if count > 1 {
            self.length_m * index as f64 / (count - 1) as f64
        } else {
            0.0
        };
        let (p, heading) = self.pose_at(s);
        let tau = std::f64::consts::TAU;
        let yaw = heading + self.pan_rad * (tau / self.pan_period_m * s + self.pan_phase).sin();
        // Small bobbing of the mount, kept within the family's ranges.
        let (h_lo, h_hi) = HEIGHT_RANGE_M;
        let (p_lo, p_hi) = PITCH_RANGE_DEG;
        let z = (self.height_m + 0.01 * (2.3 * s).sin()).clamp(h_lo, h_hi);
        let pitch =
            (self.pitch_rad + 0.008 * (1.7 * s).sin()).clamp(p_lo.to_radians(), p_hi.to_radians());
        let roll = self.roll_rad + 0.004 * (1.3 * s).sin();
        look_from_rolled([p[0], p[1], z], yaw, pitch, roll)
    }
}

/// The world-to-camera transform of a camera at `pos` heading `yaw` (about world Z, 0 = +X),
/// tilted down by `pitch` and rolled by `roll` about its optical axis (positive: the image's
/// right side down).
pub fn look_from_rolled(pos: [f64; 3], yaw: f64, pitch: f64, roll: f64) -> Rigid {
    let base = super::scene::look_from([0.0; 3], yaw, pitch);
    let (sr, cr) = roll.sin_cos();
    let [right, down, fwd] = base.r;
    let r = [
        [0, 1, 2].map(|i| cr * right[i] + sr * down[i]),
        [0, 1, 2].map(|i| -sr * right[i] + cr * down[i]),
        fwd,
    ];
    let rot = Rigid { r, t: [0.0; 3] };
    let t = rot.rotate(pos).map(|v| -v);
    Rigid { r, t }
}

/// Builds scene number `scene_index` of a `staging` data set with seed `seed`.
pub fn build_staging_scene(seed: u64, scene_index: u64, params: &LayoutParams) -> Scene {
    // Stream 3: apart from the aisle family's scene (1) and frame (2) streams.
    let mut rng = Rng::for_stream(seed, &[3, scene_index]);
    let length_m = (0.25 * params.images as f64).clamp(1.0, 30.0);
    let path = StagingPath::random(&mut rng, length_m);
    let elevation: f64 = rng.range(25.0, 85.0).to_radians();
    let azimuth: f64 = rng.range(0.0, 360.0).to_radians();
    let key_dir = [
        elevation.cos() * azimuth.cos(),
        elevation.cos() * azimuth.sin(),
        elevation.sin(),
    ];
    let fill_norm = key_dir[0].hypot(key_dir[1]).hypot(0.5).max(1e-9);
    let light = Lighting {
        key_dir,
        key: rng.range(0.3, 0.8),
        fill_dir: [-key_dir[0], -key_dir[1], 0.5].map(|v| v / fill_norm),
        fill: rng.range(0.05, 0.3),
        ambient: rng.range(0.15, 0.45),
    };
    let mut b = Builder {
        rng: &mut rng,
        light,
        world: World::new(),
        instances: Vec::new(),
    };
    let corridor = Corridor::new(&path);
    // The hall: the path's reach plus 6-14 m on every side.
    let (lo, hi) = corridor.bounds();
    let hall = Hall {
        x0: lo[0] - b.rng.range(6.0, 14.0),
        x1: hi[0] + b.rng.range(6.0, 14.0),
        y0: lo[1] - b.rng.range(6.0, 14.0),
        y1: hi[1] + b.rng.range(6.0, 14.0),
        h: b.rng.range(7.0, 12.0),
    };
    let mut placed: Vec<Footprint> = Vec::new();
    hall_shell(&mut b, &hall, &corridor, &mut placed);
    let blocks = b.rng.int(1, 3);
    for _ in 0..blocks {
        stack_block(&mut b, &hall, &corridor, &mut placed);
    }
    loose_objects(&mut b, &hall, &corridor, &mut placed);
    Scene {
        world: b.world,
        instances: b.instances,
        path: CameraPath::Staging(path),
        light,
        movers: Vec::new(),
    }
}

/// The hall's walls (metres, world frame) and height.
#[derive(Debug, Clone, Copy)]
struct Hall {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
    h: f64,
}

impl Hall {
    /// Whether a footprint stays `margin` inside the walls.
    fn contains(&self, fp: &Footprint, margin: f64) -> bool {
        let ax = fp.axes();
        let rx = fp.half[0] * ax[0][0].abs() + fp.half[1] * ax[1][0].abs();
        let ry = fp.half[0] * ax[0][1].abs() + fp.half[1] * ax[1][1].abs();
        fp.c[0] - rx > self.x0 + margin
            && fp.c[0] + rx < self.x1 - margin
            && fp.c[1] - ry > self.y0 + margin
            && fp.c[1] + ry < self.y1 - margin
    }
}

/// The robot's swept corridor (a chain of footprints along the path, a metre past both ends),
/// kept free of objects, and the path's samples for distances.
struct Corridor {
    segments: Vec<Footprint>,
    samples: Vec<[f64; 2]>,
}

impl Corridor {
    fn new(path: &StagingPath) -> Self {
        let step = 0.5;
        let n = ((path.length_m() + 2.0) / step).ceil() as usize;
        let mut segments = Vec::with_capacity(n);
        let mut samples = Vec::with_capacity(n + 1);
        for k in 0..=n {
            let s = -1.0 + k as f64 * step;
            let (p, h) = path.pose_at(s);
            samples.push(p);
            if k < n {
                let (q, _) = path.pose_at(s + 0.5 * step);
                segments.push(Footprint {
                    c: q,
                    half: [0.5 * step + 0.05, MIN_DISTANCE_M],
                    yaw: h,
                });
            }
        }
        Self { segments, samples }
    }

    fn bounds(&self) -> ([f64; 2], [f64; 2]) {
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for p in &self.samples {
            for i in 0..2 {
                lo[i] = lo[i].min(p[i]);
                hi[i] = hi[i].max(p[i]);
            }
        }
        (lo, hi)
    }

    fn blocks(&self, fp: &Footprint) -> bool {
        self.segments.iter().any(|s| fp.overlaps(s, 0.0))
    }

    fn distance(&self, p: [f64; 2]) -> f64 {
        self.samples
            .iter()
            .map(|q| (p[0] - q[0]).hypot(p[1] - q[1]))
            .fold(f64::INFINITY, f64::min)
    }

    /// Whether `fp` may hold an object: off the corridor, within reach of the path.
    fn allows(&self, fp: &Footprint) -> bool {
        self.distance(fp.c) <= MAX_DISTANCE_M && !self.blocks(fp)
    }
}

fn hall_shell(b: &mut Builder<'_>, hall: &Hall, corridor: &Corridor, placed: &mut Vec<Footprint>) {
    let floor = *b.rng.pick(&[
        Material::new(0.5, 0.5, 0.52),
        Material::new(0.38, 0.39, 0.4),
        Material::new(0.3, 0.45, 0.35),
        Material::new(0.55, 0.55, 0.5),
    ]);
    let floor = floor.scaled(b.rng.range(0.8, 1.15) as f32);
    let wall = Material::new(0.7, 0.72, 0.75).scaled(b.rng.range(0.8, 1.1) as f32);
    let ceiling = Material::new(0.5, 0.52, 0.55);
    let Hall { x0, x1, y0, y1, h } = *hall;
    let t = 0.3;
    let shell = [
        Part::cuboid([x0 - t, y0 - t, -t], [x1 + t, y1 + t, 0.0], floor),
        Part::cuboid([x0 - t, y0 - t, h], [x1 + t, y1 + t, h + t], ceiling),
        Part::cuboid([x0 - t, y0 - t, 0.0], [x0, y1 + t, h], wall),
        Part::cuboid([x1, y0 - t, 0.0], [x1 + t, y1 + t, h], wall),
        Part::cuboid([x0, y0 - t, 0.0], [x1, y0, h], wall.scaled(0.93)),
        Part::cuboid([x0, y1, 0.0], [x1, y1 + t, h], wall.scaled(0.93)),
    ];
    for p in &shell {
        b.clutter(std::slice::from_ref(p), Rigid::IDENTITY);
    }
    // Dock doors on one or two walls: a dark opening, the shutter part-way down, bumpers.
    let walls = b.rng.int(1, 2);
    let first = b.rng.int(0, 3);
    for w in 0..walls {
        let side = (first + 2 * w) % 4;
        let (a0, a1) = if side < 2 { (x0, x1) } else { (y0, y1) };
        let pitch = b.rng.range(3.6, 5.0);
        let mut a = a0 + b.rng.range(1.0, 3.0);
        while a + 3.0 < a1 - 1.0 {
            let open = b.rng.range(0.0, 3.2);
            let shutter = Material::new(0.55, 0.58, 0.62).scaled(b.rng.range(0.8, 1.1) as f32);
            let yellow = Material::new(0.9, 0.75, 0.1);
            let mut parts = vec![
                Part::cuboid([0.0, 0.0, 0.0], [3.0, 0.02, 3.3], model::DARK),
                Part::cuboid([0.0, 0.02, open], [3.0, 0.06, 3.3], shutter),
            ];
            for x in [0.1, 2.6] {
                parts.push(Part::cuboid([x, 0.02, 0.9], [x + 0.3, 0.14, 1.3], yellow));
            }
            // Along the wall's inside face, facing into the hall.
            let pose = match side {
                0 => Rigid::yaw_translation(0.0, [a, y0, 0.0]),
                1 => Rigid::yaw_translation(std::f64::consts::PI, [a + 3.0, y1, 0.0]),
                2 => Rigid::yaw_translation(std::f64::consts::FRAC_PI_2, [x1, a, 0.0]),
                _ => Rigid::yaw_translation(-std::f64::consts::FRAC_PI_2, [x0, a + 3.0, 0.0]),
            };
            b.clutter(&parts, pose);
            a += pitch;
        }
    }
    // Columns on a grid, except in the robot's corridor.
    let grid = b.rng.range(9.0, 13.0);
    let column = Material::new(0.75, 0.72, 0.3).scaled(b.rng.range(0.7, 1.1) as f32);
    let mut x = x0 + b.rng.range(2.0, grid);
    while x < x1 - 1.0 {
        let mut y = y0 + b.rng.range(2.0, grid);
        while y < y1 - 1.0 {
            let fp = Footprint {
                c: [x, y],
                half: [0.25, 0.25],
                yaw: 0.0,
            };
            if !corridor.blocks(&fp) {
                placed.push(fp);
                let part = Part::cuboid([x - 0.25, y - 0.25, 0.0], [x + 0.25, y + 0.25, h], column);
                b.clutter(&[part], Rigid::IDENTITY);
            }
            y += grid;
        }
        x += grid;
    }
}

/// A pallet standard's model and footprint (length, width).
fn pallet_size(kind: ModelKind) -> [f64; 2] {
    let (_, size) = kind.model_box();
    [size[0], size[1]]
}

/// What a unit load on a pallet is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Load {
    Empty,
    Cartons,
    Wrapped,
    Klts,
}

impl Load {
    fn random(rng: &mut Rng) -> Self {
        *rng.pick(&[Load::Empty, Load::Cartons, Load::Wrapped, Load::Klts])
    }
}

/// The best grid of `klt`s on a pallet top of `top` (length, width): `(nx, ny, rotated)`.
fn klt_grid(top: [f64; 2], klt: [f64; 3]) -> (usize, usize, bool) {
    let fit = |a: f64, b: f64| ((top[0] / a).floor() as usize, (top[1] / b).floor() as usize);
    let (ax, ay) = fit(klt[0], klt[1]);
    let (bx, by) = fit(klt[1], klt[0]);
    if bx * by > ax * ay {
        (bx, by, true)
    } else {
        (ax, ay, false)
    }
}

impl Builder<'_> {
    /// A pallet of `kind` at `pose` carrying `load` up to `max_h` high; returns the load's top
    /// height above the pallet's base.
    fn staged_pallet(&mut self, kind: ModelKind, pose: Rigid, load: Load, max_h: f64) -> f64 {
        let look = Look::random_staging(kind, self.rng);
        self.instance(kind, &look, pose);
        let [l, w] = pallet_size(kind);
        let base = 0.144;
        let top = pose.compose(&Rigid::yaw_translation(0.0, [0.0, 0.0, base]));
        let room = max_h - base;
        match load {
            Load::Empty => base,
            Load::Cartons if room > 0.25 => {
                let layers = ((room / 0.45).floor() as usize).clamp(1, 3);
                let parts = model::cardboard_stack(self.rng, [l, w], layers);
                self.clutter(&parts, top);
                base + model::bounds(&parts).map_or(0.0, |(_, hi)| hi[2])
            }
            Load::Wrapped if room > 0.3 => {
                let h = self.rng.range(0.3, room.min(1.5));
                let film = Material::new(0.82, 0.85, 0.88).scaled(self.rng.range(0.85, 1.1) as f32);
                let over = self.rng.range(-0.02, 0.03);
                let parts = [
                    Part::cuboid(
                        [-l / 2.0 - over, -w / 2.0 - over, 0.0],
                        [l / 2.0 + over, w / 2.0 + over, h],
                        film,
                    ),
                    // A cardboard cap sheet.
                    Part::cuboid(
                        [-l / 2.0 + 0.02, -w / 2.0 + 0.02, h],
                        [l / 2.0 - 0.02, w / 2.0 - 0.02, h + 0.01],
                        Material::new(0.62, 0.47, 0.3),
                    ),
                ];
                self.clutter(&parts, top);
                base + h + 0.01
            }
            Load::Klts if room > 0.16 => {
                let kinds: &[ModelKind] = &[
                    ModelKind::Klt6428,
                    ModelKind::Klt6415,
                    ModelKind::Klt4328,
                    ModelKind::Klt4322,
                    ModelKind::Klt4315,
                    ModelKind::Klt3215,
                ];
                let klt = *self.rng.pick(kinds);
                let (_, size) = klt.model_box();
                let (nx, ny, rotated) = klt_grid([l, w], size);
                let (cx, cy) = if rotated {
                    (size[1], size[0])
                } else {
                    (size[0], size[1])
                };
                let layers = ((room / size[2]).floor() as usize).clamp(1, 4);
                let layers = self.rng.int(1, layers);
                let look = Look::random_staging(klt, self.rng);
                let yaw = if rotated {
                    std::f64::consts::FRAC_PI_2
                } else {
                    0.0
                };
                for layer in 0..layers {
                    for i in 0..nx {
                        for j in 0..ny {
                            // Some gaps in the top layer only, so that the next unit rests.
                            if layer + 1 == layers && layers > 1 && self.rng.chance(0.1) {
                                continue;
                            }
                            let x = -0.5 * nx as f64 * cx + cx * (i as f64 + 0.5);
                            let y = -0.5 * ny as f64 * cy + cy * (j as f64 + 0.5);
                            let local = Rigid::yaw_translation(
                                yaw + self.rng.normal() * 0.01,
                                [x, y, layer as f64 * size[2]],
                            );
                            self.instance(klt, &look, top.compose(&local));
                        }
                    }
                }
                base + layers as f64 * size[2]
            }
            _ => base,
        }
    }
}

/// A block of block-stacked pallets: rows of stacks with a cross aisle every few stacks, one
/// pallet standard, stacks of 1-4 units.
fn stack_block(b: &mut Builder<'_>, hall: &Hall, corridor: &Corridor, placed: &mut Vec<Footprint>) {
    let kind = *b.rng.pick(&[
        ModelKind::Pallet,
        ModelKind::PalletEur2,
        ModelKind::PalletHalf,
    ]);
    let [l, w] = pallet_size(kind);
    // Stacks stand with the pallet's length along the block's rows or across them.
    let across = b.rng.chance(0.5);
    let (dx, dy) = if across { (w, l) } else { (l, w) };
    let gap = b.rng.range(0.05, 0.3);
    let per_group = b.rng.int(2, 6);
    let cross = b.rng.range(2.5, 4.0);
    let groups = b.rng.int(1, 3);
    let rows = b.rng.int(2, 6);
    let row_gap = b.rng.range(0.1, 0.4);
    // The block's own frame: its corner and yaw (along a hall axis, or slightly off).
    let yaw = b.rng.int(0, 3) as f64 * std::f64::consts::FRAC_PI_2 + b.rng.normal() * 0.02;
    // Centred within 8 m of the path's reach; stacks outside the hall or on the corridor are
    // left out.
    let (lo, hi) = corridor.bounds();
    let centre = [
        b.rng.range(lo[0] - 8.0, hi[0] + 8.0),
        b.rng.range(lo[1] - 8.0, hi[1] + 8.0),
    ];
    let extent = [
        groups as f64 * (per_group as f64 * (dx + gap) + cross) - cross,
        rows as f64 * (dy + row_gap),
    ];
    let block_to_world = Rigid::yaw_translation(yaw, [centre[0], centre[1], 0.0]).compose(
        &Rigid::yaw_translation(0.0, [-0.5 * extent[0], -0.5 * extent[1], 0.0]),
    );
    let load = Load::random(b.rng);
    let unit_h = b.rng.range(0.5, 1.6);
    let fill = b.rng.range(0.6, 0.95);
    let lane = Material::new(0.9, 0.9, 0.85);
    for g in 0..groups {
        let gx = g as f64 * (per_group as f64 * (dx + gap) + cross);
        for r in 0..rows {
            let y = r as f64 * (dy + row_gap) + 0.5 * dy;
            for k in 0..per_group {
                let x = gx + k as f64 * (dx + gap) + 0.5 * dx;
                let c = block_to_world.apply([x, y, 0.0]);
                let fp = Footprint {
                    c: [c[0], c[1]],
                    half: [0.5 * dx, 0.5 * dy],
                    yaw,
                };
                if !hall.contains(&fp, 0.3)
                    || !corridor.allows(&fp)
                    || placed.iter().any(|p| fp.overlaps(p, 0.02))
                {
                    continue;
                }
                // A painted cell on the floor, filled or not.
                let mark = Part::cuboid(
                    [x - 0.5 * dx - 0.03, y - 0.5 * dy - 0.03, 0.0],
                    [x + 0.5 * dx + 0.03, y - 0.5 * dy + 0.02, 0.002],
                    lane,
                );
                b.clutter(&[mark], block_to_world);
                placed.push(fp);
                if !b.rng.chance(fill) {
                    continue;
                }
                let units = b.rng.int(1, 4);
                let stack_yaw = yaw
                    + if across {
                        std::f64::consts::FRAC_PI_2
                    } else {
                        0.0
                    };
                let mut z = 0.0;
                for _ in 0..units {
                    let pose = Rigid::yaw_translation(
                        stack_yaw + b.rng.normal() * 0.015,
                        [
                            c[0] + b.rng.normal() * 0.015,
                            c[1] + b.rng.normal() * 0.015,
                            z,
                        ],
                    );
                    let max_h = if load == Load::Empty { 0.144 } else { unit_h };
                    z += b.staged_pallet(kind, pose, load, max_h);
                }
            }
        }
    }
}

/// What stands loose on the hall floor.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Loose {
    Forklift(ModelKind),
    Truck(ModelKind),
    KltTower,
    Stillages(ModelKind),
    Pallet(ModelKind),
    Distractor(Distractor),
}

fn loose_objects(
    b: &mut Builder<'_>,
    hall: &Hall,
    corridor: &Corridor,
    placed: &mut Vec<Footprint>,
) {
    let (lo, hi) = corridor.bounds();
    let area = (hi[0] - lo[0] + 2.0 * MAX_DISTANCE_M) * (hi[1] - lo[1] + 2.0 * MAX_DISTANCE_M);
    let target = (area * b.rng.range(0.03, 0.05)).round() as usize;
    for _ in 0..target {
        let r = b.rng.f64();
        let kind = if r < 0.2 {
            Loose::Forklift(*b.rng.pick(&[
                ModelKind::Forklift,
                ModelKind::ForkliftCompact,
                ModelKind::ForkliftLarge,
            ]))
        } else if r < 0.4 {
            Loose::Truck(*b.rng.pick(&[
                ModelKind::PalletTruck,
                ModelKind::PalletTruckShort,
                ModelKind::PalletTruckElectric,
            ]))
        } else if r < 0.58 {
            Loose::KltTower
        } else if r < 0.74 {
            Loose::Stillages(*b.rng.pick(&[
                ModelKind::Stillage,
                ModelKind::Stillage1210,
                ModelKind::Stillage1208,
                ModelKind::StillageLow,
            ]))
        } else if r < 0.86 {
            Loose::Pallet(*b.rng.pick(&[
                ModelKind::Pallet,
                ModelKind::PalletEur2,
                ModelKind::PalletHalf,
            ]))
        } else {
            Loose::Distractor(*b.rng.pick(&Distractor::ALL))
        };
        let half = match kind {
            Loose::Forklift(k) | Loose::Truck(k) | Loose::Stillages(k) | Loose::Pallet(k) => {
                let (_, s) = k.model_box();
                // Room for a pallet overhanging the forks.
                let extra = if matches!(kind, Loose::Forklift(_) | Loose::Truck(_)) {
                    0.3
                } else {
                    0.0
                };
                [
                    0.5 * s[0] + extra,
                    (0.5 * s[1]).max(0.6 * extra + 0.5 * s[1]),
                ]
            }
            Loose::KltTower => [0.65, 0.45],
            Loose::Distractor(Distractor::Transporter) => [0.5, 0.35],
            Loose::Distractor(Distractor::CardboardStack) => [0.4, 0.3],
            Loose::Distractor(_) => [0.3, 0.3],
        };
        for _attempt in 0..30 {
            let yaw = b.rng.range(0.0, std::f64::consts::TAU);
            let c = [
                b.rng.range(lo[0] - MAX_DISTANCE_M, hi[0] + MAX_DISTANCE_M),
                b.rng.range(lo[1] - MAX_DISTANCE_M, hi[1] + MAX_DISTANCE_M),
            ];
            let fp = Footprint { c, half, yaw };
            if !hall.contains(&fp, 0.2)
                || !corridor.allows(&fp)
                || placed.iter().any(|p| fp.overlaps(p, 0.15))
            {
                continue;
            }
            placed.push(fp);
            place_loose(b, kind, Rigid::yaw_translation(yaw, [c[0], c[1], 0.0]));
            break;
        }
    }
}

fn place_loose(b: &mut Builder<'_>, kind: Loose, pose: Rigid) {
    match kind {
        Loose::Forklift(k) => {
            let look = Look::random_staging(k, b.rng);
            b.instance(k, &look, pose);
            if look.fork_lift_m >= 0.1 && b.rng.chance(0.6) {
                if let Some(at) = k.fork_centre_raw() {
                    // Blades' top at lift + 0.045: a pallet entered from its long side rests its
                    // cross boards (0.1 m up) on them.
                    let lift = look.fork_lift_m.min(k.max_fork_lift_m());
                    let at = k.raw_to_model([at[0], at[1], lift + 0.045 - 0.1]);
                    let pallet = *b.rng.pick(&[ModelKind::Pallet, ModelKind::PalletEur2]);
                    let local = Rigid::yaw_translation(std::f64::consts::FRAC_PI_2, at);
                    let load = Load::random(b.rng);
                    b.staged_pallet(pallet, pose.compose(&local), load, 1.0);
                }
            }
        }
        Loose::Truck(k) => {
            let look = Look::random_staging(k, b.rng);
            b.instance(k, &look, pose);
            if b.rng.chance(0.5) {
                if let Some(at) = k.fork_centre_raw() {
                    // The forks run between the bottom boards, the pallet's length along them;
                    // the short truck carries half pallets.
                    let pallet = if k == ModelKind::PalletTruckShort {
                        ModelKind::PalletHalf
                    } else {
                        *b.rng.pick(&[ModelKind::Pallet, ModelKind::PalletEur2])
                    };
                    let local = Rigid::yaw_translation(0.0, k.raw_to_model(at));
                    let load = Load::random(b.rng);
                    b.staged_pallet(pallet, pose.compose(&local), load, 1.2);
                }
            }
        }
        Loose::KltTower => {
            // Towers on a common footprint, boxes of that footprint's heights mixed.
            let footprints: &[&[ModelKind]] = &[
                &[ModelKind::Klt6428, ModelKind::Klt6415],
                &[ModelKind::Klt4328, ModelKind::Klt4322, ModelKind::Klt4315],
                &[ModelKind::Klt3215],
            ];
            let kinds = *b.rng.pick(footprints);
            let (_, size) = kinds[0].model_box();
            let columns = b.rng.int(1, 4);
            for col in 0..columns {
                let off = [
                    if col % 2 == 1 { size[0] + 0.01 } else { 0.0 },
                    if col >= 2 { size[1] + 0.01 } else { 0.0 },
                ];
                let off = [off[0] - 0.5 * size[0], off[1] - 0.5 * size[1]];
                let n = b.rng.int(1, 6);
                let mut z = 0.0;
                for _ in 0..n {
                    let k = *b.rng.pick(kinds);
                    let look = Look::random_staging(k, b.rng);
                    let local = Rigid::yaw_translation(
                        b.rng.normal() * 0.02,
                        [off[0] + b.rng.normal() * 0.01, off[1], z],
                    );
                    b.instance(k, &look, pose.compose(&local));
                    z += k.model_box().1[2];
                }
            }
        }
        Loose::Stillages(k) => {
            let (_, size) = k.model_box();
            let most = if size[2] < 0.8 { 3 } else { 2 };
            let n = b.rng.int(1, most);
            for i in 0..n {
                let look = Look::random_staging(k, b.rng);
                let local =
                    Rigid::yaw_translation(b.rng.normal() * 0.01, [0.0, 0.0, size[2] * i as f64]);
                b.instance(k, &look, pose.compose(&local));
            }
        }
        Loose::Pallet(k) => {
            let load = Load::random(b.rng);
            let max_h = b.rng.range(0.5, 1.8);
            b.staged_pallet(k, pose, load, max_h);
        }
        Loose::Distractor(d) => {
            let parts = d.parts(b.rng);
            b.clutter(&parts, pose);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::frame::FrameGenerator;
    use crate::synth::model::{ModelClass, STANDARD_SIZES};
    use crate::synth::sensor::SensorKind;

    fn staging_path(scene: &Scene) -> StagingPath {
        match scene.path {
            CameraPath::Staging(p) => p,
            CameraPath::Aisle(_) => panic!("a staging scene has a staging path"),
        }
    }

    /// Camera height (world Z of the centre), pitch (down from horizontal) and roll, degrees.
    fn camera_pose(cam: &Rigid) -> (f64, f64, f64) {
        let centre = cam.inverse().apply([0.0; 3]);
        let fwd = cam.r[2];
        let pitch = (-fwd[2]).asin().to_degrees();
        // Roll: how far the camera's X axis leaves the horizontal plane.
        let roll = cam.r[0][2].asin().to_degrees();
        (centre[2], pitch, roll)
    }

    #[test]
    fn cameras_stay_within_the_family_ranges_and_cover_them() {
        let params = LayoutParams { images: 20 };
        let (mut h_min, mut h_max) = (f64::INFINITY, f64::NEG_INFINITY);
        let (mut p_min, mut p_max) = (f64::INFINITY, f64::NEG_INFINITY);
        let mut roll_max: f64 = 0.0;
        for s in 0..40 {
            let mut rng = Rng::for_stream(9, &[3, s]);
            let path = StagingPath::random(&mut rng, 5.0);
            for im in 0..params.images {
                let (h, p, r) = camera_pose(&path.world_to_camera(im, params.images));
                assert!((0.3 - 1e-9..=2.5 + 1e-9).contains(&h), "height {h}");
                assert!((-1e-9..=25.0 + 1e-9).contains(&p), "pitch {p}");
                assert!(r.abs() <= MAX_ROLL_DEG + 0.3, "roll {r}");
                h_min = h_min.min(h);
                h_max = h_max.max(h);
                p_min = p_min.min(p);
                p_max = p_max.max(p);
                roll_max = roll_max.max(r.abs());
            }
        }
        // Forty draws spread over the ranges, not bunched in one corner.
        assert!(h_min < 0.6 && h_max > 2.2, "{h_min} {h_max}");
        assert!(p_min < 4.0 && p_max > 21.0, "{p_min} {p_max}");
        assert!(roll_max > 1.0, "{roll_max}");
    }

    #[test]
    fn the_path_turns_and_crosses_the_hall_diagonally() {
        let mut turning = 0;
        for s in 0..20 {
            let mut rng = Rng::for_stream(2, &[3, s]);
            let path = StagingPath::random(&mut rng, 10.0);
            let (_, h0) = path.pose_at(0.0);
            let (_, h1) = path.pose_at(10.0);
            // Diagonal: 20-70 degrees off the hall's axes.
            let off = h0.rem_euclid(std::f64::consts::FRAC_PI_2).to_degrees();
            assert!((20.0..=70.0).contains(&off), "{off}");
            if (h1 - h0).abs() > 5f64.to_radians() {
                turning += 1;
            }
            // The arc is continuous with the straight part.
            let (a, _) = path.pose_at(path.turn_at_m - 1e-6);
            let (b, _) = path.pose_at(path.turn_at_m + 1e-6);
            assert!((a[0] - b[0]).hypot(a[1] - b[1]) < 1e-5);
            let (c, _) = path.pose_at(10.0);
            assert!(c[0].hypot(c[1]) <= 10.0 + 1e-9);
        }
        assert!(turning >= 5, "{turning}");
    }

    #[test]
    fn pallet_stacks_hold_one_to_four_and_every_height_occurs() {
        let params = LayoutParams { images: 20 };
        let mut seen = [0usize; 5];
        for s in 0..8 {
            let scene = build_staging_scene(21, s, &params);
            // Pallets of one stack share their footprint centre (within the 15 mm jitter).
            let mut stacks: Vec<([f64; 2], usize)> = Vec::new();
            for inst in &scene.instances {
                if inst.kind.class() != ModelClass::Pallet {
                    continue;
                }
                let c = inst.model_to_world.t;
                match stacks
                    .iter_mut()
                    .find(|(p, _)| (p[0] - c[0]).hypot(p[1] - c[1]) < 0.15)
                {
                    Some((_, n)) => *n += 1,
                    None => stacks.push(([c[0], c[1]], 1)),
                }
            }
            for (_, n) in stacks {
                assert!((1..=4).contains(&n), "a stack of {n}");
                seen[n] += 1;
            }
        }
        assert!(seen[1..].iter().all(|&n| n > 0), "{seen:?}");
    }

    #[test]
    fn every_size_of_every_class_occurs() {
        let params = LayoutParams { images: 20 };
        let mut kinds: Vec<ModelKind> = Vec::new();
        for s in 0..12 {
            for i in build_staging_scene(4, s, &params).instances {
                if !kinds.contains(&i.kind) {
                    kinds.push(i.kind);
                }
            }
        }
        for (k, _) in STANDARD_SIZES {
            assert!(kinds.contains(&k), "{k:?} never placed");
        }
    }

    #[test]
    fn objects_stand_off_the_path_within_reach() {
        let params = LayoutParams { images: 20 };
        for s in 0..4 {
            let scene = build_staging_scene(8, s, &params);
            let corridor = Corridor::new(&staging_path(&scene));
            for inst in &scene.instances {
                let c = inst.model_to_world.t;
                let d = corridor.distance([c[0], c[1]]);
                // Loads on forks stand a little past their carrier's centre.
                assert!(
                    (0.9..=MAX_DISTANCE_M + 1.5).contains(&d),
                    "{:?} at {d}",
                    inst.kind
                );
            }
        }
    }

    #[test]
    fn ground_truth_boxes_are_their_models_boxes() {
        let params = LayoutParams { images: 6 };
        let mut gen = FrameGenerator::new(160, 120, SensorKind::Ideal);
        let mut checked = 0;
        for s in 0..3 {
            let scene = build_staging_scene(13, s, &params);
            for inst in &scene.instances {
                let (min, size) = inst.kind.model_box();
                let (lo, hi) = scene.world.group_bounds(inst.group).unwrap();
                // The model box's corners in the world, and their bounds.
                let mut blo = [f64::INFINITY; 3];
                let mut bhi = [f64::NEG_INFINITY; 3];
                for k in 0..8 {
                    let p = [0, 1, 2].map(|i| min[i] + if k >> i & 1 == 1 { size[i] } else { 0.0 });
                    let w = inst.model_to_world.apply(p);
                    for i in 0..3 {
                        blo[i] = blo[i].min(w[i]);
                        bhi[i] = bhi[i].max(w[i]);
                    }
                }
                let tight = !matches!(
                    inst.kind.class(),
                    ModelClass::Forklift | ModelClass::PalletTruck
                );
                for i in 0..3 {
                    assert!(lo[i] >= blo[i] - 1e-6 && hi[i] <= bhi[i] + 1e-6, "{inst:?}");
                    if tight {
                        assert!((lo[i] - blo[i]).abs() < 1e-6, "{inst:?}");
                        assert!((hi[i] - bhi[i]).abs() < 1e-6, "{inst:?}");
                    }
                }
            }
            for im in 0..params.images {
                gen.generate(&scene, im, params.images, &mut Rng::new(1));
                let cam = gen.world_to_camera;
                for g in &gen.gt {
                    let inst = &scene.instances[g.instance];
                    assert_eq!(g.obj_id, inst.kind.obj_id());
                    let m2c = cam.compose(&inst.model_to_world);
                    for i in 0..3 {
                        assert!((g.t_m2c_mm[i] - m2c.t[i] * 1000.0).abs() < 1e-6);
                        for j in 0..3 {
                            assert!((g.r_m2c[3 * i + j] - m2c.r[i][j]).abs() < 1e-9);
                        }
                    }
                    checked += 1;
                }
            }
        }
        assert!(checked > 50, "{checked}");
    }

    #[test]
    fn same_seed_same_scene_other_seed_other_scene() {
        let params = LayoutParams { images: 10 };
        let a = build_staging_scene(3, 1, &params);
        let b = build_staging_scene(3, 1, &params);
        let c = build_staging_scene(4, 1, &params);
        assert_eq!(a.instances, b.instances);
        assert_eq!(a.path, b.path);
        assert_eq!(a.world.box_count(), b.world.box_count());
        assert_ne!(a.instances, c.instances);
        // And not the aisle family's scene of the same seed.
        let aisle = crate::synth::scene::build_scene(3, 1, &params);
        assert_ne!(a.instances, aisle.instances);
    }
}
