//! Post-processing of a YOLO `output0` tensor: decode, per-class confidence thresholds and
//! class-aware non-maximum suppression, as Ultralytics' `non_max_suppression` does with
//! `multi_label=False`.
//!
//! `output0` is `[1, 4 + nc + nm, N]`: for anchor `i`, rows `0..4` are the box centre and size
//! (`cx, cy, w, h`) in input pixels, rows `4..4+nc` the class scores (already sigmoid), and the
//! last `nm` rows (segment models) the mask coefficients. Each anchor votes for its best class;
//! it is a candidate when that score is strictly above its class's threshold. NMS keeps, in score
//! order, every candidate whose IoU with each kept box of the same class is at most the IoU
//! threshold, up to `max_detections`.

/// One decoded candidate, in model-input pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    pub class_id: u32,
    pub score: f32,
    /// `[x1, y1, x2, y2]` in input pixels.
    pub xyxy: [f32; 4],
    /// The anchor (column of `output0`) it came from: where its mask coefficients are.
    pub anchor: usize,
}

/// Shape of a YOLO `output0`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OutputLayout {
    pub num_classes: usize,
    /// Mask coefficients per anchor (0 for detect models, 32 for Ultralytics segment models).
    pub num_masks: usize,
    pub num_anchors: usize,
}

impl OutputLayout {
    pub fn rows(&self) -> usize {
        4 + self.num_classes + self.num_masks
    }

    pub fn len(&self) -> usize {
        self.rows() * self.num_anchors
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Reusable buffers for [`decode`].
#[derive(Debug, Default, Clone)]
pub struct DecodeScratch {
    best_score: Vec<f32>,
    best_class: Vec<u32>,
}

/// Decodes `output0` (`layout.len()` floats) into candidates above their class threshold.
/// `thresholds[c]` is class `c`'s confidence threshold (`layout.num_classes` entries).
/// Anchors with a non-finite box or score are skipped.
pub fn decode(
    output: &[f32],
    layout: &OutputLayout,
    thresholds: &[f32],
    scratch: &mut DecodeScratch,
    out: &mut Vec<Candidate>,
) {
    out.clear();
    let n = layout.num_anchors;
    if output.len() < layout.len()
        || thresholds.len() < layout.num_classes
        || layout.num_classes == 0
    {
        return;
    }
    // Class-major scan: each class row is contiguous, so this walks memory in order.
    scratch.best_score.clear();
    scratch.best_score.extend_from_slice(&output[4 * n..5 * n]);
    scratch.best_class.clear();
    scratch.best_class.resize(n, 0);
    for c in 1..layout.num_classes {
        let row = &output[(4 + c) * n..(5 + c) * n];
        for ((best, class), &s) in scratch
            .best_score
            .iter_mut()
            .zip(scratch.best_class.iter_mut())
            .zip(row)
        {
            if s > *best {
                *best = s;
                *class = c as u32;
            }
        }
    }
    for (i, (&score, &class)) in scratch
        .best_score
        .iter()
        .zip(&scratch.best_class)
        .enumerate()
    {
        if score.is_nan() || score <= thresholds[class as usize] {
            continue;
        }
        let (cx, cy, w, h) = (
            output[i],
            output[n + i],
            output[2 * n + i],
            output[3 * n + i],
        );
        if !(cx.is_finite() && cy.is_finite() && w.is_finite() && h.is_finite()) {
            continue;
        }
        out.push(Candidate {
            class_id: class,
            score,
            xyxy: [cx - w / 2.0, cy - h / 2.0, cx + w / 2.0, cy + h / 2.0],
            anchor: i,
        });
    }
}

/// Intersection over union of two `[x1, y1, x2, y2]` boxes; 0 when the union is empty.
#[inline]
pub fn iou(a: &[f32; 4], b: &[f32; 4]) -> f32 {
    let iw = (a[2].min(b[2]) - a[0].max(b[0])).max(0.0);
    let ih = (a[3].min(b[3]) - a[1].max(b[1])).max(0.0);
    let inter = iw * ih;
    let area_a = (a[2] - a[0]).max(0.0) * (a[3] - a[1]).max(0.0);
    let area_b = (b[2] - b[0]).max(0.0) * (b[3] - b[1]).max(0.0);
    let union = area_a + area_b - inter;
    if union > 0.0 {
        inter / union
    } else {
        0.0
    }
}

/// NMS in place: sorts `candidates` by score (highest first, ties by anchor) and keeps those not
/// suppressed (IoU above `iou_threshold` with a kept box: of the same class when `class_aware`,
/// of any class otherwise), at most `max_detections`.
pub fn nms(
    candidates: &mut Vec<Candidate>,
    iou_threshold: f32,
    max_detections: usize,
    class_aware: bool,
) {
    candidates.sort_unstable_by(|a, b| b.score.total_cmp(&a.score).then(a.anchor.cmp(&b.anchor)));
    let mut kept = 0;
    for i in 0..candidates.len() {
        if kept >= max_detections {
            break;
        }
        let c = candidates[i];
        let suppressed = candidates[..kept].iter().any(|k| {
            (!class_aware || k.class_id == c.class_id) && iou(&k.xyxy, &c.xyxy) > iou_threshold
        });
        if !suppressed {
            candidates[kept] = c;
            kept += 1;
        }
    }
    candidates.truncate(kept);
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Builds an `output0` from per-anchor (cx, cy, w, h, scores).
    fn output(anchors: &[([f32; 4], Vec<f32>)], nc: usize) -> (Vec<f32>, OutputLayout) {
        let layout = OutputLayout {
            num_classes: nc,
            num_masks: 0,
            num_anchors: anchors.len(),
        };
        let n = anchors.len();
        let mut out = vec![0.0; layout.len()];
        for (i, (b, s)) in anchors.iter().enumerate() {
            for r in 0..4 {
                out[r * n + i] = b[r];
            }
            for (c, &v) in s.iter().enumerate() {
                out[(4 + c) * n + i] = v;
            }
        }
        (out, layout)
    }

    #[test]
    fn decode_takes_the_best_class_and_applies_its_threshold() {
        let (out, layout) = output(
            &[
                ([50.0, 40.0, 20.0, 10.0], vec![0.1, 0.9]),
                ([10.0, 10.0, 4.0, 4.0], vec![0.3, 0.2]),
                ([10.0, 10.0, 4.0, 4.0], vec![0.5, 0.6]),
                ([10.0, 10.0, 4.0, 4.0], vec![0.25, 0.0]),
                ([f32::NAN, 10.0, 4.0, 4.0], vec![0.99, 0.0]),
                ([10.0, 10.0, 4.0, 4.0], vec![f32::NAN, 0.0]),
            ],
            2,
        );
        let mut c = Vec::new();
        decode(
            &out,
            &layout,
            &[0.25, 0.7],
            &mut DecodeScratch::default(),
            &mut c,
        );
        // Anchor 2's best class is 1 at 0.6 < 0.7, so it is dropped even though class 0 is 0.5;
        // anchor 3 sits exactly on the threshold (strictly greater is required).
        assert_eq!(
            c,
            vec![
                Candidate {
                    class_id: 1,
                    score: 0.9,
                    xyxy: [40.0, 35.0, 60.0, 45.0],
                    anchor: 0
                },
                Candidate {
                    class_id: 0,
                    score: 0.3,
                    xyxy: [8.0, 8.0, 12.0, 12.0],
                    anchor: 1
                },
            ]
        );
    }

    #[test]
    fn decode_rejects_short_buffers() {
        let (out, layout) = output(&[([1.0, 1.0, 1.0, 1.0], vec![0.9])], 1);
        let mut c = vec![];
        decode(
            &out[..3],
            &layout,
            &[0.1],
            &mut DecodeScratch::default(),
            &mut c,
        );
        assert!(c.is_empty());
    }

    #[test]
    fn iou_of_known_boxes() {
        assert_eq!(
            iou(&[0.0, 0.0, 10.0, 10.0], &[5.0, 0.0, 15.0, 10.0]),
            50.0 / 150.0
        );
        assert_eq!(iou(&[0.0, 0.0, 1.0, 1.0], &[2.0, 2.0, 3.0, 3.0]), 0.0);
        assert_eq!(iou(&[0.0, 0.0, 0.0, 0.0], &[0.0, 0.0, 0.0, 0.0]), 0.0);
    }

    fn cand(class_id: u32, score: f32, xyxy: [f32; 4], anchor: usize) -> Candidate {
        Candidate {
            class_id,
            score,
            xyxy,
            anchor,
        }
    }

    #[test]
    fn nms_is_class_aware_and_bounded() {
        let mut c = vec![
            cand(0, 0.5, [0.0, 0.0, 10.0, 10.0], 0),
            cand(0, 0.9, [1.0, 0.0, 11.0, 10.0], 1),
            cand(1, 0.8, [1.0, 0.0, 11.0, 10.0], 2),
            cand(0, 0.7, [50.0, 50.0, 60.0, 60.0], 3),
            // IoU with anchor 1 is 50/150 = 0.33: kept at threshold 0.5.
            cand(0, 0.6, [6.0, 0.0, 16.0, 10.0], 4),
        ];
        let mut all = c.clone();
        nms(&mut c, 0.5, 300, true);
        let anchors: Vec<usize> = c.iter().map(|k| k.anchor).collect();
        assert_eq!(anchors, vec![1, 2, 3, 4]);
        // Across classes: the class-1 box on top of anchor 1 goes too.
        let mut agnostic = all.clone();
        nms(&mut agnostic, 0.5, 300, false);
        let anchors: Vec<usize> = agnostic.iter().map(|k| k.anchor).collect();
        assert_eq!(anchors, vec![1, 3, 4]);
        nms(&mut all, 0.3, 2, true);
        let anchors: Vec<usize> = all.iter().map(|k| k.anchor).collect();
        assert_eq!(anchors, vec![1, 2]);
    }

    proptest! {
        #[test]
        fn nms_output_is_sorted_and_pairwise_below_threshold(
            boxes in prop::collection::vec((0u32..3, 0.0f32..1.0, 0.0f32..50.0, 0.0f32..50.0, 1.0f32..30.0, 1.0f32..30.0), 0..60),
            thr in 0.1f32..0.9,
        ) {
            let mut c: Vec<Candidate> = boxes
                .iter()
                .enumerate()
                .map(|(i, &(k, s, x, y, w, h))| cand(k, s, [x, y, x + w, y + h], i))
                .collect();
            let before = c.clone();
            nms(&mut c, thr, 300, true);
            prop_assert!(c.windows(2).all(|w| w[0].score >= w[1].score));
            for (i, a) in c.iter().enumerate() {
                for b in &c[i + 1..] {
                    prop_assert!(a.class_id != b.class_id || iou(&a.xyxy, &b.xyxy) <= thr);
                }
            }
            // Every dropped candidate is suppressed by a kept, higher-scored box of its class.
            for d in before.iter().filter(|d| !c.iter().any(|k| k.anchor == d.anchor)) {
                prop_assert!(c.iter().any(|k| k.class_id == d.class_id && k.score >= d.score && iou(&k.xyxy, &d.xyxy) > thr));
            }
        }
    }
}
