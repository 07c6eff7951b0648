//! The live ROS 2 camera source: colour, aligned depth and camera info arrive from three
//! subscriptions (declared by the daemon through `transport::ros2`) into an [`Inbox`], and
//! [`LiveSource`] pairs them by stamp into frames. Bounded throughout: the inbox holds at most
//! [`INBOX_CAPACITY`] payloads per image topic and the latest camera info; what is left behind is
//! counted ([`FrameSource::dropped`]).

use std::sync::{Arc, Condvar, Mutex, PoisonError};
use std::time::{Duration, Instant};

use super::{FrameSource, SourceError};
use crate::frame::CameraFrame;
use crate::ros2::frames::{decode_pair, InfoCache, Pairer, Stream};

/// Payloads held per image topic while waiting for their partner.
pub const INBOX_CAPACITY: usize = 4;

/// How long [`LiveSource::next_frame`] waits before it reports what it is waiting for.
pub const WAIT_REPORT: Duration = Duration::from_secs(2);

/// The three topics of a camera, for messages.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Topics {
    pub colour: String,
    pub depth: String,
    pub info: String,
}

struct State {
    pairer: Pairer,
    closed: bool,
}

/// Where the subscriptions' callbacks put payloads: never blocks beyond a short lock.
pub struct Inbox {
    state: Mutex<State>,
    ready: Condvar,
}

impl Inbox {
    /// An inbox pairing colour and depth images whose stamps differ by at most `tolerance`.
    pub fn new(tolerance: Duration) -> Arc<Self> {
        Arc::new(Self {
            state: Mutex::new(State {
                pairer: Pairer::new(
                    INBOX_CAPACITY,
                    u64::try_from(tolerance.as_nanos()).unwrap_or(u64::MAX),
                ),
                closed: false,
            }),
            ready: Condvar::new(),
        })
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// Adds one payload of `stream` (called on Zenoh's receiving task).
    pub fn push(&self, stream: Stream, payload: Vec<u8>) {
        self.lock().pairer.push(stream, payload);
        self.ready.notify_one();
    }

    /// Ends the stream: the source's next call returns `Ok(false)`.
    pub fn close(&self) {
        self.lock().closed = true;
        self.ready.notify_all();
    }
}

/// Frames from a live ROS 2 camera.
pub struct LiveSource {
    inbox: Arc<Inbox>,
    topics: Topics,
    describe: String,
    info: InfoCache,
    seq: u64,
    last_frame: Instant,
    dropped: u64,
}

impl LiveSource {
    pub fn new(inbox: Arc<Inbox>, topics: Topics, describe: String) -> Self {
        Self {
            inbox,
            topics,
            describe,
            info: InfoCache::default(),
            seq: 0,
            last_frame: Instant::now(),
            dropped: 0,
        }
    }

    fn waiting_for(&self, pairer: &Pairer) -> String {
        let mut missing = Vec::new();
        for (stream, topic) in [
            (Stream::Colour, &self.topics.colour),
            (Stream::Depth, &self.topics.depth),
            (Stream::Info, &self.topics.info),
        ] {
            if !pairer.waiting(stream) {
                missing.push(format!("{} on {topic}", stream.name()));
            }
        }
        let since = self.last_frame.elapsed().as_secs_f64();
        if missing.is_empty() {
            format!("no colour and depth images with stamps within the tolerance for {since:.1} s")
        } else {
            format!("no {} for {since:.1} s", missing.join(", no "))
        }
    }
}

impl FrameSource for LiveSource {
    fn describe(&self) -> String {
        self.describe.clone()
    }

    fn class_names(&self) -> Option<Vec<String>> {
        None
    }

    fn interval(&self) -> Option<Duration> {
        None
    }

    fn dropped(&self) -> u64 {
        self.dropped
    }

    fn next_frame(&mut self, frame: &mut CameraFrame) -> Result<bool, SourceError> {
        let deadline = Instant::now() + WAIT_REPORT;
        let mut state = self.inbox.lock();
        let (colour, depth, info) = loop {
            if state.closed {
                return Ok(false);
            }
            // Images wait (bounded) for the first camera info.
            let pair = if state.pairer.waiting(Stream::Info) {
                state.pairer.take_pair()
            } else {
                None
            };
            if let Some((c, d)) = pair {
                // Decoded here only when the camera info's bytes change.
                let info = self.info.update(state.pairer.info());
                break (c, d, info);
            }
            let now = Instant::now();
            if now >= deadline {
                self.dropped = state.pairer.dropped;
                return Err(SourceError::Waiting(self.waiting_for(&state.pairer)));
            }
            state = self
                .inbox
                .ready
                .wait_timeout(state, deadline - now)
                .unwrap_or_else(PoisonError::into_inner)
                .0;
        };
        self.dropped = state.pairer.dropped;
        drop(state);
        info.map_err(|e| SourceError::Ros2(format!("camera info on {}: {e}", self.topics.info)))?;
        decode_pair(&colour, &depth, self.info.get(), frame).map_err(|e| {
            SourceError::Ros2(format!(
                "{e} ({} + {} + {})",
                self.topics.colour, self.topics.depth, self.topics.info
            ))
        })?;
        frame.seq = self.seq;
        self.seq += 1;
        self.last_frame = Instant::now();
        Ok(true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros2::testing::{image_2x2, info_2x2};

    fn topics() -> Topics {
        Topics {
            colour: "/c".into(),
            depth: "/d".into(),
            info: "/i".into(),
        }
    }

    #[test]
    fn frames_come_from_pushed_messages_and_closing_ends_the_stream() {
        let inbox = Inbox::new(Duration::from_millis(5));
        let mut src = LiveSource::new(Arc::clone(&inbox), topics(), "test".into());
        inbox.push(Stream::Info, info_2x2());
        inbox.push(Stream::Colour, image_2x2(1_000_000, "rgb8", 3, 0));
        let feeder = {
            let inbox = Arc::clone(&inbox);
            std::thread::spawn(move || {
                std::thread::sleep(Duration::from_millis(30));
                inbox.push(Stream::Depth, image_2x2(2_000_000, "16UC1", 2, 0));
            })
        };
        let mut frame = CameraFrame::default();
        assert!(src.next_frame(&mut frame).unwrap());
        feeder.join().unwrap();
        assert_eq!((frame.seq, frame.capture_time_ns), (0, 1_000_000));
        assert_eq!((frame.rgb.width, frame.depth.height), (2, 2));
        inbox.close();
        assert!(!src.next_frame(&mut frame).unwrap());
    }

    #[test]
    fn waiting_names_the_missing_topics_and_bad_messages_are_errors() {
        let inbox = Inbox::new(Duration::from_millis(5));
        let mut src = LiveSource::new(Arc::clone(&inbox), topics(), "test".into());
        inbox.push(Stream::Colour, image_2x2(1, "rgb8", 3, 0));
        let mut frame = CameraFrame::default();
        let e = src.next_frame(&mut frame).unwrap_err();
        assert!(
            e.to_string()
                .contains("no depth image on /d, no camera info on /i"),
            "{e}"
        );
        inbox.push(Stream::Depth, image_2x2(1, "8UC1", 1, 0));
        let e = src.next_frame(&mut frame).unwrap_err();
        assert!(
            e.to_string().contains("waiting: no camera info on /i"),
            "{e}"
        );
        inbox.push(Stream::Info, info_2x2());
        inbox.push(Stream::Colour, image_2x2(2, "rgb8", 3, 0));
        inbox.push(Stream::Depth, image_2x2(2, "8UC1", 1, 0));
        let e = src.next_frame(&mut frame).unwrap_err();
        assert!(
            e.to_string().contains("encoding \"8UC1\" is not supported"),
            "{e}"
        );
    }
}
