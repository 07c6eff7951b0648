//! The hdf3d key space. Every key expression the daemon and its clients use is built here, one
//! documented function per key, from a validated prefix (default `hdf3d`) and validated robot and
//! camera names:
//!
//! | key | what |
//! | --- | --- |
//! | `<prefix>/<robot>/<camera>/detections` | one protobuf `DetectionFrame` per processed frame |
//! | `<prefix>/<robot>/<camera>/config` | queryable: the camera's config as JSON; a JSON payload changes it |
//! | `<prefix>/<robot>/<camera>/status` | queryable: the camera's status as JSON |
//! | `<prefix>/<robot>/<camera>/image` | a protobuf `CameraImage` (JPEG), rate-limited, when the daemon publishes images |
//! | `<prefix>/<robot>/<camera>` | liveliness token while the camera runs |
//! | `<prefix>/<robot>/pose` | the robot's pose in the map, one protobuf `RobotPose` per pose (published by the robot's localisation, read by the daemon) |

/// The default key prefix.
pub const DEFAULT_PREFIX: &str = "hdf3d";

/// Why a prefix, robot or camera name cannot be used in a key.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KeyError {
    #[error("{what} {value:?}: must be non-empty and contain none of / * $ ? # and no spaces")]
    BadName { what: &'static str, value: String },
    #[error(
        "prefix {0:?}: must be chunks separated by '/', each non-empty without * $ ? # or spaces"
    )]
    BadPrefix(String),
    #[error("camera {0:?}: expected ROBOT/CAMERA")]
    BadTarget(String),
}

fn chunk_ok(s: &str) -> bool {
    !s.is_empty()
        && !s
            .chars()
            .any(|c| matches!(c, '/' | '*' | '$' | '?' | '#') || c.is_whitespace())
}

/// Checks a robot or camera name can be one key chunk.
pub fn check_name(what: &'static str, value: &str) -> Result<(), KeyError> {
    if chunk_ok(value) {
        Ok(())
    } else {
        Err(KeyError::BadName {
            what,
            value: value.to_string(),
        })
    }
}

/// Splits `ROBOT/CAMERA` (as the clients take it) into its validated parts.
pub fn parse_target(target: &str) -> Result<(String, String), KeyError> {
    let (robot, camera) = target
        .split_once('/')
        .ok_or_else(|| KeyError::BadTarget(target.to_string()))?;
    check_name("robot", robot)?;
    check_name("camera", camera)?;
    Ok((robot.to_string(), camera.to_string()))
}

/// One camera: a robot name and a camera name, each validated as one key chunk. Displayed as
/// `ROBOT/CAMERA`, the form the clients take.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct CameraId {
    robot: String,
    camera: String,
}

impl CameraId {
    pub fn new(robot: &str, camera: &str) -> Result<Self, KeyError> {
        check_name("robot", robot)?;
        check_name("camera", camera)?;
        Ok(Self {
            robot: robot.to_string(),
            camera: camera.to_string(),
        })
    }

    /// From `ROBOT/CAMERA`.
    pub fn parse(target: &str) -> Result<Self, KeyError> {
        let (robot, camera) = parse_target(target)?;
        Ok(Self { robot, camera })
    }

    pub fn robot(&self) -> &str {
        &self.robot
    }

    pub fn camera(&self) -> &str {
        &self.camera
    }
}

impl std::fmt::Display for CameraId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.robot, self.camera)
    }
}

/// Every key of one camera.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CameraKeys {
    pub detections: String,
    pub config: String,
    pub status: String,
    pub image: String,
    pub liveliness: String,
}

/// The key space under one prefix.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Keys {
    prefix: String,
}

impl Default for Keys {
    fn default() -> Self {
        Self {
            prefix: DEFAULT_PREFIX.to_string(),
        }
    }
}

impl Keys {
    /// The key space under `prefix` (one or more `/`-separated chunks, no wildcards).
    pub fn new(prefix: &str) -> Result<Self, KeyError> {
        if prefix.split('/').all(chunk_ok) {
            Ok(Self {
                prefix: prefix.to_string(),
            })
        } else {
            Err(KeyError::BadPrefix(prefix.to_string()))
        }
    }

    pub fn prefix(&self) -> &str {
        &self.prefix
    }

    /// `<prefix>/<robot>/<camera>/detections`: where a camera publishes its `DetectionFrame`s.
    pub fn detections(&self, robot: &str, camera: &str) -> Result<String, KeyError> {
        Ok(format!("{}/detections", self.camera(robot, camera)?))
    }

    /// `<prefix>/*/*/detections`: every camera's detections (the `watch` default).
    pub fn all_detections(&self) -> String {
        format!("{}/*/*/detections", self.prefix)
    }

    /// `<prefix>/<robot>/<camera>/config`: the camera's config queryable.
    pub fn config(&self, robot: &str, camera: &str) -> Result<String, KeyError> {
        Ok(format!("{}/config", self.camera(robot, camera)?))
    }

    /// `<prefix>/<robot>/<camera>/status`: the camera's status queryable.
    pub fn status(&self, robot: &str, camera: &str) -> Result<String, KeyError> {
        Ok(format!("{}/status", self.camera(robot, camera)?))
    }

    /// `<prefix>/<robot>/<camera>/image`: where a camera publishes its `CameraImage`s.
    pub fn image(&self, robot: &str, camera: &str) -> Result<String, KeyError> {
        Ok(format!("{}/image", self.camera(robot, camera)?))
    }

    /// `<prefix>/*/*/image`: every camera's images.
    pub fn all_images(&self) -> String {
        format!("{}/*/*/image", self.prefix)
    }

    /// `<prefix>/<robot>/<camera>`: the camera's liveliness token.
    pub fn liveliness(&self, robot: &str, camera: &str) -> Result<String, KeyError> {
        self.camera(robot, camera)
    }

    /// `<prefix>/<robot>/pose`: where a robot's pose in the map is published (`RobotPose`);
    /// no camera may be called `pose`.
    pub fn robot_pose(&self, robot: &str) -> Result<String, KeyError> {
        check_name("robot", robot)?;
        Ok(format!("{}/{robot}/pose", self.prefix))
    }

    /// Every key of `camera` (its names are validated, so this cannot fail).
    pub fn camera_keys(&self, camera: &CameraId) -> CameraKeys {
        let root = format!("{}/{camera}", self.prefix);
        CameraKeys {
            detections: format!("{root}/detections"),
            config: format!("{root}/config"),
            status: format!("{root}/status"),
            image: format!("{root}/image"),
            liveliness: root,
        }
    }

    /// `<prefix>/*/*`: every camera's liveliness token.
    pub fn all_liveliness(&self) -> String {
        format!("{}/*/*", self.prefix)
    }

    /// The camera a key of this key space belongs to: `<prefix>/<robot>/<camera>` followed by
    /// nothing or one more chunk (`detections`, `status`, ...); `None` for any other key.
    pub fn camera_of(&self, key: &str) -> Option<CameraId> {
        let rest = key.strip_prefix(&self.prefix)?.strip_prefix('/')?;
        let mut parts = rest.split('/');
        let (robot, camera) = (parts.next()?, parts.next()?);
        if parts.count() > 1 {
            return None;
        }
        CameraId::new(robot, camera).ok()
    }

    /// The camera's own key, the root of its other keys.
    fn camera(&self, robot: &str, camera: &str) -> Result<String, KeyError> {
        check_name("robot", robot)?;
        check_name("camera", camera)?;
        Ok(format!("{}/{robot}/{camera}", self.prefix))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_follow_the_documented_layout() {
        let k = Keys::default();
        assert_eq!(
            k.detections("r1", "front").unwrap(),
            "hdf3d/r1/front/detections"
        );
        assert_eq!(k.config("r1", "front").unwrap(), "hdf3d/r1/front/config");
        assert_eq!(k.status("r1", "front").unwrap(), "hdf3d/r1/front/status");
        assert_eq!(k.liveliness("r1", "front").unwrap(), "hdf3d/r1/front");
        assert_eq!(k.all_detections(), "hdf3d/*/*/detections");
        assert_eq!(k.robot_pose("r1").unwrap(), "hdf3d/r1/pose");
        assert!(k.robot_pose("r/1").is_err());
        let k = Keys::new("site/a").unwrap();
        assert_eq!(k.status("r", "c").unwrap(), "site/a/r/c/status");
        for key in [k.detections("r", "c").unwrap(), k.all_detections()] {
            assert!(zenoh::key_expr::KeyExpr::try_from(key).is_ok());
        }
    }

    #[test]
    fn bad_names_are_refused() {
        let k = Keys::default();
        assert!(k.detections("r/1", "c").is_err());
        assert!(k.detections("*", "c").is_err());
        assert!(k.detections("r", "").is_err());
        assert!(Keys::new("a//b").is_err());
        assert!(Keys::new("a/**").is_err());
        assert_eq!(
            parse_target("r1/front").unwrap(),
            ("r1".into(), "front".into())
        );
        assert!(parse_target("r1").is_err());
        assert!(parse_target("r1/front/x").is_err());
        assert!(CameraId::new("r", "c d").is_err());
    }

    #[test]
    fn a_cameras_keys_are_the_per_key_functions() {
        let k = Keys::new("site/a").unwrap();
        let id = CameraId::parse("r1/front").unwrap();
        assert_eq!(id.to_string(), "r1/front");
        let ck = k.camera_keys(&id);
        assert_eq!(ck.detections, k.detections("r1", "front").unwrap());
        assert_eq!(ck.config, k.config("r1", "front").unwrap());
        assert_eq!(ck.status, k.status("r1", "front").unwrap());
        assert_eq!(ck.image, k.image("r1", "front").unwrap());
        assert_eq!(k.camera_of(&ck.liveliness), Some(id.clone()));
        assert_eq!(k.camera_of(&ck.detections), Some(id.clone()));
        assert_eq!(k.camera_of("site/a/r1"), None);
        assert_eq!(k.camera_of("site/b/r1/front"), None);
        assert_eq!(k.camera_of("site/a/r1/front/x/y"), None);
        assert_eq!(k.all_images(), "site/a/*/*/image");
        assert_eq!(ck.liveliness, k.liveliness("r1", "front").unwrap());
    }
}
