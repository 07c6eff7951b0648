//! A track's length axis held across frames ([`super::TrackerConfig::hold_length_axis`]).
//!
//! The amodal pose finds a box's orientation modulo a quarter turn from its visible faces, and
//! then which of the two horizontal axes is the object's length: from the extents it sees
//! against the class's size prior. Where the prior rules one of them out (an extent longer
//! than the class's widest), the choice is settled; where it allows either (a lone 0.8 m face
//! is a EUR pallet's width or a half pallet's length), it is a guess, and one frame guesses
//! differently from the next. A track sees its object from many places: [`AxisVote`] keeps
//! the track's length axis (in the tracking frame) and how well its frames agree on it, and
//! says when a frame's box should be turned a quarter to it:
//! - a settled frame sets the axis, and the track holds it;
//! - an open frame (the prior allows either axis) votes for its own choice, and the track's
//!   axis is the one most of its open frames chose (a lead of at least one frame);
//! - an open frame a quarter off an axis the track holds is turned to it, when its box can be
//!   turned ([`LengthAxis::Open`]'s `turnable`); it votes with its own choice all the same, so
//!   that the turns do not feed themselves;
//! - the axis follows the frames' orientation (modulo a quarter turn), so an object that turns
//!   keeps its length axis.
//!
//! Pure arithmetic; no allocation.

use crate::geometry::oriented::normalize_half_turn;
use crate::geometry::ClassMotion;
use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};

/// What a detection's own frame says of which horizontal axis is its length.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LengthAxis {
    /// Not an amodal box (no length axis chosen), or not known: no vote, no turn.
    #[default]
    Unknown,
    /// The class's size prior rules the other axis out.
    Settled,
    /// The prior allows either axis: the frame's choice is a guess. `turnable`: the box can be
    /// turned a quarter (the perception core still has what it measured).
    Open { turnable: bool },
}

/// A frame's detections' [`LengthAxis`], their boxes turned a quarter, and how their classes
/// move ([`ClassMotion`]): the perception core's side of
/// [`super::FrameTracker::track_detections_with`].
pub trait LengthAxes {
    /// Detection `i`'s length axis evidence.
    fn axis(&self, i: usize) -> LengthAxis;
    /// Detection `i`'s box turned a quarter (its other horizontal axis taken for the length);
    /// `None` when it cannot be.
    fn turn(&mut self, i: usize) -> Option<crate::geometry::Pose3D>;
    /// How detection `i`'s class moves, by its size prior, where its box's yaw is the
    /// length axis (an amodal box); [`ClassMotion::Any`] when not known.
    fn motion(&self, _i: usize) -> ClassMotion {
        ClassMotion::Any
    }
}

/// No length axis evidence: nothing votes, nothing turns.
pub struct NoAxes;

impl LengthAxes for NoAxes {
    fn axis(&self, _: usize) -> LengthAxis {
        LengthAxis::Unknown
    }

    fn turn(&mut self, _: usize) -> Option<crate::geometry::Pose3D> {
        None
    }
}

/// Open frames the held axis must lead the other by before a frame is turned to it.
const LEAD: i32 = 1;
/// A track's open frames counted at most (either way): an object seen long from one side and
/// then from another changes its majority within this many frames.
const MAX_LEAD: i32 = 30;

/// A frame's orientation (modulo a quarter turn) within this of the track's is consistent
/// with it, radians: it votes, and may be turned. A box whose faces were read wrong (a
/// neighbour's read with it) is not.
const CONSISTENT_RAD: f64 = 12.0 * std::f64::consts::PI / 180.0;
/// After this many inconsistent frames in a row the track's axis starts again from the next
/// one (the object turned faster than the axis followed).
const MAX_STRAYS: u32 = 3;

/// A track's length axis and the evidence for it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct AxisVote {
    /// The length axis's yaw about the tracking frame's up, modulo a half turn; NaN before
    /// any vote.
    yaw: f64,
    /// Set by a settled frame.
    settled: bool,
    /// Open frames that chose this axis, less those that chose the other.
    lead: i32,
    /// Inconsistent frames in a row.
    strays: u32,
}

impl Default for AxisVote {
    fn default() -> Self {
        Self {
            yaw: f64::NAN,
            settled: false,
            lead: 0,
            strays: 0,
        }
    }
}

/// `a - b` folded into `(-pi/4, pi/4]`: the orientation difference modulo a quarter turn.
fn quarter_diff(a: f64, b: f64) -> f64 {
    let d = normalize_half_turn(a - b);
    if d > FRAC_PI_4 {
        d - FRAC_PI_2
    } else if d <= -FRAC_PI_4 {
        d + FRAC_PI_2
    } else {
        d
    }
}

impl AxisVote {
    /// Whether a length axis at `yaw` is the other one than the track's (more than 45 degrees
    /// from it, modulo a half turn).
    fn is_other_axis(&self, yaw: f64) -> bool {
        normalize_half_turn(yaw - self.yaw).abs() > FRAC_PI_4
    }

    /// Whether a frame whose length axis is at `yaw` should be turned a quarter: the track
    /// holds an axis (settled, or leading by [`LEAD`]) and `yaw` is more than 45 degrees from
    /// it. Only open frames are turned.
    pub(super) fn wants_turn(&self, yaw: f64, axis: LengthAxis) -> bool {
        let held = self.settled || self.lead >= LEAD;
        matches!(axis, LengthAxis::Open { turnable: true })
            && held
            && yaw.is_finite()
            && quarter_diff(yaw, self.yaw).abs() <= CONSISTENT_RAD
            && self.is_other_axis(yaw)
    }

    /// Takes a frame whose own choice of length axis was at `chosen` (before any turn) with
    /// `axis` evidence, and whose published box (turned or not) is at `published`; `smoothing`
    /// is the weight of a new orientation.
    pub(super) fn push(&mut self, chosen: f64, published: f64, axis: LengthAxis, smoothing: f64) {
        if !(chosen.is_finite() && published.is_finite()) || axis == LengthAxis::Unknown {
            return;
        }
        let consistent = quarter_diff(chosen, self.yaw).abs() <= CONSISTENT_RAD;
        if !consistent && self.yaw.is_finite() {
            self.strays += 1;
            if self.strays < MAX_STRAYS {
                return;
            }
        }
        if !consistent || axis == LengthAxis::Settled {
            *self = Self {
                yaw: normalize_half_turn(chosen),
                settled: axis == LengthAxis::Settled,
                lead: i32::from(axis != LengthAxis::Settled),
                strays: 0,
            };
            return;
        }
        self.strays = 0;
        // The open frame's vote, by its own choice.
        if !self.settled {
            if self.is_other_axis(chosen) {
                self.lead -= 1;
                if self.lead < 0 {
                    // The other axis now leads.
                    self.yaw = normalize_half_turn(self.yaw + FRAC_PI_2);
                    self.lead = -self.lead;
                }
            } else {
                self.lead = (self.lead + 1).min(MAX_LEAD);
            }
        }
        // Follow the orientation (modulo a quarter turn) of what was published.
        let d = quarter_diff(published, self.yaw);
        self.yaw = normalize_half_turn(self.yaw + smoothing * d);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const OPEN: LengthAxis = LengthAxis::Open { turnable: true };
    const DEG: f64 = std::f64::consts::PI / 180.0;

    #[test]
    fn a_settled_frame_is_held_and_open_frames_a_quarter_off_are_turned_to_it() {
        let mut v = AxisVote::default();
        assert!(!v.wants_turn(90.0 * DEG, OPEN), "nothing held yet");
        v.push(10.0 * DEG, 10.0 * DEG, LengthAxis::Settled, 0.3);
        assert!(v.wants_turn(100.0 * DEG, OPEN));
        assert!(v.wants_turn(-80.0 * DEG, OPEN), "modulo a half turn");
        assert!(!v.wants_turn(12.0 * DEG, OPEN));
        assert!(!v.wants_turn(190.0 * DEG, OPEN), "the same axis");
        assert!(
            !v.wants_turn(100.0 * DEG, LengthAxis::Open { turnable: false }),
            "a box that cannot be turned"
        );
        assert!(!v.wants_turn(100.0 * DEG, LengthAxis::Settled));
        // Open frames voting for the other axis do not move a settled one.
        for _ in 0..10 {
            v.push(100.0 * DEG, 10.0 * DEG, OPEN, 0.3);
        }
        assert!(v.wants_turn(100.0 * DEG, OPEN));
        // A settled frame on the other axis: the object turned.
        v.push(100.0 * DEG, 100.0 * DEG, LengthAxis::Settled, 0.3);
        assert!(v.wants_turn(10.0 * DEG, OPEN));
        assert!(!v.wants_turn(100.0 * DEG, OPEN));
    }

    #[test]
    fn open_frames_hold_the_axis_most_of_them_chose() {
        let mut v = AxisVote::default();
        v.push(0.0, 0.0, OPEN, 0.3);
        assert!(v.wants_turn(90.0 * DEG, OPEN), "one frame leads by one");
        v.push(90.0 * DEG, 90.0 * DEG, OPEN, 0.3);
        assert!(
            !v.wants_turn(90.0 * DEG, OPEN) && !v.wants_turn(0.0, OPEN),
            "a tie holds nothing"
        );
        v.push(90.0 * DEG, 90.0 * DEG, OPEN, 0.3);
        assert!(v.wants_turn(0.0, OPEN), "the other axis leads");
        assert!(!v.wants_turn(90.0 * DEG, OPEN));
        // The turned frames' own choices still count: two more for 0 take it back.
        v.push(0.0, 90.0 * DEG, OPEN, 0.3);
        v.push(0.0, 90.0 * DEG, OPEN, 0.3);
        assert!(v.wants_turn(90.0 * DEG, OPEN));
        // Unknown frames change nothing.
        let before = v;
        v.push(90.0 * DEG, 90.0 * DEG, LengthAxis::Unknown, 0.3);
        v.push(f64::NAN, 0.0, OPEN, 0.3);
        assert_eq!(v, before);
    }

    #[test]
    fn the_axis_follows_an_object_that_turns() {
        let mut v = AxisVote::default();
        v.push(0.0, 0.0, LengthAxis::Settled, 0.5);
        // The object turns 5 degrees a frame to 120 degrees, seen in open frames whose
        // orientation follows it; their own choice is the other axis every third frame.
        for k in 1..=24 {
            let yaw = f64::from(k) * 5.0 * DEG;
            let chosen = if k % 3 == 0 { yaw + FRAC_PI_2 } else { yaw };
            let published = if v.wants_turn(chosen, OPEN) {
                chosen + FRAC_PI_2
            } else {
                chosen
            };
            assert!(
                normalize_half_turn(published - yaw).abs() < 1e-9,
                "frame {k}: published {} for {}",
                published / DEG,
                yaw / DEG
            );
            v.push(chosen, published, OPEN, 0.5);
        }
        assert!((normalize_half_turn(v.yaw - 120.0 * DEG)).abs() < 10.0 * DEG);
    }
}
