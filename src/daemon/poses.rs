//! A robot's poses as the daemon receives them: decoded (`hdf3d.v1.RobotPose` over Zenoh, or
//! ROS 2 `nav_msgs/Odometry`), checked, and kept in the robot's bounded [`PoseBuffer`], which
//! its cameras' inference threads read for each frame's capture time. A refused message is
//! counted and logged at most once every [`WARN_EVERY`].

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, Instant};

use super::pipeline::WARN_EVERY;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros2::msgs::{Header, Odometry, Time};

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
