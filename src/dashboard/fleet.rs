//! The dashboard's picture of the fleet: every camera seen through its liveliness token, its
//! last status and its current 3D boxes, updated in place as messages arrive (the latest frame
//! per camera, no queue) and turned into one JSON snapshot at the display rate, whatever the
//! number of cameras or their frame rates.

use std::collections::BTreeMap;

use serde::Serialize;

use crate::detections::DetectionFrame;
use crate::transport::CameraId;
use crate::viz::class_color;

/// Most boxes of one camera kept for the bird's-eye view.
pub const MAX_BOXES: usize = 256;
/// Longest last-error text shown, characters.
pub const MAX_ERROR_CHARS: usize = 300;

/// What the fleet table shows of a camera's status.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct StatusSummary {
    pub state: String,
    pub model: String,
    pub fps: f64,
    pub latency_p50_ms: Option<f64>,
    pub latency_p99_ms: Option<f64>,
    pub frames_in: u64,
    pub frames_out: u64,
    pub frames_dropped: u64,
    pub last_error: Option<String>,
}

impl StatusSummary {
    /// The summary of a daemon's status reply (JSON); missing fields stay empty.
    pub fn from_json(v: &serde_json::Value) -> Self {
        let s = |k: &str| v.get(k).and_then(|x| x.as_str()).unwrap_or("").to_string();
        let u = |k: &str| v.get(k).and_then(|x| x.as_u64()).unwrap_or(0);
        let total = v.pointer("/latency/total");
        let ms = |k: &str| {
            total
                .and_then(|t| t.get(k))
                .and_then(|x| x.as_f64())
                .filter(|x| x.is_finite())
                .map(|us| us / 1e3)
        };
        Self {
            state: s("state"),
            model: s("model"),
            fps: v
                .get("fps")
                .and_then(|x| x.as_f64())
                .filter(|x| x.is_finite())
                .unwrap_or(0.0),
            latency_p50_ms: ms("p50_us"),
            latency_p99_ms: ms("p99_us"),
            frames_in: u("frames_in"),
            frames_out: u("frames_out"),
            frames_dropped: u("frames_dropped"),
            last_error: v
                .get("last_error")
                .and_then(|x| x.as_str())
                .map(|e| e.chars().take(MAX_ERROR_CHARS).collect()),
        }
    }

    /// The class table a status carries.
    pub fn classes(v: &serde_json::Value) -> Option<Vec<String>> {
        let list = v.get("classes")?.as_array()?;
        Some(
            list.iter()
                .take(crate::wire::MAX_CLASS_ID as usize + 1)
                .filter_map(|c| c.as_str().map(str::to_string))
                .collect(),
        )
    }
}

/// One box in the bird's-eye view: camera-frame X (right) and Z (forward), metres.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TopBox {
    pub class_id: u32,
    pub class: String,
    /// `#rrggbb`, the Foxglove view's class colour.
    pub color: String,
    pub score: f32,
    pub x: f64,
    pub z: f64,
    /// Extent along the box's own X and Z axes.
    pub size_x: f64,
    pub size_z: f64,
    pub yaw: f64,
    /// The track id, when the camera tracks (0: none), and whether it is confirmed.
    pub track_id: u32,
    pub confirmed: bool,
}

/// One camera as the page shows it.
#[derive(Debug, Clone, Default, Serialize)]
pub struct CameraView {
    pub robot: String,
    pub camera: String,
    pub alive: bool,
    pub status: Option<StatusSummary>,
    /// The latest frame's sequence number and capture time.
    pub seq: Option<u64>,
    pub capture_time_ns: Option<u64>,
    pub boxes: Vec<TopBox>,
    #[serde(skip)]
    pub classes: Vec<String>,
}

/// Every camera, and a version bumped by each change.
#[derive(Debug, Default)]
pub struct Fleet {
    cameras: BTreeMap<CameraId, CameraView>,
    version: u64,
}

fn hex(rgb: [u8; 3]) -> String {
    format!("#{:02x}{:02x}{:02x}", rgb[0], rgb[1], rgb[2])
}

fn finite(v: f64) -> f64 {
    if v.is_finite() {
        v
    } else {
        0.0
    }
}

impl Fleet {
    fn entry(&mut self, id: &CameraId) -> &mut CameraView {
        self.version += 1;
        self.cameras
            .entry(id.clone())
            .or_insert_with(|| CameraView {
                robot: id.robot().to_string(),
                camera: id.camera().to_string(),
                ..Default::default()
            })
    }

    /// A liveliness token appeared or went.
    pub fn liveliness(&mut self, id: &CameraId, alive: bool) {
        let cam = self.entry(id);
        cam.alive = alive;
        if !alive {
            cam.boxes.clear();
        }
    }

    /// A status reply.
    pub fn status(&mut self, id: &CameraId, v: &serde_json::Value) {
        let cam = self.entry(id);
        cam.status = Some(StatusSummary::from_json(v));
        if let Some(c) = StatusSummary::classes(v) {
            cam.classes = c;
        }
    }

    /// A detection frame: its boxes replace the camera's.
    pub fn frame(&mut self, id: &CameraId, f: &DetectionFrame) {
        let cam = self.entry(id);
        if !f.class_names.is_empty() {
            cam.classes.clone_from(&f.class_names);
        }
        cam.seq = Some(f.seq);
        cam.capture_time_ns = Some(f.capture_time_ns);
        cam.boxes.clear();
        for d in f.detections.iter().take(MAX_BOXES) {
            let p = &d.pose;
            cam.boxes.push(TopBox {
                class_id: d.class_id,
                class: crate::viz::scene::class_name(&cam.classes, d.class_id),
                color: hex(class_color(d.class_id)),
                score: if d.score.is_finite() { d.score } else { 0.0 },
                x: finite(p.center_m[0]),
                z: finite(p.center_m[2]),
                size_x: finite(p.size_m[0]),
                size_z: finite(p.size_m[2]),
                // The box's length direction seen from above (paper boxes are axis-aligned).
                yaw: {
                    let a = p.length_axis();
                    finite(a[2].atan2(a[0]))
                },
                track_id: d.track.map_or(0, |t| t.id),
                confirmed: d.track.is_some_and(|t| t.confirmed),
            });
        }
    }

    /// The cameras whose status is worth asking for (those alive).
    pub fn alive(&self) -> Vec<CameraId> {
        self.cameras
            .iter()
            .filter(|(_, c)| c.alive)
            .map(|(id, _)| id.clone())
            .collect()
    }

    pub fn version(&self) -> u64 {
        self.version
    }

    /// The page's snapshot: every camera in `robot/camera` order.
    pub fn snapshot(&self) -> String {
        let cameras: Vec<&CameraView> = self.cameras.values().collect();
        // Strings, numbers and booleans only: serialising cannot fail.
        serde_json::to_string(&serde_json::json!({ "cameras": cameras }))
            .unwrap_or_else(|_| "{\"cameras\":[]}".to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::detections::Detection3D;
    use crate::geometry::Pose3D;
    use crate::image::PixelBox;

    #[test]
    fn status_frames_and_liveliness_make_the_snapshot() {
        let mut fleet = Fleet::default();
        let id = CameraId::new("r1", "front").unwrap();
        fleet.liveliness(&id, true);
        let status = serde_json::json!({
            "state": "running", "model": "ground_truth", "fps": 9.5,
            "frames_in": 10, "frames_out": 9, "frames_dropped": 1,
            "latency": {"total": {"p50_us": 1500.0, "p99_us": 4000.0, "samples": 9}},
            "last_error": "x".repeat(1000), "classes": ["forklift", "pallet"],
        });
        fleet.status(&id, &status);
        let f = DetectionFrame {
            robot: "r1".into(),
            camera: "front".into(),
            seq: 4,
            detections: vec![Detection3D {
                class_id: 1,
                score: 0.5,
                bbox: PixelBox {
                    x1: 0,
                    y1: 0,
                    x2: 1,
                    y2: 1,
                },
                pose: Pose3D {
                    center_m: [1.0, 0.0, f64::NAN],
                    surface_m: [1.0, 0.0, f64::NAN],
                    surface: crate::geometry::SurfacePoint::Median,
                    size_m: [1.2, 0.2, 0.8],
                    yaw_rad: 0.1,
                    points: 5,
                    up: crate::geometry::CAMERA_UP,
                    assumed: crate::geometry::Assumed::default(),
                    mode: crate::geometry::PoseMode::Oriented,
                },
                track: None,
            }],
            ..Default::default()
        };
        let v0 = fleet.version();
        fleet.frame(&id, &f);
        assert!(fleet.version() > v0);
        let snap: serde_json::Value = serde_json::from_str(&fleet.snapshot()).unwrap();
        let cam = &snap["cameras"][0];
        assert_eq!(cam["robot"], "r1");
        assert_eq!(cam["alive"], true);
        assert_eq!(cam["status"]["latency_p99_ms"], 4.0);
        assert_eq!(cam["status"]["frames_dropped"], 1);
        assert_eq!(
            cam["status"]["last_error"].as_str().unwrap().len(),
            MAX_ERROR_CHARS
        );
        let b = &cam["boxes"][0];
        assert_eq!(b["class"], "pallet");
        assert_eq!(b["color"], "#56b4e9");
        assert_eq!(b["z"], 0.0);
        assert_eq!(fleet.alive(), vec![id.clone()]);
        fleet.liveliness(&id, false);
        assert!(fleet.alive().is_empty());
        let snap: serde_json::Value = serde_json::from_str(&fleet.snapshot()).unwrap();
        assert_eq!(snap["cameras"][0]["boxes"].as_array().unwrap().len(), 0);
    }
}
