//! A camera's running statistics and the status it reports: frames in / out / dropped, fps,
//! per-stage latency p50 / p99 over a bounded window, uptime, model and last error.

use std::collections::VecDeque;
use std::time::Instant;

use serde::Serialize;

/// How many recent samples each latency window keeps.
pub const WINDOW: usize = 512;

/// The most recent latency samples of one stage, in microseconds (a ring of [`WINDOW`]).
#[derive(Debug, Clone, Default)]
pub struct LatencyWindow {
    samples_us: VecDeque<f64>,
}

impl LatencyWindow {
    pub fn record(&mut self, us: f64) {
        if !us.is_finite() {
            return;
        }
        if self.samples_us.len() == WINDOW {
            self.samples_us.pop_front();
        }
        self.samples_us.push_back(us);
    }

    /// p50 and p99 (nearest rank), `None` without samples.
    pub fn percentiles(&self) -> Option<Percentiles> {
        if self.samples_us.is_empty() {
            return None;
        }
        let mut v: Vec<f64> = self.samples_us.iter().copied().collect();
        v.sort_by(f64::total_cmp);
        let rank = |p: f64| {
            let i = ((p * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1;
            v[i]
        };
        Some(Percentiles {
            p50_us: rank(0.50),
            p99_us: rank(0.99),
            samples: v.len(),
        })
    }
}

/// Latency percentiles of one stage, microseconds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Percentiles {
    pub p50_us: f64,
    pub p99_us: f64,
    pub samples: usize,
}

/// The pipeline stages timed per frame.
#[derive(Debug, Clone, Default)]
pub struct StageLatency {
    /// 2D detection.
    pub detect: LatencyWindow,
    /// The HDF filter, all boxes of a frame.
    pub filter: LatencyWindow,
    /// 3D pose, all boxes of a frame.
    pub pose: LatencyWindow,
    /// Encoding and handing the message to Zenoh.
    pub publish: LatencyWindow,
    /// From the frame entering the pipeline (capture stamp) to publication, including the wait
    /// in the slot.
    pub total: LatencyWindow,
}

/// What the inference thread records (under one short lock per frame).
#[derive(Debug)]
pub struct CameraStats {
    pub started: Instant,
    pub frames_out: u64,
    pub detections_out: u64,
    pub frame_errors: u64,
    /// Frames filtered without floor removal because no floor plane was found.
    pub frames_without_floor: u64,
    /// Frames without a fresh robot pose (tracked and published in the base frame), and when
    /// that was last logged.
    pub frames_without_pose: u64,
    pub pose_warned: Option<Instant>,
    pub latency: StageLatency,
    /// Publish instants of the most recent frames, for fps.
    recent: VecDeque<Instant>,
    pub last_error: Option<String>,
    /// When an error was last logged, and how many were not logged since.
    pub warned: Option<Instant>,
    pub warnings_suppressed: u64,
}

impl Default for CameraStats {
    fn default() -> Self {
        Self {
            started: Instant::now(),
            frames_out: 0,
            detections_out: 0,
            frame_errors: 0,
            frames_without_floor: 0,
            frames_without_pose: 0,
            pose_warned: None,
            latency: StageLatency::default(),
            recent: VecDeque::with_capacity(64),
            last_error: None,
            warned: None,
            warnings_suppressed: 0,
        }
    }
}

impl CameraStats {
    /// Notes one published frame.
    pub fn published(&mut self, at: Instant, detections: usize) {
        self.frames_out += 1;
        self.detections_out += detections as u64;
        if self.recent.len() == 64 {
            self.recent.pop_front();
        }
        self.recent.push_back(at);
    }

    /// Published frames per second over the recent frames (0 with fewer than two), and 0 when
    /// nothing was published for 5 s.
    pub fn fps(&self, now: Instant) -> f64 {
        match (self.recent.front(), self.recent.back()) {
            (Some(first), Some(last)) if self.recent.len() >= 2 => {
                if now.duration_since(*last).as_secs_f64() > 5.0 {
                    return 0.0;
                }
                let span = last.duration_since(*first).as_secs_f64();
                if span > 0.0 {
                    (self.recent.len() - 1) as f64 / span
                } else {
                    0.0
                }
            }
            _ => 0.0,
        }
    }
}

/// Latency percentiles of every stage.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LatencyReport {
    pub detect: Option<Percentiles>,
    pub filter: Option<Percentiles>,
    pub pose: Option<Percentiles>,
    pub publish: Option<Percentiles>,
    pub total: Option<Percentiles>,
}

/// The status a camera reports on its `status` queryable.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Status {
    pub robot: String,
    pub camera: String,
    /// `running`, or `finished` once a non-looping source has ended.
    pub state: String,
    pub source: String,
    pub model: String,
    pub classes: Vec<String>,
    pub frames_in: u64,
    pub frames_out: u64,
    pub frames_dropped: u64,
    /// Queries to this camera dropped because more were waiting than its queue holds.
    pub queries_dropped: u64,
    pub frame_errors: u64,
    /// Frames filtered without floor removal because no floor plane was found.
    pub frames_without_floor: u64,
    /// Frames without a fresh robot pose where one was wanted (the robot has a pose source or
    /// the camera publishes in the map): tracked and published in the base frame.
    pub frames_without_pose: u64,
    /// The robot's pose source (`zenoh <key>`, `odometry <topic>`), when it has one, and the
    /// poses it received and refused (malformed, invalid).
    pub pose_source: Option<String>,
    pub poses_received: u64,
    pub poses_refused: u64,
    pub detections_out: u64,
    pub fps: f64,
    pub latency: LatencyReport,
    pub uptime_s: f64,
    pub last_error: Option<String>,
}

impl StageLatency {
    pub fn report(&self) -> LatencyReport {
        LatencyReport {
            detect: self.detect.percentiles(),
            filter: self.filter.percentiles(),
            pose: self.pose.percentiles(),
            publish: self.publish.percentiles(),
            total: self.total.percentiles(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn percentiles_use_the_bounded_window() {
        let mut w = LatencyWindow::default();
        assert!(w.percentiles().is_none());
        for i in 1..=100 {
            w.record(f64::from(i));
        }
        w.record(f64::NAN);
        let p = w.percentiles().unwrap();
        assert_eq!((p.p50_us, p.p99_us, p.samples), (50.0, 99.0, 100));
        for _ in 0..2 * WINDOW {
            w.record(7.0);
        }
        let p = w.percentiles().unwrap();
        assert_eq!((p.p50_us, p.p99_us, p.samples), (7.0, 7.0, WINDOW));
    }

    #[test]
    fn fps_counts_recent_publications() {
        let mut s = CameraStats::default();
        let t0 = Instant::now();
        for i in 0..11 {
            s.published(t0 + Duration::from_millis(100 * i), 1);
        }
        let fps = s.fps(t0 + Duration::from_secs(1));
        assert!((fps - 10.0).abs() < 1e-6, "{fps}");
        assert_eq!(s.frames_out, 11);
        assert_eq!(s.fps(t0 + Duration::from_secs(10)), 0.0);
    }
}
