//! From ROS 2 camera messages to a [`CameraFrame`]: colour (`rgb8`, `bgr8`, `rgba8`, `bgra8`)
//! and depth aligned to it (`16UC1` / `mono16` millimetres, `32FC1` metres) decoded into the
//! pipeline's images, intrinsics from `CameraInfo.k`, and the pairing of colour and depth by
//! header stamp ([`Pairer`]: the newest colour image with a depth image within the tolerance
//! wins; what is left behind is counted as dropped).
//!
//! Every size is checked against the bytes the message holds before anything is copied, so a
//! message can never make the decoder allocate more than its own size (times 4/3 for `rgba8`
//! to RGB at most, never more than the payload's colour bytes).

use std::collections::VecDeque;

use super::cdr::{CdrError, CdrReader};
use super::msgs::{CameraInfo, Image};
use crate::frame::CameraFrame;
use crate::geometry::Intrinsics;
use crate::image::{DepthImage, RgbImage};

/// The largest image side accepted, pixels.
pub const MAX_SIDE: u32 = 16_384;

/// Which of a camera's three topics a message came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stream {
    Colour,
    Depth,
    Info,
}

impl Stream {
    pub fn name(self) -> &'static str {
        match self {
            Stream::Colour => "colour image",
            Stream::Depth => "depth image",
            Stream::Info => "camera info",
        }
    }
}

/// Why messages could not become a frame. Each names the topic kind and what was wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FrameError {
    #[error("{stream}: {source}")]
    Cdr {
        stream: &'static str,
        source: CdrError,
    },
    #[error("{stream}: encoding {encoding:?} is not supported (expected {expected})")]
    Encoding {
        stream: &'static str,
        encoding: String,
        expected: &'static str,
    },
    #[error("{stream}: {reason}")]
    Size {
        stream: &'static str,
        reason: String,
    },
    #[error("depth image {depth_w}x{depth_h} is not aligned to the colour image {colour_w}x{colour_h} (use the driver's aligned depth topic)")]
    NotAligned {
        depth_w: u32,
        depth_h: u32,
        colour_w: u32,
        colour_h: u32,
    },
    #[error(
        "camera info is for {info_w}x{info_h} images, the colour image is {colour_w}x{colour_h}"
    )]
    InfoSize {
        info_w: u32,
        info_h: u32,
        colour_w: u32,
        colour_h: u32,
    },
    #[error("no camera info received yet")]
    NoCameraInfo,
    #[error("camera info: {0}")]
    Intrinsics(String),
}

fn cdr(stream: Stream) -> impl Fn(CdrError) -> FrameError {
    move |source| FrameError::Cdr {
        stream: stream.name(),
        source,
    }
}

/// The header stamp of an `Image` or `CameraInfo` payload (Unix ns), without decoding the rest.
pub fn stamp_ns(payload: &[u8]) -> Option<u64> {
    let mut r = CdrReader::new(payload).ok()?;
    let sec = r.i32("sec").ok()?;
    let nanosec = r.u32("nanosec").ok()?;
    Some(super::msgs::Time { sec, nanosec }.to_ns())
}

/// Checks an image's size, step and data length for `bpp` bytes per pixel; returns the rows'
/// stride and the number of bytes a row's pixels take.
fn check_layout(stream: Stream, img: &Image<'_>, bpp: usize) -> Result<(usize, usize), FrameError> {
    let size = |reason: String| FrameError::Size {
        stream: stream.name(),
        reason,
    };
    if img.width == 0 || img.height == 0 || img.width > MAX_SIDE || img.height > MAX_SIDE {
        return Err(size(format!(
            "{}x{} is outside 1..={MAX_SIDE} pixels a side",
            img.width, img.height
        )));
    }
    let (w, h, step) = (img.width as usize, img.height as usize, img.step as usize);
    let row = w * bpp;
    if step < row {
        return Err(size(format!(
            "step {step} is less than width {w} x {bpp} bytes"
        )));
    }
    let need = step * (h - 1) + row;
    if img.data.len() < need {
        return Err(size(format!(
            "data holds {} bytes, {w}x{h} at step {step} needs {need}",
            img.data.len()
        )));
    }
    Ok((step, row))
}

/// Decodes a colour image into `out` (8-bit RGB), reusing its buffer.
pub fn colour_into(img: &Image<'_>, out: &mut RgbImage) -> Result<(), FrameError> {
    let (bpp, order): (usize, [usize; 3]) = match img.encoding {
        "rgb8" => (3, [0, 1, 2]),
        "bgr8" => (3, [2, 1, 0]),
        "rgba8" => (4, [0, 1, 2]),
        "bgra8" => (4, [2, 1, 0]),
        other => {
            return Err(FrameError::Encoding {
                stream: Stream::Colour.name(),
                encoding: other.to_string(),
                expected: "rgb8, bgr8, rgba8 or bgra8",
            })
        }
    };
    let (step, row) = check_layout(Stream::Colour, img, bpp)?;
    out.width = img.width as usize;
    out.height = img.height as usize;
    out.rgb.clear();
    out.rgb.reserve(out.width * out.height * 3);
    for r in 0..out.height {
        let line = &img.data[r * step..r * step + row];
        if bpp == 3 && order == [0, 1, 2] {
            out.rgb.extend_from_slice(line);
        } else {
            for px in line.chunks_exact(bpp) {
                out.rgb
                    .extend_from_slice(&[px[order[0]], px[order[1]], px[order[2]]]);
            }
        }
    }
    Ok(())
}

/// Decodes a depth image into `out`: `16UC1` / `mono16` as raw millimetres (REP 118), `32FC1`
/// as metres; big-endian data is swapped.
pub fn depth_into(img: &Image<'_>, out: &mut DepthImage) -> Result<(), FrameError> {
    let metric = match img.encoding {
        "16UC1" | "mono16" => false,
        "32FC1" => true,
        other => {
            return Err(FrameError::Encoding {
                stream: Stream::Depth.name(),
                encoding: other.to_string(),
                expected: "16UC1 (millimetres) or 32FC1 (metres)",
            })
        }
    };
    let bpp = if metric { 4 } else { 2 };
    let (step, row) = check_layout(Stream::Depth, img, bpp)?;
    let (w, h) = (img.width as usize, img.height as usize);
    let size = |e: crate::image::DepthError| FrameError::Size {
        stream: Stream::Depth.name(),
        reason: e.to_string(),
    };
    if metric {
        let mut m = Vec::with_capacity(w * h);
        for r in 0..h {
            for b in img.data[r * step..r * step + row].chunks_exact(4) {
                let b = [b[0], b[1], b[2], b[3]];
                m.push(if img.is_bigendian {
                    f32::from_be_bytes(b)
                } else {
                    f32::from_le_bytes(b)
                });
            }
        }
        *out = DepthImage::from_metres(w, h, m).map_err(size)?;
    } else {
        let mut raw = out.take_raw_buffer();
        raw.clear();
        raw.reserve(w * h);
        for r in 0..h {
            for b in img.data[r * step..r * step + row].chunks_exact(2) {
                let b = [b[0], b[1]];
                raw.push(if img.is_bigendian {
                    u16::from_be_bytes(b)
                } else {
                    u16::from_le_bytes(b)
                });
            }
        }
        out.set_raw_u16(w, h, raw, 1.0).map_err(size)?;
    }
    Ok(())
}

/// The pinhole intrinsics of `CameraInfo.k`, checked for an image of `size`.
pub fn intrinsics(info: &CameraInfo) -> Result<Intrinsics, FrameError> {
    let k = info.k;
    let intr = Intrinsics {
        fx: k[0],
        fy: k[4],
        cx: k[2],
        cy: k[5],
    };
    intr.validate(Some((info.width as usize, info.height as usize)))
        .map_err(|e| FrameError::Intrinsics(e.to_string()))?;
    Ok(intr)
}

/// Decodes one colour + depth pair (with the latest camera info) into `frame`: images,
/// intrinsics, frame id (camera info's, else the colour image's), capture time = the colour
/// image's stamp. On error `frame` may hold part of the new images but is not published.
pub fn decode_pair(
    colour: &[u8],
    depth: &[u8],
    info: Option<&CameraInfo>,
    frame: &mut CameraFrame,
) -> Result<(), FrameError> {
    let c = Image::decode(colour).map_err(cdr(Stream::Colour))?;
    let d = Image::decode(depth).map_err(cdr(Stream::Depth))?;
    let info = info.ok_or(FrameError::NoCameraInfo)?;
    if (d.width, d.height) != (c.width, c.height) {
        return Err(FrameError::NotAligned {
            depth_w: d.width,
            depth_h: d.height,
            colour_w: c.width,
            colour_h: c.height,
        });
    }
    if (info.width, info.height) != (c.width, c.height) {
        return Err(FrameError::InfoSize {
            info_w: info.width,
            info_h: info.height,
            colour_w: c.width,
            colour_h: c.height,
        });
    }
    let intr = intrinsics(info)?;
    colour_into(&c, &mut frame.rgb)?;
    depth_into(&d, &mut frame.depth)?;
    frame.intrinsics = Some(intr);
    frame.capture_time_ns = c.header.stamp.to_ns();
    frame.frame_id.clear();
    frame.frame_id.push_str(if info.header.frame_id.is_empty() {
        &c.header.frame_id
    } else {
        &info.header.frame_id
    });
    frame.floor_from_extrinsics = None;
    frame.world_from_camera = None;
    frame.ground_truth = None;
    Ok(())
}

/// The latest camera info, decoded only when its bytes change (drivers send the same one with
/// every frame).
#[derive(Debug, Clone, Default)]
pub struct InfoCache(Option<(Vec<u8>, CameraInfo)>);

impl InfoCache {
    /// Takes the latest payload (`None`: none received yet); on a decoding error the previous
    /// info is kept.
    pub fn update(&mut self, payload: Option<&[u8]>) -> Result<(), CdrError> {
        if let Some(bytes) = payload {
            if self.0.as_ref().is_none_or(|(b, _)| b != bytes) {
                self.0 = Some((bytes.to_vec(), CameraInfo::decode(bytes)?));
            }
        }
        Ok(())
    }

    pub fn get(&self) -> Option<&CameraInfo> {
        self.0.as_ref().map(|(_, i)| i)
    }
}

/// Colour and depth payloads waiting to be paired by stamp, at most `capacity` of each (the
/// oldest goes first), and the latest camera info.
#[derive(Debug)]
pub struct Pairer {
    colour: VecDeque<(u64, Vec<u8>)>,
    depth: VecDeque<(u64, Vec<u8>)>,
    info: Option<Vec<u8>>,
    capacity: usize,
    tolerance_ns: u64,
    /// Messages dropped: unpaired, superseded or without a readable stamp.
    pub dropped: u64,
}

impl Pairer {
    pub fn new(capacity: usize, tolerance_ns: u64) -> Self {
        Self {
            colour: VecDeque::new(),
            depth: VecDeque::new(),
            info: None,
            capacity: capacity.max(1),
            tolerance_ns,
            dropped: 0,
        }
    }

    /// Adds a message of `stream`.
    pub fn push(&mut self, stream: Stream, payload: Vec<u8>) {
        let queue = match stream {
            Stream::Info => {
                self.info = Some(payload);
                return;
            }
            Stream::Colour => &mut self.colour,
            Stream::Depth => &mut self.depth,
        };
        let Some(stamp) = stamp_ns(&payload) else {
            self.dropped += 1;
            return;
        };
        if queue.len() >= self.capacity {
            queue.pop_front();
            self.dropped += 1;
        }
        queue.push_back((stamp, payload));
    }

    /// The latest camera info payload.
    pub fn info(&self) -> Option<&[u8]> {
        self.info.as_deref()
    }

    /// Whether anything of `stream` has arrived and is waiting.
    pub fn waiting(&self, stream: Stream) -> bool {
        match stream {
            Stream::Colour => !self.colour.is_empty(),
            Stream::Depth => !self.depth.is_empty(),
            Stream::Info => self.info.is_some(),
        }
    }

    /// The newest colour image that has a depth image within the tolerance, with the closest
    /// such depth image; both are removed with everything older (counted as dropped).
    pub fn take_pair(&mut self) -> Option<(Vec<u8>, Vec<u8>)> {
        let mut best: Option<(usize, usize)> = None;
        for (ci, (cs, _)) in self.colour.iter().enumerate().rev() {
            let found = self
                .depth
                .iter()
                .enumerate()
                .map(|(di, (ds, _))| (di, cs.abs_diff(*ds)))
                .filter(|&(_, dt)| dt <= self.tolerance_ns)
                .min_by_key(|&(_, dt)| dt);
            if let Some((di, _)) = found {
                best = Some((ci, di));
                break;
            }
        }
        let (ci, di) = best?;
        self.dropped += (ci + di) as u64;
        let colour = self.colour.drain(..=ci).next_back()?.1;
        let depth = self.depth.drain(..=di).next_back()?.1;
        Some((colour, depth))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image::DepthPixels;
    use crate::ros2::msgs::{Header, Time};

    fn image(stamp_ns: u64, encoding: &str, w: u32, h: u32, step: u32, data: &[u8]) -> Vec<u8> {
        let mut buf = Vec::new();
        Image {
            header: Header {
                stamp: Time::from_ns(stamp_ns),
                frame_id: "cam".into(),
            },
            height: h,
            width: w,
            encoding,
            is_bigendian: false,
            step,
            data,
        }
        .encode(&mut buf);
        buf
    }

    fn info(w: u32, h: u32) -> CameraInfo {
        CameraInfo {
            header: Header {
                stamp: Time::default(),
                frame_id: "camera_color_optical_frame".into(),
            },
            width: w,
            height: h,
            k: [100.0, 0.0, 1.0, 0.0, 100.0, 0.5, 0.0, 0.0, 1.0],
            ..Default::default()
        }
    }

    #[test]
    fn colour_encodings_become_rgb_with_row_padding_skipped() {
        // 2x1 BGRA with a 2-byte row pad.
        let data = [3, 2, 1, 255, 6, 5, 4, 255, 9, 9];
        let payload = image(0, "bgra8", 2, 1, 10, &data);
        let mut out = RgbImage::default();
        colour_into(&Image::decode(&payload).unwrap(), &mut out).unwrap();
        assert_eq!(out.rgb, [1, 2, 3, 4, 5, 6]);
        let payload = image(0, "yuv422", 2, 1, 4, &[0; 4]);
        let e = colour_into(&Image::decode(&payload).unwrap(), &mut out).unwrap_err();
        assert!(e.to_string().contains("\"yuv422\" is not supported"), "{e}");
        let payload = image(0, "rgb8", 4, 2, 12, &[0; 20]);
        let e = colour_into(&Image::decode(&payload).unwrap(), &mut out).unwrap_err();
        assert!(e.to_string().contains("data holds 20 bytes"), "{e}");
    }

    #[test]
    fn depth_is_millimetres_or_metres_in_either_byte_order() {
        let payload = image(0, "16UC1", 2, 1, 4, &[0xe8, 0x03, 0, 0]);
        let mut out = DepthImage::default();
        depth_into(&Image::decode(&payload).unwrap(), &mut out).unwrap();
        assert_eq!(out.get(0, 0), Some(1.0));
        assert_eq!(out.get(1, 0), Some(0.0));
        let payload = image(0, "32FC1", 1, 1, 4, &2.5f32.to_be_bytes());
        let mut be = Image::decode(&payload).unwrap();
        be.is_bigendian = true;
        depth_into(&be, &mut out).unwrap();
        assert!(matches!(out.pixels(), DepthPixels::Metres32(m) if m == &[2.5]));
    }

    #[test]
    fn a_pair_becomes_a_frame_and_mismatches_are_named() {
        let colour = image(5, "rgb8", 2, 1, 6, &[1, 2, 3, 4, 5, 6]);
        let depth = image(5, "16UC1", 2, 1, 4, &[0xe8, 0x03, 0xd0, 0x07]);
        let mut frame = CameraFrame::default();
        decode_pair(&colour, &depth, Some(&info(2, 1)), &mut frame).unwrap();
        assert_eq!(frame.capture_time_ns, 5);
        assert_eq!(frame.frame_id, "camera_color_optical_frame");
        assert_eq!(frame.intrinsics.unwrap().fx, 100.0);
        assert_eq!(frame.depth.get(1, 0), Some(2.0));
        assert_eq!(
            decode_pair(&colour, &depth, None, &mut frame).unwrap_err(),
            FrameError::NoCameraInfo
        );
        let small = image(5, "16UC1", 1, 1, 2, &[0, 0]);
        let e = decode_pair(&colour, &small, Some(&info(2, 1)), &mut frame).unwrap_err();
        assert!(e.to_string().contains("not aligned"), "{e}");
        let e = decode_pair(&colour, &depth, Some(&info(4, 2)), &mut frame).unwrap_err();
        assert!(matches!(e, FrameError::InfoSize { .. }), "{e}");
        let e = decode_pair(&colour[..20], &depth, Some(&info(2, 1)), &mut frame).unwrap_err();
        assert!(e.to_string().starts_with("colour image: "), "{e}");
    }

    #[test]
    fn the_newest_colour_with_a_close_depth_wins_and_the_rest_is_counted() {
        let ms = 1_000_000;
        let mut p = Pairer::new(3, 10 * ms);
        p.push(Stream::Colour, image(100 * ms, "rgb8", 1, 1, 3, &[0; 3]));
        p.push(Stream::Colour, image(133 * ms, "rgb8", 1, 1, 3, &[0; 3]));
        assert!(p.take_pair().is_none());
        p.push(Stream::Depth, image(102 * ms, "16UC1", 1, 1, 2, &[0; 2]));
        p.push(Stream::Depth, image(131 * ms, "16UC1", 1, 1, 2, &[0; 2]));
        let (c, d) = p.take_pair().unwrap();
        assert_eq!(stamp_ns(&c), Some(133 * ms));
        assert_eq!(stamp_ns(&d), Some(131 * ms));
        // The older colour and depth images were left behind.
        assert_eq!(p.dropped, 2);
        assert!(p.take_pair().is_none());
        // Bounded: a stream that never pairs keeps only `capacity`.
        for i in 0..10 {
            p.push(
                Stream::Colour,
                image((200 + i) * ms * 100, "rgb8", 1, 1, 3, &[0; 3]),
            );
        }
        assert_eq!(p.dropped, 9);
        p.push(Stream::Colour, vec![1, 2]);
        assert_eq!(p.dropped, 10);
    }
}
