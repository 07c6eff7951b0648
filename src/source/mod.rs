//! Where frames come from: the [`FrameSource`] trait the daemon's source thread drives, the
//! recorded-frame source that replays a BOP scene ([`recorded`]), and an in-memory source for
//! tests and benchmarks, rosbag2 MCAP replay ([`bag`]) and live ROS 2 cameras ([`ros2`]).
//!
//! No tokio, Zenoh or protobuf here.

use std::time::Duration;

use crate::frame::CameraFrame;

pub mod bag;
pub mod recorded;
pub mod ros2;

/// Why a source could not produce a frame.
#[derive(Debug, thiserror::Error)]
pub enum SourceError {
    #[error("recording {path}: {reason}")]
    Recording { path: String, reason: String },
    #[error("source: {0}")]
    Other(String),
    /// A ROS 2 message that could not become a frame (encoding, size, camera info), named.
    #[error("ros2: {0}")]
    Ros2(String),
    /// A rosbag2 file that could not be read.
    #[error("bag {path}: {reason}")]
    Bag { path: String, reason: String },
    /// A live source that has had nothing to give for a while: what it waits for. Not a frame
    /// error; the caller asks again.
    #[error("waiting: {0}")]
    Waiting(String),
}

/// A stream of RGB-D frames.
pub trait FrameSource: Send {
    /// A short description for status reports (for example the recording and scene).
    fn describe(&self) -> String;

    /// The class names the source's ground truth uses, when it has ground truth.
    fn class_names(&self) -> Option<Vec<String>>;

    /// The interval at which the caller should take frames: `Some` for playback of recorded
    /// frames, `None` for live sources whose [`FrameSource::next_frame`] blocks until a frame
    /// arrives.
    fn interval(&self) -> Option<Duration>;

    /// Fills `frame` with the next frame (reusing its buffers) and stamps its `seq` and
    /// `capture_time_ns`. `Ok(false)` at the end of the stream.
    fn next_frame(&mut self, frame: &mut CameraFrame) -> Result<bool, SourceError>;

    /// Input the source dropped before it became a frame (a live source's messages left without
    /// a partner or superseded), counted from the start.
    fn dropped(&self) -> u64 {
        0
    }
}

/// Unix time now, in nanoseconds (0 if the clock is before 1970).
pub fn unix_now_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
        .unwrap_or(0)
}

/// Copies `src` into `dst` reusing `dst`'s buffers.
pub fn copy_frame(dst: &mut CameraFrame, src: &CameraFrame) {
    dst.rgb.width = src.rgb.width;
    dst.rgb.height = src.rgb.height;
    dst.rgb.rgb.clone_from(&src.rgb.rgb);
    dst.depth.clone_from_image(&src.depth);
    dst.intrinsics = src.intrinsics;
    dst.frame_id.clone_from(&src.frame_id);
    dst.floor_from_extrinsics = src.floor_from_extrinsics;
    dst.world_from_camera = src.world_from_camera;
    dst.ground_truth.clone_from(&src.ground_truth);
}

/// Frames held in memory, played at a fixed interval, once or in a loop.
#[derive(Debug, Clone)]
pub struct MemorySource {
    frames: Vec<CameraFrame>,
    class_names: Option<Vec<String>>,
    interval: Duration,
    looping: bool,
    next: usize,
    seq: u64,
}

impl MemorySource {
    pub fn new(
        frames: Vec<CameraFrame>,
        class_names: Option<Vec<String>>,
        rate_hz: f64,
        looping: bool,
    ) -> Self {
        Self {
            frames,
            class_names,
            interval: interval_from_rate(rate_hz),
            looping,
            next: 0,
            seq: 0,
        }
    }
}

/// The interval of a rate in Hz; rates that are not positive and finite mean "as fast as asked".
pub fn interval_from_rate(rate_hz: f64) -> Duration {
    if rate_hz.is_finite() && rate_hz > 0.0 {
        Duration::try_from_secs_f64(1.0 / rate_hz).unwrap_or(Duration::MAX)
    } else {
        Duration::ZERO
    }
}

impl FrameSource for MemorySource {
    fn describe(&self) -> String {
        format!("memory ({} frames)", self.frames.len())
    }

    fn class_names(&self) -> Option<Vec<String>> {
        self.class_names.clone()
    }

    fn interval(&self) -> Option<Duration> {
        Some(self.interval)
    }

    fn next_frame(&mut self, frame: &mut CameraFrame) -> Result<bool, SourceError> {
        if self.next >= self.frames.len() {
            if !self.looping || self.frames.is_empty() {
                return Ok(false);
            }
            self.next = 0;
        }
        copy_frame(frame, &self.frames[self.next]);
        self.next += 1;
        frame.seq = self.seq;
        self.seq += 1;
        frame.capture_time_ns = unix_now_ns();
        Ok(true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn memory_source_plays_once_or_loops_with_rising_seq() {
        let f = CameraFrame::default();
        let mut once = MemorySource::new(vec![f.clone(), f.clone()], None, 10.0, false);
        let mut out = CameraFrame::default();
        assert!(once.next_frame(&mut out).unwrap());
        assert!(once.next_frame(&mut out).unwrap());
        assert_eq!(out.seq, 1);
        assert!(!once.next_frame(&mut out).unwrap());
        let mut looped = MemorySource::new(vec![f], None, 10.0, true);
        for i in 0..5 {
            assert!(looped.next_frame(&mut out).unwrap());
            assert_eq!(out.seq, i);
        }
        assert_eq!(looped.interval(), Some(Duration::from_millis(100)));
    }
}
