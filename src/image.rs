//! Camera images as the algorithms see them: depth in metres, 8-bit RGB, and inclusive pixel
//! boxes clipped to an image.
//!
//! Owns the unit conversion of depth: sources convert to metres once, here, and every algorithm
//! downstream works in metres. Depth is kept in `f64` so that histogram edges and bounds are
//! compared in the same precision as the reference implementation (paper mode is checked mask for
//! mask).

/// A depth image in metres, row-major. Invalid pixels are `0`, negative, NaN or infinite.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DepthImage {
    pub width: usize,
    pub height: usize,
    pub depth_m: Vec<f64>,
}

impl DepthImage {
    /// An image of the given size with every pixel invalid (0).
    pub fn new(width: usize, height: usize) -> Self {
        Self {
            width,
            height,
            depth_m: vec![0.0; width * height],
        }
    }

    /// Converts raw 16-bit depth as BOP stores it: millimetres = `raw * depth_scale`, and `0` is no
    /// reading. The result is `raw * depth_scale / 1000` in `f64`, in that order.
    pub fn from_raw_u16(width: usize, height: usize, raw: &[u16], depth_scale: f64) -> Self {
        let mut img = Self::default();
        img.fill_from_raw_u16(width, height, raw, depth_scale);
        img
    }

    /// Like [`DepthImage::from_raw_u16`], reusing this image's buffer.
    pub fn fill_from_raw_u16(
        &mut self,
        width: usize,
        height: usize,
        raw: &[u16],
        depth_scale: f64,
    ) {
        self.width = width;
        self.height = height;
        self.depth_m.clear();
        self.depth_m
            .extend(raw.iter().map(|&v| f64::from(v) * depth_scale / 1000.0));
    }

    /// The depth at `(u, v)`; `None` outside the image.
    pub fn get(&self, u: usize, v: usize) -> Option<f64> {
        if u < self.width && v < self.height {
            self.depth_m.get(v * self.width + u).copied()
        } else {
            None
        }
    }
}

/// Whether a depth value counts as a reading: finite and strictly positive.
#[inline]
pub fn is_valid_depth(depth_m: f64) -> bool {
    depth_m.is_finite() && depth_m > 0.0
}

/// An 8-bit RGB image, row-major, 3 bytes a pixel.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RgbImage {
    pub width: usize,
    pub height: usize,
    pub rgb: Vec<u8>,
}

/// An axis-aligned pixel box with **inclusive** bounds: columns `x1..=x2`, rows `y1..=y2`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct PixelBox {
    pub x1: usize,
    pub y1: usize,
    pub x2: usize,
    pub y2: usize,
}

impl PixelBox {
    /// The box of a BOP `[x, y, w, h]` (pixels `x..x+w-1`, `y..y+h-1`), clipped to a
    /// `width` x `height` image. `None` when the box is empty or lies outside the image.
    pub fn from_xywh(x: i64, y: i64, w: i64, h: i64, width: usize, height: usize) -> Option<Self> {
        if w <= 0 || h <= 0 {
            return None;
        }
        Self::from_corners_clipped(
            x,
            y,
            x.saturating_add(w - 1),
            y.saturating_add(h - 1),
            width,
            height,
        )
    }

    /// The box with inclusive corners `(x1, y1)`-`(x2, y2)`, clipped to the image. `None` when it
    /// is empty or lies outside the image.
    pub fn from_corners_clipped(
        x1: i64,
        y1: i64,
        x2: i64,
        y2: i64,
        width: usize,
        height: usize,
    ) -> Option<Self> {
        if width == 0 || height == 0 || x2 < x1 || y2 < y1 {
            return None;
        }
        let max_x = i64::try_from(width - 1).unwrap_or(i64::MAX);
        let max_y = i64::try_from(height - 1).unwrap_or(i64::MAX);
        if x2 < 0 || y2 < 0 || x1 > max_x || y1 > max_y {
            return None;
        }
        // Clamped into [0, max], so the casts are lossless.
        Some(Self {
            x1: x1.clamp(0, max_x) as usize,
            y1: y1.clamp(0, max_y) as usize,
            x2: x2.clamp(0, max_x) as usize,
            y2: y2.clamp(0, max_y) as usize,
        })
    }

    /// Columns covered; 0 for an inverted box (`x2 < x1`, which only a hand-built box can be).
    pub fn width(&self) -> usize {
        if self.x2 >= self.x1 {
            self.x2 - self.x1 + 1
        } else {
            0
        }
    }

    /// Rows covered; 0 for an inverted box.
    pub fn height(&self) -> usize {
        if self.y2 >= self.y1 {
            self.y2 - self.y1 + 1
        } else {
            0
        }
    }

    pub fn area(&self) -> usize {
        self.width() * self.height()
    }

    /// Whether this box fits inside a `width` x `height` image.
    pub fn fits(&self, width: usize, height: usize) -> bool {
        self.x1 <= self.x2 && self.y1 <= self.y2 && self.x2 < width && self.y2 < height
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_inverted_box_is_empty_not_a_panic() {
        let b = PixelBox {
            x1: 5,
            y1: 5,
            x2: 4,
            y2: 2,
        };
        assert_eq!((b.width(), b.height(), b.area()), (0, 0, 0));
        assert!(!b.fits(100, 100));
    }

    #[test]
    fn xywh_is_inclusive_and_clipped() {
        let b = PixelBox::from_xywh(2, 3, 4, 5, 100, 100).unwrap();
        assert_eq!((b.x1, b.y1, b.x2, b.y2), (2, 3, 5, 7));
        assert_eq!(b.area(), 20);
        let c = PixelBox::from_xywh(-5, 90, 10, 20, 100, 100).unwrap();
        assert_eq!((c.x1, c.y1, c.x2, c.y2), (0, 90, 4, 99));
        assert!(PixelBox::from_xywh(0, 0, 0, 5, 100, 100).is_none());
        assert!(PixelBox::from_xywh(200, 0, 5, 5, 100, 100).is_none());
    }

    #[test]
    fn raw_depth_converts_to_metres() {
        let d = DepthImage::from_raw_u16(2, 1, &[1500, 0], 0.1);
        assert_eq!(d.depth_m[0], 1500.0 * 0.1 / 1000.0);
        assert!(!is_valid_depth(d.depth_m[1]));
        assert!(!is_valid_depth(f64::NAN));
        assert!(!is_valid_depth(f64::INFINITY));
        assert!(!is_valid_depth(-1.0));
    }
}
