//! A robot's transform tree as ROS 2 `/tf` gives it, and the robot's pose from it: each frame's
//! latest transform in its parent ([`TfTree::insert`], checked, bounded at [`MAX_TF_FRAMES`]
//! frames), and the chain from the base up to the map composed ([`TfTree::lookup`]: `map ->
//! odom -> base_link` as localisation and odometry publish it).
//!
//! The chain is taken as of the base's own transform (the odometry, the one that moves fast):
//! the others on it at their latest value, each at most [`TF_EDGE_MAX_AGE_NS`] older than it
//! (a localisation's `map -> odom` correction changes slowly and is often stamped ahead). This is
//! tf2's lookup at the base's stamp with the slow transforms held, not interpolated.
//!
//! Pure: no I/O, no threads.

use std::collections::HashMap;

use super::{PoseError, RobotPose};
use crate::geometry::Rigid;

/// Frames a [`TfTree`] holds; a transform of one more is refused.
pub const MAX_TF_FRAMES: usize = 1024;

/// Transforms on one chain, at most (a longer walk is a cycle or a mistake).
pub const MAX_TF_DEPTH: usize = 32;

/// Longest frame id, bytes.
pub const MAX_FRAME_ID_LEN: usize = 256;

/// A transform on the chain may be this much older than the base's own, nanoseconds (2 s).
pub const TF_EDGE_MAX_AGE_NS: u64 = 2_000_000_000;

/// Why a transform was refused or no pose could be made; each names the frame.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TfError {
    #[error("frame id {0:?}: must be 1 to {MAX_FRAME_ID_LEN} bytes without control characters")]
    FrameId(String),
    #[error("{0:?} -> itself: a frame cannot be its own parent")]
    SelfParent(String),
    #[error("{child:?} in {parent:?}: {error}")]
    Transform {
        parent: String,
        child: String,
        error: PoseError,
    },
    #[error("{child:?}: the tree already holds {MAX_TF_FRAMES} frames")]
    Full { child: String },
    #[error("no transform from {target:?} to {from:?}: the chain up from it ends at {ends_at:?}")]
    NoChain {
        target: String,
        from: String,
        ends_at: String,
    },
    #[error("{target:?} to {from:?}: longer than {MAX_TF_DEPTH} transforms (a cycle?)")]
    TooDeep { target: String, from: String },
    #[error(
        "{child:?} in {parent:?} is {age_s:.2} s older than {from:?}'s own transform \
         (at most {} s)", TF_EDGE_MAX_AGE_NS as f64 * 1e-9
    )]
    Stale {
        parent: String,
        child: String,
        from: String,
        age_s: f64,
    },
}

#[derive(Debug, Clone)]
struct Edge {
    parent: String,
    stamp_ns: u64,
    parent_from_child: Rigid,
}

/// Each frame's latest transform in its parent.
#[derive(Debug, Clone, Default)]
pub struct TfTree {
    /// By child frame id.
    edges: HashMap<String, Edge>,
}

fn check_id(id: &str) -> Result<(), TfError> {
    if id.is_empty() || id.len() > MAX_FRAME_ID_LEN || id.chars().any(char::is_control) {
        return Err(TfError::FrameId(
            id.chars().take(MAX_FRAME_ID_LEN).collect(),
        ));
    }
    Ok(())
}

impl TfTree {
    pub fn new() -> Self {
        Self::default()
    }

    /// Frames held.
    pub fn len(&self) -> usize {
        self.edges.len()
    }

    pub fn is_empty(&self) -> bool {
        self.edges.is_empty()
    }

    /// Keeps `child`'s transform in `parent` (translation, metres; rotation `[x, y, z, w]`) at
    /// `stamp_ns`, checked as a [`RobotPose`] is. True if kept; false if `child` already has a
    /// newer one (the older is dropped). A frame may change its parent.
    pub fn insert(
        &mut self,
        parent: &str,
        child: &str,
        stamp_ns: u64,
        translation_m: [f64; 3],
        rotation: [f64; 4],
    ) -> Result<bool, TfError> {
        check_id(parent)?;
        check_id(child)?;
        if parent == child {
            return Err(TfError::SelfParent(child.to_string()));
        }
        let checked = RobotPose::new(stamp_ns, translation_m, rotation).map_err(|error| {
            TfError::Transform {
                parent: parent.to_string(),
                child: child.to_string(),
                error,
            }
        })?;
        let parent_from_child = checked.map_from_base();
        let full = self.edges.len() >= MAX_TF_FRAMES;
        match self.edges.get_mut(child) {
            Some(e) if e.stamp_ns > stamp_ns => Ok(false),
            Some(e) => {
                if e.parent != parent {
                    e.parent = parent.to_string();
                }
                e.stamp_ns = stamp_ns;
                e.parent_from_child = parent_from_child;
                Ok(true)
            }
            None if full => Err(TfError::Full {
                child: child.to_string(),
            }),
            None => {
                self.edges.insert(
                    child.to_string(),
                    Edge {
                        parent: parent.to_string(),
                        stamp_ns,
                        parent_from_child,
                    },
                );
                Ok(true)
            }
        }
    }

    /// `source` in `target` (`target_from_source`) through the chain of parents, and the stamp
    /// of `source`'s own transform, which every other on the chain may precede by at most
    /// [`TF_EDGE_MAX_AGE_NS`].
    pub fn lookup(&self, target: &str, source: &str) -> Result<(Rigid, u64), TfError> {
        let mut acc = Rigid::IDENTITY;
        let mut cur = source;
        let mut stamp = None;
        for _ in 0..MAX_TF_DEPTH {
            if cur == target {
                return Ok((acc, stamp.unwrap_or(0)));
            }
            let Some(e) = self.edges.get(cur) else {
                return Err(TfError::NoChain {
                    target: target.to_string(),
                    from: source.to_string(),
                    ends_at: cur.to_string(),
                });
            };
            let own = *stamp.get_or_insert(e.stamp_ns);
            if own.saturating_sub(e.stamp_ns) > TF_EDGE_MAX_AGE_NS {
                return Err(TfError::Stale {
                    parent: e.parent.clone(),
                    child: cur.to_string(),
                    from: source.to_string(),
                    age_s: (own - e.stamp_ns) as f64 * 1e-9,
                });
            }
            acc = e.parent_from_child.compose(&acc);
            cur = &e.parent;
        }
        if cur == target {
            return Ok((acc, stamp.unwrap_or(0)));
        }
        Err(TfError::TooDeep {
            target: target.to_string(),
            from: source.to_string(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const Q0: [f64; 4] = [0.0, 0.0, 0.0, 1.0];
    const S: u64 = 1_765_000_000_000_000_000;

    fn yaw(rad: f64) -> [f64; 4] {
        [0.0, 0.0, (rad / 2.0).sin(), (rad / 2.0).cos()]
    }

    fn close(a: [f64; 3], b: [f64; 3]) -> bool {
        a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-9)
    }

    #[test]
    fn map_odom_base_composes_as_tf2_does() {
        let mut t = TfTree::new();
        // The base 2 m along odom's X; odom at (10, 3) in the map, turned 90 degrees left.
        assert!(t
            .insert(
                "map",
                "odom",
                S,
                [10.0, 3.0, 0.0],
                yaw(std::f64::consts::FRAC_PI_2)
            )
            .unwrap());
        assert!(t
            .insert("odom", "base_link", S + 5, [2.0, 0.0, 0.0], Q0)
            .unwrap());
        // A sensor frame below the base is no part of the chain.
        t.insert("base_link", "laser", S, [0.3, 0.0, 0.2], Q0)
            .unwrap();
        let (m, stamp) = t.lookup("map", "base_link").unwrap();
        assert_eq!(stamp, S + 5);
        assert!(close(m.t_m, [10.0, 5.0, 0.0]), "{:?}", m.t_m);
        assert!(close(m.rotate([1.0, 0.0, 0.0]), [0.0, 1.0, 0.0]));
        // The laser in the map: through the base.
        let (l, _) = t.lookup("map", "laser").unwrap();
        assert!(close(l.t_m, [10.0, 5.3, 0.2]), "{:?}", l.t_m);
        // A frame in itself is the identity.
        assert_eq!(t.lookup("map", "map").unwrap().0, Rigid::IDENTITY);
    }

    #[test]
    fn an_older_transform_is_dropped_and_a_newer_one_replaces_it() {
        let mut t = TfTree::new();
        t.insert("odom", "base_link", S + 10, [1.0, 0.0, 0.0], Q0)
            .unwrap();
        assert!(!t
            .insert("odom", "base_link", S, [5.0, 0.0, 0.0], Q0)
            .unwrap());
        assert!(t
            .insert("odom", "base_link", S + 20, [2.0, 0.0, 0.0], Q0)
            .unwrap());
        let (m, stamp) = t.lookup("odom", "base_link").unwrap();
        assert_eq!((m.t_m[0], stamp), (2.0, S + 20));
        assert_eq!(t.len(), 1);
    }

    #[test]
    fn a_missing_stale_cyclic_or_bad_transform_is_an_error_naming_the_frame() {
        let mut t = TfTree::new();
        t.insert("odom", "base_link", S, [1.0, 0.0, 0.0], Q0)
            .unwrap();
        let e = t.lookup("map", "base_link").unwrap_err();
        assert!(
            matches!(&e, TfError::NoChain { ends_at, .. } if ends_at == "odom"),
            "{e}"
        );
        // map -> odom 3 s older than the odometry: stale.
        t.insert("map", "odom", S - 3_000_000_000, [0.0; 3], Q0)
            .unwrap();
        let e = t.lookup("map", "base_link").unwrap_err();
        assert!(
            e.to_string()
                .contains("\"odom\" in \"map\" is 3.00 s older"),
            "{e}"
        );
        // Stamped ahead (a localisation's transform tolerance) is fine.
        t.insert("map", "odom", S + 500_000_000, [0.0; 3], Q0)
            .unwrap();
        assert_eq!(t.lookup("map", "base_link").unwrap().1, S);
        // A cycle ends at the depth limit.
        let mut c = TfTree::new();
        c.insert("a", "b", S, [0.0; 3], Q0).unwrap();
        c.insert("b", "a", S, [0.0; 3], Q0).unwrap();
        assert!(matches!(c.lookup("map", "a"), Err(TfError::TooDeep { .. })));
        for (parent, child, q, what) in [
            ("", "x", Q0, "frame id"),
            ("x", "x", Q0, "its own parent"),
            ("x", "y", [0.0, 0.0, 0.0, 2.0], "unit quaternion"),
            ("x", "y", [f64::NAN, 0.0, 0.0, 1.0], "finite"),
            ("x\n", "y", Q0, "frame id"),
        ] {
            let e = t.insert(parent, child, S, [0.0; 3], q).unwrap_err();
            assert!(e.to_string().contains(what), "{e}");
        }
        let long = "f".repeat(MAX_FRAME_ID_LEN + 1);
        assert!(t.insert("map", &long, S, [0.0; 3], Q0).is_err());
        let e = t.insert("map", "y", 0, [0.0; 3], Q0).unwrap_err();
        assert!(e.to_string().contains("stamp"), "{e}");
    }

    #[test]
    fn the_tree_is_bounded() {
        let mut t = TfTree::new();
        for i in 0..MAX_TF_FRAMES {
            t.insert("map", &format!("f{i}"), S, [0.0; 3], Q0).unwrap();
        }
        let e = t.insert("map", "one_more", S, [0.0; 3], Q0).unwrap_err();
        assert!(matches!(e, TfError::Full { .. }), "{e}");
        // Known frames still update.
        assert!(t.insert("map", "f0", S + 1, [1.0, 0.0, 0.0], Q0).unwrap());
        assert_eq!(t.len(), MAX_TF_FRAMES);
    }
}
