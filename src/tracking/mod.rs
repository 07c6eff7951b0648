//! Multi-object tracking of 3D detections: stable ids, states and velocities.
//!
//! One [`Tracker`] per camera (or per robot, fed by its cameras in one frame). Each track's
//! centre is a standing and a moving Kalman model weighed against each other (`motion`: an
//! interacting multiple model, [`TrackerConfig::standing_model`]), its yaw smoothed modulo 180
//! degrees (a box's length axis has no front) and its size smoothed. Detections are associated
//! per class by 3D distance from each track's predicted centre (its vertical part weighed more,
//! [`TrackerConfig::vertical_weight`]), gated, and by the overlap of their 2D box with the
//! track's last box moved to where its predicted centre now projects, clipped to the image as
//! a detection's box is ([`View`]; without one, the box of the frame before)
//! ([`TrackerConfig::iou_gate`]: a 3D estimate that jumped keeps its track), with an optimal
//! assignment (Kuhn-Munkres, `pathfinding`); a small object's gate is its footprint diagonal
//! ([`TrackerConfig::size_gate_diag`]), and what that assignment leaves over goes to a second
//! one within a large object's wider gate ([`TrackerConfig::reacquire_diag`]). The update is
//! robust ([`TrackerConfig::huber_k`], [`TrackerConfig::reject_k`]): a wrong 3D estimate moves a
//! track little or not at all, and a track whose detections stay far from its filter restarts
//! the filter at them ([`TrackerConfig::restart_after`]). The published velocity is the models'
//! mixture, or with [`TrackerConfig::velocity_fit`] (the default) that of a line through the
//! track's recent surface points (`fit`: the kept points' median, or the silhouette away from a
//! side border of the image, which does not flip with the box; or through its amodal centres
//! where that line holds longer, [`published_fit`]) where one holds them and the
//! object is likely enough to move: by the motion filter, or, for a class that drives
//! ([`crate::geometry::ClassMotion`]), by the line running along the track's length axis (a
//! vehicle's published velocity has no vertical part); a class that is carried waits for even
//! odds ([`CARRIED_MIN_MOVING_PROB`]). With
//! [`TrackerConfig::hold_length_axis`] a track holds its object's length axis across frames
//! (`axis`): a frame whose size prior allows either horizontal axis and that chose the other
//! one is turned a quarter to the track's, before the track takes it.
//! Tracks are [`TrackState::Tentative`] until seen
//! [`TrackerConfig::confirm_hits`] times (kept, unpublished, while unseen:
//! [`TrackerConfig::keep_tentative`]), then [`TrackState::Confirmed`], [`TrackState::Lost`]
//! while unseen (still predicted and matched), and removed after
//! [`TrackerConfig::max_lost_s`]. Ids count from 1 and are never reused within a tracker's life.
//!
//! The tracker runs in whatever frame its measurements are in; it must be one where the
//! objects' motion is not the camera's own (the map, or the robot base of a standing robot),
//! otherwise the robot's motion becomes the objects' velocity.
//!
//! [`FrameTracker`] feeds a camera's processed frames to a tracker in the frame it is given
//! ([`TrackingFrame`]: the map when the robot's pose is known, else the robot's base).
//!
//! One tracker can take the frames of several cameras (a robot's, [`Tracker::update_from`]:
//! each frame names its camera, up to [`MAX_SOURCES`]). A track is then the robot's: any of its
//! cameras may match it, it is lost only when none of the cameras that saw it last still sees
//! it, and the 2D-box cue compares boxes of one camera only. With one camera this is exactly
//! the per-camera tracker.
//!
//! Pure: no I/O, no threads; the per-frame buffers are reused.

use pathfinding::kuhn_munkres::kuhn_munkres_min;

use crate::detections::{Detection3D, DetectionFrame, Track as DetectionTrack};
use crate::geometry::{borders_reached, ClassMotion, Intrinsics, Pose3D, Rigid, SurfacePoint};
use crate::image::xyxy_iou;
use axis::AxisVote;
use fit::VelocityFit;
use motion::Kinematics;
use pathfinding::matrix::Matrix;

mod axis;
mod fit;
mod motion;
pub use axis::{LengthAxes, LengthAxis, NoAxes};
pub use motion::MotionConfig;

/// A track's state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TrackState {
    /// Seen fewer than `confirm_hits` times (in a row without `keep_tentative`).
    Tentative,
    /// Seen often enough, and in this frame.
    Confirmed,
    /// Confirmed once, not seen in this frame (predicted).
    Lost,
    /// Gone: not seen for `max_lost_s` (or, without `keep_tentative`, a tentative track missed
    /// once).
    Removed,
}

/// Tracker parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackerConfig {
    /// A detection farther than this from a track's predicted centre is not its, metres (nearer
    /// for a small object, [`TrackerConfig::size_gate_diag`]; farther for what is left over,
    /// [`TrackerConfig::reacquire_diag`]).
    pub gate_m: f64,
    /// Detections that confirm a track (in a row without `keep_tentative`).
    pub confirm_hits: u32,
    /// A track unseen this long is removed, seconds (a tentative one at its first miss
    /// without `keep_tentative`).
    pub max_lost_s: f64,
    /// A tentative track that is missed is kept (unpublished while unseen) for `max_lost_s` as
    /// a confirmed one is, and confirmed once seen `confirm_hits` times in all: an object seen
    /// in a frame or two, then hidden or too small for a box for a while, keeps its id when it
    /// comes back. False: removed when missed once (SORT's rule), confirmed by hits in a row.
    pub keep_tentative: bool,
    /// The first association's gate for a track is at most this many of its footprint
    /// diagonals (length and width; no less than [`MIN_GATE_M`]): among a stack of KLTs, a
    /// centre `gate_m` away is a neighbour's, and taking it swaps the two ids. 0: `gate_m`
    /// for every track.
    pub size_gate_diag: f64,
    /// A second association for what the first (within `gate_m`) left over: a detection and a
    /// track of its class are matched within this many of the track's footprint diagonals
    /// (length and width), when that is more than `gate_m` (at most [`MAX_GATE_M`]). A long
    /// object's amodal centre jumps when what is seen of it changes (cut off at the image's
    /// border, its far end hidden, its length axis flipped), and it should keep its id; the
    /// second pass never takes a detection or a track that the first matched. 0: off.
    pub reacquire_diag: f64,
    /// The association's distance (cost and gates) counts the vertical difference of two
    /// centres (along the tracking frame's up, +Z) this many times. An amodal centre's height
    /// is measured (from the points and the floor) while its horizontal position moves with
    /// what is assumed of the object, and stacked objects (a tower of KLTs, racked pallets)
    /// are neighbours along up: a neighbour above is then farther than one beside. 1: the
    /// plain 3D distance.
    pub vertical_weight: f64,
    /// White-acceleration process noise, m/s^2 (how quickly objects change speed).
    pub accel_noise: f64,
    /// Measurement noise of a centre: `base + per_m * range` metres (standard deviation).
    pub meas_noise_base_m: f64,
    pub meas_noise_per_m: f64,
    /// Weight of a new yaw / size in the smoothed one, (0, 1].
    pub smoothing: f64,
    /// A detection whose 2D box overlaps a track's box of the previous frame by at least this
    /// IoU may be its even beyond `gate_m` (a 3D estimate that jumped), and overlap lowers the
    /// association cost: `min(distance, gate) * (1 - IoU)`. Above 1: 3D distance only.
    pub iou_gate: f64,
    /// Robust update (Huber): a centre whose innovation is more than this Mahalanobis distance
    /// from the prediction pulls the track with its noise inflated in proportion, so that a
    /// wrong 3D estimate does not become a velocity. Infinite: a plain Kalman update.
    pub huber_k: f64,
    /// Beyond this Mahalanobis distance a matched centre is taken as a wrong 3D estimate (the
    /// depth filter's region on the wall behind): the track keeps its id and box but its motion
    /// is not updated. Infinite: never.
    pub reject_k: f64,
    /// After this many matched centres in a row taken as wrong (beyond `reject_k`), each more
    /// than [`RESTART_DIAG`] of the track's footprint diagonals from it, the motion filter
    /// starts afresh at the last one (id, box, yaw, size and velocity fit kept): the
    /// detections the track keeps taking (by their 2D box, or the second association) are its
    /// object's, and the filter was left behind (a nearer object of the class that drove in
    /// front of it and took its box; its own centre moved by more than a frame's update can
    /// follow). Left there, the filter meets each detection far off, and the few it does take
    /// with their noise inflated (between `huber_k` and `reject_k`) pull it along as a
    /// velocity of metres a second. One wrong estimate alone still moves nothing. 0: never.
    pub restart_after: u32,
    /// A new track's speed prior, m/s (standard deviation per axis about standing still): most
    /// things in a warehouse stand, and a few frames of a new track say little about its speed.
    pub initial_speed_sigma_mps: f64,
    /// A standing model beside the moving one ([`MotionConfig::standing_model`]).
    pub standing_model: bool,
    /// How often an object starts or stops, per second ([`MotionConfig::switch_rate_hz`]).
    pub switch_rate_hz: f64,
    /// How fast a standing object's position may wander, m/s.
    pub standing_drift_mps: f64,
    /// A new track's probability of moving.
    pub initial_moving_prob: f64,
    /// Publish the velocity of a line fitted through the track's recent surface points
    /// ([`Measurement::surface_m`]), one offset per run of one view ([`fit`]), where such a
    /// line holds them and the motion filter gives the object at least
    /// [`FIT_MIN_MOVING_PROB`] of moving ([`CARRIED_MIN_MOVING_PROB`] for a class that is
    /// carried), or, for a class that drives, where the line runs along the track's length
    /// axis ([`DRIVE_MAX_ANGLE_DEG`], [`DRIVE_MIN_SPEED_MPS`]); the motion filter's velocity
    /// otherwise (how a class moves: [`Measurement::motion`]). Faster to see an object start
    /// moving and closer to a mover's speed, a little noisier on some standing objects. The
    /// motion filter (positions, association) is the same either way.
    pub velocity_fit: bool,
    /// Hold each track's length axis across frames ([`axis`]): a detection whose size prior
    /// allows either horizontal axis to be the length ([`LengthAxis::Open`]) and that chose the
    /// other one than its track holds is turned a quarter (through [`LengthAxes::turn`]) before
    /// the track takes it. A track holds the axis of its last settled detection (the prior rules
    /// the other out), else the one most of its open detections chose.
    pub hold_length_axis: bool,
}

impl TrackerConfig {
    /// The motion filter's share of the parameters.
    pub fn motion(&self) -> MotionConfig {
        MotionConfig {
            accel_noise: self.accel_noise,
            initial_speed_sigma_mps: self.initial_speed_sigma_mps,
            standing_model: self.standing_model,
            switch_rate_hz: self.switch_rate_hz,
            standing_drift_mps: self.standing_drift_mps,
            initial_moving_prob: self.initial_moving_prob,
        }
    }
}

impl Default for TrackerConfig {
    fn default() -> Self {
        Self {
            gate_m: 1.5,
            confirm_hits: 3,
            max_lost_s: 3.0,
            keep_tentative: true,
            size_gate_diag: 1.0,
            reacquire_diag: 0.5,
            vertical_weight: 2.0,
            accel_noise: 0.3,
            meas_noise_base_m: 0.15,
            meas_noise_per_m: 0.05,
            smoothing: 0.3,
            iou_gate: 0.3,
            huber_k: 3.5,
            reject_k: 4.3,
            restart_after: 2,
            initial_speed_sigma_mps: 0.5,
            standing_model: true,
            switch_rate_hz: 0.1,
            standing_drift_mps: 0.05,
            initial_moving_prob: 0.5,
            velocity_fit: true,
            hold_length_axis: false,
        }
    }
}

/// With [`TrackerConfig::velocity_fit`], the least probability of moving (the motion filter's
/// models weighed) at which the fitted velocity is published: below it the object is taken to
/// stand, and the filter's velocity (near zero) is. A standing object's surface point slides
/// as the camera drives past and its view changes; a mover passes this within a few frames of
/// its start.
pub const FIT_MIN_MOVING_PROB: f64 = 0.2;

/// For a class that is carried ([`ClassMotion::Carried`]), the least probability of moving at
/// which the fitted velocity is published: such an object stands unless something carries it,
/// and a standing one's motion filter weighs the two models about evenly (its amodal centre
/// jumps as its pose changes), often past [`FIT_MIN_MOVING_PROB`].
pub const CARRIED_MIN_MOVING_PROB: f64 = 0.5;

/// For a class that drives ([`ClassMotion::Drives`]), a fitted velocity within this of the
/// track's length axis is published whatever the motion filter says, degrees: a vehicle drives
/// along its length, while a standing one's surface point slides whichever way the camera's
/// view of it changes. The filter, whose measurements are the noisy amodal centres, takes a
/// second or more to see a vehicle that starts from a standstill.
pub const DRIVE_MAX_ANGLE_DEG: f64 = 15.0;

/// For a class that drives, the least fitted horizontal speed published on its direction
/// alone, m/s: slower, the filter decides.
pub const DRIVE_MIN_SPEED_MPS: f64 = 0.25;

/// A fit through the amodal centres replaces the surface point's when its stretch is as long
/// and holds at least this many points ([`published_fit`]).
pub const CENTRE_FIT_MIN_POINTS: usize = 5;

/// Which of a track's two fitted lines gives its published velocity: the surface point's
/// (`surface`), unless the amodal centres' (`centre`) holds a longer stretch, or one as long
/// (or the surface point has none) of at least [`CENTRE_FIT_MIN_POINTS`].
///
/// The surface point slides along an object whose visible part changes within one view (a
/// vehicle that turns or comes nearer, more of it coming into view a little each frame): its
/// line bends, and the fit keeps only its last few points. The centre is the whole box's and
/// does not slide, but it jumps when the pose flips, and a stretch of it breaks there. The
/// series that one line explains for longer is the one following the object; a short
/// stretch of centres is as likely one between two flips. Measured (docs/tracks-notes.md,
/// part thirteen): with the centres' line the mean moving and standing errors fell on both
/// families and every sensor model.
fn published_fit(surface: Option<fit::Fitted>, centre: Option<fit::Fitted>) -> Option<fit::Fitted> {
    centre
        .filter(|c| c.points >= centre_fit_least(surface))
        .or(surface)
}

/// The fewest points a stretch of centres needs to be published beside `surface`
/// ([`published_fit`]: more than the surface point's, or as many and at least
/// [`CENTRE_FIT_MIN_POINTS`]); a shorter one is not searched for.
fn centre_fit_least(surface: Option<fit::Fitted>) -> usize {
    match surface {
        Some(s) if s.points >= CENTRE_FIT_MIN_POINTS => s.points,
        Some(s) => s.points + 1,
        None => CENTRE_FIT_MIN_POINTS,
    }
}

/// Whether a track's fitted velocity `v` (in the tracking frame, up +Z) is published: the
/// motion filter gives it `p_moving` of moving, its class moves as `motion`, and its length
/// axis points along `length_yaw_rad` (modulo a half turn).
fn publishes_fit(motion: ClassMotion, p_moving: f64, v: &[f64; 3], length_yaw_rad: f64) -> bool {
    match motion {
        ClassMotion::Any => p_moving >= FIT_MIN_MOVING_PROB,
        ClassMotion::Carried => p_moving >= CARRIED_MIN_MOVING_PROB,
        ClassMotion::Drives => {
            let speed = v[0].hypot(v[1]);
            let off = (v[1].atan2(v[0]) - length_yaw_rad).rem_euclid(std::f64::consts::PI);
            let along = speed >= DRIVE_MIN_SPEED_MPS
                && off.min(std::f64::consts::PI - off) <= DRIVE_MAX_ANGLE_DEG.to_radians();
            p_moving >= FIT_MIN_MOVING_PROB || along
        }
    }
}

/// One detection as the tracker takes it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    pub class_id: u32,
    /// Box centre in the tracking frame, metres.
    pub center_m: [f64; 3],
    /// The camera's position in the tracking frame (the range sets the measurement noise).
    pub camera_m: [f64; 3],
    /// Yaw about the tracking frame's up, radians.
    pub yaw_rad: f64,
    pub size_m: [f64; 3],
    /// The detection's 2D box `[x1, y1, x2, y2]`, pixels, when it has one (the association's
    /// image-overlap cue, between frames of one camera).
    pub box_px: Option<[f64; 4]>,
    /// What its own frame says of which horizontal axis is its length (its yaw's).
    pub axis: LengthAxis,
    /// A point of its visible surface in the tracking frame ([`Pose3D::surface_m`]) and which
    /// one it is ([`Pose3D::surface`]), the number of kept points it was read from, and
    /// whether the image cuts the object off so that the point slides along it (its 2D box
    /// reaches the image's top or bottom, unless its class drives, or its left or right border
    /// with a median for its surface point): what [`TrackerConfig::velocity_fit`] fits.
    pub surface_m: [f64; 3],
    pub surface: SurfacePoint,
    pub points: usize,
    pub cut_by_image: bool,
    /// How its class moves ([`TrackerConfig::velocity_fit`]: when a fitted velocity is
    /// published).
    pub motion: ClassMotion,
}

/// The camera a frame was taken with, in the tracking frame: with it, the 2D-box cue compares
/// a detection's box with the track's box of the frame before moved to where the track's
/// predicted centre now projects (and scaled by its change of depth), not with that box where
/// it was: a robot driving past objects moves their boxes across the image, and a box left in
/// place would overlap the neighbour that moved in rather than the object itself.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    pub camera_from_tracking: Rigid,
    pub intrinsics: Intrinsics,
    /// The image's `[width, height]`, pixels. A box moved past the image's edge is clipped to
    /// it: a detection's box is, and an object coming back at the border (cut off by it) is
    /// then compared with the part of its track's box that can still be seen. `None`: not
    /// clipped.
    pub image_px: Option<[f64; 2]>,
}

/// Nearer than this a centre does not move a box (it is at or behind the camera), metres.
const MIN_BOX_DEPTH_M: f64 = 0.05;

impl View {
    /// `(u, v, depth)` of a tracking-frame point in this view; `None` behind the camera.
    fn anchor(&self, p: [f64; 3]) -> Option<[f64; 3]> {
        let c = self.camera_from_tracking.apply(p);
        if c[2].is_nan() || c[2] < MIN_BOX_DEPTH_M {
            return None;
        }
        let (u, v) = self.intrinsics.project(c)?;
        Some([u, v, c[2]])
    }

    /// `b`, whose track's centre was at `from` (`(u, v, depth)` in its frame), moved to where
    /// the track's centre `now` projects in this view, clipped to the image when its size is
    /// known; `None` when it no longer projects, or lies outside the image.
    fn moved_box(&self, b: &[f64; 4], from: [f64; 3], now: [f64; 3]) -> Option<[f64; 4]> {
        let to = self.anchor(now)?;
        let s = from[2] / to[2];
        let mut moved = [
            to[0] + s * (b[0] - from[0]),
            to[1] + s * (b[1] - from[1]),
            to[0] + s * (b[2] - from[0]),
            to[1] + s * (b[3] - from[1]),
        ];
        if !moved.iter().all(|v| v.is_finite()) {
            return None;
        }
        if let Some([w, h]) = self.image_px {
            moved = [
                moved[0].max(0.0),
                moved[1].max(0.0),
                moved[2].min(w),
                moved[3].min(h),
            ];
            if !(moved[0] < moved[2] && moved[1] < moved[3]) {
                return None;
            }
        }
        Some(moved)
    }
}

/// What the tracker says about one detection.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TrackInfo {
    /// The track's id (from 1).
    pub id: u32,
    /// Tentative or confirmed.
    pub confirmed: bool,
    /// Velocity of the centre in the tracking frame, m/s.
    pub velocity_mps: [f64; 3],
    /// Frames since the track began (1 on its first).
    pub age_frames: u32,
    /// The smoothed centre, yaw and size.
    pub center_m: [f64; 3],
    pub yaw_rad: f64,
    pub size_m: [f64; 3],
}

#[derive(Debug, Clone)]
struct Track {
    id: u32,
    class_id: u32,
    state: TrackState,
    motion: Kinematics,
    /// `(cos 2yaw, sin 2yaw)`, smoothed: yaw modulo 180 degrees.
    yaw2: [f64; 2],
    size_m: [f64; 3],
    hits: u32,
    age_frames: u32,
    last_seen_ns: u64,
    last_ns: u64,
    /// The 2D box of its last detection, the camera it came from and that camera's update
    /// (frame) it came in.
    box_px: Option<[f64; 4]>,
    box_source: u8,
    box_update: u64,
    /// Where the track's centre was in that frame's image: `(u, v, depth)`, when the frame
    /// came with its [`View`].
    box_anchor: Option<[f64; 3]>,
    /// The cameras whose latest frame matched it, and those that ever did (bit per source).
    seen_now: u64,
    seen_ever: u64,
    /// Its detections' recent surface points and amodal centres, and the velocity fitted
    /// through one of them at its last update ([`published_fit`]), with `velocity_fit`.
    fit: VelocityFit,
    centre_fit: VelocityFit,
    fit_velocity: Option<[f64; 3]>,
    /// Its matched centres in a row taken as wrong estimates far from it
    /// ([`TrackerConfig::restart_after`]).
    far_rejects: u32,
    /// How its class moves, by its latest detection.
    class_motion: ClassMotion,
    /// Its length axis, with `hold_length_axis`.
    axis: AxisVote,
}

impl Track {
    fn center(&self) -> [f64; 3] {
        self.motion.center()
    }

    /// The diagonal of its footprint (length and width), metres: what its gates and its
    /// restart distance scale with.
    fn footprint_diag(&self) -> f64 {
        self.size_m[0].hypot(self.size_m[2])
    }

    fn info(&self) -> TrackInfo {
        TrackInfo {
            id: self.id,
            confirmed: self.state == TrackState::Confirmed,
            velocity_mps: self.velocity(),
            age_frames: self.age_frames,
            center_m: self.center(),
            yaw_rad: self.yaw_rad(),
            size_m: self.size_m,
        }
    }

    /// The published velocity: the fitted one where it is published, else the motion
    /// filter's; a vehicle's without its vertical part ([`ClassMotion::Drives`]: it drives on
    /// the floor, and what moves its box's centre or surface point up or down is its view, or
    /// its mast, not its motion).
    fn velocity(&self) -> [f64; 3] {
        let mut v = self.fit_velocity.unwrap_or_else(|| self.motion.velocity());
        if self.class_motion == ClassMotion::Drives {
            v[2] = 0.0;
        }
        v
    }

    /// The smoothed yaw, radians, modulo a half turn.
    fn yaw_rad(&self) -> f64 {
        0.5 * self.yaw2[1].atan2(self.yaw2[0])
    }
}

/// A track that changed state without a detection this frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TrackEvent {
    pub id: u32,
    pub class_id: u32,
    /// [`TrackState::Lost`] or [`TrackState::Removed`].
    pub state: TrackState,
}

/// The most cameras one tracker takes frames from (sources `0..MAX_SOURCES`).
pub const MAX_SOURCES: usize = 64;

/// The tracks of one camera (or robot).
#[derive(Debug, Clone)]
pub struct Tracker {
    config: TrackerConfig,
    tracks: Vec<Track>,
    next_id: u32,
    /// The latest frame time seen.
    last_time_ns: u64,
    /// Updates so far per source (the frame counter the 2D cue compares with).
    updates: [u64; MAX_SOURCES],
    /// Scratch: per-class index lists and the assignment's cost matrix.
    rows: Vec<usize>,
    cols: Vec<usize>,
    costs: Vec<i64>,
    /// Scratch: each row's gate, metres.
    gates: Vec<f64>,
    matched: Vec<bool>,
}

/// Costs are integer micrometres for the optimal assignment.
const COST_SCALE: f64 = 1e6;
/// How far, in the track's footprint diagonals (length and width), a rejected centre must lie
/// from the track's predicted one to count towards [`TrackerConfig::restart_after`]: nearer,
/// it is the object's own centre jumping as its view changes, which the filter should not
/// follow.
pub const RESTART_DIAG: f64 = 1.0;

/// The widest association gate, metres (whatever size a detection reports).
pub const MAX_GATE_M: f64 = 100.0;
/// The narrowest association gate `size_gate_diag` gives, metres (whatever size a detection
/// reports).
pub const MIN_GATE_M: f64 = 0.3;

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    weighted_dist(a, b, 1.0)
}

/// The distance of `a` and `b` with the vertical (Z) difference counted `vertical` times.
fn weighted_dist(a: [f64; 3], b: [f64; 3], vertical: f64) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (vertical * (a[2] - b[2])).powi(2)).sqrt()
}

impl Tracker {
    /// The first association's gate, metres.
    fn narrow_gate(&self) -> f64 {
        self.config.gate_m.min(MAX_GATE_M)
    }

    /// The association gate of track `ti` in `stage`, metres: in the first `gate_m`, or less
    /// for a small object (`size_gate_diag`), in the second the larger of `gate_m` and
    /// `reacquire_diag` of the track's footprint diagonals.
    fn gate_of(&self, ti: usize, stage: usize) -> f64 {
        let c = &self.config;
        let gate = self.narrow_gate();
        let diag = self.tracks[ti].footprint_diag();
        if !diag.is_finite() {
            return gate;
        }
        if stage == 0 {
            if c.size_gate_diag > 0.0 {
                gate.min((c.size_gate_diag * diag).max(MIN_GATE_M))
            } else {
                gate
            }
        } else {
            gate.max((c.reacquire_diag * diag).min(MAX_GATE_M))
        }
    }

    /// One optimal assignment of class `class`'s tracks to its detections: in stage 0 all of
    /// them, in stage 1 those stage 0 left unmatched (the tracks whose gate stage 1 widens).
    /// Fills `assigned` and `self.matched`.
    fn assign_class(
        &mut self,
        class: u32,
        stage: usize,
        (source, update, view): (u8, u64, Option<&View>),
        detections: &[Measurement],
        assigned: &mut [Option<usize>],
    ) {
        let c = self.config;
        // The second pass reads only the tracks whose gate it widens (a pair within `gate_m`
        // that the first pass left is no better matched by a second one).
        let narrow = self.narrow_gate();
        let mut rows = std::mem::take(&mut self.rows);
        rows.clear();
        rows.extend((0..self.tracks.len()).filter(|&i| {
            self.tracks[i].class_id == class
                && (stage == 0 || (!self.matched[i] && self.gate_of(i, stage) > narrow))
        }));
        self.rows = rows;
        self.cols.clear();
        self.cols.extend(
            (0..detections.len()).filter(|&j| {
                detections[j].class_id == class && (stage == 0 || assigned[j].is_none())
            }),
        );
        if self.rows.is_empty() || (stage > 0 && self.cols.is_empty()) {
            return;
        }
        let (nr, nd) = (self.rows.len(), self.cols.len());
        let nc = nd + nr;
        // Per class: tracks x (detections + one "unmatched" column per track).
        self.gates.clear();
        for r in 0..nr {
            let g = self.gate_of(self.rows[r], stage);
            self.gates.push(g);
        }
        let widest = self.gates.iter().copied().fold(0.0, f64::max);
        let never = 4 * (widest * COST_SCALE) as i64 + 1;
        self.costs.clear();
        for (r, &ti) in self.rows.iter().enumerate() {
            let t = &self.tracks[ti];
            let g_m = self.gates[r];
            let pred = t.center();
            // The image-overlap cue: against the track's last box from this camera, moved
            // with the view; without a view, only the box of this camera's frame just before.
            let last_box = t.box_px.filter(|_| t.box_source == source).and_then(|b| {
                match (view, t.box_anchor) {
                    (Some(v), Some(a)) => v.moved_box(&b, a, pred),
                    _ => (t.box_update + 1 == update).then_some(b),
                }
            });
            for &dj in &self.cols {
                let d = weighted_dist(pred, detections[dj].center_m, c.vertical_weight);
                let iou = match (&last_box, &detections[dj].box_px) {
                    (Some(a), Some(b)) => xyxy_iou(a, b),
                    _ => 0.0,
                };
                let near = d.is_finite() && d <= g_m;
                // Beyond the gate and the overlap: worse than leaving both unmatched.
                let cost = if near || iou >= c.iou_gate {
                    (d.min(g_m) * (1.0 - iou) * COST_SCALE) as i64
                } else {
                    never
                };
                self.costs.push(cost);
            }
            for k in 0..nr {
                self.costs.push(if k == r {
                    (g_m * COST_SCALE) as i64
                } else {
                    never
                });
            }
        }
        let Ok(m) = Matrix::from_vec(nr, nc, self.costs.clone()) else {
            return;
        };
        let (_, cols) = kuhn_munkres_min(&m);
        for (r, &col) in cols.iter().enumerate() {
            if col < nd && self.costs[r * nc + col] <= (self.gates[r] * COST_SCALE) as i64 {
                let (ti, dj) = (self.rows[r], self.cols[col]);
                assigned[dj] = Some(ti);
                self.matched[ti] = true;
            }
        }
    }

    pub fn new(config: TrackerConfig) -> Self {
        Self {
            config,
            tracks: Vec::new(),
            next_id: 1,
            last_time_ns: 0,
            updates: [0; MAX_SOURCES],
            rows: Vec::new(),
            cols: Vec::new(),
            costs: Vec::new(),
            gates: Vec::new(),
            matched: Vec::new(),
        }
    }

    pub fn config(&self) -> &TrackerConfig {
        &self.config
    }

    /// Tracks alive (tentative, confirmed or lost).
    pub fn len(&self) -> usize {
        self.tracks.len()
    }

    pub fn is_empty(&self) -> bool {
        self.tracks.is_empty()
    }

    /// Removes every track (ids go on), each reported as removed in `events` (appended).
    pub fn clear(&mut self, events: &mut Vec<TrackEvent>) {
        events.extend(self.tracks.drain(..).map(|t| TrackEvent {
            id: t.id,
            class_id: t.class_id,
            state: TrackState::Removed,
        }));
    }

    /// Takes one frame's detections at `time_ns`: `out[i]` is detection `i`'s track (cleared and
    /// refilled), `events` the tracks that became lost or were removed this frame. A frame
    /// a little older than the last one is taken as simultaneous with it; one older by more
    /// than `max_lost_s` (a replay starting over) removes every track first (ids go on).
    pub fn update(
        &mut self,
        time_ns: u64,
        detections: &[Measurement],
        out: &mut Vec<TrackInfo>,
        events: &mut Vec<TrackEvent>,
    ) {
        self.update_from(0, time_ns, None, detections, out, events);
    }

    /// [`Tracker::update`] with a frame of camera `source` (taken modulo [`MAX_SOURCES`]) of
    /// several feeding this tracker. A track unmatched in this frame is lost only when no
    /// camera's latest frame matched it; one this camera never saw keeps its state (and is
    /// removed only when no camera saw it for `max_lost_s`).
    pub fn update_from(
        &mut self,
        source: u8,
        time_ns: u64,
        view: Option<&View>,
        detections: &[Measurement],
        out: &mut Vec<TrackInfo>,
        events: &mut Vec<TrackEvent>,
    ) {
        self.update_turning(
            source,
            time_ns,
            view,
            detections,
            &mut |_| None,
            out,
            events,
        );
    }

    /// [`Tracker::update_from`], where with `hold_length_axis` a matched detection that is a
    /// quarter off its track's length axis is replaced by `turn(index)` (the same detection
    /// turned a quarter, when it can be) before the track takes it.
    #[allow(clippy::too_many_arguments)]
    pub fn update_turning(
        &mut self,
        source: u8,
        time_ns: u64,
        view: Option<&View>,
        detections: &[Measurement],
        turn: &mut dyn FnMut(usize) -> Option<Measurement>,
        out: &mut Vec<TrackInfo>,
        events: &mut Vec<TrackEvent>,
    ) {
        out.clear();
        out.resize(detections.len(), TrackInfo::default());
        events.clear();
        let source = source % MAX_SOURCES as u8;
        let bit = 1u64 << source;
        self.updates[usize::from(source)] += 1;
        let update = self.updates[usize::from(source)];
        let c = self.config;
        let max_lost_ns = (c.max_lost_s * 1e9) as u64;
        if time_ns.saturating_add(max_lost_ns) < self.last_time_ns {
            for t in self.tracks.drain(..) {
                events.push(TrackEvent {
                    id: t.id,
                    class_id: t.class_id,
                    state: TrackState::Removed,
                });
            }
            self.last_time_ns = time_ns;
        }
        self.last_time_ns = self.last_time_ns.max(time_ns);
        let mc = c.motion();
        for t in &mut self.tracks {
            let dt = time_ns.saturating_sub(t.last_ns) as f64 * 1e-9;
            if dt > 0.0 {
                t.motion.predict(dt, &mc);
                t.last_ns = time_ns;
            }
        }
        let mut assigned: Vec<Option<usize>> = vec![None; detections.len()];
        self.matched.clear();
        self.matched.resize(self.tracks.len(), false);
        // Per class: tracks x (detections + one "unmatched" column per track).
        let mut classes: Vec<u32> = detections.iter().map(|d| d.class_id).collect();
        classes.sort_unstable();
        classes.dedup();
        // Stage 0 matches within `gate_m` (a small object's diagonal, `size_gate_diag`); stage 1
        // (with `reacquire_diag`) matches what stage 0 left over, within a gate as large as a
        // large object's own footprint allows.
        let stages = if c.reacquire_diag > 0.0 { 2 } else { 1 };
        for stage in 0..stages {
            for &class in &classes {
                self.assign_class(
                    class,
                    stage,
                    (source, update, view),
                    detections,
                    &mut assigned,
                );
            }
        }
        // Updates, then births.
        for (j, own) in detections.iter().enumerate() {
            // The detection turned to its track's length axis, when it holds one.
            let turned = match assigned[j] {
                Some(ti)
                    if c.hold_length_axis
                        && self.tracks[ti].axis.wants_turn(own.yaw_rad, own.axis) =>
                {
                    turn(j).filter(|m| m.class_id == own.class_id)
                }
                _ => None,
            };
            let det = turned.as_ref().unwrap_or(own);
            let z = det.center_m;
            let range = dist(det.center_m, det.camera_m);
            let sigma = c.meas_noise_base_m
                + c.meas_noise_per_m * if range.is_finite() { range } else { 0.0 };
            let r = sigma * sigma;
            let (c2, s2) = ((2.0 * det.yaw_rad).cos(), (2.0 * det.yaw_rad).sin());
            let ti = match assigned[j] {
                Some(ti) => {
                    let t = &mut self.tracks[ti];
                    // The innovation's Mahalanobis distance (3 axes).
                    let rho = t.motion.mahalanobis(&z, r);
                    let r_eff = if rho.is_finite() && rho > c.huber_k {
                        r * rho / c.huber_k
                    } else {
                        r
                    };
                    // A centre that is not finite (its box matched by the 2D overlap) keeps
                    // the track alive but moves nothing: the filter would hold NaN from then on.
                    // A NaN distance (never from finite input) updates like a small one.
                    let finite = z.iter().all(|v| v.is_finite());
                    if finite && (rho.is_nan() || rho <= c.reject_k) {
                        t.motion.update(&z, r_eff);
                        t.far_rejects = 0;
                    } else if finite
                        && weighted_dist(t.center(), z, c.vertical_weight)
                            > RESTART_DIAG * t.footprint_diag()
                    {
                        t.far_rejects = t.far_rejects.saturating_add(1);
                        if c.restart_after > 0 && t.far_rejects >= c.restart_after {
                            tracing::trace!(
                                track = t.id,
                                "motion filter restarted at its detections"
                            );
                            t.motion = Kinematics::new(z, r, &mc);
                            t.far_rejects = 0;
                        }
                    } else {
                        t.far_rejects = 0;
                    }
                    if det.box_px.is_some() {
                        t.box_px = det.box_px;
                        t.box_source = source;
                        t.box_update = update;
                        t.box_anchor = None;
                    }
                    t.seen_now |= bit;
                    t.seen_ever |= bit;
                    let w = c.smoothing;
                    if c2.is_finite() && s2.is_finite() {
                        t.yaw2 = [
                            (1.0 - w) * t.yaw2[0] + w * c2,
                            (1.0 - w) * t.yaw2[1] + w * s2,
                        ];
                    }
                    for (s, z) in t.size_m.iter_mut().zip(det.size_m) {
                        if z.is_finite() {
                            *s = (1.0 - w) * *s + w * z;
                        }
                    }
                    t.hits += 1;
                    t.age_frames += 1;
                    t.last_seen_ns = time_ns;
                    if t.state == TrackState::Lost || t.hits >= c.confirm_hits {
                        t.state = TrackState::Confirmed;
                    }
                    ti
                }
                None => {
                    if !det.center_m.iter().all(|v| v.is_finite()) {
                        continue;
                    }
                    let id = self.next_id;
                    self.next_id = self.next_id.saturating_add(1);
                    self.tracks.push(Track {
                        id,
                        class_id: det.class_id,
                        state: if c.confirm_hits <= 1 {
                            TrackState::Confirmed
                        } else {
                            TrackState::Tentative
                        },
                        motion: Kinematics::new(z, r, &mc),
                        yaw2: [c2, s2],
                        size_m: det.size_m,
                        hits: 1,
                        age_frames: 1,
                        last_seen_ns: time_ns,
                        last_ns: time_ns,
                        box_px: det.box_px,
                        box_source: source,
                        box_update: update,
                        box_anchor: None,
                        seen_now: bit,
                        seen_ever: bit,
                        fit: VelocityFit::default(),
                        centre_fit: VelocityFit::default(),
                        fit_velocity: None,
                        far_rejects: 0,
                        class_motion: det.motion,
                        axis: AxisVote::default(),
                    });
                    self.matched.push(true);
                    self.tracks.len() - 1
                }
            };
            let t = &mut self.tracks[ti];
            t.class_motion = det.motion;
            if c.hold_length_axis {
                t.axis.push(own.yaw_rad, det.yaw_rad, own.axis, c.smoothing);
            }
            if c.velocity_fit {
                let t_s = time_ns as f64 * 1e-9;
                if det.cut_by_image {
                    t.fit.clear();
                    t.centre_fit.clear();
                } else {
                    t.fit
                        .push(t_s, det.surface_m, (det.points, det.surface), source);
                    t.centre_fit.push_centre(t_s, det.center_m, source);
                }
                let (p_moving, yaw) = (t.motion.p_moving(), t.yaw_rad());
                let surface = t.fit.fitted(range);
                let centre = t.centre_fit.fitted_from(range, centre_fit_least(surface));
                t.fit_velocity = published_fit(surface, centre)
                    .map(|f| f.velocity)
                    .filter(|v| publishes_fit(det.motion, p_moving, v, yaw));
            }
            if let (Some(v), true) = (view, t.box_px.is_some() && t.box_update == update) {
                t.box_anchor = v.anchor(t.center());
            }
            out[j] = t.info();
        }
        // Tracks without a detection: lost (no camera sees them now), or removed.
        for (t, &m) in self.tracks.iter_mut().zip(&self.matched) {
            if m {
                continue;
            }
            let stale = time_ns.saturating_sub(t.last_seen_ns) > max_lost_ns;
            if t.seen_ever & bit == 0 && !stale {
                // Another camera's track, out of this one's sight.
                continue;
            }
            if t.seen_ever & bit != 0 {
                t.age_frames += 1;
            }
            t.seen_now &= !bit;
            let state = match t.state {
                _ if stale => TrackState::Removed,
                _ if t.seen_now != 0 => t.state,
                TrackState::Tentative if !c.keep_tentative => TrackState::Removed,
                TrackState::Tentative => TrackState::Tentative,
                _ => TrackState::Lost,
            };
            if state != t.state {
                events.push(TrackEvent {
                    id: t.id,
                    class_id: t.class_id,
                    state,
                });
            }
            t.state = state;
        }
        self.tracks.retain(|t| t.state != TrackState::Removed);
    }
}

#[cfg(test)]
mod tests;

/// Where a frame's detections are tracked: the tracking frame from the camera's optical frame,
/// whether that frame is the map (else the robot's base), and which of the tracker's cameras
/// the frame is from (0 when it has one; [`Tracker::update_from`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackingFrame {
    pub from_camera: Rigid,
    pub in_map: bool,
    pub source: u8,
    /// The camera's intrinsics, for the 2D-box cue's [`View`] (without them the cue compares
    /// boxes where they were).
    pub intrinsics: Option<Intrinsics>,
    /// The image's `[width, height]`, pixels, when known: a track's box moved with the view is
    /// clipped to it, as the detections' boxes are ([`View::image_px`]).
    pub image_px: Option<[usize; 2]>,
}

/// Detection `d` with pose `pose` as the tracker takes it in the tracking frame `t` (from the
/// camera), in an image of `image_px` (`[width, height]`; `None`: not known, never cut by it).
fn measurement(
    t: &Rigid,
    d: &Detection3D,
    pose: &Pose3D,
    (axis, motion): (LengthAxis, ClassMotion),
    image_px: Option<[usize; 2]>,
) -> Measurement {
    let ax = t.rotate(pose.length_axis());
    let b = &d.bbox;
    // A surface point on the silhouette away from a left or right border moves with the
    // object ([`SurfacePoint`]); a median does not. A box cut above or below slides its
    // surface point up or down as more of the object comes into view: a vehicle's published
    // velocity has no vertical part ([`ClassMotion::Drives`]), so only another class's is cut.
    let sideways_ok = pose.surface != SurfacePoint::Median;
    let slides_up = motion != ClassMotion::Drives;
    let cut_by_image = image_px.is_some_and(|[w, h]| {
        let [left, top, right, bottom] = borders_reached(b, w, h);
        (slides_up && (top || bottom)) || (!sideways_ok && (left || right))
    });
    Measurement {
        class_id: d.class_id,
        center_m: t.apply(pose.center_m),
        camera_m: t.t_m,
        yaw_rad: ax[1].atan2(ax[0]),
        size_m: pose.size_m,
        box_px: Some(d.bbox.edges()),
        axis,
        surface_m: t.apply(pose.surface_m),
        surface: pose.surface,
        points: pose.points,
        cut_by_image,
        motion,
    }
}

/// A camera's tracker fed by its processed frames: detections (in the camera frame) become
/// measurements in the tracking frame ([`TrackingFrame`]: the map when the robot's pose or the
/// recording's extrinsics are known, else the robot's base; up is its +Z), and each detection
/// gets its track, its velocity in the tracking frame.
#[derive(Debug, Clone)]
pub struct FrameTracker {
    tracker: Tracker,
    measurements: Vec<Measurement>,
    infos: Vec<TrackInfo>,
    /// The tracks that became lost or were removed in the last frame.
    pub events: Vec<TrackEvent>,
    /// Whether the last frame was tracked in the map; tracks do not carry over between the
    /// map and the base.
    last_in_map: Option<bool>,
    cleared: Vec<TrackEvent>,
    /// The detections of the last frame turned to their track's length axis, with their new
    /// pose.
    turned: Vec<(usize, Pose3D)>,
}

impl FrameTracker {
    pub fn new(config: TrackerConfig) -> Self {
        Self {
            tracker: Tracker::new(config),
            measurements: Vec::new(),
            infos: Vec::new(),
            events: Vec::new(),
            last_in_map: None,
            cleared: Vec::new(),
            turned: Vec::new(),
        }
    }

    /// Tracks `out`'s camera-frame detections, taken at `time_ns`, in `frame`, setting each
    /// one's `track` (its velocity along the tracking frame's axes).
    pub fn track(&mut self, time_ns: u64, frame: &TrackingFrame, out: &mut DetectionFrame) {
        self.track_detections(time_ns, frame, &mut out.detections);
    }

    /// [`FrameTracker::track`] with the detections' length axis evidence
    /// ([`FrameTracker::track_detections_with`]).
    pub fn track_with(
        &mut self,
        time_ns: u64,
        frame: &TrackingFrame,
        out: &mut DetectionFrame,
        axes: &mut dyn LengthAxes,
    ) {
        self.track_detections_with(time_ns, frame, &mut out.detections, axes);
    }

    /// The detections of the last frame that were turned to their track's length axis: their
    /// index and the pose they now have.
    pub fn turned(&self) -> &[(usize, Pose3D)] {
        &self.turned
    }

    /// Like [`FrameTracker::track`], on a slice of camera-frame detections.
    /// When the tracking frame changes between the map and the base (a pose came or went
    /// stale), every track is removed first (ids go on): positions in one are not in the other.
    pub fn track_detections(
        &mut self,
        time_ns: u64,
        frame: &TrackingFrame,
        detections: &mut [Detection3D],
    ) {
        self.track_detections_with(time_ns, frame, detections, &mut NoAxes);
    }

    /// [`FrameTracker::track_detections`] with each detection's length axis evidence from
    /// `axes`: with [`TrackerConfig::hold_length_axis`], a detection turned to its track's
    /// length axis gets the turned pose ([`LengthAxes::turn`]).
    pub fn track_detections_with(
        &mut self,
        time_ns: u64,
        frame: &TrackingFrame,
        detections: &mut [Detection3D],
        axes: &mut dyn LengthAxes,
    ) {
        self.cleared.clear();
        if self.last_in_map.is_some_and(|m| m != frame.in_map) {
            self.tracker.clear(&mut self.cleared);
        }
        self.last_in_map = Some(frame.in_map);
        let t = &frame.from_camera;
        self.measurements.clear();
        for (i, d) in detections.iter().enumerate() {
            self.measurements.push(measurement(
                t,
                d,
                &d.pose,
                (axes.axis(i), axes.motion(i)),
                frame.image_px,
            ));
        }
        let view = frame
            .intrinsics
            .filter(Intrinsics::is_valid)
            .map(|intrinsics| View {
                camera_from_tracking: t.inverse(),
                intrinsics,
                image_px: frame.image_px.map(|[w, h]| [w as f64, h as f64]),
            });
        self.turned.clear();
        let turned = &mut self.turned;
        let dets: &[Detection3D] = detections;
        self.tracker.update_turning(
            frame.source,
            time_ns,
            view.as_ref(),
            &self.measurements,
            &mut |j| {
                let d = dets.get(j)?;
                let pose = axes.turn(j)?;
                turned.push((j, pose));
                Some(measurement(
                    t,
                    d,
                    &pose,
                    (axes.axis(j), axes.motion(j)),
                    frame.image_px,
                ))
            },
            &mut self.infos,
            &mut self.events,
        );
        for &(j, pose) in &self.turned {
            if let Some(d) = detections.get_mut(j) {
                d.pose = pose;
            }
        }
        self.events.append(&mut self.cleared);
        for (d, info) in detections.iter_mut().zip(&self.infos) {
            d.track = (info.id != 0).then_some(DetectionTrack {
                id: info.id,
                confirmed: info.confirmed,
                velocity_mps: info.velocity_mps,
                age_frames: info.age_frames,
                in_world: frame.in_map,
            });
        }
    }
}
