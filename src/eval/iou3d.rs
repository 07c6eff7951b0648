//! 3D IoU between an estimated box and a ground-truth box, on upright boxes: prisms along the
//! camera Y axis over a convex footprint in the camera's X-Z plane.
//!
//! The estimate is upright by construction (paper mode: axis-aligned; oriented mode: yawed about
//! Y). The ground-truth box is exact when one of its axes is parallel to the camera Y axis (a
//! level camera and an upright object); otherwise it is replaced by the prism over the convex
//! hull of its corners' X-Z projection and their Y range, which contains it.

use crate::geometry::oriented::convex_hull;
use crate::geometry::{Pose3D, PoseMode};
use crate::recording::model_box::GtBox3D;

/// A prism along camera Y: a convex, counter-clockwise footprint `(x, z)` and a Y range, metres.
#[derive(Debug, Clone, PartialEq)]
pub struct UprightBox {
    pub footprint: Vec<[f64; 2]>,
    pub y_min: f64,
    pub y_max: f64,
}

impl UprightBox {
    /// The box of a pose estimate: paper mode is axis-aligned in the camera frame (its yaw is
    /// reported, not applied to the box); oriented mode is the rectangle rotated by its yaw.
    pub fn from_pose(pose: &Pose3D, mode: PoseMode) -> Self {
        let yaw = match mode {
            PoseMode::Paper => 0.0,
            PoseMode::Oriented => pose.yaw_rad,
        };
        let (c, s) = (yaw.cos(), yaw.sin());
        let (hl, hw) = (pose.size_m[0] / 2.0, pose.size_m[2] / 2.0);
        let [cx, _, cz] = pose.center_m;
        let mut corners: Vec<[f64; 2]> = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
            .iter()
            .map(|&(a, b)| [cx + a * hl * c - b * hw * s, cz + a * hl * s + b * hw * c])
            .collect();
        let mut footprint = Vec::with_capacity(4);
        convex_hull(&mut corners, &mut footprint);
        Self {
            footprint,
            y_min: pose.center_m[1] - pose.size_m[1] / 2.0,
            y_max: pose.center_m[1] + pose.size_m[1] / 2.0,
        }
    }

    /// The ground-truth box as an upright prism (exact for an upright box, see the module doc).
    pub fn from_gt(gt: &GtBox3D) -> Self {
        let mut xz: Vec<[f64; 2]> = gt.corners_m.iter().map(|p| [p[0], p[2]]).collect();
        let mut footprint = Vec::with_capacity(8);
        convex_hull(&mut xz, &mut footprint);
        Self {
            footprint,
            y_min: gt.aabb_min_m[1],
            y_max: gt.aabb_max_m[1],
        }
    }

    pub fn volume(&self) -> f64 {
        polygon_area(&self.footprint) * (self.y_max - self.y_min).max(0.0)
    }
}

fn cross(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// Area of a simple polygon (shoelace), non-negative.
pub fn polygon_area(poly: &[[f64; 2]]) -> f64 {
    if poly.len() < 3 {
        return 0.0;
    }
    let mut twice = 0.0;
    for i in 0..poly.len() {
        let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
        twice += a[0] * b[1] - b[0] * a[1];
    }
    (twice / 2.0).abs()
}

/// The intersection of two convex counter-clockwise polygons (Sutherland-Hodgman).
pub fn clip_convex(subject: &[[f64; 2]], clip: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut out: Vec<[f64; 2]> = subject.to_vec();
    if clip.len() < 3 {
        return Vec::new();
    }
    for i in 0..clip.len() {
        if out.is_empty() {
            break;
        }
        let (a, b) = (clip[i], clip[(i + 1) % clip.len()]);
        let input = std::mem::take(&mut out);
        for j in 0..input.len() {
            let (p, q) = (input[j], input[(j + 1) % input.len()]);
            let (dp, dq) = (cross(a, b, p), cross(a, b, q));
            if dp >= 0.0 {
                out.push(p);
            }
            if (dp >= 0.0) != (dq >= 0.0) {
                let t = dp / (dp - dq);
                out.push([p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])]);
            }
        }
    }
    out
}

/// Intersection over union of two upright boxes; 0 when the union has no volume.
pub fn iou(a: &UprightBox, b: &UprightBox) -> f64 {
    let dy = (a.y_max.min(b.y_max) - a.y_min.max(b.y_min)).max(0.0);
    let inter = if dy > 0.0 {
        polygon_area(&clip_convex(&a.footprint, &b.footprint)) * dy
    } else {
        0.0
    };
    let union = a.volume() + b.volume() - inter;
    if union > 0.0 && union.is_finite() && inter.is_finite() {
        (inter / union).clamp(0.0, 1.0)
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(center: [f64; 3], size: [f64; 3], yaw: f64) -> Pose3D {
        Pose3D {
            center_m: center,
            size_m: size,
            yaw_rad: yaw,
            points: 1,
        }
    }

    #[test]
    fn identical_boxes_have_iou_one() {
        let a = UprightBox::from_pose(
            &pose([0.0, 0.0, 3.0], [1.0, 0.5, 2.0], 0.4),
            PoseMode::Oriented,
        );
        assert!((iou(&a, &a) - 1.0).abs() < 1e-12);
        assert!((a.volume() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn half_overlap_along_x() {
        let a = UprightBox::from_pose(
            &pose([0.0, 0.0, 3.0], [2.0, 1.0, 1.0], 0.0),
            PoseMode::Paper,
        );
        let b = UprightBox::from_pose(
            &pose([1.0, 0.0, 3.0], [2.0, 1.0, 1.0], 0.0),
            PoseMode::Paper,
        );
        // Intersection 1, union 3.
        assert!((iou(&a, &b) - 1.0 / 3.0).abs() < 1e-12);
        let c = UprightBox::from_pose(
            &pose([0.0, 5.0, 3.0], [2.0, 1.0, 1.0], 0.0),
            PoseMode::Paper,
        );
        assert_eq!(iou(&a, &c), 0.0);
    }

    #[test]
    fn rotated_square_in_square() {
        // A unit square rotated 45 degrees inside a square of side sqrt(2) (its bounding box).
        let a = UprightBox::from_pose(
            &pose(
                [0.0, 0.0, 0.0],
                [1.0, 1.0, 1.0],
                std::f64::consts::FRAC_PI_4,
            ),
            PoseMode::Oriented,
        );
        let s = 2f64.sqrt();
        let b = UprightBox::from_pose(&pose([0.0, 0.0, 0.0], [s, 1.0, s], 0.0), PoseMode::Paper);
        assert!((iou(&a, &b) - 0.5).abs() < 1e-12, "{}", iou(&a, &b));
    }

    #[test]
    fn gt_box_of_an_upright_model_is_exact() {
        use crate::recording::{model_box::gt_box, GtPose, ModelInfo};
        let model = ModelInfo {
            min_mm: [-500.0, -100.0, -200.0],
            size_mm: [1000.0, 200.0, 400.0],
            diameter_mm: None,
        };
        let yaw: f64 = 0.3;
        let (c, s) = (yaw.cos(), yaw.sin());
        // Rotation about camera Y that maps model X to (c, 0, s).
        let gt = gt_box(
            &model,
            &GtPose {
                obj_id: 1,
                cam_r_m2c: [c, 0.0, -s, 0.0, 1.0, 0.0, s, 0.0, c],
                cam_t_m2c_mm: [0.0, 0.0, 3000.0],
            },
        );
        let g = UprightBox::from_gt(&gt);
        assert!((g.volume() - 0.08).abs() < 1e-12);
        let est = UprightBox::from_pose(
            &pose([0.0, 0.0, 3.0], [1.0, 0.2, 0.4], yaw),
            PoseMode::Oriented,
        );
        assert!((iou(&g, &est) - 1.0).abs() < 1e-9);
    }
}
