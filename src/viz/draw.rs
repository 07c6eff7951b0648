//! Detections drawn onto an RGB image (`hdf3d detect --draw`): each instance mask blended in its
//! class colour, the box outlined, and a label `class 0.93` in a built-in 5 x 7 bitmap font, so
//! that a picture needs no font file and no drawing crate.

use crate::detections::Detection2D;
use crate::image::RgbImage;

/// Class colours by class id (cycled), RGB: the dashboard's order of hues.
pub const PALETTE: [[u8; 3]; 8] = [
    [230, 25, 75],
    [60, 180, 75],
    [0, 130, 200],
    [255, 225, 25],
    [245, 130, 48],
    [145, 30, 180],
    [70, 240, 240],
    [240, 50, 230],
];

/// How strongly a mask tints its pixels, 0..=1.
const MASK_ALPHA: f32 = 0.45;

/// Draws `detections` onto `img`: masks first (all of them), then boxes and labels, so that no
/// mask hides a label. `names` names the class ids; an id without a name is drawn as its number.
/// Boxes and masks outside the image are clipped; a mask whose size does not match its box is
/// skipped.
pub fn draw_detections(img: &mut RgbImage, detections: &[Detection2D], names: &[String]) {
    if img.rgb.len() != 3 * img.width * img.height || img.width == 0 || img.height == 0 {
        return;
    }
    let colour = |d: &Detection2D| PALETTE[d.class_id as usize % PALETTE.len()];
    for d in detections {
        let Some(mask) = &d.mask else { continue };
        let b = d.bbox;
        if mask.data.len() != b.area() {
            continue;
        }
        let c = colour(d);
        let bw = b.x2 - b.x1 + 1;
        for (i, &m) in mask.data.iter().enumerate() {
            if m == 0 {
                continue;
            }
            let (u, v) = (b.x1 + i % bw, b.y1 + i / bw);
            blend(img, u, v, c, MASK_ALPHA);
        }
    }
    // Labels scale with the image: 1 at up to 480 px across, 2 at VGA and above.
    let scale = if img.width >= 600 { 2 } else { 1 };
    for d in detections {
        let c = colour(d);
        let b = d.bbox;
        let thick = scale;
        for t in 0..thick {
            rect(
                img,
                b.x1 + t,
                b.y1 + t,
                b.x2.saturating_sub(t),
                b.y2.saturating_sub(t),
                c,
            );
        }
        let name = names
            .get(d.class_id as usize)
            .cloned()
            .unwrap_or_else(|| d.class_id.to_string());
        let label = format!("{name} {:.2}", d.score);
        let (tw, th) = (label.chars().count() * 6 * scale + scale, 9 * scale);
        // Above the box when there is room, else inside its top edge.
        let y0 = if b.y1 >= th { b.y1 - th } else { b.y1 };
        // Shifted left when it would run past the image's right edge.
        let x0 = b.x1.min(img.width.saturating_sub(tw));
        fill(img, x0, y0, x0 + tw - 1, y0 + th - 1, c);
        let lum = 0.299 * f32::from(c[0]) + 0.587 * f32::from(c[1]) + 0.114 * f32::from(c[2]);
        let ink = if lum > 140.0 {
            [0, 0, 0]
        } else {
            [255, 255, 255]
        };
        text(img, x0 + scale, y0 + scale, &label, scale, ink);
    }
}

fn put(img: &mut RgbImage, u: usize, v: usize, c: [u8; 3]) {
    if u < img.width && v < img.height {
        let i = 3 * (v * img.width + u);
        img.rgb[i..i + 3].copy_from_slice(&c);
    }
}

fn blend(img: &mut RgbImage, u: usize, v: usize, c: [u8; 3], alpha: f32) {
    if u < img.width && v < img.height {
        let i = 3 * (v * img.width + u);
        for (o, &k) in img.rgb[i..i + 3].iter_mut().zip(&c) {
            *o = (f32::from(*o) * (1.0 - alpha) + f32::from(k) * alpha).round() as u8;
        }
    }
}

/// An inclusive rectangle outline, clipped.
fn rect(img: &mut RgbImage, x1: usize, y1: usize, x2: usize, y2: usize, c: [u8; 3]) {
    if x2 < x1 || y2 < y1 {
        return;
    }
    let (xe, ye) = (
        x2.min(img.width.saturating_sub(1)),
        y2.min(img.height.saturating_sub(1)),
    );
    for u in x1..=xe {
        put(img, u, y1, c);
        put(img, u, y2, c);
    }
    for v in y1..=ye {
        put(img, x1, v, c);
        put(img, x2, v, c);
    }
}

/// An inclusive filled rectangle, clipped.
fn fill(img: &mut RgbImage, x1: usize, y1: usize, x2: usize, y2: usize, c: [u8; 3]) {
    let (xe, ye) = (
        x2.min(img.width.saturating_sub(1)),
        y2.min(img.height.saturating_sub(1)),
    );
    for v in y1..=ye {
        for u in x1..=xe {
            put(img, u, v, c);
        }
    }
}

/// `s` at `(x, y)` (top-left), `scale` pixels a font pixel, one font pixel between glyphs.
fn text(img: &mut RgbImage, x: usize, y: usize, s: &str, scale: usize, c: [u8; 3]) {
    for (k, ch) in s.chars().enumerate() {
        let g = glyph(ch);
        let gx = x + k * 6 * scale;
        for (row, bits) in g.iter().enumerate() {
            for col in 0..5 {
                if bits & (1 << (4 - col)) != 0 {
                    for dy in 0..scale {
                        for dx in 0..scale {
                            put(img, gx + col * scale + dx, y + row * scale + dy, c);
                        }
                    }
                }
            }
        }
    }
}

/// A 5 x 7 glyph: seven rows, the five low bits of each (most significant = leftmost).
/// Digits, lower-case letters (upper case drawn as lower case), `.`, `_`, `-`, space; anything
/// else is a `?`.
fn glyph(ch: char) -> [u8; 7] {
    match ch.to_ascii_lowercase() {
        '0' => [0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E],
        '1' => [0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E],
        '2' => [0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F],
        '3' => [0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E],
        '4' => [0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02],
        '5' => [0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E],
        '6' => [0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E],
        '7' => [0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08],
        '8' => [0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E],
        '9' => [0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C],
        '.' => [0, 0, 0, 0, 0, 0x0C, 0x0C],
        '_' => [0, 0, 0, 0, 0, 0, 0x1F],
        '-' => [0, 0, 0, 0x1F, 0, 0, 0],
        ' ' => [0; 7],
        'a' => [0, 0, 0x0E, 0x01, 0x0F, 0x11, 0x0F],
        'b' => [0x10, 0x10, 0x16, 0x19, 0x11, 0x11, 0x1E],
        'c' => [0, 0, 0x0E, 0x10, 0x10, 0x11, 0x0E],
        'd' => [0x01, 0x01, 0x0D, 0x13, 0x11, 0x11, 0x0F],
        'e' => [0, 0, 0x0E, 0x11, 0x1F, 0x10, 0x0E],
        'f' => [0x06, 0x09, 0x08, 0x1C, 0x08, 0x08, 0x08],
        'g' => [0, 0x0F, 0x11, 0x11, 0x0F, 0x01, 0x0E],
        'h' => [0x10, 0x10, 0x16, 0x19, 0x11, 0x11, 0x11],
        'i' => [0x04, 0, 0x0C, 0x04, 0x04, 0x04, 0x0E],
        'j' => [0x02, 0, 0x06, 0x02, 0x02, 0x12, 0x0C],
        'k' => [0x10, 0x10, 0x12, 0x14, 0x18, 0x14, 0x12],
        'l' => [0x0C, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E],
        'm' => [0, 0, 0x1A, 0x15, 0x15, 0x11, 0x11],
        'n' => [0, 0, 0x16, 0x19, 0x11, 0x11, 0x11],
        'o' => [0, 0, 0x0E, 0x11, 0x11, 0x11, 0x0E],
        'p' => [0, 0, 0x1E, 0x11, 0x1E, 0x10, 0x10],
        'q' => [0, 0, 0x0D, 0x13, 0x0F, 0x01, 0x01],
        'r' => [0, 0, 0x16, 0x19, 0x10, 0x10, 0x10],
        's' => [0, 0, 0x0E, 0x10, 0x0E, 0x01, 0x1E],
        't' => [0x08, 0x08, 0x1C, 0x08, 0x08, 0x09, 0x06],
        'u' => [0, 0, 0x11, 0x11, 0x11, 0x13, 0x0D],
        'v' => [0, 0, 0x11, 0x11, 0x11, 0x0A, 0x04],
        'w' => [0, 0, 0x11, 0x11, 0x15, 0x15, 0x0A],
        'x' => [0, 0, 0x11, 0x0A, 0x04, 0x0A, 0x11],
        'y' => [0, 0, 0x11, 0x11, 0x0F, 0x01, 0x0E],
        'z' => [0, 0, 0x1F, 0x02, 0x04, 0x08, 0x1F],
        _ => [0x0E, 0x11, 0x01, 0x02, 0x04, 0, 0x04],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::detections::BoxMask;
    use crate::image::PixelBox;

    fn image(w: usize, h: usize) -> RgbImage {
        RgbImage {
            width: w,
            height: h,
            rgb: vec![0; 3 * w * h],
        }
    }

    fn px(img: &RgbImage, u: usize, v: usize) -> [u8; 3] {
        let i = 3 * (v * img.width + u);
        [img.rgb[i], img.rgb[i + 1], img.rgb[i + 2]]
    }

    fn det(class_id: u32, bbox: PixelBox, mask: Option<BoxMask>) -> Detection2D {
        Detection2D {
            class_id,
            score: 0.87,
            box_xyxy: [
                bbox.x1 as f32,
                bbox.y1 as f32,
                bbox.x2 as f32 + 1.0,
                bbox.y2 as f32 + 1.0,
            ],
            bbox,
            mask,
        }
    }

    #[test]
    fn box_outline_mask_tint_and_label_land_where_they_should() {
        let mut img = image(100, 60);
        let b = PixelBox {
            x1: 20,
            y1: 30,
            x2: 39,
            y2: 49,
        };
        // The mask: the box's left half.
        let mask = BoxMask {
            data: (0..b.area()).map(|i| u8::from(i % 20 < 10)).collect(),
        };
        let names = vec!["forklift".to_string(), "pallet".to_string()];
        draw_detections(&mut img, &[det(1, b, Some(mask))], &names);
        let c = PALETTE[1];
        // Outline: the corners and edges in the class colour.
        assert_eq!(px(&img, 20, 30), c);
        assert_eq!(px(&img, 39, 49), c);
        assert_eq!(px(&img, 30, 49), c);
        // Inside: the masked half tinted, the other half untouched.
        let tinted = px(&img, 25, 40);
        assert_eq!(tinted, c.map(|k| (f32::from(k) * MASK_ALPHA).round() as u8));
        assert_eq!(px(&img, 35, 40), [0, 0, 0]);
        // The label sits above the box (9 rows at scale 1) and has ink in it.
        let label: Vec<[u8; 3]> = (21..29)
            .flat_map(|v| (20..80).map(move |u| (u, v)))
            .map(|(u, v)| px(&img, u, v))
            .collect();
        assert!(label.contains(&c));
        assert!(label.iter().any(|&p| p != c), "no text drawn");
        // Nothing drawn far from the detection.
        assert_eq!(px(&img, 90, 5), [0, 0, 0]);
    }

    #[test]
    fn out_of_image_boxes_and_bad_masks_are_clipped_or_skipped() {
        let mut img = image(30, 20);
        let b = PixelBox {
            x1: 25,
            y1: 0,
            x2: 60,
            y2: 40,
        };
        let bad = BoxMask { data: vec![1; 3] };
        draw_detections(&mut img, &[det(7, b, Some(bad))], &[]);
        assert_eq!(px(&img, 25, 10), PALETTE[7]);
        // A broken image is left alone.
        let mut broken = RgbImage {
            width: 10,
            height: 10,
            rgb: vec![0; 5],
        };
        draw_detections(&mut broken, &[det(0, b, None)], &[]);
        assert_eq!(broken.rgb, vec![0; 5]);
    }

    #[test]
    fn every_label_character_has_a_glyph() {
        for name in crate::detections::LOCO_CLASSES {
            for ch in format!("{name} 0.123456789").chars() {
                assert_ne!(glyph(ch), glyph('?'), "{ch:?}");
            }
        }
    }
}
