//! JPEG encoding of a camera's colour image with a size cap: encoded at the configured quality,
//! then at lower qualities (down to [`MIN_QUALITY`]) until it fits; an image that never fits is
//! refused, not sent.

use crate::image::RgbImage;

/// The lowest quality tried before an image is refused.
pub const MIN_QUALITY: u8 = 20;

/// Why an image was not encoded.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum JpegError {
    #[error("image {width}x{height} has {got} bytes of RGB, expected {expected}")]
    Size {
        width: usize,
        height: usize,
        got: usize,
        expected: usize,
    },
    #[error("JPEG of {bytes} bytes at quality {quality} exceeds the cap of {max_bytes} bytes")]
    TooLarge {
        bytes: usize,
        quality: u8,
        max_bytes: usize,
    },
    #[error("JPEG encoding: {0}")]
    Encode(String),
}

/// Encodes `img` into `out` (cleared first, its capacity reused) at `quality` (1-100), lowering
/// the quality until the JPEG is at most `max_bytes`. Returns the quality used.
pub fn encode_capped(
    img: &RgbImage,
    quality: u8,
    max_bytes: usize,
    out: &mut Vec<u8>,
) -> Result<u8, JpegError> {
    let expected = img.width.saturating_mul(img.height).saturating_mul(3);
    if img.rgb.len() != expected || img.width == 0 || img.height == 0 {
        return Err(JpegError::Size {
            width: img.width,
            height: img.height,
            got: img.rgb.len(),
            expected,
        });
    }
    let (Ok(w), Ok(h)) = (u32::try_from(img.width), u32::try_from(img.height)) else {
        return Err(JpegError::Encode("image too large for JPEG".into()));
    };
    let mut q = quality.clamp(1, 100);
    loop {
        out.clear();
        let mut enc = image::codecs::jpeg::JpegEncoder::new_with_quality(&mut *out, q);
        enc.encode(&img.rgb, w, h, image::ExtendedColorType::Rgb8)
            .map_err(|e| JpegError::Encode(e.to_string()))?;
        if out.len() <= max_bytes {
            return Ok(q);
        }
        if q <= MIN_QUALITY {
            return Err(JpegError::TooLarge {
                bytes: out.len(),
                quality: q,
                max_bytes,
            });
        }
        q = (q / 2).max(MIN_QUALITY);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn noisy(w: usize, h: usize) -> RgbImage {
        let mut s = 1u32;
        let rgb = (0..w * h * 3)
            .map(|_| {
                s = s.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                (s >> 24) as u8
            })
            .collect();
        RgbImage {
            width: w,
            height: h,
            rgb,
        }
    }

    #[test]
    fn a_large_image_is_encoded_at_lower_quality_or_refused() {
        let img = noisy(64, 48);
        let mut out = Vec::new();
        let q = encode_capped(&img, 95, usize::MAX, &mut out).unwrap();
        assert_eq!(q, 95);
        let full = out.len();
        assert_eq!(&out[..2], [0xFF, 0xD8]);
        let decoded = image::load_from_memory(&out).unwrap();
        assert_eq!((decoded.width(), decoded.height()), (64, 48));
        let q = encode_capped(&img, 95, full - 1, &mut out).unwrap();
        assert!(q < 95 && out.len() < full, "{q} {}", out.len());
        let e = encode_capped(&img, 95, 100, &mut out).unwrap_err();
        assert!(
            matches!(
                e,
                JpegError::TooLarge {
                    quality: MIN_QUALITY,
                    ..
                }
            ),
            "{e}"
        );
    }

    #[test]
    fn a_wrong_buffer_is_refused() {
        let mut img = noisy(4, 4);
        img.rgb.pop();
        assert!(matches!(
            encode_capped(&img, 80, 1 << 20, &mut Vec::new()),
            Err(JpegError::Size { .. })
        ));
    }
}
