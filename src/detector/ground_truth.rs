//! The `ground_truth` detector: returns the boxes a recorded frame carries, with score 1, as if
//! a perfect 2D detector had found them. For tests, evaluation and demos on recordings with
//! ground truth.

use super::{Detection2D, Detector, DetectorError, LOCO_CLASSES};
use crate::frame::CameraFrame;

/// Returns the ground-truth boxes of each frame, mapped to class ids by a class table.
#[derive(Debug, Clone)]
pub struct GroundTruthDetector {
    class_names: Vec<String>,
}

impl GroundTruthDetector {
    /// With `class_names` as the class table (class id = index): usually the recording's
    /// `classes.json` names.
    pub fn new(class_names: Vec<String>) -> Self {
        Self { class_names }
    }

    /// The class table a `ground_truth` detector uses for a source that names `source_classes`:
    /// the LOCO classes first (so class ids agree with the YOLO models), then any other class
    /// the source names.
    pub fn class_table(source_classes: impl IntoIterator<Item = String>) -> Vec<String> {
        let mut names: Vec<String> = LOCO_CLASSES.iter().map(|s| s.to_string()).collect();
        for c in source_classes {
            if !names.contains(&c) {
                names.push(c);
            }
        }
        names
    }

    /// With the LOCO class table.
    pub fn loco() -> Self {
        Self::new(LOCO_CLASSES.iter().map(|s| s.to_string()).collect())
    }
}

impl Detector for GroundTruthDetector {
    fn name(&self) -> &str {
        "ground_truth"
    }

    fn class_names(&self) -> &[String] {
        &self.class_names
    }

    fn detect(
        &mut self,
        frame: &CameraFrame,
        out: &mut Vec<Detection2D>,
    ) -> Result<(), DetectorError> {
        out.clear();
        let gt = frame
            .ground_truth
            .as_ref()
            .ok_or(DetectorError::NoGroundTruth)?;
        for b in gt {
            let class_id = self
                .class_names
                .iter()
                .position(|n| *n == b.class_name)
                .ok_or_else(|| DetectorError::UnknownClass(b.class_name.clone()))?;
            // The table is a Vec of class names; its length fits u32 in any real model.
            let class_id = u32::try_from(class_id).unwrap_or(u32::MAX);
            out.push(Detection2D::ground_truth(class_id, b.bbox, None));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::GroundTruthBox;
    use crate::image::PixelBox;

    #[test]
    fn returns_the_frames_boxes_with_class_ids() {
        let mut d = GroundTruthDetector::loco();
        let bbox = PixelBox {
            x1: 1,
            y1: 2,
            x2: 3,
            y2: 4,
        };
        let frame = CameraFrame {
            ground_truth: Some(vec![GroundTruthBox {
                gt_idx: 0,
                class_name: "pallet".into(),
                bbox,
            }]),
            ..Default::default()
        };
        let mut out = Vec::new();
        d.detect(&frame, &mut out).unwrap();
        assert_eq!(out.len(), 1);
        assert_eq!(out[0].class_id, 1);
        assert_eq!(out[0].bbox, bbox);
        assert_eq!(out[0].score, 1.0);
        let no_gt = CameraFrame::default();
        assert!(matches!(
            d.detect(&no_gt, &mut out),
            Err(DetectorError::NoGroundTruth)
        ));
        let mut other = frame.clone();
        if let Some(g) = other.ground_truth.as_mut() {
            g[0].class_name = "cat".into();
        }
        assert!(matches!(
            d.detect(&other, &mut out),
            Err(DetectorError::UnknownClass(_))
        ));
    }
}
