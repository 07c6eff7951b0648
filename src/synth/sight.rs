//! Lines of sight through a scene's boxes, for placing movers where the camera sees them
//! ([`super::motion`]): [`Blockers`] files the boxes' world bounds in a bird's-eye grid, so that
//! a segment is tested only against the boxes of the cells it crosses, not against every box of
//! the scene (thousands, for each image of each placement try).
//!
//! Pure arithmetic; the grid is built once per scene and bounded in size.

/// A box's world bounds, `(lo, hi)`, metres.
pub type Bounds = ([f64; 3], [f64; 3]);

/// The grid's cell side, metres (a rack bay, a few boxes a cell).
const CELL_M: f64 = 1.0;
/// The most cells along either side of the grid: a larger scene gets larger cells.
const MAX_CELLS_PER_SIDE: usize = 1024;
/// How far each box's bounds are widened when filed, metres: a segment through a grid corner
/// crosses one of the cells around it, and a box touching that corner is filed in all of them.
const FILE_MARGIN_M: f64 = 1e-6;

/// The boxes that may stand in a line of sight, filed by the bird's-eye cells their bounds
/// cover.
#[derive(Debug, Clone)]
pub struct Blockers {
    boxes: Vec<Bounds>,
    origin: [f64; 2],
    cell: f64,
    nx: usize,
    ny: usize,
    /// Per cell (row-major, `nx` a row), the indices into `boxes` of the boxes it files.
    cells: Vec<Vec<u32>>,
}

impl Blockers {
    /// Files `boxes` (those with non-finite bounds are left out: they are no scene's).
    pub fn new(boxes: &[Bounds]) -> Self {
        let boxes: Vec<Bounds> = boxes
            .iter()
            .copied()
            .filter(|(lo, hi)| lo.iter().chain(hi).all(|v| v.is_finite()))
            .take(u32::MAX as usize)
            .collect();
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for (a, b) in &boxes {
            for i in 0..2 {
                lo[i] = lo[i].min(a[i] - FILE_MARGIN_M);
                hi[i] = hi[i].max(b[i] + FILE_MARGIN_M);
            }
        }
        if boxes.is_empty() {
            (lo, hi) = ([0.0; 2], [0.0; 2]);
        }
        // On whole metres: a box corner at round coordinates then sits exactly on a grid
        // corner, the case the filing margin is for.
        lo = lo.map(f64::floor);
        let extent = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(0.0);
        let cell = CELL_M.max(extent / MAX_CELLS_PER_SIDE as f64);
        let side =
            |i: usize| (((hi[i] - lo[i]) / cell).ceil() as usize).clamp(1, MAX_CELLS_PER_SIDE);
        let (nx, ny) = (side(0), side(1));
        let mut grid = Self {
            boxes,
            origin: lo,
            cell,
            nx,
            ny,
            cells: vec![Vec::new(); nx * ny],
        };
        for (k, (a, b)) in grid.boxes.iter().enumerate() {
            let (x0, y0) = grid.cell_of(a[0] - FILE_MARGIN_M, a[1] - FILE_MARGIN_M);
            let (x1, y1) = grid.cell_of(b[0] + FILE_MARGIN_M, b[1] + FILE_MARGIN_M);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    grid.cells[y * nx + x].push(k as u32);
                }
            }
        }
        grid
    }

    /// The cell holding bird's-eye point `(x, y)`, clamped to the grid.
    fn cell_of(&self, x: f64, y: f64) -> (usize, usize) {
        let c = |v: f64, o: f64, n: usize| {
            (((v - o) / self.cell).floor().max(0.0) as usize).min(n.saturating_sub(1))
        };
        (c(x, self.origin[0], self.nx), c(y, self.origin[1], self.ny))
    }

    /// Whether the segment from `a` to `b` passes through none of the boxes (touching one
    /// counts as passing through it); `false` for a segment with a non-finite end.
    pub fn clear(&self, a: [f64; 3], b: [f64; 3]) -> bool {
        if !a.iter().chain(&b).all(|v| v.is_finite()) {
            return false;
        }
        // The part of the segment over the grid, in cell units from its origin.
        let p0 = [
            (a[0] - self.origin[0]) / self.cell,
            (a[1] - self.origin[1]) / self.cell,
        ];
        let d = [(b[0] - a[0]) / self.cell, (b[1] - a[1]) / self.cell];
        let size = [self.nx as f64, self.ny as f64];
        let Some((t0, t1)) = clip(p0, d, [0.0; 2], size) else {
            return true;
        };
        // Walks the cells the clipped segment crosses (Amanatides and Woo's traversal).
        let start = [p0[0] + d[0] * t0, p0[1] + d[1] * t0];
        let end = [p0[0] + d[0] * t1, p0[1] + d[1] * t1];
        let cell = |v: f64, n: usize| (v.floor().max(0.0) as usize).min(n - 1);
        let (mut cx, mut cy) = (cell(start[0], self.nx), cell(start[1], self.ny));
        let (ex, ey) = (cell(end[0], self.nx), cell(end[1], self.ny));
        let axis = |i: usize, c: usize| -> (i64, f64, f64) {
            if d[i] > 0.0 {
                (1, (c as f64 + 1.0 - start[i]) / d[i], 1.0 / d[i])
            } else if d[i] < 0.0 {
                (-1, (start[i] - c as f64) / -d[i], -1.0 / d[i])
            } else {
                (0, f64::INFINITY, f64::INFINITY)
            }
        };
        let (sx, mut tx, dtx) = axis(0, cx);
        let (sy, mut ty, dty) = axis(1, cy);
        // A box filed in several cells is tested once for each: cheaper than remembering.
        for _ in 0..=(self.nx + self.ny) {
            let cell_boxes = &self.cells[cy * self.nx + cx];
            if cell_boxes
                .iter()
                .any(|&k| segment_hits_box(a, b, &self.boxes[k as usize]))
            {
                return false;
            }
            if (cx, cy) == (ex, ey) {
                break;
            }
            let step = |c: usize, s: i64, n: usize| {
                usize::try_from(c as i64 + s).map_or(c, |v| v.min(n - 1))
            };
            if tx < ty {
                cx = step(cx, sx, self.nx);
                tx += dtx;
            } else {
                cy = step(cy, sy, self.ny);
                ty += dty;
            }
        }
        true
    }
}

/// Whether the segment from `a` to `b` passes through the axis-aligned box `(lo, hi)` (the slab
/// test; touching counts).
pub fn segment_hits_box(a: [f64; 3], b: [f64; 3], (lo, hi): &Bounds) -> bool {
    clip(a, std::array::from_fn(|i| b[i] - a[i]), *lo, *hi).is_some()
}

/// The part `t0..=t1` of `0..=1` over which `a + t * d` lies within `lo..=hi` along every axis
/// (the slab test; touching counts), `None` when there is none. An axis along which `d` is
/// (nearly) zero holds the whole segment or none of it.
fn clip<const N: usize>(
    a: [f64; N],
    d: [f64; N],
    lo: [f64; N],
    hi: [f64; N],
) -> Option<(f64, f64)> {
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for i in 0..N {
        if d[i].abs() < 1e-12 {
            if a[i] < lo[i] || a[i] > hi[i] {
                return None;
            }
            continue;
        }
        let (u, v) = ((lo[i] - a[i]) / d[i], (hi[i] - a[i]) / d[i]);
        t0 = t0.max(u.min(v));
        t1 = t1.min(u.max(v));
        if t0 > t1 {
            return None;
        }
    }
    Some((t0, t1))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::rng::Rng;

    #[test]
    fn a_segment_hits_a_box_only_where_it_passes_through_it() {
        let unit = ([0.0, 0.0, 0.0], [1.0, 1.0, 1.0]);
        // Through it, ending inside it, and along its face.
        assert!(segment_hits_box([-1.0, 0.5, 0.5], [2.0, 0.5, 0.5], &unit));
        assert!(segment_hits_box([-1.0, 0.5, 0.5], [0.5, 0.5, 0.5], &unit));
        assert!(segment_hits_box([-1.0, 1.0, 0.5], [2.0, 1.0, 0.5], &unit));
        // Short of it, beside it, above it, and past its corner diagonally.
        assert!(!segment_hits_box([-2.0, 0.5, 0.5], [-0.1, 0.5, 0.5], &unit));
        assert!(!segment_hits_box([-1.0, 1.5, 0.5], [2.0, 1.5, 0.5], &unit));
        assert!(!segment_hits_box([-1.0, 0.5, 1.2], [2.0, 0.5, 1.1], &unit));
        assert!(!segment_hits_box([-1.0, 0.5, 0.5], [0.5, 2.5, 0.5], &unit));
    }

    /// Every box tested, one by one.
    fn brute_force(boxes: &[Bounds], a: [f64; 3], b: [f64; 3]) -> bool {
        boxes.iter().all(|bx| !segment_hits_box(a, b, bx))
    }

    #[test]
    fn the_grid_answers_as_every_box_tested_one_by_one() {
        let mut rng = Rng::new(7);
        // Boxes on whole metres too (their faces on the grid's lines), and a long wall.
        let mut boxes: Vec<Bounds> = (0..300)
            .map(|k| {
                let (x, y) = (rng.range(-20.0, 20.0), rng.range(-15.0, 15.0));
                let (x, y) = if k % 3 == 0 {
                    (x.round(), y.round())
                } else {
                    (x, y)
                };
                let (w, l, h) = (
                    rng.range(0.05, 1.5),
                    rng.range(0.05, 1.5),
                    rng.range(0.1, 3.0),
                );
                let z = rng.range(0.0, 2.0);
                ([x, y, z], [x + w, y + l, z + h])
            })
            .collect();
        boxes.push(([-25.0, 16.0, 0.0], [25.0, 16.2, 4.0]));
        let grid = Blockers::new(&boxes);
        let mut hits = 0;
        for k in 0..4000 {
            let mut p = || {
                let v = [
                    rng.range(-30.0, 30.0),
                    rng.range(-20.0, 20.0),
                    rng.range(0.0, 3.0),
                ];
                if k % 4 == 0 {
                    v.map(f64::round)
                } else {
                    v
                }
            };
            let (a, mut b) = (p(), p());
            match k % 10 {
                // Along an axis, straight up, and a point.
                1 => b[1] = a[1],
                2 => (b[0], b[1]) = (a[0], a[1]),
                3 => b = a,
                _ => {}
            }
            let want = brute_force(&boxes, a, b);
            hits += usize::from(!want);
            assert_eq!(grid.clear(a, b), want, "{a:?} -> {b:?}");
        }
        // Both answers came up often.
        assert!((800..3200).contains(&hits), "{hits}");
    }

    #[test]
    fn a_segment_through_a_grid_corner_still_meets_the_box_touching_it() {
        // The grid's lines are on whole metres; the second box's corner sits on the grid's
        // corner at (1, 1), and the diagonal passes exactly through it.
        let boxes = [
            ([0.0, 0.0, 0.0], [0.5, 0.5, 1.0]),
            ([1.0, 1.0, 0.0], [2.0, 2.0, 1.0]),
        ];
        assert!(segment_hits_box(
            [0.5, 1.5, 0.5],
            [1.5, 0.5, 0.5],
            &boxes[1]
        ));
        let grid = Blockers::new(&boxes);
        assert!(!grid.clear([0.5, 1.5, 0.5], [1.5, 0.5, 0.5]));
        assert!(!grid.clear([1.5, 0.5, 0.5], [0.5, 1.5, 0.5]));
        assert!(grid.clear([0.5, 1.5, 0.5], [0.75, 1.25, 0.5]));
    }

    #[test]
    fn no_boxes_block_nothing_and_bad_ends_are_not_clear() {
        let empty = Blockers::new(&[]);
        assert!(empty.clear([0.0; 3], [5.0, 5.0, 1.0]));
        let one = Blockers::new(&[([0.0; 3], [1.0; 3])]);
        assert!(!one.clear([f64::NAN, 0.0, 0.0], [1.0; 3]));
        assert!(!one.clear([0.0; 3], [f64::INFINITY, 0.0, 0.0]));
        // Far outside the grid on both ends, passing it by or through it.
        assert!(one.clear([-1e9, 5.0, 0.5], [1e9, 5.0, 0.5]));
        assert!(!one.clear([-1e9, 0.5, 0.5], [1e9, 0.5, 0.5]));
        // A box with a non-finite bound is left out.
        let bad = Blockers::new(&[([f64::NAN, 0.0, 0.0], [1.0; 3])]);
        assert!(bad.clear([-1.0, 0.5, 0.5], [2.0, 0.5, 0.5]));
    }
}
