//! The free-space check of the amodal pose (ours, `free_space = true`): how far the box's
//! assumed part reaches, from what the camera sees through.
//!
//! The amodal fit grows an extent it could not measure to the class's typical one, towards the
//! end where the object is cut off or away from the camera ([`super::amodal`]). A box that
//! claims space the camera sees through (its pixels read a depth beyond the box) is too large
//! there: a solid object would hide what lies behind it. So the box is sampled on a grid of
//! points inside it, each projected into the depth image, and a sample is *seen through* when
//! its pixel reads farther than it by more than the sensor's noise. Each grown extent (the
//! length, the width, or both) is also read grown less far ([`Growth`]: halfway from the
//! class's smallest to its typical), and the reading seen through least is kept.
//!
//! When the class's prior lets either horizontal axis be the object's length (a face of a
//! near-square pallet, a partial view), the fit's choice rests on the extents alone; the
//! readings with the other axis taken for the length are scored alike, and the best of them
//! replaces the fit's when clearly better ([`Spans::swapped`]): a box grown sideways into
//! space the camera sees through is turned so that its assumed part lies where the camera
//! cannot see.
//!
//! Objects are not solid (a forklift's mast, a stillage's mesh, a pallet's fork pockets), so a
//! reading is scored by how much more its grown part is seen through than the measured part
//! (the object's own see-through share), and a reading replaces the default only when it is
//! better by a margin that grows with that share (the other axis's, by at least
//! [`SWAP_MARGIN`]). The measured part never changes; the direction of growth and the yaw only
//! with the other axis.
//!
//! Samples outside the image, behind the camera or on pixels without a reading count as not
//! seen through.
//!
//! The cost is bounded: [`SAMPLES`] projections a reading, at most five readings a box (the
//! measured part, the default and three shorter ones), up to four more when the other axis is
//! read too, none when nothing is grown. Pure: no I/O.

use super::amodal::{FloorBox, FloorFrame, Growth, Spans};
use super::{Gravity, Intrinsics};
use crate::image::{DepthView, Pixel};

/// Samples along the length and width of a box (each), and along its height.
const GRID: usize = 10;
const GRID_HEIGHT: usize = 3;
/// Samples a reading's box is read at.
pub const SAMPLES: usize = GRID * GRID * GRID_HEIGHT;
/// A sample is seen through when its pixel reads beyond it by more than this, metres, or
/// [`NOISE_SHARE`] of its depth when more (the sensors' noise grows with depth).
const SEEN_THROUGH_M: f64 = 0.05;
const NOISE_SHARE: f64 = 0.03;
/// A reading replaces the default one when its score is lower by this, times `1 +
/// POROUS_WEIGHT x` the measured part's see-through share.
const MARGIN: f64 = 0.02;
const POROUS_WEIGHT: f64 = 10.0;
/// The other axis's reading replaces a box's only when its score is lower by at least this
/// (a share of the box's samples): it turns the yaw a quarter, so it takes clear evidence. An
/// open-topped crate's inside is seen through, too.
const SWAP_MARGIN: f64 = 0.1;
/// Samples nearer the camera than this are not read, metres.
const MIN_DEPTH_M: f64 = 0.1;

/// What the camera sees of one box's [`SAMPLES`] samples. A sample that says nothing counts as
/// not seen through: a box mostly out of sight scores little either way.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Seen {
    /// Samples seen through.
    through: usize,
    /// Samples outside the measured part.
    outside: usize,
    /// Of those, seen through.
    outside_through: usize,
}

/// `n` of `of`, 0 when `of` is.
fn share(n: usize, of: usize) -> f64 {
    if of == 0 {
        0.0
    } else {
        n as f64 / of as f64
    }
}

/// Reads box `b`'s samples in `view`; `core` (the measured part) tells the samples outside it.
fn seen<P: Pixel>(
    view: &DepthView<'_, P>,
    k: &Intrinsics,
    frame: &FloorFrame,
    b: &FloorBox,
    core: Option<&FloorBox>,
) -> Seen {
    let (sy, cy) = b.yaw_rad.sin_cos();
    let core = core.map(|c| (c, c.yaw_rad.sin_cos()));
    let inside_core = |f: [f64; 3]| {
        core.is_none_or(|(c, (s, co))| {
            let (dx, dy) = (f[0] - c.center[0], f[1] - c.center[1]);
            let (l, w) = (dx * co + dy * s, -dx * s + dy * co);
            l.abs() <= c.size[0] / 2.0 + 1e-6 && w.abs() <= c.size[2] / 2.0 + 1e-6
        })
    };
    let cell = |i: usize, n: usize, size: f64| ((i as f64 + 0.5) / n as f64 - 0.5) * size;
    let mut out = Seen::default();
    for i in 0..GRID {
        let dl = cell(i, GRID, b.size[0]);
        for j in 0..GRID {
            let dw = cell(j, GRID, b.size[2]);
            let f = [
                b.center[0] + dl * cy - dw * sy,
                b.center[1] + dl * sy + dw * cy,
                0.0,
            ];
            let outside = !inside_core(f);
            for h in 0..GRID_HEIGHT {
                let c =
                    frame.to_camera([f[0], f[1], b.center[2] + cell(h, GRID_HEIGHT, b.size[1])]);
                let through = seen_through(view, k, c);
                out.through += usize::from(through);
                out.outside += usize::from(outside);
                out.outside_through += usize::from(outside && through);
            }
        }
    }
    out
}

/// Whether camera-frame point `c` is seen through; `false` when its pixel says nothing.
#[inline]
fn seen_through<P: Pixel>(view: &DepthView<'_, P>, k: &Intrinsics, c: [f64; 3]) -> bool {
    seen_beyond(view, k, c).unwrap_or(false)
}

fn seen_beyond<P: Pixel>(view: &DepthView<'_, P>, k: &Intrinsics, c: [f64; 3]) -> Option<bool> {
    if c[2].is_nan() || c[2] < MIN_DEPTH_M {
        return None;
    }
    let u = k.fx * c[0] / c[2] + k.cx;
    let v = k.fy * c[1] / c[2] + k.cy;
    // Also false for NaN.
    if !(u >= 0.0 && v >= 0.0 && u < view.width as f64 && v < view.height as f64) {
        return None;
    }
    let key = view.data.get(v as usize * view.width + u as usize)?.key();
    if key == P::NO_READING {
        return None;
    }
    Some(view.metres(key) > c[2] + SEEN_THROUGH_M.max(NOISE_SHARE * c[2]))
}

/// The reading of `spans` whose assumed part the camera sees through least (module doc); the
/// default reading when nothing is grown, or none is better by the margin. When the other
/// horizontal axis could be the length too ([`Spans::swappable`]), its readings are scored
/// alike and its best replaces this one's when better by the margin: the yaw turns a quarter,
/// and the second value says so. `None` when the gravity has no heading.
pub fn choose<P: Pixel>(
    view: &DepthView<'_, P>,
    k: &Intrinsics,
    gravity: &Gravity,
    spans: &Spans,
) -> Option<(FloorBox, bool)> {
    let (grows_length, grows_width) = spans.grows();
    if !(grows_length || grows_width) {
        // Nothing assumed: nothing to check, and no reading of the other axis can beat a
        // score of 0.
        return Some((spans.reading(Growth::default()), false));
    }
    let frame = FloorFrame::new(gravity)?;
    // The object's own see-through share, from its measured part: the same rectangle (and the
    // same samples) whichever axis is the length.
    let own = seen(view, k, &frame, &spans.measured(), None);
    let porous = share(own.through, SAMPLES);
    let margin = MARGIN * (1.0 + POROUS_WEIGHT * porous);
    let (score, best) = best_reading(view, k, &frame, spans, porous, margin);
    if !spans.swappable() {
        return Some((spans.reading(best), false));
    }
    let swapped = spans.swapped();
    let (other_score, other) = best_reading(view, k, &frame, &swapped, porous, margin);
    Some(if other_score < score - margin.max(SWAP_MARGIN) {
        (swapped.reading(other), true)
    } else {
        (spans.reading(best), false)
    })
}

/// The growth of the best reading of `spans` (see [`choose`]) and its score, for an object
/// whose measured part is seen through `porous` of its samples: another reading replaces the
/// default one when better by `margin`. Readings are scored without the class's forks
/// ([`Spans::without_forks`]): the camera sees past thin forks, as it does not past the
/// object's body, and every reading reaches past the mast alike.
fn best_reading<P: Pixel>(
    view: &DepthView<'_, P>,
    k: &Intrinsics,
    frame: &FloorFrame,
    spans: &Spans,
    porous: f64,
    margin: f64,
) -> (f64, Growth) {
    let (grows_length, grows_width) = spans.grows();
    if !(grows_length || grows_width) {
        return (0.0, Growth::default());
    }
    let plain = spans.without_forks();
    let default = plain.reading(Growth::default());
    let core = spans.measured();
    // How much more the part outside the measured one is seen through than the object itself,
    // times its share of the box.
    let score = |b: &FloorBox| {
        let s = seen(view, k, frame, b, Some(&core));
        (share(s.outside_through, s.outside) - porous).max(0.0) * share(s.outside, SAMPLES)
    };
    let mut best = (score(&default), Growth::default());
    let beat = best.0 - margin;
    for (shorter_length, shorter_width) in [(true, false), (false, true), (true, true)] {
        if (shorter_length && !grows_length) || (shorter_width && !grows_width) {
            continue;
        }
        let growth = Growth {
            shorter_length,
            shorter_width,
        };
        let s = score(&plain.reading(growth));
        if s < beat && s < best.0 {
            best = (s, growth);
        }
    }
    best
}

#[cfg(test)]
#[path = "free_space_tests.rs"]
mod tests;
