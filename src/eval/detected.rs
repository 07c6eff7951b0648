//! Evaluation with a 2D detector's regions instead of ground-truth boxes (`hdf3d eval --boxes
//! model`), plus box and mask AP@50 of the detector itself ([`super::ap`]).
//!
//! Per frame the detector runs on the RGB image. Per class (the detector's class names, matched
//! to the recording's by name), detections are matched to ground-truth instances greedily by
//! score with box IoU >= 0.5, exactly as box AP@50 matches them. Each ground-truth instance is
//! then scored like with ground-truth boxes, with the filter run on its matched detection's
//! region: the box, or with [`RoiSource::Mask`] the detection's mask inside the box (segment
//! models). An instance no detection matches counts as an empty result (IoU 0, FP, no estimate),
//! so `entries` stays the number of ground-truth instances. Detections matching no instance
//! lower the AP and are counted in [`DetectedReport::unmatched_detections`].
//!
//! Box IoU is over continuous boxes (`bbox_visib` as `[x, y, x + w, y + h]` against the model's
//! `[x1, y1, x2, y2]`); mask IoU is over pixels, the detection's mask (within its box) against
//! `mask_visib`. Mask AP needs a segment model.
//!
//! [`RoiSource::GroundTruthMask`] is the "oracle segmenter": ground-truth boxes narrowed by the
//! ground-truth visible mask, the upper bound of what a perfect segment model gives the filter.

use std::collections::BTreeMap;

use serde::Serialize;

use super::ap::{greedy_match, ApAccumulator};
use super::{
    for_each_gt_frame, ClassAccumulators, EvalConfig, EvalError, EvalReport, GtFrame,
    InstanceResult, Scorer, Timing, WalkStats,
};
use crate::detector::{Detection2D, Detector};
use crate::image::PixelBox;
use crate::recording::Dataset;

/// AP's IoU threshold (AP@50).
pub const AP_IOU: f64 = 0.5;
/// COCO's `maxDets`.
pub const MAX_DETECTIONS_PER_IMAGE: usize = 100;

/// What the filter reads for each instance.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RoiSource {
    /// The detection's box.
    Box,
    /// The detection's mask inside its box (the box when the model gives no mask).
    Mask,
    /// Ground-truth box and visible mask (no detector): the oracle segmenter.
    GroundTruthMask,
}

/// AP@50 per class (`None`: no ground truth of that class) and their mean.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ApReport {
    pub per_class: BTreeMap<String, Option<f64>>,
    pub mean: Option<f64>,
}

impl ApReport {
    fn from_accumulator(acc: &ApAccumulator, names: &[String]) -> Self {
        Self {
            per_class: names.iter().cloned().zip(acc.per_class()).collect(),
            mean: acc.mean(),
        }
    }
}

/// The evaluation of a detector's regions.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DetectedReport {
    pub roi: RoiSource,
    /// The filter and pose metrics, as with ground-truth boxes (`overall` and `per_class` at
    /// the top level of the JSON, as for every `eval`).
    #[serde(flatten)]
    pub filter: EvalReport,
    pub box_ap50: Option<ApReport>,
    /// Only for models that give masks.
    pub mask_ap50: Option<ApReport>,
    pub detections: u64,
    /// Detections matched to no ground-truth instance.
    pub unmatched_detections: u64,
    /// Ground-truth instances no detection matched.
    pub missed_instances: u64,
    /// Time in the perception core.
    #[serde(skip)]
    pub timing: Timing,
}

/// IoU of a detection's box and a ground-truth pixel box (inclusive pixels, so `x2 + 1`).
pub fn box_iou(det: &[f32; 4], gt: &PixelBox) -> f64 {
    crate::image::xyxy_iou(&det.map(f64::from), &gt.edges())
}

/// Pixel IoU of a detection's mask (within its box; the whole box without a mask) and a
/// full-image ground-truth mask of `width` columns with `gt_pixels` set pixels.
pub fn mask_iou(det: &Detection2D, gt_mask: &[u8], gt_pixels: u64, width: usize) -> f64 {
    let b = det.bbox;
    let mask = det
        .mask
        .as_ref()
        .map(|m| m.data.as_slice())
        .filter(|m| m.len() == b.area());
    let (mut inter, mut area) = (0u64, 0u64);
    for v in b.y1..=b.y2 {
        for u in b.x1..=b.x2 {
            let inside = mask.is_none_or(|m| m[(v - b.y1) * b.width() + (u - b.x1)] != 0);
            if inside {
                area += 1;
                if gt_mask.get(v * width + u).is_some_and(|&g| g != 0) {
                    inter += 1;
                }
            }
        }
    }
    let union = area + gt_pixels - inter;
    if union > 0 {
        inter as f64 / union as f64
    } else {
        0.0
    }
}

/// Evaluates the filter on `detector`'s regions (`roi` = [`RoiSource::Box`] or
/// [`RoiSource::Mask`]), or with `detector = None` and [`RoiSource::GroundTruthMask`] on the
/// ground-truth masks; with `tracks`, the frames' 3D detections are tracked as the daemon
/// tracks them, and the boxes its tracker turns are scored as published. `on_frame` sees each
/// frame's ground truth and its instances' results (one per instance, in order; an instance no
/// detection matched has [`InstanceResult::missed`]).
pub fn evaluate_detected(
    dataset: &Dataset,
    config: &EvalConfig,
    mut detector: Option<&mut dyn Detector>,
    roi: RoiSource,
    mut tracks: Option<&mut super::tracks::TrackEval>,
    mut on_frame: impl FnMut(&GtFrame<'_>, &[InstanceResult]) -> Result<(), EvalError>,
) -> Result<(DetectedReport, WalkStats), EvalError> {
    if (roi == RoiSource::GroundTruthMask) != detector.is_none() {
        return Err(EvalError::Detector(
            "a detector is needed for box or mask regions, and none for ground-truth masks".into(),
        ));
    }
    let names: Vec<String> = detector
        .as_ref()
        .map(|d| d.class_names().to_vec())
        .unwrap_or_default();
    let class_names = match detector {
        Some(_) => names.clone(),
        None => super::gt_class_table(dataset),
    };
    let compiled = config.compile(&class_names)?;
    let mut box_ap = ApAccumulator::new(names.len(), AP_IOU, MAX_DETECTIONS_PER_IMAGE);
    let mut mask_ap = ApAccumulator::new(names.len(), AP_IOU, MAX_DETECTIONS_PER_IMAGE);
    let mut any_mask = false;
    let mut scorer = Scorer::new();
    let mut acc = ClassAccumulators::default();
    let (mut n_det, mut unmatched, mut n_missed) = (0u64, 0u64, 0u64);
    let mut crops: Vec<Vec<u8>> = Vec::new();
    let mut results: Vec<InstanceResult> = Vec::new();
    let mut instance_of: Vec<Option<usize>> = Vec::new();

    let stats = for_each_gt_frame(dataset, &config.selection, |gf| {
        let width = gf.frame.depth.width;
        results.clear();
        results.extend(
            gf.instances
                .iter()
                .map(|e| InstanceResult::missed(e.gt_idx)),
        );
        let Some(det) = detector.as_deref_mut() else {
            // Oracle: ground-truth box narrowed by the ground-truth mask.
            crops.resize_with(gf.instances.len(), Vec::new);
            for (crop, entry) in crops.iter_mut().zip(gf.instances) {
                let b = entry.bbox;
                crop.clear();
                for v in b.y1..=b.y2 {
                    crop.extend_from_slice(&entry.mask[v * width + b.x1..=v * width + b.x2]);
                }
            }
            scorer.gt_detections(gf, &compiled, Some(&crops[..gf.instances.len()]))?;
            scorer.run(gf, &compiled, Some, None, |i, r| results[i] = r)?;
            if let Some(t) = tracks.as_deref_mut() {
                scorer.track(gf, &compiled, t, &class_names, Some, &mut results)?;
            }
            for (entry, r) in gf.instances.iter().zip(&results) {
                acc.add(entry.class_name, r);
            }
            return on_frame(gf, &results);
        };
        let dets = scorer.detections_mut();
        det.detect(gf.frame, dets)
            .map_err(|e| EvalError::Detector(e.to_string()))?;
        n_det += dets.len() as u64;
        any_mask |= dets.iter().any(|d| d.mask.is_some());
        instance_of.clear();
        instance_of.resize(dets.len(), None);
        for (class, name) in names.iter().enumerate() {
            let di: Vec<usize> = (0..dets.len())
                .filter(|&i| dets[i].class_id as usize == class)
                .collect();
            let gi: Vec<usize> = (0..gf.instances.len())
                .filter(|&g| gf.instances[g].class_name == name.as_str())
                .collect();
            let scores: Vec<f32> = di.iter().map(|&i| dets[i].score).collect();
            let biou =
                |d: usize, g: usize| box_iou(&dets[di[d]].box_xyxy, &gf.instances[gi[g]].bbox);
            box_ap.add_image(class, &scores, gi.len(), biou);
            mask_ap.add_image(class, &scores, gi.len(), |d, g| {
                let e = &gf.instances[gi[g]];
                mask_iou(&dets[di[d]], e.mask, e.mask_pixels, width)
            });
            for (d, g) in greedy_match(&scores, gi.len(), biou, AP_IOU, usize::MAX) {
                match g {
                    Some(g) => instance_of[di[d]] = Some(gi[g]),
                    None => unmatched += 1,
                }
            }
        }
        if roi == RoiSource::Box {
            // The box only: paper mode, whatever the model gives.
            for d in dets.iter_mut() {
                d.mask = None;
            }
        }
        scorer.run(
            gf,
            &compiled,
            |d| instance_of[d],
            None,
            |d, r| {
                if let Some(i) = instance_of[d] {
                    results[i] = r;
                }
            },
        )?;
        if let Some(t) = tracks.as_deref_mut() {
            scorer.track(
                gf,
                &compiled,
                t,
                &class_names,
                |d| instance_of.get(d).copied().flatten(),
                &mut results,
            )?;
        }
        let scored: Vec<bool> = {
            let mut s = vec![false; gf.instances.len()];
            for i in instance_of.iter().flatten() {
                s[*i] = true;
            }
            s
        };
        for ((entry, r), scored) in gf.instances.iter().zip(&results).zip(scored) {
            n_missed += u64::from(!scored);
            acc.add(entry.class_name, r);
        }
        on_frame(gf, &results)
    })?;
    if stats.instances == 0 {
        return Err(super::no_instances(dataset, &config.selection, &stats));
    }
    let has_detector = !names.is_empty();
    Ok((
        DetectedReport {
            roi,
            filter: acc.report(),
            box_ap50: has_detector.then(|| ApReport::from_accumulator(&box_ap, &names)),
            mask_ap50: any_mask.then(|| ApReport::from_accumulator(&mask_ap, &names)),
            detections: n_det,
            unmatched_detections: unmatched,
            missed_instances: n_missed,
            timing: scorer.timing.finish(),
        },
        stats,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::detector::BoxMask;

    #[test]
    fn box_iou_uses_inclusive_ground_truth_pixels() {
        let gt = PixelBox {
            x1: 10,
            y1: 10,
            x2: 19,
            y2: 19,
        };
        assert_eq!(box_iou(&[10.0, 10.0, 20.0, 20.0], &gt), 1.0);
        assert_eq!(box_iou(&[15.0, 10.0, 25.0, 20.0], &gt), 50.0 / 150.0);
        assert_eq!(box_iou(&[30.0, 30.0, 40.0, 40.0], &gt), 0.0);
    }

    #[test]
    fn mask_iou_counts_pixels_of_the_mask_or_the_box() {
        let width = 8;
        let mut gt = vec![0u8; 8 * 4];
        for v in 0..2 {
            for u in 0..4 {
                gt[v * width + u] = 255;
            }
        }
        let bbox = PixelBox {
            x1: 0,
            y1: 0,
            x2: 3,
            y2: 3,
        };
        let mut det = Detection2D {
            class_id: 0,
            score: 1.0,
            box_xyxy: [0.0, 0.0, 4.0, 4.0],
            bbox,
            mask: None,
        };
        // The box (16 px) against 8 gt pixels: 8 / 16.
        assert_eq!(mask_iou(&det, &gt, 8, width), 0.5);
        let mut m = vec![0u8; 16];
        m[..8].fill(255);
        det.mask = Some(BoxMask { data: m });
        assert_eq!(mask_iou(&det, &gt, 8, width), 1.0);
    }
}
