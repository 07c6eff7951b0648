//! The objects of a synthetic warehouse, built from boxes at real dimensions, in their model
//! frames: the five LOCO classes (EUR pallet, small load carriers, wire-mesh stillage, pallet
//! truck, counterbalance forklift) and distractors without ground truth.
//!
//! Model frames: X along the object's length (for the forklift and the pallet truck, towards the
//! fork tips), Y along its width, Z up; the origin is the centre of the footprint on the floor, so
//! the model box is `[-L/2, -W/2, 0] + [L, W, H]`. Every part lies inside that box, and the box
//! is tight (the parts reach all six faces), so `models_info.json` states the real outer size.

use super::rng::Rng;

/// A surface colour: diffuse RGB albedo in `[0, 1]`. Its luminance also stands for the surface's
/// near-infrared reflectivity, which the time-of-flight sensor model uses for dropouts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Material {
    pub rgb: [f32; 3],
}

impl Material {
    pub const fn new(r: f32, g: f32, b: f32) -> Self {
        Self { rgb: [r, g, b] }
    }

    /// Luminance in `[0, 1]`.
    pub fn luminance(&self) -> f32 {
        0.299 * self.rgb[0] + 0.587 * self.rgb[1] + 0.114 * self.rgb[2]
    }

    /// The colour scaled by `f` (clamped to `[0, 1]`), for per-instance variation.
    pub fn scaled(&self, f: f32) -> Self {
        Self {
            rgb: self.rgb.map(|c| (c * f).clamp(0.0, 1.0)),
        }
    }
}

/// A box part: centre, unit axes (the columns of its rotation) and half extents along them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Part {
    pub center: [f64; 3],
    pub axes: [[f64; 3]; 3],
    pub half: [f64; 3],
    pub material: Material,
}

const IDENTITY_AXES: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

impl Part {
    /// An axis-aligned part from its corners.
    pub fn cuboid(min: [f64; 3], max: [f64; 3], material: Material) -> Self {
        Self {
            center: [0, 1, 2].map(|i| 0.5 * (min[i] + max[i])),
            axes: IDENTITY_AXES,
            half: [0, 1, 2].map(|i| 0.5 * (max[i] - min[i]).abs()),
            material,
        }
    }

    /// A part rotated by `angle` about the Z axis (yaw).
    pub fn yawed(center: [f64; 3], size: [f64; 3], angle: f64, material: Material) -> Self {
        let (s, c) = angle.sin_cos();
        Self {
            center,
            axes: [[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]],
            half: size.map(|v| 0.5 * v),
            material,
        }
    }

    /// A thin bar from `a` to `b` with a square cross-section of side `thickness`, its
    /// cross-section axes chosen so that one lies in the horizontal plane.
    pub fn bar(a: [f64; 3], b: [f64; 3], thickness: f64, material: Material) -> Self {
        let d = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt().max(1e-9);
        let x = d.map(|v| v / len);
        // A horizontal axis perpendicular to the bar (Y when the bar is vertical).
        let h = (x[0] * x[0] + x[1] * x[1]).sqrt();
        let y = if h > 1e-9 {
            [-x[1] / h, x[0] / h, 0.0]
        } else {
            [0.0, 1.0, 0.0]
        };
        let z = [
            x[1] * y[2] - x[2] * y[1],
            x[2] * y[0] - x[0] * y[2],
            x[0] * y[1] - x[1] * y[0],
        ];
        Self {
            center: [0, 1, 2].map(|i| 0.5 * (a[i] + b[i])),
            axes: [x, y, z],
            half: [0.5 * len, 0.5 * thickness, 0.5 * thickness],
            material,
        }
    }

    /// The eight corners.
    pub fn corners(&self) -> [[f64; 3]; 8] {
        let mut out = [[0.0; 3]; 8];
        for (k, o) in out.iter_mut().enumerate() {
            let s = [
                if k & 1 == 0 { -1.0 } else { 1.0 },
                if k & 2 == 0 { -1.0 } else { 1.0 },
                if k & 4 == 0 { -1.0 } else { 1.0 },
            ];
            for (i, oi) in o.iter_mut().enumerate() {
                *oi = self.center[i]
                    + s[0] * self.half[0] * self.axes[0][i]
                    + s[1] * self.half[1] * self.axes[1][i]
                    + s[2] * self.half[2] * self.axes[2][i];
            }
        }
        out
    }
}

/// The axis-aligned bounds `(min, max)` of some parts; `None` for no parts.
pub fn bounds(parts: &[Part]) -> Option<([f64; 3], [f64; 3])> {
    let mut it = parts.iter().flat_map(|p| p.corners());
    let first = it.next()?;
    let (mut lo, mut hi) = (first, first);
    for c in it {
        for i in 0..3 {
            lo[i] = lo[i].min(c[i]);
            hi[i] = hi[i].max(c[i]);
        }
    }
    Some((lo, hi))
}

/// Moves parts so that their bounds are centred on X and Y and start at Z = 0.
fn recentre(parts: &mut [Part]) {
    if let Some((lo, hi)) = bounds(parts) {
        shift(parts, [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), lo[2]]);
    }
}

/// Moves parts by `-off`.
fn shift(parts: &mut [Part], off: [f64; 3]) {
    for p in parts.iter_mut() {
        for (c, o) in p.center.iter_mut().zip(off) {
            *c -= o;
        }
    }
}

/// A ground-truth model: one BOP `obj_id`. A model has one size; a class with several standard
/// sizes has one model per size (obj_ids 8 and up: the `staging` family's size spread).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum ModelKind {
    /// A counterbalance forklift about 3.55 x 1.16 x 2.2 m (forks included).
    Forklift,
    /// A EUR (EPAL 1) pallet 1200 x 800 x 144 mm.
    Pallet,
    /// A hand pallet truck with 1150 mm forks.
    PalletTruck,
    /// A small load carrier (KLT) 600 x 400 x 280 mm.
    Klt6428,
    /// A wire-mesh stillage 1200 x 800 x 970 mm.
    Stillage,
    /// KLT 400 x 300 x 220 mm.
    Klt4322,
    /// KLT 300 x 200 x 147 mm.
    Klt3215,
    /// An ISO / EUR 2 industrial pallet 1200 x 1000 x 144 mm.
    PalletEur2,
    /// A half pallet (EUR 6) 800 x 600 x 144 mm.
    PalletHalf,
    /// VDA KLT 600 x 400 x 147 mm.
    Klt6415,
    /// VDA KLT 400 x 300 x 280 mm.
    Klt4328,
    /// VDA KLT 400 x 300 x 147 mm.
    Klt4315,
    /// A hand pallet truck with short 800 mm forks (for half pallets), a slimmer handle.
    PalletTruckShort,
    /// An electric pedestrian pallet truck: 1150 mm forks, a tall power unit and a tiller.
    PalletTruckElectric,
    /// A wire-mesh stillage 1200 x 1000 x 970 mm.
    Stillage1210,
    /// A wire-mesh stillage 1240 x 835 x 970 mm.
    Stillage1208,
    /// A low wire-mesh stillage 1200 x 800 x 600 mm.
    StillageLow,
    /// A compact counterbalance forklift 2.3 x 1.0 x 2.1 m (forks and overhead guard included).
    ForkliftCompact,
    /// A large counterbalance forklift 3.2 x 1.2 x 2.3 m.
    ForkliftLarge,
}

/// The standard sizes the `staging` family's models are built at, `(kind, [L, W, H] metres)`:
/// the table [`ModelKind::model_box`] is checked against.
/// The forklifts' and pallet trucks' lengths and heights follow from their forks, mast or guard
/// and handle; they are stated here to the millimetre.
pub const STANDARD_SIZES: [(ModelKind, [f64; 3]); 19] = [
    (ModelKind::Forklift, [3.55, 1.16, 2.2]),
    (ModelKind::PalletTruck, [1.615, 0.56, 1.298]),
    (ModelKind::Pallet, [1.2, 0.8, 0.144]),
    (ModelKind::PalletEur2, [1.2, 1.0, 0.144]),
    (ModelKind::PalletHalf, [0.8, 0.6, 0.144]),
    (ModelKind::Klt6428, [0.6, 0.4, 0.28]),
    (ModelKind::Klt6415, [0.6, 0.4, 0.147]),
    (ModelKind::Klt4328, [0.4, 0.3, 0.28]),
    (ModelKind::Klt4322, [0.4, 0.3, 0.22]),
    (ModelKind::Klt4315, [0.4, 0.3, 0.147]),
    (ModelKind::Klt3215, [0.3, 0.2, 0.147]),
    (ModelKind::Stillage, [1.2, 0.8, 0.97]),
    (ModelKind::Stillage1210, [1.2, 1.0, 0.97]),
    (ModelKind::Stillage1208, [1.24, 0.835, 0.97]),
    (ModelKind::StillageLow, [1.2, 0.8, 0.6]),
    (ModelKind::ForkliftCompact, [2.3, 1.0, 2.1]),
    (ModelKind::ForkliftLarge, [3.2, 1.2, 2.3]),
    (ModelKind::PalletTruckShort, [1.08, 0.5, 1.289]),
    (ModelKind::PalletTruckElectric, [1.733, 0.72, 1.348]),
];

/// The LOCO class of a model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelClass {
    Forklift,
    Pallet,
    PalletTruck,
    SmallLoadCarrier,
    Stillage,
}

impl ModelKind {
    /// Every model in `obj_id` order.
    pub const ALL: [ModelKind; 19] = [
        ModelKind::Forklift,
        ModelKind::Pallet,
        ModelKind::PalletTruck,
        ModelKind::Klt6428,
        ModelKind::Stillage,
        ModelKind::Klt4322,
        ModelKind::Klt3215,
        ModelKind::PalletEur2,
        ModelKind::PalletHalf,
        ModelKind::Klt6415,
        ModelKind::Klt4328,
        ModelKind::Klt4315,
        ModelKind::PalletTruckShort,
        ModelKind::PalletTruckElectric,
        ModelKind::Stillage1210,
        ModelKind::Stillage1208,
        ModelKind::StillageLow,
        ModelKind::ForkliftCompact,
        ModelKind::ForkliftLarge,
    ];

    /// The models of the `aisle` family (obj_ids 1-7), the ones its `classes.json` and
    /// `models_info.json` list.
    pub const AISLE: [ModelKind; 7] = [
        ModelKind::Forklift,
        ModelKind::Pallet,
        ModelKind::PalletTruck,
        ModelKind::Klt6428,
        ModelKind::Stillage,
        ModelKind::Klt4322,
        ModelKind::Klt3215,
    ];

    /// The BOP object id: 1-5 are the LOCO classes in [`crate::detections::LOCO_CLASSES`] order
    /// (the 600 x 400 KLT stands for `small_load_carrier`); 6 and 7 are the other KLT sizes of the
    /// `aisle` family; 8-19 the other standard sizes, in [`ModelKind::ALL`] order.
    pub fn obj_id(self) -> u32 {
        match self {
            ModelKind::Forklift => 1,
            ModelKind::Pallet => 2,
            ModelKind::PalletTruck => 3,
            ModelKind::Klt6428 => 4,
            ModelKind::Stillage => 5,
            ModelKind::Klt4322 => 6,
            ModelKind::Klt3215 => 7,
            ModelKind::PalletEur2 => 8,
            ModelKind::PalletHalf => 9,
            ModelKind::Klt6415 => 10,
            ModelKind::Klt4328 => 11,
            ModelKind::Klt4315 => 12,
            ModelKind::PalletTruckShort => 13,
            ModelKind::PalletTruckElectric => 14,
            ModelKind::Stillage1210 => 15,
            ModelKind::Stillage1208 => 16,
            ModelKind::StillageLow => 17,
            ModelKind::ForkliftCompact => 18,
            ModelKind::ForkliftLarge => 19,
        }
    }

    /// The model's class.
    pub fn class(self) -> ModelClass {
        match self {
            ModelKind::Forklift | ModelKind::ForkliftCompact | ModelKind::ForkliftLarge => {
                ModelClass::Forklift
            }
            ModelKind::Pallet | ModelKind::PalletEur2 | ModelKind::PalletHalf => ModelClass::Pallet,
            ModelKind::PalletTruck
            | ModelKind::PalletTruckShort
            | ModelKind::PalletTruckElectric => ModelClass::PalletTruck,
            ModelKind::Klt6428
            | ModelKind::Klt4322
            | ModelKind::Klt3215
            | ModelKind::Klt6415
            | ModelKind::Klt4328
            | ModelKind::Klt4315 => ModelClass::SmallLoadCarrier,
            ModelKind::Stillage
            | ModelKind::Stillage1210
            | ModelKind::Stillage1208
            | ModelKind::StillageLow => ModelClass::Stillage,
        }
    }

    /// The LOCO class name.
    pub fn class_name(self) -> &'static str {
        use crate::detections::LOCO_CLASSES;
        match self.class() {
            ModelClass::Forklift => LOCO_CLASSES[0],
            ModelClass::Pallet => LOCO_CLASSES[1],
            ModelClass::PalletTruck => LOCO_CLASSES[2],
            ModelClass::SmallLoadCarrier => LOCO_CLASSES[3],
            ModelClass::Stillage => LOCO_CLASSES[4],
        }
    }

    /// The model box `(min, size)` in metres, model frame: the bounds of the canonical parts.
    pub fn model_box(self) -> ([f64; 3], [f64; 3]) {
        let parts = self.parts(&Look::canonical(self));
        // Every model has parts; the fallback is never taken.
        let (lo, hi) = bounds(&parts).unwrap_or(([0.0; 3], [0.0; 3]));
        (lo, [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]])
    }

    /// The parts of one instance with look `look`, in the model frame.
    pub fn parts(self, look: &Look) -> Vec<Part> {
        let mut parts = self.raw_parts(look);
        // The model frame is the canonical look's recentred frame, so that a variant (raised
        // forks) moves within the same model box instead of shifting the frame.
        let canonical = self.raw_parts(&Look::canonical(self));
        if let Some((lo, hi)) = bounds(&canonical) {
            let off = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), lo[2]];
            shift(&mut parts, off);
        }
        parts
    }

    /// Converts a point from the coordinates the part builders use into the model frame.
    pub fn raw_to_model(self, p: [f64; 3]) -> [f64; 3] {
        match bounds(&self.raw_parts(&Look::canonical(self))) {
            Some((lo, hi)) => [
                p[0] - 0.5 * (lo[0] + hi[0]),
                p[1] - 0.5 * (lo[1] + hi[1]),
                p[2] - lo[2],
            ],
            None => p,
        }
    }

    /// Where a load's footprint centre sits on the forks (forklifts and pallet trucks), in the
    /// part builders' coordinates at floor level (Z = 0; a forklift's blades are 45 mm thick
    /// from their lift height up); `None` for other models.
    pub fn fork_centre_raw(self) -> Option<[f64; 3]> {
        match self {
            ModelKind::Forklift => Some([0.5, 0.0, 0.0]),
            ModelKind::PalletTruck => Some([0.62, 0.0, 0.0]),
            ModelKind::ForkliftCompact => Some([COMPACT_FORKLIFT.fork_len / 2.0, 0.0, 0.0]),
            ModelKind::ForkliftLarge => Some([LARGE_FORKLIFT.fork_len / 2.0, 0.0, 0.0]),
            ModelKind::PalletTruckShort => Some([SHORT_TRUCK.fork_len / 2.0, 0.0, 0.0]),
            ModelKind::PalletTruckElectric => Some([ELECTRIC_TRUCK.fork_len / 2.0, 0.0, 0.0]),
            _ => None,
        }
    }

    /// The highest fork lift, metres above the lowest position (forklifts; 0 for the others).
    pub fn max_fork_lift_m(self) -> f64 {
        match self {
            ModelKind::Forklift => 1.0,
            ModelKind::ForkliftCompact => COMPACT_FORKLIFT.max_lift(),
            ModelKind::ForkliftLarge => LARGE_FORKLIFT.max_lift(),
            _ => 0.0,
        }
    }

    fn raw_parts(self, look: &Look) -> Vec<Part> {
        match self {
            ModelKind::Forklift => forklift(look),
            ModelKind::Pallet => eur_pallet(look.body),
            ModelKind::PalletTruck => pallet_truck(look),
            ModelKind::Klt6428 => klt([0.6, 0.4, 0.28], look.body),
            ModelKind::Klt4322 => klt([0.4, 0.3, 0.22], look.body),
            ModelKind::Klt3215 => klt([0.3, 0.2, 0.147], look.body),
            ModelKind::Stillage => stillage(look.body),
            ModelKind::PalletEur2 => block_pallet(1.2, 1.0, look.body),
            ModelKind::PalletHalf => block_pallet(0.8, 0.6, look.body),
            ModelKind::Klt6415 => klt([0.6, 0.4, 0.147], look.body),
            ModelKind::Klt4328 => klt([0.4, 0.3, 0.28], look.body),
            ModelKind::Klt4315 => klt([0.4, 0.3, 0.147], look.body),
            ModelKind::PalletTruckShort => spec_pallet_truck(look, &SHORT_TRUCK),
            ModelKind::PalletTruckElectric => spec_pallet_truck(look, &ELECTRIC_TRUCK),
            ModelKind::Stillage1210 => stillage_sized([0.6, 0.5, 0.97], look.body),
            ModelKind::Stillage1208 => stillage_sized([0.62, 0.4175, 0.97], look.body),
            ModelKind::StillageLow => stillage_sized([0.6, 0.4, 0.6], look.body),
            ModelKind::ForkliftCompact => spec_forklift(look, &COMPACT_FORKLIFT),
            ModelKind::ForkliftLarge => spec_forklift(look, &LARGE_FORKLIFT),
        }
    }
}

/// Per-instance appearance and articulation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Look {
    /// Main colour.
    pub body: Material,
    /// Second colour (forklift counterweight and mast).
    pub trim: Material,
    /// Fork height above the lowest position, metres (forklifts only, `0..=`
    /// [`ModelKind::max_fork_lift_m`]).
    pub fork_lift_m: f64,
}

pub const WOOD: Material = Material::new(0.72, 0.58, 0.40);
pub const DARK: Material = Material::new(0.035, 0.035, 0.04);
pub const STEEL_DARK: Material = Material::new(0.22, 0.22, 0.24);
pub const GALVANISED: Material = Material::new(0.62, 0.63, 0.65);

impl Look {
    /// The look the model box is computed from (forks down).
    pub fn canonical(kind: ModelKind) -> Self {
        let body = match kind.class() {
            ModelClass::Pallet => WOOD,
            ModelClass::Stillage => GALVANISED,
            _ => Material::new(0.9, 0.7, 0.1),
        };
        Self {
            body,
            trim: STEEL_DARK,
            fork_lift_m: 0.0,
        }
    }

    /// A random plausible look for `kind`.
    pub fn random(kind: ModelKind, rng: &mut Rng) -> Self {
        let shade = rng.range(0.8, 1.1) as f32;
        let body = match kind.class() {
            ModelClass::Pallet => {
                if rng.chance(0.15) {
                    // Black plastic pallets: hard for time-of-flight sensors.
                    Material::new(0.06, 0.06, 0.065)
                } else if rng.chance(0.1) {
                    Material::new(0.25, 0.35, 0.6)
                } else {
                    WOOD.scaled(shade)
                }
            }
            ModelClass::SmallLoadCarrier => *rng.pick(&[
                Material::new(0.15, 0.35, 0.75),
                Material::new(0.55, 0.57, 0.6),
                Material::new(0.2, 0.5, 0.85),
                Material::new(0.75, 0.2, 0.15),
            ]),
            ModelClass::Stillage => GALVANISED.scaled(shade),
            ModelClass::Forklift | ModelClass::PalletTruck => *rng.pick(&[
                Material::new(0.95, 0.75, 0.1),
                Material::new(0.95, 0.45, 0.08),
                Material::new(0.8, 0.12, 0.1),
                Material::new(0.15, 0.35, 0.7),
                Material::new(0.2, 0.55, 0.25),
            ]),
        };
        Self {
            body,
            trim: STEEL_DARK.scaled(shade),
            fork_lift_m: if kind.class() == ModelClass::Forklift && rng.chance(0.4) {
                rng.range(0.1, kind.max_fork_lift_m())
            } else {
                0.0
            },
        }
    }
}

impl Look {
    /// A random look for `kind` in the `staging` family's palettes: weathered and presswood
    /// pallets beside grey and black plastic ones, grey, black (ESD) and yellow KLTs, painted
    /// stillages, and other fleet colours; brightness spread wider than [`Look::random`].
    pub fn random_staging(kind: ModelKind, rng: &mut Rng) -> Self {
        let shade = rng.range(0.6, 1.2) as f32;
        let body = match kind.class() {
            ModelClass::Pallet => rng
                .pick(&[
                    WOOD,
                    Material::new(0.55, 0.5, 0.42),
                    Material::new(0.8, 0.68, 0.5),
                    Material::new(0.4, 0.41, 0.43),
                    Material::new(0.05, 0.05, 0.06),
                    Material::new(0.6, 0.45, 0.3),
                ])
                .scaled(shade),
            ModelClass::SmallLoadCarrier => *rng.pick(&[
                Material::new(0.45, 0.47, 0.5),
                Material::new(0.06, 0.06, 0.07),
                Material::new(0.9, 0.75, 0.1),
                Material::new(0.15, 0.35, 0.75),
                Material::new(0.2, 0.6, 0.3),
            ]),
            ModelClass::Stillage => rng
                .pick(&[
                    GALVANISED,
                    Material::new(0.3, 0.32, 0.36),
                    Material::new(0.15, 0.25, 0.55),
                ])
                .scaled(shade),
            ModelClass::Forklift | ModelClass::PalletTruck => rng
                .pick(&[
                    Material::new(0.85, 0.1, 0.08),
                    Material::new(0.95, 0.55, 0.05),
                    Material::new(0.35, 0.4, 0.45),
                    Material::new(0.1, 0.45, 0.3),
                    Material::new(0.9, 0.85, 0.8),
                    Material::new(0.95, 0.8, 0.1),
                ])
                .scaled(shade.max(0.8)),
        };
        Self {
            body,
            trim: STEEL_DARK.scaled(rng.range(0.5, 1.4) as f32),
            fork_lift_m: if kind.class() == ModelClass::Forklift && rng.chance(0.5) {
                rng.range(0.05, kind.max_fork_lift_m())
            } else {
                0.0
            },
        }
    }
}

/// A block pallet's base, `l` x `w`: three bottom boards and three rows of blocks along X, and
/// three cross boards along Y over the block columns (up to 122 mm).
fn pallet_base(l: f64, w: f64, m: Material, parts: &mut Vec<Part>) {
    // Bottom boards and block rows run along X, at these Y positions and widths.
    let rows = [(-w / 2.0, 0.1), (-0.0725, 0.145), (w / 2.0 - 0.1, 0.1)];
    let block_x = [
        (-l / 2.0, 0.145),
        (-0.0725, 0.145),
        (l / 2.0 - 0.145, 0.145),
    ];
    for &(y0, wy) in &rows {
        parts.push(Part::cuboid(
            [-l / 2.0, y0, 0.0],
            [l / 2.0, y0 + wy, 0.022],
            m,
        ));
        for &(x0, wx) in &block_x {
            parts.push(Part::cuboid(
                [x0, y0, 0.022],
                [x0 + wx, y0 + wy, 0.1],
                m.scaled(0.9),
            ));
        }
    }
    // Cross boards along Y over the block columns.
    for &(x0, wx) in &block_x {
        parts.push(Part::cuboid(
            [x0, -w / 2.0, 0.1],
            [x0 + wx, w / 2.0, 0.122],
            m,
        ));
    }
}

/// A EUR (EPAL) pallet, 1200 x 800 x 144 mm: 3 bottom boards, 9 blocks, 3 cross boards, 5 deck
/// boards. The fork pockets between the blocks are open on all four sides.
pub fn eur_pallet(m: Material) -> Vec<Part> {
    let (l, w) = (1.2, 0.8);
    let mut parts = Vec::with_capacity(20);
    pallet_base(l, w, m, &mut parts);
    // Deck boards along X: 145, 100, 145, 100, 145 mm wide, evenly spaced.
    let widths = [0.145, 0.1, 0.145, 0.1, 0.145];
    let gap = (w - widths.iter().sum::<f64>()) / 4.0;
    let mut y = -w / 2.0;
    for wy in widths {
        parts.push(Part::cuboid(
            [-l / 2.0, y, 0.122],
            [l / 2.0, y + wy, 0.144],
            m.scaled(1.05),
        ));
        y += wy + gap;
    }
    parts
}

/// A block pallet of length `l` and width `w` (144 mm high) built like [`eur_pallet`]: three
/// bottom boards and block rows along X, three cross boards, and deck boards along X (five up to
/// 800 mm wide, seven above; four below 700 mm), alternately 145 and 100 mm wide.
pub fn block_pallet(l: f64, w: f64, m: Material) -> Vec<Part> {
    let mut parts = Vec::with_capacity(24);
    pallet_base(l, w, m, &mut parts);
    let widths: &[f64] = if w < 0.7 {
        &[0.145, 0.1, 0.1, 0.145]
    } else if w <= 0.8 {
        &[0.145, 0.1, 0.145, 0.1, 0.145]
    } else {
        &[0.145, 0.1, 0.145, 0.1, 0.145, 0.1, 0.145]
    };
    let gap = (w - widths.iter().sum::<f64>()) / (widths.len() - 1) as f64;
    for (k, &wy) in widths.iter().enumerate() {
        // The last board ends exactly at the far edge, so the box is tight.
        let y0 = if k + 1 == widths.len() {
            w / 2.0 - wy
        } else {
            -w / 2.0 + widths[..k].iter().sum::<f64>() + k as f64 * gap
        };
        parts.push(Part::cuboid(
            [-l / 2.0, y0, 0.122],
            [l / 2.0, y0 + wy, 0.144],
            m.scaled(1.05),
        ));
    }
    parts
}

/// An open small load carrier (KLT) of outer size `[l, w, h]`: floor and four walls.
pub fn klt(size: [f64; 3], m: Material) -> Vec<Part> {
    let [l, w, h] = size;
    let t = 0.012;
    let (x, y) = (l / 2.0, w / 2.0);
    vec![
        Part::cuboid([-x, -y, 0.0], [x, y, 0.012], m.scaled(0.9)),
        Part::cuboid([-x, -y, 0.0], [x, -y + t, h], m),
        Part::cuboid([-x, y - t, 0.0], [x, y, h], m),
        Part::cuboid([-x, -y + t, 0.0], [-x + t, y - t, h], m.scaled(0.95)),
        Part::cuboid([x - t, -y + t, 0.0], [x, y - t, h], m.scaled(0.95)),
        // The reinforced rim, inside the outer box.
        Part::cuboid([-x, -y, h - 0.02], [x, -y + 0.02, h], m.scaled(1.1)),
        Part::cuboid([-x, y - 0.02, h - 0.02], [x, y, h], m.scaled(1.1)),
    ]
}

/// A wire-mesh stillage 1200 x 800 x 970 mm: corner posts, a solid floor, a top rim and mesh
/// sides of 6 mm wires on a 100 mm grid (see-through).
pub fn stillage(m: Material) -> Vec<Part> {
    stillage_sized([0.6, 0.4, 0.97], m)
}

/// A wire-mesh stillage of half length `x`, half width `y` and height `h` (`[x, y, h]`, metres),
/// built like [`stillage`].
pub fn stillage_sized(half_and_height: [f64; 3], m: Material) -> Vec<Part> {
    let [x, y, h] = half_and_height;
    let post = 0.04;
    let floor_z = [0.10, 0.13];
    let wire = 0.006;
    let mut parts = Vec::with_capacity(160);
    for (sx, sy) in [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)] {
        let cx: f64 = sx * (x - post / 2.0);
        let cy: f64 = sy * (y - post / 2.0);
        parts.push(Part::cuboid(
            [cx - post / 2.0, cy - post / 2.0, 0.0],
            [cx + post / 2.0, cy + post / 2.0, h],
            m.scaled(0.85),
        ));
    }
    parts.push(Part::cuboid(
        [-x + post, -y + post, floor_z[0]],
        [x - post, y - post, floor_z[1]],
        m.scaled(0.8),
    ));
    // Bottom frame and top rim.
    for &(z0, z1) in &[(floor_z[0] - 0.02, floor_z[1]), (h - 0.03, h)] {
        parts.push(Part::cuboid([-x, -y, z0], [x, -y + 0.03, z1], m));
        parts.push(Part::cuboid([-x, y - 0.03, z0], [x, y, z1], m));
        parts.push(Part::cuboid([-x, -y, z0], [-x + 0.03, y, z1], m));
        parts.push(Part::cuboid([x - 0.03, -y, z0], [x, y, z1], m));
    }
    let (z_lo, z_hi) = (floor_z[1], h - 0.03);
    let m_wire = m.scaled(1.05);
    // Long sides (normal Y) and short sides (normal X).
    for sy in [-1.0, 1.0] {
        let yc: f64 = sy * (y - wire / 2.0);
        let mut xi = -x + 0.1;
        while xi < x - 0.05 {
            parts.push(Part::cuboid(
                [xi - wire / 2.0, yc - wire / 2.0, z_lo],
                [xi + wire / 2.0, yc + wire / 2.0, z_hi],
                m_wire,
            ));
            xi += 0.1;
        }
    }
    for sx in [-1.0, 1.0] {
        let xc: f64 = sx * (x - wire / 2.0);
        let mut yi = -y + 0.1;
        while yi < y - 0.05 {
            parts.push(Part::cuboid(
                [xc - wire / 2.0, yi - wire / 2.0, z_lo],
                [xc + wire / 2.0, yi + wire / 2.0, z_hi],
                m_wire,
            ));
            yi += 0.1;
        }
    }
    let mut z = z_lo + 0.1;
    while z < z_hi - 0.03 {
        let (z0, z1) = (z - wire / 2.0, z + wire / 2.0);
        parts.push(Part::cuboid([-x, -y, z0], [x, -y + wire, z1], m_wire));
        parts.push(Part::cuboid([-x, y - wire, z0], [x, y, z1], m_wire));
        parts.push(Part::cuboid([-x, -y, z0], [-x + wire, y, z1], m_wire));
        parts.push(Part::cuboid([x - wire, -y, z0], [x, y, z1], m_wire));
        z += 0.1;
    }
    parts
}

/// A hand pallet truck: two low forks 1150 mm long, the pump body at their heel, steering wheels
/// and a thin dark handle leaning back (L-shaped in side view).
pub fn pallet_truck(look: &Look) -> Vec<Part> {
    let body = look.body;
    let mut parts = Vec::with_capacity(16);
    // Forks: X from the heel (0) to the tips (1.15).
    for yc in [-0.2, 0.2] {
        parts.push(Part::cuboid(
            [0.0, yc - 0.08, 0.03],
            [1.15, yc + 0.08, 0.085],
            body,
        ));
        // Load rollers under the tips.
        parts.push(Part::cuboid(
            [0.95, yc - 0.05, 0.0],
            [1.08, yc + 0.05, 0.03],
            DARK,
        ));
    }
    // Frame and pump body.
    parts.push(Part::cuboid([-0.3, -0.28, 0.03], [0.0, 0.28, 0.2], body));
    parts.push(Part::cuboid(
        [-0.25, -0.11, 0.2],
        [-0.05, 0.11, 0.48],
        body.scaled(0.85),
    ));
    parts.push(Part::cuboid([-0.28, -0.09, 0.0], [-0.1, 0.09, 0.18], DARK));
    // The handle: two bars from the pivot leaning back 18 degrees, and a grip.
    let pivot = [-0.15, 0.0, 0.46];
    let lean = 18f64.to_radians();
    let len = 0.8;
    let top = [
        pivot[0] - len * lean.sin(),
        0.0,
        pivot[2] + len * lean.cos(),
    ];
    for yc in [-0.06, 0.06] {
        parts.push(Part::bar(
            [pivot[0], yc, pivot[2]],
            [top[0], yc, top[2]],
            0.03,
            DARK,
        ));
    }
    parts.push(Part::bar(
        [top[0], -0.06, top[2]],
        [top[0] - 0.05, -0.17, top[2] + 0.06],
        0.03,
        DARK,
    ));
    parts.push(Part::bar(
        [top[0], 0.06, top[2]],
        [top[0] - 0.05, 0.17, top[2] + 0.06],
        0.03,
        DARK,
    ));
    parts.push(Part::bar(
        [top[0] - 0.05, -0.17, top[2] + 0.06],
        [top[0] - 0.05, 0.17, top[2] + 0.06],
        0.035,
        DARK,
    ));
    parts
}

/// A counterbalance forklift, about 3.55 x 1.16 x 2.2 m: chassis, counterweight, wheels, seat,
/// overhead guard, mast, carriage and forks (raised by `look.fork_lift_m`).
pub fn forklift(look: &Look) -> Vec<Part> {
    let (body, trim) = (look.body, look.trim);
    let lift = look.fork_lift_m.clamp(0.0, 1.0);
    let mut p = Vec::with_capacity(40);
    p.push(Part::cuboid([-2.1, -0.55, 0.15], [-0.35, 0.55, 0.95], body));
    p.push(Part::cuboid(
        [-2.45, -0.55, 0.12],
        [-1.85, 0.55, 1.08],
        trim,
    ));
    // Wheels.
    for (x0, x1, z1) in [(-0.75, -0.15, 0.6), (-2.12, -1.68, 0.44)] {
        for (y0, y1) in [(-0.58, -0.36), (0.36, 0.58)] {
            p.push(Part::cuboid([x0, y0, 0.0], [x1, y1, z1], DARK));
        }
    }
    // Seat and steering.
    p.push(Part::cuboid(
        [-1.65, -0.25, 0.95],
        [-1.15, 0.25, 1.05],
        DARK,
    ));
    p.push(Part::cuboid([-1.7, -0.25, 1.05], [-1.6, 0.25, 1.45], DARK));
    p.push(Part::bar([-0.9, 0.0, 0.95], [-1.0, 0.0, 1.35], 0.05, DARK));
    p.push(Part::cuboid(
        [-1.12, -0.17, 1.35],
        [-0.88, 0.17, 1.39],
        DARK,
    ));
    // Overhead guard: four posts and a slatted roof.
    let guard = STEEL_DARK.scaled(0.5);
    for x0 in [-0.78, -1.86] {
        for y0 in [-0.52, 0.46] {
            p.push(Part::cuboid(
                [x0, y0, 0.95],
                [x0 + 0.06, y0 + 0.06, 2.1],
                guard,
            ));
        }
    }
    for k in 0..5 {
        let y0 = -0.52 + f64::from(k) * 0.245;
        p.push(Part::cuboid(
            [-1.86, y0, 2.1],
            [-0.72, y0 + 0.06, 2.16],
            guard,
        ));
    }
    p.push(Part::cuboid([-1.86, -0.52, 2.1], [-1.8, 0.52, 2.16], guard));
    p.push(Part::cuboid(
        [-0.78, -0.52, 2.1],
        [-0.72, 0.52, 2.16],
        guard,
    ));
    // Mast: two uprights with cross members, and the lift cylinder.
    for y0 in [-0.42, 0.3] {
        p.push(Part::cuboid(
            [-0.32, y0, 0.05],
            [-0.17, y0 + 0.12, 2.2],
            trim,
        ));
    }
    for z0 in [0.3, 2.05] {
        p.push(Part::cuboid(
            [-0.32, -0.42, z0],
            [-0.22, 0.42, z0 + 0.1],
            trim,
        ));
    }
    p.push(Part::bar(
        [-0.28, 0.0, 0.1],
        [-0.28, 0.0, 1.6],
        0.08,
        trim.scaled(1.3),
    ));
    // Carriage, backrest and forks.
    let z = lift;
    p.push(Part::cuboid(
        [-0.17, -0.45, z + 0.08],
        [-0.12, 0.45, z + 0.5],
        trim,
    ));
    for dz in [0.75, 1.0] {
        p.push(Part::cuboid(
            [-0.17, -0.45, z + dz],
            [-0.13, 0.45, z + dz + 0.04],
            trim,
        ));
    }
    for yc in [-0.4, 0.0, 0.4] {
        p.push(Part::cuboid(
            [-0.17, yc - 0.02, z + 0.5],
            [-0.13, yc + 0.02, z + 1.04],
            trim,
        ));
    }
    for yc in [-0.3, 0.3] {
        p.push(Part::cuboid(
            [-0.12, yc - 0.06, z],
            [-0.07, yc + 0.06, z + 0.5],
            STEEL_DARK,
        ));
        p.push(Part::cuboid(
            [-0.12, yc - 0.06, z],
            [1.1, yc + 0.06, z + 0.045],
            STEEL_DARK,
        ));
    }
    p
}

/// The dimensions of a counterbalance forklift built by [`spec_forklift`] (metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForkliftSpec {
    /// Overall length, rear of the counterweight to the fork tips.
    pub length: f64,
    /// Half the overall width (the counterweight and the drive wheels).
    pub half_width: f64,
    /// Fork blade length in front of the carriage.
    pub fork_len: f64,
    /// Top of the overhead guard.
    pub guard_h: f64,
    /// Top of the (lowered) mast.
    pub mast_h: f64,
    /// Drive (front) and steer (rear) wheel diameters.
    pub wheels: [f64; 2],
}

impl ForkliftSpec {
    /// The highest fork lift that keeps the backrest within the mast.
    pub fn max_lift(&self) -> f64 {
        (self.mast_h - 1.05).max(0.0)
    }
}

/// A compact (1-1.5 t) forklift: 2.3 x 1.0 m, overhead guard at 2.1 m, 800 mm forks.
pub const COMPACT_FORKLIFT: ForkliftSpec = ForkliftSpec {
    length: 2.3,
    half_width: 0.5,
    fork_len: 0.8,
    guard_h: 2.1,
    mast_h: 1.95,
    wheels: [0.4, 0.3],
};

/// A large (3 t class) forklift: 3.2 x 1.2 m, mast at 2.3 m, 1000 mm forks.
pub const LARGE_FORKLIFT: ForkliftSpec = ForkliftSpec {
    length: 3.2,
    half_width: 0.6,
    fork_len: 1.0,
    guard_h: 2.2,
    mast_h: 2.3,
    wheels: [0.64, 0.5],
};

/// A counterbalance forklift of the dimensions in `spec`, a design apart from [`forklift`]: a
/// rounded (stepped) counterweight, a battery hood, guard posts leaning on the hood, a two-stage
/// mast, forks raised by `look.fork_lift_m` (clamped to [`ForkliftSpec::max_lift`]). Raw frame:
/// the carriage face at X = 0, the fork tips at `fork_len`.
pub fn spec_forklift(look: &Look, spec: &ForkliftSpec) -> Vec<Part> {
    let (body, trim) = (look.body, look.trim);
    let lift = look.fork_lift_m.clamp(0.0, spec.max_lift());
    let rear = spec.fork_len - spec.length;
    let hw = spec.half_width;
    let mut p = Vec::with_capacity(40);
    // Counterweight: a full-width block with a narrower step on top.
    let cw_top = 0.42 * spec.guard_h;
    p.push(Part::cuboid(
        [rear, -hw, 0.12],
        [rear + 0.45, hw, cw_top],
        trim,
    ));
    p.push(Part::cuboid(
        [rear + 0.05, -hw + 0.1, cw_top],
        [rear + 0.4, hw - 0.1, cw_top + 0.08],
        trim.scaled(0.9),
    ));
    // Chassis and battery hood.
    let hood = 0.4 * spec.guard_h;
    p.push(Part::cuboid(
        [rear + 0.45, -hw + 0.04, 0.12],
        [-0.22, hw - 0.04, hood],
        body,
    ));
    p.push(Part::cuboid(
        [rear + 0.55, -0.28, hood],
        [rear + 0.95, 0.28, hood + 0.08],
        DARK,
    ));
    p.push(Part::cuboid(
        [rear + 0.55, -0.28, hood + 0.08],
        [rear + 0.62, 0.28, hood + 0.45],
        DARK,
    ));
    // Wheels: drive wheels under the mast, steer wheels under the counterweight.
    let [df, dr] = spec.wheels;
    for (x0, d) in [(-0.25 - df, df), (rear + 0.12, dr)] {
        for (y0, y1) in [(-hw, -hw + 0.22), (hw - 0.22, hw)] {
            p.push(Part::cuboid([x0, y0, 0.0], [x0 + d, y1, d], DARK));
        }
    }
    // Steering column and wheel.
    p.push(Part::bar(
        [-0.45, 0.0, hood],
        [-0.55, 0.0, hood + 0.45],
        0.05,
        DARK,
    ));
    // Overhead guard: front posts on the cowl, rear posts on the counterweight, a roof of slats.
    let guard = STEEL_DARK.scaled(0.6);
    let (gx0, gx1) = (rear + 0.5, -0.42);
    for x0 in [gx0, gx1 - 0.06] {
        for y0 in [-hw + 0.06, hw - 0.12] {
            p.push(Part::cuboid(
                [x0, y0, hood],
                [x0 + 0.06, y0 + 0.06, spec.guard_h - 0.05],
                guard,
            ));
        }
    }
    let slats = 6;
    for k in 0..slats {
        let y0 = -hw + 0.06 + f64::from(k) * (2.0 * hw - 0.18) / f64::from(slats - 1);
        p.push(Part::cuboid(
            [gx0, y0, spec.guard_h - 0.05],
            [gx1, y0 + 0.06, spec.guard_h],
            guard,
        ));
    }
    // Mast: two uprights and a cross member, the inner stage, the lift cylinder.
    let mast_y = 0.75 * hw;
    for y0 in [-mast_y, mast_y - 0.1] {
        p.push(Part::cuboid(
            [-0.2, y0, 0.05],
            [-0.06, y0 + 0.1, spec.mast_h],
            trim,
        ));
    }
    p.push(Part::cuboid(
        [-0.2, -mast_y, spec.mast_h - 0.1],
        [-0.1, mast_y, spec.mast_h],
        trim,
    ));
    p.push(Part::bar(
        [-0.15, 0.0, 0.1],
        [-0.15, 0.0, 0.7 * spec.mast_h],
        0.08,
        trim.scaled(1.3),
    ));
    // Carriage, backrest and forks.
    let z = lift;
    let cw = 0.8 * hw;
    p.push(Part::cuboid(
        [-0.06, -cw, z + 0.08],
        [-0.02, cw, z + 0.45],
        trim,
    ));
    p.push(Part::cuboid(
        [-0.06, -cw, z + 0.95],
        [-0.02, cw, z + 1.0],
        trim,
    ));
    for yc in [-cw + 0.02, 0.0, cw - 0.02] {
        p.push(Part::cuboid(
            [-0.06, yc - 0.02, z + 0.45],
            [-0.02, yc + 0.02, z + 0.95],
            trim,
        ));
    }
    let fork_y = 0.5 * hw;
    for yc in [-fork_y, fork_y] {
        p.push(Part::cuboid(
            [-0.02, yc - 0.06, z],
            [0.03, yc + 0.06, z + 0.5],
            STEEL_DARK,
        ));
        p.push(Part::cuboid(
            [-0.02, yc - 0.06, z],
            [spec.fork_len, yc + 0.06, z + 0.045],
            STEEL_DARK,
        ));
    }
    p
}

/// The dimensions of a pallet truck built by [`spec_pallet_truck`] (metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruckSpec {
    /// Fork length from the heel to the tips.
    pub fork_len: f64,
    /// Distance of each fork's centre line from the middle.
    pub fork_y: f64,
    /// Chassis (or power unit) length behind the heel, its half width and height.
    pub chassis: [f64; 3],
    /// Whether the chassis is an electric power unit (a tall cover) rather than a hand pump.
    pub electric: bool,
    /// Handle (tiller) lean back from vertical, degrees, and length.
    pub handle: [f64; 2],
}

/// A hand pallet truck with short forks (800 mm) for half pallets, a narrow frame and a more
/// upright handle.
pub const SHORT_TRUCK: TruckSpec = TruckSpec {
    fork_len: 0.8,
    fork_y: 0.17,
    chassis: [0.28, 0.25, 0.19],
    electric: false,
    handle: [8.0, 0.85],
};

/// An electric pedestrian pallet truck: 1150 mm forks, a 0.72 m wide power unit 0.5 m long, a
/// tiller leaning far back.
pub const ELECTRIC_TRUCK: TruckSpec = TruckSpec {
    fork_len: 1.15,
    fork_y: 0.2,
    chassis: [0.5, 0.36, 0.85],
    electric: true,
    handle: [35.0, 0.55],
};

/// A pallet truck of the dimensions in `spec`. Raw frame: the fork heel at X = 0, the tips at
/// `fork_len`.
pub fn spec_pallet_truck(look: &Look, spec: &TruckSpec) -> Vec<Part> {
    let body = look.body;
    let [clen, chw, ch] = spec.chassis;
    let mut parts = Vec::with_capacity(16);
    for yc in [-spec.fork_y, spec.fork_y] {
        parts.push(Part::cuboid(
            [0.0, yc - 0.08, 0.03],
            [spec.fork_len, yc + 0.08, 0.085],
            body,
        ));
        parts.push(Part::cuboid(
            [spec.fork_len - 0.2, yc - 0.05, 0.0],
            [spec.fork_len - 0.07, yc + 0.05, 0.03],
            DARK,
        ));
    }
    parts.push(Part::cuboid([-clen, -chw, 0.03], [0.0, chw, ch], body));
    let pivot_z = if spec.electric {
        // The power unit's cover, a darker top and the drive wheel under it.
        parts.push(Part::cuboid(
            [-clen, -chw + 0.03, ch],
            [-0.1, chw - 0.03, ch + 0.03],
            DARK,
        ));
        parts.push(Part::cuboid(
            [-clen + 0.1, -0.1, 0.0],
            [-clen + 0.35, 0.1, 0.03],
            DARK,
        ));
        ch + 0.03
    } else {
        // The frame, the pump and the steering wheels.
        parts.push(Part::cuboid(
            [-clen + 0.05, -0.1, ch],
            [-0.05, 0.1, ch + 0.26],
            body.scaled(0.85),
        ));
        parts.push(Part::cuboid(
            [-clen + 0.02, -0.08, 0.0],
            [-0.1, 0.08, 0.17],
            DARK,
        ));
        ch + 0.24
    };
    let pivot = [-0.5 * clen, 0.0, pivot_z];
    let [lean_deg, len] = spec.handle;
    let lean = lean_deg.to_radians();
    let top = [
        pivot[0] - len * lean.sin(),
        0.0,
        pivot[2] + len * lean.cos(),
    ];
    for yc in [-0.05, 0.05] {
        parts.push(Part::bar(
            [pivot[0], yc, pivot[2]],
            [top[0], yc, top[2]],
            0.03,
            DARK,
        ));
    }
    // A straight grip across the top.
    parts.push(Part::bar(
        [top[0], -0.15, top[2]],
        [top[0], 0.15, top[2]],
        0.035,
        DARK,
    ));
    parts
}

/// Distractors: objects in the scene without ground truth.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Distractor {
    CardboardStack,
    Barrel,
    Transporter,
    Pillar,
    Cone,
}

impl Distractor {
    pub const ALL: [Distractor; 5] = [
        Distractor::CardboardStack,
        Distractor::Barrel,
        Distractor::Transporter,
        Distractor::Pillar,
        Distractor::Cone,
    ];

    /// Random parts for one distractor, recentred like the models.
    pub fn parts(self, rng: &mut Rng) -> Vec<Part> {
        let mut parts = match self {
            Distractor::CardboardStack => cardboard_stack(rng, [0.8, 0.6], 3),
            Distractor::Barrel => {
                let m = *rng.pick(&[
                    Material::new(0.1, 0.3, 0.7),
                    Material::new(0.15, 0.5, 0.2),
                    Material::new(0.7, 0.15, 0.1),
                ]);
                let (r, h) = (0.29, 0.88);
                (0..4)
                    .map(|k| {
                        Part::yawed(
                            [0.0, 0.0, h / 2.0],
                            [2.0 * r, 2.0 * r * 0.414, h],
                            f64::from(k) * std::f64::consts::FRAC_PI_4,
                            m.scaled(1.0 - 0.05 * k as f32),
                        )
                    })
                    .collect()
            }
            Distractor::Transporter => vec![
                Part::cuboid(
                    [-0.5, -0.35, 0.05],
                    [0.5, 0.35, 0.3],
                    Material::new(0.85, 0.85, 0.88),
                ),
                Part::cuboid([-0.45, -0.3, 0.0], [0.45, 0.3, 0.05], DARK),
                Part::cuboid([0.3, -0.06, 0.3], [0.42, 0.06, 0.38], DARK),
            ],
            Distractor::Pillar => vec![Part::cuboid(
                [-0.2, -0.2, 0.0],
                [0.2, 0.2, 4.0],
                Material::new(0.85, 0.75, 0.15),
            )],
            Distractor::Cone => vec![
                Part::cuboid(
                    [-0.18, -0.18, 0.0],
                    [0.18, 0.18, 0.03],
                    Material::new(0.1, 0.1, 0.1),
                ),
                Part::cuboid(
                    [-0.1, -0.1, 0.03],
                    [0.1, 0.1, 0.35],
                    Material::new(0.95, 0.35, 0.05),
                ),
                Part::cuboid(
                    [-0.05, -0.05, 0.35],
                    [0.05, 0.05, 0.7],
                    Material::new(0.95, 0.9, 0.9),
                ),
            ],
        };
        recentre(&mut parts);
        parts
    }
}

/// A stack of cardboard boxes within a `footprint` (x, y), up to `layers` high.
pub fn cardboard_stack(rng: &mut Rng, footprint: [f64; 2], layers: usize) -> Vec<Part> {
    let mut parts = Vec::new();
    let n_layers = rng.int(1, layers.max(1));
    let mut z = 0.0;
    for _ in 0..n_layers {
        let h = rng.range(0.2, 0.45);
        let nx = rng.int(1, 2);
        let ny = rng.int(1, 2);
        let (cx, cy) = (footprint[0] / nx as f64, footprint[1] / ny as f64);
        for i in 0..nx {
            for j in 0..ny {
                let m = Material::new(0.62, 0.47, 0.3).scaled(rng.range(0.85, 1.1) as f32);
                let x0 = -footprint[0] / 2.0 + i as f64 * cx + 0.01;
                let y0 = -footprint[1] / 2.0 + j as f64 * cy + 0.01;
                parts.push(Part::cuboid(
                    [x0, y0, z],
                    [x0 + cx - 0.02, y0 + cy - 0.02, z + h],
                    m,
                ));
            }
        }
        z += h;
    }
    parts
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pallet_box_is_exactly_eur_size() {
        let (min, size) = ModelKind::Pallet.model_box();
        for (a, b) in size.iter().zip([1.2, 0.8, 0.144]) {
            assert!((a - b).abs() < 1e-12, "{size:?}");
        }
        assert!((min[0] + 0.6).abs() < 1e-12 && (min[1] + 0.4).abs() < 1e-12);
        assert!(min[2].abs() < 1e-12);
    }

    #[test]
    fn model_boxes_have_real_dimensions() {
        let close = |k: ModelKind, want: [f64; 3]| {
            let (_, s) = k.model_box();
            for (a, b) in s.iter().zip(want) {
                assert!((a - b).abs() < 1e-9, "{k:?}: {s:?} vs {want:?}");
            }
        };
        close(ModelKind::Klt6428, [0.6, 0.4, 0.28]);
        close(ModelKind::Klt4322, [0.4, 0.3, 0.22]);
        close(ModelKind::Klt3215, [0.3, 0.2, 0.147]);
        close(ModelKind::Stillage, [1.2, 0.8, 0.97]);
        let (_, t) = ModelKind::PalletTruck.model_box();
        assert!(
            (t[0] - 1.55).abs() < 0.1 && (t[1] - 0.56).abs() < 0.01,
            "{t:?}"
        );
        assert!(t[2] > 1.1 && t[2] < 1.4, "{t:?}");
        let (_, f) = ModelKind::Forklift.model_box();
        assert!(
            (f[0] - 3.55).abs() < 1e-9 && (f[2] - 2.2).abs() < 1e-9,
            "{f:?}"
        );
    }

    #[test]
    fn every_look_stays_inside_the_model_box() {
        let mut rng = Rng::new(3);
        for kind in ModelKind::ALL {
            let (min, size) = kind.model_box();
            for _ in 0..20 {
                let look = Look::random(kind, &mut rng);
                let parts = kind.parts(&look);
                let (lo, hi) = bounds(&parts).unwrap();
                for i in 0..3 {
                    assert!(lo[i] >= min[i] - 1e-9, "{kind:?} {i}");
                    assert!(hi[i] <= min[i] + size[i] + 1e-9, "{kind:?} {i}");
                }
            }
        }
    }

    #[test]
    fn standard_sizes_are_the_model_boxes_of_every_model() {
        for kind in ModelKind::ALL {
            let rows: Vec<_> = STANDARD_SIZES.iter().filter(|(k, _)| *k == kind).collect();
            assert_eq!(rows.len(), 1, "{kind:?} in the table once");
            let (_, size) = kind.model_box();
            for (a, b) in size.iter().zip(rows[0].1) {
                assert!(
                    (a - b).abs() <= 5e-4,
                    "{kind:?}: {size:?} vs {:?}",
                    rows[0].1
                );
            }
        }
        // The spread within classes the staging family relies on.
        let len = |k: ModelKind| k.model_box().1[0];
        assert!(len(ModelKind::ForkliftCompact) < len(ModelKind::ForkliftLarge));
        assert!(len(ModelKind::ForkliftLarge) < len(ModelKind::Forklift));
        assert!(len(ModelKind::PalletTruckShort) + 0.3 < len(ModelKind::PalletTruck));
    }

    #[test]
    fn obj_ids_are_one_to_nineteen_and_aisle_keeps_one_to_seven() {
        for (i, kind) in ModelKind::ALL.iter().enumerate() {
            assert_eq!(kind.obj_id() as usize, i + 1, "{kind:?}");
        }
        for (i, kind) in ModelKind::AISLE.iter().enumerate() {
            assert_eq!(*kind, ModelKind::ALL[i]);
        }
    }

    #[test]
    fn staging_looks_stay_inside_the_model_box() {
        let mut rng = Rng::new(4);
        for kind in ModelKind::ALL {
            let (min, size) = kind.model_box();
            for _ in 0..20 {
                let look = Look::random_staging(kind, &mut rng);
                let (lo, hi) = bounds(&kind.parts(&look)).unwrap();
                for i in 0..3 {
                    assert!(lo[i] >= min[i] - 1e-9, "{kind:?} {i}");
                    assert!(hi[i] <= min[i] + size[i] + 1e-9, "{kind:?} {i}");
                }
            }
        }
    }

    #[test]
    fn obj_ids_map_to_loco_classes_in_order() {
        for (i, name) in crate::detections::LOCO_CLASSES.iter().enumerate() {
            let kind = ModelKind::ALL[i];
            assert_eq!(kind.obj_id() as usize, i + 1);
            assert_eq!(kind.class_name(), *name);
        }
    }
}
