//! Tracking evaluation (`hdf3d eval --tracks`): CLEAR-MOT MOTA and id switches (Bernardin and
//! Stiefelhagen, 2008), IDF1 (Ristani et al., 2016) and velocity error, overall and per class.
//!
//! Conventions (ours, written down because every MOT benchmark picks its own):
//! - **Ground truth:** every instance an image lists with visible pixels (the same instances the
//!   filter metrics score), identified by its scene-stable `inst_id`; a recording without
//!   `inst_id` cannot be scored ([`EvalError::NoInstanceIds`]).
//! - **Hypotheses:** every 3D detection the daemon would publish with a track (tentative tracks
//!   included: they are published), identified by its track id.
//! - **Association:** a hypothesis and a ground-truth instance correspond when they are of the
//!   same class and their 2D boxes overlap with IoU >= 0.5 (the detection's box, against
//!   `bbox_visib`). Per frame, correspondences of the previous frame that still hold are kept;
//!   the rest are assigned optimally (Hungarian, most overlap). A ground-truth instance matched
//!   to another track id than its last match is an id switch.
//! - **MOTA** = 1 - (misses + false positives + id switches) / ground-truth track-frames;
//!   `id_switches_per_100` = 100 * id switches / ground-truth track-frames.
//! - **IDF1** = 2 IDTP / (ground-truth + hypothesis track-frames), IDTP from the one-to-one
//!   assignment of ground-truth instances to track ids (per scene) that maximises the frames in
//!   which the pair corresponds.
//! - **Velocity error:** for each correspondence whose track is confirmed and in the world
//!   frame, and whose instance's velocity is known (`vel_w_mps`), the length of the difference of
//!   the two world-frame velocities, m/s, averaged; split into moving instances (faster than
//!   [`MOVING_MPS`]) and standing ones.
//! - Per class: the ground truth's class for misses, id switches, IDTP and velocities; the
//!   hypothesis's for false positives.

use std::collections::{BTreeMap, HashMap};

use pathfinding::kuhn_munkres::{kuhn_munkres, kuhn_munkres_min};
use pathfinding::matrix::Matrix;
use serde::Serialize;

use super::{EvalError, GtFrame};
use crate::detections::Detection3D;
use crate::geometry::Rigid;
use crate::image::PixelBox;
use crate::pose::FrameTransforms;
use crate::tracking::{FrameTracker, LengthAxes, TrackerConfig, TrackingFrame};

/// The box IoU at which a hypothesis and an instance correspond.
pub const MATCH_IOU: f64 = 0.5;
/// Instances faster than this are moving, m/s.
pub const MOVING_MPS: f64 = 0.05;

/// One ground-truth instance in one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct GtObject {
    pub inst_id: u32,
    pub class: String,
    pub bbox: PixelBox,
    /// World-frame velocity, m/s, when the recording has it.
    pub velocity_mps: Option<[f64; 3]>,
}

/// One tracked detection in one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Hypothesis {
    pub track_id: u32,
    pub class: String,
    pub bbox: PixelBox,
    pub confirmed: bool,
    /// World-frame velocity, m/s, when the track is in the world frame.
    pub velocity_mps: Option<[f64; 3]>,
}

/// Counts of one class (or of all).
#[derive(Debug, Clone, Default, PartialEq)]
struct Counts {
    gt_frames: u64,
    hyp_frames: u64,
    misses: u64,
    false_positives: u64,
    id_switches: u64,
    idtp: u64,
    gt_tracks: u64,
    vel_moving: (f64, u64),
    vel_standing: (f64, u64),
}

/// The tracking metrics of one class (or of all).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrackMetrics {
    pub mota: Option<f64>,
    pub idf1: Option<f64>,
    pub id_switches_per_100: Option<f64>,
    /// Mean over moving and standing instances together.
    pub velocity_error_mps: Option<f64>,
    pub velocity_error_moving_mps: Option<f64>,
    pub velocity_error_standing_mps: Option<f64>,
    /// Ground-truth instances seen (distinct `inst_id`s per scene).
    pub gt_tracks: u64,
    pub gt_track_frames: u64,
    pub hypotheses: u64,
    pub misses: u64,
    pub false_positives: u64,
    pub id_switches: u64,
    pub velocity_samples_moving: u64,
    pub velocity_samples_standing: u64,
}

/// `tracks` in the JSON: the overall metrics beside `per_class`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TracksReport {
    #[serde(flatten)]
    pub overall: TrackMetrics,
    pub per_class: BTreeMap<String, TrackMetrics>,
}

impl Counts {
    fn metrics(&self) -> TrackMetrics {
        let gt = self.gt_frames as f64;
        let ratio = |num: f64, den: f64| (den > 0.0).then(|| num / den);
        let mean = |(sum, n): (f64, u64)| (n > 0).then(|| sum / n as f64);
        let all = (
            self.vel_moving.0 + self.vel_standing.0,
            self.vel_moving.1 + self.vel_standing.1,
        );
        TrackMetrics {
            mota: ratio(
                (self.misses + self.false_positives + self.id_switches) as f64,
                gt,
            )
            .map(|e| 1.0 - e),
            idf1: ratio(
                2.0 * self.idtp as f64,
                (self.gt_frames + self.hyp_frames) as f64,
            ),
            id_switches_per_100: ratio(100.0 * self.id_switches as f64, gt),
            velocity_error_mps: mean(all),
            velocity_error_moving_mps: mean(self.vel_moving),
            velocity_error_standing_mps: mean(self.vel_standing),
            gt_tracks: self.gt_tracks,
            gt_track_frames: self.gt_frames,
            hypotheses: self.hyp_frames,
            misses: self.misses,
            false_positives: self.false_positives,
            id_switches: self.id_switches,
            velocity_samples_moving: self.vel_moving.1,
            velocity_samples_standing: self.vel_standing.1,
        }
    }
}

/// Accumulates the metrics over frames, scene by scene.
#[derive(Debug, Default)]
pub struct MotAccumulator {
    overall: Counts,
    per_class: BTreeMap<String, Counts>,
    /// This scene: the previous frame's correspondences (instance -> track id).
    previous: HashMap<u32, u32>,
    /// This scene: each instance's last corresponding track id.
    last_match: HashMap<u32, u32>,
    /// This scene: frames in which each (instance, track) pair corresponds.
    pairs: HashMap<(u32, u32), u64>,
    /// This scene: each instance's class.
    gt_class: HashMap<u32, String>,
    /// Per-frame scratch: which hypotheses are taken.
    taken: Vec<bool>,
}

/// Costs in millionths of IoU for the optimal assignment.
const COST_SCALE: f64 = 1e6;

impl MotAccumulator {
    pub fn new() -> Self {
        Self::default()
    }

    fn both(&mut self, class: &str, f: impl Fn(&mut Counts)) {
        f(&mut self.overall);
        match self.per_class.get_mut(class) {
            Some(c) => f(c),
            None => {
                let mut c = Counts::default();
                f(&mut c);
                self.per_class.insert(class.to_string(), c);
            }
        }
    }

    /// Takes one frame of a scene: its ground-truth instances (distinct `inst_id`s) and tracked
    /// detections (distinct track ids).
    pub fn add_frame(&mut self, gts: &[GtObject], hyps: &[Hypothesis]) {
        for g in gts {
            if let std::collections::hash_map::Entry::Vacant(e) = self.gt_class.entry(g.inst_id) {
                e.insert(g.class.clone());
                self.both(&g.class, |c| c.gt_tracks += 1);
            }
            self.both(&g.class, |c| c.gt_frames += 1);
        }
        for h in hyps {
            self.both(&h.class, |c| c.hyp_frames += 1);
        }
        let iou = |g: &GtObject, h: &Hypothesis| {
            if g.class == h.class {
                g.bbox.iou(&h.bbox)
            } else {
                0.0
            }
        };
        // IDF1's pair counts: every corresponding pair, whatever the frame's assignment.
        for g in gts {
            for h in hyps {
                if iou(g, h) >= MATCH_IOU {
                    *self.pairs.entry((g.inst_id, h.track_id)).or_insert(0) += 1;
                }
            }
        }
        // CLEAR-MOT: keep last frame's correspondences that still hold, assign the rest.
        let mut matched: Vec<Option<usize>> = vec![None; gts.len()];
        self.taken.clear();
        self.taken.resize(hyps.len(), false);
        for (gi, g) in gts.iter().enumerate() {
            let Some(&tid) = self.previous.get(&g.inst_id) else {
                continue;
            };
            if let Some(hi) = hyps.iter().position(|h| h.track_id == tid) {
                if !self.taken[hi] && iou(g, &hyps[hi]) >= MATCH_IOU {
                    matched[gi] = Some(hi);
                    self.taken[hi] = true;
                }
            }
        }
        let rows: Vec<usize> = (0..gts.len()).filter(|&i| matched[i].is_none()).collect();
        let cols: Vec<usize> = (0..hyps.len()).filter(|&j| !self.taken[j]).collect();
        if !rows.is_empty() && !cols.is_empty() {
            let (nr, nc) = (rows.len(), cols.len() + rows.len());
            let reject = (COST_SCALE * (1.0 - MATCH_IOU)) as i64;
            let mut costs = Vec::with_capacity(nr * nc);
            for &gi in &rows {
                for &hj in &cols {
                    let v = iou(&gts[gi], &hyps[hj]);
                    costs.push(if v >= MATCH_IOU {
                        (COST_SCALE * (1.0 - v)) as i64
                    } else {
                        4 * COST_SCALE as i64
                    });
                }
                // One "unmatched" column per row, as costly as the worst acceptable match.
                for &other in &rows {
                    costs.push(if other == gi {
                        reject + 1
                    } else {
                        4 * COST_SCALE as i64
                    });
                }
            }
            if let Ok(m) = Matrix::from_vec(nr, nc, costs) {
                let (_, assign) = kuhn_munkres_min(&m);
                for (r, &col) in assign.iter().enumerate() {
                    if col < cols.len() && iou(&gts[rows[r]], &hyps[cols[col]]) >= MATCH_IOU {
                        matched[rows[r]] = Some(cols[col]);
                        self.taken[cols[col]] = true;
                    }
                }
            }
        }
        self.previous.clear();
        for (g, m) in gts.iter().zip(&matched) {
            let Some(hi) = *m else {
                self.both(&g.class, |c| c.misses += 1);
                continue;
            };
            let h = &hyps[hi];
            if self
                .last_match
                .insert(g.inst_id, h.track_id)
                .is_some_and(|last| last != h.track_id)
            {
                self.both(&g.class, |c| c.id_switches += 1);
            }
            self.previous.insert(g.inst_id, h.track_id);
            if let (true, Some(vh), Some(vg)) = (h.confirmed, h.velocity_mps, g.velocity_mps) {
                let err = (0..3).map(|i| (vh[i] - vg[i]).powi(2)).sum::<f64>().sqrt();
                let speed = vg.iter().map(|v| v * v).sum::<f64>().sqrt();
                if err.is_finite() {
                    self.both(&g.class, |c| {
                        let slot = if speed > MOVING_MPS {
                            &mut c.vel_moving
                        } else {
                            &mut c.vel_standing
                        };
                        slot.0 += err;
                        slot.1 += 1;
                    });
                }
            }
        }
        for (hi, h) in hyps.iter().enumerate() {
            if !self.taken[hi] {
                self.both(&h.class, |c| c.false_positives += 1);
            }
        }
    }

    /// Ends a scene: the IDF1 assignment of its instances to track ids, then a fresh start
    /// (ids of different scenes never correspond).
    pub fn end_scene(&mut self) {
        let mut gt_ids: Vec<u32> = self.pairs.keys().map(|k| k.0).collect();
        let mut hyp_ids: Vec<u32> = self.pairs.keys().map(|k| k.1).collect();
        gt_ids.sort_unstable();
        gt_ids.dedup();
        hyp_ids.sort_unstable();
        hyp_ids.dedup();
        if !gt_ids.is_empty() {
            let (nr, nc) = (gt_ids.len(), hyp_ids.len().max(gt_ids.len()));
            let mut w = Vec::with_capacity(nr * nc);
            for g in &gt_ids {
                for j in 0..nc {
                    let n = hyp_ids
                        .get(j)
                        .and_then(|h| self.pairs.get(&(*g, *h)))
                        .copied()
                        .unwrap_or(0);
                    w.push(i64::try_from(n).unwrap_or(i64::MAX / (nr as i64 + 1)));
                }
            }
            if let Ok(m) = Matrix::from_vec(nr, nc, w) {
                let (_, assign) = kuhn_munkres(&m);
                for (r, &col) in assign.iter().enumerate() {
                    let Some(h) = hyp_ids.get(col) else {
                        continue;
                    };
                    let n = self.pairs.get(&(gt_ids[r], *h)).copied().unwrap_or(0);
                    if n > 0 {
                        let class = self.gt_class.get(&gt_ids[r]).cloned().unwrap_or_default();
                        self.both(&class, |c| c.idtp += n);
                    }
                }
            }
        }
        self.previous.clear();
        self.last_match.clear();
        self.pairs.clear();
        self.gt_class.clear();
    }

    /// The metrics so far (call [`MotAccumulator::end_scene`] after the last frame first).
    pub fn report(&self) -> TracksReport {
        TracksReport {
            overall: self.overall.metrics(),
            per_class: self
                .per_class
                .iter()
                .map(|(k, v)| (k.clone(), v.metrics()))
                .collect(),
        }
    }
}

/// Tracks each scene's frames with the daemon's tracker (in the map, the recording's world, when
/// it has extrinsics, else in the robot's base as the daemon does) and scores the tracks.
#[derive(Debug)]
pub struct TrackEval {
    config: TrackerConfig,
    /// The camera's mounting, for frames without extrinsics.
    base_from_camera: Rigid,
    tracker: FrameTracker,
    acc: MotAccumulator,
    scene: Option<u32>,
    /// Frame rate for recordings without `time_s`.
    fps: Option<f64>,
    gts: Vec<GtObject>,
    hyps: Vec<Hypothesis>,
}

impl TrackEval {
    /// `fps` times the images of recordings without `time_s` (image id / fps);
    /// `base_from_camera` is the camera's mounting (settings.mounting).
    pub fn new(config: TrackerConfig, fps: Option<f64>, base_from_camera: Rigid) -> Self {
        Self {
            config,
            base_from_camera,
            tracker: FrameTracker::new(config),
            acc: MotAccumulator::new(),
            scene: None,
            fps,
            gts: Vec::new(),
            hyps: Vec::new(),
        }
    }

    /// Tracks frame `gf`'s `detections` (class ids into `class_names`) and scores them.
    pub fn frame(
        &mut self,
        gf: &GtFrame<'_>,
        detections: &mut [Detection3D],
        class_names: &[String],
        axes: &mut dyn LengthAxes,
    ) -> Result<(), EvalError> {
        if self.scene != Some(gf.scene_id) {
            if self.scene.is_some() {
                self.acc.end_scene();
            }
            self.tracker = FrameTracker::new(self.config);
            self.scene = Some(gf.scene_id);
        }
        let time_s = gf
            .time_s
            .or_else(|| self.fps.map(|f| f64::from(gf.im_id) / f))
            .ok_or(EvalError::NoFrameTimes {
                scene_id: gf.scene_id,
                im_id: gf.im_id,
            })?;
        let time_ns = (time_s * 1e9).round() as u64;
        let (from_camera, in_map) =
            FrameTransforms::new(self.base_from_camera, gf.frame.world_from_camera, None)
                .tracking();
        let frame = TrackingFrame {
            from_camera,
            in_map,
            source: 0,
            intrinsics: Some(gf.intrinsics),
            image_px: Some([gf.frame.depth.width, gf.frame.depth.height]),
        };
        self.tracker
            .track_detections_with(time_ns, &frame, detections, axes);
        self.gts.clear();
        for e in gf.instances {
            let inst_id = e.inst_id.ok_or(EvalError::NoInstanceIds {
                scene_id: gf.scene_id,
                im_id: gf.im_id,
            })?;
            self.gts.push(GtObject {
                inst_id,
                class: e.class_name.to_string(),
                bbox: e.bbox,
                velocity_mps: e.vel_w_mps,
            });
        }
        self.hyps.clear();
        for d in detections.iter() {
            let Some(t) = d.track else {
                continue;
            };
            let class = class_names
                .get(d.class_id as usize)
                .cloned()
                .unwrap_or_else(|| format!("class {}", d.class_id));
            self.hyps.push(Hypothesis {
                track_id: t.id,
                class,
                bbox: d.bbox,
                confirmed: t.confirmed,
                velocity_mps: t.in_world.then_some(t.velocity_mps),
            });
        }
        self.acc.add_frame(&self.gts, &self.hyps);
        Ok(())
    }

    /// The metrics of every frame taken.
    pub fn finish(mut self) -> TracksReport {
        self.acc.end_scene();
        self.acc.report()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bx(x: usize) -> PixelBox {
        PixelBox {
            x1: x,
            y1: 10,
            x2: x + 19,
            y2: 29,
        }
    }

    fn gt(id: u32, x: usize, v: f64) -> GtObject {
        GtObject {
            inst_id: id,
            class: "pallet".into(),
            bbox: bx(x),
            velocity_mps: Some([v, 0.0, 0.0]),
        }
    }

    fn hyp(id: u32, x: usize, v: f64) -> Hypothesis {
        Hypothesis {
            track_id: id,
            class: "pallet".into(),
            bbox: bx(x),
            confirmed: true,
            velocity_mps: Some([v, 0.0, 0.0]),
        }
    }

    #[test]
    fn perfect_tracking_scores_one() {
        let mut acc = MotAccumulator::new();
        for f in 0..10 {
            acc.add_frame(
                &[gt(1, f, 1.0), gt(2, 100 + f, 0.0)],
                &[hyp(7, f, 1.0), hyp(9, 100 + f, 0.0)],
            );
        }
        acc.end_scene();
        let r = acc.report().overall;
        assert_eq!(r.mota, Some(1.0));
        assert_eq!(r.idf1, Some(1.0));
        assert_eq!(r.id_switches, 0);
        assert_eq!(r.gt_tracks, 2);
        assert_eq!(r.velocity_error_mps, Some(0.0));
        assert_eq!(r.velocity_samples_moving, 10);
        assert_eq!(r.velocity_samples_standing, 10);
    }

    #[test]
    fn an_id_switch_halfway_costs_mota_and_idf1() {
        // One instance, 10 frames: track 1 for 6 frames, then track 2 for 4.
        let mut acc = MotAccumulator::new();
        for f in 0..10 {
            let id = if f < 6 { 1 } else { 2 };
            acc.add_frame(&[gt(1, 0, 0.0)], &[hyp(id, 0, 0.0)]);
        }
        acc.end_scene();
        let r = acc.report().overall;
        assert_eq!(r.id_switches, 1);
        assert_eq!(r.mota, Some(0.9));
        assert_eq!(r.id_switches_per_100, Some(10.0));
        // IDTP 6 of 10 + 10.
        assert_eq!(r.idf1, Some(0.6));
    }

    #[test]
    fn misses_false_positives_and_classes() {
        let mut acc = MotAccumulator::new();
        let mut wrong_class = hyp(5, 200, 0.0);
        wrong_class.class = "forklift".into();
        // Frame 0: instance 1 found, instance 2 missed; a forklift track nowhere near a
        // forklift is a false positive, as is a pallet track with a box off by more than IoU 0.5.
        acc.add_frame(
            &[gt(1, 0, 0.0), gt(2, 100, 0.0)],
            &[hyp(1, 0, 0.0), wrong_class, hyp(3, 112, 0.0)],
        );
        acc.end_scene();
        let r = acc.report();
        assert_eq!(r.overall.misses, 1);
        assert_eq!(r.overall.false_positives, 2);
        assert_eq!(r.overall.mota, Some(1.0 - 3.0 / 2.0));
        assert_eq!(r.per_class["forklift"].false_positives, 1);
        assert_eq!(r.per_class["forklift"].mota, None);
        assert_eq!(r.per_class["pallet"].misses, 1);
        assert_eq!(r.per_class["pallet"].false_positives, 1);
    }

    #[test]
    fn a_held_correspondence_wins_over_a_better_overlap() {
        // Frame 0: instance 1 with track 1. Frame 1: track 2 overlaps instance 1 better, but
        // track 1 still corresponds: no switch (CLEAR-MOT keeps it), track 2 is a false positive.
        let mut acc = MotAccumulator::new();
        acc.add_frame(&[gt(1, 10, 0.0)], &[hyp(1, 10, 0.0)]);
        acc.add_frame(&[gt(1, 10, 0.0)], &[hyp(1, 13, 0.0), hyp(2, 10, 0.0)]);
        acc.end_scene();
        let r = acc.report().overall;
        assert_eq!(r.id_switches, 0);
        assert_eq!(r.false_positives, 1);
    }

    #[test]
    fn velocity_errors_split_moving_from_standing_and_skip_tentative_tracks() {
        let mut acc = MotAccumulator::new();
        let mut tentative = hyp(1, 0, 9.0);
        tentative.confirmed = false;
        acc.add_frame(&[gt(1, 0, 1.0)], &[tentative]);
        acc.add_frame(
            &[gt(1, 0, 1.0), gt(2, 100, 0.0)],
            &[hyp(1, 0, 1.3), hyp(2, 100, 0.1)],
        );
        acc.end_scene();
        let r = acc.report().overall;
        assert!((r.velocity_error_moving_mps.unwrap() - 0.3).abs() < 1e-12);
        assert!((r.velocity_error_standing_mps.unwrap() - 0.1).abs() < 1e-12);
        assert!((r.velocity_error_mps.unwrap() - 0.2).abs() < 1e-12);
        assert_eq!(r.velocity_samples_moving, 1);
    }

    #[test]
    fn scenes_do_not_share_ids() {
        // The same ids in two scenes are different objects: no switch across the boundary.
        let mut acc = MotAccumulator::new();
        acc.add_frame(&[gt(1, 0, 0.0)], &[hyp(1, 0, 0.0)]);
        acc.end_scene();
        acc.add_frame(&[gt(1, 0, 0.0)], &[hyp(4, 0, 0.0)]);
        acc.end_scene();
        let r = acc.report().overall;
        assert_eq!(r.id_switches, 0);
        assert_eq!(r.idf1, Some(1.0));
        assert_eq!(r.gt_tracks, 2);
    }

    #[test]
    fn pixel_box_iou_is_inclusive() {
        assert_eq!(bx(0).iou(&bx(0)), 1.0);
        assert_eq!(bx(0).iou(&bx(10)), 200.0 / 600.0);
        assert_eq!(bx(0).iou(&bx(20)), 0.0);
    }
}
