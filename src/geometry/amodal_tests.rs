//! Known answers for the amodal pose: boxes standing on a floor, ray-cast into a depth image
//! (one face, two faces, occluded, cut off at the image border, a pitched camera, a neighbour
//! read with the object), estimated
//! through [`PoseEstimator::estimate_with`] as the perception core calls it.

use super::*;
use crate::geometry::floor::FloorPlane;
use crate::geometry::{
    AmodalContext, Intrinsics, Pose3D, PoseEstimator, PoseMode, SurfacePoint,
    FLOOR_BAND_MIN_POINTS, HEIGHT_TRIM_TOLERANCE_M,
};
use crate::image::{DepthImage, DepthRange, PixelBox, Roi};
use proptest::strategy::Strategy as _;

pub(crate) const K: Intrinsics = Intrinsics {
    fx: 400.0,
    fy: 400.0,
    cx: 320.0,
    cy: 240.0,
};

/// A box, world frame (Z up, floor Z = 0): centre of its bottom at `(x, y, z0)`, yaw about Z
/// from +X, size [length, width, height].
#[derive(Clone, Copy)]
pub(crate) struct Solid {
    pub(crate) x: f64,
    pub(crate) y: f64,
    pub(crate) yaw: f64,
    pub(crate) size: [f64; 3],
    /// The height of its bottom above the floor (0: standing on it).
    pub(crate) z0: f64,
}

impl Solid {
    /// A box standing on the floor.
    pub(crate) fn standing(x: f64, y: f64, yaw: f64, size: [f64; 3]) -> Self {
        Self {
            x,
            y,
            yaw,
            size,
            z0: 0.0,
        }
    }
}

/// A camera at height `h` looking along world +Y, pitched down by `pitch`: world-to-camera.
pub(crate) struct Cam {
    pub(crate) h: f64,
    pub(crate) pitch: f64,
}

impl Cam {
    /// Camera-frame direction of world vector `v`.
    fn rot(&self, v: [f64; 3]) -> [f64; 3] {
        // Level camera: X_cam = X_w, Y_cam = -Z_w, Z_cam = Y_w; then pitch about X_cam.
        let (x, y, z) = (v[0], -v[2], v[1]);
        let (s, c) = self.pitch.sin_cos();
        [x, c * y - s * z, s * y + c * z]
    }

    fn unrot(&self, v: [f64; 3]) -> [f64; 3] {
        let (s, c) = self.pitch.sin_cos();
        let (x, y, z) = (v[0], c * v[1] + s * v[2], -s * v[1] + c * v[2]);
        [x, z, -y]
    }

    fn to_cam(&self, p: [f64; 3]) -> [f64; 3] {
        self.rot([p[0], p[1], p[2] - self.h])
    }

    pub(crate) fn floor(&self) -> FloorPlane {
        FloorPlane::from_height_pitch(self.h, self.pitch).unwrap()
    }
}

/// Ray-box intersection in the box's frame (slabs): the ray parameter of the first hit.
fn hit(o: [f64; 3], d: [f64; 3], s: &Solid) -> Option<f64> {
    let (sn, cs) = s.yaw.sin_cos();
    let local = |v: [f64; 3], p: bool| {
        let (x, y) = if p {
            (v[0] - s.x, v[1] - s.y)
        } else {
            (v[0], v[1])
        };
        [cs * x + sn * y, -sn * x + cs * y, v[2]]
    };
    let (o, d) = (local(o, true), local(d, false));
    let half = [s.size[0] / 2.0, s.size[1] / 2.0];
    let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
    for a in 0..3 {
        let (lo, hi) = if a == 2 {
            (s.z0, s.z0 + s.size[2])
        } else {
            (-half[a], half[a])
        };
        if d[a].abs() < 1e-12 {
            if o[a] < lo || o[a] > hi {
                return None;
            }
            continue;
        }
        let (mut ta, mut tb) = ((lo - o[a]) / d[a], (hi - o[a]) / d[a]);
        if ta > tb {
            std::mem::swap(&mut ta, &mut tb);
        }
        t0 = t0.max(ta);
        t1 = t1.min(tb);
    }
    (t0 <= t1 && t0 > 0.0).then_some(t0)
}

/// Grows pixel box `b` (none yet: `None`) to hold pixel `(u, v)`.
fn include(b: &mut Option<PixelBox>, u: usize, v: usize) {
    let b = b.get_or_insert(PixelBox {
        x1: u,
        y1: v,
        x2: u,
        y2: v,
    });
    b.x1 = b.x1.min(u);
    b.y1 = b.y1.min(v);
    b.x2 = b.x2.max(u);
    b.y2 = b.y2.max(v);
}

/// Renders `solids` (the first is the target); returns the depth and the target's pixel box.
pub(crate) fn render(cam: &Cam, solids: &[Solid]) -> (DepthImage, Option<PixelBox>) {
    let (w, h) = (640, 480);
    let mut target: Option<PixelBox> = None;
    let mut z = vec![0f32; w * h];
    for v in 0..h {
        for u in 0..w {
            let dc = [(u as f64 - K.cx) / K.fx, (v as f64 - K.cy) / K.fy, 1.0];
            let dw = cam.unrot(dc);
            let o = [0.0, 0.0, cam.h];
            let best = solids
                .iter()
                .enumerate()
                .filter_map(|(i, s)| hit(o, dw, s).map(|t| (t, i)))
                .min_by(|a, b| a.0.total_cmp(&b.0));
            if let Some((t, i)) = best {
                // Planar depth: the camera-frame Z of the hit.
                z[v * w + u] = (t * dc[2]) as f32;
                if i == 0 {
                    include(&mut target, u, v);
                }
            }
        }
    }
    (
        DepthImage::metres_from_fn(w, h, |u, v| z[v * w + u]),
        target,
    )
}

/// Estimates the target's amodal pose with the target's own pixels as the mask (a perfect
/// segmenter), with the floor known.
fn estimate(cam: &Cam, solids: &[Solid], prior: &SizePrior) -> Pose3D {
    let (depth, bbox) = render(cam, solids);
    let b = bbox.expect("the target is in view");
    let mask = own_mask(cam, &depth, b, &solids[0]);
    estimate_roi(cam, &depth, &Roi::masked(b, &mask), prior, true)
}

/// The box-local mask of `solid`'s own pixels in box `b` of `depth` (rendered by [`render`]):
/// those whose depth is its ray hit. A perfect segmenter's.
pub(crate) fn own_mask(cam: &Cam, depth: &DepthImage, b: PixelBox, solid: &Solid) -> Vec<u8> {
    let o = [0.0, 0.0, cam.h];
    let mut mask = Vec::with_capacity(b.area());
    for v in b.y1..=b.y2 {
        for u in b.x1..=b.x2 {
            let dc = [(u as f64 - K.cx) / K.fx, (v as f64 - K.cy) / K.fy, 1.0];
            let t = hit(o, cam.unrot(dc), solid);
            let zt = depth.metres_at_index(v * depth.width + u);
            let own = t.is_some_and(|t| ((t * dc[2]) as f32 as f64 - zt).abs() < 1e-6);
            mask.push(if own { 255 } else { 0 });
        }
    }
    mask
}

/// The true box's centre (camera frame) and its length axis direction.
pub(crate) fn truth(cam: &Cam, s: &Solid) -> ([f64; 3], [f64; 3]) {
    let c = cam.to_cam([s.x, s.y, s.z0 + s.size[2] / 2.0]);
    let (sn, cs) = s.yaw.sin_cos();
    (c, cam.rot([cs, sn, 0.0]))
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// The angle between two directions, folded to [0, 90] degrees.
pub(crate) fn axis_error_deg(a: [f64; 3], b: [f64; 3]) -> f64 {
    let c = dot(a, b).abs() / (dot(a, a) * dot(b, b)).sqrt();
    c.min(1.0).acos().to_degrees()
}

fn prior(name: &str) -> SizePrior {
    default_priors()
        .into_iter()
        .find(|(n, _)| *n == name)
        .unwrap()
        .1
}

#[test]
fn two_faces_at_a_corner_give_the_whole_box() {
    let cam = Cam {
        h: 1.2,
        pitch: 0.15,
    };
    let pallet = Solid::standing(0.4, 4.0, 0.5, [1.2, 0.8, 0.144]);
    let p = estimate(&cam, &[pallet], &prior("pallet"));
    let (c, axis) = truth(&cam, &pallet);
    assert!(dist(p.center_m, c) < 0.05, "{p:?} vs {c:?}");
    assert!(axis_error_deg(p.length_axis(), axis) < 2.0, "{p:?}");
    assert!(
        (p.size_m[0] - 1.2).abs() < 0.05 && (p.size_m[2] - 0.8).abs() < 0.05,
        "{p:?}"
    );
    assert!((p.size_m[1] - 0.144).abs() < 0.02, "{p:?}");
    assert_eq!(p.assumed, Assumed::default());
    assert_eq!(p.mode, PoseMode::Amodal);
}

#[test]
fn a_side_seen_whole_at_the_class_smallest_is_measured_not_grown() {
    // A half pallet (800 x 600: the class's smallest length and width) seen at a corner with
    // its top, its 0.8 m length across the line of sight. The robust extent reads a few
    // percent short of 0.8 m: it is the object's, not part of a longer one's to grow to the
    // typical 1.2 m. (Its width, along the line of sight, has a far end that may hide, and is
    // grown to the typical 0.8 m.)
    let cam = Cam {
        h: 1.2,
        pitch: 0.15,
    };
    let half = Solid::standing(0.3, 3.5, 0.3, [0.8, 0.6, 0.144]);
    let p = estimate(&cam, &[half], &prior("pallet"));
    let (_, axis) = truth(&cam, &half);
    assert!(!p.assumed.length, "{p:?}");
    assert!((p.size_m[0] - 0.8).abs() < 0.05, "{p:?}");
    assert!(axis_error_deg(p.length_axis(), axis) < 2.0, "{p:?}");
}

#[test]
fn one_face_is_extended_away_from_the_camera_by_the_prior() {
    // A stillage face-on, the camera below its top: only its 1.2 m front face is seen.
    let cam = Cam { h: 0.5, pitch: 0.0 };
    let stillage = Solid::standing(-0.2, 5.0, 0.0, [1.2, 0.8, 0.97]);
    let p = estimate(&cam, &[stillage], &prior("stillage"));
    let (c, axis) = truth(&cam, &stillage);
    assert!(axis_error_deg(p.length_axis(), axis) < 2.0, "{p:?}");
    assert!((p.size_m[0] - 1.2).abs() < 0.05, "{p:?}");
    assert!(p.assumed.width && !p.assumed.length, "{:?}", p.assumed);
    assert!(
        (p.size_m[2] - 0.8).abs() < 1e-9,
        "typical width assumed: {p:?}"
    );
    // The face is at y = 4.6; the box grows 0.8 m behind it.
    assert!(dist(p.center_m, c) < 0.05, "{p:?} vs {c:?}");
    // The surface point is the face's middle, not the box's (camera frame, Y down: 0.2 m
    // left, 4.6 m ahead), and, as the points within 5 cm + 1 cm per metre of the floor are left
    // out of it, halfway between 0.096 m and the face's top at 0.97 m (the camera 0.5 m up).
    let s = p.surface_m;
    assert!(
        (s[0] + 0.2).abs() < 0.02 && (s[2] - 4.6).abs() < 0.02,
        "{s:?}"
    );
    let clear = 0.05 + 0.01 * 4.6;
    assert!((s[1] - (0.5 - (clear + 0.97) / 2.0)).abs() < 0.02, "{s:?}");
    assert_eq!(p.surface, SurfacePoint::Median);
}

#[test]
fn a_face_cut_off_by_the_images_right_border_gives_its_left_edge() {
    // The same stillage, moved right until the image's right border cuts its front face (at
    // x = 0.7975 z = 3.67 m on the face, 4.6 m ahead). The median of what is seen would slide
    // along the face as it moves; the surface point is its left silhouette instead, which
    // moves with it. Right of the camera, the stillage shows its left side too, so that
    // silhouette is the side's far edge (x = 2.8, 5.4 m ahead), and the left 5 % of the
    // points lie along the side just before it. 0.3 m further right, the point is 0.3 m
    // further right, and 8 cm deeper (the side is seen more obliquely). Its height stays the
    // median's.
    let cam = Cam { h: 0.5, pitch: 0.0 };
    let edge = |x: f64| {
        let stillage = Solid::standing(x, 5.0, 0.0, [1.2, 0.8, 0.97]);
        let p = estimate(&cam, &[stillage], &prior("stillage"));
        assert_eq!(p.surface, SurfacePoint::LeftEdge, "{p:?}");
        p.surface_m
    };
    let (a, b) = (edge(3.4), edge(3.7));
    assert!(
        (a[0] - 2.8).abs() < 0.01 && a[2] > 5.2 && a[2] < 5.4,
        "{a:?}"
    );
    assert!(
        (b[0] - a[0] - 0.3).abs() < 0.01 && (b[2] - a[2]).abs() < 0.1,
        "{a:?} {b:?}"
    );
    let clear = 0.05 + 0.01 * 4.6;
    assert!((a[1] - (0.5 - (clear + 0.97) / 2.0)).abs() < 0.02, "{a:?}");
    // Mirrored at the left border, the right edge.
    let stillage = Solid::standing(-3.4, 5.0, 0.0, [1.2, 0.8, 0.97]);
    let p = estimate(&cam, &[stillage], &prior("stillage"));
    assert_eq!(p.surface, SurfacePoint::RightEdge, "{p:?}");
    assert!((p.surface_m[0] + 2.8).abs() < 0.02, "{p:?}");
}

#[test]
fn a_short_face_is_the_width_side() {
    // The same stillage turned 90 degrees: the visible face is its 0.8 m side.
    let cam = Cam { h: 0.5, pitch: 0.0 };
    let stillage = Solid::standing(0.1, 5.0, std::f64::consts::FRAC_PI_2, [1.2, 0.8, 0.97]);
    let p = estimate(&cam, &[stillage], &prior("stillage"));
    let (c, axis) = truth(&cam, &stillage);
    assert!(axis_error_deg(p.length_axis(), axis) < 2.0, "{p:?}");
    assert!(p.assumed.length && !p.assumed.width, "{:?}", p.assumed);
    assert!(dist(p.center_m, c) < 0.05, "{p:?} vs {c:?}");
}

#[test]
fn an_occluded_object_keeps_its_visible_faces_and_the_prior_fills_the_rest() {
    // A pallet truck behind a KLT tower that hides its near end.
    let cam = Cam { h: 1.4, pitch: 0.2 };
    let truck = Solid::standing(0.0, 4.5, 0.25, [1.6, 0.56, 1.3]);
    let tower = Solid::standing(-0.35, 3.3, 0.0, [0.6, 0.4, 1.6]);
    let p = estimate(&cam, &[truck, tower], &prior("pallet_truck"));
    let (c, axis) = truth(&cam, &truck);
    assert!(axis_error_deg(p.length_axis(), axis) < 5.0, "{p:?}");
    // On the floor whatever is hidden: its bottom is the floor, its height the true one.
    assert!((p.size_m[1] - 1.3).abs() < 0.05, "{p:?}");
    assert!(dist(p.center_m, c) < 0.25, "{p:?} vs {c:?}");
}

#[test]
fn an_object_off_the_images_centre_is_cut_across_its_line_of_sight() {
    // A 2.0 m pallet truck 30 degrees right of the camera's axis, its length 25 degrees from
    // the line of sight's perpendicular (55 from camera X), a nearer post hiding its far left
    // end. A pixel column is a plane through the camera: the post cuts the truck across the
    // line of sight, along its length, which is then grown towards the cut.
    let cam = Cam { h: 1.4, pitch: 0.2 };
    let truck = Solid::standing(2.6, 4.5, -55f64.to_radians(), [2.0, 0.56, 1.3]);
    let tower = Solid::standing(1.25, 3.0, 0.0, [0.3, 0.3, 1.6]);
    let p = estimate(&cam, &[truck, tower], &prior("pallet_truck"));
    let (c, axis) = truth(&cam, &truck);
    assert!(axis_error_deg(p.length_axis(), axis) < 3.0, "{p:?}");
    // Cut off there (camera X would have put the cut on its width): grown to the typical
    // 1.6 m rather than the 1.2 m seen, and its centre within 0.2 m (0.33 measured).
    assert!(p.assumed.length, "{:?}", p.assumed);
    assert!((p.size_m[0] - 1.6).abs() < 1e-9, "{p:?}");
    assert!(dist(p.center_m, c) < 0.2, "{p:?} vs {c:?}");
}

#[test]
fn an_object_seen_end_on_is_grown_behind_what_hides_its_far_part() {
    // A pallet seen end-on from above, a load standing on its far 0.3 m: 0.9 m of its 1.2 m
    // length is seen, more than the class's shortest, and no image border or occluder beside
    // it says it is cut off. Its far end is the one the line of sight cannot reach.
    let cam = Cam { h: 1.2, pitch: 0.3 };
    let pallet = Solid::standing(0.0, 3.0, std::f64::consts::FRAC_PI_2, [1.2, 0.8, 0.144]);
    let load = Solid::standing(0.0, 3.45, 0.0, [0.8, 0.3, 0.75]);
    let p = estimate(&cam, &[pallet, load], &prior("pallet"));
    let (c, axis) = truth(&cam, &pallet);
    assert!(axis_error_deg(p.length_axis(), axis) < 3.0, "{p:?}");
    assert!(p.assumed.length && !p.assumed.width, "{:?}", p.assumed);
    assert!((p.size_m[0] - 1.2).abs() < 1e-9, "{p:?}");
    assert!((p.size_m[2] - 0.8).abs() < 0.05, "{p:?}");
    // Grown away from the camera, under the load: the centre is the pallet's.
    assert!(dist(p.center_m, c) < 0.05, "{p:?} vs {c:?}");
}

#[test]
fn a_pallet_the_images_side_border_cuts_off_takes_its_cut_axis_for_the_length() {
    // A EUR pallet whose centre is 42 degrees left of the camera's axis, past the image's left
    // border (39 degrees), its length along camera X: the border cuts its length to 0.65 m,
    // its 0.8 m width runs along the line of sight. Neither extent is exact, and the class's
    // sizes allow either way round (a half pallet's 0.8 m length and 0.6 m width), so the
    // misfits tie: the axis the border cuts is the length, not the longer extent seen (the
    // tie's rule elsewhere), which is its width.
    let cam = Cam {
        h: 1.5,
        pitch: 0.35,
    };
    let pallet = Solid::standing(-2.95, 3.3, 0.0, [1.2, 0.8, 0.144]);
    let p = estimate(&cam, &[pallet], &prior("pallet"));
    let (_, axis) = truth(&cam, &pallet);
    assert!(axis_error_deg(p.length_axis(), axis) < 3.0, "{p:?}");
    assert!(p.assumed.length, "{:?}", p.assumed);
}

#[test]
fn an_object_cut_off_by_the_image_border_gets_its_prior_length() {
    // A forklift whose front half is out of the image on the right.
    let cam = Cam { h: 1.0, pitch: 0.1 };
    let forklift = Solid::standing(3.4, 4.0, 0.0, [3.2, 1.15, 2.2]);
    let p = estimate(&cam, &[forklift], &prior("forklift"));
    let (_, axis) = truth(&cam, &forklift);
    assert!(axis_error_deg(p.length_axis(), axis) < 3.0, "{p:?}");
    assert!(p.assumed.length, "{:?}", p.assumed);
    assert!((p.size_m[0] - 3.2).abs() < 1e-9, "{p:?}");
    // Grown away from the camera: towards +X, where the cut-off part is.
    let visible_x_max = 0.0; // the box's visible part lies left of where it is cut
    assert!(p.center_m[0] > visible_x_max, "{p:?}");
}

#[test]
fn without_a_prior_every_extent_is_measured_and_a_level_camera_matches_the_oriented_yaw() {
    let cam = Cam { h: 1.0, pitch: 0.0 };
    let klt = Solid::standing(0.2, 3.0, 0.3, [0.6, 0.4, 0.28]);
    let (depth, bbox) = render(&cam, &[klt]);
    let roi = Roi::boxed(bbox.unwrap());
    let mut est = PoseEstimator::new();
    let ctx = AmodalContext {
        gravity: Gravity::from_floor(&cam.floor()),
        prior: None,
        free_space: false,
        trim_to_prior: false,
        mask_read: false,
        floor_band: false,
        trim_height: false,
    };
    let p = est
        .estimate_with(
            &depth,
            &roi,
            &DepthRange {
                lo_m: 0.1,
                hi_m: 10.0,
            },
            &K,
            PoseMode::Amodal,
            &ctx,
        )
        .unwrap();
    assert_eq!(p.assumed, Assumed::default());
    let (_, axis) = truth(&cam, &klt);
    assert!(axis_error_deg(p.length_axis(), axis) < 2.0, "{p:?}");
    // Level camera, up = -Y: the amodal yaw is the oriented convention's angle.
    assert!(
        (p.yaw_rad - (-0.3)).abs() < 0.04 || (p.yaw_rad - 0.3).abs() < 0.04,
        "{p:?}"
    );
}

#[test]
fn a_eur2_pallets_front_is_its_width_by_the_standard_footprints() {
    // A EUR 2 pallet (1200 x 1000) seen end-on, its 1.0 m side across the image, a load on
    // its far half: the camera sees the front and the near 0.6 m of the deck. By the ranges
    // alone the 1.0 m front is a length (0.6 m is too short for any length, long enough for a
    // width); no pallet is 1.0 m long, and a 1.0 m side is the EUR 2 pallet's width.
    let cam = Cam {
        h: 1.2,
        pitch: 0.15,
    };
    let yaw = std::f64::consts::FRAC_PI_2;
    let pallet = Solid::standing(0.2, 5.0, yaw, [1.2, 1.0, 0.144]);
    let load = Solid {
        y: 5.3,
        size: [0.6, 1.0, 0.8],
        z0: 0.144,
        ..pallet
    };
    let (c, axis) = truth(&cam, &pallet);
    let p = estimate(&cam, &[pallet, load], &prior("pallet"));
    assert!(axis_error_deg(p.length_axis(), axis) < 3.0, "{p:?}");
    assert!(
        (p.size_m[2] - 1.0).abs() < 0.05 && !p.assumed.width,
        "{p:?}"
    );
    assert!((p.size_m[0] - 1.2).abs() < 0.05, "{p:?}");
    assert!(dist(p.center_m, c) < 0.1, "{p:?} vs {c:?}");
    // Without the footprints the ranges choose, and turn the box a quarter.
    let bare = SizePrior {
        footprints_m: Footprints::default(),
        ..prior("pallet")
    };
    let q = estimate(&cam, &[pallet, load], &bare);
    assert!(axis_error_deg(q.length_axis(), axis) > 80.0, "{q:?}");
}

#[test]
fn footprints_are_bounded_and_validated() {
    let mut p = prior("pallet");
    assert_eq!(p.footprints_m.as_slice().len(), 3);
    let json = serde_json::to_value(p).unwrap();
    assert_eq!(json["footprints_m"][1], serde_json::json!([1.2, 1.0]));
    assert_eq!(serde_json::from_value::<SizePrior>(json).unwrap(), p);
    // More than the inline capacity is refused while parsing, not stored.
    let many = serde_json::json!({
        "length_m": [0.8, 1.2, 1.25], "width_m": [0.6, 0.8, 1.05], "height_m": [0.1, 0.144, 0.2],
        "footprints_m": vec![[1.2, 0.8]; MAX_FOOTPRINTS + 1],
    });
    let err = serde_json::from_value::<SizePrior>(many)
        .unwrap_err()
        .to_string();
    assert!(err.contains("at most 8"), "{err}");
    // None: a class judged by its ranges (written as an empty list, so a remote change can
    // set some).
    let bare = prior("forklift");
    assert!(bare.footprints_m.is_empty());
    assert_eq!(
        serde_json::to_value(bare).unwrap()["footprints_m"],
        serde_json::json!([])
    );
    for bad in [[0.8, 1.0], [1.3, 0.8], [1.2, 0.5], [f64::NAN, 0.8]] {
        p.footprints_m = Footprints::new(&[[1.2, 0.8], bad]).unwrap();
        assert_eq!(p.validate().unwrap_err().0, "footprints_m", "{bad:?}");
    }
    assert!(Footprints::new(&[[1.2, 0.8]; MAX_FOOTPRINTS + 1]).is_none());
}

#[test]
fn a_klts_lone_face_is_its_length_when_its_height_names_the_size() {
    // A 400 x 300 x 220 KLT seen square-on by a level camera at its mid-height: only its
    // 0.4 m front, 0.22 m high. By the footprints alone 0.4 m is a 600 x 400's width as much
    // as a 400 x 300's length; only the 400 x 300 comes 220 mm high.
    let cam = Cam {
        h: 0.11,
        pitch: 0.0,
    };
    let klt = Solid::standing(0.1, 3.0, 0.0, [0.4, 0.3, 0.22]);
    let (_, axis) = truth(&cam, &klt);
    let p = estimate(&cam, &[klt], &prior("small_load_carrier"));
    assert!(axis_error_deg(p.length_axis(), axis) < 3.0, "{p:?}");
    // Footprints of any height: the tie leaves it to the ranges, which read 0.4 m as the
    // typical width and turn the box a quarter.
    let any_height = SizePrior {
        footprints_m: Footprints::new(&[[0.6, 0.4], [0.4, 0.3], [0.3, 0.2]]).unwrap(),
        ..prior("small_load_carrier")
    };
    let q = estimate(&cam, &[klt], &any_height);
    assert!(axis_error_deg(q.length_axis(), axis) > 80.0, "{q:?}");
}

#[test]
fn footprints_are_kept_by_the_height_they_come_in() {
    let klts = prior("small_load_carrier").footprints_m;
    assert_eq!(klts.heights(1), &[0.147, 0.22, 0.28]);
    assert!(klts.heights(MAX_FOOTPRINTS).is_empty());
    // 216 mm: only the 400 x 300 comes in 220.
    let kept = klts.of_height(0.216, 0.0).unwrap();
    assert_eq!(kept.as_slice(), &[[0.4, 0.3]]);
    assert_eq!(kept.heights(0), &[0.147, 0.22, 0.28]);
    // 280 mm: the 600 x 400 and the 400 x 300.
    let tall = klts.of_height(0.27, 0.0).unwrap();
    assert_eq!(tall.as_slice(), &[[0.6, 0.4], [0.4, 0.3]]);
    // 147 mm (every size), 400 mm (none): the height says nothing.
    assert!(klts.of_height(0.145, 0.0).is_none());
    assert!(klts.of_height(0.4, 0.0).is_none());
    // Read from points 3.5 cm apart in height (a far KLT, a coarse image), 245 mm is a 280 mm
    // face read a row short as well as a 220 mm one; never a taller one read long.
    assert_eq!(
        klts.of_height(0.245, 0.0).unwrap().as_slice(),
        &[[0.4, 0.3]]
    );
    assert_eq!(
        klts.of_height(0.245, 0.035).unwrap().as_slice(),
        &[[0.6, 0.4], [0.4, 0.3]]
    );
    assert_eq!(
        klts.of_height(0.20, 0.035).unwrap().as_slice(),
        &[[0.4, 0.3]]
    );
    // A footprint without heights comes in any.
    let mixed = Footprints::with_heights(&[([1.2, 0.8], &[]), ([0.8, 0.6], &[0.144])]).unwrap();
    assert_eq!(mixed.of_height(0.3, 0.0).unwrap().as_slice(), &[[1.2, 0.8]]);
    assert!(!prior("pallet").footprints_m.lists_heights());
    assert!(Footprints::with_heights(&[([0.6, 0.4], &[0.1; MAX_FOOTPRINT_HEIGHTS + 1])]).is_none());
}

#[test]
fn footprint_heights_round_trip_and_are_validated() {
    let mut p = prior("small_load_carrier");
    let json = serde_json::to_value(p).unwrap();
    assert_eq!(
        json["footprints_m"][1],
        serde_json::json!([0.4, 0.3, 0.147, 0.22, 0.28])
    );
    assert_eq!(
        serde_json::from_value::<SizePrior>(json.clone()).unwrap(),
        p
    );
    // Too many heights, or no width: refused while parsing.
    for (bad, says) in [
        (
            serde_json::json!([[0.6, 0.4, 0.1, 0.2, 0.3, 0.4, 0.43]]),
            "at most 4 heights",
        ),
        (serde_json::json!([[0.6]]), "[length, width]"),
    ] {
        let mut j = json.clone();
        j["footprints_m"] = bad;
        let err = serde_json::from_value::<SizePrior>(j)
            .unwrap_err()
            .to_string();
        assert!(err.contains(says), "{err}");
    }
    // A height outside the class's height range.
    for bad in [0.5, 0.1, f64::NAN] {
        p.footprints_m = Footprints::with_heights(&[([0.6, 0.4], &[0.28, bad])]).unwrap();
        let (key, why) = p.validate().unwrap_err();
        assert_eq!(key, "footprints_m", "{bad}");
        assert!(why.contains("height_m"), "{why}");
    }
}

#[test]
fn priors_are_validated() {
    for (_, p) in default_priors() {
        p.validate().unwrap();
    }
    let mut p = prior("pallet");
    p.length_m = [1.2, 0.8, 1.0];
    assert_eq!(p.validate().unwrap_err().0, "length_m");
    p.length_m = [0.8, 1.2, f64::NAN];
    assert!(p.validate().is_err());
    let mut f = prior("forklift");
    assert!(f.forks_m > 0.0);
    for bad in [-0.1, f64::NAN, f.length_m[2]] {
        f.forks_m = bad;
        assert_eq!(f.validate().unwrap_err().0, "forks_m", "{bad}");
    }
}

#[test]
fn assumed_bits_round_trip() {
    for bits in 0..8 {
        assert_eq!(Assumed::from_bits(bits).bits(), bits);
    }
}

/// The pose from `bbox` read whole (a detector's box, no mask), every depth kept.
fn estimate_box(
    cam: &Cam,
    depth: &DepthImage,
    bbox: PixelBox,
    prior: &SizePrior,
    trim: bool,
) -> Pose3D {
    estimate_roi(cam, depth, &Roi::boxed(bbox), prior, trim)
}

/// The amodal pose from `roi`, every depth kept, the floor known, with or without the trim to
/// the class's largest, the floor band kept ([`estimate_read`]).
fn estimate_roi(cam: &Cam, depth: &DepthImage, roi: &Roi, prior: &SizePrior, trim: bool) -> Pose3D {
    estimate_read(cam, depth, roi, prior, (trim, false, trim))
}

/// The amodal pose from `roi`, every depth kept, the floor known; `(trim, floor_band,
/// trim_height)`: with or without the trim to the class's largest, leaving the floor band out
/// or not, trimmed in height to the class's largest or not.
fn estimate_read(
    cam: &Cam,
    depth: &DepthImage,
    roi: &Roi,
    prior: &SizePrior,
    (trim, floor_band, trim_height): (bool, bool, bool),
) -> Pose3D {
    let ctx = AmodalContext {
        gravity: Gravity::from_floor(&cam.floor()),
        prior: Some(prior),
        free_space: false,
        trim_to_prior: trim,
        // A mask's points (a segmenter's, not a box's region) may be matched to footprints.
        mask_read: roi.mask.is_some(),
        floor_band,
        trim_height,
    };
    PoseEstimator::new()
        .estimate_with(depth, roi, &DepthRange::ALL, &K, PoseMode::Amodal, &ctx)
        .expect("a pose")
}

/// A pallet truck (1.6 x 0.56 x 1.3 m, at `truck_x`, y 4.3, turned `yaw`) and a stillage square
/// to the camera beside it at `stillage`, seen by a camera 1 m high pitched 0.1 rad; and the
/// truck's 2D box widened `reach_px` to the right, into the stillage (a loose detector box).
/// Returns the camera, the truck, the depth image and the loose box.
fn truck_beside_stillage(
    truck_x: f64,
    yaw: f64,
    stillage: [f64; 2],
    reach_px: usize,
) -> (Cam, Solid, DepthImage, PixelBox) {
    let cam = Cam { h: 1.0, pitch: 0.1 };
    let truck = Solid::standing(truck_x, 4.3, yaw, [1.6, 0.56, 1.3]);
    let beside = Solid::standing(stillage[0], stillage[1], 0.0, [1.2, 0.8, 0.97]);
    let (depth, bbox) = render(&cam, &[truck, beside]);
    let b = bbox.expect("the truck is in view");
    let loose = PixelBox {
        x2: (b.x2 + reach_px).min(639),
        ..b
    };
    (cam, truck, depth, loose)
}

#[test]
fn a_neighbour_read_with_the_object_is_trimmed_off_at_the_class_largest() {
    // A pallet truck side-on (1.6 m along the image, its face 4 m away) and, 0.3 m to its right
    // at the same depth, a stillage of which a loose 2D box around the truck takes a part: the
    // points then span ~2.5 m, longer than any pallet truck (2.0 m). The box reaches 100 px
    // (~1 m) into the stillage.
    let (cam, truck, depth, loose) = truck_beside_stillage(-0.5, 0.0, [1.2, 4.4], 100);
    let pr = prior("pallet_truck");
    let (c, axis) = truth(&cam, &truck);
    let kept = estimate_box(&cam, &depth, loose, &pr, false);
    assert!(
        kept.size_m[0] > 2.2,
        "the neighbour's points widen it: {kept:?}"
    );
    let p = estimate_box(&cam, &depth, loose, &pr, true);
    assert!(axis_error_deg(p.length_axis(), axis) < 3.0, "{p:?}");
    assert!(
        p.size_m[0] <= 2.0 + 1e-9 && p.size_m[0] > 1.55,
        "narrowed to at most the largest: {p:?}"
    );
    assert!(!p.assumed.length, "{:?}", p.assumed);
    // The stretch kept (the class's largest, 2.0 m) holds the whole truck, x in [-1.3, 0.3]
    // (camera X is the world's here), to 0.1 m, and so reaches less far into the stillage.
    let half = 0.5 * p.size_m[0];
    assert!(
        p.center_m[0] - half < -1.3 + 0.1 && p.center_m[0] + half > 0.3 - 0.1,
        "{p:?} vs {c:?}"
    );
    assert!(
        dist(p.center_m, c) < dist(kept.center_m, c) - 0.15,
        "{p:?} vs {c:?} (untrimmed {kept:?})"
    );
    // The surface point (what a track's velocity follows) is the median of the points the box
    // was read from, the truck's: near the middle of its face across the image, x = -0.5,
    // where the untrimmed read's is pulled towards the stillage.
    assert!((p.surface_m[0] + 0.5).abs() < 0.15, "{p:?}");
    assert!(kept.surface_m[0] > p.surface_m[0] + 0.1, "{kept:?}");
    // Without a neighbour nothing is trimmed.
    let (alone, tb) = render(&cam, &[truck]);
    let a = estimate_box(&cam, &alone, tb.unwrap(), &pr, true);
    let a0 = estimate_box(&cam, &alone, tb.unwrap(), &pr, false);
    assert_eq!(a, a0);
}

#[test]
fn a_trimmed_box_gets_its_yaw_from_its_own_points() {
    // A pallet truck turned 20 degrees, and a stillage square to the camera beside it at the
    // same depth, both in a loose 2D box: the first yaw fit reads both objects' faces; once
    // the length is trimmed to the class's largest, the box is fitted again to the truck's.
    let (cam, truck, depth, loose) =
        truck_beside_stillage(-0.6, 20f64.to_radians(), [1.2, 4.7], 110);
    let pr = prior("pallet_truck");
    let (_, axis) = truth(&cam, &truck);
    let kept = estimate_box(&cam, &depth, loose, &pr, false);
    let p = estimate_box(&cam, &depth, loose, &pr, true);
    let (e0, e1) = (
        axis_error_deg(kept.length_axis(), axis),
        axis_error_deg(p.length_axis(), axis),
    );
    assert!(e1 < 3.0, "yaw error {e1} deg: {p:?}");
    assert!(
        e0 > e1 + 3.0,
        "untrimmed {e0} deg, trimmed {e1} deg: {kept:?}"
    );
}

#[test]
fn a_box_read_longer_than_its_class_both_ways_is_trimmed_the_way_that_holds_its_object() {
    // The pallet truck side-on (its length along the image, x in [-1.3, 0.3]) seen from 2.2 m,
    // and right of it a low rack 4.4 m deep along the line of sight, of which a loose 2D box
    // takes a part: the points span more than any pallet truck's length (2.0 m) both ways,
    // and the first fit takes the depth for the length. Trimmed that way the box keeps a
    // 0.75 m slice of the truck (the rest assumed); the other way round holds the whole
    // truck, and more of the points.
    let cam = Cam {
        h: 2.2,
        pitch: 0.35,
    };
    let truck = Solid::standing(-0.5, 4.3, 0.0, [1.6, 0.56, 1.3]);
    let rack = Solid::standing(0.9, 6.2, 0.0, [0.8, 4.4, 0.6]);
    let (depth, bbox) = render(&cam, &[truck, rack]);
    let b = bbox.expect("in view");
    let loose = PixelBox {
        x2: (b.x2 + 120).min(639),
        y1: b.y1.saturating_sub(60),
        ..b
    };
    let pr = prior("pallet_truck");
    let (_, axis) = truth(&cam, &truck);
    let untrimmed = estimate_box(&cam, &depth, loose, &pr, false);
    assert!(
        untrimmed.size_m[0] > 2.0 && untrimmed.size_m[2] > 2.0,
        "longer than the class both ways: {untrimmed:?}"
    );
    assert!(
        axis_error_deg(untrimmed.length_axis(), axis) > 80.0,
        "the depth taken for the length: {untrimmed:?}"
    );
    let p = estimate_box(&cam, &depth, loose, &pr, true);
    assert!(axis_error_deg(p.length_axis(), axis) < 3.0, "{p:?}");
    assert!(!p.assumed.length, "measured, not grown: {:?}", p.assumed);
    let half = 0.5 * p.size_m[0];
    assert!(p.size_m[0] <= 2.0 + 1e-9, "{p:?}");
    assert!(
        p.center_m[0] - half < -1.3 + 0.1 && p.center_m[0] + half > 0.3 - 0.1,
        "holds the truck's ends: {p:?}"
    );
}

/// A counterbalance forklift of `parts` (each `[x0, x1], [y0, y1], [z0, z1]` in its own frame:
/// X towards the fork tips, the carriage face at X = 0, Z up) at `(x, y)` turned `yaw`, as
/// standing solids; the forks themselves (thin, low: what a sensor and a mask miss) are not
/// among them. Returns the parts and the whole box, forks included, as a [`Solid`].
fn forklift_parts(x: f64, y: f64, yaw: f64, forks_m: f64) -> (Vec<Solid>, Solid) {
    // Counterweight and body, overhead guard roof, mast.
    let local: [([f64; 2], [f64; 2], [f64; 2]); 3] = [
        ([-2.1, -0.2], [-0.55, 0.55], [0.0, 1.05]),
        ([-1.5, -0.5], [-0.5, 0.5], [2.05, 2.15]),
        ([-0.2, 0.0], [-0.45, 0.45], [0.0, 2.2]),
    ];
    let (s, c) = yaw.sin_cos();
    let place = |lx: f64, ly: f64| (x + lx * c - ly * s, y + lx * s + ly * c);
    // The whole box runs from the counterweight's back (-2.1) to the fork tips.
    let mid = (-2.1 + forks_m) / 2.0;
    let parts = local
        .iter()
        .map(|&([x0, x1], [y0, y1], [z0, z1])| {
            let (px, py) = place((x0 + x1) / 2.0 - mid, (y0 + y1) / 2.0);
            Solid {
                x: px,
                y: py,
                yaw,
                size: [x1 - x0, y1 - y0, z1 - z0],
                z0,
            }
        })
        .collect();
    (parts, Solid::standing(x, y, yaw, [2.1 + forks_m, 1.1, 2.2]))
}

/// [`estimate`] of a target made of several solids (all of `parts`) with their own pixels as
/// the mask.
fn estimate_parts(cam: &Cam, parts: &[Solid], prior: &SizePrior) -> Pose3D {
    let (depth, _) = render(cam, parts);
    let full = PixelBox {
        x1: 0,
        y1: 0,
        x2: depth.width - 1,
        y2: depth.height - 1,
    };
    let masks: Vec<Vec<u8>> = parts
        .iter()
        .map(|s| own_mask(cam, &depth, full, s))
        .collect();
    let own = |i: usize| masks.iter().any(|m| m[i] != 0);
    let mut b: Option<PixelBox> = None;
    for v in 0..depth.height {
        for u in 0..depth.width {
            if own(v * depth.width + u) {
                include(&mut b, u, v);
            }
        }
    }
    let b = b.expect("the target is in view");
    let mut mask = Vec::with_capacity(b.area());
    for v in b.y1..=b.y2 {
        for u in b.x1..=b.x2 {
            mask.push(if own(v * depth.width + u) { 255 } else { 0 });
        }
    }
    estimate_roi(cam, &depth, &Roi::masked(b, &mask), prior, true)
}

#[test]
fn a_forklift_seen_from_the_side_reaches_past_its_mast_by_its_forks() {
    // Body 2.1 m and 1.2 m forks the camera does not see, the mast at the +X end.
    let cam = Cam { h: 1.6, pitch: 0.2 };
    let (parts, whole) = forklift_parts(0.0, 7.0, 0.0, 1.2);
    let (c, axis) = truth(&cam, &whole);
    let p = estimate_parts(&cam, &parts, &prior("forklift"));
    assert!(axis_error_deg(p.length_axis(), axis) < 3.0, "{p:?}");
    // 2.1 m measured and the prior's 1.1 m of forks: 3.2 m of the true 3.3.
    assert!((p.size_m[0] - 3.2).abs() < 0.08, "{p:?}");
    assert!(p.assumed.length, "{:?}", p.assumed);
    assert!(dist(p.center_m, c) < 0.1, "{p:?} vs {c:?}");
    // Without the forks the box is the body's, its centre half the forks behind.
    let bare = SizePrior {
        forks_m: 0.0,
        ..prior("forklift")
    };
    let q = estimate_parts(&cam, &parts, &bare);
    assert!(
        !q.assumed.length && (q.size_m[0] - 2.1).abs() < 0.08,
        "{q:?}"
    );
    assert!(dist(q.center_m, c) > 0.5, "{q:?} vs {c:?}");
    // Turned end for end, the box reaches the other way.
    let (parts, whole) = forklift_parts(0.0, 7.0, std::f64::consts::PI, 1.2);
    let (c, _) = truth(&cam, &whole);
    let p = estimate_parts(&cam, &parts, &prior("forklift"));
    assert!(dist(p.center_m, c) < 0.1, "{p:?} vs {c:?}");
}

#[test]
fn a_forklift_facing_the_camera_reaches_towards_it_and_one_facing_away_does_not() {
    let cam = Cam { h: 1.6, pitch: 0.2 };
    // Forks towards the camera (-Y): the mast is the near end, the rest hidden behind it. The
    // box reaches the prior's forks towards the camera and its typical 3.2 m from their tips.
    let (parts, whole) = forklift_parts(0.3, 7.0, -std::f64::consts::FRAC_PI_2, 1.2);
    let (c, axis) = truth(&cam, &whole);
    let p = estimate_parts(&cam, &parts, &prior("forklift"));
    assert!(axis_error_deg(p.length_axis(), axis) < 3.0, "{p:?}");
    assert!(
        p.assumed.length && (p.size_m[0] - 3.2).abs() < 1e-9,
        "{p:?}"
    );
    assert!(dist(p.center_m, c) < 0.15, "{p:?} vs {c:?}");
    // The counterweight towards the camera: no mast at the near end, the box grown away from
    // the camera over the forks.
    let (parts, whole) = forklift_parts(0.3, 7.0, std::f64::consts::FRAC_PI_2, 1.2);
    let (c, _) = truth(&cam, &whole);
    let p = estimate_parts(&cam, &parts, &prior("forklift"));
    assert!(
        p.assumed.length && (p.size_m[0] - 3.2).abs() < 1e-9,
        "{p:?}"
    );
    assert!(dist(p.center_m, c) < 0.15, "{p:?} vs {c:?}");
}

#[test]
fn a_box_reads_faces_past_a_few_outermost_points_and_a_mask_up_to_them() {
    // A stillage turned 25 degrees, and 0.2 m in front of its near corner a thin short post
    // (3 cm, 0.3 m high) that its 2D box takes in: a box's region holds the post's few
    // points, a mask's would not. Read as a mask (the same pixels,
    // all of them the object's) the yaw search fits the rectangle up to the post and turns it.
    let cam = Cam { h: 1.0, pitch: 0.1 };
    let stillage = Solid::standing(0.0, 4.5, 25f64.to_radians(), [1.2, 0.8, 0.97]);
    let post = Solid::standing(-0.4, 3.7, 0.0, [0.03, 0.03, 0.3]);
    let (_, axis) = truth(&cam, &stillage);
    let pr = prior("stillage");
    let (depth, bbox) = render(&cam, &[stillage, post]);
    let b = bbox.expect("in view");
    let all = vec![255u8; b.area()];
    let error = |roi: &Roi| {
        let p = estimate_roi(&cam, &depth, roi, &pr, true);
        axis_error_deg(p.length_axis(), axis)
    };
    let (as_box, as_mask) = (error(&Roi::boxed(b)), error(&Roi::masked(b, &all)));
    assert!(as_box < 2.5, "box read: {as_box} deg");
    assert!(as_mask > 5.0, "mask read: {as_mask} deg");
    // Without the post both read the faces alike.
    let (alone, ab) = render(&cam, &[stillage]);
    let ab = ab.expect("in view");
    let all = vec![255u8; ab.area()];
    let pose = |roi: &Roi| estimate_roi(&cam, &alone, roi, &pr, true);
    let (pb, pm) = (pose(&Roi::boxed(ab)), pose(&Roi::masked(ab, &all)));
    assert!(axis_error_deg(pb.length_axis(), axis) < 2.5, "{pb:?}");
    assert!(axis_error_deg(pm.length_axis(), axis) < 2.5, "{pm:?}");
}

#[test]
fn a_sides_edge_lies_past_its_k_outermost_values_and_the_scattered_order_visits_each_once() {
    // 0..100 in a shuffled order.
    let values: Vec<f64> = (0..100).map(|i| f64::from((i * 37) % 100)).collect();
    for k in 0..=MAX_EDGE_OUTLIERS + 2 {
        let mut sides = Sides::new(k);
        assert_eq!(sides.sides(), (f64::INFINITY, f64::NEG_INFINITY));
        for &v in &values {
            let (lo, hi) = sides.sides();
            if v < lo || v > hi {
                sides.push(v);
            }
        }
        // At most MAX_EDGE_OUTLIERS are passed.
        let k = k.min(MAX_EDGE_OUTLIERS) as f64;
        assert_eq!(sides.sides(), (k, 99.0 - k));
    }
    for m in 1..300 {
        let stride = scattering_stride(m);
        let mut seen = vec![false; m];
        (0..m).for_each(|j| seen[(j * stride) % m] = true);
        assert!(seen.iter().all(|&s| s), "{m}: {stride}");
    }
}

/// The floor as a solid: a slab whose top is the floor plane (Z = 0), wide enough to fill the
/// view below the horizon.
pub(crate) fn floor_slab() -> Solid {
    Solid {
        x: 0.0,
        y: 10.0,
        yaw: 0.0,
        size: [40.0, 40.0, 0.01],
        z0: -0.01,
    }
}

/// A EUR pallet turned 30 degrees, 3.5 m ahead of a camera 1.5 m high pitched 0.35 rad, on a
/// floor ([`floor_slab`] to render with it): the camera and the pallet.
pub(crate) fn pallet_on_floor() -> (Cam, Solid) {
    let cam = Cam {
        h: 1.5,
        pitch: 0.35,
    };
    let pallet = Solid::standing(0.3, 3.5, 30f64.to_radians(), [1.2, 0.8, 0.144]);
    (cam, pallet)
}

/// The amodal pose of `roi` trimmed to the class's largest, leaving the floor band out or not.
fn estimate_banded(
    cam: &Cam,
    depth: &DepthImage,
    roi: &Roi,
    prior: &SizePrior,
    band: bool,
) -> Pose3D {
    estimate_read(cam, depth, roi, prior, (true, band, true))
}

#[test]
fn a_box_read_leaves_the_floor_around_its_object_out() {
    // A EUR pallet turned 30 degrees, 3.5 m ahead of a camera 1.5 m high pitched 0.35 rad,
    // on a floor. Its 2D box holds the floor around it, in front, beside and behind, every
    // depth of it kept: read with the floor the yaw search takes the floor's spread for faces;
    // with the floor band left out only the pallet's points stay (its lowest 2 cm with the
    // floor), and its faces give the yaw.
    let (cam, pallet) = pallet_on_floor();
    let (_, axis) = truth(&cam, &pallet);
    let pr = prior("pallet");
    let (depth, bbox) = render(&cam, &[pallet, floor_slab()]);
    let b = bbox.expect("in view");
    let read = |band| estimate_banded(&cam, &depth, &Roi::boxed(b), &pr, band);
    let (with_floor, banded) = (read(false), read(true));
    let (e_floor, e_band) = (
        axis_error_deg(with_floor.length_axis(), axis),
        axis_error_deg(banded.length_axis(), axis),
    );
    assert!(e_band < 2.0, "band left out: {e_band} deg, {banded:?}");
    assert!(e_floor > 5.0, "floor read: {e_floor} deg, {with_floor:?}");
    // Its whole box: 1.2 x 0.8 m, standing on the floor.
    assert!((banded.size_m[0] - 1.2).abs() < 0.1, "{banded:?}");
    assert!((banded.size_m[2] - 0.8).abs() < 0.1, "{banded:?}");
    // The same pixels read as the pallet's own mask hold no floor: the band changes little.
    let mask = own_mask(&cam, &depth, b, &pallet);
    let masked = Roi::masked(b, &mask);
    let (m_keep, m_band) = (
        estimate_banded(&cam, &depth, &masked, &pr, false),
        estimate_banded(&cam, &depth, &masked, &pr, true),
    );
    assert!(
        axis_error_deg(m_keep.length_axis(), axis) < 2.0,
        "{m_keep:?}"
    );
    assert!(
        axis_error_deg(m_band.length_axis(), axis) < 2.0,
        "{m_band:?}"
    );
}

#[test]
fn an_object_seen_only_within_the_floor_band_keeps_its_points() {
    // A 1.5 cm plate on the floor (a pallet truck's lowered forks seen alone): every point of
    // it is within the band, so none is left out and the pose is the one read with the band.
    let cam = Cam { h: 1.0, pitch: 0.3 };
    let plate = Solid::standing(0.0, 3.0, 0.2, [1.2, 0.6, 0.015]);
    let pr = prior("pallet_truck");
    let (depth, bbox) = render(&cam, &[plate]);
    let roi = Roi::boxed(bbox.expect("in view"));
    let (kept, banded) = (
        estimate_banded(&cam, &depth, &roi, &pr, false),
        estimate_banded(&cam, &depth, &roi, &pr, true),
    );
    assert_eq!(kept, banded);
    assert!(kept.points > FLOOR_BAND_MIN_POINTS, "{kept:?}");
}

/// A EUR pallet on a rack level 3 m up, its length into the rack (along X), the level's front
/// beam (0.12 m tall, 6 m long along the aisle) under its aisle end; a camera 1.5 m high,
/// pitched 0.05 rad up, looking down the aisle at it from 10 m: the camera, the pallet and the
/// beam (to render with it).
pub(crate) fn racked_pallet() -> (Cam, Solid, Solid) {
    let cam = Cam {
        h: 1.5,
        pitch: -0.05,
    };
    let pallet = Solid {
        z0: 3.0,
        ..Solid::standing(3.0, 10.0, 1f64.to_radians(), [1.2, 0.8, 0.144])
    };
    let beam = Solid {
        z0: 3.0 - 0.12,
        ..Solid::standing(3.0 - 0.625, 10.0, 90f64.to_radians(), [6.0, 0.05, 0.12])
    };
    (cam, pallet, beam)
}

#[test]
fn a_box_read_is_trimmed_to_its_class_height() {
    // A racked pallet seen from down the aisle ([`racked_pallet`]). Below the pallet its 2D
    // box sees the beam running towards the camera, every depth of it kept: the yaw search
    // fits the beam's points with the pallet's. Trimmed to the pallet's largest height (0.2 m,
    // plus 2 cm), only the beam's top stays, and the pallet's faces give the yaw.
    let (cam, pallet, beam) = racked_pallet();
    let (_, axis) = truth(&cam, &pallet);
    let pr = prior("pallet");
    let (depth, bbox) = render(&cam, &[pallet, beam]);
    let roi = Roi::boxed(bbox.expect("in view"));
    let read = |trim_height| estimate_read(&cam, &depth, &roi, &pr, (true, true, trim_height));
    let (whole, trimmed) = (read(false), read(true));
    let (e_whole, e_trim) = (
        axis_error_deg(whole.length_axis(), axis),
        axis_error_deg(trimmed.length_axis(), axis),
    );
    assert!(e_trim < 2.0, "trimmed: {e_trim} deg, {trimmed:?}");
    assert!(e_whole > 5.0, "whole: {e_whole} deg, {whole:?}");
    // Its whole footprint, 1.2 x 0.8 m; the height within the class's largest (the beam's top
    // stays), where the whole read's is the pallet's and the beam's together.
    assert!((trimmed.size_m[0] - 1.2).abs() < 0.05, "{trimmed:?}");
    assert!((trimmed.size_m[2] - 0.8).abs() < 0.05, "{trimmed:?}");
    assert!(
        trimmed.size_m[1] <= pr.height_m[2] + HEIGHT_TRIM_TOLERANCE_M,
        "{trimmed:?}"
    );
    assert!(whole.size_m[1] > 0.24, "{whole:?}");
}

#[test]
fn a_read_within_its_class_height_is_not_trimmed() {
    // A KLT of the class's typical size seen whole: every point is within the class's
    // largest height, so the trim changes nothing.
    let cam = Cam { h: 1.2, pitch: 0.3 };
    let klt = Solid::standing(0.2, 3.0, 0.4, [0.6, 0.4, 0.28]);
    let pr = prior("small_load_carrier");
    let (depth, bbox) = render(&cam, &[klt, floor_slab()]);
    let roi = Roi::boxed(bbox.expect("in view"));
    let read = |trim_height| estimate_read(&cam, &depth, &roi, &pr, (true, true, trim_height));
    assert_eq!(read(false), read(true));
}

#[test]
fn an_extent_along_the_line_of_sight_counts_as_at_least_what_is_seen() {
    // A forklift's side seen nearly end-on past a nearer neighbour on its left: a strip 0.12
    // m across (cut off where the neighbour hides it) and 1.4 m deep along the line of sight,
    // 2.2 m high, the camera 1 m above the floor (below its top, so its far end hides). As a
    // lone face, 1.4 m is nearer the class's typical width (1.15 m) than its length; along the
    // line of sight it is at least 1.4 m, which few forklifts are wide and every one is long.
    let gravity = Gravity {
        up: [0.0, -1.0, 0.0],
        offset_m: Some(1.0),
    };
    let (mut pts, mut cut) = (Vec::new(), Vec::new());
    for i in 0..=6 {
        for j in 0..=28 {
            for k in 0..=11 {
                let x = 0.5 + 0.12 * f64::from(i) / 6.0;
                let y = 1.0 - 2.2 * f64::from(k) / 11.0;
                pts.push([x, y, 4.0 + 1.4 * f64::from(j) / 28.0]);
                // The neighbour is nearer, on the image-left of the leftmost column.
                cut.push(if i == 0 { -1 } else { 0 });
            }
        }
    }
    let options = FitOptions {
        trim: true,
        ..Default::default()
    };
    let fitted = fit_spans(
        &pts,
        &cut,
        &gravity,
        Some(&prior("forklift")),
        options,
        &mut Scratch::default(),
    )
    .unwrap()
    .reading(Growth::default());
    // The length along the optical axis laid flat (e2): a quarter turn from e1.
    let quarter = std::f64::consts::FRAC_PI_2;
    assert!((fitted.yaw_rad.abs() - quarter).abs() < 0.05, "{fitted:?}");
    assert!(fitted.size[0] >= 2.2, "{fitted:?}");
    assert!(fitted.size[2] <= 1.4, "{fitted:?}");
}

#[test]
fn extent_likelihoods_peak_at_the_typical_and_fall_smoothly_past_the_range() {
    let pallet = prior("pallet");
    let forklift = prior("forklift");
    let ll = log_likelihood;
    // Seen whole: likeliest at the typical, less so either side.
    let w = pallet.width_m;
    assert!(ll(Extent::About(0.8), w) > ll(Extent::About(0.7), w));
    assert!(ll(Extent::About(0.8), w) > ll(Extent::About(0.9), w));
    // A 0.8 m face seen whole: a EUR pallet's width rather than a length.
    assert!(ll(Extent::About(0.8), w) > ll(Extent::About(0.8), pallet.length_m));
    // At least: certain below the range, falling through it, never rising.
    let l = forklift.length_m;
    assert!(ll(Extent::AtLeast(0.1), l).abs() < 1e-3);
    let mut last = 0.0;
    for i in 1..=80 {
        let v = ll(Extent::AtLeast(0.1 * f64::from(i)), l);
        assert!(v <= last + 1e-12 && v.is_finite(), "{i}: {v} after {last}");
        last = v;
    }
    // Far past every range (a neighbour read with the object) the nearer range is the likelier,
    // and nothing underflows.
    let (len, wid) = (forklift.length_m, forklift.width_m);
    assert!(ll(Extent::AtLeast(6.0), len) > ll(Extent::AtLeast(6.0), wid));
    assert!(ll(Extent::AtLeast(60.0), wid).is_finite());
    assert!(ll(Extent::About(60.0), wid).is_finite());
    // Nothing measured, nothing said.
    assert_eq!(ll(Extent::Unknown, len), 0.0);
    assert_eq!(ll(Extent::About(0.0), len), 0.0);
}

#[test]
fn the_likelihood_decides_the_length_axis_only_when_one_way_is_clearly_likelier() {
    let forklift = prior("forklift");
    // 1.4 m along the line of sight and a thin strip across: the length is along.
    assert_eq!(
        likelihood_says_a(&forklift, Extent::AtLeast(1.4), Extent::AtLeast(0.12)),
        Some(true)
    );
    assert_eq!(
        likelihood_says_a(&forklift, Extent::AtLeast(0.12), Extent::AtLeast(1.4)),
        Some(false)
    );
    // A 1.1 m face seen whole and 0.3 m along the line of sight: the face is the width.
    assert_eq!(
        likelihood_says_a(&forklift, Extent::About(1.1), Extent::AtLeast(0.3)),
        Some(false)
    );
    // Two thin extents, or nothing measured: no decision.
    for (a, b) in [
        (Extent::AtLeast(0.1), Extent::AtLeast(0.12)),
        (Extent::Unknown, Extent::Unknown),
    ] {
        assert_eq!(likelihood_says_a(&forklift, a, b), None, "{a:?} {b:?}");
    }
    // Ranges alike either way round: never a decision.
    let square = SizePrior {
        width_m: forklift.length_m,
        ..forklift
    };
    assert_eq!(
        likelihood_says_a(&square, Extent::About(3.0), Extent::AtLeast(1.0)),
        None
    );
}

/// The closeness score of one orientation as the criterion states it, independently of
/// [`closeness`]'s lanes: the rectangle's sides from the sorted coordinates (the `outliers +
/// 1`-th from each end; none while there are too few), each point's term summed in order.
fn closeness_of_one(pts: &[[f64; 2]], theta: f64, outliers: usize) -> f64 {
    let (s, c) = theta.sin_cos();
    let along = |p: &[f64; 2]| (p[0] * c + p[1] * s, -p[0] * s + p[1] * c);
    let n = outliers.min(MAX_EDGE_OUTLIERS) + 1;
    let sides = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        if v.len() < n {
            (f64::INFINITY, f64::NEG_INFINITY)
        } else {
            (v[n - 1], v[v.len() - n])
        }
    };
    let (lo1, hi1) = sides(pts.iter().map(|p| along(p).0).collect());
    let (lo2, hi2) = sides(pts.iter().map(|p| along(p).1).collect());
    let mut score = 0.0;
    for p in pts {
        let (c1, c2) = along(p);
        let d1 = (hi1 - c1).abs().min((c1 - lo1).abs());
        let d2 = (hi2 - c2).abs().min((c2 - lo2).abs());
        score += 1.0 / d1.min(d2).max(CLOSENESS_FLOOR_M);
    }
    score
}

/// [`fit_orientation`] as a plain search over [`closeness_of_one`]: 3-degree steps, then
/// half-degree steps around the best, the first best of equals.
fn fit_orientation_one_by_one(pts: &[[f64; 2]], outliers: usize) -> f64 {
    let best_of = |best: (f64, f64), t: f64| {
        let s = closeness_of_one(pts, t, outliers);
        if s > best.0 {
            (s, t)
        } else {
            best
        }
    };
    let best = (0..30)
        .map(|i| f64::from(i) * 3f64.to_radians())
        .fold((f64::NEG_INFINITY, 0.0), best_of);
    let centre = best.1;
    let fine = (-5..=5)
        .filter(|&i| i != 0)
        .map(|i| centre + f64::from(i) * 0.5f64.to_radians());
    fine.fold(best, best_of)
        .1
        .rem_euclid(std::f64::consts::FRAC_PI_2)
}

proptest::proptest! {
    /// Scoring orientations side by side gives each the score it gets alone, to the bit, and
    /// so the same yaw: any points (repeated ones, fewer than the outliers), any outliers.
    #[test]
    fn orientations_scored_side_by_side_score_as_each_alone(
        pts in proptest::collection::vec(
            (-8.0f64..8.0, 0.0f64..12.0).prop_map(|(x, y)| [x, y]), 1..300),
        repeat in 0usize..4,
        outliers in 0usize..10,
        thetas in proptest::array::uniform10(-1.0f64..3.0),
    ) {
        let mut pts = pts;
        let first = pts[0];
        pts.extend(std::iter::repeat_n(first, repeat));
        let scores = closeness(&pts, &thetas, outliers);
        for (t, s) in thetas.iter().zip(scores) {
            proptest::prop_assert_eq!(s.to_bits(), closeness_of_one(&pts, *t, outliers).to_bits(), "{}", t);
        }
        proptest::prop_assert_eq!(
            fit_orientation(&pts, outliers).to_bits(),
            fit_orientation_one_by_one(&pts, outliers).to_bits()
        );
    }
}
