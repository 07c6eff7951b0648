//! A mask read along its whole depth (ours, `mask_depth = "grown"`): the filter's kept depth
//! range grown, for the amodal pose, over the mask's own readings while they stay dense.
//!
//! The paper's filter keeps one dominant depth region of what it reads. Inside a box that drops
//! the background, but inside a segmentation mask, which already leaves the background out, it
//! mostly drops the object's own far parts: a forklift seen at an angle spans metres of depth
//! and keeps its nearest metre. [`Growth::grow`] extends the kept range bin by bin
//! ([`BIN_M`]) towards nearer and farther depths while every next bin holds at least
//! [`MIN_SHARE`] of the mask's readings, and never past the class's largest size from the kept
//! range: a sparse fringe (a stereo sensor's flying pixels at the mask's edges, a mask that
//! leaks onto the wall behind across a gap) stops it. The perception core then keeps the grown
//! range within the depth gate's limits when the gate is on. The 2D kept mask stays the
//! filter's.
//!
//! Raw 16-bit depth is counted by raw value first and each value's count put in its bin: the
//! same bins as converting each pixel, one conversion a value instead of one a pixel.
//!
//! Pure: no I/O; the histogram and raw-value buffers are reused.

use crate::image::{
    key_raw, raw_key, DepthImage, DepthRange, DepthView, Pixel, Roi, TypedDepthView,
};

/// The growth's depth step, metres.
pub const BIN_M: f64 = 0.05;

/// A bin the range grows into holds at least this share of the mask's readings within reach.
pub const MIN_SHARE: f64 = 0.001;

/// Bins at most (a reach so large is not an object's size).
const MAX_BINS: usize = 4096;

/// Reusable state of [`Growth::grow`].
#[derive(Debug, Default, Clone)]
pub struct Growth {
    hist: Vec<u32>,
    /// Raw depth: the mask's readings counted by raw value first (one array slot a value within
    /// reach, at most 65 536, and one for every other pixel), then each value's count put in its
    /// bin: the same bins as reading each pixel's metres, without a conversion a pixel.
    raw_counts: Vec<u32>,
}

impl Growth {
    /// `kept` grown over the readings of `roi`'s mask in `depth`, at most `reach_m` nearer and
    /// farther; `kept` itself when there is no mask, no finite range or reach, or nothing to
    /// grow into. Never narrower than `kept`.
    pub fn grow(
        &mut self,
        depth: &DepthImage,
        roi: &Roi<'_>,
        kept: DepthRange,
        reach_m: f64,
    ) -> DepthRange {
        let usable = roi.mask.is_some()
            && kept.lo_m.is_finite()
            && kept.hi_m.is_finite()
            && kept.lo_m <= kept.hi_m
            && kept.hi_m < 1e5
            && reach_m.is_finite()
            && reach_m > 0.0;
        if !usable {
            return kept;
        }
        let base = kept.lo_m - reach_m;
        let bins = ((kept.hi_m + reach_m - base) / BIN_M).ceil();
        if !(1.0..=MAX_BINS as f64).contains(&bins) {
            return kept;
        }
        let bins = bins as usize;
        self.hist.clear();
        self.hist.resize(bins, 0);
        // The mask's readings within reach, read as the filter reads them (a region that does
        // not fit the image is read as nothing).
        let band = DepthRange {
            lo_m: base,
            hi_m: base + bins as f64 * BIN_M,
        };
        let n = match depth.view() {
            TypedDepthView::Raw16(view) => count_by_value(
                &view,
                roi,
                (band, base),
                &mut self.raw_counts,
                &mut self.hist,
            ),
            TypedDepthView::Metres32(view) => {
                count_by_pixel(&view, roi, (band, base), &mut self.hist)
            }
        };
        if n == 0 {
            return kept;
        }
        let need = ((n as f64 * MIN_SHARE).ceil() as u32).max(1);
        let bin_of = |z: f64| (((z - base) / BIN_M) as usize).min(bins - 1);
        let (mut lo, mut hi) = (bin_of(kept.lo_m), bin_of(kept.hi_m));
        while lo > 0 && self.hist[lo - 1] >= need {
            lo -= 1;
        }
        while hi + 1 < bins && self.hist[hi + 1] >= need {
            hi += 1;
        }
        DepthRange {
            lo_m: (base + lo as f64 * BIN_M).clamp(base, kept.lo_m),
            hi_m: (base + (hi + 1) as f64 * BIN_M).clamp(kept.hi_m, kept.hi_m + reach_m),
        }
    }
}

/// Adds to `hist` (bins of [`BIN_M`] from `base`) the readings of `roi`'s mask within `band`,
/// each pixel's metres read on its own. Returns how many were added.
fn count_by_pixel<P: Pixel>(
    view: &DepthView<'_, P>,
    roi: &Roi<'_>,
    (band, base): (DepthRange, f64),
    hist: &mut [u32],
) -> u64 {
    let mut n = 0u64;
    if let Some(keys) = view.key_range(&band) {
        roi.for_each_kept(view, &keys, |_, _, key| {
            if let Some(h) = hist.get_mut(((view.metres(key) - base) / BIN_M) as usize) {
                *h += 1;
                n += 1;
            }
        });
    }
    n
}

/// [`count_by_pixel`] for raw depth, to the same counts: the readings counted by raw value into
/// `counts` first (one slot a value within `band`, at most 65 536, and one past them for every
/// other pixel), then each value's count added to its bin, one conversion a value instead of one
/// a pixel.
fn count_by_value(
    view: &DepthView<'_, u16>,
    roi: &Roi<'_>,
    (band, base): (DepthRange, f64),
    counts: &mut Vec<u32>,
    hist: &mut [u32],
) -> u64 {
    let Some(keys) = view.key_range(&band) else {
        return 0;
    };
    let lo = usize::from(key_raw(*keys.start()));
    let span = usize::from(key_raw(*keys.end())).saturating_sub(lo) + 1;
    // One slot a raw value within the band, and one past them for every other pixel (outside
    // the band, no reading, or off the mask): each pixel adds to a slot without a branch.
    counts.clear();
    counts.resize(span + 1, 0);
    let slot = |raw: u16| usize::from(raw).wrapping_sub(lo).min(span);
    roi.for_each_row(view, |_, row, mask| match mask {
        Some(m) => {
            for (&raw, &mv) in row.iter().zip(m) {
                counts[slot(raw)] += u32::from(mv != 0);
            }
        }
        None => {
            for &raw in row {
                counts[slot(raw)] += 1;
            }
        }
    });
    let mut n = 0u64;
    for (value, &c) in (lo..).zip(&counts[..span]) {
        let Ok(value) = u16::try_from(value) else {
            break;
        };
        if c == 0 {
            continue;
        }
        if let Some(h) = hist.get_mut(((view.metres(raw_key(value)) - base) / BIN_M) as usize) {
            *h += c;
            n += u64::from(c);
        }
    }
    n
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image::PixelBox;

    /// A 40 x 10 mask over a surface receding from 2 m to 2.78 m across its columns (2 cm a
    /// column), with a stereo-like fringe: two pixels at 5.5 m and two at 1.0 m.
    fn receding() -> (DepthImage, Vec<u8>, PixelBox) {
        let depth = DepthImage::metres_from_fn(40, 10, |u, v| match (u, v) {
            (0, 0) | (1, 0) => 5.5,
            (2, 0) | (3, 0) => 1.0,
            _ => 2.0 + 0.02 * u as f32,
        });
        let bbox = PixelBox {
            x1: 0,
            y1: 0,
            x2: 39,
            y2: 9,
        };
        (depth, vec![1u8; 400], bbox)
    }

    /// `depth` (the mask and box of [`receding`]) grown from 2.0 .. 2.5 m with a 5 m reach,
    /// checked to reach the receding surface's 2.0 .. 2.78 m, to the bin edges around it.
    fn grown_over_the_surface(depth: &DepthImage) -> DepthRange {
        let (_, mask, bbox) = receding();
        let roi = Roi::masked(bbox, &mask);
        let kept = DepthRange {
            lo_m: 2.0,
            hi_m: 2.5,
        };
        let g = Growth::default().grow(depth, &roi, kept, 5.0);
        assert!((1.95 - 1e-9..=2.0).contains(&g.lo_m), "{g:?}");
        assert!((2.78..=2.85 + 1e-9).contains(&g.hi_m), "{g:?}");
        g
    }

    #[test]
    fn the_kept_range_grows_over_the_dense_readings_and_stops_at_a_sparse_fringe() {
        let (depth, mask, bbox) = receding();
        let roi = Roi::masked(bbox, &mask);
        let kept = DepthRange {
            lo_m: 2.0,
            hi_m: 2.5,
        };
        let g = grown_over_the_surface(&depth);
        // The fringe pixels lie past empty bins: not reached.
        assert!(g.hi_m < 5.0 && g.lo_m > 1.5, "{g:?}");
        // The reach bounds it: 0.1 m beyond the kept range at most.
        let g = Growth::default().grow(&depth, &roi, kept, 0.1);
        assert!(g.hi_m <= 2.6 + 1e-9 && g.hi_m > 2.55, "{g:?}");
    }

    #[test]
    fn raw_depth_is_counted_by_value_to_the_same_bins_as_pixel_by_pixel() {
        // Raw values over a wide span (a few at the band's ends and past it, repeats, no
        // readings), at depth scales that put bin edges between and on raw values; through a
        // mask that keeps about two pixels of three, and through the whole box.
        let (w, h) = (64, 48);
        let raw: Vec<u16> = (0..w * h)
            .map(|i| match i % 97 {
                0 => 0,
                1 => u16::MAX,
                _ => (800 + (i * 7919) % 9000) as u16,
            })
            .collect();
        let mask: Vec<u8> = (0..w * h).map(|i| u8::from(i % 3 != 0)).collect();
        let bbox = PixelBox {
            x1: 0,
            y1: 0,
            x2: w - 1,
            y2: h - 1,
        };
        let mut counted = 0;
        for (roi, scale) in [1.0, 0.1, 0.25, 2.5]
            .into_iter()
            .flat_map(|scale| [(Roi::masked(bbox, &mask), scale), (Roi::boxed(bbox), scale)])
        {
            let view = DepthView::<u16> {
                width: w,
                height: h,
                data: &raw,
                scale,
            };
            for (lo_m, hi_m) in [(1.0, 3.0), (0.5, 9.0), (2.349, 2.351), (30.0, 40.0)] {
                let base = lo_m - 0.3;
                let bins = ((hi_m + 0.3 - base) / BIN_M).ceil() as usize;
                let band = DepthRange {
                    lo_m: base,
                    hi_m: base + bins as f64 * BIN_M,
                };
                let (mut a, mut b) = (vec![0u32; bins], vec![0u32; bins]);
                let n = count_by_pixel(&view, &roi, (band, base), &mut a);
                let m = count_by_value(&view, &roi, (band, base), &mut Vec::new(), &mut b);
                assert_eq!((n, &a), (m, &b), "scale {scale}, {lo_m}..{hi_m}");
                counted += n;
            }
        }
        assert!(counted > 5_000, "{counted}");
    }

    #[test]
    fn raw_depth_grows_as_metric_depth_does() {
        // The receding surface of `receding` in raw millimetres (2 cm a column), without the
        // fringe.
        let raw: Vec<u16> = (0..400).map(|i| 2000 + 20 * (i % 40) as u16).collect();
        let depth = DepthImage::from_raw_u16(40, 10, raw, 1.0).unwrap();
        grown_over_the_surface(&depth);
    }

    #[test]
    fn without_a_mask_or_a_finite_range_nothing_grows() {
        let (depth, mask, bbox) = receding();
        let kept = DepthRange {
            lo_m: 2.0,
            hi_m: 2.5,
        };
        let mut g = Growth::default();
        assert_eq!(g.grow(&depth, &Roi::boxed(bbox), kept, 5.0), kept);
        let roi = Roi::masked(bbox, &mask);
        assert_eq!(g.grow(&depth, &roi, DepthRange::ALL, 5.0), DepthRange::ALL);
        assert_eq!(g.grow(&depth, &roi, kept, f64::NAN), kept);
        assert_eq!(g.grow(&depth, &roi, kept, 1e9), kept);
        // A mask shorter than its box is not read.
        assert_eq!(
            g.grow(&depth, &Roi::masked(bbox, &mask[..10]), kept, 5.0),
            kept
        );
        // An empty mask: nothing to grow into.
        let none = vec![0u8; 400];
        assert_eq!(g.grow(&depth, &Roi::masked(bbox, &none), kept, 5.0), kept);
    }
}
