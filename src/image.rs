//! Camera images as the algorithms see them: depth in the sensor's own type, 8-bit RGB,
//! inclusive pixel boxes clipped to an image, and the region of interest ([`Roi`]) that the
//! filter and the pose read.
//!
//! Owns the unit conversion of depth. A frame keeps its pixels as the sensor gave them: `u16`
//! raw values with a depth scale (RealSense, Azure Kinect, Orbbec, BOP PNGs, ROS `16UC1`; the
//! millimetres are `raw * depth_scale`) or `f32` metres (ROS `32FC1`, ZED). Metres are
//! computed where a value is used, in `f64` and exactly as the reference does
//! (`raw * depth_scale / 1000`, or the `f32` widened), so that paper mode stays mask-identical.
//!
//! Both conversions are monotone (non-decreasing) in the pixel's **key** ([`Pixel::key`]: the
//! raw value, or the bits of a positive `f32`), so a closed interval of metres is a closed
//! interval of keys ([`DepthImage::key_range`]): the hot loops compare integers and never
//! convert a pixel they do not keep.

use std::ops::RangeInclusive;

/// Largest depth scale accepted (millimetres per raw unit): beyond it `u16::MAX * scale` is no
/// longer a distance a camera measures.
pub const MAX_DEPTH_SCALE: f64 = 1000.0;

/// Why a depth image could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DepthError {
    #[error("depth image {width} x {height} needs {expected} pixels, got {got}")]
    Length {
        width: usize,
        height: usize,
        expected: usize,
        got: usize,
    },
    #[error("depth scale must be a finite number in (0, {MAX_DEPTH_SCALE}] millimetres per unit, got {0:e}")]
    Scale(f64),
}

/// A depth pixel type: how it orders and how it becomes metres.
pub trait Pixel: Copy + Send + Sync + 'static {
    /// The pixel's ordering key: [`Pixel::NO_READING`] for no reading (the smallest key), and
    /// above it a key whose order is the order of the metres it stands for. Signed 16-bit for
    /// raw depth, so that the hot loops use the packed signed min / max every x86-64 CPU has.
    type Key: Copy + Ord + Default + std::fmt::Debug + Send + Sync + 'static;
    /// The key of no reading, below every reading.
    const NO_READING: Self::Key;
    /// The largest key (a sentinel at or above every reading).
    const MAX_KEY: Self::Key;
    fn key(self) -> Self::Key;
    /// The metres of a key; `scale` is the image's depth scale (unused by metric types).
    fn metres(key: Self::Key, scale: f64) -> f64;
    /// The smallest key whose metres are `>= m`, and the largest whose metres are `<= m`,
    /// `None` when there is none (searches are exact, the estimate only a starting point).
    fn key_at_least(m: f64, scale: f64) -> Option<Self::Key>;
    fn key_at_most(m: f64, scale: f64) -> Option<Self::Key>;
}

/// The key of a raw 16-bit value: the value with its top bit flipped, as `i16`, so that raw 0
/// (no reading) is `i16::MIN` and the order is the raw order.
#[inline(always)]
pub fn raw_key(raw: u16) -> i16 {
    (raw ^ 0x8000) as i16
}

/// The raw value of a [`raw_key`].
#[inline(always)]
pub fn key_raw(key: i16) -> u16 {
    (key as u16) ^ 0x8000
}

/// The metres of a raw 16-bit value, exactly as the reference converts it.
#[inline(always)]
pub fn raw_metres(raw: u16, scale: f64) -> f64 {
    f64::from(raw) * scale / 1000.0
}

impl Pixel for u16 {
    type Key = i16;
    const NO_READING: i16 = i16::MIN;
    const MAX_KEY: i16 = i16::MAX;

    #[inline(always)]
    fn key(self) -> i16 {
        raw_key(self)
    }

    #[inline(always)]
    fn metres(key: i16, scale: f64) -> f64 {
        raw_metres(key_raw(key), scale)
    }

    fn key_at_least(m: f64, scale: f64) -> Option<i16> {
        let f = |k: u16| raw_metres(k, scale);
        if m.is_nan() || f(u16::MAX) < m {
            return None;
        }
        let est = (m * 1000.0 / scale).clamp(1.0, f64::from(u16::MAX));
        let mut k = est as u16;
        while k > 1 && f(k - 1) >= m {
            k -= 1;
        }
        while f(k) < m {
            k += 1;
        }
        Some(raw_key(k.max(1)))
    }

    fn key_at_most(m: f64, scale: f64) -> Option<i16> {
        let f = |k: u16| raw_metres(k, scale);
        if m.is_nan() || f(1) > m {
            return None;
        }
        let est = (m * 1000.0 / scale).clamp(1.0, f64::from(u16::MAX));
        let mut k = est as u16;
        while k < u16::MAX && f(k + 1) <= m {
            k += 1;
        }
        while f(k) > m {
            k -= 1;
        }
        Some(raw_key(k))
    }
}

impl Pixel for f32 {
    /// The bits of a positive finite `f32` (their order is the values' order); `0` otherwise.
    type Key = u32;
    const NO_READING: u32 = 0;
    const MAX_KEY: u32 = u32::MAX;

    #[inline(always)]
    fn key(self) -> u32 {
        if self.is_finite() && self > 0.0 {
            self.to_bits()
        } else {
            0
        }
    }

    #[inline(always)]
    fn metres(key: u32, _scale: f64) -> f64 {
        f64::from(f32::from_bits(key))
    }

    fn key_at_least(m: f64, _scale: f64) -> Option<u32> {
        const LARGEST: u32 = 0x7f7f_ffff; // f32::MAX
        if m.is_nan() || f64::from(f32::MAX) < m {
            return None;
        }
        if m <= 0.0 {
            return Some(1);
        }
        let mut k = (m as f32).to_bits().clamp(1, LARGEST);
        while k > 1 && Self::metres(k - 1, 0.0) >= m {
            k -= 1;
        }
        while Self::metres(k, 0.0) < m {
            k += 1;
        }
        Some(k)
    }

    fn key_at_most(m: f64, _scale: f64) -> Option<u32> {
        const LARGEST: u32 = 0x7f7f_ffff;
        if m.is_nan() || Self::metres(1, 0.0) > m {
            return None;
        }
        if m >= f64::from(f32::MAX) {
            return Some(LARGEST);
        }
        let mut k = (m as f32).to_bits().clamp(1, LARGEST);
        while k < LARGEST && Self::metres(k + 1, 0.0) <= m {
            k += 1;
        }
        while Self::metres(k, 0.0) > m {
            k -= 1;
        }
        Some(k)
    }
}

/// The pixels of a depth image, in the sensor's type.
#[derive(Debug, Clone, PartialEq)]
pub enum DepthPixels {
    /// Raw 16-bit values: millimetres = `raw * scale`, `0` = no reading.
    Raw16 { raw: Vec<u16>, scale: f64 },
    /// Metres; `0`, negative, NaN or infinite = no reading.
    Metres32(Vec<f32>),
}

impl Default for DepthPixels {
    fn default() -> Self {
        DepthPixels::Raw16 {
            raw: Vec::new(),
            scale: 1.0,
        }
    }
}

/// A registered depth image, row-major, in the sensor's own pixel type.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DepthImage {
    pub width: usize,
    pub height: usize,
    pixels: DepthPixels,
}

/// A borrowed depth image of one pixel type, for the generic kernels.
#[derive(Debug, Clone, Copy)]
pub struct DepthView<'a, P> {
    pub width: usize,
    pub height: usize,
    pub data: &'a [P],
    pub scale: f64,
}

impl<P: Pixel> DepthView<'_, P> {
    #[inline(always)]
    pub fn metres(&self, key: P::Key) -> f64 {
        P::metres(key, self.scale)
    }

    /// The keys of this image whose metres lie in `range` ([`DepthImage::key_range`]).
    pub fn key_range(&self, range: &DepthRange) -> Option<RangeInclusive<P::Key>> {
        DepthImage::key_range::<P>(range, self.scale)
    }
}

/// A depth image's [`DepthView`] in its own pixel type ([`DepthImage::view`]): for code that
/// reads the two types differently.
#[derive(Debug, Clone, Copy)]
pub enum TypedDepthView<'a> {
    Raw16(DepthView<'a, u16>),
    Metres32(DepthView<'a, f32>),
}

/// Calls `$body` with `$view` bound to the image's [`DepthView`] of its pixel type.
#[macro_export]
#[doc(hidden)]
macro_rules! with_depth_view {
    ($depth:expr, |$view:ident| $body:expr) => {
        match $depth.view() {
            $crate::image::TypedDepthView::Raw16($view) => $body,
            $crate::image::TypedDepthView::Metres32($view) => $body,
        }
    };
}
pub use with_depth_view;

fn check_len(width: usize, height: usize, got: usize) -> Result<(), DepthError> {
    let expected = width.saturating_mul(height);
    if got != expected {
        return Err(DepthError::Length {
            width,
            height,
            expected,
            got,
        });
    }
    Ok(())
}

/// Whether `scale` is a usable depth scale (millimetres per raw unit).
pub fn valid_depth_scale(scale: f64) -> bool {
    scale.is_finite() && scale > 0.0 && scale <= MAX_DEPTH_SCALE
}

impl DepthImage {
    /// Raw 16-bit depth: millimetres = `raw * depth_scale`, `0` is no reading.
    pub fn from_raw_u16(
        width: usize,
        height: usize,
        raw: Vec<u16>,
        depth_scale: f64,
    ) -> Result<Self, DepthError> {
        let mut img = Self::default();
        img.set_raw_u16(width, height, raw, depth_scale)?;
        Ok(img)
    }

    /// Depth in metres (`f32`).
    pub fn from_metres(width: usize, height: usize, m: Vec<f32>) -> Result<Self, DepthError> {
        check_len(width, height, m.len())?;
        Ok(Self {
            width,
            height,
            pixels: DepthPixels::Metres32(m),
        })
    }

    /// Depth in metres from a function of the pixel `(u, v)`, for tests and synthetic frames.
    pub fn metres_from_fn(width: usize, height: usize, f: impl Fn(usize, usize) -> f32) -> Self {
        let mut m = Vec::with_capacity(width * height);
        for v in 0..height {
            for u in 0..width {
                m.push(f(u, v));
            }
        }
        Self {
            width,
            height,
            pixels: DepthPixels::Metres32(m),
        }
    }

    /// Replaces the pixels with raw 16-bit depth; on error the image is unchanged.
    pub fn set_raw_u16(
        &mut self,
        width: usize,
        height: usize,
        raw: Vec<u16>,
        depth_scale: f64,
    ) -> Result<(), DepthError> {
        check_len(width, height, raw.len())?;
        if !valid_depth_scale(depth_scale) {
            return Err(DepthError::Scale(depth_scale));
        }
        self.width = width;
        self.height = height;
        self.pixels = DepthPixels::Raw16 {
            raw,
            scale: depth_scale,
        };
        Ok(())
    }

    /// Copies raw 16-bit depth into this image, reusing its buffer when it holds raw depth.
    pub fn copy_raw_u16(
        &mut self,
        width: usize,
        height: usize,
        raw: &[u16],
        depth_scale: f64,
    ) -> Result<(), DepthError> {
        check_len(width, height, raw.len())?;
        if !valid_depth_scale(depth_scale) {
            return Err(DepthError::Scale(depth_scale));
        }
        let mut buf = match std::mem::take(&mut self.pixels) {
            DepthPixels::Raw16 { raw, .. } => raw,
            DepthPixels::Metres32(_) => Vec::new(),
        };
        buf.clear();
        buf.extend_from_slice(raw);
        self.width = width;
        self.height = height;
        self.pixels = DepthPixels::Raw16 {
            raw: buf,
            scale: depth_scale,
        };
        Ok(())
    }

    /// Takes the raw 16-bit buffer out (for reuse; empty for metric depth), leaving the image
    /// empty.
    pub fn take_raw_buffer(&mut self) -> Vec<u16> {
        let pixels = std::mem::take(&mut self.pixels);
        self.width = 0;
        self.height = 0;
        match pixels {
            DepthPixels::Raw16 { raw, .. } => raw,
            DepthPixels::Metres32(_) => Vec::new(),
        }
    }

    /// Makes this image a copy of `other`, reusing its buffers where the types agree.
    pub fn clone_from_image(&mut self, other: &DepthImage) {
        self.width = other.width;
        self.height = other.height;
        match (&mut self.pixels, &other.pixels) {
            (DepthPixels::Raw16 { raw, scale }, DepthPixels::Raw16 { raw: r, scale: s }) => {
                raw.clone_from(r);
                *scale = *s;
            }
            (DepthPixels::Metres32(m), DepthPixels::Metres32(o)) => m.clone_from(o),
            (p, o) => *p = o.clone(),
        }
    }

    pub fn pixels(&self) -> &DepthPixels {
        &self.pixels
    }

    /// The image borrowed as a [`DepthView`] of its pixel type (metres have scale 1).
    pub fn view(&self) -> TypedDepthView<'_> {
        let (width, height) = (self.width, self.height);
        match &self.pixels {
            DepthPixels::Raw16 { raw, scale } => TypedDepthView::Raw16(DepthView {
                width,
                height,
                data: raw,
                scale: *scale,
            }),
            DepthPixels::Metres32(m) => TypedDepthView::Metres32(DepthView {
                width,
                height,
                data: m,
                scale: 1.0,
            }),
        }
    }

    /// Number of pixels held (`width * height` for any image built through this type).
    pub fn len(&self) -> usize {
        match &self.pixels {
            DepthPixels::Raw16 { raw, .. } => raw.len(),
            DepthPixels::Metres32(m) => m.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The depth of pixel index `i` (row-major) in metres, `f64`, exactly as the reference
    /// converts it; `0.0` outside the image.
    #[inline]
    pub fn metres_at_index(&self, i: usize) -> f64 {
        match &self.pixels {
            DepthPixels::Raw16 { raw, scale } => raw.get(i).map_or(0.0, |&r| raw_metres(r, *scale)),
            DepthPixels::Metres32(m) => m.get(i).map_or(0.0, |&d| f64::from(d)),
        }
    }

    /// The depth at `(u, v)` in metres; `None` outside the image.
    pub fn get(&self, u: usize, v: usize) -> Option<f64> {
        (u < self.width && v < self.height).then(|| self.metres_at_index(v * self.width + u))
    }

    /// Every pixel in metres, row-major (tests and diagnostics; the pipeline never makes this
    /// copy).
    pub fn to_metres(&self) -> Vec<f64> {
        (0..self.len()).map(|i| self.metres_at_index(i)).collect()
    }
}

/// Whether a depth value counts as a reading: finite and strictly positive.
#[inline]
pub fn is_valid_depth(depth_m: f64) -> bool {
    depth_m.is_finite() && depth_m > 0.0
}

/// A closed interval of kept depths, metres: a pixel is kept when it is a reading and
/// `lo_m <= depth <= hi_m`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthRange {
    pub lo_m: f64,
    pub hi_m: f64,
}

impl DepthRange {
    /// Every reading.
    pub const ALL: DepthRange = DepthRange {
        lo_m: f64::from_bits(1),
        hi_m: f64::MAX,
    };

    #[inline]
    pub fn keeps(&self, depth_m: f64) -> bool {
        is_valid_depth(depth_m) && self.lo_m <= depth_m && depth_m <= self.hi_m
    }
}

impl DepthImage {
    /// The keys of pixel type `P` whose metres lie in `range`, as a closed interval with a
    /// smallest key above [`Pixel::NO_READING`]; `None` when no key does.
    pub fn key_range<P: Pixel>(range: &DepthRange, scale: f64) -> Option<RangeInclusive<P::Key>> {
        let lo = P::key_at_least(range.lo_m.max(f64::from_bits(1)), scale)?;
        let hi = P::key_at_most(range.hi_m, scale)?;
        (lo <= hi && lo > P::NO_READING).then_some(lo..=hi)
    }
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

/// Intersection over union of two `[x1, y1, x2, y2]` boxes with continuous edges; 0 when the
/// union is empty (or not a number).
pub fn xyxy_iou(a: &[f64; 4], b: &[f64; 4]) -> f64 {
    let iw = (a[2].min(b[2]) - a[0].max(b[0])).max(0.0);
    let ih = (a[3].min(b[3]) - a[1].max(b[1])).max(0.0);
    let inter = iw * ih;
    let area_a = (a[2] - a[0]).max(0.0) * (a[3] - a[1]).max(0.0);
    let area_b = (b[2] - b[0]).max(0.0) * (b[3] - b[1]).max(0.0);
    let union = area_a + area_b - inter;
    if union > 0.0 {
        inter / union
    } else {
        0.0
    }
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

    /// The box's edges `[x1, y1, x2 + 1, y2 + 1]`: inclusive pixels reach to the far edge of
    /// their last pixel.
    pub fn edges(&self) -> [f64; 4] {
        [self.x1, self.y1, self.x2 + 1, self.y2 + 1].map(|v| v as f64)
    }

    /// Intersection over union with `other`, over their pixels.
    pub fn iou(&self, other: &PixelBox) -> f64 {
        xyxy_iou(&self.edges(), &other.edges())
    }

    /// Whether this box fits inside a `width` x `height` image.
    pub fn fits(&self, width: usize, height: usize) -> bool {
        self.x1 <= self.x2 && self.y1 <= self.y2 && self.x2 < width && self.y2 < height
    }
}

/// The region of interest the filter and the pose read: a pixel box, optionally narrowed by a
/// box-local mask (`bbox.area()` bytes, row-major within the box, non-zero = inside: a
/// segmentation mask, the floor left out, a height window). [`Roi::check`] refuses a box
/// outside the image or a mask of another length; the readers below read nothing for them.
#[derive(Debug, Clone, Copy)]
pub struct Roi<'a> {
    pub bbox: PixelBox,
    pub mask: Option<&'a [u8]>,
}

/// Why a region of interest cannot be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RoiError {
    #[error("box {bbox:?} does not fit the {width} x {height} image")]
    Outside {
        bbox: PixelBox,
        width: usize,
        height: usize,
    },
    #[error("mask of {got} bytes for a box of {expected} pixels")]
    MaskLength { expected: usize, got: usize },
}

impl<'a> Roi<'a> {
    pub fn boxed(bbox: PixelBox) -> Self {
        Self { bbox, mask: None }
    }

    pub fn masked(bbox: PixelBox, mask: &'a [u8]) -> Self {
        Self {
            bbox,
            mask: Some(mask),
        }
    }

    /// Whether this region can be read in a `width` x `height` image.
    pub fn check(&self, width: usize, height: usize) -> Result<(), RoiError> {
        if !self.bbox.fits(width, height) {
            return Err(RoiError::Outside {
                bbox: self.bbox,
                width,
                height,
            });
        }
        match self.mask {
            Some(m) if m.len() != self.bbox.area() => Err(RoiError::MaskLength {
                expected: self.bbox.area(),
                got: m.len(),
            }),
            _ => Ok(()),
        }
    }

    /// Calls `f(v, row, mask_row)` for each row of the box, top to bottom: the row's pixels
    /// (`bbox.x1..=bbox.x2`) and its part of the mask. Reads nothing when [`Roi::check`] fails.
    #[inline]
    pub fn for_each_row<P: Copy>(
        &self,
        view: &DepthView<'_, P>,
        mut f: impl FnMut(usize, &[P], Option<&[u8]>),
    ) {
        if self.check(view.width, view.height).is_err()
            || view.data.len() < view.width * view.height
        {
            return;
        }
        let b = self.bbox;
        let bw = b.width();
        for v in b.y1..=b.y2 {
            let row = v * view.width;
            let m = self.mask.map(|m| {
                let s = (v - b.y1) * bw;
                &m[s..s + bw]
            });
            f(v, &view.data[row + b.x1..=row + b.x2], m);
        }
    }

    /// Calls `f(u, v, key)` for every pixel of the region that is a reading with a key in
    /// `keys`, row-major, in full-image coordinates.
    #[inline]
    pub fn for_each_kept<P: Pixel>(
        &self,
        view: &DepthView<'_, P>,
        keys: &RangeInclusive<P::Key>,
        mut f: impl FnMut(usize, usize, P::Key),
    ) {
        let (lo, hi) = (*keys.start(), *keys.end());
        let x1 = self.bbox.x1;
        self.for_each_row(view, |v, row, mask| match mask {
            None => {
                for (i, &p) in row.iter().enumerate() {
                    let k = p.key();
                    if lo <= k && k <= hi {
                        f(x1 + i, v, k);
                    }
                }
            }
            Some(m) => {
                for (i, (&p, &mv)) in row.iter().zip(m).enumerate() {
                    let k = p.key();
                    if mv != 0 && lo <= k && k <= hi {
                        f(x1 + i, v, k);
                    }
                }
            }
        });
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
        let d = DepthImage::from_raw_u16(2, 1, vec![1500, 0], 0.1).unwrap();
        assert_eq!(d.metres_at_index(0), 1500.0 * 0.1 / 1000.0);
        assert!(!is_valid_depth(d.metres_at_index(1)));
        assert!(!is_valid_depth(f64::NAN));
        assert!(!is_valid_depth(f64::INFINITY));
        assert!(!is_valid_depth(-1.0));
    }

    #[test]
    fn bad_sizes_and_scales_are_refused() {
        assert!(matches!(
            DepthImage::from_raw_u16(3, 2, vec![0; 5], 1.0),
            Err(DepthError::Length { expected: 6, .. })
        ));
        for s in [0.0, -1.0, f64::NAN, f64::INFINITY, 1e305] {
            assert!(matches!(
                DepthImage::from_raw_u16(1, 1, vec![0], s),
                Err(DepthError::Scale(_))
            ));
        }
        // The error prints a huge scale compactly.
        let e = DepthImage::from_raw_u16(1, 1, vec![0], 1e300).unwrap_err();
        assert!(e.to_string().len() < 120, "{e}");
    }

    /// The key interval of a metre interval is exactly the keys whose metres it holds.
    #[test]
    fn key_ranges_are_exact() {
        for scale in [1.0, 0.1, 0.125, 1.0 / 3.0, 7.0] {
            for (lo, hi) in [(0.5, 2.0), (1.0004, 1.0006), (0.0, 0.0001), (3.3, 3.3)] {
                let r = DepthRange { lo_m: lo, hi_m: hi };
                let want: Vec<u16> = (1..=u16::MAX)
                    .filter(|&k| r.keeps(raw_metres(k, scale)))
                    .collect();
                let got = DepthImage::key_range::<u16>(&r, scale);
                match (want.first(), want.last(), got) {
                    (Some(&a), Some(&b), Some(g)) => {
                        assert_eq!((a, b), (key_raw(*g.start()), key_raw(*g.end())))
                    }
                    (None, None, None) => {}
                    (a, b, g) => panic!("scale {scale} {r:?}: want {a:?}..{b:?}, got {g:?}"),
                }
            }
        }
        let r = DepthRange {
            lo_m: 1.0,
            hi_m: 2.0,
        };
        let g = DepthImage::key_range::<f32>(&r, 1.0).unwrap();
        assert_eq!(f32::from_bits(*g.start()), 1.0);
        assert_eq!(f32::from_bits(*g.end()), 2.0);
        let r = DepthRange {
            lo_m: 1.0 + 1e-12,
            hi_m: 2.0 - 1e-12,
        };
        let g = DepthImage::key_range::<f32>(&r, 1.0).unwrap();
        assert!(f64::from(f32::from_bits(*g.start())) > 1.0);
        assert!(f64::from(f32::from_bits(*g.start() - 1)) <= 1.0);
        assert!(f64::from(f32::from_bits(*g.end())) < 2.0);
        assert!(f64::from(f32::from_bits(*g.end() + 1)) >= 2.0);
        // f32 keys order like their values, and no reading is key 0.
        assert!(1.5f32.key() < 2.5f32.key());
        for bad in [0.0f32, -1.0, f32::NAN, f32::INFINITY] {
            assert_eq!(bad.key(), 0);
        }
    }
}
