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
use zenoh::Wait;

use super::config::{FloorMode, FloorSettings, Settings};
use super::slot::LatestSlot;
use super::stats::{CameraStats, Status};
use crate::detections::{Detection3D, DetectionFrame};
use crate::detector::{Detection2D, Detector, DetectorError};
use crate::frame::CameraFrame;
use crate::geometry::floor::{write_floor_mask, FloorFitter, FloorPlane, RansacParams};
use crate::geometry::stack::HeightWindow;
use crate::geometry::{Intrinsics, PoseEstimator};
use crate::hdf::{HdfFilter, Roi};
use crate::source::{unix_now_ns, FrameSource};
use crate::wire::FrameEncoder;

/// How often (in published frames) the class table is repeated for late subscribers.
pub const CLASS_TABLE_EVERY: u64 = 30;

/// What a camera's threads and its queryables share.
#[derive(Debug)]
pub struct CameraShared {
    pub robot: String,
    pub camera: String,
    pub model: String,
    pub source: String,
    pub classes: Vec<String>,
    pub frames_in: AtomicU64,
    pub frames_dropped: AtomicU64,
    pub finished: AtomicBool,
    pub stats: Mutex<CameraStats>,
}

impl CameraShared {
    pub fn stats(&self) -> MutexGuard<'_, CameraStats> {
        // Stats stay usable even if a thread panicked while holding the lock.
        self.stats.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Notes an error as the camera's last error.
    pub fn error(&self, message: String) {
        tracing::warn!(robot = %self.robot, camera = %self.camera, "{message}");
        let mut s = self.stats();
        s.frame_errors += 1;
        s.last_error = Some(message);
    }

    /// The status as reported on the `status` queryable.
    pub fn status(&self) -> Status {
        let s = self.stats();
        let now = Instant::now();
        Status {
            robot: self.robot.clone(),
            camera: self.camera.clone(),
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
            frame_errors: s.frame_errors,
            frames_without_floor: s.frames_without_floor,
            detections_out: s.detections_out,
            fps: s.fps(now),
            latency: s.latency.report(),
            uptime_s: now.duration_since(s.started).as_secs_f64(),
            last_error: s.last_error.clone(),
        }
    }
}

/// Why a frame produced no message.
#[derive(Debug, thiserror::Error)]
pub enum FrameError {
    #[error("detector: {0}")]
    Detector(#[from] DetectorError),
    #[error("frame {0} has no camera intrinsics: cannot place boxes in 3D")]
    NoIntrinsics(u64),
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
}

/// The inference thread's reusable state: everything between a frame and its message.
#[derive(Debug, Default)]
pub struct FrameProcessor {
    detections_2d: Vec<Detection2D>,
    filter: HdfFilter,
    pose: PoseEstimator,
    /// The outgoing frame in domain units (its vectors are reused).
    pub out: DetectionFrame,
    pub encoder: FrameEncoder,
    published: u64,
    floor: FloorMask,
    window: HeightWindow,
}

/// Floor removal's per-frame state: the RANSAC fitter and the frame's floor mask, computed on
/// first use in a frame (only frames with a box of a listed class pay for it).
#[derive(Debug, Default)]
struct FloorMask {
    fitter: FloorFitter,
    mask: Vec<u8>,
    /// `Some(found)` once computed for the current frame.
    state: Option<bool>,
}

impl FloorMask {
    /// The floor mask of `frame` (image-sized, non-zero = floor); `None` when no plane.
    fn get(
        &mut self,
        frame: &CameraFrame,
        intrinsics: &Intrinsics,
        s: &FloorSettings,
    ) -> Option<&[u8]> {
        if self.state.is_none() {
            let plane = match s.mode {
                FloorMode::Off => None,
                FloorMode::Mounting => {
                    FloorPlane::from_height_pitch(s.height_m, s.pitch_deg.to_radians()).ok()
                }
                FloorMode::Ransac => {
                    self.fitter
                        .fit(&frame.depth, intrinsics, &RansacParams::default())
                }
            };
            let found = plane.map(|p| {
                write_floor_mask(&frame.depth, intrinsics, &p, s.margin_m, &mut self.mask)
            });
            tracing::trace!(seq = frame.seq, floor_px = ?found, "floor");
            self.state = Some(found.is_some());
        }
        (self.state == Some(true)).then_some(&self.mask[..])
    }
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
            ..Default::default()
        }
    }

    /// Detects, filters and poses `frame` into [`FrameProcessor::out`] (publish time not yet
    /// set), with settings `s`.
    pub fn process(
        &mut self,
        detector: &mut dyn Detector,
        frame: &CameraFrame,
        s: &Settings,
    ) -> Result<StageTimes, FrameError> {
        let mut times = StageTimes::default();
        let intrinsics = frame
            .intrinsics
            .ok_or(FrameError::NoIntrinsics(frame.seq))?;
        let t0 = Instant::now();
        detector.detect(frame, &mut self.detections_2d)?;
        times.detect_us = us(t0.elapsed());

        self.out.seq = frame.seq;
        self.out.capture_time_ns = frame.capture_time_ns;
        self.out.detections.clear();
        self.floor.state = None;
        let names = detector.class_names();
        for d in &self.detections_2d {
            if d.score < s.min_score {
                continue;
            }
            let class = names
                .get(d.class_id as usize)
                .map(String::as_str)
                .unwrap_or("");
            let params = s.params_for(class);
            let t1 = Instant::now();
            let roi = match &d.mask {
                Some(m) => Roi::masked(d.bbox, &m.data),
                None => Roi::boxed(d.bbox),
            };
            let floor = if s.floor.applies_to(class) {
                let mask = self.floor.get(frame, &intrinsics, &s.floor);
                times.no_floor |= mask.is_none();
                mask
            } else {
                None
            };
            let roi = match floor {
                Some(mask) => roi.excluding(mask),
                None => roi,
            };
            let decision = self.filter.run(&frame.depth, &roi, params);
            let roi = match s.height_windows.get(class).and_then(|&h| {
                self.window
                    .narrow(&frame.depth, &roi, &decision, &intrinsics, h)
            }) {
                Some(_) => Roi::masked(roi.bbox, self.window.mask()),
                None => roi,
            };
            let t2 = Instant::now();
            let pose = self
                .pose
                .estimate(&frame.depth, &roi, &decision, &intrinsics, s.pose);
            times.filter_us += us(t2 - t1);
            times.pose_us += us(t2.elapsed());
            if let Some(pose) = pose.filter(|p| p.points >= s.min_points.max(1)) {
                self.out.detections.push(Detection3D {
                    class_id: d.class_id,
                    score: d.score,
                    bbox: d.bbox,
                    pose,
                });
            }
        }
        // The class table rides along on the first frame and then every CLASS_TABLE_EVERY.
        if self.published.is_multiple_of(CLASS_TABLE_EVERY) {
            self.out.class_names.clone_from_slice_or_set(names);
        } else {
            self.out.class_names.clear();
        }
        Ok(times)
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

/// The running threads of one camera.
pub struct CameraThreads {
    pub source: JoinHandle<()>,
    pub inference: JoinHandle<zenoh::pubsub::Publisher<'static>>,
}

/// Everything a camera's threads need.
pub struct PipelineParts {
    pub shared: Arc<CameraShared>,
    pub source: Box<dyn FrameSource>,
    pub detector: Box<dyn Detector>,
    pub settings: watch::Receiver<Arc<Settings>>,
    pub publisher: zenoh::pubsub::Publisher<'static>,
    pub stop: Arc<AtomicBool>,
    /// Told the camera's index when its inference thread ends.
    pub done: tokio::sync::mpsc::UnboundedSender<usize>,
    pub index: usize,
}

/// Starts the source and inference threads of one camera.
pub fn start(parts: PipelineParts) -> std::io::Result<CameraThreads> {
    let PipelineParts {
        shared,
        source,
        detector,
        settings,
        publisher,
        stop,
        done,
        index,
    } = parts;
    let slot: Arc<LatestSlot<CameraFrame>> = Arc::new(LatestSlot::new());
    let recycle: Arc<LatestSlot<CameraFrame>> = Arc::new(LatestSlot::new());
    let name = format!("{}/{}", shared.robot, shared.camera);

    let inference = {
        let (slot, recycle, shared) =
            (Arc::clone(&slot), Arc::clone(&recycle), Arc::clone(&shared));
        std::thread::Builder::new()
            .name(format!("infer {name}"))
            .spawn(move || {
                let p = inference_loop(shared, detector, settings, &publisher, &slot, &recycle);
                let _ = done.send(index);
                drop(p);
                publisher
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
        match source.next_frame(&mut frame) {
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
                tracing::info!(robot = %shared.robot, camera = %shared.camera, "source ended");
                break;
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

fn inference_loop(
    shared: Arc<CameraShared>,
    mut detector: Box<dyn Detector>,
    mut settings_rx: watch::Receiver<Arc<Settings>>,
    publisher: &zenoh::pubsub::Publisher<'static>,
    slot: &LatestSlot<CameraFrame>,
    recycle: &LatestSlot<CameraFrame>,
) -> FrameProcessor {
    let mut processor = FrameProcessor::new(&shared.robot, &shared.camera);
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
                let bytes = processor.encode();
                let result = publisher.put(bytes.to_vec()).wait();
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
            }
            Err(e) => shared.error(format!("frame {}: {e}", frame.seq)),
        }
        recycle.put(frame);
    }
    shared.finished.store(true, Ordering::Relaxed);
    processor
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::detector::ground_truth::GroundTruthDetector;
    use crate::frame::GroundTruthBox;
    use crate::geometry::Intrinsics;
    use crate::image::{DepthImage, PixelBox};

    /// A 40x30 frame: background at 4 m, a 10x10 "pallet" at 2 m at columns 10..=19, rows
    /// 10..=19, its ground-truth box two pixels wider on each side.
    pub(crate) fn tiny_frame() -> CameraFrame {
        let (w, h) = (40, 30);
        let mut depth = DepthImage::new(w, h);
        for v in 0..h {
            for u in 0..w {
                let inside = (10..20).contains(&u) && (10..20).contains(&v);
                depth.depth_m[v * w + u] = if inside { 2.0 } else { 4.0 };
            }
        }
        CameraFrame {
            seq: 0,
            capture_time_ns: 1,
            rgb: Default::default(),
            depth,
            intrinsics: Some(Intrinsics {
                fx: 50.0,
                fy: 50.0,
                cx: 20.0,
                cy: 15.0,
            }),
            ground_truth: Some(vec![GroundTruthBox {
                gt_idx: 0,
                class_name: "pallet".into(),
                bbox: PixelBox {
                    x1: 8,
                    y1: 8,
                    x2: 21,
                    y2: 21,
                },
            }]),
        }
    }

    #[test]
    fn a_frame_becomes_filtered_3d_boxes() {
        let mut det = GroundTruthDetector::loco();
        let mut p = FrameProcessor::new("r", "c");
        let s = Settings {
            default: crate::hdf::HdfParams {
                resolution: 10.0,
                ..Default::default()
            },
            ..Default::default()
        };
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

    /// A 40x30 frame from a level camera 1 m above the floor (f = 20 px): a wall at 8 m, a
    /// "forklift" face at 3 m on columns 10..=29 down to the floor (rows 0..=21), the floor in
    /// front of it, and a box around both.
    fn frame_with_floor() -> CameraFrame {
        let (w, h) = (40, 30);
        let k = Intrinsics {
            fx: 20.0,
            fy: 20.0,
            cx: 20.0,
            cy: 15.0,
        };
        let mut depth = DepthImage::new(w, h);
        for v in 0..h {
            for u in 0..w {
                // The floor (Y = 1 m) seen at row v lies at Z = fy * 1 m / (v - cy).
                let floor = (v as f64 > k.cy).then(|| k.fy / (v as f64 - k.cy));
                let object = (10..30).contains(&u).then_some(3.0);
                let z = [floor, object, Some(8.0)]
                    .into_iter()
                    .flatten()
                    .fold(f64::INFINITY, f64::min);
                depth.depth_m[v * w + u] = z;
            }
        }
        CameraFrame {
            intrinsics: Some(k),
            depth,
            ground_truth: Some(vec![GroundTruthBox {
                gt_idx: 0,
                class_name: "forklift".into(),
                bbox: PixelBox {
                    x1: 10,
                    y1: 5,
                    x2: 29,
                    y2: 29,
                },
            }]),
            ..tiny_frame()
        }
    }

    #[test]
    fn floor_removal_keeps_the_object_not_the_floor() {
        let mut det = GroundTruthDetector::loco();
        let mut p = FrameProcessor::new("r", "c");
        let frame = frame_with_floor();
        // Paper mode: the object is the farthest bin, so ignore_bg keeps the floor.
        p.process(&mut det, &frame, &Settings::default()).unwrap();
        let paper = p.out.detections[0].pose;
        assert!(paper.center_m[2] < 2.9, "{paper:?}");
        let on = |classes: &[&str]| Settings {
            floor: FloorSettings {
                mode: FloorMode::Mounting,
                height_m: 1.0,
                pitch_deg: 0.0,
                margin_m: 0.03,
                classes: classes.iter().map(|c| c.to_string()).collect(),
            },
            ..Settings::default()
        };
        p.process(&mut det, &frame, &on(&["forklift"])).unwrap();
        let pose = p.out.detections[0].pose;
        // Rows 5..=21 of the face, 20 columns: the floor rows are left out.
        assert_eq!(pose.points, 17 * 20, "{pose:?}");
        assert!((pose.center_m[2] - 3.0).abs() < 1e-9);
        // Not for a class that is not listed.
        let times = p.process(&mut det, &frame, &on(&["pallet_truck"])).unwrap();
        assert_eq!(p.out.detections[0].pose, paper);
        assert!(!times.no_floor);
        // RANSAC finds no floor in a frame without one: filtered without it, and said so.
        let mut flat = tiny_frame();
        flat.ground_truth.as_mut().unwrap()[0].class_name = "forklift".into();
        let ransac = Settings {
            floor: FloorSettings {
                mode: FloorMode::Ransac,
                ..on(&["forklift"]).floor
            },
            ..Settings::default()
        };
        let times = p.process(&mut det, &flat, &ransac).unwrap();
        assert!(times.no_floor);
        assert_eq!(p.out.detections.len(), 1);
    }

    #[test]
    fn a_height_window_keeps_one_pallet_of_a_stack() {
        // Three pallets at 2 m; the box is drawn around the middle one (rows 48..=55).
        let (depth, k, bbox) = crate::geometry::stack::tests::stacked_pallets();
        let frame = CameraFrame {
            depth,
            intrinsics: Some(k),
            ground_truth: Some(vec![GroundTruthBox {
                gt_idx: 0,
                class_name: "pallet".into(),
                bbox,
            }]),
            ..tiny_frame()
        };
        let mut det = GroundTruthDetector::loco();
        let mut p = FrameProcessor::new("r", "c");
        p.process(&mut det, &frame, &Settings::default()).unwrap();
        assert_eq!(p.out.detections[0].pose.points, 10 * 60);
        let s = Settings {
            height_windows: [("pallet".to_string(), 0.15)].into_iter().collect(),
            ..Settings::default()
        };
        p.process(&mut det, &frame, &s).unwrap();
        let pose = p.out.detections[0].pose;
        assert_eq!(pose.points, 8 * 60);
        // The middle pallet's rows 48..=55: Y from -0.04 to 0.10 m.
        assert!((pose.center_m[1] - 0.03).abs() < 1e-9, "{pose:?}");
    }

    #[test]
    fn min_score_min_points_and_missing_intrinsics() {
        let mut det = GroundTruthDetector::loco();
        let mut p = FrameProcessor::new("r", "c");
        let s = Settings {
            min_points: 1000,
            ..Default::default()
        };
        p.process(&mut det, &tiny_frame(), &s).unwrap();
        assert!(p.out.detections.is_empty());
        let mut f = tiny_frame();
        f.intrinsics = None;
        assert!(matches!(
            p.process(&mut det, &f, &Settings::default()),
            Err(FrameError::NoIntrinsics(0))
        ));
    }
}
