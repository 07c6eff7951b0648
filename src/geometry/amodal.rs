//! The amodal pose (ours, `pose = "amodal"`): the whole object's box, gravity-aligned, from the
//! visible part of it.
//!
//! 1. **Gravity.** Points are expressed in a floor frame: `up` from the floor plane (mounting,
//!    extrinsics or RANSAC, see [`super::floor`]), else the camera's -Y; `e2` is the camera's
//!    optical axis laid flat on the floor, `e1 = e2 x up` (for a level camera, camera X and Z).
//!    Yaw is a rotation about `up`, from `e1` towards `e2`.
//! 2. **Yaw from the visible faces.** The kept points seen from above are fitted with the
//!    rectangle orientation whose edges the points hug closest (the closeness criterion of
//!    L-shape fitting: one face, or two faces meeting at a corner, or a top surface), searched
//!    coarse to fine over a quarter turn. A box's region (not a mask's:
//!    [`FitOptions::box_read`]) holds neighbours, floor and background at the object's depth,
//!    outermost; its rectangle's sides lie past the outermost 2 % of the points each way. Which
//!    of the two axes is the object's length is decided by the class's standard footprints
//!    when the visible sides fit one clearly better one way round ([`SizePrior::footprints_m`],
//!    a mask's points only), else by the visible extents
//!    and the class's size ranges (a lone face is as long as one of the class's sides); when
//!    the prior allows either, [`super::free_space`] may turn the box a quarter
//!    ([`Spans::swappable`]).
//! 3. **The whole object.** Each horizontal extent is the measured one where it is at least the
//!    class's smallest (within 10 %: the robust span reads a little short), else the class's
//!    typical extent (cut off: occluded, out of the image, or unseen because it points away
//!    from the camera), grown away from the camera from the visible faces. A measured extent
//!    longer than the class's largest is narrowed to it (the points beyond are a neighbour's,
//!    read with the object): to the densest stretch of that length holding the points' median,
//!    and the box, yaw included, is fitted again to the points within it. When both extents are
//!    longer than any of the class's lengths, the length axis chosen from them says nothing:
//!    both ways round are trimmed, and the one holding more of the points is fitted again
//!    (`Trim`). The bottom sits on
//!    the floor for classes that stand on it (and for any object whose lowest point is near the
//!    floor), the top is the highest point seen (or the typical height above the bottom when
//!    less is seen). With the depth image at hand, [`super::free_space`] may grow an assumed
//!    extent less far ([`Growth`], [`Spans`]). A class with forks ([`SizePrior::forks_m`]: a
//!    forklift's, thin and low, which the points miss) reaches that far past a seen end of its
//!    length that holds its mast (the end's points tall, the other end's low).
//! 4. **Honest output.** [`Assumed`] says which extents came from the prior.
//!
//! Points are sampled on a pixel grid (at most [`MAX_POINTS`] a box), so the cost is bounded
//! whatever the box size. Pure: no I/O.

use serde::{Deserialize, Serialize};

use super::floor::FloorPlane;

/// Kept points a box's fit reads at most (a grid stride is chosen to stay below it).
pub const MAX_POINTS: usize = 1024;
/// Points the yaw search reads at most (every n-th of the sampled points).
const YAW_POINTS: usize = 256;
/// An object whose lowest point is within this of the floor stands on it, metres.
const ON_FLOOR_M: f64 = 0.20;
/// A trimmed box is fitted again to the points within this of its trimmed extents, metres.
const REFIT_TOLERANCE_M: f64 = 0.02;
/// ... when at least this many points are left there (else the first fit stands).
const REFIT_MIN_POINTS: usize = 10;
/// A nearer pixel next to a kept one is an occluder when it is nearer by this much, metres.
pub const OCCLUDER_GAP_M: f64 = 0.05;
/// A cut-off point this close to an end of a measured span makes that end cut off, metres (or
/// 5 % of the span when longer).
const OPEN_TOLERANCE_M: f64 = 0.05;
/// The closeness criterion's floor on a point's distance to an edge, metres: points nearer
/// than the sensor's noise count alike.
const CLOSENESS_FLOOR_M: f64 = 0.03;
/// A box's region ([`FitOptions::box_read`]): the share of its points along each side of a
/// rectangle the yaw search fits past (neighbours, floor and background the region kept at the
/// object's depth lie outermost), as the extents are read between the 2 % and 98 % quantiles.
const EDGE_OUTLIER_SHARE: f64 = 0.02;
/// The most points fitted past at each side ([`YAW_POINTS`] times the share, rounded, is 5).
const MAX_EDGE_OUTLIERS: usize = 7;

/// The up direction and, when known, the floor: a camera-frame point `p` is
/// `up . p + offset_m` above the floor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gravity {
    /// Unit vector, camera frame.
    pub up: [f64; 3],
    /// The camera's height above the floor, when a floor plane is known.
    pub offset_m: Option<f64>,
}

/// The camera's own up: -Y (OpenCV frame, Y down), no floor known.
pub const CAMERA_UP: [f64; 3] = [0.0, -1.0, 0.0];

impl Gravity {
    /// The camera's -Y as up, no floor.
    pub const CAMERA: Gravity = Gravity {
        up: CAMERA_UP,
        offset_m: None,
    };

    /// Up and the floor from a floor plane (its normal points up).
    pub fn from_floor(plane: &FloorPlane) -> Self {
        Self {
            up: plane.normal,
            offset_m: Some(plane.offset_m),
        }
    }

    /// The floor frame's horizontal axes `(e1, e2)`: `e2` the optical axis laid flat, `e1 = e2 x
    /// up`. `None` when the camera looks straight up or down (no heading to lay flat).
    pub fn axes(&self) -> Option<([f64; 3], [f64; 3])> {
        let u = self.up;
        let z = [0.0, 0.0, 1.0];
        let d = dot(z, u);
        let e2 = normalized([z[0] - d * u[0], z[1] - d * u[1], z[2] - d * u[2]])?;
        let e1 = normalized(cross(e2, u))?;
        Some((e1, e2))
    }
}

/// A class's sizes, metres, each `[smallest, typical, largest]`: `length` along the object's
/// longer horizontal side, `width` across it, `height` up.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SizePrior {
    #[serde(deserialize_with = "crate::num::exact_array")]
    pub length_m: [f64; 3],
    #[serde(deserialize_with = "crate::num::exact_array")]
    pub width_m: [f64; 3],
    #[serde(deserialize_with = "crate::num::exact_array")]
    pub height_m: [f64; 3],
    /// Whether the object always stands on the floor (forklifts, pallet trucks); others stand
    /// on it when their lowest point is near it, and may be stacked or racked.
    #[serde(default)]
    pub on_floor: bool,
    /// How far the class's forks reach beyond its mast, metres (counterbalance forklifts; 0:
    /// none). The forks lie low and are thin (a few centimetres): a depth camera or a
    /// segmentation mask misses most of them, and the filter keeps the body. The length
    /// ranges include them. When a box's points show a mast at a seen end of its length (that
    /// end the class's tallest part, the other end low), the box reaches this much past it.
    #[serde(default)]
    pub forks_m: f64,
    /// The class's standard footprints, `[length, width]` metres (EUR / EUR 2 / half pallets,
    /// the VDA KLT sizes; empty: none, the ranges alone), each optionally followed by the
    /// heights it comes in (`[0.4, 0.3, 0.147, 0.22, 0.28]`; none: any height). When the
    /// visible extents fit one of them clearly better one way round than the other, that
    /// decides which horizontal axis is the length (a 0.97 m front is a EUR 2 pallet's width,
    /// not a length no pallet has). A footprint with heights counts only where the points'
    /// height is within [`FOOTPRINT_HEIGHT_TOLERANCE_M`] of one of them, or a sampled row
    /// short of it ([`FitOptions::row_angle`]).
    #[serde(default)]
    pub footprints_m: Footprints,
    /// How objects of the class move, for the tracker ([`ClassMotion`]; `any` when left out).
    #[serde(default)]
    pub motion: ClassMotion,
}

/// How a class's objects move: what the tracker may take for the start of a motion
/// ([`crate::tracking::TrackerConfig::velocity_fit`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ClassMotion {
    /// Nothing known: a track's fitted velocity is published once its motion filter gives it
    /// [`crate::tracking::FIT_MIN_MOVING_PROB`] of moving.
    #[default]
    Any,
    /// Drives itself on the floor, along its length (forklifts, pallet trucks): a fitted
    /// velocity along the track's length axis is published at once
    /// ([`crate::tracking::DRIVE_MAX_ANGLE_DEG`], [`crate::tracking::DRIVE_MIN_SPEED_MPS`]),
    /// one across it as for `any`, and the published velocity has no vertical part. Not for
    /// vehicles that drive sideways (four-way reach trucks, omnidirectional robots).
    Drives,
    /// Moves only when carried (pallets, KLTs, stillages): a fitted velocity is published only
    /// once the motion filter gives the track [`crate::tracking::CARRIED_MIN_MOVING_PROB`] of
    /// moving. A standing object's surface point slides as the camera passes it.
    Carried,
}

/// Standard footprints a [`SizePrior`] holds at most.
pub const MAX_FOOTPRINTS: usize = 8;
/// Standard heights a footprint lists at most.
pub const MAX_FOOTPRINT_HEIGHTS: usize = 4;

/// A class's standard footprints, `[length, width]` metres, with the standard heights each
/// comes in: at most [`MAX_FOOTPRINTS`] of [`MAX_FOOTPRINT_HEIGHTS`], held inline (a prior
/// stays `Copy`, and a config cannot make it allocate).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Footprints {
    items: [[f64; 2]; MAX_FOOTPRINTS],
    heights: [[f64; MAX_FOOTPRINT_HEIGHTS]; MAX_FOOTPRINTS],
    /// How many of `heights[i]` footprint `i` lists (0: any height).
    n_heights: [usize; MAX_FOOTPRINTS],
    len: usize,
}

impl Footprints {
    /// Footprints of any height. `None` when there are more than [`MAX_FOOTPRINTS`].
    pub fn new(items: &[[f64; 2]]) -> Option<Self> {
        let mut f = Self::default();
        for &side in items {
            f.push(side, &[])?;
        }
        Some(f)
    }

    /// Footprints each with its standard heights (empty: any height). `None` when there are
    /// more than [`MAX_FOOTPRINTS`], or one lists more than [`MAX_FOOTPRINT_HEIGHTS`].
    pub fn with_heights(items: &[([f64; 2], &[f64])]) -> Option<Self> {
        let mut f = Self::default();
        for &(side, heights) in items {
            f.push(side, heights)?;
        }
        Some(f)
    }

    /// Appends a footprint; `None` (and nothing changed) when it does not fit.
    fn push(&mut self, side: [f64; 2], heights: &[f64]) -> Option<()> {
        let i = self.len;
        if i >= MAX_FOOTPRINTS || heights.len() > MAX_FOOTPRINT_HEIGHTS {
            return None;
        }
        self.items[i] = side;
        self.heights[i][..heights.len()].copy_from_slice(heights);
        self.n_heights[i] = heights.len();
        self.len += 1;
        Some(())
    }

    pub fn as_slice(&self) -> &[[f64; 2]] {
        &self.items[..self.len]
    }

    /// The standard heights footprint `i` comes in (empty: any height, or no such footprint).
    pub fn heights(&self, i: usize) -> &[f64] {
        match (self.heights.get(i), self.n_heights.get(i)) {
            (Some(h), Some(&n)) if i < self.len => &h[..n],
            _ => &[],
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Whether any footprint lists its heights.
    pub fn lists_heights(&self) -> bool {
        self.n_heights[..self.len].iter().any(|&n| n > 0)
    }

    /// The footprints that come in measured height `h`, read from points `row_m` apart in
    /// height (within [`FOOTPRINT_HEIGHT_TOLERANCE_M`] of one of their heights, or short of it
    /// by up to `row_m` more; one without heights always does). `None` when that leaves out
    /// none of them, or all: then the height says nothing (a face hidden in part, or a size the
    /// table lacks).
    fn of_height(&self, h: f64, row_m: f64) -> Option<Self> {
        let tol = FOOTPRINT_HEIGHT_TOLERANCE_M;
        let mut kept = Self::default();
        for (i, &side) in self.as_slice().iter().enumerate() {
            let heights = self.heights(i);
            if heights.is_empty()
                || heights
                    .iter()
                    .any(|&x| x - tol - row_m <= h && h <= x + tol)
            {
                kept.push(side, heights)?;
            }
        }
        (!kept.is_empty() && kept.len < self.len).then_some(kept)
    }
}

/// A footprint's standard height matches a measured one this close, metres: half the least
/// gap between the KLTs' standard heights (147, 220 and 280 mm). The robust height (1 % to 99 %
/// of the points) reads a KLT's to within 1 cm at the median, with ideal depth and with the
/// Kinect-like model's noise (docs/pose-notes.md, "A KLT's height names its size").
pub const FOOTPRINT_HEIGHT_TOLERANCE_M: f64 = 0.03;

impl Serialize for Footprints {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeSeq;
        let mut seq = s.serialize_seq(Some(self.len))?;
        for (i, side) in self.as_slice().iter().enumerate() {
            /// `[length, width, heights...]`.
            struct Entry<'a>(&'a [f64; 2], &'a [f64]);
            impl Serialize for Entry<'_> {
                fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                    s.collect_seq(self.0.iter().chain(self.1))
                }
            }
            seq.serialize_element(&Entry(side, self.heights(i)))?;
        }
        seq.end()
    }
}

impl<'de> Deserialize<'de> for Footprints {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        /// One `[length, width]`, then at most [`MAX_FOOTPRINT_HEIGHTS`] heights.
        struct Entry {
            side: [f64; 2],
            heights: [f64; MAX_FOOTPRINT_HEIGHTS],
            n: usize,
        }
        impl<'de> Deserialize<'de> for Entry {
            fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                struct Numbers;
                impl<'de> serde::de::Visitor<'de> for Numbers {
                    type Value = Entry;
                    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                        write!(
                            f,
                            "[length, width] and at most {MAX_FOOTPRINT_HEIGHTS} heights"
                        )
                    }
                    fn visit_seq<A: serde::de::SeqAccess<'de>>(
                        self,
                        mut seq: A,
                    ) -> Result<Entry, A::Error> {
                        let mut e = Entry {
                            side: [0.0; 2],
                            heights: [0.0; MAX_FOOTPRINT_HEIGHTS],
                            n: 0,
                        };
                        for (i, slot) in e.side.iter_mut().enumerate() {
                            *slot = seq
                                .next_element()?
                                .ok_or_else(|| serde::de::Error::invalid_length(i, &self))?;
                        }
                        while let Some(h) = seq.next_element::<f64>()? {
                            let Some(slot) = e.heights.get_mut(e.n) else {
                                return Err(serde::de::Error::invalid_length(e.n + 3, &self));
                            };
                            *slot = h;
                            e.n += 1;
                        }
                        Ok(e)
                    }
                }
                d.deserialize_seq(Numbers)
            }
        }
        struct Seq;
        impl<'de> serde::de::Visitor<'de> for Seq {
            type Value = Footprints;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                write!(
                    f,
                    "at most {MAX_FOOTPRINTS} [length, width] pairs (each optionally followed \
                     by its heights)"
                )
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut seq: A,
            ) -> Result<Footprints, A::Error> {
                let mut f = Footprints::default();
                while let Some(e) = seq.next_element::<Entry>()? {
                    if f.push(e.side, &e.heights[..e.n]).is_none() {
                        return Err(serde::de::Error::invalid_length(f.len + 1, &self));
                    }
                }
                Ok(f)
            }
        }
        d.deserialize_seq(Seq)
    }
}

impl SizePrior {
    /// The diagonal of the largest box of the class, metres: no object of it is larger.
    pub fn largest_diagonal_m(&self) -> f64 {
        (self.length_m[2].powi(2) + self.width_m[2].powi(2) + self.height_m[2].powi(2)).sqrt()
    }

    /// Checks each range: finite, `0 < smallest <= typical <= largest <= 50` metres. The error
    /// names the axis.
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        for (axis, r) in [
            ("length_m", self.length_m),
            ("width_m", self.width_m),
            ("height_m", self.height_m),
        ] {
            let ok = r.iter().all(|v| v.is_finite())
                && 0.0 < r[0]
                && r[0] <= r[1]
                && r[1] <= r[2]
                && r[2] <= 50.0;
            if !ok {
                return Err((
                    axis,
                    format!(
                        "must be [smallest, typical, largest] with 0 < smallest <= typical <= \
                         largest <= 50 metres, got [{}, {}, {}]",
                        crate::num::Shown(r[0]),
                        crate::num::Shown(r[1]),
                        crate::num::Shown(r[2])
                    ),
                ));
            }
        }
        if !(self.forks_m.is_finite() && 0.0 <= self.forks_m && self.forks_m < self.length_m[2]) {
            return Err((
                "forks_m",
                format!(
                    "must be at least 0 and less than the largest length ({} m), got {}",
                    crate::num::Shown(self.length_m[2]),
                    crate::num::Shown(self.forks_m)
                ),
            ));
        }
        let within = |v: f64, r: [f64; 3]| v.is_finite() && r[0] <= v && v <= r[2];
        for (i, &[l, w]) in self.footprints_m.as_slice().iter().enumerate() {
            if let Some(&h) = self
                .footprints_m
                .heights(i)
                .iter()
                .find(|&&h| !within(h, self.height_m))
            {
                return Err((
                    "footprints_m",
                    format!(
                        "each height after [length, width] must lie within height_m, got {} for \
                         [{}, {}]",
                        crate::num::Shown(h),
                        crate::num::Shown(l),
                        crate::num::Shown(w)
                    ),
                ));
            }
            if !(within(l, self.length_m) && within(w, self.width_m) && w <= l) {
                return Err((
                    "footprints_m",
                    format!(
                        "each must be [length, width] with width <= length, within length_m \
                         and width_m (ranges narrowed past a footprint need footprints_m \
                         changed with them), got [{}, {}]",
                        crate::num::Shown(l),
                        crate::num::Shown(w)
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// The default size priors of the LOCO classes, from the standard objects: EUR / EUR2 / half
/// pallets (1200 x 800, 1200 x 1000, 800 x 600, 144 mm high); KLTs 600 x 400 (147 and 280 mm
/// high), 400 x 300 (147, 220 and 280) and 300 x 200 (147); hand pallet trucks (forks
/// 800-1150 mm, 1.2-2.0 m long with the handle upright, 520-720 mm wide, 1.2-1.35 m high); mesh
/// and steel stillages (1000-1300 x 800-1000 x 800-1200); counterbalance forklifts with their
/// forks (2.2-3.8 m long, 0.9-1.4 m wide, 2.0-2.5 m to the overhead guard; forks 0.8-1.2 m,
/// 1.1 m taken beyond a seen mast). Forklifts and pallet trucks drive ([`ClassMotion::Drives`]),
/// the others are carried ([`ClassMotion::Carried`]).
pub fn default_priors() -> Vec<(&'static str, SizePrior)> {
    let p = |length_m, width_m, height_m, on_floor| SizePrior {
        length_m,
        width_m,
        height_m,
        on_floor,
        forks_m: 0.0,
        footprints_m: Footprints::default(),
        // The vehicles stand on the floor; the others are carried.
        motion: if on_floor {
            ClassMotion::Drives
        } else {
            ClassMotion::Carried
        },
    };
    // Fewer than MAX_FOOTPRINTS: never the empty default.
    let standard = |items: &[[f64; 2]]| Footprints::new(items).unwrap_or_default();
    vec![
        (
            "forklift",
            SizePrior {
                forks_m: FORKLIFT_FORKS_M,
                ..p([2.2, 3.2, 3.8], [0.9, 1.15, 1.4], [1.9, 2.2, 2.5], true)
            },
        ),
        (
            "pallet",
            SizePrior {
                footprints_m: standard(&[[1.2, 0.8], [1.2, 1.0], [0.8, 0.6]]),
                ..p([0.8, 1.2, 1.25], [0.6, 0.8, 1.05], [0.1, 0.144, 0.2], false)
            },
        ),
        (
            "pallet_truck",
            p([1.15, 1.6, 2.0], [0.5, 0.56, 0.75], [1.15, 1.3, 1.4], true),
        ),
        (
            "small_load_carrier",
            SizePrior {
                footprints_m: Footprints::with_heights(&[
                    ([0.6, 0.4], &[0.147, 0.28]),
                    ([0.4, 0.3], &[0.147, 0.22, 0.28]),
                    ([0.3, 0.2], &[0.147]),
                ])
                .unwrap_or_default(),
                ..p(
                    [0.3, 0.6, 0.65],
                    [0.2, 0.4, 0.45],
                    [0.12, 0.28, 0.43],
                    false,
                )
            },
        ),
        (
            "stillage",
            p([1.0, 1.2, 1.3], [0.75, 0.8, 1.05], [0.5, 0.97, 1.25], false),
        ),
    ]
}

/// The forklift's default [`SizePrior::forks_m`]: the usual 1000-1200 mm forks.
const FORKLIFT_FORKS_M: f64 = 1.1;

/// Which extents of an amodal box were assumed from the class's prior instead of measured.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Assumed {
    pub length: bool,
    pub height: bool,
    pub width: bool,
}

impl Assumed {
    /// Bits 0, 1, 2: length, height, width (as on the wire).
    pub fn bits(self) -> u32 {
        u32::from(self.length) | u32::from(self.height) << 1 | u32::from(self.width) << 2
    }

    pub fn from_bits(bits: u32) -> Self {
        Self {
            length: bits & 1 != 0,
            height: bits & 2 != 0,
            width: bits & 4 != 0,
        }
    }
}

/// The result of one amodal fit, in the floor frame of its [`Gravity`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FloorBox {
    /// Centre `(along e1, along e2, height)`; the height above the floor when it is known,
    /// else along `up` from the camera.
    pub center: [f64; 3],
    /// `[length, height, width]`.
    pub size: [f64; 3],
    /// The length axis's direction from `e1` towards `e2`, in `(-pi/2, pi/2]`.
    pub yaw_rad: f64,
    pub assumed: Assumed,
}

pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

pub(crate) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn normalized(v: [f64; 3]) -> Option<[f64; 3]> {
    let n = dot(v, v).sqrt();
    (n.is_finite() && n > 1e-9).then(|| v.map(|c| c / n))
}

/// The `q`-quantile (0..=1) of `values` (reordered in place); `NaN` when empty.
fn quantile(values: &mut [f64], q: f64) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    let i = ((values.len() - 1) as f64 * q).round() as usize;
    let (_, v, _) = values.select_nth_unstable_by(i, f64::total_cmp);
    *v
}

/// A point's cut-off value ([`fit`]'s `cut`) where the image's border, not an occluder, cuts
/// its object off: times the side's sign.
pub const CUT_BY_BORDER: i8 = 2;

/// The least and greatest values seen along one axis, up to [`MAX_EDGE_OUTLIERS`]` + 1` of
/// each: the `k + 1`-th of each (`k` at most [`MAX_EDGE_OUTLIERS`]) is where that side lies past
/// the `k` outermost, whatever order the values came in.
#[derive(Debug, Clone, Copy)]
struct Sides {
    /// Ascending.
    lo: [f64; MAX_EDGE_OUTLIERS + 1],
    /// Descending.
    hi: [f64; MAX_EDGE_OUTLIERS + 1],
    /// `k + 1`.
    n: usize,
}

impl Sides {
    fn new(k: usize) -> Self {
        Self {
            lo: [f64::INFINITY; MAX_EDGE_OUTLIERS + 1],
            hi: [f64::NEG_INFINITY; MAX_EDGE_OUTLIERS + 1],
            n: k.min(MAX_EDGE_OUTLIERS) + 1,
        }
    }

    /// `(low side, high side)`: infinite while at most `k` values are in.
    fn sides(&self) -> (f64, f64) {
        (self.lo[self.n - 1], self.hi[self.n - 1])
    }

    /// Takes `x` (callers test [`Sides::sides`] first: most values lie between them, and
    /// would not move them). Without branches on the values: each side's `i`-th becomes the middle
    /// of its `i - 1`-th, its `i`-th and `x`.
    fn push(&mut self, x: f64) {
        for i in (1..self.lo.len()).rev() {
            self.lo[i] = lesser(self.lo[i], greater(self.lo[i - 1], x));
            self.hi[i] = greater(self.hi[i], lesser(self.hi[i - 1], x));
        }
        self.lo[0] = lesser(self.lo[0], x);
        self.hi[0] = greater(self.hi[0], x);
    }
}

/// The lesser of `a` and `b`, for values that are not NaN: one instruction where
/// [`f64::min`], which must pass NaN by, takes several.
#[inline]
fn lesser(a: f64, b: f64) -> f64 {
    if a < b {
        a
    } else {
        b
    }
}

/// The greater of `a` and `b`, for values that are not NaN ([`lesser`]).
#[inline]
fn greater(a: f64, b: f64) -> f64 {
    if a > b {
        a
    } else {
        b
    }
}

/// A stride that visits each of `0..m` once (taken modulo `m`: coprime with it), near the
/// golden section of `m`, so that consecutive visits lie far apart.
fn scattering_stride(m: usize) -> usize {
    let gcd = |mut a: usize, mut b: usize| {
        while b != 0 {
            (a, b) = (b, a % b);
        }
        a
    };
    let start = ((m as f64 * 0.618) as usize).max(1);
    (start..start + m).find(|&s| gcd(s, m) == 1).unwrap_or(1)
}

/// The coarse orientations the yaw search scores: every 3 degrees of a quarter turn.
const COARSE_STEPS: usize = 30;
/// ... and the fine ones around the best: half a degree apart, five either side.
const FINE_STEPS: usize = 10;

/// The closeness scores of the `N` orientations `thetas` for bird's-eye points `pts`: each
/// point scores the inverse of its distance to the nearer of the orientation's rectangle's
/// edges (higher is a better fit). The rectangle's sides lie past the `outliers` outermost
/// points along each side; with none, every point is between them.
///
/// One pass over the points finds every orientation's rectangle and one more scores them,
/// each orientation in a lane of its own: its score sums the same terms in the points' order
/// as scoring it alone would (the same value to the bit), while the lanes, independent, run
/// side by side.
fn closeness<const N: usize>(pts: &[[f64; 2]], thetas: &[f64; N], outliers: usize) -> [f64; N] {
    let (mut sin, mut cos) = ([0.0; N], [0.0; N]);
    for (j, t) in thetas.iter().enumerate() {
        (sin[j], cos[j]) = t.sin_cos();
    }
    // Each point's coordinates along an orientation's two axes.
    let along = |p: &[f64; 2], c1: &mut [f64; N], c2: &mut [f64; N]| {
        for j in 0..N {
            c1[j] = p[0] * cos[j] + p[1] * sin[j];
            c2[j] = -p[0] * sin[j] + p[1] * cos[j];
        }
    };
    let (mut c1, mut c2) = ([0.0; N], [0.0; N]);
    let (mut lo1, mut hi1) = ([f64::INFINITY; N], [f64::NEG_INFINITY; N]);
    let (mut lo2, mut hi2) = ([f64::INFINITY; N], [f64::NEG_INFINITY; N]);
    if outliers == 0 {
        for p in pts {
            along(p, &mut c1, &mut c2);
            for j in 0..N {
                lo1[j] = lesser(lo1[j], c1[j]);
                hi1[j] = greater(hi1[j], c1[j]);
                lo2[j] = lesser(lo2[j], c2[j]);
                hi2[j] = greater(hi2[j], c2[j]);
            }
        }
    } else {
        // The `outliers + 1`-th outermost value is the same whatever order the values come in.
        let (mut s1, mut s2) = ([Sides::new(outliers); N], [Sides::new(outliers); N]);
        for p in pts {
            along(p, &mut c1, &mut c2);
            for j in 0..N {
                if c1[j] < lo1[j] || c1[j] > hi1[j] {
                    s1[j].push(c1[j]);
                    (lo1[j], hi1[j]) = s1[j].sides();
                }
                if c2[j] < lo2[j] || c2[j] > hi2[j] {
                    s2[j].push(c2[j]);
                    (lo2[j], hi2[j]) = s2[j].sides();
                }
            }
        }
    }
    let mut score = [0.0; N];
    for p in pts {
        along(p, &mut c1, &mut c2);
        for j in 0..N {
            // A point past a side is as far from it as it lies beyond.
            let d1 = lesser((hi1[j] - c1[j]).abs(), (c1[j] - lo1[j]).abs());
            let d2 = lesser((hi2[j] - c2[j]).abs(), (c2[j] - lo2[j]).abs());
            score[j] += 1.0 / greater(lesser(d1, d2), CLOSENESS_FLOOR_M);
        }
    }
    score
}

/// The orientation in `[0, pi/2)` whose rectangle the points hug closest: 3-degree steps, then
/// half-degree steps around the best (the first best of equals). The rectangle lies past the
/// `outliers` outermost points along each side ([`closeness`]).
fn fit_orientation(pts: &[[f64; 2]], outliers: usize) -> f64 {
    let quarter = std::f64::consts::FRAC_PI_2;
    let step = 3f64.to_radians();
    let coarse: [f64; COARSE_STEPS] = std::array::from_fn(|i| i as f64 * step);
    let mut best = (f64::NEG_INFINITY, 0.0);
    for (&t, s) in coarse.iter().zip(closeness(pts, &coarse, outliers)) {
        if s > best.0 {
            best = (s, t);
        }
    }
    let centre = best.1;
    let fine_step = 0.5f64.to_radians();
    // -5..=5 without 0.
    let fine: [f64; FINE_STEPS] = std::array::from_fn(|i| {
        let i = i as f64 - (FINE_STEPS / 2) as f64;
        centre + (if i < 0.0 { i } else { i + 1.0 }) * fine_step
    });
    for (&t, s) in fine.iter().zip(closeness(pts, &fine, outliers)) {
        if s > best.0 {
            best = (s, t);
        }
    }
    best.1.rem_euclid(quarter)
}

/// Whether a lone visible face of extent `m` is the object's length side rather than its width
/// side: when it is longer than any width, or as long as a length and no width; else the side
/// whose typical extent it is nearer (in ratio). A face cut off (`open`) that could be either
/// is taken for the length (what is cut off is the larger side more often).
fn face_is_length(m: f64, open: bool, prior: &SizePrior) -> bool {
    let [l_lo, l_typ, _] = prior.length_m;
    let [_, w_typ, w_hi] = prior.width_m;
    if m > w_hi * LONG_SHARE {
        return true;
    }
    if open {
        return true;
    }
    if m < l_lo * SHORT_SHARE {
        return false;
    }
    (m / l_typ).ln().abs() < (m / w_typ).ln().abs()
}

/// What a span says of its object's extent along it.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Extent {
    /// Seen whole, across the line of sight: the extent, read a few percent short or long.
    About(f64),
    /// Cut off, or along the line of sight (its far end hidden): at least this.
    AtLeast(f64),
    /// Not a measurement (narrowed to the class's largest): says nothing.
    Unknown,
}

/// How likely extent reading `e` is for an object whose extent along it lies in `range`
/// (`[least, typical, largest]`), as a log-likelihood up to a term that is the same for every
/// range: a spread normal on each side of the typical in log-extent (a split normal), the
/// least and the largest [`RANGE_SIGMAS`] deviations out, widened by the robust spans' error
/// ([`SPAN_LOG_SIGMA`]); its density at an [`Extent::About`], its share beyond an
/// [`Extent::AtLeast`]. Its tails fall smoothly, so that of two readings past every range (a
/// neighbour read with the object) the one nearer a range is the likelier.
fn log_likelihood(e: Extent, [lo, typ, hi]: [f64; 3]) -> f64 {
    let (lo, hi) = (lo.min(typ), hi.max(typ));
    let m = match e {
        Extent::About(m) | Extent::AtLeast(m) if m > 0.0 && lo > 0.0 => m,
        _ => return 0.0,
    };
    let side = |r: f64| ((r / RANGE_SIGMAS).powi(2) + SPAN_LOG_SIGMA.powi(2)).sqrt();
    let (s1, s2) = (side((typ / lo).ln()), side((hi / typ).ln()));
    let x = (m / typ).ln();
    let l = match e {
        Extent::About(_) => {
            let s = if x < 0.0 { s1 } else { s2 };
            (2.0 / (s1 + s2)).ln() - 0.5 * (x / s).powi(2)
        }
        // Below the typical: all of the upper side, and the lower side's share past `x`.
        _ if x < 0.0 => (1.0 - 2.0 * s1 / (s1 + s2) * upper_tail(-x / s1)).ln(),
        _ => (2.0 * s2 / (s1 + s2)).ln() + ln_upper_tail(x / s2),
    };
    if l.is_finite() {
        l
    } else {
        f64::MIN
    }
}

/// `1 - Phi(z)` for `z >= 0`, the standard normal's upper tail (Abramowitz and Stegun 7.1.26:
/// within 1.5e-7; far out, its shape rather than its exact value).
fn upper_tail(z: f64) -> f64 {
    ln_upper_tail(z).exp()
}

/// `ln(1 - Phi(z))` for `z >= 0`, without underflow far out in the tail.
fn ln_upper_tail(z: f64) -> f64 {
    let x = z.max(0.0) / std::f64::consts::SQRT_2;
    let t = 1.0 / (1.0 + 0.327_591_1 * x);
    let poly = t
        * (0.254_829_592
            + t * (-0.284_496_736
                + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))));
    (0.5 * poly).ln() - x * x
}

/// How many deviations of its side a class's least and largest extent lie from its typical
/// ([`log_likelihood`]): under one, a spread wider than the range, as what a camera reads of
/// an object often falls outside its class's range (a segmenter's mask bleeding onto what is
/// behind, a neighbour at the same depth). Of 0.5, 0.7, 1, 1.5 and 2, 0.7 helped most on both
/// scene families, with ground-truth regions and the shipped model's (README).
const RANGE_SIGMAS: f64 = 0.7;
/// The robust spans' error, in log-extent.
const SPAN_LOG_SIGMA: f64 = 0.05;

/// Which horizontal axis is the length by how likely its readings `a` and `b` are with either
/// taken for the class's length and the other for its width ([`log_likelihood`]): `Some(true)` for
/// `a`; `None` when neither way is more than [`LIKELIHOOD_RATIO`] times as likely.
fn likelihood_says_a(pr: &SizePrior, a: Extent, b: Extent) -> Option<bool> {
    let a_len = log_likelihood(a, pr.length_m) + log_likelihood(b, pr.width_m);
    let b_len = log_likelihood(b, pr.length_m) + log_likelihood(a, pr.width_m);
    let margin = LIKELIHOOD_RATIO.ln();
    if a_len > b_len + margin {
        Some(true)
    } else if b_len > a_len + margin {
        Some(false)
    } else {
        None
    }
}

/// How many times as likely one way round must be for [`likelihood_says_a`] to decide.
const LIKELIHOOD_RATIO: f64 = 2.0;
/// The likelihood decides only when an extent measures at least this, metres: for an object
/// read shorter both ways (a KLT), the ranges' misfits keep deciding. Measured: without it the
/// KLTs' yaw was worse on both scene families and on a fresh seed of each, most with the
/// Kinect-like and ZED2-like sensors (README).
const LIKELIHOOD_MIN_EXTENT_M: f64 = 0.5;

/// How badly measured extent `m` fits `range` as the object's extent: a visible extent cannot
/// be longer than the largest, and one seen whole (both ends closed) should not be shorter than
/// the smallest.
fn misfit(m: f64, whole: bool, range: [f64; 3]) -> f64 {
    let [lo, _, hi] = range;
    if m > hi * LONG_SHARE {
        IMPOSSIBLE + (m - hi) / hi
    } else if whole && m < lo * SHORT_SHARE {
        (lo - m) / lo
    } else {
        0.0
    }
}

/// [`misfit`] of an extent longer than its range allows (every other misfit is less).
const IMPOSSIBLE: f64 = 2.0;
/// A span seen whole is the object's extent down to this share of the class's smallest: the
/// robust span (2 % to 98 % of the points) reads a few percent short of the object's.
const SHORT_SHARE: f64 = 0.9;
/// No span is the object's extent past this share of the class's largest (or of a standard
/// footprint's side): longer, it holds a neighbour's points or the floor's.
const LONG_SHARE: f64 = 1.1;

/// A measured interval along one axis, and whether each end is where the object is cut off.
#[derive(Debug, Clone, Copy)]
struct Span {
    lo: f64,
    hi: f64,
    open_lo: bool,
    open_hi: bool,
}

impl Span {
    fn len(&self) -> f64 {
        self.hi - self.lo
    }

    /// Its ends cut off where `other`'s (the same span) are.
    fn cut_as(&mut self, other: &Span) {
        (self.open_lo, self.open_hi) = (other.open_lo, other.open_hi);
    }

    fn whole(&self) -> bool {
        !(self.open_lo || self.open_hi)
    }

    /// The same span measured along the opposite direction.
    fn flipped(self) -> Self {
        Self {
            lo: -self.hi,
            hi: -self.lo,
            open_lo: self.open_hi,
            open_hi: self.open_lo,
        }
    }

    /// Grown to `target` when shorter: towards the cut-off end when one end is cut off, else away
    /// from the camera (at coordinate 0).
    fn grown(self, target: f64) -> (f64, f64) {
        if self.len() >= target {
            return (self.lo, self.hi);
        }
        let towards_hi = match (self.open_lo, self.open_hi) {
            (false, true) => true,
            (true, false) => false,
            _ => 0.0 <= (self.lo + self.hi) / 2.0,
        };
        if towards_hi {
            (self.lo, self.lo + target)
        } else {
            (self.hi - target, self.hi)
        }
    }
}

/// The span of `coords` (reordered) between its 2 % and 98 % quantiles.
fn span(coords: &mut [f64]) -> Span {
    Span {
        lo: quantile(coords, 0.02),
        hi: quantile(coords, 0.98),
        open_lo: false,
        open_hi: false,
    }
}

/// Marks the ends of spans `sa` (along `a = (cos t, sin t)`) and `sb` (along `b`, 90 degrees
/// on) where the object is cut off. A point cut off on its image-right (`cut > 0`) or image-left
/// side truncates the object along the image's horizontal, which on the floor is `right`
/// (camera X laid flat, or [`across_line_of_sight`]): of the two axes, the one nearer that
/// direction, at the end it points to, when the point lies within tolerance of that end.
fn mark_cut_ends(
    sa: &mut Span,
    sb: &mut Span,
    (a, b): (&[f64], &[f64]),
    cut: &[i8],
    right: [f64; 2],
    (s, c): (f64, f64),
) {
    let (ra, rb) = (right[0] * c + right[1] * s, -right[0] * s + right[1] * c);
    let along_a = ra.abs() >= rb.abs();
    let (sp, coords, r) = if along_a { (sa, a, ra) } else { (sb, b, rb) };
    let tol = (0.05 * sp.len()).max(OPEN_TOLERANCE_M);
    for (&x, &k) in coords.iter().zip(cut) {
        if k == 0 {
            continue;
        }
        if f64::from(k) * r > 0.0 {
            sp.open_hi |= x >= sp.hi - tol;
        } else {
            sp.open_lo |= x <= sp.lo + tol;
        }
    }
}

/// The mean of bird's-eye points `bev` (NaN for none): where the line of sight to them runs
/// ([`line_of_sight`], [`across_line_of_sight`]).
fn mean_point(bev: &[[f64; 2]]) -> [f64; 2] {
    let n = bev.len() as f64;
    let (mx, my) = bev
        .iter()
        .fold((0.0, 0.0), |(x, y), p| (x + p[0] / n, y + p[1] / n));
    [mx, my]
}

/// The horizontal direction in which the image's columns sweep across bird's-eye points whose
/// mean is `[mx, my]` ([`mean_point`], the camera at the origin): a pixel column is a plane
/// through the camera, so where an occluder or the image's border cuts a silhouette off at its
/// left or right, the object is cut across the line of sight to that mean; that is camera X
/// (`right`, on the floor) only at the image's centre. Turned to point the way `right` does;
/// `right` for points around the camera.
fn across_line_of_sight([mx, my]: [f64; 2], right: [f64; 2]) -> [f64; 2] {
    let len = mx.hypot(my);
    if !(len.is_finite() && len > 1e-6) {
        return right;
    }
    let t = [-my / len, mx / len];
    if t[0] * right[0] + t[1] * right[1] < 0.0 {
        [-t[0], -t[1]]
    } else {
        t
    }
}

/// Which of the axes `a = (cos t, sin t)` and `b`, 90 degrees on, lies nearer the line of
/// sight from the camera (at the origin) to bird's-eye points whose mean is `[mx, my]`
/// ([`mean_point`]) (`true`: `a`), and whether the points lie towards that axis's positive
/// end. `None` for points around the camera.
fn line_of_sight([mx, my]: [f64; 2], (s, c): (f64, f64)) -> Option<(bool, bool)> {
    let (along_a, along_b) = (mx * c + my * s, -mx * s + my * c);
    if !(along_a.is_finite() && along_b.is_finite()) || along_a.hypot(along_b) < 1e-6 {
        return None;
    }
    Some(if along_a.abs() >= along_b.abs() {
        (true, along_a > 0.0)
    } else {
        (false, along_b > 0.0)
    })
}

/// Marks the far end (from the camera) of whichever of spans `sa` and `sb` runs nearer the
/// line of sight ([`line_of_sight`]) as cut off.
fn mark_far_end_hidden(sa: &mut Span, sb: &mut Span, los: Option<(bool, bool)>) {
    let Some((along_a, positive)) = los else {
        return;
    };
    let sp = if along_a { sa } else { sb };
    if positive {
        sp.open_hi = true;
    } else {
        sp.open_lo = true;
    }
}

/// Which horizontal axis is the length by the class's standard footprints ([`SizePrior::
/// footprints_m`]): `Some(true)` for `a`. Each axis is `(measured extent, exact)`; an exact
/// one (seen whole, across the line of sight) should match its footprint side in ratio, any
/// other is at least what is seen (its far end or a cut-off end may hide more) and counts only
/// when longer. Nothing is longer than its side by more than [`LONG_SHARE`] (the misfit's
/// margin) and 2 cm.
/// `None` without footprints, or when the best fits either way round are within
/// [`FOOTPRINT_MARGIN`] of each other.
fn footprint_says_a(pr: &SizePrior, a: (f64, bool), b: (f64, bool)) -> Option<bool> {
    let misfit = |(m, exact): (f64, bool), side: f64| {
        if m > side * LONG_SHARE + 0.02 {
            return f64::INFINITY;
        }
        let r = (m.max(1e-3) / side).ln();
        if r >= 0.0 {
            r
        } else if exact {
            -r
        } else {
            0.0
        }
    };
    let best = |a_len: bool| {
        pr.footprints_m
            .as_slice()
            .iter()
            .map(|&[l, w]| {
                if a_len {
                    misfit(a, l) + misfit(b, w)
                } else {
                    misfit(b, l) + misfit(a, w)
                }
            })
            .fold(f64::INFINITY, f64::min)
    };
    let (cost_a, cost_b) = (best(true), best(false));
    if cost_a.is_infinite() && cost_b.is_infinite() {
        return None;
    }
    ((cost_a - cost_b).abs() > FOOTPRINT_MARGIN).then_some(cost_a < cost_b)
}

/// How much better (in summed log-ratio) one way round must fit a standard footprint to decide
/// the length axis: the robust spans read a few percent short, so closer fits say nothing.
const FOOTPRINT_MARGIN: f64 = 0.05;

/// Narrows span `sp` of `coords` to `largest` when it is longer: to the stretch of that length
/// that holds the median coordinate and, of those, the most points (of every n-th, at most
/// [`YAW_POINTS`]). An end moved in is not cut off (the extent is then the class's largest,
/// which nothing grows). `sorted` is scratch. Whether it narrowed the span.
fn trim_to_largest(sp: &mut Span, coords: &[f64], largest: f64, sorted: &mut Vec<f64>) -> bool {
    if !(sp.len() > largest && largest > 0.0) {
        return false;
    }
    // A thinned copy (as the yaw search's) places the stretch well enough, and sorts in a few
    // microseconds.
    let every = coords.len().div_ceil(YAW_POINTS).max(1);
    sorted.clear();
    sorted.extend(
        coords
            .iter()
            .step_by(every)
            .copied()
            .filter(|v| v.is_finite()),
    );
    sorted.sort_unstable_by(f64::total_cmp);
    let Some((start, _)) = densest_stretch(sorted, largest) else {
        return false;
    };
    let (lo, hi) = (start.max(sp.lo), (start + largest).min(sp.hi));
    if hi <= lo {
        return false;
    }
    if lo > sp.lo {
        sp.open_lo = false;
    }
    if hi < sp.hi {
        sp.open_hi = false;
    }
    sp.lo = lo;
    sp.hi = hi;
    true
}

/// Whether coordinate `x` lies within span `sp` for a trimmed box's refit
/// ([`REFIT_TOLERANCE_M`]).
fn within_refit(x: f64, sp: &Span) -> bool {
    x >= sp.lo - REFIT_TOLERANCE_M && x <= sp.hi + REFIT_TOLERANCE_M
}

/// A fit's spans along its axes `a` and `b` narrowed to the class's largest
/// ([`trim_to_largest`]) with `a` (else `b`) taken for the length.
#[derive(Debug, Clone, Copy)]
struct Trim {
    sa: Span,
    sb: Span,
    a_is_length: bool,
    trimmed_a: bool,
    trimmed_b: bool,
}

impl Trim {
    /// `(sa, sb)` of the points' coordinates `(a, b)` trimmed to `pr`'s largest; `sorted` is
    /// scratch.
    fn new(
        (mut sa, mut sb): (Span, Span),
        (a, b): (&[f64], &[f64]),
        pr: &SizePrior,
        a_is_length: bool,
        sorted: &mut Vec<f64>,
    ) -> Self {
        let (max_a, max_b) = if a_is_length {
            (pr.length_m[2], pr.width_m[2])
        } else {
            (pr.width_m[2], pr.length_m[2])
        };
        let trimmed_a = trim_to_largest(&mut sa, a, max_a, sorted);
        let trimmed_b = trim_to_largest(&mut sb, b, max_b, sorted);
        Self {
            sa,
            sb,
            a_is_length,
            trimmed_a,
            trimmed_b,
        }
    }

    /// How many of the points (coordinates `(a, b)`) the refit would read.
    fn holds(&self, (a, b): (&[f64], &[f64])) -> usize {
        a.iter()
            .zip(b)
            .filter(|&(&x, &y)| within_refit(x, &self.sa) && within_refit(y, &self.sb))
            .count()
    }
}

/// Of the stretches `largest` long that hold the median of `sorted` (ascending, finite), the
/// one holding the most of its values (the first on ties): where it starts, and how many it
/// holds. `None` when `sorted` is empty.
pub fn densest_stretch(sorted: &[f64], largest: f64) -> Option<(f64, usize)> {
    let &median = sorted.get(sorted.len() / 2)?;
    // Each window starts at a value; `j` is one past its last value.
    let (mut best, mut start, mut j) = (0, median - largest, 0);
    for (i, &x) in sorted.iter().enumerate() {
        if x > median {
            break;
        }
        while j < sorted.len() && sorted[j] <= x + largest {
            j += 1;
        }
        if x + largest >= median && j - i > best {
            best = j - i;
            start = x;
        }
    }
    Some((start, best))
}

/// Fits the amodal box to camera-frame points `points` (`[x, y, z]`) under `gravity`, with the
/// class's `prior` when there is one (else every extent is measured). `cut[i]` says that point
/// `i` lies where the object is cut off on its image-right (positive) or image-left (negative)
/// side, `0` not: `±1` by a nearer occluder next to it, `±`[`CUT_BY_BORDER`] by the image's
/// border.
/// `scratch` holds the floor-frame points between calls. `None` without points, or when the
/// gravity has no heading (camera looking straight along `up`).
pub fn fit(
    points: &[[f64; 3]],
    cut: &[i8],
    gravity: &Gravity,
    prior: Option<&SizePrior>,
    scratch: &mut Scratch,
) -> Option<FloorBox> {
    let options = FitOptions {
        trim: true,
        ..FitOptions::default()
    };
    fit_spans(points, cut, gravity, prior, options, scratch).map(|f| f.reading(Growth::default()))
}

/// How [`fit_spans`] reads its points.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FitOptions {
    /// With a prior, a span longer than the class's largest is narrowed to it, and the box
    /// (yaw included) fitted once more, untrimmed, to the points within the narrowed spans.
    pub trim: bool,
    /// The points are a box's region, not a mask's: the neighbours, floor and background it
    /// kept at the object's depth lie outermost, so the yaw search fits the rectangle past the
    /// outermost 2 % of the points along each side. A mask's points are the object's, every
    /// one of them up to its sides.
    pub box_read: bool,
    /// The angle between two sampled image rows, radians (the sampling stride over the focal
    /// length `fy`; 0: not known): at depth `z` the points lie this times `z` apart in height,
    /// so a face's height reads short by up to that much. A standard height is matched that
    /// much further down ([`FOOTPRINT_HEIGHT_TOLERANCE_M`]).
    pub row_angle: f64,
}

/// [`fit`]'s measurements before the assumed extents are grown: the length and width spans,
/// the yaw and the height. [`Spans::reading`] makes the box, grown as far as a [`Growth`] says.
/// `options` say whether to trim to the class's largest and whether the points are a box's
/// region ([`fit`] trims, and reads a mask's points).
pub fn fit_spans(
    points: &[[f64; 3]],
    cut: &[i8],
    gravity: &Gravity,
    prior: Option<&SizePrior>,
    options: FitOptions,
    scratch: &mut Scratch,
) -> Option<Spans> {
    fit_spans_trimmed(points, cut, gravity, prior, options, None, scratch)
}

/// [`fit_spans`]; `trimmed`, for the refit after trimming, is the first fit's axis `a` (its
/// direction) and whether each of its axes was trimmed: an extent along a trimmed axis is the
/// class's largest, not a measurement, and says nothing to the standard footprints.
fn fit_spans_trimmed(
    points: &[[f64; 3]],
    cut: &[i8],
    gravity: &Gravity,
    prior: Option<&SizePrior>,
    options: FitOptions,
    trimmed: Option<(f64, bool, bool)>,
    scratch: &mut Scratch,
) -> Option<Spans> {
    let frame = FloorFrame::new(gravity)?;
    let (e1, e2) = (frame.e1, frame.e2);
    scratch.bev.clear();
    scratch.h.clear();
    for &p in points {
        let [x, y, h] = frame.to_floor(p);
        scratch.bev.push([x, y]);
        scratch.h.push(h);
    }
    if scratch.bev.is_empty() || cut.len() != points.len() {
        return None;
    }
    // Yaw: the orientation search on a thinned copy.
    let every = scratch.bev.len().div_ceil(YAW_POINTS).max(1);
    let m = scratch.bev.len().div_ceil(every);
    let outliers = if options.box_read {
        ((m - 1) as f64 * EDGE_OUTLIER_SHARE).round() as usize
    } else {
        0
    };
    scratch.thin.clear();
    if outliers > 0 {
        // In a scattered order: in the image's row order each point of a row is often the
        // outermost so far along a direction, and [`Sides::push`] would take nearly every one.
        let stride = scattering_stride(m);
        scratch
            .thin
            .extend((0..m).map(|j| scratch.bev[(j * stride) % m * every]));
    } else {
        scratch
            .thin
            .extend(scratch.bev.iter().step_by(every).copied());
    }
    let theta = fit_orientation(&scratch.thin, outliers);
    // Robust extents along both axes, with their cut-off ends.
    let (s, c) = theta.sin_cos();
    scratch.a.clear();
    scratch.b.clear();
    for p in &scratch.bev {
        scratch.a.push(p[0] * c + p[1] * s);
        scratch.b.push(-p[0] * s + p[1] * c);
    }
    scratch.sorted.clone_from(&scratch.a);
    let mut sa = span(&mut scratch.sorted);
    scratch.sorted.clone_from(&scratch.b);
    let mut sb = span(&mut scratch.sorted);
    // Camera X on the floor: the image's horizontal at its centre. The length axis is chosen
    // with the ends it marks cut off; how far a cut extent grows, with the ends across the line
    // of sight, where a silhouette off the image's centre is cut ([`across_line_of_sight`]).
    let right = [e1[0], e2[0]];
    let centre = mean_point(&scratch.bev);
    let (mut grown_a, mut grown_b) = (sa, sb);
    mark_cut_ends(
        &mut sa,
        &mut sb,
        (&scratch.a, &scratch.b),
        cut,
        right,
        (s, c),
    );
    mark_cut_ends(
        &mut grown_a,
        &mut grown_b,
        (&scratch.a, &scratch.b),
        cut,
        across_line_of_sight(centre, right),
        (s, c),
    );
    let (ma, mb) = (sa.len(), sb.len());
    // How badly the spans fit the prior with `a` (else `b`) taken for the length.
    let cost = |pr: &SizePrior, a_len: bool| {
        let ((ml, wl), (mw, ww)) = if a_len {
            ((ma, sa.whole()), (mb, sb.whole()))
        } else {
            ((mb, sb.whole()), (ma, sa.whole()))
        };
        misfit(ml, wl, pr.length_m) + misfit(mw, ww, pr.width_m)
    };
    // Which axis is the length: by the class's standard footprints when they tell, else by
    // how likely the extents are either way round under the ranges (an extent along the line
    // of sight or cut off is at least what is seen; an object half a metre or more one way),
    // else, when neither way is clearly more likely, by the ranges' misfits (a thin extent:
    // its lone face's).
    let los = line_of_sight(centre, (s, c));
    let (cap_a, cap_b) = trimmed.map_or((false, false), |(first_a, ta, tb)| {
        if (2.0 * (theta - first_a)).cos() >= 0.0 {
            (ta, tb)
        } else {
            (tb, ta)
        }
    });
    // Exact: seen whole, across the line of sight, and not trimmed to the class's largest.
    let along = |axis_a: bool| los.is_some_and(|(along_a, _)| along_a == axis_a);
    let exact_a = sa.whole() && !along(true) && !cap_a;
    let exact_b = sb.whole() && !along(false) && !cap_b;
    // The points' height (1 % to 99 %), where the footprints list heights: on a copy, as the
    // heights' order is read below; the box's height below reuses it.
    let height_span = prior.filter(|pr| pr.footprints_m.lists_heights()).map(|_| {
        scratch.sorted.clone_from(&scratch.h);
        (
            quantile(&mut scratch.sorted, 0.01),
            quantile(&mut scratch.sorted, 0.99),
        )
    });
    // The footprints that come in that height.
    let of_height = prior.zip(height_span).and_then(|(pr, (lo, hi))| {
        let depth = points.iter().map(|p| p[2]).sum::<f64>() / points.len() as f64;
        let row_m = (options.row_angle * depth).max(0.0);
        pr.footprints_m
            .of_height(hi - lo, if row_m.is_finite() { row_m } else { 0.0 })
            .map(|footprints_m| SizePrior {
                footprints_m,
                ..*pr
            })
    });
    let by_footprint = of_height
        .as_ref()
        .or(prior)
        .and_then(|pr| footprint_says_a(pr, (ma, exact_a), (mb, exact_b)));
    let reading = |m: f64, exact: bool, cap: bool| {
        if cap {
            Extent::Unknown
        } else if exact {
            Extent::About(m)
        } else {
            Extent::AtLeast(m)
        }
    };
    let decided = by_footprint.or_else(|| {
        prior
            .filter(|_| ma.max(mb) >= LIKELIHOOD_MIN_EXTENT_M)
            .and_then(|pr| {
                likelihood_says_a(pr, reading(ma, exact_a, cap_a), reading(mb, exact_b, cap_b))
            })
    });
    // A mask read the image's side border cuts off, where the marks across camera X and those
    // across the line of sight put the cut on the same one axis: that axis, when nothing else
    // tells (the misfits tie). What is cut off is more often the longer side, as a lone face's
    // rule says ([`face_is_length`]); a box read's cuts are as often its neighbours'. Measured
    // (docs/pose-notes.md, "Objects the image's side border cuts off"): better on 18 of 20 mask
    // sets, worse with boxes. Read only where the misfits tie.
    let cut_at_border = || {
        (!options.box_read
            && sa.whole() != sb.whole()
            && (grown_a.whole(), grown_b.whole()) == (sa.whole(), sb.whole())
            && cut.iter().any(|&k| k.abs() == CUT_BY_BORDER))
        .then(|| !sa.whole())
    };
    let mut a_is_length = match (prior, decided) {
        (_, Some(a)) => a,
        (None, None) => ma >= mb,
        (Some(pr), None) => {
            let thin = 0.5 * pr.width_m[1];
            if ma < thin && mb >= thin {
                !face_is_length(mb, !sb.whole(), pr)
            } else if mb < thin && ma >= thin {
                face_is_length(ma, !sa.whole(), pr)
            } else {
                let (cost_a, cost_b) = (cost(pr, true), cost(pr, false));
                if (cost_a - cost_b).abs() > 1e-9 {
                    cost_a < cost_b
                } else if let Some(cut_a) = cut_at_border() {
                    cut_a
                } else {
                    ma >= mb
                }
            }
        }
    };
    // Whether the other axis could be the length too (no extent longer than the class allows
    // that way): then what the camera sees through may decide ([`Spans::swapped`]).
    let mut swappable = prior.is_some_and(|pr| cost(pr, !a_is_length) < IMPOSSIBLE);
    // Both extents longer than any of the class's lengths: the trim below tries the other
    // choice too, and then needs the same for it.
    let too_long_both_ways = prior.is_some_and(|pr| ma > pr.length_m[2] && mb > pr.length_m[2]);
    let swappable_other =
        too_long_both_ways && prior.is_some_and(|pr| cost(pr, a_is_length) < IMPOSSIBLE);
    // From here on the spans say how far they grow.
    sa.cut_as(&grown_a);
    sb.cut_as(&grown_b);
    // Which extents are whole: seen nearly end-on, an object's far part hides behind its near
    // part (or a load on it), so along the axis nearer the line of sight only the near end is
    // known. Marked after the length axis is chosen: it says how far an extent may be grown,
    // not which side it is (the footprints, above, read such an extent as at least what is
    // seen; the ranges as measured).
    mark_far_end_hidden(&mut sa, &mut sb, los);
    // No object of the class is longer (or wider) than its largest: points beyond that along
    // an axis belong to a neighbour inside the same region (a box read by its depth, a
    // neighbour at the same depth), and the extent keeps the densest stretch of that length
    // holding the points' median, where the box is fitted again.
    if let Some(pr) = prior.filter(|_| options.trim) {
        let coords = (scratch.a.as_slice(), scratch.b.as_slice());
        let mut t = Trim::new((sa, sb), coords, pr, a_is_length, &mut scratch.sorted);
        // Both extents longer than any of the class's lengths: a neighbour's points made them,
        // and the length axis chosen from them says nothing. Each way round is trimmed, and
        // the one whose stretches hold more of the points (the object's, which fill its own
        // footprint) is kept; a tie keeps the choice made.
        if too_long_both_ways {
            let other = Trim::new((sa, sb), coords, pr, !a_is_length, &mut scratch.sorted);
            if other.holds(coords) > t.holds(coords) {
                t = other;
                swappable = swappable_other;
            }
        }
        (sa, sb, a_is_length) = (t.sa, t.sb, t.a_is_length);
        let (trimmed_a, trimmed_b) = (t.trimmed_a, t.trimmed_b);
        // The yaw was fitted to the neighbour's points too: fit again, once, to the points
        // within the stretches kept.
        if trimmed_a || trimmed_b {
            let mut kept = std::mem::take(&mut scratch.kept);
            let mut kept_cut = std::mem::take(&mut scratch.kept_cut);
            kept.clear();
            kept_cut.clear();
            for (i, (&p, &k)) in points.iter().zip(cut).enumerate() {
                if within_refit(scratch.a[i], &sa) && within_refit(scratch.b[i], &sb) {
                    kept.push(p);
                    kept_cut.push(k);
                }
            }
            let refit = (kept.len() >= REFIT_MIN_POINTS)
                .then(|| {
                    let first = Some((theta, trimmed_a, trimmed_b));
                    let untrimmed = FitOptions {
                        trim: false,
                        ..options
                    };
                    fit_spans_trimmed(&kept, &kept_cut, gravity, prior, untrimmed, first, scratch)
                })
                .flatten();
            scratch.kept = kept;
            scratch.kept_cut = kept_cut;
            if let Some(mut r) = refit {
                r.trimmed = true;
                return Some(r);
            }
        }
    }
    // The length axis at `yaw`, the width axis 90 degrees on from it (so that `(length,
    // width)` turn like `(e1, e2)`): when `b` is the length, the width runs along -a.
    let (length, width, yaw) = if a_is_length {
        (sa, sb, theta)
    } else {
        (sb, sa.flipped(), theta + std::f64::consts::FRAC_PI_2)
    };
    // How tall the length's ends are, for a class with forks: read before the height
    // quantiles reorder the heights.
    let ends = prior.filter(|pr| pr.forks_m > 0.0).map(|_| {
        let coords = if a_is_length { &scratch.a } else { &scratch.b };
        end_tops(&length, (coords, &scratch.h), &mut scratch.zone)
    });
    // Height.
    let (h_lo, h_hi) = height_span.unwrap_or_else(|| {
        (
            quantile(&mut scratch.h, 0.01),
            quantile(&mut scratch.h, 0.99),
        )
    });
    let floor_known = gravity.offset_m.is_some();
    // Near the floor: within ON_FLOOR_M, and less than half the class's typical height (a
    // pallet on another pallet is not on the floor).
    let near_floor = ON_FLOOR_M.min(prior.map_or(f64::INFINITY, |p| 0.5 * p.height_m[1]));
    let bottom = if floor_known && (prior.is_some_and(|p| p.on_floor) || h_lo < near_floor) {
        0.0
    } else {
        h_lo
    };
    let mut top = h_hi.max(bottom);
    let mut height_assumed = false;
    if let Some(pr) = prior {
        if top - bottom < pr.height_m[0] {
            height_assumed = true;
            top = bottom + pr.height_m[1];
        }
    }
    let forks = match (prior, ends) {
        (Some(pr), Some(tops)) => mast_end(&length, tops, bottom, pr.height_m[1])
            .map_or(0.0, |hi| if hi { pr.forks_m } else { -pr.forks_m }),
        _ => 0.0,
    };
    Some(Spans {
        length,
        width,
        yaw,
        bottom,
        top,
        height_assumed,
        swappable,
        forks,
        length_range: prior.map(|p| p.length_m),
        width_range: prior.map(|p| p.width_m),
        trimmed: false,
    })
}

/// The stretch at each end of a length span whose points say how tall that end is, metres.
const END_ZONE_M: f64 = 0.3;
/// An end whose points reach this share of the class's typical height holds the mast ...
const MAST_SHARE: f64 = 0.75;
/// ... when the other end is not seen, or its points stay below this share (a counterweight).
const LOW_SHARE: f64 = 0.6;
/// Points an end's stretch needs for its height to count.
const END_MIN_POINTS: usize = 5;

/// The heights (95th percentile) of the points within [`END_ZONE_M`] of each seen (not cut
/// off) end of span `length`, `(low end, high end)`, of the points' coordinates `coords` along
/// it and their heights `h`; `None` for an end cut off or with fewer than [`END_MIN_POINTS`].
/// `zone` is scratch.
fn end_tops(
    length: &Span,
    (coords, h): (&[f64], &[f64]),
    zone: &mut Vec<f64>,
) -> (Option<f64>, Option<f64>) {
    let mut top = |from: f64, to: f64| {
        zone.clear();
        zone.extend(
            coords
                .iter()
                .zip(h)
                .filter(|(&x, _)| from <= x && x <= to)
                .map(|(_, &z)| z),
        );
        (zone.len() >= END_MIN_POINTS).then(|| quantile(zone, 0.95))
    };
    let lo = if length.open_lo {
        None
    } else {
        top(length.lo, length.lo + END_ZONE_M)
    };
    let hi = if length.open_hi {
        None
    } else {
        top(length.hi - END_ZONE_M, length.hi)
    };
    (lo, hi)
}

/// Which end of span `length` holds a mast, from its ends' heights `(top_lo, top_hi)`
/// ([`end_tops`]): `Some(true)` the high end, `Some(false)` the low one. A seen end whose
/// points reach [`MAST_SHARE`] of `typical_height` above `bottom` while the other end is cut
/// off or stays below [`LOW_SHARE`] of it. `None` when neither end is seen, both or neither are
/// tall, or an end has too few points to say.
fn mast_end(
    length: &Span,
    (top_lo, top_hi): (Option<f64>, Option<f64>),
    bottom: f64,
    typical_height: f64,
) -> Option<bool> {
    let (top_lo, top_hi) = (top_lo.map(|t| t - bottom), top_hi.map(|t| t - bottom));
    let tall = MAST_SHARE * typical_height;
    let low = LOW_SHARE * typical_height;
    let mast = |this: Option<f64>, other_open: bool, other: Option<f64>| {
        this.is_some_and(|t| t >= tall) && (other_open || other.is_some_and(|o| o < low))
    };
    if mast(top_hi, length.open_lo, top_lo) {
        Some(true)
    } else if mast(top_lo, length.open_hi, top_hi) {
        Some(false)
    } else {
        None
    }
}

/// How far the assumed horizontal extents of a [`Spans::reading`] are grown. The default is
/// [`fit`]'s: to the class's typical extent. A shorter one is grown only halfway from the
/// class's smallest to its typical (never shorter than measured): the middle of what the prior
/// allows below the typical.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Growth {
    pub shorter_length: bool,
    pub shorter_width: bool,
}

/// The measured part of an amodal fit, in the floor frame of its [`Gravity`]; see
/// [`fit_spans`].
#[derive(Debug, Clone, Copy)]
pub struct Spans {
    length: Span,
    width: Span,
    yaw: f64,
    bottom: f64,
    top: f64,
    height_assumed: bool,
    swappable: bool,
    /// How far the box reaches past its length's measured span for the class's forks
    /// ([`SizePrior::forks_m`]): beyond its high end when positive, its low end when negative;
    /// 0 when no mast was seen.
    forks: f64,
    length_range: Option<[f64; 3]>,
    width_range: Option<[f64; 3]>,
    /// Whether the spans were fitted again to the points within an extent narrowed to the
    /// class's largest (the rest a neighbour's, [`trim_to_largest`]).
    trimmed: bool,
}

impl Spans {
    /// Whether the spans were fitted to only part of the points: those within an extent
    /// narrowed to the class's largest, the rest taken for a neighbour's ([`Self::points_read`]).
    pub fn trimmed(&self) -> bool {
        self.trimmed
    }

    /// The points of `points` (camera frame; the points the spans were fitted to, or a superset)
    /// within the spans give or take the refit's tolerance (`REFIT_TOLERANCE_M`) along the
    /// floor frame of `gravity`, into `out`: for a trimmed fit, the ones it read. `out` is left
    /// empty when `gravity` has no floor frame.
    pub fn points_read(&self, gravity: &Gravity, points: &[[f64; 3]], out: &mut Vec<[f64; 3]>) {
        out.clear();
        let Some(frame) = FloorFrame::new(gravity) else {
            return;
        };
        let (s, c) = self.yaw.sin_cos();
        out.extend(points.iter().copied().filter(|&p| {
            let [x, y, _] = frame.to_floor(p);
            within_refit(x * c + y * s, &self.length) && within_refit(-x * s + y * c, &self.width)
        }));
    }

    /// Whether the length and the width are assumed (grown from the prior) in the default
    /// reading: the readings of other [`Growth`]s differ only along those.
    pub fn grows(&self) -> (bool, bool) {
        (
            grows(self.length_with_forks(), self.length_range),
            grows(self.width, self.width_range),
        )
    }

    /// The length span reaching past the mast by the forks (no longer than the class's
    /// largest), with the measured span's cut-off ends.
    fn length_with_forks(&self) -> Span {
        let mut sp = self.length;
        let room = self
            .length_range
            .map_or(f64::INFINITY, |[_, _, hi]| (hi - sp.len()).max(0.0));
        let reach = self.forks.abs().min(room);
        if self.forks > 0.0 {
            sp.hi += reach;
        } else {
            sp.lo -= reach;
        }
        sp
    }

    /// Whether the other horizontal axis fits the class's prior as the length too: the fit
    /// chose by the extents alone.
    pub fn swappable(&self) -> bool {
        self.swappable
    }

    /// The same measurements with the other horizontal axis taken for the length (the yaw a
    /// quarter turn on).
    pub fn swapped(&self) -> Self {
        Self {
            length: self.width,
            width: self.length.flipped(),
            yaw: self.yaw + std::f64::consts::FRAC_PI_2,
            // The mast was seen at an end of the other axis.
            forks: 0.0,
            ..*self
        }
    }

    /// The same measurements without the class's forks: the box ends where its points do
    /// ([`SizePrior::forks_m`]).
    pub fn without_forks(&self) -> Self {
        Self {
            forks: 0.0,
            ..*self
        }
    }

    /// The same measurements with the length axis settled: not [`Self::swappable`] (a second
    /// look chose it, [`super::stack`]).
    pub fn settled(&self) -> Self {
        Self {
            swappable: false,
            ..*self
        }
    }

    /// The box of the spans as measured, nothing grown.
    pub fn measured(&self) -> FloorBox {
        self.make(
            (self.length.lo, self.length.hi),
            (self.width.lo, self.width.hi),
            Assumed::default(),
        )
    }

    /// The whole box, its assumed extents grown as `growth` says (and past a seen mast by the
    /// class's forks, which makes the length assumed).
    pub fn reading(&self, growth: Growth) -> FloorBox {
        let length = self.length_with_forks();
        let mut assumed = Assumed {
            length: length.len() > self.length.len(),
            ..Assumed::default()
        };
        let extent = |sp: Span, range: Option<[f64; 3]>, shorter: bool, flag: &mut bool| match range
        {
            Some([lo, typ, _]) if grows(sp, range) => {
                *flag = true;
                let target = if shorter { (lo + typ) / 2.0 } else { typ };
                sp.grown(target.max(sp.len()))
            }
            _ => (sp.lo, sp.hi),
        };
        let l = extent(
            length,
            self.length_range,
            growth.shorter_length,
            &mut assumed.length,
        );
        let w = extent(
            self.width,
            self.width_range,
            growth.shorter_width,
            &mut assumed.width,
        );
        self.make(l, w, assumed)
    }

    fn make(&self, (l0, l1): (f64, f64), (w0, w1): (f64, f64), mut assumed: Assumed) -> FloorBox {
        assumed.height = self.height_assumed;
        let (top, bottom) = (self.top, self.bottom);
        // Back from the length / width axes to (e1, e2).
        let (lc, wc) = ((l0 + l1) / 2.0, (w0 + w1) / 2.0);
        let (sy, cy) = self.yaw.sin_cos();
        let center = [lc * cy - wc * sy, lc * sy + wc * cy, (bottom + top) / 2.0];
        FloorBox {
            center,
            size: [l1 - l0, top - bottom, w1 - w0],
            yaw_rad: super::oriented::normalize_half_turn(self.yaw),
            assumed,
        }
    }
}

/// Whether span `sp` is grown to its class's `range`: shorter than the smallest (by more than
/// [`SHORT_SHARE`] allows), or cut off and shorter than the typical.
fn grows(sp: Span, range: Option<[f64; 3]>) -> bool {
    range.is_some_and(|[lo, typ, _]| {
        sp.len() < SHORT_SHARE * lo || (!sp.whole() && sp.len() < typ - OPEN_TOLERANCE_M)
    })
}

/// The buffers of [`fit`], reused between boxes.
#[derive(Debug, Default, Clone)]
pub struct Scratch {
    /// The points (and their cut-off marks) within a trimmed box, for its second fit.
    kept: Vec<[f64; 3]>,
    kept_cut: Vec<i8>,
    bev: Vec<[f64; 2]>,
    thin: Vec<[f64; 2]>,
    h: Vec<f64>,
    a: Vec<f64>,
    b: Vec<f64>,
    sorted: Vec<f64>,
    /// The heights of an end's stretch ([`end_tops`]).
    zone: Vec<f64>,
}

/// The camera-frame point of floor-frame coordinates `(along e1, along e2, height)`.
pub fn to_camera(gravity: &Gravity, f: [f64; 3]) -> Option<[f64; 3]> {
    Some(FloorFrame::new(gravity)?.to_camera(f))
}

/// The floor frame of a [`Gravity`], its axes found once, for many [`FloorFrame::to_camera`]s.
pub(crate) struct FloorFrame {
    e1: [f64; 3],
    e2: [f64; 3],
    up: [f64; 3],
    offset: f64,
}

impl FloorFrame {
    /// `None` when the gravity has no heading ([`Gravity::axes`]).
    pub(crate) fn new(g: &Gravity) -> Option<Self> {
        let (e1, e2) = g.axes()?;
        Some(Self {
            e1,
            e2,
            up: g.up,
            offset: g.offset_m.unwrap_or(0.0),
        })
    }

    /// The floor-frame coordinates `(along e1, along e2, height)` of camera-frame point `p`
    /// (the height above the floor when it is known, else along up from the camera).
    pub(crate) fn to_floor(&self, p: [f64; 3]) -> [f64; 3] {
        [
            dot(p, self.e1),
            dot(p, self.e2),
            dot(p, self.up) + self.offset,
        ]
    }

    /// The camera-frame point of floor-frame coordinates `(along e1, along e2, height)`.
    pub(crate) fn to_camera(&self, f: [f64; 3]) -> [f64; 3] {
        let h = f[2] - self.offset;
        std::array::from_fn(|i| f[0] * self.e1[i] + f[1] * self.e2[i] + h * self.up[i])
    }
}

/// The camera-frame direction of yaw `yaw` (from `e1` towards `e2`) in `gravity`'s floor frame.
pub fn yaw_direction(gravity: &Gravity, yaw: f64) -> Option<[f64; 3]> {
    let (e1, e2) = gravity.axes()?;
    let (s, c) = yaw.sin_cos();
    Some([
        c * e1[0] + s * e2[0],
        c * e1[1] + s * e2[1],
        c * e1[2] + s * e2[2],
    ])
}

#[cfg(test)]
#[path = "amodal_tests.rs"]
pub(crate) mod tests;
