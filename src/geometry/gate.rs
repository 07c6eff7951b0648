//! The depth gate (ours; the daemon's default, off in `eval` unless asked for): the depths at
//! which the object in a 2D box can be, so that the filter keeps its object and not what the box
//! also shows past it or in front of it.
//!
//! Three limits, each from what is certain about any object of the class:
//! - **Its size.** The object lies in the ball around its box (radius half its largest 3D
//!   diagonal), and that ball subtends at least the angle between the box's opposite edges: so
//!   it is at most so far away. This needs no floor and holds for racked objects too.
//! - **The floor, far.** Every point of an object is above the floor, so the point seen at a
//!   pixel is no farther than where that pixel's ray meets the floor plane. The box's bottom
//!   row shows some of the object, so the object's nearest point is no farther than that row's
//!   floor hit, and its farthest no farther than that plus its largest size: the rack or wall
//!   behind a stillage's mesh, the aisle under a pallet truck's handle are past it. Stacked
//!   and racked objects have their floor hit beyond them, so it holds for them too.
//! - **The floor, near.** When the object is seen standing on the floor (the pixels just below
//!   its box are floor, and its bottom row is not much nearer than that row's floor hit), its
//!   nearest point is about that floor hit: whatever the box shows much nearer is an occluder in
//!   front (a pallet before a pallet truck). A stacked object has no floor below its box, one
//!   whose bottom is hidden has its occluder there, and a racked one's bottom row is far nearer
//!   than the floor seen below it, so none of them gets a near limit.
//!
//! The perception core applies the limits to the filter's decision
//! ([`crate::hdf::HdfFilter::limit`]: the paper's bins and regions; a chosen region within the
//! limits is kept as it is, else the region with the most pixels within them, clipped to them).
//!
//! Owns: [`limits`] (the depths an object in a box can be at), [`size_far_m`],
//! [`stands_on_floor`]. Pure: no I/O, no allocation.

use super::floor::FloorPlane;
use super::Intrinsics;
use crate::image::{is_valid_depth, DepthImage, DepthRange, PixelBox};

/// The relative slack on the floor hit's depth: a box drawn a few pixels below its object, a
/// floor plane a degree off, depth noise at range.
pub const RELATIVE_SLACK: f64 = 0.1;
/// The absolute slack, metres.
pub const ABSOLUTE_SLACK_M: f64 = 0.25;
/// Floor hits farther than this are not trusted (a ray grazing the floor): no gate.
pub const MAX_FLOOR_HIT_M: f64 = 50.0;
/// The near limit's slack below the floor hit, metres, besides [`RELATIVE_SLACK`]: the parts of
/// an object that overhang its footprint towards the camera (a tilted tiller, raised forks).
pub const NEAR_SLACK_M: f64 = 0.5;
/// Rows below the box read for the floor test.
pub const CONTACT_ROWS: usize = 2;
/// A pixel below the box is floor within this distance of the plane, metres.
pub const CONTACT_MARGIN_M: f64 = 0.05;
/// The share of the readings below the box that must be floor for the object to stand on it.
pub const CONTACT_SHARE: f64 = 0.6;
/// The largest share of the box's bottom row that may be nearer than the near limit for the
/// object to stand on the floor there (a racked object's bottom seen before the floor below).
/// On the synthetic sets 0.1 also takes the near limit from forklifts that stand on the floor,
/// at more cost than it saves on racked pallets.
pub const BOTTOM_NEARER_SHARE: f64 = 0.5;

/// The camera-frame depth (Z) at which the ray through pixel `(u, v)` meets `plane`; `None`
/// when it does not meet it in front of the camera (the ray looks up or along the floor).
fn floor_hit_z(plane: &FloorPlane, k: &Intrinsics, u: f64, v: f64) -> Option<f64> {
    let n = plane.normal;
    let dot = n[0] * (u - k.cx) / k.fx + n[1] * (v - k.cy) / k.fy + n[2];
    let z = -plane.offset_m / dot;
    (dot < 0.0 && z.is_finite() && z > 0.0).then_some(z)
}

/// The depths (camera Z, metres) at which a point of an object no larger than `diameter_m`
/// (its largest 3D diagonal) can be when it is seen in `bbox`:
/// - far, from its size ([`size_far_m`]), and with a floor plane also from the floor: the
///   farther of the bottom corners' floor hits, with slack ([`RELATIVE_SLACK`],
///   [`ABSOLUTE_SLACK_M`]), plus `diameter_m` (the nearer of the two limits);
/// - near: when the object stands on the floor ([`stands_on_floor`]), the nearer of those hits
///   less [`RELATIVE_SLACK`] and [`NEAR_SLACK_M`]; else no near limit (the range starts at the
///   smallest reading).
///
/// The floor gives no limit when a bottom corner's ray does not meet it within
/// [`MAX_FLOOR_HIT_M`] or the camera is not above it. `None` (no gate) when the intrinsics or
/// the size are not usable.
pub fn limits(
    depth: &DepthImage,
    plane: Option<&FloorPlane>,
    k: &Intrinsics,
    bbox: PixelBox,
    diameter_m: f64,
) -> Option<DepthRange> {
    let mut hi_m = size_far_m(k, bbox, diameter_m)?;
    let mut lo_m = DepthRange::ALL.lo_m;
    if let Some((plane, (near, far))) = plane.and_then(|p| Some((p, floor_hits(p, k, bbox)?))) {
        hi_m = hi_m.min(far * (1.0 + RELATIVE_SLACK) + ABSOLUTE_SLACK_M + diameter_m);
        let near_m = near * (1.0 - RELATIVE_SLACK) - NEAR_SLACK_M;
        if stands_on_floor(depth, plane, k, bbox, near_m) {
            lo_m = lo_m.max(near_m);
        }
    }
    Some(DepthRange { lo_m, hi_m })
}

/// The nearer and farther floor hit of the box's bottom corners, `None` when one does not
/// meet the floor within [`MAX_FLOOR_HIT_M`] or the camera is not above it.
fn floor_hits(plane: &FloorPlane, k: &Intrinsics, bbox: PixelBox) -> Option<(f64, f64)> {
    if plane.offset_m <= 0.0 {
        return None;
    }
    let v = bbox.y2 as f64;
    let (mut near, mut far) = (f64::INFINITY, 0.0f64);
    for u in [bbox.x1 as f64, bbox.x2 as f64] {
        let z = floor_hit_z(plane, k, u, v)?;
        if z > MAX_FLOOR_HIT_M {
            return None;
        }
        near = near.min(z);
        far = far.max(z);
    }
    Some((near, far))
}

/// The farthest depth at which a point of an object no larger than `diameter_m` can be when
/// it spans `bbox`: the object lies in a ball of radius `diameter_m / 2` (its box's
/// circumscribed ball), which subtends at least the angle `theta` between the rays to the
/// box's opposite edges, so the ball's centre is at most `r / sin(theta / 2)` away and the
/// object's farthest point `r` beyond; with slack ([`RELATIVE_SLACK`], [`ABSOLUTE_SLACK_M`])
/// for a box drawn a little larger than its object. `theta` is the smaller angle over the
/// rows (columns) an edge's object point may be on, so the bound holds wherever on its edges
/// the object touches the box. `None` when the intrinsics or the size are not usable.
pub fn size_far_m(k: &Intrinsics, b: PixelBox, diameter_m: f64) -> Option<f64> {
    if !(k.is_valid() && diameter_m.is_finite() && diameter_m > 0.0) || b.x2 < b.x1 || b.y2 < b.y1 {
        return None;
    }
    let (x1, x2, y1, y2) = (b.x1 as f64, b.x2 as f64, b.y1 as f64, b.y2 as f64);
    let cols = [x1, x2, k.cx.clamp(x1, x2)];
    let rows = [y1, y2, k.cy.clamp(y1, y2)];
    let ray = |u: f64, v: f64| {
        let r = [(u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0];
        let n = (r[0] * r[0] + r[1] * r[1] + 1.0).sqrt();
        r.map(|c| c / n)
    };
    let angle = |a: [f64; 3], b: [f64; 3]| {
        (a[0] * b[0] + a[1] * b[1] + a[2] * b[2])
            .clamp(-1.0, 1.0)
            .acos()
    };
    let mut across = f64::INFINITY;
    let mut down = f64::INFINITY;
    for &p in &rows {
        for &q in &rows {
            across = across.min(angle(ray(x1, p), ray(x2, q)));
        }
    }
    for &p in &cols {
        for &q in &cols {
            down = down.min(angle(ray(p, y1), ray(q, y2)));
        }
    }
    let theta = across.max(down);
    let r = diameter_m / 2.0;
    let far = r / (theta / 2.0).sin() + r;
    (theta > 0.0 && far.is_finite()).then_some(far * (1.0 + RELATIVE_SLACK) + ABSOLUTE_SLACK_M)
}

/// Whether the object in `bbox` is seen standing on the floor at its bottom row: of the
/// readings in the [`CONTACT_ROWS`] rows just below the box, at least [`CONTACT_SHARE`] (and at
/// least 3) are within [`CONTACT_MARGIN_M`] of the plane, and at most [`BOTTOM_NEARER_SHARE`]
/// of the readings in the box's bottom row are nearer than `near_m` (the near limit that
/// follows). A racked object fails the second test (the floor seen below it is far behind it),
/// a stacked one or one behind an occluder the first. False for a box at the image's bottom
/// edge.
pub fn stands_on_floor(
    depth: &DepthImage,
    plane: &FloorPlane,
    k: &Intrinsics,
    b: PixelBox,
    near_m: f64,
) -> bool {
    let (w, h) = (depth.width, depth.height);
    if !b.fits(w, h) || depth.len() < w * h {
        return false;
    }
    let (mut valid, mut floor) = (0usize, 0usize);
    for v in (b.y2 + 1)..(b.y2 + 1 + CONTACT_ROWS).min(h) {
        for u in b.x1..=b.x2 {
            let z = depth.metres_at_index(v * w + u);
            if is_valid_depth(z) {
                valid += 1;
                let p = k.back_project(u as f64, v as f64, z);
                if plane.signed_distance_m(p).abs() <= CONTACT_MARGIN_M {
                    floor += 1;
                }
            }
        }
    }
    if !(valid >= 3 && floor as f64 >= CONTACT_SHARE * valid as f64) {
        return false;
    }
    let (mut bottom, mut nearer) = (0usize, 0usize);
    for u in b.x1..=b.x2 {
        let z = depth.metres_at_index(b.y2 * w + u);
        if is_valid_depth(z) {
            bottom += 1;
            nearer += usize::from(z < near_m);
        }
    }
    nearer as f64 <= BOTTOM_NEARER_SHARE * bottom as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A level camera 1.5 m above the floor, f = 100 px, centre (50, 50): the ray through row
    /// `v` below the centre meets the floor at Z = 1.5 * 100 / (v - 50).
    fn level() -> (FloorPlane, Intrinsics) {
        let plane = FloorPlane::from_height_pitch(1.5, 0.0).unwrap();
        let k = Intrinsics {
            fx: 100.0,
            fy: 100.0,
            cx: 50.0,
            cy: 50.0,
        };
        (plane, k)
    }

    /// Depth of a level camera's view of the floor (a wall 20 m away above the horizon), with
    /// `object` drawn where it gives a depth (metres; `None`: floor or wall).
    fn floor_view(object: impl Fn(usize, usize) -> Option<f32>) -> DepthImage {
        DepthImage::metres_from_fn(100, 100, |u, v| {
            object(u, v).unwrap_or(if v > 50 {
                (150.0 / (v as f64 - 50.0)) as f32
            } else {
                20.0
            })
        })
    }

    #[test]
    fn the_floor_limit_is_the_bottom_rows_floor_hit_plus_the_objects_size() {
        let (plane, k) = level();
        // Bottom row 80: the floor is hit at Z = 150 / 30 = 5 m (the corners' rays are longer
        // but their Z is the same for a level, unrolled camera). A narrow box, so that the
        // size limit is the larger.
        let b = PixelBox {
            x1: 48,
            y1: 78,
            x2: 52,
            y2: 80,
        };
        // Something on row 81 that is not floor: no near limit.
        let depth = floor_view(|_, v| (v == 81).then_some(3.0));
        let r = limits(&depth, Some(&plane), &k, b, 2.0).unwrap();
        let expected = 5.0 * (1.0 + RELATIVE_SLACK) + ABSOLUTE_SLACK_M + 2.0;
        assert!((r.hi_m - expected).abs() < 1e-9, "{} vs {expected}", r.hi_m);
        assert_eq!(r.lo_m, DepthRange::ALL.lo_m);
        assert!(size_far_m(&k, b, 2.0).unwrap() > r.hi_m);
        // Pitched down 20 degrees, the same row meets the floor nearer.
        let pitched = FloorPlane::from_height_pitch(1.5, 20f64.to_radians()).unwrap();
        assert!(limits(&depth, Some(&pitched), &k, b, 2.0).unwrap().hi_m < r.hi_m);
    }

    #[test]
    fn an_object_seen_standing_on_the_floor_gets_a_near_limit() {
        let (plane, k) = level();
        let b = PixelBox {
            x1: 40,
            y1: 60,
            x2: 60,
            y2: 80,
        };
        // The object at 5 m in the box, the floor below it.
        let depth = floor_view(|u, v| {
            ((b.x1..=b.x2).contains(&u) && (b.y1..=b.y2).contains(&v)).then_some(5.0)
        });
        assert!(stands_on_floor(&depth, &plane, &k, b, 4.0));
        let r = limits(&depth, Some(&plane), &k, b, 2.0).unwrap();
        let near = 5.0 * (1.0 - RELATIVE_SLACK) - NEAR_SLACK_M;
        assert!((r.lo_m - near).abs() < 1e-9, "{} vs {near}", r.lo_m);
        // Stacked: another object below the box, no near limit.
        let stacked = floor_view(|u, v| ((40..=60).contains(&u) && v >= 60).then_some(5.0));
        assert!(!stands_on_floor(&stacked, &plane, &k, b, 4.0));
        assert_eq!(
            limits(&stacked, Some(&plane), &k, b, 2.0).unwrap().lo_m,
            DepthRange::ALL.lo_m
        );
        // A box on the image's bottom edge has nothing below it.
        let edge = PixelBox { y2: 99, ..b };
        assert!(!stands_on_floor(&depth, &plane, &k, edge, 4.0));
        // Racked: the object 3 m away on a shelf, the floor seen below it far behind it (its
        // bottom row's floor hit is 5 m): its bottom row is nearer than the near limit.
        let racked = floor_view(|u, v| {
            ((b.x1..=b.x2).contains(&u) && (b.y1..=b.y2).contains(&v)).then_some(3.0)
        });
        assert!(!stands_on_floor(&racked, &plane, &k, b, near));
        assert_eq!(
            limits(&racked, Some(&plane), &k, b, 2.0).unwrap().lo_m,
            DepthRange::ALL.lo_m
        );
    }

    #[test]
    fn without_a_floor_below_only_the_size_limits() {
        let (plane, k) = level();
        let above = PixelBox {
            x1: 10,
            y1: 20,
            x2: 90,
            y2: 45,
        };
        let depth = floor_view(|_, _| None);
        let size = size_far_m(&k, above, 2.0).unwrap();
        for b in [
            above,
            // On the horizon row the ray runs along the floor.
            PixelBox { y2: 50, ..above },
            // One row below it the hit is 150 m away: too far to trust.
            PixelBox { y2: 51, ..above },
        ] {
            let r = limits(&depth, Some(&plane), &k, b, 2.0).unwrap();
            assert!((r.hi_m - size_far_m(&k, b, 2.0).unwrap()).abs() < 1e-12);
        }
        // A camera below the plane, or no plane.
        let below = FloorPlane::new([0.0, -1.0, 0.0], -1.0).unwrap();
        assert_eq!(
            limits(&depth, Some(&below), &k, above, 2.0).unwrap().hi_m,
            size
        );
        assert_eq!(limits(&depth, None, &k, above, 2.0).unwrap().hi_m, size);
        // A size that is not one: no gate.
        assert_eq!(limits(&depth, None, &k, above, f64::NAN), None);
        assert_eq!(limits(&depth, None, &k, above, 0.0), None);
    }

    #[test]
    fn the_size_limit_is_the_farthest_a_ball_of_that_size_spans_the_box() {
        let (_, k) = level();
        // One row, 20 px wide, centred on the axis: its edges' rays are 2 * atan(0.1) apart. A
        // ball of radius 1 m spans that angle at a centre distance of 1 / sin(atan(0.1)) =
        // sqrt(101) m; its far side is 1 m beyond.
        let b = PixelBox {
            x1: 40,
            y1: 50,
            x2: 60,
            y2: 50,
        };
        let far = size_far_m(&k, b, 2.0).unwrap();
        let expected = (101f64.sqrt() + 1.0) * (1.0 + RELATIVE_SLACK) + ABSOLUTE_SLACK_M;
        assert!((far - expected).abs() < 1e-9, "{far} vs {expected}");
        // A larger box is nearer; a larger object may be farther.
        let wide = PixelBox {
            x1: 20,
            x2: 80,
            ..b
        };
        assert!(size_far_m(&k, wide, 2.0).unwrap() < far);
        assert!(size_far_m(&k, b, 4.0).unwrap() > far);
        // Off the axis the same pixel width spans a smaller angle: the limit is farther.
        let off = PixelBox {
            x1: 80,
            x2: 99,
            ..b
        };
        assert!(size_far_m(&k, off, 2.0).unwrap() > far);
    }
}
