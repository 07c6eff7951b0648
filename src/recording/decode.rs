//! Bounded image decoding: every PNG / JPEG is opened, its header read, and its declared size
//! checked against the size the recording expects (from `camera.json`, the frame's RGB image, or
//! the caller) and against a memory cap, all before a byte of pixel buffer is allocated. A
//! 57-byte PNG whose header claims 60000 x 60000 is refused at once, naming the file and both
//! sizes.
//!
//! The cap: at most [`MAX_IMAGE_PIXELS`] pixels (8192 x 8192) and [`MAX_DECODED_BYTES`] decoded
//! bytes per image; the decoder's own allocations are limited to the same budget.

use std::path::Path;

use image::{ColorType, ImageDecoder, ImageReader, Limits};

use super::json::io_error;
use super::RecordingError;
use crate::image::RgbImage;

/// The most pixels an image may have: 2^26, an 8192 x 8192 image (its depth in metres is
/// 512 MiB of `f64` downstream).
pub const MAX_IMAGE_PIXELS: u64 = 1 << 26;

/// The most bytes one decoded image may take: 8192 x 8192 RGBA at 8 bits (256 MiB).
pub const MAX_DECODED_BYTES: u64 = 4 * MAX_IMAGE_PIXELS;

/// The size an image must have and who says so.
#[derive(Debug, Clone, Copy)]
pub(super) struct Expected<'a> {
    pub width: usize,
    pub height: usize,
    pub from: ExpectedFrom<'a>,
}

/// Where an expected size comes from (named only when an error is reported, so that reading a
/// frame allocates nothing for it).
#[derive(Debug, Clone, Copy)]
pub(super) enum ExpectedFrom<'a> {
    CameraJson,
    RgbImage(&'a Path),
    Frame,
}

impl ExpectedFrom<'_> {
    fn describe(&self) -> String {
        match self {
            ExpectedFrom::CameraJson => "camera.json".into(),
            ExpectedFrom::RgbImage(p) => format!("the RGB image {}", p.display()),
            ExpectedFrom::Frame => "the frame".into(),
        }
    }
}

fn image_error(path: &Path, e: image::ImageError) -> RecordingError {
    match e {
        image::ImageError::IoError(io) => io_error(path, io),
        other => RecordingError::Image {
            path: path.to_path_buf(),
            reason: other.to_string(),
        },
    }
}

/// The decoder of an image file, with only its header read.
fn open_decoder(path: &Path) -> Result<impl ImageDecoder, RecordingError> {
    let mut reader = ImageReader::open(path)
        .map_err(|e| io_error(path, e))?
        .with_guessed_format()
        .map_err(|e| io_error(path, e))?;
    // Header parsing (ancillary chunks, metadata) stays within the same budget.
    let mut limits = Limits::default();
    limits.max_alloc = Some(MAX_DECODED_BYTES);
    reader.limits(limits);
    reader.into_decoder().map_err(|e| image_error(path, e))
}

/// Checks the declared size against `expected` and the cap; returns it.
fn check_header(
    path: &Path,
    decoder: &impl ImageDecoder,
    expected: Option<Expected<'_>>,
) -> Result<(usize, usize), RecordingError> {
    let (w, h) = decoder.dimensions();
    let (w, h) = (w as usize, h as usize);
    if let Some(e) = expected {
        if (w, h) != (e.width, e.height) {
            return Err(RecordingError::SizeMismatch {
                path: path.to_path_buf(),
                found_w: w,
                found_h: h,
                expected_from: e.from.describe(),
                expected_w: e.width,
                expected_h: e.height,
            });
        }
    }
    let pixels = w as u64 * h as u64;
    if pixels > MAX_IMAGE_PIXELS || decoder.total_bytes() > MAX_DECODED_BYTES {
        return Err(RecordingError::ImageTooLarge {
            path: path.to_path_buf(),
            width: w,
            height: h,
            max_pixels: MAX_IMAGE_PIXELS,
        });
    }
    Ok((w, h))
}

/// Decodes the whole image into `buf` (resized to fit), once its header has been checked.
fn decode_into(
    path: &Path,
    mut decoder: impl ImageDecoder,
    expected: Option<Expected<'_>>,
    buf: &mut Vec<u8>,
) -> Result<(usize, usize), RecordingError> {
    let (w, h) = check_header(path, &decoder, expected)?;
    let mut limits = Limits::default();
    limits.max_image_width = Some(decoder.dimensions().0);
    limits.max_image_height = Some(decoder.dimensions().1);
    limits.max_alloc = Some(MAX_DECODED_BYTES);
    decoder
        .set_limits(limits)
        .map_err(|e| image_error(path, e))?;
    // At most MAX_DECODED_BYTES, checked above, so it fits in usize.
    let total = usize::try_from(decoder.total_bytes()).map_err(|_| RecordingError::Image {
        path: path.to_path_buf(),
        reason: "image too large".into(),
    })?;
    buf.clear();
    buf.resize(total, 0);
    decoder.read_image(buf).map_err(|e| image_error(path, e))?;
    Ok((w, h))
}

/// Reads an 8-bit RGB (or RGBA / gray, converted) image into `rgb_out`, 3 bytes a pixel.
pub(super) fn read_rgb(
    path: &Path,
    expected: Option<Expected<'_>>,
    scratch: &mut Vec<u8>,
    rgb_out: &mut Vec<u8>,
) -> Result<(usize, usize), RecordingError> {
    let decoder = open_decoder(path)?;
    let color = decoder.color_type();
    match color {
        ColorType::Rgb8 => decode_into(path, decoder, expected, rgb_out),
        ColorType::Rgba8 | ColorType::L8 | ColorType::La8 => {
            let (w, h) = decode_into(path, decoder, expected, scratch)?;
            let channels = usize::from(color.channel_count());
            rgb_out.clear();
            rgb_out.reserve(w * h * 3);
            for px in scratch.chunks_exact(channels) {
                if channels >= 3 {
                    rgb_out.extend_from_slice(&px[..3]);
                } else {
                    rgb_out.extend_from_slice(&[px[0], px[0], px[0]]);
                }
            }
            Ok((w, h))
        }
        other => Err(RecordingError::Not8Bit {
            path: path.to_path_buf(),
            what: "RGB image",
            found: format!("{other:?}"),
        }),
    }
}

/// Reads a 16-bit grayscale PNG into `raw_out`.
pub(super) fn read_depth_raw(
    path: &Path,
    expected: Option<Expected<'_>>,
    scratch: &mut Vec<u8>,
    raw_out: &mut Vec<u16>,
) -> Result<(usize, usize), RecordingError> {
    let decoder = open_decoder(path)?;
    let color = decoder.color_type();
    if color != ColorType::L16 {
        return Err(RecordingError::DepthNot16Bit {
            path: path.to_path_buf(),
            found: format!("{color:?}"),
        });
    }
    let (w, h) = decode_into(path, decoder, expected, scratch)?;
    raw_out.clear();
    // The decoder writes 16-bit samples in native byte order.
    raw_out.extend(
        scratch
            .chunks_exact(2)
            .map(|b| u16::from_ne_bytes([b[0], b[1]])),
    );
    Ok((w, h))
}

/// Reads an 8-bit single-channel PNG into `out`.
pub(super) fn read_gray8(
    path: &Path,
    what: &'static str,
    expected: Option<Expected<'_>>,
    out: &mut Vec<u8>,
) -> Result<(usize, usize), RecordingError> {
    let decoder = open_decoder(path)?;
    let color = decoder.color_type();
    if color != ColorType::L8 {
        return Err(RecordingError::Not8Bit {
            path: path.to_path_buf(),
            what,
            found: format!("{color:?}"),
        });
    }
    decode_into(path, decoder, expected, out)
}

/// Reads one RGB image file (PNG or JPEG; RGBA and gray converted) of any size within the cap:
/// the image `hdf3d detect` runs on.
pub fn read_rgb_image(path: &Path) -> Result<RgbImage, RecordingError> {
    let mut scratch = Vec::new();
    let mut rgb = Vec::new();
    let (width, height) = read_rgb(path, None, &mut scratch, &mut rgb)?;
    Ok(RgbImage { width, height, rgb })
}
