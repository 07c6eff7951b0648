//! Instance masks of YOLO segment models: prototypes x coefficients, sigmoid, upsampled
//! bilinearly to the original image and cropped to the detection's box.
//!
//! Ultralytics computes `sigmoid(coeffs @ protos)` at prototype resolution (`H/4 x W/4`), crops it
//! to the box, upsamples it bilinearly (`align_corners=False`) and keeps values above 0.5. Here
//! the mask is computed only where the box needs it: the prototype pixels under the box are
//! evaluated once, and every original-image pixel of the box samples them bilinearly at its
//! centre, mapped through the letterbox (one bilinear step from prototypes to the original image,
//! where Ultralytics resizes twice, to the input and then to the original). Pixels with a value
//! strictly above 0.5 are the object (255), the rest 0.

use crate::detector::letterbox::Letterbox;
use crate::detector::BoxMask;
use crate::image::PixelBox;

/// Shape of the `output1` prototypes: `[1, num_masks, height, width]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ProtoLayout {
    pub num_masks: usize,
    pub height: usize,
    pub width: usize,
}

impl ProtoLayout {
    pub fn len(&self) -> usize {
        self.num_masks * self.height * self.width
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Reusable buffers for [`decode_mask`].
#[derive(Debug, Default, Clone)]
pub struct MaskScratch {
    probs: Vec<f32>,
    x_taps: Vec<(usize, usize, f32)>,
    y_taps: Vec<(usize, usize, f32)>,
}

/// Bilinear taps (`align_corners=False`) of original pixel `p` in prototype coordinates:
/// (index0, index1, weight of index1), indices relative to `lo`.
fn tap(
    p: usize,
    gain: f64,
    pad: usize,
    proto_per_input: f64,
    proto_len: usize,
    lo: usize,
) -> (usize, usize, f32) {
    let x_in = (p as f64 + 0.5) * gain + pad as f64;
    let src = (x_in * proto_per_input - 0.5).max(0.0);
    let last = proto_len - 1;
    let i0 = (src.floor() as usize).min(last);
    let i1 = (i0 + 1).min(last);
    let w = (src - i0 as f64).clamp(0.0, 1.0) as f32;
    (i0.saturating_sub(lo), i1.saturating_sub(lo), w)
}

/// Decodes the mask of one detection into `out` (`bbox.area()` bytes, row-major within `bbox`).
/// `coeffs` has `layout.num_masks` entries; `protos` is `layout.len()` floats; `bbox` is in
/// original-image pixels of the letterbox `lb`.
pub fn decode_mask(
    coeffs: &[f32],
    protos: &[f32],
    layout: &ProtoLayout,
    lb: &Letterbox,
    bbox: &PixelBox,
    scratch: &mut MaskScratch,
    out: &mut BoxMask,
) {
    out.data.clear();
    out.data.resize(bbox.area(), 0);
    if layout.is_empty() || protos.len() < layout.len() || coeffs.len() < layout.num_masks {
        return;
    }
    let sx = layout.width as f64 / lb.dst_width as f64;
    let sy = layout.height as f64 / lb.dst_height as f64;
    // The prototype region the box samples from.
    let (x_lo, _, _) = tap(bbox.x1, lb.gain, lb.pad_left, sx, layout.width, 0);
    let (_, x_hi, _) = tap(bbox.x2, lb.gain, lb.pad_left, sx, layout.width, 0);
    let (y_lo, _, _) = tap(bbox.y1, lb.gain, lb.pad_top, sy, layout.height, 0);
    let (_, y_hi, _) = tap(bbox.y2, lb.gain, lb.pad_top, sy, layout.height, 0);
    let (rw, rh) = (x_hi - x_lo + 1, y_hi - y_lo + 1);

    let plane = layout.height * layout.width;
    scratch.probs.clear();
    scratch.probs.resize(rw * rh, 0.0);
    for (k, &c) in coeffs[..layout.num_masks].iter().enumerate() {
        let proto = &protos[k * plane..(k + 1) * plane];
        for (ry, acc_row) in scratch.probs.chunks_exact_mut(rw).enumerate() {
            let start = (y_lo + ry) * layout.width + x_lo;
            for (a, &p) in acc_row.iter_mut().zip(&proto[start..start + rw]) {
                *a += c * p;
            }
        }
    }
    for v in &mut scratch.probs {
        *v = 1.0 / (1.0 + (-*v).exp());
    }

    scratch.x_taps.clear();
    scratch
        .x_taps
        .extend((bbox.x1..=bbox.x2).map(|u| tap(u, lb.gain, lb.pad_left, sx, layout.width, x_lo)));
    scratch.y_taps.clear();
    scratch
        .y_taps
        .extend((bbox.y1..=bbox.y2).map(|v| tap(v, lb.gain, lb.pad_top, sy, layout.height, y_lo)));
    let probs = &scratch.probs;
    for (row, &(y0, y1, wy)) in out.data.chunks_exact_mut(bbox.width()).zip(&scratch.y_taps) {
        let (r0, r1) = (
            &probs[y0 * rw..(y0 + 1) * rw],
            &probs[y1 * rw..(y1 + 1) * rw],
        );
        for (o, &(x0, x1, wx)) in row.iter_mut().zip(&scratch.x_taps) {
            let top = r0[x0] * (1.0 - wx) + r0[x1] * wx;
            let bottom = r1[x0] * (1.0 - wx) + r1[x1] * wx;
            if top * (1.0 - wy) + bottom * wy > 0.5 {
                *o = 255;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One prototype: +10 on proto columns `< edge`, -10 elsewhere.
    fn step_protos(layout: &ProtoLayout, edge: usize) -> Vec<f32> {
        let mut p = vec![0.0; layout.len()];
        for y in 0..layout.height {
            for x in 0..layout.width {
                p[y * layout.width + x] = if x < edge { 10.0 } else { -10.0 };
            }
        }
        p
    }

    #[test]
    fn a_step_prototype_gives_a_sharp_edge_where_the_letterbox_puts_it() {
        // 128x96 image into a 64x64 input: gain 0.5, 64x48, pad_top 8. Prototypes 16x16.
        let lb = Letterbox::new(128, 96, 64, 64).unwrap();
        assert_eq!((lb.gain, lb.pad_left, lb.pad_top), (0.5, 0, 8));
        let layout = ProtoLayout {
            num_masks: 2,
            height: 16,
            width: 16,
        };
        let mut protos = step_protos(&layout, 8);
        // Second prototype is ignored by a zero coefficient.
        for v in &mut protos[256..] {
            *v = 1000.0;
        }
        let bbox = PixelBox::from_corners_clipped(40, 10, 90, 80, 128, 96).unwrap();
        let mut out = BoxMask { data: vec![] };
        decode_mask(
            &[1.0, 0.0],
            &protos,
            &layout,
            &lb,
            &bbox,
            &mut MaskScratch::default(),
            &mut out,
        );
        assert_eq!(out.data.len(), bbox.area());
        // The 0.5 crossing is halfway between the centres of proto columns 7 and 8 (sample
        // coordinate 7.5 = input x 32 = original x 64): pixels 0..=63 are in, 64.. out, every row.
        for (r, row) in out.data.chunks(bbox.width()).enumerate() {
            for (c, &v) in row.iter().enumerate() {
                let u = bbox.x1 + c;
                assert_eq!(v, if u < 64 { 255 } else { 0 }, "row {r} col {u}");
            }
        }
    }

    #[test]
    fn negative_coefficients_invert_and_bad_inputs_give_an_empty_mask() {
        let lb = Letterbox::new(64, 64, 64, 64).unwrap();
        let layout = ProtoLayout {
            num_masks: 1,
            height: 16,
            width: 16,
        };
        let protos = step_protos(&layout, 4);
        let bbox = PixelBox::from_corners_clipped(0, 0, 31, 3, 64, 64).unwrap();
        let mut out = BoxMask { data: vec![] };
        let mut s = MaskScratch::default();
        decode_mask(&[-1.0], &protos, &layout, &lb, &bbox, &mut s, &mut out);
        for row in out.data.chunks(32) {
            assert!(row[..16].iter().all(|&v| v == 0));
            assert!(row[16..].iter().all(|&v| v == 255));
        }
        decode_mask(&[f32::NAN], &protos, &layout, &lb, &bbox, &mut s, &mut out);
        assert!(out.data.iter().all(|&v| v == 0));
        decode_mask(&[1.0], &protos[..10], &layout, &lb, &bbox, &mut s, &mut out);
        assert_eq!(out.data.len(), bbox.area());
        assert!(out.data.iter().all(|&v| v == 0));
    }
}
