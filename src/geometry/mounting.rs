//! The camera's mounting on the robot: where the camera sits in the robot's base frame and how
//! it is turned, as users write it (`translation_m`, `rpy_deg`), and the transforms and floor
//! plane it implies.
//!
//! Frames (ROS conventions):
//! - base: REP-103, X forward, Y left, Z up, origin on the floor under the robot;
//! - camera body: X forward (along the optical axis), Y left, Z up, like ROS's `camera_link`;
//!   `rpy_deg` turns it relative to the base (fixed axes X, Y, Z: roll, then pitch, then yaw;
//!   positive pitch looks down);
//! - optical: X right, Y down, Z forward, the frame every camera-frame point and pose of this
//!   crate is in; a fixed rotation from the body ([`BODY_FROM_OPTICAL`]).
//!
//! The mounting is the one source of the floor's height and tilt for floor mode `mounting`
//! ([`Mounting::floor`]: the base's `Z = 0` seen from the camera). Pure.

use serde::{Deserialize, Serialize};

use super::floor::{FloorError, FloorPlane};
use super::Rigid;
use crate::num::Shown;

/// The camera body from the optical frame: optical Z (forward) is body X, optical X (right)
/// is body -Y, optical Y (down) is body -Z.
pub const BODY_FROM_OPTICAL: Rigid = Rigid {
    r: [0.0, 0.0, 1.0, -1.0, 0.0, 0.0, 0.0, -1.0, 0.0],
    t_m: [0.0; 3],
};

/// Largest |x| and |y| of the camera in the base frame, and its largest height, metres.
pub const MAX_OFFSET_M: f64 = 100.0;

/// A camera's mounting: the camera body's pose in the robot's base frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mounting {
    /// The camera's position `[x, y, z]` in the base frame, metres: `z` is its height above the
    /// floor, in (0, 100]; `x` and `y` within +-100. Default `[0, 0, 1]`.
    #[serde(
        default = "default_translation",
        deserialize_with = "crate::num::exact_array"
    )]
    pub translation_m: [f64; 3],
    /// The camera body's `[roll, pitch, yaw]` relative to the base, degrees (fixed axes X, Y,
    /// Z; pitch positive = looking down): roll and yaw in [-180, 180], pitch in (-90, 90).
    /// Default level, looking forward: `[0, 0, 0]`.
    #[serde(default, deserialize_with = "crate::num::exact_array")]
    pub rpy_deg: [f64; 3],
}

fn default_translation() -> [f64; 3] {
    [0.0, 0.0, 1.0]
}

impl Default for Mounting {
    fn default() -> Self {
        Self {
            translation_m: default_translation(),
            rpy_deg: [0.0; 3],
        }
    }
}

impl Mounting {
    /// A camera `height_m` above the floor at the base's origin, level but pitched down by
    /// `pitch_deg` (the old `floor.height_m` / `floor.pitch_deg`).
    pub fn height_pitch(height_m: f64, pitch_deg: f64) -> Self {
        Self {
            translation_m: [0.0, 0.0, height_m],
            rpy_deg: [0.0, pitch_deg, 0.0],
        }
    }

    /// Checks every value: `Err((field, reason))`, the field under the mounting
    /// (`translation_m`, `rpy_deg`).
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        let [x, y, z] = self.translation_m;
        let shown = |v: [f64; 3]| format!("[{}, {}, {}]", Shown(v[0]), Shown(v[1]), Shown(v[2]));
        let m = MAX_OFFSET_M;
        if !(x.is_finite() && y.is_finite() && x.abs() <= m && y.abs() <= m) {
            return Err((
                "translation_m",
                format!(
                    "x and y must be finite and within +-{m} metres, got {}",
                    shown(self.translation_m)
                ),
            ));
        }
        if !(z.is_finite() && z > 0.0 && z <= m) {
            return Err((
                "translation_m",
                format!(
                    "z (the camera's height above the floor) must be in (0, {m}] metres, got {}",
                    shown(self.translation_m)
                ),
            ));
        }
        let [roll, pitch, yaw] = self.rpy_deg;
        let half_turn = |v: f64| v.is_finite() && v.abs() <= 180.0;
        if !(half_turn(roll) && half_turn(yaw)) {
            return Err((
                "rpy_deg",
                format!(
                    "roll and yaw must be in [-180, 180] degrees, got {}",
                    shown(self.rpy_deg)
                ),
            ));
        }
        if !(pitch.is_finite() && pitch.abs() < 90.0) {
            return Err((
                "rpy_deg",
                format!(
                    "pitch must be in (-90, 90) degrees, got {}",
                    shown(self.rpy_deg)
                ),
            ));
        }
        Ok(())
    }

    /// The camera body in the base frame.
    pub fn base_from_body(&self) -> Rigid {
        Rigid::from_rpy(self.rpy_deg.map(f64::to_radians), self.translation_m)
    }

    /// The camera's optical frame in the base frame (`p_base = T p_optical`).
    pub fn base_from_optical(&self) -> Rigid {
        self.base_from_body().compose(&BODY_FROM_OPTICAL)
    }

    /// The floor (the base's `Z = 0`, normal up) in the optical frame: the normal is the base's
    /// +Z in optical coordinates and the offset the camera's height.
    pub fn floor(&self) -> Result<FloorPlane, FloorError> {
        let t = self.base_from_optical();
        FloorPlane::new(t.unrotate([0.0, 0.0, 1.0]), t.t_m[2])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close3(a: [f64; 3], b: [f64; 3]) -> bool {
        a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12)
    }

    #[test]
    fn a_level_camera_looks_along_the_bases_x() {
        let t = Mounting::default().base_from_optical();
        // The optical axis is the base's forward, optical right its -Y, optical down its -Z.
        assert!(close3(t.rotate([0.0, 0.0, 1.0]), [1.0, 0.0, 0.0]));
        assert!(close3(t.rotate([1.0, 0.0, 0.0]), [0.0, -1.0, 0.0]));
        assert!(close3(t.rotate([0.0, 1.0, 0.0]), [0.0, 0.0, -1.0]));
        // A point 2 m ahead of a camera 1 m up is 2 m ahead of the base, 1 m up.
        assert!(close3(t.apply([0.0, 0.0, 2.0]), [2.0, 0.0, 1.0]));
    }

    #[test]
    fn pitch_yaw_and_roll_turn_the_camera_as_rep_103_says() {
        let s = std::f64::consts::FRAC_1_SQRT_2;
        // Pitched down 45 degrees: the optical axis points forward and down.
        let t = Mounting::height_pitch(1.0, 45.0).base_from_optical();
        assert!(close3(t.rotate([0.0, 0.0, 1.0]), [s, 0.0, -s]));
        // Yawed 90 degrees: looking along the base's +Y (left).
        let mut m = Mounting {
            rpy_deg: [0.0, 0.0, 90.0],
            ..Default::default()
        };
        assert!(close3(
            m.base_from_optical().rotate([0.0, 0.0, 1.0]),
            [0.0, 1.0, 0.0]
        ));
        // Rolled 90 degrees: optical down (the body's -Z) turns to the body's +Y (left).
        m.rpy_deg = [90.0, 0.0, 0.0];
        assert!(close3(
            m.base_from_optical().rotate([0.0, 1.0, 0.0]),
            [0.0, 1.0, 0.0]
        ));
    }

    /// The floor of a mounting is the old height + pitch plane for a camera without roll.
    #[test]
    fn the_floor_is_the_height_and_pitch_plane() {
        for (h, pitch) in [(1.0, 0.0), (0.8, 15.0), (2.5, 40.0), (1.2, -10.0)] {
            let mut m = Mounting::height_pitch(h, pitch);
            let old = FloorPlane::from_height_pitch(h, f64::to_radians(pitch)).unwrap();
            // Neither the camera's x, y nor its yaw move the floor.
            m.translation_m[0] = 0.7;
            m.translation_m[1] = -0.3;
            m.rpy_deg[2] = 33.0;
            let new = m.floor().unwrap();
            assert!(close3(new.normal, old.normal), "{new:?} {old:?}");
            assert!((new.offset_m - old.offset_m).abs() < 1e-12);
        }
        // Roll tilts it sideways: rolled 10 degrees right-down, the floor's normal leans in X.
        let m = Mounting {
            rpy_deg: [10.0, 0.0, 0.0],
            ..Default::default()
        };
        let f = m.floor().unwrap();
        let r = f64::to_radians(10.0);
        assert!(close3(f.normal, [-r.sin(), -r.cos(), 0.0]), "{f:?}");
        // A point on the floor 3 m ahead is on the plane, whatever the mounting.
        let mut m = Mounting::height_pitch(1.4, 20.0);
        m.rpy_deg[0] = -7.0;
        let t = m.base_from_optical();
        let on_floor = t.inverse().apply([3.0, 0.5, 0.0]);
        assert!(m.floor().unwrap().signed_distance_m(on_floor).abs() < 1e-12);
    }

    #[test]
    fn out_of_range_values_are_refused_naming_the_field() {
        assert_eq!(Mounting::default().validate(), Ok(()));
        for (m, field) in [
            (Mounting::height_pitch(0.0, 0.0), "translation_m"),
            (Mounting::height_pitch(f64::NAN, 0.0), "translation_m"),
            (Mounting::height_pitch(1.0, 90.0), "rpy_deg"),
            (Mounting::height_pitch(1.0, f64::INFINITY), "rpy_deg"),
            (
                Mounting {
                    translation_m: [101.0, 0.0, 1.0],
                    ..Default::default()
                },
                "translation_m",
            ),
            (
                Mounting {
                    rpy_deg: [0.0, 0.0, 181.0],
                    ..Default::default()
                },
                "rpy_deg",
            ),
        ] {
            let (f, reason) = m.validate().unwrap_err();
            assert_eq!(f, field, "{m:?}: {reason}");
        }
    }
}
