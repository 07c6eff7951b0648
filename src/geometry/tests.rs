use super::*;
use crate::image::PixelBox;

#[test]
fn paper_pose_of_a_flat_patch() {
    let k = Intrinsics {
        fx: 100.0,
        fy: 100.0,
        cx: 1.0,
        cy: 1.0,
    };
    let mut depth = DepthImage::new(3, 3);
    depth.depth_m.iter_mut().for_each(|d| *d = 2.0);
    let roi = Roi::boxed(PixelBox {
        x1: 0,
        y1: 0,
        x2: 2,
        y2: 2,
    });
    let decision = HdfDecision::KeepAll {
        bins: 1,
        valid: 9,
        min_m: 2.0,
        max_m: 2.0,
    };
    let pose = PoseEstimator::new()
        .estimate(&depth, &roi, &decision, &k, PoseMode::Paper)
        .unwrap();
    assert_eq!(pose.points, 9);
    assert_eq!(pose.center_m, [0.0, 0.0, 2.0]);
    assert!((pose.size_m[0] - 0.04).abs() < 1e-12);
    // Point I is (-0.02, 2), Point II the first of the equally close points, the same one.
    assert_eq!(pose.yaw_rad, 0.0);
}
