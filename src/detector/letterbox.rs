//! Pre-processing: the Ultralytics letterbox (aspect-preserving resize, centred, grey padding) and
//! normalisation to the `[1, 3, H, W]` float input of a YOLO model.
//!
//! The geometry follows Ultralytics' `LetterBox` (`auto=False`, `center=True`, `scaleup=True`):
//! `r = min(H/h, W/w)`, new size `(round(w*r), round(h*r))` with Python's round-half-to-even, and
//! the padding split as `top = round(dh/2 - 0.1)`, `left = round(dw/2 - 0.1)`. The resize is
//! OpenCV's `INTER_LINEAR` in its fixed-point 8-bit form (11-bit coefficients, the rounding of its
//! vectorised vertical pass), which matches Ultralytics' `LetterBox` bit for bit on the committed
//! fixture (tests/fixtures/letterbox_cv2.json); an image already at the new size is copied
//! unchanged, as Ultralytics does, and one an integer factor times the new size each way (640 x
//! 480 for a 320 model, 1280 x 720 or 1920 x 1080 for a 640 one) is reduced in one pass that
//! gives the same bytes.
//!
//! Both stages write into caller-owned buffers that keep their capacity between frames.

use crate::image::RgbImage;

/// The grey Ultralytics pads with.
pub const PAD_VALUE: u8 = 114;

/// OpenCV's fixed-point scale for resize coefficients (`INTER_RESIZE_COEF_SCALE`).
const COEF_SCALE: f32 = 2048.0;

/// Where an image lands inside the model input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Letterbox {
    pub src_width: usize,
    pub src_height: usize,
    pub dst_width: usize,
    pub dst_height: usize,
    /// Input pixels per original pixel.
    pub gain: f64,
    /// Size of the resized image inside the input.
    pub new_width: usize,
    pub new_height: usize,
    pub pad_left: usize,
    pub pad_top: usize,
}

impl Letterbox {
    /// The letterbox of a `src_width` x `src_height` image into a `dst_width` x `dst_height`
    /// input. `None` when a size is zero.
    pub fn new(
        src_width: usize,
        src_height: usize,
        dst_width: usize,
        dst_height: usize,
    ) -> Option<Self> {
        if src_width == 0 || src_height == 0 || dst_width == 0 || dst_height == 0 {
            return None;
        }
        let (w, h) = (src_width as f64, src_height as f64);
        let gain = (dst_height as f64 / h).min(dst_width as f64 / w);
        // round(w * r) lies in 1..=dst because r <= dst / w; the clamp guards the float rounding.
        let new_width = ((w * gain).round_ties_even() as usize).clamp(1, dst_width);
        let new_height = ((h * gain).round_ties_even() as usize).clamp(1, dst_height);
        let dw = (dst_width - new_width) as f64 / 2.0;
        let dh = (dst_height - new_height) as f64 / 2.0;
        let pad_left = ((dw - 0.1).round_ties_even().max(0.0) as usize).min(dst_width - new_width);
        let pad_top = ((dh - 0.1).round_ties_even().max(0.0) as usize).min(dst_height - new_height);
        Some(Self {
            src_width,
            src_height,
            dst_width,
            dst_height,
            gain,
            new_width,
            new_height,
            pad_left,
            pad_top,
        })
    }

    /// Maps a point in input pixels back to original-image pixels (not clipped).
    #[inline]
    pub fn to_original(&self, x_in: f32, y_in: f32) -> (f32, f32) {
        let gain = self.gain as f32;
        (
            (x_in - self.pad_left as f32) / gain,
            (y_in - self.pad_top as f32) / gain,
        )
    }

    /// Maps a box `[x1, y1, x2, y2]` in input pixels back to the original image, clipped to
    /// `[0, width] x [0, height]` as Ultralytics' `scale_boxes` does.
    pub fn box_to_original(&self, xyxy_in: [f32; 4]) -> [f32; 4] {
        let (x1, y1) = self.to_original(xyxy_in[0], xyxy_in[1]);
        let (x2, y2) = self.to_original(xyxy_in[2], xyxy_in[3]);
        let (w, h) = (self.src_width as f32, self.src_height as f32);
        [
            x1.clamp(0.0, w),
            y1.clamp(0.0, h),
            x2.clamp(0.0, w),
            y2.clamp(0.0, h),
        ]
    }
}

/// Reusable tables and row buffers of the bilinear resize.
#[derive(Debug, Default, Clone)]
pub struct ResizeScratch {
    /// For each destination column: source column and its two coefficients.
    x_ofs: Vec<(usize, usize, i32, i32)>,
    /// Horizontally resized source rows (two, as in OpenCV), tagged with their source row.
    rows: [Vec<i32>; 2],
    row_ids: [Option<usize>; 2],
    /// The current destination row, vertically interpolated.
    line: Vec<u8>,
    key: Option<(usize, usize, usize, usize)>,
}

/// One source coordinate of OpenCV's `INTER_LINEAR`: (first index, second index, alpha0, alpha1),
/// 11-bit fixed point. Like OpenCV, columns outside the image take the edge pixel with weight one
/// (`edge_weight_one`), while rows keep their fractional weights and only clamp the row index.
fn linear_tap(
    d: usize,
    scale: f64,
    src_len: usize,
    edge_weight_one: bool,
) -> (usize, usize, i32, i32) {
    let f = ((d as f64 + 0.5) * scale - 0.5) as f32;
    let s = f.floor();
    let mut frac = f - s;
    let s = s as i64;
    let last = src_len as i64 - 1;
    if edge_weight_one && (s < 0 || s >= last) {
        frac = 0.0;
    }
    let a0 = ((1.0 - frac) * COEF_SCALE).round_ties_even() as i32;
    let a1 = (frac * COEF_SCALE).round_ties_even() as i32;
    // Clamped into 0..=last, so the casts are lossless and both indices in bounds.
    let i0 = s.clamp(0, last) as usize;
    let i1 = (s + 1).clamp(0, last) as usize;
    (i0, i1, a0, a1)
}

/// Writes the letterboxed image into `out` as `dst_height` rows of `dst_width` RGB pixels (HWC,
/// u8), padding with [`PAD_VALUE`]. `src` must hold `src_width * src_height * 3` bytes.
pub fn letterbox_into(
    src: &RgbImage,
    lb: &Letterbox,
    scratch: &mut ResizeScratch,
    out: &mut Vec<u8>,
) {
    let dst_stride = lb.dst_width * 3;
    out.clear();
    out.resize(lb.dst_height * dst_stride, PAD_VALUE);
    resized_rows(src, lb, scratch, |dy, row| {
        let d = (dy + lb.pad_top) * dst_stride + lb.pad_left * 3;
        out[d..d + row.len()].copy_from_slice(row);
    });
}

/// [`letterbox_into`] then [`normalise_chw`] in one pass: the network input (CHW f32 in
/// `[0, 1]`, `3 * dst_width * dst_height` values) straight from the camera image, without the
/// intermediate HWC image. The same values bit for bit.
pub fn letterbox_chw_into(
    src: &RgbImage,
    lb: &Letterbox,
    scratch: &mut ResizeScratch,
    out: &mut Vec<f32>,
) {
    let plane = lb.dst_width * lb.dst_height;
    let table = unit_table();
    let pad = table[usize::from(PAD_VALUE)];
    out.resize(3 * plane, pad);
    // Only the padding is filled here: the resized rows overwrite the rest. (A source that does
    // not match `lb` leaves the inside unwritten, so then everything is padding.)
    let matches = source_matches(src, lb);
    for channel in out.chunks_exact_mut(plane) {
        if !matches {
            channel.fill(pad);
            continue;
        }
        let (w, top, bottom) = (lb.dst_width, lb.pad_top, lb.pad_top + lb.new_height);
        channel[..top * w].fill(pad);
        channel[bottom * w..].fill(pad);
        for line in channel[top * w..bottom * w].chunks_exact_mut(w) {
            line[..lb.pad_left].fill(pad);
            line[lb.pad_left + lb.new_width..].fill(pad);
        }
    }
    let (r, rest) = out.split_at_mut(plane);
    let (g, b) = rest.split_at_mut(plane);
    resized_rows(src, lb, scratch, |dy, row| {
        let base = (dy + lb.pad_top) * lb.dst_width + lb.pad_left;
        let n = row.len() / 3;
        let (r, g, b) = (
            &mut r[base..base + n],
            &mut g[base..base + n],
            &mut b[base..base + n],
        );
        for (i, px) in row.chunks_exact(3).enumerate() {
            r[i] = table[usize::from(px[0])];
            g[i] = table[usize::from(px[1])];
            b[i] = table[usize::from(px[2])];
        }
    });
}

/// Whether `src` is the image `lb` was made for, with all its bytes.
fn source_matches(src: &RgbImage, lb: &Letterbox) -> bool {
    src.width == lb.src_width
        && src.height == lb.src_height
        && src.rgb.len() >= src.width * src.height * 3
}

/// The resized image (`new_width` x `new_height`, before padding), row by row: calls
/// `row(dy, pixels)` with `new_width * 3` HWC bytes for each `dy` in order. Reads nothing when
/// `src` does not match `lb` or holds too few bytes.
fn resized_rows(
    src: &RgbImage,
    lb: &Letterbox,
    scratch: &mut ResizeScratch,
    mut row: impl FnMut(usize, &[u8]),
) {
    if !source_matches(src, lb) {
        return;
    }
    let src_stride = src.width * 3;
    if lb.new_width == src.width && lb.new_height == src.height {
        for y in 0..src.height {
            row(y, &src.rgb[y * src_stride..(y + 1) * src_stride]);
        }
        return;
    }
    let factor = src.width / lb.new_width.max(1);
    if factor >= 2 && src.width == factor * lb.new_width && src.height == factor * lb.new_height {
        reduced_rows(src, factor, scratch, row);
    } else {
        interpolated_rows(src, lb, scratch, row);
    }
}

/// [`resized_rows`] in general: OpenCV's `INTER_LINEAR` in its fixed point, each source row
/// resized horizontally once (two kept, as in OpenCV), then each destination row interpolated
/// vertically between two of them.
fn interpolated_rows(
    src: &RgbImage,
    lb: &Letterbox,
    scratch: &mut ResizeScratch,
    mut row: impl FnMut(usize, &[u8]),
) {
    let key = (src.width, src.height, lb.new_width, lb.new_height);
    if scratch.key != Some(key) {
        let scale_x = src.width as f64 / lb.new_width as f64;
        scratch.x_ofs.clear();
        scratch
            .x_ofs
            .extend((0..lb.new_width).map(|dx| linear_tap(dx, scale_x, src.width, true)));
        scratch.key = Some(key);
    }
    for r in &mut scratch.rows {
        r.clear();
        r.resize(lb.new_width * 3, 0);
    }
    scratch.line.clear();
    scratch.line.resize(lb.new_width * 3, 0);
    scratch.row_ids = [None, None];
    let scale_y = src.height as f64 / lb.new_height as f64;
    for dy in 0..lb.new_height {
        let (sy0, sy1, b0, b1) = linear_tap(dy, scale_y, src.height, false);
        let slot0 = horizontal_row(src, sy0, scratch);
        let slot1 = horizontal_row(src, sy1, scratch);
        let (r0, r1) = (&scratch.rows[slot0], &scratch.rows[slot1]);
        // OpenCV's vectorised VResizeLinear for 8-bit: mulhi of 16-bit values, then (+2) >> 2.
        for ((o, &s0), &s1) in scratch.line.iter_mut().zip(r0.iter()).zip(r1.iter()) {
            let v = (((b0 * (s0 >> 4)) >> 16) + ((b1 * (s1 >> 4)) >> 16) + 2) >> 2;
            *o = v.clamp(0, 255) as u8;
        }
        row(dy, &scratch.line);
    }
}

/// [`resized_rows`] of a source exactly `factor` (at least 2) times the resized image each way
/// (640 x 480 to 320 x 240, 1280 x 720 to 640 x 360 or 320 x 180, 1920 x 1080 to 640 x 360),
/// the same bytes in one pass. There `INTER_LINEAR`'s source coordinate of `d` is
/// `factor * d + (factor - 1) / 2`. For an even factor it falls halfway between two pixels
/// (weights 1024 and 1024 of 2048, never at an edge), so the horizontal sums are
/// `(p0 + p1) << 10` and the vertical step's `((1024 * (s >> 4)) >> 16)` is `p0 + p1` again:
/// each resized byte is the rounded mean `(a + b + c + d + 2) >> 2` of the 2 x 2 block there.
/// For an odd factor it falls on a pixel (weights 2048 and 0), and
/// `((2048 * (s >> 4)) >> 16 + 2) >> 2` gives that pixel back.
fn reduced_rows(
    src: &RgbImage,
    factor: usize,
    scratch: &mut ResizeScratch,
    mut row: impl FnMut(usize, &[u8]),
) {
    let stride = src.width * 3;
    let new_width = src.width / factor;
    // The first of the (one or two) source pixels each resized pixel reads, each way.
    let first = (factor - 1) / 2;
    let at = 3 * first;
    let pair = factor.is_multiple_of(2);
    scratch.line.clear();
    scratch.line.resize(new_width * 3, 0);
    for (dy, band) in src.rgb[..stride * src.height]
        .chunks_exact(factor * stride)
        .enumerate()
    {
        let top = &band[first * stride..(first + 1) * stride];
        let bottom = if pair {
            &band[(first + 1) * stride..(first + 2) * stride]
        } else {
            top
        };
        for ((o, t), b) in scratch
            .line
            .chunks_exact_mut(3)
            .zip(top.chunks_exact(3 * factor))
            .zip(bottom.chunks_exact(3 * factor))
        {
            if pair {
                for c in 0..3 {
                    let sum = u16::from(t[at + c])
                        + u16::from(t[at + c + 3])
                        + u16::from(b[at + c])
                        + u16::from(b[at + c + 3]);
                    // At most (4 * 255 + 2) / 4 = 255.
                    o[c] = ((sum + 2) >> 2) as u8;
                }
            } else {
                o.copy_from_slice(&t[at..at + 3]);
            }
        }
        row(dy, &scratch.line);
    }
}

/// Makes sure source row `sy` is horizontally resized in one of the two row slots; returns the slot.
fn horizontal_row(src: &RgbImage, sy: usize, scratch: &mut ResizeScratch) -> usize {
    if let Some(slot) = scratch.row_ids.iter().position(|&r| r == Some(sy)) {
        return slot;
    }
    // Replace the slot holding the older (smaller) row: rows are visited in increasing order.
    let slot = match scratch.row_ids {
        [None, _] => 0,
        [_, None] => 1,
        [Some(a), Some(b)] => usize::from(a > b),
    };
    let stride = src.width * 3;
    let row = &src.rgb[sy * stride..(sy + 1) * stride];
    let dst = &mut scratch.rows[slot];
    for (d, &(sx0, sx1, a0, a1)) in dst.chunks_exact_mut(3).zip(scratch.x_ofs.iter()) {
        // Both taps as 3-byte arrays: one bounds check each instead of one per channel.
        let (Some(p0), Some(p1)) = (
            row.get(sx0 * 3..sx0 * 3 + 3)
                .and_then(|p| <&[u8; 3]>::try_from(p).ok()),
            row.get(sx1 * 3..sx1 * 3 + 3)
                .and_then(|p| <&[u8; 3]>::try_from(p).ok()),
        ) else {
            continue;
        };
        for c in 0..3 {
            d[c] = i32::from(p0[c]) * a0 + i32::from(p1[c]) * a1;
        }
    }
    scratch.row_ids[slot] = Some(sy);
    slot
}

/// `v / 255` for every byte value, computed as Ultralytics does (float division).
fn unit_table() -> &'static [f32; 256] {
    static TABLE: std::sync::OnceLock<[f32; 256]> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| std::array::from_fn(|v| v as f32 / 255.0))
}

/// Converts an HWC RGB u8 image of `width` x `height` into CHW f32 in `[0, 1]` (`out` is
/// resized to `3 * width * height`).
pub fn normalise_chw(hwc: &[u8], width: usize, height: usize, out: &mut Vec<f32>) {
    let plane = width * height;
    out.clear();
    out.resize(3 * plane, 0.0);
    let table = unit_table();
    let (r, rest) = out.split_at_mut(plane);
    let (g, b) = rest.split_at_mut(plane);
    for (i, px) in hwc.chunks_exact(3).take(plane).enumerate() {
        r[i] = table[usize::from(px[0])];
        g[i] = table[usize::from(px[1])];
        b[i] = table[usize::from(px[2])];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image(width: usize, height: usize, f: impl Fn(usize, usize, usize) -> u8) -> RgbImage {
        let mut rgb = Vec::with_capacity(width * height * 3);
        for y in 0..height {
            for x in 0..width {
                for c in 0..3 {
                    rgb.push(f(x, y, c));
                }
            }
        }
        RgbImage { width, height, rgb }
    }

    #[test]
    fn geometry_matches_ultralytics() {
        // 640x480 into 640x640: r = 1, no resize, dh = 80 -> top = round(79.9) = 80.
        let lb = Letterbox::new(640, 480, 640, 640).unwrap();
        assert_eq!(
            (lb.new_width, lb.new_height, lb.pad_left, lb.pad_top),
            (640, 480, 0, 80)
        );
        // 1280x720 into 640x640: r = 0.5, 640x360, dh = 140 -> top 140.
        let lb = Letterbox::new(1280, 720, 640, 640).unwrap();
        assert_eq!(
            (lb.new_width, lb.new_height, lb.pad_left, lb.pad_top),
            (640, 360, 0, 140)
        );
        // 100x51 into 64x64: r = 0.64, round(32.64) = 33, dh = 31 / 2 = 15.5 -> top round(15.4) = 15.
        let lb = Letterbox::new(100, 51, 64, 64).unwrap();
        assert_eq!(
            (lb.new_width, lb.new_height, lb.pad_left, lb.pad_top),
            (64, 33, 0, 15)
        );
        // Python rounds half to even: 5 * 6.5 = 32.5 -> 32 (tall image 10x5 into 65x65 -> r = 6.5).
        let lb = Letterbox::new(5, 10, 65, 65).unwrap();
        assert_eq!(lb.gain, 6.5);
        assert_eq!((lb.new_width, lb.new_height), (32, 65));
        // dw = 33 / 2 = 16.5 -> left = round(16.4) = 16 (right gets 17).
        assert_eq!(lb.pad_left, 16);
        assert!(Letterbox::new(0, 10, 64, 64).is_none());
    }

    #[test]
    fn mapping_back_inverts_the_letterbox() {
        let lb = Letterbox::new(1280, 720, 640, 640).unwrap();
        let (x, y) = lb.to_original(320.0, 140.0 + 180.0);
        assert_eq!((x, y), (640.0, 360.0));
        let b = lb.box_to_original([-10.0, 100.0, 700.0, 200.0]);
        assert_eq!(b, [0.0, 0.0, 1280.0, 120.0]);
    }

    #[test]
    fn same_size_is_copied_and_padded_grey() {
        let src = image(4, 2, |x, y, c| (x * 10 + y * 50 + c) as u8);
        let lb = Letterbox::new(4, 2, 4, 4).unwrap();
        let mut out = Vec::new();
        letterbox_into(&src, &lb, &mut ResizeScratch::default(), &mut out);
        assert_eq!(out.len(), 4 * 4 * 3);
        assert!(out[..12].iter().all(|&v| v == PAD_VALUE));
        assert_eq!(&out[12..24], &src.rgb[..12]);
        assert_eq!(&out[24..36], &src.rgb[12..]);
        assert!(out[36..].iter().all(|&v| v == PAD_VALUE));
    }

    #[test]
    fn exact_halving_averages_two_by_two_blocks() {
        // cv2.resize INTER_LINEAR at exactly 1/2 averages each 2x2 block, rounding half up.
        let src = image(4, 4, |x, y, _| (x * 3 + y * 40) as u8);
        let lb = Letterbox::new(4, 4, 2, 2).unwrap();
        let mut out = Vec::new();
        letterbox_into(&src, &lb, &mut ResizeScratch::default(), &mut out);
        let px = |x: usize, y: usize| i32::from(src.rgb[(y * 4 + x) * 3]);
        for dy in 0..2 {
            for dx in 0..2 {
                let sum = px(2 * dx, 2 * dy)
                    + px(2 * dx + 1, 2 * dy)
                    + px(2 * dx, 2 * dy + 1)
                    + px(2 * dx + 1, 2 * dy + 1);
                assert_eq!(i32::from(out[(dy * 2 + dx) * 3]), (sum + 2) >> 2);
            }
        }
    }

    /// A pseudo-random byte for index `i` of stream `seed` (splitmix64's mixer): every sum and
    /// rounding case of a resize.
    fn noise(seed: u64, i: usize) -> u8 {
        let mut z = seed ^ i as u64;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        (z >> 56) as u8
    }

    #[test]
    fn an_integer_reduction_in_one_pass_gives_the_general_resizes_bytes() {
        // The shipped model's 640 x 480 -> 320 x 240, a 640 model's 1280 x 720 -> 640 x 360 and
        // 1920 x 1080 -> 640 x 360, a 320 model's 1280 x 720 -> 320 x 180, on pseudo-random
        // bytes (every sum and rounding case), and the smallest of each factor.
        for (sw, sh, k) in [
            (640, 480, 2),
            (1280, 720, 2),
            (1920, 1080, 3),
            (1280, 720, 4),
            (2, 2, 2),
            (6, 10, 2),
            (3, 3, 3),
            (20, 5, 5),
            (12, 24, 6),
        ] {
            let src = image(sw, sh, |x, y, c| noise(0, (y * sw + x) * 3 + c));
            let lb = Letterbox::new(sw, sh, sw / k, sh / k).unwrap();
            assert_eq!((lb.new_width, lb.new_height), (sw / k, sh / k));
            let collect = |general: bool| {
                let (mut scratch, mut rows) = (ResizeScratch::default(), Vec::new());
                let mut push = |dy: usize, r: &[u8]| rows.push((dy, r.to_vec()));
                if general {
                    interpolated_rows(&src, &lb, &mut scratch, &mut push);
                } else {
                    reduced_rows(&src, k, &mut scratch, &mut push);
                }
                rows
            };
            let (fast, general) = (collect(false), collect(true));
            assert_eq!(fast.len(), sh / k);
            assert!(fast == general, "{sw}x{sh} by {k}");
        }
    }

    #[test]
    fn upscaling_a_constant_stays_constant_and_a_ramp_stays_monotone() {
        let src = image(7, 3, |_, _, c| 50 + c as u8);
        let lb = Letterbox::new(7, 3, 20, 20).unwrap();
        let mut out = Vec::new();
        let mut scratch = ResizeScratch::default();
        letterbox_into(&src, &lb, &mut scratch, &mut out);
        let top = lb.pad_top;
        for y in top..top + lb.new_height {
            for x in 0..lb.new_width {
                for c in 0..3 {
                    assert_eq!(out[(y * 20 + x) * 3 + c], 50 + c as u8);
                }
            }
        }
        let ramp = image(5, 5, |x, _, _| (x * 60) as u8);
        let lb = Letterbox::new(5, 5, 13, 13).unwrap();
        letterbox_into(&ramp, &lb, &mut scratch, &mut out);
        let row: Vec<u8> = (0..13).map(|x| out[(6 * 13 + x) * 3]).collect();
        assert!(row.windows(2).all(|w| w[0] <= w[1]), "{row:?}");
        assert_eq!(row[0], 0);
        assert_eq!(row[12], 240);
    }

    /// Ultralytics' `LetterBox` (cv2) on seeded random images, from
    /// scripts/models/make_letterbox_fixture.py.
    #[test]
    fn matches_ultralytics_and_opencv() {
        let fixture: serde_json::Value =
            serde_json::from_str(include_str!("../../tests/fixtures/letterbox_cv2.json")).unwrap();
        let mut scratch = ResizeScratch::default();
        let mut out = Vec::new();
        for case in fixture["cases"].as_array().unwrap() {
            let n = |k: &str| case[k].as_u64().unwrap() as usize;
            let bytes = |k: &str| -> Vec<u8> {
                case[k]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|v| v.as_u64().unwrap() as u8)
                    .collect()
            };
            let src = RgbImage {
                width: n("src_w"),
                height: n("src_h"),
                rgb: bytes("src"),
            };
            let lb = Letterbox::new(src.width, src.height, n("dst_w"), n("dst_h")).unwrap();
            letterbox_into(&src, &lb, &mut scratch, &mut out);
            let expected = bytes("out");
            assert_eq!(out.len(), expected.len());
            let diffs: Vec<usize> = (0..out.len()).filter(|&i| out[i] != expected[i]).collect();
            assert!(
                diffs.is_empty(),
                "{}x{} -> {:?}: {} of {} bytes differ, first at {:?}",
                src.width,
                src.height,
                (lb.dst_width, lb.dst_height),
                diffs.len(),
                out.len(),
                diffs.first().map(|&i| (i, out[i], expected[i]))
            );
        }
    }

    #[test]
    fn the_fused_pass_equals_letterbox_then_normalise() {
        let cases = [
            (1280, 720, 640, 640),
            (37, 23, 64, 64),
            (640, 480, 320, 320),
            (64, 64, 64, 64),
            (10, 300, 96, 128),
        ];
        let mut scratch = ResizeScratch::default();
        for (sw, sh, dw, dh) in cases {
            let src = image(sw, sh, |x, y, c| ((x * 7 + y * 13 + c * 71) % 251) as u8);
            let lb = Letterbox::new(sw, sh, dw, dh).unwrap();
            let (mut hwc, mut want, mut got) = (Vec::new(), Vec::new(), Vec::new());
            letterbox_into(&src, &lb, &mut scratch, &mut hwc);
            normalise_chw(&hwc, dw, dh, &mut want);
            letterbox_chw_into(&src, &lb, &mut scratch, &mut got);
            assert_eq!(got.len(), 3 * dw * dh);
            assert!(
                got.iter()
                    .zip(&want)
                    .all(|(a, b)| a.to_bits() == b.to_bits()),
                "{sw}x{sh} -> {dw}x{dh}"
            );
        }
        // A source that does not match the letterbox: all padding, as letterbox_into.
        let lb = Letterbox::new(100, 50, 64, 64).unwrap();
        let mut got = Vec::new();
        letterbox_chw_into(&image(99, 50, |_, _, _| 9), &lb, &mut scratch, &mut got);
        assert!(got.iter().all(|&v| v == 114.0 / 255.0));
    }

    #[test]
    fn normalise_is_planar_and_divides_by_255() {
        let hwc = [0u8, 255, 114, 51, 102, 204];
        let mut out = vec![9.0; 1];
        normalise_chw(&hwc, 2, 1, &mut out);
        assert_eq!(
            out,
            vec![
                0.0,
                51.0 / 255.0,
                1.0,
                102.0 / 255.0,
                114.0 / 255.0,
                204.0 / 255.0
            ]
        );
    }

    proptest::proptest! {
        /// Any size and integer factor, any bytes: the one-pass reduction is the general
        /// resize, and the letterbox routes such a source through it.
        #[test]
        fn any_integer_reduction_is_the_general_resize(
            new_w in 1usize..24,
            new_h in 1usize..24,
            k in 2usize..7,
            seed in proptest::prelude::any::<u64>(),
        ) {
            let (sw, sh) = (new_w * k, new_h * k);
            let src = image(sw, sh, |x, y, c| noise(seed, (y * sw + x) * 3 + c));
            // A letterbox whose resized image is `new_w` x `new_h`: the input is that size.
            let lb = Letterbox::new(sw, sh, new_w, new_h).unwrap();
            proptest::prop_assert_eq!((lb.new_width, lb.new_height), (new_w, new_h));
            let (mut fast, mut general) = (Vec::new(), Vec::new());
            reduced_rows(&src, k, &mut ResizeScratch::default(), |_, r| fast.extend_from_slice(r));
            interpolated_rows(&src, &lb, &mut ResizeScratch::default(), |_, r| {
                general.extend_from_slice(r)
            });
            proptest::prop_assert_eq!(&fast, &general);
            let mut out = Vec::new();
            letterbox_into(&src, &lb, &mut ResizeScratch::default(), &mut out);
            proptest::prop_assert_eq!(&out, &general);
        }
    }
}
