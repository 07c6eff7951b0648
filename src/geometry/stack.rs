//! Stacked objects (ours, off unless asked for): the HDF keeps every surface at the object's
//! depth, so a box around one pallet of a stack keeps the pallets above and below it too (the
//! paper's Fig. 14). [`HeightWindow`] narrows the kept pixels to the band of camera-frame
//! height (`Y`) of a class's known height that holds the most of them: the object the box was
//! drawn around covers most of its box, its neighbours only the box's edges.

use super::Intrinsics;
use crate::image::{with_depth_view, DepthImage, DepthRange, Roi};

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
