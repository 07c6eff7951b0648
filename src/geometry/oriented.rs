//! Minimum-area enclosing rectangle of 2D points (convex hull, then one rectangle per hull edge).
//!
//! Used by the oriented pose mode on the kept points in the camera's X-Z plane. The paper's own
//! annotator fits boxes with a convex hull; the minimum-area rectangle is the standard way to get
//! a yaw and extents from it.

/// A rectangle in the X-Z plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rect2 {
    /// Centre `(x, z)`.
    pub center: [f64; 2],
    /// Extent along the yaw direction.
    pub length: f64,
    /// Extent perpendicular to it.
    pub width: f64,
    /// Direction of the longer side, `atan2(dz, dx)`, in `(-pi/2, pi/2]`.
    pub yaw_rad: f64,
}

fn cross(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// Andrew's monotone chain. Sorts `points` in place; writes the hull (counter-clockwise, no
/// repeated first point) into `hull`. Non-finite points are ignored.
pub fn convex_hull(points: &mut [[f64; 2]], hull: &mut Vec<[f64; 2]>) {
    hull.clear();
    points.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    let finite = points
        .iter()
        .filter(|p| p[0].is_finite() && p[1].is_finite());
    for &p in finite.clone() {
        while hull.len() >= 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0 {
            hull.pop();
        }
        hull.push(p);
    }
    let lower_len = hull.len() + 1;
    for &p in finite.rev().skip(1) {
        while hull.len() >= lower_len && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
        {
            hull.pop();
        }
        hull.push(p);
    }
    if hull.len() > 1 {
        hull.pop();
    }
}

/// The minimum-area rectangle enclosing `points` (sorted in place). Degenerate inputs (one point,
/// collinear points) give a rectangle of zero width.
pub fn min_area_rect(points: &mut [[f64; 2]], hull: &mut Vec<[f64; 2]>) -> Rect2 {
    convex_hull(points, hull);
    match hull.len() {
        0 => {
            return Rect2 {
                center: [0.0; 2],
                length: 0.0,
                width: 0.0,
                yaw_rad: 0.0,
            }
        }
        1 => {
            return Rect2 {
                center: hull[0],
                length: 0.0,
                width: 0.0,
                yaw_rad: 0.0,
            }
        }
        _ => {}
    }
    let mut best: Option<(f64, Rect2)> = None;
    for i in 0..hull.len() {
        let a = hull[i];
        let b = hull[(i + 1) % hull.len()];
        let (dx, dz) = (b[0] - a[0], b[1] - a[1]);
        let len = dx.hypot(dz);
        if len <= 0.0 || !len.is_finite() {
            continue;
        }
        let (ux, uz) = (dx / len, dz / len);
        let (mut s_min, mut s_max, mut t_min, mut t_max) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for p in hull.iter() {
            let s = p[0] * ux + p[1] * uz;
            let t = -p[0] * uz + p[1] * ux;
            s_min = s_min.min(s);
            s_max = s_max.max(s);
            t_min = t_min.min(t);
            t_max = t_max.max(t);
        }
        let (ext_s, ext_t) = (s_max - s_min, t_max - t_min);
        let area = ext_s * ext_t;
        if best.as_ref().is_some_and(|(a, _)| *a <= area) {
            continue;
        }
        let (sc, tc) = ((s_min + s_max) / 2.0, (t_min + t_max) / 2.0);
        let center = [sc * ux - tc * uz, sc * uz + tc * ux];
        // The longer side sets the yaw.
        let (length, width, dir) = if ext_s >= ext_t {
            (ext_s, ext_t, (ux, uz))
        } else {
            (ext_t, ext_s, (-uz, ux))
        };
        best = Some((
            area,
            Rect2 {
                center,
                length,
                width,
                yaw_rad: normalize_half_turn(dir.1.atan2(dir.0)),
            },
        ));
    }
    best.map(|(_, r)| r).unwrap_or(Rect2 {
        center: hull[0],
        length: 0.0,
        width: 0.0,
        yaw_rad: 0.0,
    })
}

/// An angle folded into `(-pi/2, pi/2]` (a direction without its sense).
pub fn normalize_half_turn(a: f64) -> f64 {
    use std::f64::consts::PI;
    let mut a = a.rem_euclid(PI);
    if a > PI / 2.0 {
        a -= PI;
    }
    a
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotated_rectangle_is_recovered() {
        let yaw: f64 = 0.3;
        let (c, s) = (yaw.cos(), yaw.sin());
        let mut pts = Vec::new();
        for i in 0..=20 {
            for j in 0..=10 {
                let (x, z) = (i as f64 * 0.1 - 1.0, j as f64 * 0.08 - 0.4);
                pts.push([5.0 + x * c - z * s, 3.0 + x * s + z * c]);
            }
        }
        let mut hull = Vec::new();
        let r = min_area_rect(&mut pts, &mut hull);
        assert!((r.length - 2.0).abs() < 1e-9, "{r:?}");
        assert!((r.width - 0.8).abs() < 1e-9, "{r:?}");
        assert!((r.yaw_rad - yaw).abs() < 1e-9, "{r:?}");
        assert!((r.center[0] - 5.0).abs() < 1e-9 && (r.center[1] - 3.0).abs() < 1e-9);
    }

    #[test]
    fn degenerate_inputs_do_not_panic() {
        let mut hull = Vec::new();
        assert_eq!(min_area_rect(&mut [], &mut hull).length, 0.0);
        let r = min_area_rect(&mut [[1.0, 2.0]], &mut hull);
        assert_eq!(r.center, [1.0, 2.0]);
        let r = min_area_rect(&mut [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]], &mut hull);
        assert!((r.length - 2.0).abs() < 1e-12 && r.width == 0.0);
        let r = min_area_rect(&mut [[f64::NAN, 0.0], [1.0, 1.0]], &mut hull);
        assert_eq!(r.center, [1.0, 1.0]);
    }
}
