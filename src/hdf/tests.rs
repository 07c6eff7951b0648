//! Tests of the paper-mode filter: one per consequence of `shared/docs/hdf-reference.md`, NumPy's
//! binning edge cases, properties, and the mask-for-mask cross-check against the NumPy reference
//! (`scripts/hdf_reference.py` -> `tests/data/hdf_reference.json`).

use proptest::prelude::*;

use super::*;
use crate::image::PixelBox;

fn params(resolution: f64, p: f64, ignore_bg: bool) -> HdfParams {
    HdfParams {
        resolution,
        max_height_percentage: p,
        ignore_bg,
    }
}

/// `n` copies of `v`.
fn rep(v: f64, n: usize) -> impl Iterator<Item = f64> {
    std::iter::repeat_n(v, n)
}

/// The kept values of `values` under `decision`.
fn kept(values: &[f64], d: &HdfDecision) -> Vec<f64> {
    values.iter().copied().filter(|&v| d.keeps(v)).collect()
}

/// With `min = 0.5`, `max = 8.5` and `r = 1` the bin count is `round_half_even(8.5) = 8` and the
/// edges are exactly `0.5, 1.5, ..., 8.5` (step 1): every test below can name its edges.
fn with_unit_edges(rest: impl IntoIterator<Item = f64>) -> Vec<f64> {
    let mut v = vec![0.5, 8.5];
    v.extend(rest);
    v
}

#[test]
fn near_object_with_one_bin_keeps_everything() {
    let mut f = HdfFilter::new();
    let v = [0.8, 0.9, 1.0, 1.2, 1.4];
    let d = f.run_values(&v, &params(1.0, 5.0, true));
    assert!(matches!(d, HdfDecision::KeepAll { bins: 1, .. }), "{d:?}");
    assert_eq!(kept(&v, &d), v);
}

#[test]
fn empty_or_invalid_crop_keeps_nothing() {
    let mut f = HdfFilter::new();
    let d = f.run_values(&[0.0, f64::NAN, -1.0, f64::INFINITY], &HdfParams::default());
    assert_eq!(d, HdfDecision::Empty);
    assert_eq!(f.run_values(&[], &HdfParams::default()), HdfDecision::Empty);
}

#[test]
fn bin_count_uses_max_and_rounds_half_to_even() {
    assert_eq!(bin_count(8.5, 1.0), 8);
    assert_eq!(bin_count(9.5, 1.0), 10);
    assert_eq!(bin_count(2.5, 1.0), 2);
    assert_eq!(bin_count(0.4, 1.0), 1);
    assert_eq!(bin_count(1.49, 1.0), 1);
    assert_eq!(bin_count(3.25, 10.0), 32);
    assert_eq!(bin_count(f64::NAN, 10.0), 1);
    assert_eq!(bin_count(1e300, 10.0), MAX_BINS);
    // max(V), not max(V) - min(V): a crop from 7 m to 8 m gets 8 bins at r = 1.
    let mut f = HdfFilter::new();
    let d = f.run_values(&[7.0, 7.5, 8.0], &params(1.0, 5.0, false));
    assert_eq!(d.bins(), 8);
}

#[test]
fn value_on_an_edge_goes_to_the_upper_bin_and_last_bin_is_closed() {
    let mut f = HdfFilter::new();
    let v = with_unit_edges([1.5, 7.5, 1.4999999999999998]);
    f.run_values(&v, &params(1.0, 5.0, false));
    assert_eq!(f.edges, vec![0.5, 1.5, 2.5, 3.5, 4.5, 5.5, 6.5, 7.5, 8.5]);
    // np.histogram([0.5, 8.5, 1.5, 7.5, 1.4999999999999998], bins=8)
    assert_eq!(f.hist, vec![2, 1, 0, 0, 0, 0, 0, 2]);
}

#[test]
fn min_equal_max_widens_the_range_by_half_a_metre() {
    let mut f = HdfFilter::new();
    let v = vec![2.0; 30];
    let d = f.run_values(&v, &params(10.0, 5.0, false));
    // n = 20 bins over [1.5, 2.5]: the values fall in bin 10, the region is bins 9..=11.
    assert_eq!(f.edges.first(), Some(&1.5));
    assert_eq!(f.edges.last(), Some(&2.5));
    assert_eq!(f.hist[10], 30);
    match d {
        HdfDecision::Region {
            bins,
            chosen,
            lower_m,
            upper_m,
            ..
        } => {
            assert_eq!((bins, chosen.left, chosen.right), (20, 9, 11));
            assert!(lower_m < 2.0 && 2.0 < upper_m);
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(kept(&v, &d).len(), 30);
    // One value, one bin at r = 1: kept.
    let d = f.run_values(&[0.7], &params(1.0, 5.0, true));
    assert!(matches!(d, HdfDecision::KeepAll { bins: 1, .. }));
}

#[test]
fn right_boundary_bin_is_excluded_but_for_its_left_edge_and_left_bin_is_included() {
    // hist = [1, 2, 50, 2, 0, 0, 0, 1]; min_height = 2.5, peak bin 2, region bins 1..=3,
    // bounds e[1] = 1.5 and e[3] = 3.5.
    let v = with_unit_edges([1.5, 1.6, 3.5, 3.6].into_iter().chain(rep(3.0, 50)));
    let mut f = HdfFilter::new();
    let d = f.run_values(&v, &params(1.0, 5.0, false));
    assert_eq!(f.hist, vec![1, 2, 50, 2, 0, 0, 0, 1]);
    match d {
        HdfDecision::Region {
            chosen,
            lower_m,
            upper_m,
            regions,
            ..
        } => {
            assert_eq!((chosen.left, chosen.right, chosen.count), (1, 3, 54));
            assert_eq!((lower_m, upper_m, regions), (1.5, 3.5, 1));
        }
        other => panic!("{other:?}"),
    }
    let k = kept(&v, &d);
    assert!(
        k.contains(&1.5) && k.contains(&1.6),
        "left boundary bin is kept"
    );
    assert!(k.contains(&3.5), "a value exactly on e[right] is kept");
    assert!(
        !k.contains(&3.6),
        "the rest of the right boundary bin is not"
    );
    assert!(!k.contains(&0.5) && !k.contains(&8.5));
    assert_eq!(k.len(), 53);
}

#[test]
fn regions_grow_with_min_height_not_threshold() {
    // p = 10: min_height = 2; mean = 32 / 8 = 4 is the threshold. Bins of 3 are above min_height
    // and extend the region to bins 0..=4, though they are below the threshold.
    let v = with_unit_edges(
        rep(2.0, 3)
            .chain(rep(3.0, 20))
            .chain(rep(4.0, 3))
            .chain(rep(7.0, 4)),
    );
    let mut f = HdfFilter::new();
    let d = f.run_values(&v, &params(1.0, 10.0, false));
    assert_eq!(f.hist, vec![1, 3, 20, 3, 0, 0, 4, 1]);
    match d {
        HdfDecision::Region {
            chosen, upper_m, ..
        } => {
            assert_eq!((chosen.peak, chosen.left, chosen.right), (2, 0, 4));
            assert_eq!(upper_m, 4.5);
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn no_peak_in_a_flat_histogram_keeps_all() {
    // 1..=8 m at r = 1: 8 bins of width 7/8, one value each; mean 1 = threshold, no bin above.
    let v: Vec<f64> = (1..=8).map(f64::from).collect();
    let mut f = HdfFilter::new();
    let d = f.run_values(&v, &params(1.0, 5.0, true));
    assert_eq!(f.hist, vec![1; 8]);
    assert!(matches!(d, HdfDecision::KeepAll { bins: 8, .. }), "{d:?}");
    assert_eq!(kept(&v, &d), v);
}

#[test]
fn ignore_bg_skips_the_largest_region_when_it_touches_the_last_bin() {
    // An object of 20 pixels at 3 m in front of a wall of 40 pixels at 8.4 m (last bin).
    let v = with_unit_edges(rep(3.0, 20).chain(rep(8.4, 40)));
    let mut f = HdfFilter::new();
    let bg = f.run_values(&v, &params(1.0, 5.0, false));
    let obj = f.run_values(&v, &params(1.0, 5.0, true));
    match (bg, obj) {
        (
            HdfDecision::Region {
                chosen: a,
                regions: 2,
                ..
            },
            HdfDecision::Region {
                chosen: b,
                lower_m,
                upper_m,
                ..
            },
        ) => {
            assert_eq!(a.right, 7, "without ignore_bg the largest region, the wall");
            assert_eq!((b.left, b.right), (1, 3));
            assert_eq!((lower_m, upper_m), (1.5, 3.5));
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(kept(&v, &obj), vec![3.0; 20]);
}

#[test]
fn ignore_bg_falls_back_to_the_first_region_when_all_touch_the_last_bin() {
    let v = with_unit_edges(rep(8.0, 30));
    let mut f = HdfFilter::new();
    let a = f.run_values(&v, &params(1.0, 5.0, false));
    let b = f.run_values(&v, &params(1.0, 5.0, true));
    assert_eq!(a, b);
}

#[test]
fn a_peak_in_the_farthest_bin_can_leave_an_empty_mask() {
    // Region bins 6..=7, bounds e[6] = 6.5 .. e[7] = 7.5: the peak's values at 8.4 are cut away.
    let v = with_unit_edges(rep(8.4, 50));
    let mut f = HdfFilter::new();
    let d = f.run_values(&v, &params(1.0, 5.0, true));
    match d {
        HdfDecision::Region { chosen, .. } => assert_eq!((chosen.left, chosen.right), (6, 7)),
        other => panic!("{other:?}"),
    }
    assert!(kept(&v, &d).is_empty());
}

#[test]
fn equal_counts_keep_ascending_peak_order() {
    // Two regions of 20 at bins 2 and 5: the first (lower peak) wins.
    let v = with_unit_edges(rep(3.0, 20).chain(rep(6.0, 20)));
    let mut f = HdfFilter::new();
    let d = f.run_values(&v, &params(1.0, 5.0, false));
    match d {
        HdfDecision::Region {
            chosen, regions, ..
        } => {
            assert_eq!(regions, 2);
            assert_eq!((chosen.peak, chosen.left, chosen.right), (2, 1, 3));
        }
        other => panic!("{other:?}"),
    }
    // One more pixel at 6 m and the second wins.
    let v = with_unit_edges(rep(3.0, 20).chain(rep(6.0, 21)));
    let d = f.run_values(&v, &params(1.0, 5.0, false));
    assert!(matches!(d, HdfDecision::Region { chosen, .. } if chosen.peak == 5));
}

#[test]
fn peaks_of_one_run_are_one_region() {
    let v = with_unit_edges(rep(3.0, 20).chain(rep(4.0, 20)));
    let mut f = HdfFilter::new();
    let d = f.run_values(&v, &params(1.0, 5.0, false));
    assert!(
        matches!(d, HdfDecision::Region { regions: 1, chosen, .. }
            if (chosen.peak, chosen.left, chosen.right) == (2, 1, 4)),
        "{d:?}"
    );
}

/// The kept pixels of `roi` in a full-image mask (255 = kept), as the core computes them.
fn kept_mask(depth: &DepthImage, roi: &Roi<'_>, d: &HdfDecision) -> Vec<u8> {
    let mut mask = vec![0u8; depth.len()];
    let w = depth.width;
    if let Some(range) = d.kept_range() {
        crate::image::with_depth_view!(depth, |view| {
            if let Some(keys) = view.key_range(&range) {
                roi.for_each_kept(&view, &keys, |u, v, _| mask[v * w + u] = 255);
            }
        });
    }
    mask
}

#[test]
fn kept_pixels_match_the_decision_and_nothing_outside_the_box() {
    let raw: Vec<u16> = (0..24)
        .map(|i| if i % 5 == 0 { 0 } else { 2000 + (i % 3) * 1000 })
        .collect();
    let depth = DepthImage::from_raw_u16(6, 4, raw, 1.0).unwrap();
    let roi = Roi::boxed(PixelBox {
        x1: 1,
        y1: 1,
        x2: 4,
        y2: 2,
    });
    let mut f = HdfFilter::new();
    let d = f.run(&depth, &roi, &params(10.0, 5.0, false));
    let mask = kept_mask(&depth, &roi, &d);
    for v in 0..4 {
        for u in 0..6 {
            let inside = (1..=4).contains(&u) && (1..=2).contains(&v);
            let expect = inside && d.keeps(depth.get(u, v).unwrap());
            assert_eq!(mask[v * 6 + u] == 255, expect, "({u}, {v})");
        }
    }
    // A box outside the image reads nothing.
    let outside = Roi::boxed(PixelBox {
        x1: 5,
        y1: 0,
        x2: 9,
        y2: 1,
    });
    assert_eq!(
        f.run(&depth, &outside, &params(10.0, 5.0, false)),
        HdfDecision::Empty
    );
    // Nor does a mask of the wrong length.
    assert_eq!(
        f.run(
            &depth,
            &Roi::masked(roi.bbox, &[255; 3]),
            &params(10.0, 5.0, false)
        ),
        HdfDecision::Empty
    );
}

#[test]
fn roi_mask_narrows_the_region() {
    let bbox = PixelBox {
        x1: 0,
        y1: 0,
        x2: 3,
        y2: 0,
    };
    let inst = [255, 0, 0, 0];
    let mut f = HdfFilter::new();
    let raw = DepthImage::from_raw_u16(4, 1, vec![1000, 5000, 5000, 5000], 1.0).unwrap();
    let metric = DepthImage::from_metres(4, 1, vec![1.0, 5.0, 5.0, 5.0]).unwrap();
    for depth in [raw, metric] {
        let d = f.run(&depth, &Roi::masked(bbox, &inst), &params(10.0, 5.0, false));
        assert_eq!(d.valid(), 1);
    }
}

#[test]
fn params_validation() {
    assert!(HdfParams::default().validate().is_ok());
    assert!(params(0.0, 5.0, true).validate().is_err());
    assert!(params(f64::NAN, 5.0, true).validate().is_err());
    assert!(params(1.0, 101.0, true).validate().is_err());
}

// ---- properties ----

/// A crop of mm-quantised depth: a few clusters, floor-like ramps and invalid pixels.
fn crop_strategy() -> impl Strategy<Value = Vec<f64>> {
    let value = prop_oneof![
        6 => (300u32..12_000).prop_map(|mm| f64::from(mm) / 1000.0),
        1 => Just(0.0),
        1 => Just(f64::NAN),
        1 => Just(-0.5),
    ];
    let cluster = (300u32..12_000, 0u32..400, 1usize..60).prop_flat_map(|(c, s, n)| {
        proptest::collection::vec(0..=2 * s, n).prop_map(move |offs| {
            offs.into_iter()
                .map(|o| f64::from((c + o).saturating_sub(s).max(1)) / 1000.0)
                .collect::<Vec<_>>()
        })
    });
    (
        proptest::collection::vec(cluster, 0..4),
        proptest::collection::vec(value, 0..40),
    )
        .prop_map(|(clusters, noise)| {
            let mut v: Vec<f64> = clusters.into_iter().flatten().collect();
            v.extend(noise);
            v
        })
}

fn params_strategy() -> impl Strategy<Value = HdfParams> {
    (
        prop_oneof![Just(1.0), Just(10.0), Just(100.0), 0.5f64..200.0],
        prop_oneof![Just(5.0), Just(10.0), 0.0f64..=100.0],
        any::<bool>(),
    )
        .prop_map(|(r, p, b)| params(r, p, b))
}

proptest! {
    #[test]
    fn kept_pixels_are_valid_and_bounds_lie_in_the_range(v in crop_strategy(), p in params_strategy()) {
        let mut f = HdfFilter::new();
        let d = f.run_values(&v, &p);
        for &x in &v {
            if d.keeps(x) {
                prop_assert!(is_valid_depth(x));
            }
        }
        let valid: Vec<f64> = v.iter().copied().filter(|&x| is_valid_depth(x)).collect();
        prop_assert_eq!(d.valid(), valid.len());
        if let HdfDecision::Region { lower_m, upper_m, bins, chosen, .. } = d {
            let lo = valid.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = valid.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let (lo, hi) = if lo == hi { (lo - 0.5, hi + 0.5) } else { (lo, hi) };
            prop_assert!(lo <= lower_m && lower_m <= upper_m && upper_m <= hi,
                "{lo} <= {lower_m} <= {upper_m} <= {hi}");
            prop_assert!(chosen.left <= chosen.peak && chosen.peak <= chosen.right);
            prop_assert!(chosen.right < bins);
            let max_valid = valid.iter().copied().fold(0.0, f64::max);
            prop_assert_eq!(bins, bin_count(max_valid, p.resolution));
        }
    }

    #[test]
    fn same_input_same_mask_with_fresh_or_reused_state(
        v in crop_strategy(), other in crop_strategy(), p in params_strategy(), q in params_strategy()
    ) {
        let mut reused = HdfFilter::new();
        reused.run_values(&other, &q);
        let a = reused.run_values(&v, &p);
        let b = HdfFilter::new().run_values(&v, &p);
        prop_assert_eq!(a, b);
        prop_assert_eq!(kept(&v, &a), kept(&v, &b));
    }

    #[test]
    fn histogram_counts_every_valid_value(v in crop_strategy(), p in params_strategy()) {
        let mut f = HdfFilter::new();
        let d = f.run_values(&v, &p);
        if d != HdfDecision::Empty {
            prop_assert_eq!(f.hist.iter().sum::<u64>() as usize, d.valid());
            prop_assert_eq!(f.hist.len(), d.bins());
            // Every valid value lies in its bin's [e[i], e[i+1]) (the last bin closed).
            let n = f.hist.len();
            let mut counts = vec![0u64; n];
            for &x in v.iter().filter(|&&x| is_valid_depth(x)) {
                let i = (0..n).find(|&i| x >= f.edges[i] && (x < f.edges[i + 1] || (i == n - 1 && x <= f.edges[n])));
                prop_assert!(i.is_some(), "{x} in no bin");
                if let Some(i) = i { counts[i] += 1; }
            }
            prop_assert_eq!(&counts, &f.hist);
        }
    }

    /// Raw 16-bit depth (binned through the raw-value table, inside a larger image, plain or
    /// masked) and the same values converted to metres as the reference converts them (`raw *
    /// scale / 1000`, binned in `f64`) give the same decision, the same histogram and the same
    /// kept pixels.
    #[test]
    fn raw_depth_and_its_metres_agree(
        raw in proptest::collection::vec(prop_oneof![
            4 => 300u16..12_000,
            1 => Just(0u16),
            2 => 1u16..=u16::MAX,
        ], 1..300),
        scale in prop_oneof![Just(1.0), Just(0.1), Just(0.125), 0.05f64..2.0],
        p in params_strategy(),
        w in 1usize..40,
        pad in 0usize..3,
        fill in prop_oneof![Just(0u16), Just(u16::MAX), Just(3000u16)],
        masked in any::<bool>(),
    ) {
        let h = raw.len().div_ceil(w).max(1);
        let mut crop = raw.clone();
        crop.resize(w * h, 0);
        let (iw, ih) = (w + 2 * pad, h + 2 * pad);
        let mut image = vec![fill; iw * ih];
        for y in 0..h {
            for x in 0..w {
                image[(y + pad) * iw + x + pad] = crop[y * w + x];
            }
        }
        let depth = DepthImage::from_raw_u16(iw, ih, image, scale).unwrap();
        let bbox = PixelBox { x1: pad, y1: pad, x2: pad + w - 1, y2: pad + h - 1 };
        let mask: Vec<u8> = (0..w * h).map(|i| if i % 3 == 1 { 0 } else { 255 }).collect();
        let roi = if masked { Roi::masked(bbox, &mask) } else { Roi::boxed(bbox) };
        let metres: Vec<f64> = crop
            .iter()
            .enumerate()
            .map(|(i, &r)| {
                let inside = !masked || mask[i] != 0;
                if inside && r != 0 { f64::from(r) * scale / 1000.0 } else { 0.0 }
            })
            .collect();
        let mut a = HdfFilter::new();
        let mut b = HdfFilter::new();
        let da = a.run(&depth, &roi, &p);
        let db = b.run_values(&metres, &p);
        prop_assert_eq!(da, db);
        if da != HdfDecision::Empty {
            prop_assert_eq!(&a.hist, &b.hist);
            prop_assert_eq!(&a.edges, &b.edges);
        }
        let kept = kept_mask(&depth, &roi, &da);
        for y in 0..h {
            for x in 0..w {
                let want = db.keeps(metres[y * w + x]);
                prop_assert_eq!(kept[(y + pad) * iw + x + pad] == 255, want);
            }
        }
    }

    /// `f32` metres (binned by key runs with few bins, compacted into `f64` with many, plain or
    /// masked) and the same values widened to `f64` give the same decision, histogram and kept
    /// pixels.
    #[test]
    fn metric_depth_and_its_f64_values_agree(
        raw in proptest::collection::vec(prop_oneof![
            4 => (300u32..12_000).prop_map(|mm| mm as f32 / 1000.0),
            1 => Just(0.0f32),
            1 => Just(f32::NAN),
            1 => Just(-1.0f32),
            1 => 0.1f32..60.0,
        ], 1..300),
        p in params_strategy(),
        w in 1usize..40,
        masked in any::<bool>(),
    ) {
        let h = raw.len().div_ceil(w).max(1);
        let mut m = raw.clone();
        m.resize(w * h, 0.0);
        let depth = DepthImage::from_metres(w, h, m.clone()).unwrap();
        let bbox = PixelBox { x1: 0, y1: 0, x2: w - 1, y2: h - 1 };
        let mask: Vec<u8> = (0..w * h).map(|i| if i % 3 == 1 { 0 } else { 255 }).collect();
        let roi = if masked { Roi::masked(bbox, &mask) } else { Roi::boxed(bbox) };
        let values: Vec<f64> = m
            .iter()
            .enumerate()
            .map(|(i, &d)| if !masked || mask[i] != 0 { f64::from(d) } else { 0.0 })
            .collect();
        let mut a = HdfFilter::new();
        let mut b = HdfFilter::new();
        let da = a.run(&depth, &roi, &p);
        let db = b.run_values(&values, &p);
        prop_assert_eq!(da, db);
        if da != HdfDecision::Empty {
            prop_assert_eq!(&a.hist, &b.hist);
            prop_assert_eq!(&a.edges, &b.edges);
        }
        let kept = kept_mask(&depth, &roi, &da);
        for (i, &v) in values.iter().enumerate() {
            prop_assert_eq!(kept[i] == 255, db.keeps(v));
        }
    }

    /// Values exactly on the edges and one ulp either side, where the histogram's fast path
    /// must hand over to the exact one.
    #[test]
    fn values_on_and_beside_every_edge_land_in_their_bins(
        lo in 0.2f64..12.0,
        span in prop_oneof![1e-9f64..1e-6, 1e-3f64..0.1, 0.1f64..20.0],
        res in prop_oneof![Just(1.0), Just(10.0), Just(100.0), 1.0f64..300.0],
    ) {
        let hi = lo + span;
        let n = bin_count(hi, res);
        let step = (hi - lo) / n as f64;
        let mut v = vec![lo, hi];
        for i in 0..=n {
            let e = if i == n { hi } else { i as f64 * step + lo };
            v.extend([e.next_down(), e, e.next_up()].into_iter().filter(|x| (lo..=hi).contains(x)));
        }
        let mut f = HdfFilter::new();
        let d = f.run_values(&v, &params(res, 5.0, true));
        prop_assert_eq!(d.bins(), n);
        let mut counts = vec![0u64; n];
        for &x in &v {
            let i = (0..n).rev().find(|&i| x >= f.edges[i]).unwrap_or(0);
            counts[i] += 1;
        }
        prop_assert_eq!(&counts, &f.hist);
    }
}

// ---- cross-check against the NumPy reference ----

#[test]
fn matches_the_numpy_reference_mask_for_mask() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/hdf_reference.json");
    let text = std::fs::read_to_string(path).expect("tests/data/hdf_reference.json");
    let root: serde_json::Value = serde_json::from_str(&text).unwrap();
    let cases = root["cases"].as_array().unwrap();
    assert!(cases.len() >= 200);
    let mut f = HdfFilter::new();
    let mut failures = Vec::new();
    for case in cases {
        let id = case["id"].as_u64().unwrap();
        let (w, h) = (
            case["width"].as_u64().unwrap() as usize,
            case["height"].as_u64().unwrap() as usize,
        );
        let scale = case["depth_scale"].as_f64().unwrap();
        // As the sensor gives it (no reading, NaN in the reference's metres, is raw 0), and
        // as the reference's metres: `raw * scale / 1000` in f64, NaN kept.
        let cells = case["raw"].as_array().unwrap();
        let raw: Vec<u16> = cells
            .iter()
            .map(|r| r.as_u64().map_or(0, |v| v as u16))
            .collect();
        let metres: Vec<f64> = cells
            .iter()
            .map(|r| {
                r.as_i64()
                    .map_or(f64::NAN, |raw| raw as f64 * scale / 1000.0)
            })
            .collect();
        let depth = DepthImage::from_raw_u16(w, h, raw, scale).unwrap();
        let p = params(
            case["resolution"].as_f64().unwrap(),
            case["max_height_percentage"].as_f64().unwrap(),
            case["ignore_bg"].as_bool().unwrap(),
        );
        let roi = Roi::boxed(PixelBox {
            x1: 0,
            y1: 0,
            x2: w - 1,
            y2: h - 1,
        });
        let d = f.run(&depth, &roi, &p);
        let mask = kept_mask(&depth, &roi, &d);
        let got: String = mask
            .iter()
            .map(|&m| if m == 255 { '1' } else { '0' })
            .collect();
        let from_metres = f.run_values(&metres, &p);
        let got_metres: String = metres
            .iter()
            .map(|&m| if from_metres.keeps(m) { '1' } else { '0' })
            .collect();
        if from_metres != d || got_metres != got {
            failures.push(format!("case {id}: raw {d:?} != metres {from_metres:?}"));
        }
        let expected = &case["expected"];
        let kind_ok = match (expected["kind"].as_str().unwrap(), d) {
            ("empty", HdfDecision::Empty) => true,
            ("keep_all", HdfDecision::KeepAll { bins, .. }) => {
                bins as u64 == expected["bins"].as_u64().unwrap()
            }
            (
                "region",
                HdfDecision::Region {
                    bins,
                    regions,
                    chosen,
                    lower_m,
                    upper_m,
                    ..
                },
            ) => {
                bins as u64 == expected["bins"].as_u64().unwrap()
                    && regions as u64 == expected["regions"].as_u64().unwrap()
                    && chosen.left as u64 == expected["left"].as_u64().unwrap()
                    && chosen.right as u64 == expected["right"].as_u64().unwrap()
                    && chosen.count == expected["count"].as_u64().unwrap()
                    && lower_m.to_bits() == expected["lower_bits"].as_u64().unwrap()
                    && upper_m.to_bits() == expected["upper_bits"].as_u64().unwrap()
            }
            _ => false,
        };
        if !kind_ok || got != case["mask"].as_str().unwrap() {
            failures.push(format!("case {id}: expected {expected}, got {d:?}"));
        }
    }
    assert!(
        failures.is_empty(),
        "{} mismatches:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

#[test]
fn kept_range_is_keeps_with_validity_included() {
    let region = |lower_m: f64, upper_m: f64| HdfDecision::Region {
        bins: 3,
        valid: 10,
        regions: 1,
        chosen: PeakRegion {
            peak: 1,
            left: 0,
            right: 1,
            count: 10,
        },
        lower_m,
        upper_m,
    };
    let decisions = [
        HdfDecision::Empty,
        HdfDecision::KeepAll {
            bins: 1,
            valid: 3,
            min_m: 1.0,
            max_m: 2.0,
        },
        region(1.0, 2.0),
        // min == max below 0.5 m widens the range below zero.
        region(-0.2, 0.3),
        region(0.3, 0.3),
    ];
    let values = [
        0.0,
        -0.0,
        -1.0,
        f64::from_bits(1),
        f64::MIN_POSITIVE,
        0.3,
        1.0,
        1.5,
        2.0,
        2.0f64.next_up(),
        f64::MAX,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NAN,
    ];
    for d in &decisions {
        for &v in &values {
            let want = match *d {
                HdfDecision::Empty => false,
                HdfDecision::KeepAll { .. } => is_valid_depth(v),
                HdfDecision::Region {
                    lower_m, upper_m, ..
                } => is_valid_depth(v) && lower_m <= v && v <= upper_m,
            };
            assert_eq!(d.keeps(v), want, "{d:?} {v}");
        }
    }
}

/// The depth gate's re-decision (ours): the paper's bins and regions, the first region
/// reaching into the limits, clipped to them.
#[test]
fn limit_picks_the_largest_region_within_the_limits_and_clips_it() {
    let mut f = HdfFilter::new();
    // Edges 0.5, 1.5, ..., 8.5: an object in bin 3 (3.5..4.5), more background in bin 6 (6.5..7.5).
    let v = with_unit_edges(rep(4.0, 40).chain(rep(7.0, 60)));
    let p = params(1.0, 5.0, false);
    let d = f.run_values(&v, &p);
    assert_eq!(kept(&v, &d), rep(7.0, 60).collect::<Vec<_>>());
    // The background lies past a 6 m limit: the object's region is chosen.
    let limits = DepthRange {
        lo_m: DepthRange::ALL.lo_m,
        hi_m: 6.0,
    };
    let g = f.limit(d, limits, &p);
    assert_eq!(kept(&v, &g), rep(4.0, 40).collect::<Vec<_>>());
    let HdfDecision::Region {
        lower_m, upper_m, ..
    } = g
    else {
        panic!("{g:?}");
    };
    assert_eq!((lower_m, upper_m), (2.5, 4.5));
    // Limits the paper's choice already lies in change nothing.
    let wide = DepthRange {
        lo_m: 1.0,
        hi_m: 8.0,
    };
    let d = f.run_values(&v, &p);
    assert_eq!(f.limit(d, wide, &p), d);
    // A region that reaches past a limit is clipped to it.
    let clip = DepthRange {
        lo_m: 6.8,
        hi_m: 8.0,
    };
    let c = f.limit(d, clip, &p);
    assert!(matches!(c, HdfDecision::Region { lower_m, .. } if lower_m == 6.8));
    // No region within the limits, nothing kept or no peak: the decision is unchanged.
    let none = DepthRange {
        lo_m: 0.6,
        hi_m: 0.9,
    };
    assert_eq!(f.limit(d, none, &p), d);
    let flat = f.run_values(&[0.8, 0.9, 1.0], &p);
    assert_eq!(f.limit(flat, none, &p), flat);
    assert_eq!(f.limit(HdfDecision::Empty, none, &p), HdfDecision::Empty);
}

/// `frame_check`'s re-decision (ours): the paper's regions, the largest that frames its box.
#[test]
fn framing_keeps_a_framing_region_and_else_takes_the_largest_that_frames() {
    let mut f = HdfFilter::new();
    // Edges 0.5, 1.5, ..., 8.5: an occluder in bin 1 (most pixels), the object in bin 3, more
    // of what lies behind in bin 6.
    let v = with_unit_edges(rep(2.0, 90).chain(rep(4.0, 40)).chain(rep(7.0, 60)));
    let p = params(1.0, 5.0, false);
    // Which of the three depths a decision keeps.
    let keeps = |d: &HdfDecision| [2.0, 4.0, 7.0].map(|z| d.keeps(z));
    let d = f.run_values(&v, &p);
    assert_eq!(keeps(&d), [true, false, false]);
    // Only the object's depths reach every side of the box.
    let object = |r: DepthRange| r.keeps(4.0) && !r.keeps(2.0);
    assert_eq!(keeps(&f.framing(d, None, &p, object)), [false, true, false]);
    // Both the object and what lies behind frame it: the one with more pixels is kept...
    let not_occluder = |r: DepthRange| !r.keeps(2.0);
    assert_eq!(
        keeps(&f.framing(d, None, &p, not_occluder)),
        [false, false, true]
    );
    // ... unless the depth gate's limits cut what lies behind off.
    let limits = DepthRange {
        lo_m: DepthRange::ALL.lo_m,
        hi_m: 6.0,
    };
    let g = f.framing(d, Some(limits), &p, not_occluder);
    assert_eq!(keeps(&g), [false, true, false], "{g:?} {d:?}");
    // A region that frames its box is kept; none that does, or no region: unchanged.
    assert_eq!(f.framing(d, None, &p, |_| true), d);
    assert_eq!(f.framing(d, None, &p, |_| false), d);
    let flat = f.run_values(&[0.8, 0.9, 1.0], &p);
    assert_eq!(f.framing(flat, None, &p, object), flat);
    assert_eq!(
        f.framing(HdfDecision::Empty, None, &p, object),
        HdfDecision::Empty
    );
    // A framing region with less than a quarter of the first choice's pixels is passed over:
    // 20 pixels of 90 (the object's) here, the 60 behind taken instead when they frame too.
    let small = with_unit_edges(rep(2.0, 90).chain(rep(4.0, 20)).chain(rep(7.0, 60)));
    let d_small = f.run_values(&small, &p);
    assert_eq!(keeps(&d_small), [true, false, false]);
    assert_eq!(f.framing(d_small, None, &p, object), d_small);
    assert_eq!(
        keeps(&f.framing(d_small, None, &p, not_occluder)),
        [false, false, true]
    );
    const { assert!(20.0 < FRAMING_MIN_SHARE * 90.0 && 60.0 >= FRAMING_MIN_SHARE * 90.0) };
}

/// `frame_check` with `ignore_bg`: the regions reaching the farthest bin are the last resort,
/// as in `limit`.
#[test]
fn framing_takes_a_region_reaching_the_farthest_bin_only_when_no_other_frames() {
    let mut f = HdfFilter::new();
    // Edges 0.5, 1.5, ..., 8.5: an occluder in bin 1 (most pixels), something in bin 3, and the
    // object in bin 6 with a wall behind it in the farthest bin, one run of bins (a mesh
    // stillage before a wall at its own depth): its region reaches the farthest bin.
    let v = with_unit_edges(
        rep(2.0, 90)
            .chain(rep(4.0, 40))
            .chain(rep(7.0, 60))
            .chain(rep(8.0, 20)),
    );
    let p = params(1.0, 5.0, true);
    let keeps = |d: &HdfDecision| [2.0, 4.0, 7.0].map(|z| d.keeps(z));
    let d = f.run_values(&v, &p);
    assert_eq!(keeps(&d), [true, false, false]);
    // Only the farthest region frames the box: it is taken.
    let far = |r: DepthRange| r.keeps(7.0) && !r.keeps(2.0);
    assert_eq!(keeps(&f.framing(d, None, &p, far)), [false, false, true]);
    // Another region frames it too: that one is taken, though it holds fewer pixels.
    let not_occluder = |r: DepthRange| !r.keeps(2.0);
    assert_eq!(
        keeps(&f.framing(d, None, &p, not_occluder)),
        [false, true, false]
    );
    // Without ignore_bg the farthest is one region among the others: the largest frames.
    let q = params(1.0, 5.0, false);
    let d = f.run_values(&v, &q);
    assert_eq!(
        keeps(&f.framing(d, None, &q, not_occluder)),
        [false, false, true]
    );
}
