//! 3D IoU between an estimated box and a ground-truth box, gravity-aligned: both boxes are put
//! in the evaluation's floor frame (the recording's floor from its extrinsics, else the
//! camera's -Y as up, [`Gravity::axes`]) and compared as upright prisms over their footprints on
//! the floor.
//!
//! A box that is upright in that frame (a ground-truth object standing on the floor, an amodal
//! estimate with the same up, any box of a level camera's paper or oriented pose) is exact; a
//! tilted one (a pitched camera's paper or oriented box, whose axes are the camera's) is replaced
//! by the prism over the convex hull of its corners' footprint and their height range, which
//! contains it.

use crate::geometry::amodal::dot;
use crate::geometry::oriented::convex_hull;
use crate::geometry::{Gravity, Pose3D};
use crate::recording::model_box::GtBox3D;

/// A prism along the frame's up: a convex, counter-clockwise footprint `(along e1, along e2)` and
/// a height range, metres.
#[derive(Debug, Clone, PartialEq)]
pub struct UprightBox {
    pub footprint: Vec<[f64; 2]>,
    pub y_min: f64,
    pub y_max: f64,
}

impl UprightBox {
    /// The prism of camera-frame `corners` in the floor frame of `frame` (camera X and Z as
    /// the footprint's axes when it has no heading).
    pub fn from_corners(corners: &[[f64; 3]], frame: &Gravity) -> Self {
        let (e1, e2) = frame.axes().unwrap_or(([1.0, 0.0, 0.0], [0.0, 0.0, 1.0]));
        let mut flat: Vec<[f64; 2]> = corners.iter().map(|&p| [dot(p, e1), dot(p, e2)]).collect();
        let mut footprint = Vec::with_capacity(8);
        convex_hull(&mut flat, &mut footprint);
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for &p in corners {
            let h = dot(p, frame.up);
            lo = lo.min(h);
            hi = hi.max(h);
        }
        Self {
            footprint,
            y_min: lo,
            y_max: hi,
        }
    }

    /// The box of a pose estimate ([`Pose3D::corners`]: paper mode axis-aligned in the camera
    /// frame, its yaw reported and not applied; oriented mode yawed about the camera's -Y;
    /// amodal mode yawed about its own up).
    pub fn from_pose(pose: &Pose3D, frame: &Gravity) -> Self {
        Self::from_corners(&pose.corners(), frame)
    }

    /// The ground-truth box.
    pub fn from_gt(gt: &GtBox3D, frame: &Gravity) -> Self {
        Self::from_corners(&gt.corners_m, frame)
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

    use crate::geometry::{Assumed, PoseMode, CAMERA_UP};

    const CAM: Gravity = Gravity::CAMERA;

    fn pose(center: [f64; 3], size: [f64; 3], yaw: f64, mode: PoseMode) -> Pose3D {
        Pose3D {
            center_m: center,
            surface_m: center,
            surface: crate::geometry::SurfacePoint::Median,
            size_m: size,
            yaw_rad: yaw,
            points: 1,
            up: CAMERA_UP,
            assumed: Assumed::default(),
            mode,
        }
    }

    #[test]
    fn identical_boxes_have_iou_one() {
        let a = UprightBox::from_pose(
            &pose([0.0, 0.0, 3.0], [1.0, 0.5, 2.0], 0.4, PoseMode::Oriented),
            &CAM,
        );
        assert!((iou(&a, &a) - 1.0).abs() < 1e-12);
        assert!((a.volume() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn half_overlap_along_x() {
        let a = UprightBox::from_pose(
            &pose([0.0, 0.0, 3.0], [2.0, 1.0, 1.0], 0.0, PoseMode::Paper),
            &CAM,
        );
        let b = UprightBox::from_pose(
            &pose([1.0, 0.0, 3.0], [2.0, 1.0, 1.0], 0.0, PoseMode::Paper),
            &CAM,
        );
        // Intersection 1, union 3.
        assert!((iou(&a, &b) - 1.0 / 3.0).abs() < 1e-12);
        let c = UprightBox::from_pose(
            &pose([0.0, 5.0, 3.0], [2.0, 1.0, 1.0], 0.0, PoseMode::Paper),
            &CAM,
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
                PoseMode::Oriented,
            ),
            &CAM,
        );
        let s = 2f64.sqrt();
        let b = UprightBox::from_pose(
            &pose([0.0, 0.0, 0.0], [s, 1.0, s], 0.0, PoseMode::Paper),
            &CAM,
        );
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
                inst_id: None,
                vel_w_mps: None,
            },
        );
        let g = UprightBox::from_gt(&gt, &CAM);
        assert!((g.volume() - 0.08).abs() < 1e-12);
        let est = UprightBox::from_pose(
            &pose([0.0, 0.0, 3.0], [1.0, 0.2, 0.4], yaw, PoseMode::Oriented),
            &CAM,
        );
        assert!((iou(&g, &est) - 1.0).abs() < 1e-9);
    }
}
