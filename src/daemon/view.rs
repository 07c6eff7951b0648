//! A camera's viewer feed: the inference thread hands each processed frame's detections (and,
//! at most `images.rate_hz` times a second, a copy of its colour image) to a latest-wins slot;
//! a named `view ROBOT/CAMERA` thread takes them, logs them on the camera's Foxglove channels
//! and JPEG-encodes the image (size-capped) for Foxglove and, when configured, for Zenoh. The
//! inference thread never waits for it: a frame the view thread has not taken yet is replaced
//! by the next one, and counted.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use super::config::ImagesConfig;
use super::pipeline::{CameraShared, WARN_EVERY};
use super::slot::LatestSlot;
use crate::detections::DetectionFrame;
use crate::frame::{CameraFrame, CameraImage};
use crate::geometry::Intrinsics;
use crate::image::RgbImage;
use crate::transport::ImagePublisher;
use crate::viz::{jpeg, CameraChannels};

/// One processed frame for the viewers.
#[derive(Debug, Default)]
struct ViewItem {
    detections: DetectionFrame,
    /// The colour image, when one was due (its buffer is reused).
    rgb: RgbImage,
    has_image: bool,
    intrinsics: Option<Intrinsics>,
}

/// The inference thread's end of the feed.
pub struct ViewFeed {
    slot: Arc<LatestSlot<ViewItem>>,
    recycle: Arc<LatestSlot<ViewItem>>,
    image_every: Option<Duration>,
    next_image: Instant,
    /// Frames replaced before the view thread took them.
    pub replaced: Arc<AtomicU64>,
}

impl ViewFeed {
    /// Hands over `detections` of `frame` (never blocks; allocation-free once warm).
    pub fn offer(&mut self, frame: &CameraFrame, detections: &DetectionFrame) {
        let mut item = self.recycle.try_take().unwrap_or_default();
        item.detections.clone_from(detections);
        item.intrinsics = frame.intrinsics;
        let now = Instant::now();
        item.has_image = false;
        if let Some(every) = self.image_every {
            if now >= self.next_image && !frame.rgb.rgb.is_empty() {
                item.rgb.width = frame.rgb.width;
                item.rgb.height = frame.rgb.height;
                item.rgb.rgb.clear();
                item.rgb.rgb.extend_from_slice(&frame.rgb.rgb);
                item.has_image = true;
                self.next_image = now + every;
            }
        }
        if let Some(old) = self.slot.put(item) {
            self.replaced.fetch_add(1, Ordering::Relaxed);
            tracing::trace!(seq = old.detections.seq, "view frame replaced");
            if old.has_image {
                // The replaced frame's image was never shown: the next frame brings one.
                self.next_image = now;
            }
            self.recycle.put(old);
        }
    }

    /// Ends the feed: the view thread finishes what it holds and stops.
    pub fn close(&self) {
        self.slot.close();
    }
}

/// Where the view thread sends a camera's frames.
pub struct ViewOutputs {
    /// The camera's channels on the live Foxglove server.
    pub foxglove: Option<CameraChannels>,
    /// The camera's Zenoh image publisher.
    pub images: Option<ImagePublisher>,
}

/// The view thread's handle; it gives its image publisher back when it ends.
pub struct ViewThread {
    pub feed: ViewFeed,
    pub thread: JoinHandle<Option<ImagePublisher>>,
}

/// Starts the view thread of a camera.
pub fn start(
    shared: Arc<CameraShared>,
    config: &ImagesConfig,
    outputs: ViewOutputs,
    stop: Arc<AtomicBool>,
) -> std::io::Result<ViewThread> {
    let slot = Arc::new(LatestSlot::new());
    let recycle = Arc::new(LatestSlot::new());
    let image_every = (config.rate_hz > 0.0).then(|| Duration::from_secs_f64(1.0 / config.rate_hz));
    let feed = ViewFeed {
        slot: Arc::clone(&slot),
        recycle: Arc::clone(&recycle),
        image_every,
        next_image: Instant::now(),
        replaced: Arc::new(AtomicU64::new(0)),
    };
    let (quality, max_bytes) = (config.jpeg_quality, config.max_bytes);
    let thread = std::thread::Builder::new()
        .name(format!("view {}", shared.id))
        .spawn(move || view_loop(&shared, outputs, &slot, &recycle, quality, max_bytes, &stop))?;
    Ok(ViewThread { feed, thread })
}

fn view_loop(
    shared: &CameraShared,
    mut out: ViewOutputs,
    slot: &LatestSlot<ViewItem>,
    recycle: &LatestSlot<ViewItem>,
    quality: u8,
    max_bytes: usize,
    stop: &AtomicBool,
) -> Option<ImagePublisher> {
    let mut jpeg_buf = Vec::new();
    let mut wire_buf = Vec::new();
    let mut warned: Option<Instant> = None;
    let mut warn = |what: String| {
        let now = Instant::now();
        if warned.is_none_or(|t| now.duration_since(t) >= WARN_EVERY) {
            warned = Some(now);
            tracing::warn!(camera = %shared.id, "{what}");
        }
    };
    loop {
        let item = match slot.take_timeout(Duration::from_millis(200)) {
            Err(()) => break,
            Ok(None) => {
                if stop.load(Ordering::Relaxed) {
                    break;
                }
                continue;
            }
            Ok(Some(i)) => i,
        };
        let d = &item.detections;
        if let Some(fox) = out.foxglove.as_mut() {
            fox.log_detections(d, &shared.classes);
        }
        if item.has_image {
            match jpeg::encode_capped(&item.rgb, quality, max_bytes, &mut jpeg_buf) {
                Ok(_) => {
                    if let Some(fox) = out.foxglove.as_ref() {
                        fox.log_image(
                            d.capture_time_ns,
                            item.rgb.width,
                            item.rgb.height,
                            &jpeg_buf,
                            item.intrinsics.as_ref(),
                        );
                    }
                    if let Some(publisher) = out.images.as_ref() {
                        let img = CameraImage {
                            robot: d.robot.clone(),
                            camera: d.camera.clone(),
                            seq: d.seq,
                            capture_time_ns: d.capture_time_ns,
                            width: item.rgb.width,
                            height: item.rgb.height,
                            jpeg: std::mem::take(&mut jpeg_buf),
                            intrinsics: item.intrinsics,
                        };
                        crate::wire::encode_image(&img, &mut wire_buf);
                        jpeg_buf = img.jpeg;
                        if let Err(e) = publisher.put(wire_buf.clone()) {
                            warn(format!("publishing an image: {e}"));
                        }
                    }
                    tracing::trace!(seq = d.seq, bytes = jpeg_buf.len(), "image out");
                }
                Err(e) => warn(format!("image of frame {} not sent: {e}", d.seq)),
            }
        }
        recycle.put(item);
    }
    out.images
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::perception::tests::tiny_frame;
    use crate::transport::CameraId;
    use std::sync::Mutex;

    fn shared() -> Arc<CameraShared> {
        Arc::new(CameraShared {
            id: CameraId::new("r", "c").unwrap(),
            model: String::new(),
            source: String::new(),
            classes: vec!["pallet".into()],
            frames_in: AtomicU64::new(0),
            frames_dropped: AtomicU64::new(0),
            queries_dropped: Arc::default(),
            finished: AtomicBool::new(false),
            stats: Mutex::new(Default::default()),
            poses: None,
        })
    }

    #[test]
    fn images_are_rate_limited_and_an_unseen_one_is_replaced_by_the_next() {
        let config = ImagesConfig {
            rate_hz: 0.5,
            ..Default::default()
        };
        let slot = Arc::new(LatestSlot::new());
        let mut feed = ViewFeed {
            slot: Arc::clone(&slot),
            recycle: Arc::new(LatestSlot::new()),
            image_every: Some(Duration::from_secs_f64(1.0 / config.rate_hz)),
            next_image: Instant::now(),
            replaced: Arc::new(AtomicU64::new(0)),
        };
        let mut f = tiny_frame();
        f.rgb = RgbImage {
            width: 2,
            height: 1,
            rgb: vec![7; 6],
        };
        let d = DetectionFrame {
            seq: 1,
            ..Default::default()
        };
        feed.offer(&f, &d);
        // Not taken: the next offer replaces it (counted); its image was never shown.
        feed.offer(&f, &d);
        assert_eq!(feed.replaced.load(Ordering::Relaxed), 1);
        assert!(!slot.try_take().unwrap().has_image);
        // So the next frame carries one although 2 s have not passed, and then none is due.
        feed.offer(&f, &d);
        let item = slot.try_take().unwrap();
        assert!(item.has_image);
        assert_eq!(item.rgb.rgb, f.rgb.rgb);
        feed.offer(&f, &d);
        assert!(!slot.try_take().unwrap().has_image);
    }

    #[test]
    fn the_view_thread_stops_when_its_feed_closes() {
        let stop = Arc::new(AtomicBool::new(false));
        let v = start(
            shared(),
            &ImagesConfig::default(),
            ViewOutputs {
                foxglove: None,
                images: None,
            },
            stop,
        )
        .unwrap();
        let mut feed = v.feed;
        feed.offer(&tiny_frame(), &DetectionFrame::default());
        feed.close();
        assert!(v.thread.join().unwrap().is_none());
    }
}
