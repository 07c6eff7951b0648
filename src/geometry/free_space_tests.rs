use super::*;
use crate::geometry::amodal::{self, Scratch, SizePrior};

const K: Intrinsics = Intrinsics {
    fx: 400.0,
    fy: 400.0,
    cx: 320.0,
    cy: 240.0,
};

/// A level camera 1 m above the floor: up is camera -Y, the floor 1 m below.
const LEVEL: Gravity = Gravity {
    up: [0.0, -1.0, 0.0],
    offset_m: Some(1.0),
};

fn prior() -> SizePrior {
    SizePrior {
        length_m: [0.8, 1.2, 1.25],
        width_m: [0.6, 0.8, 1.05],
        height_m: [0.5, 0.6, 0.7],
        on_floor: false,
        forks_m: 0.0,
        footprints_m: Default::default(),
        motion: Default::default(),
    }
}

/// A depth image (millimetres) where every pixel reads `far_m`, except those whose ray hits the
/// solid box `[x0, x1] x [y0, y1] x [z0, z1]` (camera frame) first.
fn scene(far_m: f64, solid: [[f64; 2]; 3]) -> Vec<u16> {
    let mut d = vec![0u16; 640 * 480];
    for v in 0..480 {
        for u in 0..640 {
            let ray = [
                (u as f64 + 0.5 - K.cx) / K.fx,
                (v as f64 + 0.5 - K.cy) / K.fy,
            ];
            // The nearest z at which the ray is inside the box (slab test on x and y).
            let mut lo = solid[2][0];
            let mut hi = solid[2][1];
            for a in 0..2 {
                if ray[a].abs() < 1e-12 {
                    if !(solid[a][0] <= 0.0 && 0.0 <= solid[a][1]) {
                        hi = -1.0;
                    }
                    continue;
                }
                let (t0, t1) = (solid[a][0] / ray[a], solid[a][1] / ray[a]);
                lo = lo.max(t0.min(t1));
                hi = hi.min(t0.max(t1));
            }
            let z = if lo <= hi { lo } else { far_m };
            d[v * 640 + u] = (z * 1000.0).round() as u16;
        }
    }
    d
}

/// The points of the solid's face nearest the camera (z = z0) inside the image, with no cut.
fn front_face(solid: [[f64; 2]; 3]) -> Vec<[f64; 3]> {
    let mut pts = Vec::new();
    let z = solid[2][0];
    for i in 0..=20 {
        for j in 0..=10 {
            let x = solid[0][0] + (solid[0][1] - solid[0][0]) * i as f64 / 20.0;
            let y = solid[1][0] + (solid[1][1] - solid[1][0]) * j as f64 / 10.0;
            pts.push([x, y, z]);
        }
    }
    pts
}

fn choose_on(depth: &[u16], pts: &[[f64; 3]]) -> (FloorBox, FloorBox) {
    choose_with(depth, pts, &LEVEL, &prior())
}

/// The default reading of the fit of `pts` and the one [`choose`] keeps.
fn choose_with(
    depth: &[u16],
    pts: &[[f64; 3]],
    gravity: &Gravity,
    pr: &SizePrior,
) -> (FloorBox, FloorBox) {
    choose_spans(depth, &spans_of(pts, gravity, pr), gravity)
}

/// The amodal fit's spans of `pts` (none cut off), trimmed, read as a mask's.
fn spans_of(pts: &[[f64; 3]], gravity: &Gravity, pr: &SizePrior) -> amodal::Spans {
    let cut = vec![0i8; pts.len()];
    let options = amodal::FitOptions {
        trim: true,
        ..Default::default()
    };
    amodal::fit_spans(
        pts,
        &cut,
        gravity,
        Some(pr),
        options,
        &mut Scratch::default(),
    )
    .unwrap()
}

/// The default reading of `spans` and the one [`choose`] takes on the 640 x 480 `depth`.
fn choose_spans(depth: &[u16], spans: &amodal::Spans, gravity: &Gravity) -> (FloorBox, FloorBox) {
    let view = DepthView {
        width: 640,
        height: 480,
        data: depth,
        scale: 1.0,
    };
    (
        spans.reading(Growth::default()),
        choose(&view, &K, gravity, spans).unwrap().0,
    )
}

#[test]
fn a_lone_face_in_front_of_a_wall_keeps_the_typical_depth_behind_it() {
    // A 1.2 m face, 0.6 m high, at 4 m, its unseen depth hidden: whatever is behind it, the
    // camera cannot see there. The default reading (0.8 m behind the face) stays.
    let solid = [[-0.6, 0.6], [0.4, 1.0], [4.0, 4.8]];
    let depth = scene(9.0, solid);
    let (default, chosen) = choose_on(&depth, &front_face(solid));
    assert_eq!(default, chosen);
    assert!((chosen.size[2] - 0.8).abs() < 0.02, "{chosen:?}");
}

/// A level camera 0.8 m above the floor, and the prior of a 0.15 m high slab.
fn slab_on_floor() -> (Gravity, SizePrior) {
    let gravity = Gravity {
        up: [0.0, -1.0, 0.0],
        offset_m: Some(0.8),
    };
    let pr = SizePrior {
        height_m: [0.1, 0.15, 0.2],
        ..prior()
    };
    (gravity, pr)
}

#[test]
fn a_low_object_shallower_than_the_typical_is_not_grown_into_the_free_space_behind_it() {
    // A half-pallet-like slab, 1.2 m wide, 0.15 m high and only 0.6 m deep, on the floor 0.8 m
    // below the camera. Only its front face is kept, so its depth is unknown; grown to the
    // typical 0.8 m the box would claim 0.2 m behind it that the camera sees through (over the
    // slab, to the far wall); grown halfway from the smallest to the typical (0.7 m) it claims
    // only what the slab itself hides.
    let solid = [[-0.6, 0.6], [0.65, 0.8], [2.0, 2.6]];
    let depth = scene(12.0, solid);
    let (gravity, pr) = slab_on_floor();
    let (default, chosen) = choose_with(&depth, &front_face(solid), &gravity, &pr);
    assert!((default.size[2] - 0.8).abs() < 0.02, "{default:?}");
    assert!((chosen.size[2] - 0.7).abs() < 0.02, "{chosen:?}");
    assert_eq!(chosen.yaw_rad, default.yaw_rad);
    assert_eq!(chosen.size[0], default.size[0]);
    assert_eq!(chosen.assumed, default.assumed);
}

#[test]
fn a_box_seen_whole_is_left_as_it_is() {
    // A slab of the typical 1.2 x 0.8 m seen with its top: both extents are measured (the one
    // along the line of sight, whose far end may hide, at least the typical), nothing is grown,
    // so the image is not even read (here it has no readings at all).
    let solid = [[-0.6, 0.6], [0.65, 0.8], [2.0, 2.8]];
    let mut pts = front_face(solid);
    for i in 0..=20 {
        for j in 0..=10 {
            let x = -0.6 + 1.2 * i as f64 / 20.0;
            pts.push([x, 0.65, 2.0 + 0.8 * j as f64 / 10.0]);
        }
    }
    let (gravity, pr) = slab_on_floor();
    let (default, chosen) = choose_with(&vec![0u16; 640 * 480], &pts, &gravity, &pr);
    assert_eq!(default.assumed.bits() & 0b101, 0, "{default:?}");
    assert_eq!(default, chosen);
}

#[test]
fn samples_off_the_image_or_without_a_reading_say_nothing() {
    let depth = vec![0u16; 640 * 480];
    let view = DepthView {
        width: 640,
        height: 480,
        data: &depth[..],
        scale: 1.0,
    };
    for c in [
        [0.0, 0.0, 2.0],
        [100.0, 0.0, 2.0],
        [0.0, 0.0, -2.0],
        [f64::NAN, 0.0, 2.0],
        [0.0, f64::INFINITY, 2.0],
    ] {
        assert!(!seen_through(&view, &K, c), "{c:?}");
    }
}

#[test]
fn a_box_grown_sideways_into_free_space_is_turned_to_grow_where_the_camera_cannot_see() {
    // A pallet-truck-like object, 0.7 m across and 1.7 m deep, 1.3 m high on the floor 1 m
    // below a level camera (so its top is not seen), to the right of the line of sight. Its
    // front face is seen whole and the first 0.55 m of its left side; a neighbour hides the
    // rest. Read with the 0.7 m across for the length (as the ranges' misfits alone read it:
    // it is the nearer to the class's smallest length), the box grows to the typical 1.6 m
    // sideways, where the camera sees the far wall; taken for the width, the length grows
    // along the line of sight, behind the object's own front face, where the camera cannot
    // see.
    let gravity = LEVEL;
    let pr = SizePrior {
        length_m: [1.15, 1.6, 2.0],
        width_m: [0.5, 0.56, 0.75],
        height_m: [1.15, 1.3, 1.4],
        on_floor: true,
        forks_m: 0.0,
        footprints_m: Default::default(),
        motion: Default::default(),
    };
    let object = [[0.5, 1.2], [-0.3, 1.0], [3.0, 4.7]];
    let neighbour = [[0.1, 0.45], [-0.3, 1.0], [3.6, 4.7]];
    let depth: Vec<u16> = scene(12.0, object)
        .iter()
        .zip(scene(12.0, neighbour))
        .map(|(&a, b)| a.min(b))
        .collect();
    let mut pts = front_face(object);
    for i in 0..=11 {
        for j in 0..=10 {
            let y = -0.3 + 1.3 * j as f64 / 10.0;
            pts.push([0.5, y, 3.0 + 0.55 * i as f64 / 11.0]);
        }
    }
    let quarter = std::f64::consts::FRAC_PI_2;
    // The fit itself reads the length along the line of sight: a 0.7 m face seen whole is far
    // likelier the class's width than its length, and the 0.55 m seen of the side is at least
    // that much of either.
    let spans = spans_of(&pts, &gravity, &pr);
    let fitted = spans.reading(Growth::default());
    assert!((fitted.yaw_rad.abs() - quarter).abs() < 0.05, "{fitted:?}");
    assert!(spans.swappable());
    // Turned the other way, the free-space check turns it back.
    let (default, chosen) = choose_spans(&depth, &spans.swapped(), &gravity);
    // The default: its length across the image (yaw 0), assumed.
    assert!(default.yaw_rad.abs() < 0.05, "{default:?}");
    assert!(default.assumed.length, "{default:?}");
    // Chosen: the length along the line of sight (yaw a quarter turn on), its far part behind
    // the front face, the measured 0.7 m across kept as the width.
    assert!((chosen.yaw_rad.abs() - quarter).abs() < 0.05, "{chosen:?}");
    assert!(chosen.size[0] >= 1.15, "{chosen:?}");
    assert!((chosen.size[2] - 0.67).abs() < 0.05, "{chosen:?}");
    assert!(chosen.center[1] > 3.0 + 0.55, "{chosen:?}");
    assert!(
        chosen.center[0] > 0.5 && chosen.center[0] < 1.2,
        "{chosen:?}"
    );
}
