//! Accumulating instance results into the paper's per-class metrics (Table 3 columns) plus ours.

use serde::Serialize;

use super::InstanceResult;

/// IoU at or above which an instance is a hit (mask precision@50).
pub const IOU_HIT: f64 = 0.5;

/// The metrics of one class (or of all instances, `overall`). Means with no contributing
/// instance are `None` (JSON `null`), never NaN.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ClassMetrics {
    /// Instances evaluated.
    pub entries: u64,
    /// Mean distance between estimated and ground-truth 3D centre, metres, over the instances
    /// with an estimate.
    pub dist_error_m: Option<f64>,
    /// Mean mask IoU over all entries.
    pub mean_iou: f64,
    /// Share of entries with mask IoU >= 0.5.
    pub precision50: f64,
    /// Entries with mask IoU < 0.5.
    pub fp: u64,
    /// Entries whose kept mask was empty (IoU 0, FP, no estimate).
    pub empty_masks: u64,
    /// Entries with a 3D estimate.
    pub estimates: u64,
    /// Mean yaw error, degrees, modulo 180 (in `[0, 90]`), over estimates with a defined
    /// ground-truth yaw.
    pub yaw_error_deg: Option<f64>,
    /// Mean 3D IoU against the ground-truth box, over estimates (needs `models_info.json`).
    pub iou_3d: Option<f64>,
}

/// Running sums for [`ClassMetrics`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MetricsAccumulator {
    entries: u64,
    iou_sum: f64,
    hits: u64,
    empty: u64,
    estimates: u64,
    dist_sum: f64,
    dist_n: u64,
    yaw_sum: f64,
    yaw_n: u64,
    iou3d_sum: f64,
    iou3d_n: u64,
}

fn mean(sum: f64, n: u64) -> Option<f64> {
    (n > 0).then(|| sum / n as f64)
}

impl MetricsAccumulator {
    pub fn add(&mut self, r: &InstanceResult) {
        self.entries += 1;
        let iou = if r.iou.is_finite() { r.iou } else { 0.0 };
        self.iou_sum += iou;
        if iou >= IOU_HIT {
            self.hits += 1;
        }
        if r.is_empty() {
            self.empty += 1;
        }
        if r.pose.is_some() {
            self.estimates += 1;
        }
        if let Some(d) = r.dist_error_m {
            self.dist_sum += d;
            self.dist_n += 1;
        }
        if let Some(y) = r.yaw_error_deg {
            self.yaw_sum += y;
            self.yaw_n += 1;
        }
        if let Some(v) = r.iou_3d {
            self.iou3d_sum += v;
            self.iou3d_n += 1;
        }
    }

    pub fn entries(&self) -> u64 {
        self.entries
    }

    pub fn finish(&self) -> ClassMetrics {
        ClassMetrics {
            entries: self.entries,
            dist_error_m: mean(self.dist_sum, self.dist_n),
            mean_iou: mean(self.iou_sum, self.entries).unwrap_or(0.0),
            precision50: mean(self.hits as f64, self.entries).unwrap_or(0.0),
            fp: self.entries - self.hits,
            empty_masks: self.empty,
            estimates: self.estimates,
            yaw_error_deg: mean(self.yaw_sum, self.yaw_n),
            iou_3d: mean(self.iou3d_sum, self.iou3d_n),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Pose3D;
    use crate::hdf::HdfDecision;

    fn result(iou: f64, kept: u64, dist: Option<f64>) -> InstanceResult {
        InstanceResult {
            gt_idx: 0,
            decision: HdfDecision::Empty,
            kept_pixels: kept,
            overlap_pixels: 0,
            iou,
            pose: dist.map(|_| Pose3D {
                center_m: [0.0; 3],
                surface_m: [0.0; 3],
                surface: crate::geometry::SurfacePoint::Median,
                size_m: [0.0; 3],
                yaw_rad: 0.0,
                points: 1,
                up: crate::geometry::CAMERA_UP,
                assumed: crate::geometry::Assumed::default(),
                mode: crate::geometry::PoseMode::Paper,
            }),
            dist_error_m: dist,
            yaw_error_deg: dist.map(|_| 10.0),
            iou_3d: None,
        }
    }

    #[test]
    fn metrics_follow_the_reference_definitions() {
        let mut acc = MetricsAccumulator::default();
        acc.add(&result(0.9, 10, Some(0.1)));
        acc.add(&result(0.5, 10, Some(0.3)));
        acc.add(&result(0.2, 10, Some(0.5)));
        acc.add(&result(0.0, 0, None));
        let m = acc.finish();
        assert_eq!(m.entries, 4);
        assert!((m.mean_iou - 0.4).abs() < 1e-12);
        assert_eq!(m.precision50, 0.5);
        assert_eq!(m.fp, 2);
        assert_eq!(m.empty_masks, 1);
        assert_eq!(m.estimates, 3);
        assert!((m.dist_error_m.unwrap() - 0.3).abs() < 1e-12);
        assert_eq!(m.yaw_error_deg, Some(10.0));
        assert_eq!(m.iou_3d, None);
    }

    #[test]
    fn nothing_accumulated_is_zero_not_nan() {
        let m = MetricsAccumulator::default().finish();
        assert_eq!(
            (m.entries, m.mean_iou, m.precision50, m.fp),
            (0, 0.0, 0.0, 0)
        );
        assert_eq!(m.dist_error_m, None);
    }
}
