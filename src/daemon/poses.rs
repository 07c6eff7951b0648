//! A robot's poses as the daemon receives them: decoded (`hdf3d.v1.RobotPose` over Zenoh,
//! ROS 2 `nav_msgs/Odometry`, or ROS 2 `/tf` through the robot's transform tree: [`TfFeed`]),
//! checked, and kept in the robot's bounded [`PoseBuffer`], which
//! its cameras' inference threads read for each frame's capture time. A refused message is
//! counted and logged at most once every [`WARN_EVERY`].

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, Instant};

use super::pipeline::WARN_EVERY;
use crate::pose::tf::TfTree;
use crate::pose::{PoseBuffer, RobotPose};

/// One robot's received poses, shared by its pose subscription and its cameras.
#[derive(Debug)]
pub struct RobotPoses {
    robot: String,
    /// What feeds it, for status: `zenoh <key>` or `odometry <topic>`.
    pub source: String,
    buffer: Mutex<PoseBuffer>,
    pub received: AtomicU64,
    pub refused: AtomicU64,
    warned: Mutex<Option<Instant>>,
}

impl RobotPoses {
    /// An empty buffer for `robot`, poses stale beyond `max_age` of a frame's time.
    pub fn new(robot: &str, source: String, max_age: Duration) -> Self {
        let max_age_ns = u64::try_from(max_age.as_nanos()).unwrap_or(u64::MAX);
        Self {
            robot: robot.to_string(),
            source,
            buffer: Mutex::new(PoseBuffer::new(max_age_ns)),
            received: AtomicU64::new(0),
            refused: AtomicU64::new(0),
            warned: Mutex::new(None),
        }
    }

    fn buffer(&self) -> MutexGuard<'_, PoseBuffer> {
        // The buffer stays usable even if a thread panicked while holding the lock.
        self.buffer.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Keeps a checked pose.
    pub fn push(&self, pose: RobotPose) {
        self.received.fetch_add(1, Ordering::Relaxed);
        if !self.buffer().push(pose) {
            tracing::trace!(robot = %self.robot, stamp_ns = pose.stamp_ns, "pose older than the buffer");
        }
    }

    /// Counts a refused message and logs why (at most once every [`WARN_EVERY`]).
    pub fn refuse(&self, why: String) {
        let n = self.refused.fetch_add(1, Ordering::Relaxed) + 1;
        let now = Instant::now();
        let mut warned = self.warned.lock().unwrap_or_else(|p| p.into_inner());
        if warned.is_none_or(|t| now.duration_since(t) >= WARN_EVERY) {
            *warned = Some(now);
            tracing::warn!(robot = %self.robot, source = %self.source, refused = n, "pose refused: {why}");
        }
    }

    /// A `hdf3d.v1.RobotPose` payload.
    pub fn on_protobuf(&self, payload: &[u8]) {
        match crate::wire::decode_pose(payload) {
            Ok(p) => self.push(p),
            Err(e) => self.refuse(e.to_string()),
        }
    }

    /// A `nav_msgs/Odometry` CDR payload: the stamp and `pose.pose`.
    pub fn on_odometry(&self, payload: &[u8]) {
        let odom = match crate::ros2::msgs::Odometry::decode(payload) {
            Ok(o) => o,
            Err(e) => return self.refuse(format!("nav_msgs/Odometry: {e}")),
        };
        match RobotPose::new(odom.header.stamp.to_ns(), odom.position, odom.orientation) {
            Ok(p) => self.push(p),
            Err(e) => self.refuse(format!("nav_msgs/Odometry pose.pose.{e}")),
        }
    }

    /// The robot's pose at `time_ns`, when a fresh one is known.
    pub fn at(&self, time_ns: u64) -> Option<RobotPose> {
        self.buffer().at(time_ns)
    }
}

/// A robot's `/tf` feeding its poses: every transform kept in the robot's [`TfTree`], and each
/// time a message brings a newer transform of the base, the base in the map through the tree
/// (`map -> odom -> base`) becomes a pose, stamped as that transform.
#[derive(Debug)]
pub struct TfFeed {
    poses: std::sync::Arc<RobotPoses>,
    map_frame_id: String,
    base_frame_id: String,
    tree: Mutex<TfTree>,
}

impl TfFeed {
    pub fn new(poses: std::sync::Arc<RobotPoses>, map_frame_id: &str, base_frame_id: &str) -> Self {
        Self {
            poses,
            map_frame_id: map_frame_id.to_string(),
            base_frame_id: base_frame_id.to_string(),
            tree: Mutex::new(TfTree::new()),
        }
    }

    /// A `tf2_msgs/TFMessage` CDR payload. A message with a refused transform counts once (its
    /// other transforms are kept); so does one whose base transform gives no pose (the chain to
    /// the map is missing or stale).
    pub fn on_tf(&self, payload: &[u8]) {
        let msg = match crate::ros2::msgs::TfMessage::decode(payload) {
            Ok(m) => m,
            Err(e) => return self.poses.refuse(format!("tf2_msgs/TFMessage: {e}")),
        };
        let mut tree = self.tree.lock().unwrap_or_else(|p| p.into_inner());
        let mut refused = None;
        let mut base_moved = false;
        for t in &msg.transforms {
            match tree.insert(
                &t.header.frame_id,
                &t.child_frame_id,
                t.header.stamp.to_ns(),
                t.translation,
                t.rotation,
            ) {
                Ok(kept) => base_moved |= kept && t.child_frame_id == self.base_frame_id,
                Err(e) => {
                    refused.get_or_insert(e);
                }
            }
        }
        if let Some(e) = refused {
            self.poses.refuse(format!("tf2_msgs/TFMessage: {e}"));
        }
        if !base_moved {
            return;
        }
        let pose = tree
            .lookup(&self.map_frame_id, &self.base_frame_id)
            .map_err(|e| e.to_string())
            .and_then(|(m, stamp)| {
                RobotPose::new(stamp, m.t_m, m.quaternion()).map_err(|e| e.to_string())
            });
        drop(tree);
        match pose {
            Ok(p) => self.poses.push(p),
            Err(e) => self.poses.refuse(format!("tf: {e}")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros2::msgs::{Header, Odometry, TfMessage, Time, TransformStamped};

    #[test]
    fn tf_gives_the_base_in_the_map_through_odom_once_the_chain_is_complete() {
        let poses = std::sync::Arc::new(RobotPoses::new(
            "r",
            "test".into(),
            Duration::from_millis(100),
        ));
        let feed = TfFeed::new(std::sync::Arc::clone(&poses), "map", "r/base_link");
        let stamp = 1_765_000_000_000_000_000;
        let t = |parent: &str, child: &str, ns: u64, xyz: [f64; 3], yaw: f64| TransformStamped {
            header: Header {
                stamp: Time::from_ns(ns),
                frame_id: parent.into(),
            },
            child_frame_id: child.into(),
            translation: xyz,
            rotation: [0.0, 0.0, (yaw / 2.0).sin(), (yaw / 2.0).cos()],
        };
        let send = |transforms: Vec<TransformStamped>| {
            let mut cdr = Vec::new();
            TfMessage { transforms }.encode(&mut cdr);
            feed.on_tf(&cdr);
        };
        // Odometry alone: no chain to the map yet, counted.
        send(vec![t(
            "r/odom",
            "r/base_link",
            stamp,
            [2.0, 0.0, 0.0],
            0.0,
        )]);
        assert_eq!(poses.received.load(Ordering::Relaxed), 0);
        assert_eq!(poses.refused.load(Ordering::Relaxed), 1);
        // Localisation's correction, then the next odometry (with an unrelated sensor frame).
        let half_turn = std::f64::consts::FRAC_PI_2;
        send(vec![t("map", "r/odom", stamp, [10.0, 3.0, 0.0], half_turn)]);
        assert_eq!(
            poses.received.load(Ordering::Relaxed),
            0,
            "no base transform"
        );
        send(vec![
            t(
                "r/odom",
                "r/base_link",
                stamp + 20_000_000,
                [2.0, 0.0, 0.0],
                0.0,
            ),
            t("r/base_link", "r/laser", stamp, [0.3, 0.0, 0.2], 0.0),
        ]);
        let p = poses.at(stamp + 20_000_000).unwrap();
        assert_eq!(p.stamp_ns, stamp + 20_000_000);
        assert!((p.position_m[0] - 10.0).abs() < 1e-9 && (p.position_m[1] - 5.0).abs() < 1e-9);
        assert!((p.orientation[2] - (half_turn / 2.0).sin()).abs() < 1e-9);
        // A bad transform in a message is counted once; the message's good ones are kept.
        send(vec![
            t(
                "r/odom",
                "r/base_link",
                stamp + 40_000_000,
                [2.5, 0.0, 0.0],
                0.0,
            ),
            t("", "x", stamp, [0.0; 3], 0.0),
            t("y", "y", stamp, [0.0; 3], 0.0),
        ]);
        assert_eq!(poses.received.load(Ordering::Relaxed), 2);
        assert_eq!(poses.refused.load(Ordering::Relaxed), 2);
        feed.on_tf(b"\x00\x01");
        assert_eq!(poses.refused.load(Ordering::Relaxed), 3);
    }

    #[test]
    fn protobuf_and_odometry_poses_are_kept_and_bad_ones_counted() {
        let poses = RobotPoses::new("r", "test".into(), Duration::from_millis(100));
        let stamp = 1_765_000_000_000_000_000;
        let pose = RobotPose::new(stamp, [1.0, 2.0, 0.0], [0.0, 0.0, 0.0, 1.0]).unwrap();
        let mut buf = Vec::new();
        crate::wire::encode_pose(&pose, "map", "base_link", &mut buf);
        poses.on_protobuf(&buf);
        assert_eq!(poses.at(stamp), Some(pose));
        poses.on_protobuf(b"\xff\xff");
        poses.on_protobuf(&vec![0u8; crate::wire::MAX_POSE_BYTES + 1]);
        let mut odom = Odometry {
            header: Header {
                stamp: Time::from_ns(stamp + 50_000_000),
                frame_id: "odom".into(),
            },
            child_frame_id: "base_link".into(),
            position: [3.0, 2.0, 0.0],
            ..Default::default()
        };
        let mut cdr = Vec::new();
        odom.encode(&mut cdr);
        poses.on_odometry(&cdr);
        // Halfway between the two.
        let mid = poses.at(stamp + 25_000_000).unwrap();
        assert_eq!(mid.position_m, [2.0, 2.0, 0.0]);
        // A zero quaternion, a truncated message: refused.
        odom.orientation = [0.0; 4];
        odom.encode(&mut cdr);
        poses.on_odometry(&cdr);
        poses.on_odometry(&cdr[..20]);
        assert_eq!(poses.received.load(Ordering::Relaxed), 2);
        assert_eq!(poses.refused.load(Ordering::Relaxed), 4);
    }
}
