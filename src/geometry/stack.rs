//! Stacked objects. Two things, both ours:
//!
//! - **The height window** (off unless asked for): the HDF keeps every surface at the object's
//!   depth, so a box around one pallet of a stack keeps the pallets above and below it too (the
//!   paper's Fig. 14). [`HeightWindow`] narrows the kept pixels to the band of camera-frame
//!   height (`Y`) of a class's known height that holds the most of them: the object the box was
//!   drawn around covers most of its box, its neighbours only the box's edges.
//! - **One length axis a stack** (`align_stacks`, on by default with the amodal pose): objects
//!   of one class stacked on each other share their footprint (pallets on pallets, crates on
//!   crates), but the camera sees it best on the top one, whose top face it sees from above; of
//!   the ones below it sees a front face, whose length the class's prior often cannot place (a
//!   0.8 m face is a EUR pallet's width or a half pallet's length). [`Stacks::misaligned`]
//!   finds, among a frame's amodal boxes, those stacked under a box of their class whose length
//!   axis is a quarter turn from theirs; the perception core turns them
//!   ([`turn`]), the free-space check choosing again how far their assumed part grows.
//!   Goods stored side by side share their axis too (KLTs in a layer on a pallet, a row of
//!   pallets): among boxes read through their masks, a stack or a row ([`side_by_side`]) whose
//!   members include boxes their prior settles turns its open members to the settled ones'
//!   axis, ahead of the top box's.

use super::amodal::FloorBox;
use super::oriented::normalize_half_turn;
use super::{free_space, AmodalFit, Intrinsics};
use crate::image::{with_depth_view, DepthImage, DepthRange, DepthView, Pixel, Roi};

/// Two boxes are stacked when their centres lie within this share of the narrower footprint's
/// shorter side of each other, seen from above (a footprint read from a partial view is off by
/// part of a side; a neighbouring stack is a side away).
const STACK_REACH: f64 = 0.7;
/// ... and the upper one's centre lies at least this share of the lower box's height above the
/// lower one's (less is side by side) ...
const STACK_RISE_MIN: f64 = 0.5;
/// ... and at most this share of the shorter one's height above where they would touch (the
/// upper box's bottom on the lower one's top; more is a gap, a rack's shelf or a box of
/// another class between them: KLTs on a pallet on KLTs are two stacks, and need not share a
/// footprint). For two boxes of one height, 1.5 of it.
const STACK_RISE_SLACK: f64 = 0.5;
/// A frame's boxes beyond this many are not looked at together (the cost is quadratic).
pub const MAX_STACKED_BOXES: usize = 512;
/// Two boxes side by side lie level: their bottoms within this share of the shorter one's
/// height of each other ...
const ROW_LEVEL_SHARE: f64 = 0.5;
/// ... their orientations within this of each other modulo a quarter turn, radians (as a
/// track's orientation check: 12 degrees) ...
const ROW_ALIGN_RAD: f64 = 12.0 * std::f64::consts::PI / 180.0;
/// ... their centres apart along one of their common axes by at least this share of the
/// narrower footprint's shorter side (less overlaps: one object, or a stack) and at most the
/// two longer sides' half-sum plus [`ROW_GAP_M`] (a footprint read a quarter off is no
/// longer than that) ...
const ROW_MIN_APART_SHARE: f64 = 0.5;
const ROW_GAP_M: f64 = 0.1;
/// ... and across it by at most this share of the wider footprint's shorter side (the front
/// faces of a row lie in line; a box grown the wrong way from its face moves its centre back
/// by part of a side).
const ROW_ACROSS_SHARE: f64 = 0.5;

/// Reusable state of the height window: the kept pixels' heights and the box-local mask.
#[derive(Debug, Default, Clone)]
pub struct HeightWindow {
    /// (camera Y in metres, box-local index) of each kept pixel.
    points: Vec<(f64, usize)>,
    mask: Vec<u8>,
}

impl HeightWindow {
    pub fn new() -> Self {
        Self::default()
    }

    /// Narrows the pixels of `roi` whose depth lies in `kept` to the `height_m` band of camera Y
    /// with the most of them (the lowest such band on ties). Returns the band `(top, bottom)`
    /// in metres; [`HeightWindow::mask`] then holds the box-local mask (255 = kept) for
    /// [`Roi::masked`]. `None` when nothing is kept, the intrinsics cannot back-project or
    /// `height_m` is not a positive number.
    pub fn narrow(
        &mut self,
        depth: &DepthImage,
        roi: &Roi<'_>,
        kept: &DepthRange,
        k: &Intrinsics,
        height_m: f64,
    ) -> Option<(f64, f64)> {
        if !(k.is_valid() && height_m.is_finite() && height_m > 0.0) {
            return None;
        }
        let b = roi.bbox;
        let w = b.width();
        self.points.clear();
        let points = &mut self.points;
        with_depth_view!(depth, |view| {
            let keys = view.key_range(kept)?;
            roi.for_each_kept(&view, &keys, |u, v, key| {
                let y = (v as f64 - k.cy) * view.metres(key) / k.fy;
                points.push((y, (v - b.y1) * w + (u - b.x1)));
            });
        });
        if self.points.is_empty() {
            return None;
        }
        self.points.sort_unstable_by(|a, c| a.0.total_cmp(&c.0));
        // Two pointers: the window [y[j], y[j] + height] ending at each point.
        let (mut j, mut best, mut top) = (0, 0, self.points[0].0);
        for i in 0..self.points.len() {
            while self.points[i].0 - self.points[j].0 > height_m {
                j += 1;
            }
            if i + 1 - j > best {
                best = i + 1 - j;
                top = self.points[j].0;
            }
        }
        let bottom = top + height_m;
        self.mask.clear();
        self.mask.resize(b.area(), 0);
        for &(y, i) in &self.points {
            if top <= y && y <= bottom {
                self.mask[i] = 255;
            }
        }
        Some((top, bottom))
    }

    /// The box-local mask of the last [`HeightWindow::narrow`].
    pub fn mask(&self) -> &[u8] {
        &self.mask
    }
}

/// One amodal box of a frame for [`Stacks::misaligned`]: its class and its box in the frame's
/// floor frame (the one gravity of the frame), and whether it may be turned (else its prior
/// settles its length axis: [`AmodalFit::can_turn`]).
#[derive(Debug, Clone, Copy)]
pub struct Placed {
    pub class_id: u32,
    pub floor_box: FloorBox,
    pub can_turn: bool,
    /// Read through its detection's mask. A box read whole holds what else lies at the
    /// object's depth, and its faces are as often theirs: it neither votes nor is turned by
    /// votes, only to its stack's top box.
    pub masked: bool,
    /// Its class is stored side by side in rows ([`crate::geometry::ClassMotion::Carried`]:
    /// goods, not vehicles).
    pub in_rows: bool,
}

/// Reusable state of [`Stacks::misaligned`].
#[derive(Debug, Default, Clone)]
pub struct Stacks {
    parent: Vec<usize>,
    /// The top box of each stack, by root.
    top: Vec<usize>,
    /// Each box's stack (its root in `parent`).
    stack: Vec<usize>,
    /// The union-find forest of stacks and rows.
    group: Vec<usize>,
}

impl Stacks {
    pub fn new() -> Self {
        Self::default()
    }

    /// The indices (ascending) of the boxes of `boxes` to turn a quarter, into `out` (cleared
    /// first): those that may be turned whose length axis is more than 45 degrees from their
    /// group's. A stack is the boxes of one class linked by being on each other
    /// ([`on_each_other`]); a group is the masked boxes of one class linked by a stack or by
    /// lying side by side in a row ([`side_by_side`], classes stored in rows only). A masked
    /// box follows the settled masked boxes of its group (it is turned when more of them lie
    /// a quarter from it than along it); any other box, and one whose group has none settled,
    /// follows its stack's top box (the one whose top is highest; the first on ties). Without
    /// `settled_lead`, every box follows its stack's top box (and no rows are joined). Nothing
    /// when there are more than [`MAX_STACKED_BOXES`].
    pub fn misaligned(&mut self, boxes: &[Placed], settled_lead: bool, out: &mut Vec<usize>) {
        out.clear();
        let n = boxes.len();
        if !(2..=MAX_STACKED_BOXES).contains(&n) {
            return;
        }
        self.parent.clear();
        self.parent.extend(0..n);
        for i in 0..n {
            for j in i + 1..n {
                let (a, b) = (&boxes[i], &boxes[j]);
                if a.class_id == b.class_id && on_each_other(&a.floor_box, &b.floor_box) {
                    let (ri, rj) = (root(&mut self.parent, i), root(&mut self.parent, j));
                    self.parent[ri.max(rj)] = ri.min(rj);
                }
            }
        }
        let top_of = |f: &FloorBox| f.center[2] + f.size[1] / 2.0;
        self.top.clear();
        self.top.extend(0..n);
        self.stack.clear();
        for i in 0..n {
            let r = root(&mut self.parent, i);
            self.stack.push(r);
            if top_of(&boxes[i].floor_box) > top_of(&boxes[self.top[r]].floor_box) {
                self.top[r] = i;
            }
        }
        // Groups: the stacks, joined where masked boxes of a class stored in rows lie side by
        // side.
        self.group.clone_from(&self.stack);
        for i in 0..n {
            for j in i + 1..n {
                let (a, b) = (&boxes[i], &boxes[j]);
                if settled_lead
                    && a.class_id == b.class_id
                    && a.masked
                    && b.masked
                    && a.in_rows
                    && b.in_rows
                    && side_by_side(&a.floor_box, &b.floor_box)
                {
                    let (ri, rj) = (root(&mut self.group, i), root(&mut self.group, j));
                    self.group[ri.max(rj)] = ri.min(rj);
                }
            }
        }
        for i in 0..n {
            self.group[i] = root(&mut self.group, i);
        }
        let quarter_off = |a: &Placed, b: &Placed| {
            normalize_half_turn(a.floor_box.yaw_rad - b.floor_box.yaw_rad).abs()
                > std::f64::consts::FRAC_PI_4
        };
        for (i, b) in boxes.iter().enumerate() {
            if !b.can_turn {
                continue;
            }
            // The settled masked boxes of its group, a quarter from it or along it.
            let (mut off, mut along) = (0usize, 0usize);
            if settled_lead && b.masked {
                for (j, o) in boxes.iter().enumerate() {
                    if j != i && o.masked && !o.can_turn && self.group[j] == self.group[i] {
                        if quarter_off(b, o) {
                            off += 1;
                        } else {
                            along += 1;
                        }
                    }
                }
            }
            let turn = if off + along > 0 {
                off > along
            } else {
                quarter_off(b, &boxes[self.top[self.stack[i]]])
            };
            if turn {
                out.push(i);
            }
        }
    }
}

/// The root of `i` in the union-find forest `parent` (each link points to a lower index),
/// halving the path on the way.
fn root(parent: &mut [usize], mut i: usize) -> usize {
    while parent[i] != i {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    i
}

/// Whether floor-frame boxes `a` and `b` lie on each other: their centres close seen from
/// above ([`STACK_REACH`]), one above the other by about where they touch ([`STACK_RISE_MIN`],
/// [`STACK_RISE_SLACK`]).
pub fn on_each_other(a: &FloorBox, b: &FloorBox) -> bool {
    let foot = |f: &FloorBox| f.size[0].min(f.size[2]);
    let apart = (a.center[0] - b.center[0]).hypot(a.center[1] - b.center[1]);
    let (lower, upper) = if a.center[2] <= b.center[2] {
        (a, b)
    } else {
        (b, a)
    };
    let rise = upper.center[2] - lower.center[2];
    let (hl, hu) = (lower.size[1], upper.size[1]);
    apart < STACK_REACH * foot(a).min(foot(b))
        && rise >= STACK_RISE_MIN * hl
        && rise <= (hl + hu) / 2.0 + STACK_RISE_SLACK * hl.min(hu)
}

/// Whether floor-frame boxes `a` and `b` lie side by side in a row: level
/// ([`ROW_LEVEL_SHARE`]), turned alike modulo a quarter ([`ROW_ALIGN_RAD`]), and their centres
/// apart along one of `a`'s axes by about a side ([`ROW_MIN_APART_SHARE`], [`ROW_GAP_M`]) and
/// in line across it ([`ROW_ACROSS_SHARE`]). Which side is the length does not matter: that is
/// what a row is asked to tell.
pub fn side_by_side(a: &FloorBox, b: &FloorBox) -> bool {
    let bottom = |f: &FloorBox| f.center[2] - f.size[1] / 2.0;
    if (bottom(a) - bottom(b)).abs() > ROW_LEVEL_SHARE * a.size[1].min(b.size[1]) {
        return false;
    }
    let quarter = std::f64::consts::FRAC_PI_2;
    let turn = (a.yaw_rad - b.yaw_rad).rem_euclid(quarter);
    if turn.min(quarter - turn) > ROW_ALIGN_RAD {
        return false;
    }
    let (dx, dy) = (b.center[0] - a.center[0], b.center[1] - a.center[1]);
    let (s, c) = a.yaw_rad.sin_cos();
    let (u, v) = ((dx * c + dy * s).abs(), (-dx * s + dy * c).abs());
    let (apart, across) = (u.max(v), u.min(v));
    let longer = |f: &FloorBox| f.size[0].max(f.size[2]);
    let shorter = |f: &FloorBox| f.size[0].min(f.size[2]);
    apart >= ROW_MIN_APART_SHARE * shorter(a).min(shorter(b))
        && apart <= (longer(a) + longer(b)) / 2.0 + ROW_GAP_M
        && across <= ROW_ACROSS_SHARE * shorter(a).max(shorter(b))
}

/// The box of `fit` turned a quarter ([`AmodalFit::turned_spans`]): with `free_space`, read
/// as the free-space check reads it (how far the assumed part grows), else grown to the
/// class's typical extents. `None` when the gravity has no heading.
pub fn turn<P: Pixel>(
    view: &DepthView<'_, P>,
    k: &Intrinsics,
    fit: &AmodalFit,
    free_space: bool,
) -> Option<FloorBox> {
    let spans = fit.turned_spans();
    if free_space {
        free_space::choose(view, k, &fit.gravity, &spans).map(|(b, _)| b)
    } else {
        Some(spans.reading(super::amodal::Growth::default()))
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::image::PixelBox;

    /// Three "pallets" stacked at 2 m, seen by a level camera (f = 100 px, cy = 50: a row is
    /// 2 cm at 2 m), with a seam row without reading between them: the box (rows 46..=57) is
    /// drawn around the middle one (rows 48..=55) and catches a row of each neighbour (46, 57).
    pub(crate) fn stacked_pallets() -> (DepthImage, Intrinsics, PixelBox) {
        let k = Intrinsics {
            fx: 100.0,
            fy: 100.0,
            cx: 50.0,
            cy: 50.0,
        };
        let depth =
            DepthImage::metres_from_fn(100, 100, |_, v| if v == 47 || v == 56 { 0.0 } else { 2.0 });
        let bbox = PixelBox {
            x1: 20,
            y1: 46,
            x2: 79,
            y2: 57,
        };
        (depth, k, bbox)
    }

    /// A floor-frame box centred at `(x, y)`, its bottom `z0` above the floor.
    fn placed(class_id: u32, x: f64, y: f64, z0: f64, size: [f64; 3], yaw: f64) -> Placed {
        Placed {
            class_id,
            floor_box: FloorBox {
                center: [x, y, z0 + size[1] / 2.0],
                size,
                yaw_rad: yaw,
                assumed: Default::default(),
            },
            can_turn: true,
            masked: true,
            in_rows: true,
        }
    }

    #[test]
    fn a_box_a_quarter_turn_from_its_stacks_top_is_turned() {
        use std::f64::consts::FRAC_PI_2;
        let eur = [1.2, 0.144, 0.8];
        let h = 0.144;
        let mut boxes = vec![
            // A stack of three (its footprint read a little off on each), the top one at yaw
            // 0.1: the middle one a quarter turn off, the bottom one 30 degrees off.
            placed(1, 0.0, 4.0, 0.0, eur, 0.1 + 30f64.to_radians()),
            placed(1, 0.2, 4.1, h, eur, 0.1 + FRAC_PI_2),
            placed(1, 0.1, 3.9, 2.0 * h, eur, 0.1),
            // Beside the stack, on the floor, turned: another stack.
            placed(1, 1.3, 4.0, 0.0, eur, FRAC_PI_2),
            // On top of the stack but of another class: its own stack.
            placed(3, 0.1, 4.0, 3.0 * h, [0.6, 0.28, 0.4], FRAC_PI_2),
            // A pallet above the stack with a gap (a rack's shelf): not on it.
            placed(1, 0.0, 4.0, 1.0, eur, FRAC_PI_2),
        ];
        let mut stacks = Stacks::new();
        let mut out = vec![99];
        stacks.misaligned(&boxes, true, &mut out);
        assert_eq!(out, vec![1]);
        // A box the prior lets be only one way round stays, and decides its stack: the top
        // (a quarter off it) and the bottom (60 degrees off) are turned to it.
        boxes[1].can_turn = false;
        stacks.misaligned(&boxes, true, &mut out);
        assert_eq!(out, vec![0, 2]);
        // Without the settled lead, the top decides and the settled one stays.
        stacks.misaligned(&boxes, false, &mut out);
        assert!(out.is_empty());
        // Read whole (not through masks), they follow the top box: the settled one stays.
        for b in &mut boxes {
            b.masked = false;
        }
        stacks.misaligned(&boxes, true, &mut out);
        assert!(out.is_empty());
        for b in &mut boxes {
            b.masked = true;
        }
        // The top decides: with the middle two swapped, the turned one on top, the bottom one
        // (60 degrees off it) and the one below it (a quarter off) are turned.
        boxes[1].can_turn = true;
        boxes[1].floor_box.center[2] += h;
        boxes[2].floor_box.center[2] -= h;
        stacks.misaligned(&boxes, true, &mut out);
        assert_eq!(out, vec![0, 2]);
        // Within 45 degrees of the top: left alone.
        boxes[0].floor_box.yaw_rad = 0.1 + FRAC_PI_2 - 40f64.to_radians();
        stacks.misaligned(&boxes, true, &mut out);
        assert_eq!(out, vec![2]);
        // Too many boxes to look at together: none.
        let many = vec![boxes[0]; MAX_STACKED_BOXES + 1];
        stacks.misaligned(&many, true, &mut out);
        assert!(out.is_empty());
    }

    #[test]
    fn a_row_takes_the_axis_of_its_settled_members() {
        use std::f64::consts::FRAC_PI_2;
        // 400 x 300 x 280 KLTs side by side on the floor, their 0.4 m faces in line along X
        // (4 m ahead): the one at the row's end (settled: its side seen too) along X, the
        // others read a quarter off, a few degrees apart.
        let klt = [0.4, 0.28, 0.3];
        let (r, x) = (0.03f64, [0.0, 0.41, 0.82, 1.23]);
        let mut boxes: Vec<Placed> = x
            .iter()
            .map(|&x| placed(3, x, 4.0, 0.0, klt, FRAC_PI_2 + r))
            .collect();
        // Read a quarter off, the footprint is 0.3 m along X and grown 0.4 m back: the
        // centres lie 0.05 m further back.
        for b in &mut boxes {
            b.floor_box.center[1] += 0.05;
        }
        boxes[3] = placed(3, 1.23, 4.0, 0.0, klt, -r);
        boxes[3].can_turn = false;
        let mut stacks = Stacks::new();
        let mut out = Vec::new();
        stacks.misaligned(&boxes, true, &mut out);
        assert_eq!(out, vec![0, 1, 2]);
        // Without the settled lead: no row, each box its own stack's top.
        stacks.misaligned(&boxes, false, &mut out);
        assert!(out.is_empty(), "{out:?}");
        // One settled each way turns nothing.
        boxes[0] = placed(3, 0.0, 4.0, 0.0, klt, FRAC_PI_2);
        boxes[0].can_turn = false;
        stacks.misaligned(&boxes, true, &mut out);
        assert!(out.is_empty(), "{out:?}");
        // Two settled a quarter off the third outvote it: the open one along the third is
        // turned.
        boxes[1].can_turn = false;
        boxes[2].floor_box.yaw_rad = -r;
        stacks.misaligned(&boxes, true, &mut out);
        assert_eq!(out, vec![2]);
        boxes[2].floor_box.yaw_rad = FRAC_PI_2 + r;
        boxes[1].can_turn = true;
        boxes[0].can_turn = true;
        boxes[0].floor_box.yaw_rad = FRAC_PI_2 + r;
        // A box read whole neither votes, nor follows the votes (alone, it is its stack's
        // top), nor links a row: the one beyond it stays.
        boxes[1].masked = false;
        stacks.misaligned(&boxes, true, &mut out);
        assert_eq!(out, vec![2]);
        boxes[3].masked = false;
        stacks.misaligned(&boxes, true, &mut out);
        assert!(out.is_empty(), "{out:?}");
        boxes[1].masked = true;
        boxes[3].masked = true;
        // A class not stored in rows (vehicles): no row.
        for b in &mut boxes {
            b.in_rows = false;
        }
        stacks.misaligned(&boxes, true, &mut out);
        assert!(out.is_empty(), "{out:?}");
        for b in &mut boxes {
            b.in_rows = true;
        }
        // Another class between them breaks the row: only the neighbour of the settled one
        // follows it.
        boxes[1].class_id = 1;
        stacks.misaligned(&boxes, true, &mut out);
        assert_eq!(out, vec![2]);
    }

    #[test]
    fn side_by_side_is_level_aligned_and_about_a_side_apart_in_line() {
        use std::f64::consts::FRAC_PI_2;
        let eur = [1.2, 0.144, 0.8];
        let b = |x: f64, y: f64, z0: f64, yaw: f64| placed(1, x, y, z0, eur, yaw).floor_box;
        let a = b(0.0, 5.0, 0.0, 0.2);
        let (s, c) = 0.2f64.sin_cos();
        // Along a's width axis by 0.8 m (touching), or along its length by 1.2 m.
        let at = |u: f64, v: f64| (u * c - v * s, 5.0 + u * s + v * c);
        let (x, y) = at(0.0, 0.8);
        assert!(side_by_side(&a, &b(x, y, 0.0, 0.2)));
        // Whichever way round either is read.
        assert!(side_by_side(&a, &b(x, y, 0.0, 0.2 + FRAC_PI_2 + 0.1)));
        let (x, y) = at(1.2, 0.0);
        assert!(side_by_side(&a, &b(x, y, 0.0, 0.2)));
        // Too far for any side (the longer sides' half-sum and 0.1 m: 1.3 m).
        let (x, y) = at(1.35, 0.0);
        assert!(!side_by_side(&a, &b(x, y, 0.0, 0.2)));
        // Overlapping: less than half the shorter side apart.
        let (x, y) = at(0.35, 0.0);
        assert!(!side_by_side(&a, &b(x, y, 0.0, 0.2)));
        // Out of line: 0.45 m across (half the shorter side: 0.4 m).
        let (x, y) = at(1.2, 0.45);
        assert!(!side_by_side(&a, &b(x, y, 0.0, 0.2)));
        // Turned 20 degrees from it, or on a level above (a stack's, or a rack's).
        let (x, y) = at(1.2, 0.0);
        assert!(!side_by_side(&a, &b(x, y, 0.0, 0.2 + 20f64.to_radians())));
        assert!(!side_by_side(&a, &b(x, y, 0.144, 0.2)));
        assert!(side_by_side(&a, &b(x, y, 0.05, 0.2)));
    }

    #[test]
    fn boxes_are_on_each_other_one_height_apart_and_close_seen_from_above() {
        let b = |x: f64, z0: f64| placed(0, x, 0.0, z0, [1.2, 0.144, 0.8], 0.0).floor_box;
        // The narrower footprint's shorter side is 0.8 m: within 0.56 m, seen from above.
        assert!(on_each_other(&b(0.0, 0.0), &b(0.5, 0.144)));
        assert!(!on_each_other(&b(0.0, 0.0), &b(0.6, 0.144)));
        // One above the other: at least half the lower's height, at most half a height past
        // touching (of one height: 1.5 times it).
        assert!(!on_each_other(&b(0.0, 0.0), &b(0.0, 0.05)));
        assert!(on_each_other(&b(0.0, 0.0), &b(0.0, 0.2)));
        assert!(!on_each_other(&b(0.0, 0.0), &b(0.0, 0.25)));
        // Either order.
        assert!(on_each_other(&b(0.0, 0.144), &b(0.1, 0.0)));
    }

    #[test]
    fn boxes_of_unequal_heights_are_on_each_other_only_where_they_touch() {
        // 300 x 200 x 147 KLTs under a pallet with 400 x 300 x 280 ones on it: the KLTs
        // touch their own kind only. The pallet (0.144 m) between the two layers puts the
        // upper layer's centres 0.358 m above the lower's, within 1.5 of the taller's height
        // (0.42 m) but past touching (0.2135 m) by more than half the shorter's (0.0735 m).
        let klt = |size: [f64; 3], z0: f64| placed(4, 0.0, 3.0, z0, size, 0.0).floor_box;
        let (small, tall) = ([0.3, 0.147, 0.2], [0.4, 0.28, 0.3]);
        let lower = klt(small, 0.147);
        assert!(on_each_other(&klt(small, 0.0), &lower));
        assert!(!on_each_other(&lower, &klt(tall, 2.0 * 0.147 + 0.144)));
        // Touching, or a few centimetres off it (a height read short): one stack.
        assert!(on_each_other(&lower, &klt(tall, 2.0 * 0.147)));
        assert!(on_each_other(&lower, &klt(tall, 2.0 * 0.147 + 0.06)));
    }

    #[test]
    fn keeps_the_band_the_box_is_drawn_around() {
        let (depth, k, bbox) = stacked_pallets();
        let roi = Roi::boxed(bbox);
        let all = DepthRange::ALL;
        let mut hw = HeightWindow::new();
        // A 0.15 m window spans 8 rows (0.14 m from the first to the last): only the middle
        // pallet's band holds 8 rows of points; any band reaching a neighbour holds 7.
        let (top, bottom) = hw.narrow(&depth, &roi, &all, &k, 0.15).unwrap();
        let kept_rows: Vec<usize> = (0..bbox.height())
            .filter(|r| hw.mask()[r * bbox.width()] == 255)
            .map(|r| r + bbox.y1)
            .collect();
        assert_eq!(kept_rows, (48..=55).collect::<Vec<_>>(), "{top} {bottom}");
        assert!((top - (48.0 - 50.0) * 2.0 / 100.0).abs() < 1e-12);
        assert!(hw
            .mask()
            .chunks(bbox.width())
            .all(|row| row.iter().all(|&m| m == row[0])));
        // Nothing kept, bad height, bad intrinsics: None.
        assert!(hw
            .narrow(
                &depth,
                &roi,
                &DepthRange {
                    lo_m: 3.0,
                    hi_m: 4.0
                },
                &k,
                0.15
            )
            .is_none());
        assert!(hw.narrow(&depth, &roi, &all, &k, 0.0).is_none());
        assert!(hw.narrow(&depth, &roi, &all, &k, f64::NAN).is_none());
        let bad = Intrinsics { fy: 0.0, ..k };
        assert!(hw.narrow(&depth, &roi, &all, &bad, 0.15).is_none());
    }
}
