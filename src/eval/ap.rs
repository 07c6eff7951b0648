//! COCO-style average precision at one IoU threshold (AP@50 for boxes and masks), per class and
//! averaged over the classes that have ground truth.
//!
//! Follows pycocotools' `COCOeval` with one IoU threshold, no crowd regions and no area ranges:
//! - per image and class, detections in score order (at most `max_detections_per_image`, COCO's
//!   `maxDets` = 100) are matched greedily: each takes the still unmatched ground truth with the
//!   highest IoU, if that IoU is at least the threshold; matched detections are true positives;
//! - per class, all detections of all images in score order (stable: ties keep image order) give
//!   the precision/recall curve; precision is made non-increasing from the right; AP is the mean,
//!   over the 101 recall thresholds `0, 0.01, ..., 1`, of the precision at the first point whose
//!   recall reaches the threshold (0 when none does);
//! - a class without ground truth has no AP and is left out of the mean; a class with ground
//!   truth but no detections has AP 0.
//!
//! The IoU itself is the caller's (box IoU, mask IoU): [`ApAccumulator::add_image`] takes it as a
//! function of (detection, ground truth) indices.

/// Matches one image's detections of one class to its ground truths. `scores[d]` is detection
/// `d`'s score; `iou(d, g)` the IoU of detection `d` and ground truth `g` (`0..num_gt`).
/// Returns `(detection, matched ground truth)` for the first `max_detections` detections in
/// score order.
pub fn greedy_match(
    scores: &[f32],
    num_gt: usize,
    iou: impl Fn(usize, usize) -> f64,
    iou_threshold: f64,
    max_detections: usize,
) -> Vec<(usize, Option<usize>)> {
    let mut order: Vec<usize> = (0..scores.len()).collect();
    // Stable sort: ties keep detection order, as COCO's mergesort does.
    order.sort_by(|&a, &b| scores[b].total_cmp(&scores[a]));
    order.truncate(max_detections);
    let mut gt_taken = vec![false; num_gt];
    order
        .iter()
        .map(|&d| {
            // COCO: best = min(t, 1 - 1e-10); take g when iou >= best, keeping the last maximum.
            let mut best = iou_threshold.min(1.0 - 1e-10);
            let mut matched = None;
            for (g, taken) in gt_taken.iter().enumerate() {
                if *taken {
                    continue;
                }
                let v = iou(d, g);
                if v >= best {
                    best = v;
                    matched = Some(g);
                }
            }
            if let Some(g) = matched {
                gt_taken[g] = true;
            }
            (d, matched)
        })
        .collect()
}

/// [`greedy_match`] as `(score, true_positive)` records.
pub fn match_image(
    scores: &[f32],
    num_gt: usize,
    iou: impl Fn(usize, usize) -> f64,
    iou_threshold: f64,
    max_detections: usize,
) -> Vec<(f32, bool)> {
    greedy_match(scores, num_gt, iou, iou_threshold, max_detections)
        .into_iter()
        .map(|(d, g)| (scores[d], g.is_some()))
        .collect()
}

/// AP from `(score, true_positive)` records of all images and the number of ground truths, or
/// `None` when there is no ground truth.
pub fn average_precision(records: &[(f32, bool)], num_gt: usize) -> Option<f64> {
    if num_gt == 0 {
        return None;
    }
    let mut order: Vec<usize> = (0..records.len()).collect();
    order.sort_by(|&a, &b| records[b].0.total_cmp(&records[a].0));
    let (mut tp, mut fp) = (0usize, 0usize);
    let mut recall = Vec::with_capacity(order.len());
    let mut precision = Vec::with_capacity(order.len());
    for &i in &order {
        if records[i].1 {
            tp += 1;
        } else {
            fp += 1;
        }
        recall.push(tp as f64 / num_gt as f64);
        precision.push(tp as f64 / (tp + fp) as f64);
    }
    for i in (1..precision.len()).rev() {
        if precision[i] > precision[i - 1] {
            precision[i - 1] = precision[i];
        }
    }
    let sum: f64 = (0..=100)
        .map(|k| {
            let r = k as f64 * 0.01;
            // First index with recall >= r (numpy searchsorted, side="left").
            let idx = recall.partition_point(|&x| x < r);
            precision.get(idx).copied().unwrap_or(0.0)
        })
        .sum();
    Some(sum / 101.0)
}

/// Collects matches over many images, per class.
#[derive(Debug, Clone)]
pub struct ApAccumulator {
    iou_threshold: f64,
    max_detections_per_image: usize,
    records: Vec<Vec<(f32, bool)>>,
    num_gt: Vec<usize>,
}

impl ApAccumulator {
    /// An accumulator for `num_classes` classes; COCO uses 100 detections per image.
    pub fn new(num_classes: usize, iou_threshold: f64, max_detections_per_image: usize) -> Self {
        Self {
            iou_threshold,
            max_detections_per_image,
            records: vec![Vec::new(); num_classes],
            num_gt: vec![0; num_classes],
        }
    }

    /// Adds one image's detections and ground truths of class `class` (ignored when out of range).
    pub fn add_image(
        &mut self,
        class: usize,
        scores: &[f32],
        num_gt: usize,
        iou: impl Fn(usize, usize) -> f64,
    ) {
        if class >= self.records.len() {
            return;
        }
        let m = match_image(
            scores,
            num_gt,
            iou,
            self.iou_threshold,
            self.max_detections_per_image,
        );
        self.records[class].extend(m);
        self.num_gt[class] += num_gt;
    }

    /// AP of each class (`None` for classes without ground truth).
    pub fn per_class(&self) -> Vec<Option<f64>> {
        self.records
            .iter()
            .zip(&self.num_gt)
            .map(|(r, &n)| average_precision(r, n))
            .collect()
    }

    /// The mean AP over the classes with ground truth; `None` when no class has any.
    pub fn mean(&self) -> Option<f64> {
        let aps: Vec<f64> = self.per_class().into_iter().flatten().collect();
        (!aps.is_empty()).then(|| aps.iter().sum::<f64>() / aps.len() as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn perfect_detection_is_one_and_nothing_is_zero() {
        assert_eq!(average_precision(&[(0.9, true)], 1), Some(1.0));
        assert_eq!(average_precision(&[], 3), Some(0.0));
        assert_eq!(average_precision(&[(0.9, false)], 0), None);
        assert_eq!(average_precision(&[(0.9, false)], 1), Some(0.0));
    }

    #[test]
    fn hand_computed_curve() {
        // 2 GT; TP 0.9, FP 0.8, TP 0.7: recall .5 .5 1, precision 1 .5 .667 -> 1 .667 .667.
        // Thresholds 0..=0.50 (51) hit precision 1, 0.51..=1 (50) hit 2/3.
        let ap = average_precision(&[(0.8, false), (0.9, true), (0.7, true)], 2).unwrap();
        assert!(close(ap, (51.0 + 50.0 * 2.0 / 3.0) / 101.0), "{ap}");
        // 3 GT, one found by the top detection only: recall 1/3 reached at index 0 (precision 1);
        // thresholds 0..=0.33 (34) -> 1, the rest 0.
        let ap = average_precision(&[(0.9, true), (0.5, false)], 3).unwrap();
        assert!(close(ap, 34.0 / 101.0), "{ap}");
        // FP first: 1 GT, FP 0.9, TP 0.8: precision 0.5 at recall 1 for every threshold.
        let ap = average_precision(&[(0.9, false), (0.8, true)], 1).unwrap();
        assert!(close(ap, 0.5), "{ap}");
    }

    #[test]
    fn matching_is_greedy_by_score_and_one_to_one() {
        // Two detections on one GT: the higher score takes it, the other is a FP.
        let ious = [[0.6], [0.9]];
        let m = match_image(&[0.5, 0.8], 1, |d, g| ious[d][g], 0.5, 100);
        assert_eq!(m, vec![(0.8, true), (0.5, false)]);
        // A detection takes its best unmatched GT; IoU exactly at the threshold counts.
        let ious = [[0.5, 0.7], [0.5, 0.0]];
        let m = match_image(&[0.9, 0.8], 2, |d, g| ious[d][g], 0.5, 100);
        assert_eq!(m, vec![(0.9, true), (0.8, true)]);
        let m = match_image(&[0.9, 0.8], 2, |_, _| 0.49, 0.5, 100);
        assert_eq!(m, vec![(0.9, false), (0.8, false)]);
        // At most max_detections per image.
        assert_eq!(
            match_image(&[0.1, 0.2, 0.3], 0, |_, _| 0.0, 0.5, 2).len(),
            2
        );
    }

    #[test]
    fn classes_without_ground_truth_leave_the_mean() {
        let mut acc = ApAccumulator::new(3, 0.5, 100);
        acc.add_image(0, &[0.9], 1, |_, _| 0.8);
        acc.add_image(1, &[0.9], 1, |_, _| 0.1);
        acc.add_image(2, &[0.9], 0, |_, _| 0.0);
        acc.add_image(7, &[0.9], 1, |_, _| 1.0);
        assert_eq!(acc.per_class(), vec![Some(1.0), Some(0.0), None]);
        assert_eq!(acc.mean(), Some(0.5));
        assert_eq!(acc.num_gt, [1, 1, 0]);
        assert_eq!(ApAccumulator::new(2, 0.5, 100).mean(), None);
    }

    /// pycocotools on seeded random boxes (scripts/models/make_ap_fixture.py).
    #[test]
    fn matches_pycocotools() {
        let f: serde_json::Value =
            serde_json::from_str(include_str!("../../tests/fixtures/coco_ap50.json")).unwrap();
        let nc = f["num_classes"].as_u64().unwrap() as usize;
        let xywh = |v: &serde_json::Value| -> [f64; 4] {
            std::array::from_fn(|i| v["bbox"][i].as_f64().unwrap())
        };
        let iou = |a: [f64; 4], b: [f64; 4]| {
            let iw = ((a[0] + a[2]).min(b[0] + b[2]) - a[0].max(b[0])).max(0.0);
            let ih = ((a[1] + a[3]).min(b[1] + b[3]) - a[1].max(b[1])).max(0.0);
            let inter = iw * ih;
            inter / (a[2] * a[3] + b[2] * b[3] - inter)
        };
        let mut acc = ApAccumulator::new(nc, 0.5, 100);
        for img in f["images"].as_array().unwrap() {
            for class in 0..nc {
                let of = |key: &str| -> Vec<serde_json::Value> {
                    f[key]
                        .as_array()
                        .unwrap()
                        .iter()
                        .filter(|v| {
                            &v["image_id"] == img && v["class"].as_u64() == Some(class as u64)
                        })
                        .cloned()
                        .collect()
                };
                let (dets, gts) = (of("detections"), of("ground_truth"));
                let scores: Vec<f32> = dets
                    .iter()
                    .map(|d| d["score"].as_f64().unwrap() as f32)
                    .collect();
                acc.add_image(class, &scores, gts.len(), |d, g| {
                    iou(xywh(&dets[d]), xywh(&gts[g]))
                });
            }
        }
        let expected: Vec<Option<f64>> = f["ap50"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64())
            .collect();
        let got = acc.per_class();
        for (g, e) in got.iter().zip(&expected) {
            assert!(
                (g.unwrap() - e.unwrap()).abs() < 1e-12,
                "{got:?} vs pycocotools {expected:?}"
            );
        }
    }
}
