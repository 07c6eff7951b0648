//! The ground-truth 3D box of an instance: the model's box `[min, min + size]` (millimetres, model
//! frame, from `models_info.json`) placed in the camera frame by `cam_R_m2c` / `cam_t_m2c`, in
//! metres; and the ground-truth yaw about the camera Y axis.

use nalgebra::{Matrix3, Vector3};

use super::{GtPose, ModelInfo};

/// The ground-truth box of one instance, camera frame, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GtBox3D {
    /// The 8 corners; corner `i` takes `max` on axis `a` when bit `a` of `i` is set.
    pub corners_m: [[f64; 3]; 8],
    /// The model box centre, transformed.
    pub center_m: [f64; 3],
    /// The model box size (along the model's axes), metres.
    pub size_m: [f64; 3],
    /// Axis-aligned (camera-frame) bounds of the corners.
    pub aabb_min_m: [f64; 3],
    pub aabb_max_m: [f64; 3],
}

/// Transforms a model-frame point in millimetres to a camera-frame point in metres.
fn to_camera_m(r: &Matrix3<f64>, t_mm: &Vector3<f64>, p_mm: Vector3<f64>) -> [f64; 3] {
    let c = (r * p_mm + t_mm) / 1000.0;
    [c.x, c.y, c.z]
}

/// The ground-truth 3D box of an instance with pose `pose` and model box `model`.
pub fn gt_box(model: &ModelInfo, pose: &GtPose) -> GtBox3D {
    let r = pose.rotation();
    let t = Vector3::from_column_slice(&pose.cam_t_m2c_mm);
    let min = Vector3::from_column_slice(&model.min_mm);
    let size = Vector3::from_column_slice(&model.size_mm);
    let mut corners_m = [[0.0; 3]; 8];
    let mut aabb_min_m = [f64::INFINITY; 3];
    let mut aabb_max_m = [f64::NEG_INFINITY; 3];
    for (i, corner) in corners_m.iter_mut().enumerate() {
        let mut p = min;
        for a in 0..3 {
            if i & (1 << a) != 0 {
                p[a] += size[a];
            }
        }
        *corner = to_camera_m(&r, &t, p);
        for a in 0..3 {
            aabb_min_m[a] = aabb_min_m[a].min(corner[a]);
            aabb_max_m[a] = aabb_max_m[a].max(corner[a]);
        }
    }
    GtBox3D {
        corners_m,
        center_m: to_camera_m(&r, &t, min + size / 2.0),
        size_m: [size.x / 1000.0, size.y / 1000.0, size.z / 1000.0],
        aabb_min_m,
        aabb_max_m,
    }
}

/// The ground-truth yaw about the camera Y axis, radians: the direction of the model's X axis in
/// the camera's X-Z plane, `atan2(R[2][0], R[0][0])` (measured from camera +X towards +Z, the
/// same sense as the paper's `atan2(z2 - z1, x2 - x1)`). `None` when the model's X axis is
/// (nearly) parallel to the camera's Y axis, where yaw is undefined.
pub fn gt_yaw_rad(pose: &GtPose) -> Option<f64> {
    let r = &pose.cam_r_m2c;
    let (x, z) = (r[0], r[6]);
    if x.hypot(z) < 1e-6 {
        None
    } else {
        Some(z.atan2(x))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotated_box_corners_and_centre() {
        // A 1000 x 200 x 400 mm box centred on its origin, yawed by 90 degrees about Y, 3 m ahead.
        let model = ModelInfo {
            min_mm: [-500.0, -100.0, -200.0],
            size_mm: [1000.0, 200.0, 400.0],
            diameter_mm: None,
        };
        // Columns of R are the model axes in the camera frame: X -> -Z, Z -> +X.
        let pose = GtPose {
            obj_id: 1,
            cam_r_m2c: [0.0, 0.0, 1.0, 0.0, 1.0, 0.0, -1.0, 0.0, 0.0],
            cam_t_m2c_mm: [100.0, 0.0, 3000.0],
            inst_id: None,
            vel_w_mps: None,
        };
        let b = gt_box(&model, &pose);
        for a in 0..3 {
            assert!((b.center_m[a] - [0.1, 0.0, 3.0][a]).abs() < 1e-12);
        }
        // Model X (1 m) now lies along camera -Z; model Z (0.4 m) along camera X.
        let ext: Vec<f64> = (0..3).map(|a| b.aabb_max_m[a] - b.aabb_min_m[a]).collect();
        assert!((ext[0] - 0.4).abs() < 1e-12 && (ext[1] - 0.2).abs() < 1e-12);
        assert!((ext[2] - 1.0).abs() < 1e-12, "{ext:?}");
        for a in 0..3 {
            assert!((b.corners_m[0][a] - [-0.1, -0.1, 3.5][a]).abs() < 1e-12);
        }
        assert_eq!(b.size_m, [1.0, 0.2, 0.4]);
        let yaw = gt_yaw_rad(&pose).unwrap();
        assert!((yaw + std::f64::consts::FRAC_PI_2).abs() < 1e-12, "{yaw}");
    }

    #[test]
    fn yaw_is_undefined_when_model_x_points_along_camera_y() {
        let pose = GtPose {
            obj_id: 1,
            cam_r_m2c: [0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0],
            cam_t_m2c_mm: [0.0; 3],
            inst_id: None,
            vel_w_mps: None,
        };
        assert_eq!(gt_yaw_rad(&pose), None);
    }
}
