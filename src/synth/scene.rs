//! One synthetic warehouse scene: its layout (hall, racking, floor objects, stacks, distractors),
//! the ground-truth instances in it, and the camera path a robot drives through it.
//!
//! World frame: metres, Z up, the floor at Z = 0; the robot drives along +X down the middle of an
//! aisle (Y = 0) lined with pallet racking. Objects are placed on the aisle floor without
//! overlapping each other or the robot's corridor, with random yaw about Z; pallets and KLTs are
//! stacked; forklifts and pallet trucks sometimes carry a loaded pallet; rack levels hold loaded
//! pallets, stillages and cardboard. Everything is drawn from one seeded [`Rng`] stream per scene.

use super::model::{self, Distractor, Look, Material, ModelKind, Part};
use super::render::{Lighting, Rigid, World};
use super::rng::Rng;

/// A ground-truth instance in a scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Instance {
    pub kind: ModelKind,
    /// Places the model frame in the world.
    pub model_to_world: Rigid,
    /// The instance's render group in [`Scene::world`].
    pub group: usize,
    /// World-frame velocity, m/s: zero for everything but [`Scene::movers`] while they drive
    /// (see [`Scene::set_time`]).
    pub velocity_mps: [f64; 3],
}

/// The camera path of one scene, by family.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CameraPath {
    /// A robot driving along an aisle (`aisle` family).
    Aisle(AislePath),
    /// A robot crossing a staging hall on a turning path (`staging` family).
    Staging(super::staging::StagingPath),
}

impl CameraPath {
    /// The world-to-camera transform (OpenCV camera frame) for image `index` of `count`.
    pub fn world_to_camera(&self, index: usize, count: usize) -> Rigid {
        match self {
            CameraPath::Aisle(p) => p.world_to_camera(index, count),
            CameraPath::Staging(p) => p.world_to_camera(index, count),
        }
    }

    /// How far along the path image `index` of `count` is taken, metres (the images are
    /// evenly spaced along the path).
    pub fn distance_m(&self, index: usize, count: usize) -> f64 {
        let length_m = match self {
            CameraPath::Aisle(p) => p.length_m,
            CameraPath::Staging(p) => p.length_m(),
        };
        if count > 1 {
            length_m * index as f64 / (count - 1) as f64
        } else {
            0.0
        }
    }
}

/// The camera path of an `aisle` scene: a robot driving along the aisle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AislePath {
    length_m: f64,
    y0: f64,
    wobble_m: f64,
    wobble_period_m: f64,
    wobble_phase: f64,
    pan_rad: f64,
    pan_period_m: f64,
    pan_phase: f64,
    height_m: f64,
    pitch_rad: f64,
}

impl AislePath {
    fn random(rng: &mut Rng, length_m: f64) -> Self {
        let wobble_m = rng.range(0.0, 0.35);
        Self {
            length_m,
            y0: rng.range(-0.15, 0.15),
            wobble_m,
            wobble_period_m: rng.range(6.0, 12.0),
            wobble_phase: rng.range(0.0, std::f64::consts::TAU),
            pan_rad: rng.range(0.05, 0.45),
            pan_period_m: rng.range(3.0, 8.0),
            pan_phase: rng.range(0.0, std::f64::consts::TAU),
            height_m: rng.range(0.5, 1.5),
            pitch_rad: rng.range(2.0, 12.0).to_radians(),
        }
    }

    /// The world-to-camera transform (OpenCV camera frame) for image `index` of `count`.
    pub fn world_to_camera(&self, index: usize, count: usize) -> Rigid {
        let s = if count > 1 {
            self.length_m * index as f64 / (count - 1) as f64
        } else {
            0.0
        };
        let tau = std::f64::consts::TAU;
        let wk = tau / self.wobble_period_m;
        let y = self.y0 + self.wobble_m * (wk * s + self.wobble_phase).sin();
        let dy_ds = self.wobble_m * wk * (wk * s + self.wobble_phase).cos();
        let pk = tau / self.pan_period_m;
        let yaw = dy_ds.atan() + self.pan_rad * (pk * s + self.pan_phase).sin();
        let pitch = self.pitch_rad + 0.03 * (1.7 * s).sin();
        let z = self.height_m + 0.01 * (2.3 * s).sin();
        look_from([s, y, z], yaw, pitch)
    }
}

/// The world-to-camera transform of a camera at `pos` heading `yaw` (about world Z, 0 = +X)
/// and tilted down by `pitch`.
pub fn look_from(pos: [f64; 3], yaw: f64, pitch: f64) -> Rigid {
    let (sy, cy) = yaw.sin_cos();
    let (sp, cp) = pitch.sin_cos();
    let fwd = [cy * cp, sy * cp, -sp];
    let right = [sy, -cy, 0.0];
    // down = forward x right, so that right x down = forward (OpenCV, right-handed).
    let down = [
        fwd[1] * right[2] - fwd[2] * right[1],
        fwd[2] * right[0] - fwd[0] * right[2],
        fwd[0] * right[1] - fwd[1] * right[0],
    ];
    let r = [right, down, fwd];
    let rot = Rigid { r, t: [0.0; 3] };
    let t = rot.rotate(pos).map(|v| -v);
    Rigid { r, t }
}

/// A generated scene.
#[derive(Debug, Clone)]
pub struct Scene {
    pub world: World,
    pub instances: Vec<Instance>,
    pub path: CameraPath,
    /// The light the world's shading was baked with (for objects added later).
    pub light: Lighting,
    /// The instances that drive (see [`super::motion`]), at their time-0 poses.
    pub movers: Vec<Mover>,
}

/// A ground-truth instance that stands, drives in a straight line at constant velocity from
/// `drive_s.0` to `drive_s.1` seconds after the scene's start, and stands again.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mover {
    /// Index into [`Scene::instances`].
    pub instance: usize,
    /// Its model-to-world transform before it drives.
    pub start: Rigid,
    /// World-frame velocity while it drives, m/s.
    pub velocity_mps: [f64; 3],
    /// When it starts and stops, seconds.
    pub drive_s: (f64, f64),
}

impl Mover {
    /// Where its model frame is, and its velocity, at `time_s`.
    pub fn at(&self, time_s: f64) -> ([f64; 3], [f64; 3]) {
        let (t0, t1) = self.drive_s;
        let s = time_s.clamp(t0, t1.max(t0)) - t0;
        let p = std::array::from_fn(|i| self.start.t[i] + self.velocity_mps[i] * s);
        let v = if (t0..t1).contains(&time_s) {
            self.velocity_mps
        } else {
            [0.0; 3]
        };
        (p, v)
    }
}

impl Scene {
    /// Moves every [`Mover`] to where it is `time_s` seconds after the scene's start, with its
    /// velocity then.
    pub fn set_time(&mut self, time_s: f64) {
        for m in &self.movers {
            let Some(inst) = self.instances.get_mut(m.instance) else {
                continue;
            };
            let (to, v) = m.at(time_s);
            let d: [f64; 3] = std::array::from_fn(|i| to[i] - inst.model_to_world.t[i]);
            self.world.translate_group(inst.group, d);
            inst.model_to_world.t = to;
            inst.velocity_mps = v;
        }
    }
}

/// An oriented rectangle on the floor: centre, half extents, yaw.
#[derive(Debug, Clone, Copy)]
pub(super) struct Footprint {
    pub(super) c: [f64; 2],
    pub(super) half: [f64; 2],
    pub(super) yaw: f64,
}

impl Footprint {
    pub(super) fn axes(&self) -> [[f64; 2]; 2] {
        let (s, c) = self.yaw.sin_cos();
        [[c, s], [-s, c]]
    }

    /// Separating-axis test with a `margin` around both.
    pub(super) fn overlaps(&self, other: &Footprint, margin: f64) -> bool {
        let (a, b) = (self.axes(), other.axes());
        let d = [other.c[0] - self.c[0], other.c[1] - self.c[1]];
        for axis in a.iter().chain(b.iter()) {
            let proj = |f: &Footprint, ax: &[[f64; 2]; 2]| {
                f.half[0] * (ax[0][0] * axis[0] + ax[0][1] * axis[1]).abs()
                    + f.half[1] * (ax[1][0] * axis[0] + ax[1][1] * axis[1]).abs()
            };
            let dist = (d[0] * axis[0] + d[1] * axis[1]).abs();
            if dist > proj(self, &a) + proj(other, &b) + margin {
                return false;
            }
        }
        true
    }
}

pub(super) struct Builder<'a> {
    pub(super) rng: &'a mut Rng,
    pub(super) light: Lighting,
    pub(super) world: World,
    pub(super) instances: Vec<Instance>,
}

impl Builder<'_> {
    pub(super) fn instance(&mut self, kind: ModelKind, look: &Look, model_to_world: Rigid) {
        // More than 65534 instances would overflow the id buffer; scenes hold a few hundred.
        let Ok(id) = u16::try_from(self.instances.len() + 1) else {
            return;
        };
        let parts = kind.parts(look);
        let group = self
            .world
            .add_object(&parts, &model_to_world, id, &self.light);
        self.instances.push(Instance {
            kind,
            model_to_world,
            group,
            velocity_mps: [0.0; 3],
        });
    }

    pub(super) fn clutter(&mut self, parts: &[Part], model_to_world: Rigid) {
        self.world
            .add_object(parts, &model_to_world, 0, &self.light);
    }

    /// A pallet at `pose` with a random load on top: nothing, cardboard, or a layer or two of
    /// KLTs (when `klts`). `max_load_m` bounds the load's height.
    fn loaded_pallet(&mut self, pose: Rigid, max_load_m: f64, klts: bool) {
        let look = Look::random(ModelKind::Pallet, self.rng);
        self.instance(ModelKind::Pallet, &look, pose);
        let top = pose.compose(&Rigid::yaw_translation(0.0, [0.0, 0.0, 0.144]));
        let r = self.rng.f64();
        if r < 0.45 && max_load_m > 0.25 {
            let layers = ((max_load_m / 0.35).floor() as usize).clamp(1, 3);
            let parts = model::cardboard_stack(self.rng, [1.2, 0.8], layers);
            self.clutter(&parts, top);
        } else if r < 0.65 && klts && max_load_m > 0.3 {
            self.klt_layers(top, max_load_m);
        }
    }

    /// KLTs on a 1.2 x 0.8 pallet top at `top`: 2 x 2 of 600 x 400 or 3 x 2 of 400 x 300, one
    /// or two layers.
    fn klt_layers(&mut self, top: Rigid, max_h: f64) {
        let (kind, size, nx, ny) = if self.rng.chance(0.6) {
            (ModelKind::Klt6428, [0.6, 0.4, 0.28], 2, 2)
        } else {
            (ModelKind::Klt4322, [0.3, 0.4, 0.22], 4, 2)
        };
        let layers = if max_h > 2.0 * size[2] + 0.05 && self.rng.chance(0.25) {
            2
        } else {
            1
        };
        let look = Look::random(kind, self.rng);
        for layer in 0..layers {
            for i in 0..nx {
                for j in 0..ny {
                    if self.rng.chance(0.12) {
                        continue;
                    }
                    let x = -0.6 + size[0] * (i as f64 + 0.5);
                    let y = -0.4 + size[1] * (j as f64 + 0.5);
                    // The 400 x 300 KLT's length runs along the pallet's width.
                    let yaw = if kind == ModelKind::Klt4322 {
                        std::f64::consts::FRAC_PI_2
                    } else {
                        0.0
                    };
                    let local = Rigid::yaw_translation(
                        yaw + self.rng.normal() * 0.01,
                        [x, y, layer as f64 * size[2]],
                    );
                    self.instance(kind, &look, top.compose(&local));
                }
            }
        }
    }
}

/// A scene family: what kind of place the scenes show and how the camera moves through it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Family {
    /// Pallet-racking aisles driven straight down the middle (the generator since the start; its
    /// output for a seed never changes). Models: obj_ids 1-7.
    #[default]
    Aisle,
    /// Open staging / block-stacking halls crossed on turning paths, with the size spread of
    /// every class (see [`super::staging`]). Models: obj_ids 1-19.
    Staging,
}

impl Family {
    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Family::Aisle => "aisle",
            Family::Staging => "staging",
        }
    }

    /// The models a data set of this family lists in `classes.json` and `models_info.json`.
    pub fn models(self) -> &'static [ModelKind] {
        match self {
            Family::Aisle => &ModelKind::AISLE,
            Family::Staging => &ModelKind::ALL,
        }
    }
}

/// Builds scene number `scene_index` of a data set of `family` with seed `seed`.
pub fn build_family_scene(
    family: Family,
    seed: u64,
    scene_index: u64,
    params: &LayoutParams,
) -> Scene {
    match family {
        Family::Aisle => build_scene(seed, scene_index, params),
        Family::Staging => super::staging::build_staging_scene(seed, scene_index, params),
    }
}

/// Scene size and density knobs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LayoutParams {
    /// Images in the scene: the camera path's length grows with it.
    pub images: usize,
}

/// Builds scene number `scene_index` of an `aisle` data set with seed `seed`.
pub fn build_scene(seed: u64, scene_index: u64, params: &LayoutParams) -> Scene {
    let mut rng = Rng::for_stream(seed, &[1, scene_index]);
    let length_m = (0.25 * params.images as f64).clamp(1.0, 30.0);
    let path = CameraPath::Aisle(AislePath::random(&mut rng, length_m));
    let elevation: f64 = rng.range(45.0, 75.0).to_radians();
    let azimuth: f64 = rng.range(0.0, 360.0).to_radians();
    let key_dir = [
        elevation.cos() * azimuth.cos(),
        elevation.cos() * azimuth.sin(),
        elevation.sin(),
    ];
    let light = Lighting {
        key_dir,
        key: rng.range(0.45, 0.7),
        fill_dir: [-key_dir[0], -key_dir[1], 0.3]
            .map(|v| v / (key_dir[0].hypot(key_dir[1]).hypot(0.3)).max(1e-9)),
        fill: rng.range(0.12, 0.25),
        ambient: rng.range(0.22, 0.38),
    };
    let mut b = Builder {
        rng: &mut rng,
        light,
        world: World::new(),
        instances: Vec::new(),
    };
    let aisle_half = b.rng.range(2.6, 3.6);
    let rack_depth = 1.1;
    let x_min = -4.0;
    let x_max = length_m + 14.0;
    let wall_y = aisle_half + rack_depth + 1.4;
    hall(&mut b, x_min, x_max, wall_y, aisle_half);
    racking(&mut b, x_min + 1.0, x_max - 1.5, aisle_half, rack_depth);
    floor_objects(&mut b, length_m, aisle_half);
    Scene {
        world: b.world,
        instances: b.instances,
        path,
        light,
        movers: Vec::new(),
    }
}

fn hall(b: &mut Builder<'_>, x0: f64, x1: f64, wall_y: f64, aisle_half: f64) {
    let concrete = Material::new(0.5, 0.5, 0.52).scaled(b.rng.range(0.85, 1.1) as f32);
    let wall = Material::new(0.78, 0.78, 0.74);
    let ceiling = Material::new(0.55, 0.56, 0.6);
    let t = 0.3;
    let h = 9.0;
    let parts = [
        Part::cuboid(
            [x0 - t, -wall_y - t, -t],
            [x1 + t, wall_y + t, 0.0],
            concrete,
        ),
        Part::cuboid(
            [x0 - t, -wall_y - t, h],
            [x1 + t, wall_y + t, h + t],
            ceiling,
        ),
        Part::cuboid([x0 - t, -wall_y - t, 0.0], [x0, wall_y + t, h], wall),
        Part::cuboid([x1, -wall_y - t, 0.0], [x1 + t, wall_y + t, h], wall),
        Part::cuboid([x0, -wall_y - t, 0.0], [x1, -wall_y, h], wall.scaled(0.95)),
        Part::cuboid([x0, wall_y, 0.0], [x1, wall_y + t, h], wall.scaled(0.95)),
        // Yellow lane markings along the aisle.
        Part::cuboid(
            [x0, -aisle_half + 0.25, 0.0],
            [x1, -aisle_half + 0.35, 0.002],
            Material::new(0.9, 0.75, 0.1),
        ),
        Part::cuboid(
            [x0, aisle_half - 0.35, 0.0],
            [x1, aisle_half - 0.25, 0.002],
            Material::new(0.9, 0.75, 0.1),
        ),
    ];
    for p in &parts {
        b.clutter(std::slice::from_ref(p), Rigid::IDENTITY);
    }
}

/// Pallet racking on both sides of the aisle, from `x0` to `x1`: uprights every bay, beams at
/// three levels, and the bays' contents.
fn racking(b: &mut Builder<'_>, x0: f64, x1: f64, aisle_half: f64, depth: f64) {
    let upright = Material::new(0.1, 0.28, 0.65);
    let beam = Material::new(0.95, 0.45, 0.08);
    let bay = 2.7;
    let levels = [1.5, 3.0, 4.5];
    let height = 6.0;
    for side in [-1.0f64, 1.0] {
        let y_front = side * aisle_half;
        let y_back = side * (aisle_half + depth);
        let (ylo, yhi) = (y_front.min(y_back), y_front.max(y_back));
        let mut x = x0;
        while x + bay <= x1 {
            let mut frame = Vec::new();
            for yy in [ylo, yhi - 0.08] {
                frame.push(Part::cuboid(
                    [x, yy, 0.0],
                    [x + 0.1, yy + 0.08, height],
                    upright,
                ));
            }
            for k in 0..6 {
                let z = 0.3 + f64::from(k) * 1.0;
                frame.push(Part::bar(
                    [x + 0.05, ylo + 0.08, z],
                    [x + 0.05, yhi - 0.08, z + 0.6],
                    0.03,
                    upright,
                ));
            }
            for &top in &levels {
                for yy in [ylo, yhi - 0.05] {
                    frame.push(Part::cuboid(
                        [x + 0.1, yy, top - 0.12],
                        [x + bay, yy + 0.05, top],
                        beam,
                    ));
                }
            }
            b.clutter(&frame, Rigid::IDENTITY);
            // Contents: three 800 mm slots a level, pallets with their length into the rack.
            for (li, &z) in [0.0].iter().chain(levels.iter()).enumerate() {
                let clear = if li < levels.len() {
                    levels[li] - 0.12 - z - 0.144 - 0.1
                } else {
                    height - z - 0.3
                };
                for slot in 0..3 {
                    let cx = x + 0.1 + 0.45 + slot as f64 * 0.85;
                    let cy = side * (aisle_half + depth / 2.0);
                    let yaw = std::f64::consts::FRAC_PI_2 + b.rng.normal() * 0.015;
                    let pose = Rigid::yaw_translation(
                        yaw,
                        [cx + b.rng.normal() * 0.02, cy + b.rng.normal() * 0.02, z],
                    );
                    // Most rack slots hold cardboard or nothing: labelled objects stand mostly
                    // on the aisle floor, where a robot meets them.
                    let r = b.rng.f64();
                    if r < 0.06 {
                        b.loaded_pallet(pose, clear.min(1.2), false);
                    } else if r < 0.085 {
                        let look = Look::random(ModelKind::Stillage, b.rng);
                        b.instance(ModelKind::Stillage, &look, pose);
                    } else if r < 0.55 {
                        let parts = model::cardboard_stack(b.rng, [0.75, 1.0], 2);
                        b.clutter(&parts, pose);
                    }
                }
            }
            x += bay;
        }
    }
}

/// What stands on the aisle floor.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum FloorKind {
    PalletStack,
    KltStack,
    Stillage,
    PalletTruck,
    Forklift,
    Distractor(Distractor),
}

fn floor_objects(b: &mut Builder<'_>, length_m: f64, aisle_half: f64) {
    let mut placed: Vec<Footprint> = Vec::new();
    // The robot's corridor, kept free up to a metre past the end of the path.
    let corridor = Footprint {
        c: [0.5 * (length_m + 1.0) - 1.0, 0.0],
        half: [0.5 * (length_m + 3.0), 0.95],
        yaw: 0.0,
    };
    // Objects stand up to 7 m past the end of the path (the last image looks that far into the
    // labelled zone), about one every 1.5 m of aisle, in a class mix close to the paper's
    // balanced set (every class about a fifth of the labels).
    let zone_x = (1.0, length_m + 7.0);
    let target = ((zone_x.1 - zone_x.0) * b.rng.range(0.5, 0.8)).round() as usize;
    for _ in 0..target {
        let r = b.rng.f64();
        let kind = if r < 0.16 {
            FloorKind::PalletStack
        } else if r < 0.32 {
            FloorKind::KltStack
        } else if r < 0.47 {
            FloorKind::Stillage
        } else if r < 0.65 {
            FloorKind::PalletTruck
        } else if r < 0.83 {
            FloorKind::Forklift
        } else {
            FloorKind::Distractor(*b.rng.pick(&Distractor::ALL))
        };
        let half = match kind {
            FloorKind::PalletStack | FloorKind::Stillage => [0.6, 0.4],
            FloorKind::KltStack => [0.6, 0.4],
            FloorKind::PalletTruck => [0.8, 0.4],
            FloorKind::Forklift => [1.8, 0.6],
            FloorKind::Distractor(Distractor::Transporter) => [0.5, 0.35],
            FloorKind::Distractor(Distractor::CardboardStack) => [0.4, 0.3],
            FloorKind::Distractor(_) => [0.3, 0.3],
        };
        for _attempt in 0..30 {
            let yaw = if b.rng.chance(0.5) {
                f64::from(b.rng.int(0, 3) as u32) * std::f64::consts::FRAC_PI_2
                    + b.rng.normal() * 0.05
            } else {
                b.rng.range(0.0, std::f64::consts::TAU)
            };
            let c = [
                b.rng.range(zone_x.0, zone_x.1),
                b.rng.range(-aisle_half + 0.2, aisle_half - 0.2),
            ];
            let fp = Footprint { c, half, yaw };
            // Inside the aisle: the rotated footprint's reach in Y stays off the racks.
            let ax = fp.axes();
            let reach_y = half[0] * ax[0][1].abs() + half[1] * ax[1][1].abs();
            if c[1].abs() + reach_y > aisle_half - 0.05 {
                continue;
            }
            if fp.overlaps(&corridor, 0.0) || placed.iter().any(|p| fp.overlaps(p, 0.15)) {
                continue;
            }
            placed.push(fp);
            place_floor_object(b, kind, Rigid::yaw_translation(yaw, [c[0], c[1], 0.0]));
            break;
        }
    }
}

fn place_floor_object(b: &mut Builder<'_>, kind: FloorKind, pose: Rigid) {
    match kind {
        FloorKind::PalletStack => {
            let n = *b.rng.pick(&[1, 1, 1, 1, 2, 2, 3, 4]);
            for k in 0..n {
                let local = Rigid::yaw_translation(
                    b.rng.normal() * 0.02,
                    [
                        b.rng.normal() * 0.015,
                        b.rng.normal() * 0.015,
                        0.144 * k as f64,
                    ],
                );
                let p = pose.compose(&local);
                if k + 1 == n {
                    b.loaded_pallet(p, 1.0, true);
                } else {
                    let look = Look::random(ModelKind::Pallet, b.rng);
                    b.instance(ModelKind::Pallet, &look, p);
                }
            }
        }
        FloorKind::KltStack => {
            let (kind, size) = *b.rng.pick(&[
                (ModelKind::Klt6428, [0.6, 0.4, 0.28]),
                (ModelKind::Klt4322, [0.4, 0.3, 0.22]),
                (ModelKind::Klt3215, [0.3, 0.2, 0.147]),
            ]);
            let columns = b.rng.int(1, 2);
            let look = Look::random(kind, b.rng);
            for col in 0..columns {
                let n = b.rng.int(1, 4);
                let y = if columns == 2 {
                    (col as f64 - 0.5) * (size[1] + 0.01)
                } else {
                    0.0
                };
                for k in 0..n {
                    let local = Rigid::yaw_translation(
                        b.rng.normal() * 0.02,
                        [b.rng.normal() * 0.01, y, size[2] * k as f64],
                    );
                    b.instance(kind, &look, pose.compose(&local));
                }
            }
        }
        FloorKind::Stillage => {
            let n = if b.rng.chance(0.3) { 2 } else { 1 };
            for k in 0..n {
                let look = Look::random(ModelKind::Stillage, b.rng);
                let local =
                    Rigid::yaw_translation(b.rng.normal() * 0.01, [0.0, 0.0, 0.97 * k as f64]);
                b.instance(ModelKind::Stillage, &look, pose.compose(&local));
            }
        }
        FloorKind::PalletTruck => {
            let look = Look::random(ModelKind::PalletTruck, b.rng);
            b.instance(ModelKind::PalletTruck, &look, pose);
            if b.rng.chance(0.35) {
                // A pallet on the forks: the forks run between its bottom boards.
                let forks = ModelKind::PalletTruck.raw_to_model([0.62, 0.0, 0.0]);
                let local = Rigid::yaw_translation(0.0, forks);
                b.loaded_pallet(pose.compose(&local), 1.0, true);
            }
        }
        FloorKind::Forklift => {
            let look = Look::random(ModelKind::Forklift, b.rng);
            b.instance(ModelKind::Forklift, &look, pose);
            if look.fork_lift_m >= 0.1 && b.rng.chance(0.7) {
                // A pallet on the forks, entered from its long side: its cross boards rest on the
                // blades and its bottom boards pass under them.
                let at = ModelKind::Forklift.raw_to_model([0.5, 0.0, look.fork_lift_m - 0.055]);
                let local = Rigid::yaw_translation(std::f64::consts::FRAC_PI_2, at);
                b.loaded_pallet(pose.compose(&local), 0.9, true);
            }
        }
        FloorKind::Distractor(d) => {
            let parts = d.parts(b.rng);
            b.clutter(&parts, pose);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn footprints_overlap_by_separating_axes() {
        let a = Footprint {
            c: [0.0, 0.0],
            half: [1.0, 0.5],
            yaw: 0.0,
        };
        let b = Footprint {
            c: [2.2, 0.0],
            half: [1.0, 0.5],
            yaw: 0.0,
        };
        assert!(!a.overlaps(&b, 0.1));
        assert!(a.overlaps(&b, 0.3));
        let c = Footprint {
            c: [1.6, 1.1],
            half: [1.0, 0.1],
            yaw: std::f64::consts::FRAC_PI_4,
        };
        assert!(a.overlaps(&c, 0.0));
    }

    #[test]
    fn camera_looks_forward_and_down_at_robot_height() {
        let cam = look_from([1.0, 2.0, 1.0], 0.0, 10f64.to_radians());
        // A point ahead on the floor is in front of the camera, below the centre.
        let p = cam.apply([5.0, 2.0, 0.0]);
        assert!(p[2] > 3.0 && p[1] > 0.0 && p[0].abs() < 1e-9, "{p:?}");
        // A point to the robot's right appears at positive camera X.
        let q = cam.apply([5.0, 1.0, 1.0]);
        assert!(q[0] > 0.0, "{q:?}");
        let world = cam.inverse().apply([0.0; 3]);
        assert!((world[0] - 1.0).abs() < 1e-12 && (world[2] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn aisle_cameras_stay_within_the_family_ranges() {
        // Height 0.5-1.5 m and pitch 2-12 degrees a scene, bobbing by 1 cm and 0.03 rad.
        let images = 20;
        for s in 0..30 {
            let scene = build_scene(6, s, &LayoutParams { images });
            for im in 0..images {
                let cam = scene.path.world_to_camera(im, images);
                let z = cam.inverse().apply([0.0; 3])[2];
                let pitch = (-cam.r[2][2]).asin().to_degrees();
                assert!((0.49..=1.51).contains(&z), "{z}");
                assert!((2.0 - 1.72..=12.0 + 1.72).contains(&pitch), "{pitch}");
                // No roll: the camera's X axis is horizontal.
                assert!(cam.r[0][2].abs() < 1e-12);
            }
        }
    }

    #[test]
    fn scenes_are_deterministic_and_have_every_class() {
        let params = LayoutParams { images: 40 };
        let a = build_scene(5, 0, &params);
        let b = build_scene(5, 0, &params);
        assert_eq!(a.instances, b.instances);
        assert_eq!(a.world.box_count(), b.world.box_count());
        let mut kinds: Vec<&str> = Vec::new();
        for s in 0..4 {
            for i in build_scene(5, s, &params).instances {
                if !kinds.contains(&i.kind.class_name()) {
                    kinds.push(i.kind.class_name());
                }
            }
        }
        assert_eq!(kinds.len(), 5, "{kinds:?}");
    }
}
