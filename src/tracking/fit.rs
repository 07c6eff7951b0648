//! A track's published velocity from a line through its detections' recent surface points
//! ([`super::TrackerConfig::velocity_fit`]).
//!
//! The motion filter ([`super::motion`]) must assume a large measurement noise, because an
//! amodal centre jumps by a good part of the object's size when its pose flips (the yaw by a
//! quarter turn, a measured extent taken for the prior or back): that noise makes it slow to see
//! an object start moving. The visible surface does not flip: [`VelocityFit`] keeps the last
//! surface points ([`crate::geometry::Pose3D::surface_m`]: the kept points' median, or, for a
//! box at the image's left or right border, the silhouette on the side still in view; at most
//! [`MAX_POINTS`], within [`SPAN_S`]) and numbers each run of one view of the object. A new run
//! starts when the kind of surface point changes, when another camera sees the object, or,
//! for a median, when the number of kept points changes by more than [`VIEW_POINTS_RATIO`]
//! either way (more or less of the object came into view, and the median moved along it; an
//! edge stays where it is on the object), or when the surface point lands farther from the last
//! one than the object could have driven ([`JUMP_M`] + [`MAX_SPEED_MPS`] times the time between
//! them: the depth read another part of it). A detection whose 2D box reaches the image's top or
//! bottom (but a vehicle's, whose published velocity has no vertical part), or whose surface
//! point is a median at its left or right border (the object cut off by it, its visible part
//! sliding as it comes into view), starts the buffer afresh and is not kept. A line with one
//! velocity and an offset per run is fitted through the longest recent stretch whose points
//! all lie within a tolerance of it ([`TOL_BASE_M`] + [`TOL_PER_M`] per metre of range); an
//! object that starts moving leaves the standing stretch behind within a few frames. The
//! fitted velocity is shrunk towards zero by its significance (a noise of at least
//! [`NOISE_FLOOR_M`]), so that a standing object's few consistent points do not read as
//! motion. Without a consistent stretch of three points there is no fit, and the motion
//! filter's velocity is published. A track keeps a second buffer of its amodal centres
//! ([`VelocityFit::push_centre`]: a run per camera and jump), whose line the tracker publishes
//! where it holds a longer stretch ([`super::published_fit`]).
//!
//! Pure arithmetic on a fixed-size buffer; no allocation.

use crate::geometry::SurfacePoint;

/// The most surface points kept.
const MAX_POINTS: usize = 16;
/// Points older than this (seconds before the newest) are dropped.
const SPAN_S: f64 = 1.6;
/// The fit's tolerance: every point within `TOL_BASE_M + TOL_PER_M * range` of its line.
const TOL_BASE_M: f64 = 0.05;
const TOL_PER_M: f64 = 0.005;
/// The least measurement noise assumed when weighing a fitted velocity, metres.
const NOISE_FLOOR_M: f64 = 0.03;
/// The significance weight's `k`: a fitted velocity `v` with standard deviation `sigma_v` per
/// axis is kept at `w = |v|^2 / (|v|^2 + 3 (k sigma_v)^2)` of its length (halved at `k sigma_v`
/// along each axis).
const SIGNIFICANCE: f64 = 2.0;
/// A detection with more than this many times the kept points of the one before, or fewer
/// than its share, starts a new run: its surface point sits elsewhere on the object.
const VIEW_POINTS_RATIO: f64 = 1.5;
/// The fastest a tracked object drives, m/s (a warehouse vehicle where people walk: 10-12 km/h),
/// and how far its surface point may stray besides, metres: a point farther than `JUMP_M +
/// MAX_SPEED_MPS * dt` from the one before (`dt` seconds earlier) starts a new run, as a new view
/// does. Measured (docs/tracks-notes.md, part twelve): with 0.8 m the mean moving and standing errors
/// fell on both families and every sensor model but the ideal sets' standing one (+0.0002 m/s);
/// 0.2 and 0.4 m each made one of them worse on a family or a sensor.
const MAX_SPEED_MPS: f64 = 3.0;
/// How far a surface point may stray past [`MAX_SPEED_MPS`]'s reach and stay in its run, metres.
const JUMP_M: f64 = 0.8;

#[derive(Debug, Clone, Copy, PartialEq)]
struct Point {
    t_s: f64,
    p: [f64; 3],
    run: u32,
}

/// A track's recent surface points and the runs of one view they fall in.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct VelocityFit {
    points: [Point; MAX_POINTS],
    len: usize,
    run: u32,
    /// The newest detection's view.
    view: Option<View>,
}

impl Default for VelocityFit {
    fn default() -> Self {
        Self {
            points: [Point {
                t_s: 0.0,
                p: [0.0; 3],
                run: 0,
            }; MAX_POINTS],
            len: 0,
            run: 0,
            view: None,
        }
    }
}

/// A detection's view of its object: its kept points, which surface point it gave, and its
/// camera.
type View = (usize, SurfacePoint, u8);

/// Whether two detections see the object differently enough that their surface points sit
/// elsewhere on it: another camera, another kind of surface point, or for a median another
/// number of kept points (an edge stays where it is as more of the object comes into view).
fn new_view(a: View, b: View) -> bool {
    let (na, nb) = (a.0 as f64, b.0 as f64);
    a.1 != b.1
        || a.2 != b.2
        || (b.1 == SurfacePoint::Median
            && (nb > na * VIEW_POINTS_RATIO || nb * VIEW_POINTS_RATIO < na))
}

impl VelocityFit {
    /// Takes a surface point `p` of kind `surface` measured at `t_s` seconds from `points` kept
    /// points by camera `source`. A point that is not finite, or older than the newest, starts
    /// the buffer afresh (after it, for a finite one).
    pub(super) fn push(
        &mut self,
        t_s: f64,
        p: [f64; 3],
        (points, surface): (usize, SurfacePoint),
        source: u8,
    ) {
        let finite = t_s.is_finite() && p.iter().all(|v| v.is_finite());
        let went_back = self.len > 0 && t_s < self.points[self.len - 1].t_s;
        if !finite || went_back {
            self.clear();
        }
        if !finite {
            return;
        }
        let view = (points, surface, source);
        let jumped = self.len > 0 && {
            let q = self.points[self.len - 1];
            super::dist(p, q.p) > JUMP_M + MAX_SPEED_MPS * (t_s - q.t_s)
        };
        if jumped || self.view.is_some_and(|v| new_view(v, view)) {
            self.run = self.run.wrapping_add(1);
        }
        self.view = Some(view);
        let keep_from = self.points[..self.len]
            .iter()
            .position(|q| t_s - q.t_s <= SPAN_S)
            .unwrap_or(self.len);
        let drop = keep_from.max((self.len + 1).saturating_sub(MAX_POINTS));
        self.points.copy_within(drop..self.len, 0);
        self.len -= drop;
        self.points[self.len] = Point {
            t_s,
            p,
            run: self.run,
        };
        self.len += 1;
    }

    /// Forgets every point (the object's view is not to be trusted: cut off by the image).
    pub(super) fn clear(&mut self) {
        self.len = 0;
        self.view = None;
    }

    /// Takes the amodal centre `p` of a detection measured at `t_s` seconds by camera
    /// `source`, as [`Self::push`] takes a surface point: a new run when another camera sees
    /// the object or the centre jumps. The number of kept points says nothing of where the
    /// centre sits on the object (it is the whole box's), so it starts no run.
    pub(super) fn push_centre(&mut self, t_s: f64, p: [f64; 3], source: u8) {
        self.push(t_s, p, (0, SurfacePoint::Median), source);
    }

    /// The velocity of [`Self::fitted`], when there is one.
    #[cfg(test)]
    pub(super) fn velocity(&self, range_m: f64) -> Option<[f64; 3]> {
        self.fitted(range_m).map(|f| f.velocity)
    }

    /// The velocity of the longest recent stretch (at least three points, one degree of
    /// freedom beyond its runs' offsets) whose points all lie within `TOL_BASE_M + TOL_PER_M *
    /// range_m` of the fitted line, shrunk by its significance, and how many points that
    /// stretch holds; `None` without one.
    pub(super) fn fitted(&self, range_m: f64) -> Option<Fitted> {
        self.fitted_from(range_m, 3)
    }

    /// [`Self::fitted`] of a stretch of at least `least` points (what would not be used is not
    /// searched for).
    pub(super) fn fitted_from(&self, range_m: f64, least: usize) -> Option<Fitted> {
        let range = if range_m.is_finite() {
            range_m.max(0.0)
        } else {
            0.0
        };
        let tol = TOL_BASE_M + TOL_PER_M * range;
        let pts = &self.points[..self.len];
        (least.max(3)..=pts.len()).rev().find_map(|n| {
            let (v, s) = fit(&pts[pts.len() - n..], tol)?;
            let sigma_v = NOISE_FLOOR_M / s.sqrt();
            let n2: f64 = v.iter().map(|x| x * x).sum();
            let w = n2 / (n2 + 3.0 * (SIGNIFICANCE * sigma_v).powi(2));
            w.is_finite().then(|| Fitted {
                velocity: v.map(|x| x * w),
                points: n,
            })
        })
    }
}

/// A velocity fitted through a stretch of recent points ([`VelocityFit::fitted`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Fitted {
    /// Metres per second, in the points' frame.
    pub(super) velocity: [f64; 3],
    /// How many points the stretch holds: how long one line has explained them.
    pub(super) points: usize,
}

/// The runs of `pts` (consecutive points of one run number): `(start, end)` index ranges.
fn runs(pts: &[Point]) -> impl Iterator<Item = (usize, usize)> + '_ {
    let mut start = 0;
    (1..=pts.len()).filter_map(move |i| {
        if i == pts.len() || pts[i].run != pts[start].run {
            let r = (start, i);
            start = i;
            Some(r)
        } else {
            None
        }
    })
}

/// One velocity and one offset per run through `pts` (at most [`MAX_POINTS`]): the velocity
/// and `sum (t - mean_run t)^2`, when there is at least one degree of freedom, the times
/// spread, and every point lies within `tol` (3D distance) of its run's line.
fn fit(pts: &[Point], tol: f64) -> Option<([f64; 3], f64)> {
    // Each point's time and centre about its run's means: the offsets drop out.
    let mut centred = [(0.0, [0.0; 3]); MAX_POINTS];
    let centred = &mut centred[..pts.len()];
    let mut count = 0usize;
    for (a, b) in runs(pts) {
        count += 1;
        let r = &pts[a..b];
        let n = r.len() as f64;
        let tm = r.iter().map(|q| q.t_s).sum::<f64>() / n;
        let pm: [f64; 3] = std::array::from_fn(|i| r.iter().map(|q| q.p[i]).sum::<f64>() / n);
        for (c, q) in centred[a..b].iter_mut().zip(r) {
            *c = (q.t_s - tm, std::array::from_fn(|i| q.p[i] - pm[i]));
        }
    }
    let s: f64 = centred.iter().map(|(dt, _)| dt * dt).sum();
    if pts.len() < count + 2 || !(s.is_finite() && s > 1e-9) {
        return None;
    }
    let v: [f64; 3] =
        std::array::from_fn(|i| centred.iter().map(|(dt, dp)| dt * dp[i]).sum::<f64>() / s);
    centred
        .iter()
        .all(|(dt, dp)| {
            let r2: f64 = (0..3).map(|i| (dp[i] - v[i] * dt).powi(2)).sum();
            r2.is_finite() && r2 <= tol * tol
        })
        .then_some((v, s))
}

#[cfg(test)]
mod tests {
    use super::*;

    const MEDIAN: SurfacePoint = SurfacePoint::Median;
    /// A detection's kept points, surface point and camera, the same view frame after frame.
    const VIEW: View = (5000, MEDIAN, 0);

    fn feed(f: &mut VelocityFit, t: f64, p: [f64; 3], view: View) {
        f.push(t, p, (view.0, view.1), view.2);
    }

    /// Ten surface points at 5 Hz of an object moving 1 m/s along x, in one view, the point
    /// `dy` metres further along y from the 7th on.
    fn shifted_from_the_seventh(dy: f64) -> VelocityFit {
        let mut f = VelocityFit::default();
        for k in 0..10 {
            let t = f64::from(k) * 0.2;
            feed(&mut f, t, [t, if k >= 6 { dy } else { 0.0 }, 0.5], VIEW);
        }
        f
    }

    #[test]
    fn a_steady_mover_reads_its_speed_and_a_standing_object_zero() {
        let (mut moving, mut standing) = (VelocityFit::default(), VelocityFit::default());
        for k in 0..12 {
            let t = f64::from(k) * 0.1;
            // +-1 cm of alternating noise.
            let e = if k % 2 == 0 { 0.01 } else { -0.01 };
            feed(&mut moving, t, [1.5 * t + e, 2.0, 0.5], VIEW);
            feed(&mut standing, t, [3.0 + e, 2.0 - e, 0.5], VIEW);
        }
        let v = moving.velocity(5.0).unwrap();
        assert!((v[0] - 1.5).abs() < 0.05 && v[1].abs() < 1e-9, "{v:?}");
        let s = standing.velocity(5.0).unwrap();
        assert!(s.iter().all(|x| x.abs() < 0.01), "{s:?}");
    }

    #[test]
    fn a_new_view_moves_the_offset_not_the_velocity() {
        // Moving at 1 m/s along x; from the 6th frame on twice the points are seen (more of
        // the object came into view) and the surface point sits 0.4 m farther along y: one
        // run, then another.
        let mut f = VelocityFit::default();
        for k in 0..10 {
            let t = f64::from(k) * 0.2;
            let (dy, view) = if k >= 6 {
                (0.4, (2 * VIEW.0, MEDIAN, 0))
            } else {
                (0.0, VIEW)
            };
            feed(&mut f, t, [t, dy, 0.5], view);
        }
        // The significance weight keeps 0.98 of a clean 1 m/s over these nine points.
        let v = f.velocity(5.0).unwrap();
        assert!((v[0] - 0.982).abs() < 0.001 && v[1].abs() < 1e-9, "{v:?}");
        // The same jump in the same view is not a line: the fit falls back to the stretch
        // after it.
        let g = shifted_from_the_seventh(0.4);
        // Four points, 0.95 of it.
        let w = g.velocity(5.0).unwrap();
        assert!((w[0] - 0.949).abs() < 0.001 && w[1].abs() < 1e-9, "{w:?}");
        assert_eq!(f.len, 9, "{SPAN_S} s at 5 Hz");
        // Another camera's view is a new run too, and so are a few points less.
        let mut h = VelocityFit::default();
        for k in 0..10 {
            let t = f64::from(k) * 0.2;
            let (dy, view) = match k {
                ..=3 => (0.0, VIEW),
                4..=6 => (0.4, (VIEW.0, MEDIAN, 1)),
                _ => (-0.3, (VIEW.0 / 2, MEDIAN, 1)),
            };
            feed(&mut h, t, [t, dy, 0.5], view);
        }
        let v = h.velocity(5.0).unwrap();
        assert!((v[0] - 1.0).abs() < 0.05 && v[1].abs() < 1e-9, "{v:?}");
    }

    #[test]
    fn a_jump_farther_than_the_object_could_drive_is_a_new_view() {
        // At 1 m/s, 5 Hz, the surface point jumps 2 m sideways from the 7th frame on (the depth
        // read another part of the object), in the same view: more than 0.8 m + 3 m/s * 0.2 s,
        // so a new run, whose offset takes the jump, as a new view's would (0.98 of 1 m/s, the
        // significance weight of nine points in two runs).
        let f = shifted_from_the_seventh(2.0);
        assert_eq!(f.run, 1);
        let v = f.velocity(5.0).unwrap();
        assert!((v[0] - 0.982).abs() < 0.001 && v[1].abs() < 1e-9, "{v:?}");
        // A vehicle at 2.9 m/s seen at 2 Hz moves 1.45 m a frame, within 0.8 m + 3 m/s * 0.5 s:
        // one run, its speed read.
        let mut g = VelocityFit::default();
        for k in 0..4 {
            let t = f64::from(k) * 0.5;
            feed(&mut g, t, [2.9 * t, 0.0, 0.5], VIEW);
        }
        assert_eq!(g.run, 0);
        let w = g.velocity(5.0).unwrap();
        assert!((w[0] - 2.9).abs() < 0.05, "{w:?}");
    }

    #[test]
    fn views_differ_past_the_ratio_either_way_or_by_camera_or_kind() {
        assert!(!new_view(VIEW, (7000, MEDIAN, 0)));
        assert!(!new_view(VIEW, (3400, MEDIAN, 0)));
        assert!(new_view(VIEW, (7600, MEDIAN, 0)));
        assert!(new_view(VIEW, (3300, MEDIAN, 0)));
        assert!(new_view(VIEW, (VIEW.0, MEDIAN, 1)));
        assert!(new_view((0, MEDIAN, 0), (1, MEDIAN, 0)));
        assert!(!new_view((0, MEDIAN, 0), (0, MEDIAN, 0)));
        // Another kind of surface point is another view; an edge stays one view however many
        // points come into sight, and a change of camera still starts a run.
        let edge = SurfacePoint::LeftEdge;
        assert!(new_view(VIEW, (VIEW.0, edge, 0)));
        assert!(new_view(
            (VIEW.0, edge, 0),
            (VIEW.0, SurfacePoint::RightEdge, 0)
        ));
        assert!(!new_view((500, edge, 0), (5000, edge, 0)));
        assert!(!new_view((5000, edge, 0), (500, edge, 0)));
        assert!(new_view((500, edge, 0), (500, edge, 1)));
    }

    #[test]
    fn a_start_is_seen_within_a_few_frames() {
        // Standing for a second at 10 Hz, then 1.2 m/s along y: the stretch that fits a line
        // takes in a few standing points near the start (they lie within the tolerance of it),
        // so the fit leans low for a few frames, then reads the speed.
        let mut f = VelocityFit::default();
        for k in 0..20 {
            let t = f64::from(k) * 0.1;
            let y = if k > 10 { 1.2 * (t - 1.0) } else { 0.0 };
            feed(&mut f, t, [4.0, y, 0.5], VIEW);
            let Some(v) = f.velocity(4.0) else {
                assert!(k < 2, "{k}: three points make a line");
                continue;
            };
            match k {
                ..=10 => assert!(v[1].abs() < 1e-9, "{k}: {v:?}"),
                13 => assert!(v[1] > 0.6, "{k}: {v:?}"),
                16.. => assert!((v[1] - 1.2).abs() < 0.15, "{k}: {v:?}"),
                _ => {}
            }
            assert!(v[0].abs() < 1e-9 && v[2].abs() < 1e-9, "{k}: {v:?}");
        }
    }

    #[test]
    fn noise_beyond_the_tolerance_gives_no_fit() {
        let mut f = VelocityFit::default();
        for k in 0..10 {
            let t = f64::from(k) * 0.1;
            let e = if k % 2 == 0 { 0.3 } else { -0.3 };
            feed(&mut f, t, [e, 0.0, 0.5], VIEW);
        }
        assert_eq!(f.velocity(5.0), None);
        // Two points are no line.
        let mut g = VelocityFit::default();
        feed(&mut g, 0.0, [0.0; 3], VIEW);
        feed(&mut g, 0.1, [0.1, 0.0, 0.0], VIEW);
        assert_eq!(g.velocity(5.0), None);
    }

    #[test]
    fn the_buffer_is_bounded_and_starts_afresh_on_bad_input_or_a_clear() {
        let mut f = VelocityFit::default();
        for k in 0..100 {
            feed(&mut f, f64::from(k) * 0.01, [0.0; 3], VIEW);
        }
        assert_eq!(f.len, MAX_POINTS);
        assert_eq!(f.points[MAX_POINTS - 1].t_s, 0.99);
        feed(&mut f, 0.5, [0.0; 3], VIEW);
        assert_eq!(f.len, 1, "time went back");
        feed(&mut f, 0.6, [f64::NAN, 0.0, 0.0], VIEW);
        assert_eq!(f.len, 0);
        feed(&mut f, f64::INFINITY, [0.0; 3], VIEW);
        assert_eq!(f.len, 0);
        for k in 0..5 {
            // Kept points doubling every frame: runs of one point, no fit.
            feed(&mut f, f64::from(k) * 0.1, [0.0; 3], (1 << k, MEDIAN, 0));
        }
        assert_eq!(f.len, 5);
        assert_eq!(f.velocity(5.0), None);
        for k in 5..10 {
            feed(&mut f, f64::from(k) * 0.1, [0.0; 3], (16, MEDIAN, 0));
        }
        assert_eq!(f.velocity(5.0), Some([0.0; 3]));
        assert_eq!(
            f.velocity(f64::NAN),
            Some([0.0; 3]),
            "a range not known: the base tolerance"
        );
        f.clear();
        assert_eq!((f.len, f.velocity(5.0)), (0, None));
    }
}
