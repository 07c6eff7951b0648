//! One camera's pipeline: a source thread feeding a latest-wins slot (capacity one, drops
//! counted) and a dedicated, named inference thread that owns the detector and does
//! detect -> HDF filter per box (per-class parameters) -> pose -> publish.
//!
//! The inference thread's buffers (2D detections, filter and pose state, the outgoing frame and
//! its encoder) live in [`FrameProcessor`] and are reused: once warm, the only allocation per
//! frame is the outgoing message handed to Zenoh.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use tokio::sync::watch;

use super::poses::RobotPoses;
use super::slot::LatestSlot;
use super::stats::{CameraStats, Status};
use crate::detections::{CoordinateFrame, DetectionFrame};
use crate::detector::{Detection2D, Detector, DetectorError};
use crate::frame::CameraFrame;
use crate::perception::{Compiled, Perception, PerceptionError};
use crate::pose::{express, FrameTransforms};
use crate::source::{unix_now_ns, FrameSource, SourceError};
use crate::tracking::{FrameTracker, LengthAxes, TrackerConfig, TrackingFrame, MAX_SOURCES};
use crate::transport::CameraId;
use crate::wire::FrameEncoder;

/// The shortest interval between two logged errors of one camera.
pub const WARN_EVERY: Duration = Duration::from_secs(5);

/// How often (in published frames) the class table is repeated for late subscribers.
pub const CLASS_TABLE_EVERY: u64 = 30;

/// What a camera's threads and its queryables share.
#[derive(Debug)]
pub struct CameraShared {
    pub id: CameraId,
    pub model: String,
    pub source: String,
    pub classes: Vec<String>,
    pub frames_in: AtomicU64,
    pub frames_dropped: AtomicU64,
    /// Queries to the camera's queryables dropped because too many were waiting.
    pub queries_dropped: Arc<AtomicU64>,
    pub finished: AtomicBool,
    pub stats: Mutex<CameraStats>,
    /// The robot's poses, when it has a pose source.
    pub poses: Option<Arc<RobotPoses>>,
}

impl CameraShared {
    pub fn stats(&self) -> MutexGuard<'_, CameraStats> {
        // Stats stay usable even if a thread panicked while holding the lock.
        self.stats.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Notes an error as the camera's last error, and logs it: at most once every
    /// [`WARN_EVERY`] (a bad live source must not write a line per frame), saying how many were
    /// not logged since.
    pub fn error(&self, message: String) {
        let now = Instant::now();
        let logged = {
            let mut s = self.stats();
            s.frame_errors += 1;
            let due = s.warned.is_none_or(|t| now.duration_since(t) >= WARN_EVERY);
            let suppressed = std::mem::take(&mut s.warnings_suppressed);
            if due {
                s.warned = Some(now);
            } else {
                s.warnings_suppressed = suppressed + 1;
            }
            s.last_error = Some(message.clone());
            due.then_some(suppressed)
        };
        if let Some(suppressed) = logged {
            tracing::warn!(camera = %self.id, suppressed, "{message}");
        }
    }

    /// Notes what a live source waits for as the camera's last error (not counted as a frame
    /// error), logged at most once every [`WARN_EVERY`].
    pub fn waiting(&self, message: String) {
        let now = Instant::now();
        let due = {
            let mut s = self.stats();
            let due = s.warned.is_none_or(|t| now.duration_since(t) >= WARN_EVERY);
            if due {
                s.warned = Some(now);
            }
            s.last_error = Some(message.clone());
            due
        };
        if due {
            tracing::warn!(camera = %self.id, "{message}");
        }
    }

    /// The status as reported on the `status` queryable.
    pub fn status(&self) -> Status {
        let s = self.stats();
        let now = Instant::now();
        Status {
            robot: self.id.robot().to_string(),
            camera: self.id.camera().to_string(),
            state: if self.finished.load(Ordering::Relaxed) {
                "finished".into()
            } else {
                "running".into()
            },
            source: self.source.clone(),
            model: self.model.clone(),
            classes: self.classes.clone(),
            frames_in: self.frames_in.load(Ordering::Relaxed),
            frames_out: s.frames_out,
            frames_dropped: self.frames_dropped.load(Ordering::Relaxed),
            queries_dropped: self.queries_dropped.load(Ordering::Relaxed),
            frame_errors: s.frame_errors,
            frames_without_floor: s.frames_without_floor,
            frames_without_pose: s.frames_without_pose,
            pose_source: self.poses.as_ref().map(|p| p.source.clone()),
            poses_received: self
                .poses
                .as_ref()
                .map_or(0, |p| p.received.load(Ordering::Relaxed)),
            poses_refused: self
                .poses
                .as_ref()
                .map_or(0, |p| p.refused.load(Ordering::Relaxed)),
            detections_out: s.detections_out,
            fps: s.fps(now),
            latency: s.latency.report(),
            uptime_s: now.duration_since(s.started).as_secs_f64(),
            last_error: s.last_error.clone(),
        }
    }
}

/// Why a frame produced no message. The detector's message is part of `Detector`'s, so it is
/// not repeated as its source.
#[derive(Debug, thiserror::Error)]
pub enum FrameError {
    #[error("detector: {0}")]
    Detector(DetectorError),
    #[error(transparent)]
    Perception(#[from] PerceptionError),
}

impl From<DetectorError> for FrameError {
    fn from(e: DetectorError) -> Self {
        FrameError::Detector(e)
    }
}

/// Stage timings of one processed frame, microseconds.
#[derive(Debug, Clone, Copy, Default)]
pub struct StageTimes {
    pub detect_us: f64,
    pub filter_us: f64,
    pub pose_us: f64,
    /// Floor removal was asked for (a listed class was boxed) but no floor plane was found:
    /// the frame was filtered without it.
    pub no_floor: bool,
    /// The camera's robot has a pose source (or the camera publishes in the map) but no fresh
    /// pose was known at the frame's capture time: tracked and published in the base frame.
    pub no_pose: bool,
}

/// The frame a camera publishes in and the ids of its frames.
#[derive(Debug, Clone, Default)]
pub struct OutputFrames {
    /// The camera's `output_frame` in the config file, when its settings name none.
    pub wanted: CoordinateFrame,
    /// The camera's optical frame id when the source names none: `<robot>/<camera>`.
    pub camera_frame_id: String,
    pub base_frame_id: String,
    pub map_frame_id: String,
}

/// A camera's tracker: its own, or its robot's, which all the robot's cameras feed (ids, states
/// and velocities are then the robot's: an object two cameras see is one track).
#[derive(Debug)]
pub enum CameraTracker {
    Own(Box<FrameTracker>),
    Robot {
        tracker: Arc<Mutex<FrameTracker>>,
        /// This camera among the robot's, `0..MAX_SOURCES`.
        source: u8,
    },
}

impl CameraTracker {
    /// A camera's own tracker with `config`.
    pub fn own(config: TrackerConfig) -> Self {
        CameraTracker::Own(Box::new(FrameTracker::new(config)))
    }

    /// One tracker for `cameras` cameras of a robot (at most [`MAX_SOURCES`]: the rest are
    /// `None`), in their order.
    pub fn robot(config: TrackerConfig, cameras: usize) -> Vec<Option<Self>> {
        let tracker = Arc::new(Mutex::new(FrameTracker::new(config)));
        (0..cameras)
            .map(|i| {
                let source = u8::try_from(i)
                    .ok()
                    .filter(|&s| usize::from(s) < MAX_SOURCES)?;
                Some(CameraTracker::Robot {
                    tracker: Arc::clone(&tracker),
                    source,
                })
            })
            .collect()
    }

    /// Tracks `out`, with its detections' length axes from `axes` (the perception core's).
    fn track(
        &mut self,
        time_ns: u64,
        frame: TrackingFrame,
        out: &mut DetectionFrame,
        axes: &mut dyn LengthAxes,
    ) {
        match self {
            CameraTracker::Own(t) => t.track_with(time_ns, &frame, out, axes),
            CameraTracker::Robot { tracker, source } => {
                let frame = TrackingFrame {
                    source: *source,
                    ..frame
                };
                // The tracks stay usable even if a thread panicked while holding the lock.
                let mut t = tracker.lock().unwrap_or_else(|p| p.into_inner());
                t.track_with(time_ns, &frame, out, axes);
            }
        }
    }
}

/// The inference thread's reusable state: the detector's output, the perception core and the
/// outgoing frame with its encoder.
#[derive(Debug, Default)]
pub struct FrameProcessor {
    detections_2d: Vec<Detection2D>,
    core: Perception,
    /// The outgoing frame in domain units (its vectors are reused).
    pub out: DetectionFrame,
    pub encoder: FrameEncoder,
    published: u64,
    /// The camera's tracker, when it tracks.
    pub tracking: Option<CameraTracker>,
    /// The frame it publishes in.
    pub frames: OutputFrames,
    /// The robot's poses, when it has a pose source.
    pub poses: Option<Arc<RobotPoses>>,
}

fn us(d: Duration) -> f64 {
    d.as_secs_f64() * 1e6
}

impl FrameProcessor {
    pub fn new(robot: &str, camera: &str) -> Self {
        Self {
            out: DetectionFrame {
                robot: robot.to_string(),
                camera: camera.to_string(),
                ..Default::default()
            },
            frames: OutputFrames {
                camera_frame_id: format!("{robot}/{camera}"),
                base_frame_id: robot.to_string(),
                map_frame_id: "map".to_string(),
                ..Default::default()
            },
            ..Default::default()
        }
    }

    /// Detects `frame` and runs the perception core on it into [`FrameProcessor::out`]
    /// (publish time not yet set), with the compiled settings `config`.
    pub fn process(
        &mut self,
        detector: &mut dyn Detector,
        frame: &CameraFrame,
        config: &Compiled,
    ) -> Result<StageTimes, FrameError> {
        let t0 = Instant::now();
        detector.detect(frame, &mut self.detections_2d)?;
        let detect_us = us(t0.elapsed());
        self.out.seq = frame.seq;
        self.out.capture_time_ns = frame.capture_time_ns;
        let report =
            self.core
                .process(frame, &self.detections_2d, config, &mut self.out.detections)?;
        // The camera's detections in the frames: tracked in the map when the robot's pose (or
        // the recording's extrinsics) is known, else in the base; published in the output frame.
        let base_from_camera = config.settings().mounting.base_from_optical();
        let map_from_base = self
            .poses
            .as_ref()
            .and_then(|p| p.at(frame.capture_time_ns))
            .map(|p| p.map_from_base());
        let transforms =
            FrameTransforms::new(base_from_camera, frame.world_from_camera, map_from_base);
        let (tracking_from_camera, in_map) = transforms.tracking();
        if let Some(t) = &mut self.tracking {
            let tf = TrackingFrame {
                from_camera: tracking_from_camera,
                in_map,
                source: 0,
                intrinsics: frame.intrinsics,
                image_px: Some([frame.depth.width, frame.depth.height]),
            };
            let mut axes = self.core.length_axes(frame, config);
            t.track(frame.capture_time_ns, tf, &mut self.out, &mut axes);
        }
        let wanted = config.settings().output_frame.unwrap_or(self.frames.wanted);
        let (out_frame, out_from_camera) = transforms.output(wanted);
        express(
            &mut self.out,
            out_frame,
            &out_from_camera,
            &tracking_from_camera,
        );
        let f = &self.frames;
        let id = match out_frame {
            CoordinateFrame::Camera if frame.frame_id.is_empty() => &f.camera_frame_id,
            CoordinateFrame::Camera => &frame.frame_id,
            CoordinateFrame::Base => &f.base_frame_id,
            CoordinateFrame::Map => &f.map_frame_id,
        };
        self.out.frame_id.clone_from(id);
        self.out.base_from_camera = Some(base_from_camera);
        self.out.map_from_base = transforms.map_from_base();
        let wants_pose = self.poses.is_some() || wanted == CoordinateFrame::Map;
        // The class table rides along on the first frame and then every CLASS_TABLE_EVERY.
        if self.published.is_multiple_of(CLASS_TABLE_EVERY) {
            self.out
                .class_names
                .clone_from_slice_or_set(config.class_names());
        } else {
            self.out.class_names.clear();
        }
        Ok(StageTimes {
            detect_us,
            filter_us: report.filter_us,
            pose_us: report.pose_us,
            no_floor: report.no_floor,
            no_pose: wants_pose && !in_map,
        })
    }

    /// Stamps the publish time and encodes the frame; the bytes are valid until the next call.
    pub fn encode(&mut self) -> &[u8] {
        self.out.publish_time_ns = unix_now_ns();
        self.published += 1;
        self.encoder.encode(&self.out)
    }
}

/// `Vec<String>` helper: make it equal to `names`, reusing its strings.
trait SetFrom {
    fn clone_from_slice_or_set(&mut self, names: &[String]);
}

impl SetFrom for Vec<String> {
    fn clone_from_slice_or_set(&mut self, names: &[String]) {
        self.truncate(names.len());
        for (i, n) in names.iter().enumerate() {
            match self.get_mut(i) {
                Some(s) => s.clone_from(n),
                None => self.push(n.clone()),
            }
        }
    }
}

/// One processed frame as the sink gets it.
pub struct Outgoing<'a> {
    /// The frame in domain units.
    pub frame: &'a DetectionFrame,
    /// The same, encoded as the protobuf `DetectionFrame`.
    pub encoded: &'a [u8],
    /// The camera's optical frame id when the source names it (ROS 2), else empty.
    pub frame_id: &'a str,
}

/// Where the inference thread sends each frame: the camera's Zenoh publisher (and its ROS 2
/// publisher) in the daemon, anything else in tests (the frame loop needs no network).
pub trait FrameSink: Send {
    /// Sends one frame.
    fn send(&mut self, out: &Outgoing<'_>) -> Result<(), SinkError>;
}

/// A frame the sink could not send, and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct SinkError(pub String);

/// The running threads of one camera; the inference thread gives its sink back when it ends.
pub struct CameraThreads<S> {
    pub source: JoinHandle<()>,
    pub inference: JoinHandle<S>,
}

/// Everything a camera's threads need.
pub struct PipelineParts<S> {
    pub shared: Arc<CameraShared>,
    pub source: Box<dyn FrameSource>,
    pub detector: Box<dyn Detector>,
    /// The compiled settings; a remote change sends new ones.
    pub settings: watch::Receiver<Arc<Compiled>>,
    pub sink: S,
    /// The camera's tracker (its own or its robot's); `None`: no tracking.
    pub tracking: Option<CameraTracker>,
    /// The frame the camera publishes in, and its ids.
    pub frames: OutputFrames,
    /// The viewers' feed (Foxglove, images), when the daemon has viewers.
    pub view: Option<super::view::ViewFeed>,
    pub stop: Arc<AtomicBool>,
    /// Told the camera's index when its inference thread ends.
    pub done: tokio::sync::mpsc::UnboundedSender<usize>,
    pub index: usize,
}

/// Starts the source and inference threads of one camera.
pub fn start<S: FrameSink + 'static>(parts: PipelineParts<S>) -> std::io::Result<CameraThreads<S>> {
    let PipelineParts {
        shared,
        source,
        detector,
        settings,
        mut sink,
        tracking,
        frames,
        view,
        stop,
        done,
        index,
    } = parts;
    let slot: Arc<LatestSlot<CameraFrame>> = Arc::new(LatestSlot::new());
    let recycle: Arc<LatestSlot<CameraFrame>> = Arc::new(LatestSlot::new());
    let name = shared.id.to_string();

    let inference = {
        let (slot, recycle, shared) =
            (Arc::clone(&slot), Arc::clone(&recycle), Arc::clone(&shared));
        std::thread::Builder::new()
            .name(format!("infer {name}"))
            .spawn(move || {
                let mut processor = FrameProcessor::new(shared.id.robot(), shared.id.camera());
                processor.tracking = tracking;
                processor.frames = frames;
                processor.poses = shared.poses.clone();
                let p = inference_loop(
                    shared, detector, settings, &mut sink, processor, view, &slot, &recycle,
                );
                let _ = done.send(index);
                drop(p);
                sink
            })?
    };
    let source = {
        let shared = Arc::clone(&shared);
        std::thread::Builder::new()
            .name(format!("source {name}"))
            .spawn(move || source_loop(shared, source, &stop, &slot, &recycle))?
    };
    Ok(CameraThreads { source, inference })
}

/// Sleeps until `until`, in short steps so that a stop request is seen quickly. False if
/// stopped.
fn sleep_until(until: Instant, stop: &AtomicBool) -> bool {
    loop {
        if stop.load(Ordering::Relaxed) {
            return false;
        }
        let now = Instant::now();
        if now >= until {
            return true;
        }
        std::thread::sleep((until - now).min(Duration::from_millis(20)));
    }
}

fn source_loop(
    shared: Arc<CameraShared>,
    mut source: Box<dyn FrameSource>,
    stop: &AtomicBool,
    slot: &LatestSlot<CameraFrame>,
    recycle: &LatestSlot<CameraFrame>,
) {
    let interval = source.interval();
    let mut due = Instant::now();
    let mut consecutive_errors = 0u32;
    let mut source_dropped = 0u64;
    loop {
        if let Some(iv) = interval {
            if !sleep_until(due, stop) {
                break;
            }
            due += iv;
            // Never burst to catch up after a stall: pace from now.
            let now = Instant::now();
            if due + iv < now {
                due = now;
            }
        } else if stop.load(Ordering::Relaxed) {
            break;
        }
        let mut frame = recycle.try_take().unwrap_or_default();
        let result = source.next_frame(&mut frame);
        // What the source itself left behind (a live source's unpaired messages) counts as
        // dropped frames too.
        let now_dropped = source.dropped();
        if now_dropped > source_dropped {
            shared
                .frames_dropped
                .fetch_add(now_dropped - source_dropped, Ordering::Relaxed);
            source_dropped = now_dropped;
        }
        match result {
            Ok(true) => {
                consecutive_errors = 0;
                shared.frames_in.fetch_add(1, Ordering::Relaxed);
                tracing::trace!(seq = frame.seq, "frame in");
                if let Some(old) = slot.put(frame) {
                    shared.frames_dropped.fetch_add(1, Ordering::Relaxed);
                    recycle.put(old);
                }
            }
            Ok(false) => {
                tracing::info!(camera = %shared.id, "source ended");
                break;
            }
            Err(SourceError::Waiting(what)) => {
                // Not a frame error: the camera has not sent (or stopped sending) frames.
                shared.waiting(format!("source waiting: {what}"));
                recycle.put(frame);
            }
            Err(e) => {
                consecutive_errors += 1;
                shared.error(format!("source: {e}"));
                if interval.is_none() {
                    // A live source failing: back off a little, growing to 1 s.
                    let backoff = Duration::from_millis(10 << consecutive_errors.min(6));
                    if !sleep_until(Instant::now() + backoff, stop) {
                        break;
                    }
                }
            }
        }
    }
    slot.close();
}

// The loop's eight inputs are the camera's parts; a struct for them would be built once and
// destructured at once.
#[allow(clippy::too_many_arguments)]
fn inference_loop(
    shared: Arc<CameraShared>,
    mut detector: Box<dyn Detector>,
    mut settings_rx: watch::Receiver<Arc<Compiled>>,
    sink: &mut dyn FrameSink,
    mut processor: FrameProcessor,
    mut view: Option<super::view::ViewFeed>,
    slot: &LatestSlot<CameraFrame>,
    recycle: &LatestSlot<CameraFrame>,
) -> FrameProcessor {
    let mut settings = Arc::clone(&settings_rx.borrow_and_update());
    loop {
        let frame = match slot.take_timeout(Duration::from_millis(200)) {
            Err(()) => break,
            Ok(None) => continue,
            Ok(Some(f)) => f,
        };
        // A remote change applies from the next frame on.
        if settings_rx.has_changed().unwrap_or(false) {
            settings = Arc::clone(&settings_rx.borrow_and_update());
        }
        match processor.process(detector.as_mut(), &frame, &settings) {
            Ok(times) => {
                let t_pub = Instant::now();
                processor.encode();
                let result = sink.send(&Outgoing {
                    frame: &processor.out,
                    encoded: processor.encoder.last(),
                    frame_id: &frame.frame_id,
                });
                let publish_us = us(t_pub.elapsed());
                let total_us = processor
                    .out
                    .publish_time_ns
                    .saturating_sub(frame.capture_time_ns) as f64
                    / 1e3;
                let skipped = processor
                    .encoder
                    .last_skipped
                    .first()
                    .map(|e| e.to_string());
                let n = processor
                    .out
                    .detections
                    .len()
                    .saturating_sub(processor.encoder.last_skipped.len());
                tracing::trace!(seq = frame.seq, detections = n, "frame out");
                let mut s = shared.stats();
                s.frames_without_floor += u64::from(times.no_floor);
                if times.no_pose {
                    s.frames_without_pose += 1;
                    let now = Instant::now();
                    if s.pose_warned
                        .is_none_or(|t| now.duration_since(t) >= WARN_EVERY)
                    {
                        s.pose_warned = Some(now);
                        tracing::warn!(
                            camera = %shared.id,
                            frames_without_pose = s.frames_without_pose,
                            "no fresh robot pose at frame {}: tracked and published in the base frame",
                            frame.seq
                        );
                    }
                }
                match result {
                    Ok(()) => {
                        s.published(Instant::now(), n);
                        let l = &mut s.latency;
                        l.detect.record(times.detect_us);
                        l.filter.record(times.filter_us);
                        l.pose.record(times.pose_us);
                        l.publish.record(publish_us);
                        l.total.record(total_us);
                    }
                    Err(e) => {
                        s.frame_errors += 1;
                        s.last_error = Some(format!("publish: {e}"));
                    }
                }
                if let Some(e) = skipped {
                    s.last_error = Some(format!("detection left out of frame {}: {e}", frame.seq));
                }
                drop(s);
                if let Some(v) = view.as_mut() {
                    v.offer(&frame, &processor.out);
                }
            }
            Err(e) => shared.error(format!("frame {}: {e}", frame.seq)),
        }
        recycle.put(frame);
    }
    shared.finished.store(true, Ordering::Relaxed);
    if let Some(v) = &view {
        v.close();
    }
    processor
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::detector::ground_truth::GroundTruthDetector;
    use crate::perception::tests::tiny_frame;
    use crate::perception::Settings;

    fn compiled(s: Settings) -> Compiled {
        Compiled::new(s, GroundTruthDetector::loco().class_names()).unwrap()
    }

    #[test]
    fn a_frame_becomes_filtered_3d_boxes() {
        let mut det = GroundTruthDetector::loco();
        let mut p = FrameProcessor::new("r", "c");
        let s = compiled(Settings {
            pose: crate::geometry::PoseMode::Paper,
            default: crate::hdf::HdfParams {
                resolution: 10.0,
                ..Default::default()
            },
            ..Default::default()
        });
        p.process(&mut det, &tiny_frame(), &s).unwrap();
        assert_eq!(p.out.detections.len(), 1);
        let d = &p.out.detections[0];
        assert_eq!(d.class_id, 1);
        // Only the 100 pallet pixels at 2 m survive the filter.
        assert_eq!(d.pose.points, 100);
        assert!((d.pose.center_m[2] - 2.0).abs() < 1e-9);
        assert_eq!(p.out.class_names.len(), 5);
        let bytes = p.encode().to_vec();
        let back = crate::wire::decode_frame(&bytes).unwrap();
        assert_eq!(back.detections.len(), 1);
        // The second frame does not repeat the class table.
        p.process(&mut det, &tiny_frame(), &s).unwrap();
        assert!(p.out.class_names.is_empty());
    }

    #[test]
    fn a_frame_without_intrinsics_is_an_error_naming_it() {
        let mut det = GroundTruthDetector::loco();
        let mut p = FrameProcessor::new("r", "c");
        let mut f = tiny_frame();
        f.seq = 7;
        f.intrinsics = None;
        let e = p
            .process(&mut det, &f, &compiled(Settings::default()))
            .unwrap_err();
        assert!(matches!(
            e,
            FrameError::Perception(PerceptionError::NoIntrinsics { seq: 7 })
        ));
        assert!(p.out.detections.is_empty());
    }

    #[test]
    fn a_detector_errors_reason_is_printed_once() {
        let e = FrameError::from(DetectorError::UnknownClass("crate".into()));
        let chain = format!("{:#}", anyhow::Error::new(e));
        assert_eq!(chain.matches("unknown class").count(), 1, "{chain}");
        assert!(chain.starts_with("detector: "), "{chain}");
    }

    /// A sink that keeps what it is sent: the frame loop runs without a network.
    struct Collect(Arc<Mutex<Vec<Vec<u8>>>>);

    impl FrameSink for Collect {
        fn send(&mut self, out: &Outgoing<'_>) -> Result<(), SinkError> {
            self.0
                .lock()
                .map_err(|e| SinkError(e.to_string()))?
                .push(out.encoded.to_vec());
            Ok(())
        }
    }

    #[test]
    fn the_frame_loop_publishes_through_its_sink() {
        let sent = Arc::new(Mutex::new(Vec::new()));
        let frames: Vec<CameraFrame> = (0..3).map(|_| tiny_frame()).collect();
        let source = crate::source::MemorySource::new(frames, None, 200.0, false);
        let shared = Arc::new(CameraShared {
            id: CameraId::new("r", "c").unwrap(),
            model: "ground_truth".into(),
            source: "memory".into(),
            classes: GroundTruthDetector::loco().class_names().to_vec(),
            frames_in: AtomicU64::new(0),
            frames_dropped: AtomicU64::new(0),
            queries_dropped: Arc::default(),
            finished: AtomicBool::new(false),
            stats: Mutex::new(CameraStats::default()),
            poses: None,
        });
        let (_tx, rx) = watch::channel(Arc::new(compiled(Settings::default())));
        let (done, mut done_rx) = tokio::sync::mpsc::unbounded_channel();
        let threads = start(PipelineParts {
            shared: Arc::clone(&shared),
            source: Box::new(source),
            detector: Box::new(GroundTruthDetector::loco()),
            settings: rx,
            sink: Collect(Arc::clone(&sent)),
            tracking: Some(CameraTracker::own(Default::default())),
            frames: OutputFrames::default(),
            view: None,
            stop: Arc::new(AtomicBool::new(false)),
            done,
            index: 0,
        })
        .unwrap();
        threads.source.join().unwrap();
        threads.inference.join().unwrap();
        assert_eq!(done_rx.try_recv().ok(), Some(0));
        let sent = sent.lock().unwrap();
        let total = shared.frames_dropped.load(Ordering::Relaxed) as usize + sent.len();
        assert_eq!(total, 3);
        for bytes in sent.iter() {
            let f = crate::wire::decode_frame(bytes).unwrap();
            assert_eq!(f.detections.len(), 1);
            assert_eq!((f.robot.as_str(), f.camera.as_str()), ("r", "c"));
        }
        assert_eq!(shared.stats().frames_out as usize, sent.len());
    }

    #[test]
    fn repeated_errors_are_logged_once_per_interval_and_all_counted() {
        let shared = CameraShared {
            id: CameraId::new("r", "c").unwrap(),
            model: String::new(),
            source: String::new(),
            classes: Vec::new(),
            frames_in: AtomicU64::new(0),
            frames_dropped: AtomicU64::new(0),
            queries_dropped: Arc::default(),
            finished: AtomicBool::new(false),
            stats: Mutex::new(CameraStats::default()),
            poses: None,
        };
        for i in 0..50 {
            shared.error(format!("frame {i}: bad"));
        }
        let s = shared.stats();
        assert_eq!(s.frame_errors, 50);
        // The first was logged, the 49 after it within the interval were not.
        assert_eq!(s.warnings_suppressed, 49);
        assert_eq!(s.last_error.as_deref(), Some("frame 49: bad"));
    }
}
