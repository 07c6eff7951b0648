//! Which depths reach every side of a box (ours; the perception core's `frame_check`,
//! [`crate::hdf::HdfFilter::framing`]). A detector draws its box around the object's visible
//! pixels, so the object's depths are found along all four sides of it. [`Sides`] reads the
//! valid depths in a band along each side once per box, into buffers it reuses, and says
//! whether a depth range reaches every side.

use crate::image::{is_valid_depth, DepthImage, DepthRange, Roi};

/// How far a side's band reaches into the box, as a share of the box's extent across that
/// side (at least one pixel): wide, as a detector's box is often looser than its object by a
/// few percent each way, and the object must still reach it; an occluder that covers more than
/// this share's complement of the box across a side still misses that side.
pub const BAND_SHARE: f64 = 0.3;
/// The bands are read on a pixel grid coarse enough for at most this many pixels of the whole
/// box (as the amodal pose reads its points), every side's band the grid's rows or columns
/// within it.
pub const MAX_GRID_PIXELS: usize = 1024;
/// A range reaches a side when it holds at least this share of the side's band readings (and
/// at least one of them). A band without readings (out of the sensor's range) counts as
/// reached.
pub const SIDE_SHARE: f64 = 0.02;

/// The readings in the bands along a box's sides: top, bottom, left, right.
#[derive(Debug, Default, Clone)]
pub struct Sides {
    depths: [Vec<f64>; 4],
}

impl Sides {
    /// Reads the bands of `roi`'s box in `depth` on a grid of at most [`MAX_GRID_PIXELS`] of
    /// the box, leaving out pixels outside `roi`'s mask and pixels without a reading. Reads
    /// nothing when the region does not fit the image.
    pub fn read(&mut self, depth: &DepthImage, roi: &Roi<'_>) {
        for d in &mut self.depths {
            d.clear();
        }
        if roi.check(depth.width, depth.height).is_err() {
            return;
        }
        let b = roi.bbox;
        let (w, h) = (b.x2 - b.x1 + 1, b.y2 - b.y1 + 1);
        let across = |n: usize| ((BAND_SHARE * n as f64).round() as usize).clamp(1, n);
        let (bw, bh) = (across(w), across(h));
        let stride = ((w * h) as f64 / MAX_GRID_PIXELS as f64)
            .sqrt()
            .ceil()
            .max(1.0) as usize;
        for v in (b.y1..=b.y2).step_by(stride) {
            let (top, bottom) = (v < b.y1 + bh, v + bh > b.y2);
            let mut take = |u: usize| {
                let (left, right) = (u < b.x1 + bw, u + bw > b.x2);
                let inside = roi
                    .mask
                    .is_none_or(|m| m.get((v - b.y1) * w + (u - b.x1)).is_some_and(|&x| x != 0));
                let z = depth.get(u, v).unwrap_or(0.0);
                if !(inside && is_valid_depth(z)) {
                    return;
                }
                for (d, on) in self.depths.iter_mut().zip([top, bottom, left, right]) {
                    if on {
                        d.push(z);
                    }
                }
            };
            if top || bottom {
                (b.x1..=b.x2).step_by(stride).for_each(&mut take);
            } else {
                // Only the left and right bands (they overlap in a narrow box), on the grid's
                // columns.
                let left_end = (b.x1 + bw).min(b.x2 + 1);
                let right_start = (b.x2 + 1 - bw).max(left_end);
                (b.x1..left_end)
                    .chain(right_start..=b.x2)
                    .filter(|u| (u - b.x1).is_multiple_of(stride))
                    .for_each(&mut take);
            }
        }
    }

    /// Whether the readings within `range` reach every side read last ([`SIDE_SHARE`]).
    pub fn frames(&self, range: DepthRange) -> bool {
        self.depths.iter().all(|d| {
            let n = d.iter().filter(|&&z| range.keeps(z)).count();
            d.is_empty() || (n > 0 && n as f64 >= SIDE_SHARE * d.len() as f64)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image::PixelBox;

    /// A 40 x 30 image at `far` metres with a 20 x 10 block at `near` in its lower middle.
    fn scene(near: f32, far: f32) -> DepthImage {
        DepthImage::metres_from_fn(40, 30, |u, v| {
            if (10..30).contains(&u) && (18..28).contains(&v) {
                near
            } else {
                far
            }
        })
    }

    fn range(lo_m: f64, hi_m: f64) -> DepthRange {
        DepthRange { lo_m, hi_m }
    }

    /// The region of the whole box with inclusive corners `(x1, y1)`, `(x2, y2)`.
    fn boxed(x1: usize, y1: usize, x2: usize, y2: usize) -> Roi<'static> {
        Roi::boxed(PixelBox { x1, y1, x2, y2 })
    }

    #[test]
    fn an_occluder_in_front_misses_the_top_and_the_object_behind_frames_the_box() {
        let depth = scene(2.0, 8.0);
        let mut s = Sides::default();
        s.read(&depth, &boxed(5, 5, 34, 27));
        assert!(!s.frames(range(1.5, 2.5)));
        assert!(s.frames(range(7.5, 8.5)));
        // A box drawn around the block alone: the block frames it.
        s.read(&depth, &boxed(10, 18, 29, 27));
        assert!(s.frames(range(1.5, 2.5)));
        assert!(!s.frames(range(7.5, 8.5)));
    }

    #[test]
    fn a_side_without_readings_counts_as_reached_and_the_mask_is_respected() {
        // Nothing read in the top half: only the bottom, left and right bands decide.
        let depth = DepthImage::metres_from_fn(20, 20, |_, v| if v < 10 { 0.0 } else { 3.0 });
        let mut s = Sides::default();
        let b = PixelBox {
            x1: 0,
            y1: 0,
            x2: 19,
            y2: 19,
        };
        s.read(&depth, &Roi::boxed(b));
        assert!(s.frames(range(2.5, 3.5)));
        // A mask that leaves out the bottom rows: the bottom band has no readings left either.
        let mask: Vec<u8> = (0..400).map(|i| u8::from(i / 20 < 18) * 255).collect();
        s.read(&depth, &Roi::masked(b, &mask));
        assert!(s.frames(range(2.5, 3.5)));
        assert!(!s.frames(range(5.0, 6.0)));
        // A box that does not fit the image reads nothing: every range frames it.
        s.read(&depth, &boxed(0, 0, 25, 5));
        assert!(s.frames(range(5.0, 6.0)));
    }
}
