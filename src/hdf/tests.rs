use super::*;

fn params(resolution: f64, p: f64, ignore_bg: bool) -> HdfParams {
    HdfParams {
        resolution,
        max_height_percentage: p,
        ignore_bg,
    }
}

#[test]
fn near_object_with_one_bin_keeps_everything() {
    let mut f = HdfFilter::new();
    let v = [0.8, 0.9, 1.0, 1.2, 1.4];
    let d = f.run_values(&v, &params(1.0, 5.0, true));
    assert!(matches!(d, HdfDecision::KeepAll { bins: 1, .. }), "{d:?}");
}

#[test]
fn empty_or_invalid_crop_keeps_nothing() {
    let mut f = HdfFilter::new();
    let d = f.run_values(&[0.0, f64::NAN, -1.0, f64::INFINITY], &HdfParams::default());
    assert_eq!(d, HdfDecision::Empty);
}
