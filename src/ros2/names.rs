//! rmw_zenoh's naming of the ROS 2 graph (rmw_zenoh `docs/design.md` and
//! `liveliness_utils.cpp`, Jazzy): the Zenoh key of a topic, the liveliness tokens of a node and
//! of its publishers and subscriptions, the QoS string inside them, and the entity GID derived
//! from a token. Pure strings: the declarations are made in `transport::ros2`.
//!
//! - Topic key: `<domain>/<topic without its leading '/'>/<pkg>::msg::dds_::<Name>_/<type hash>`.
//! - Node token: `@ros2_lv/<domain>/<zid>/<node id>/<node id>/NN/<enclave>/<namespace>/<name>`.
//! - Endpoint token: `@ros2_lv/<domain>/<zid>/<node id>/<entity id>/MP|MS/<enclave>/<namespace>/
//!   <node name>/<topic>/<dds type>/<type hash>/<qos>`, with every `/` inside a name written
//!   as `%` (so the root namespace and enclave are `%`).

use serde::{Deserialize, Serialize};

use super::typehash;

/// Why a name could not be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum NameError {
    #[error("topic {name:?}: {reason}")]
    Topic { name: String, reason: &'static str },
    #[error("no type description for {0}")]
    UnknownType(String),
    #[error("domain id {0} is above 232, the largest ROS 2 domain id")]
    Domain(u32),
}

/// The ROS 2 distribution whose rmw_zenoh the daemon talks to: it decides the type hash in every
/// key and token.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Distro {
    /// Humble's rmw_zenoh: no type hashes (`TypeHashNotSupported`).
    Humble,
    /// Jazzy and later: REP-2016 `RIHS01_…` hashes.
    #[default]
    Jazzy,
}

/// What Humble's rmw_zenoh puts where a type hash goes.
pub const NO_TYPE_HASH: &str = "TypeHashNotSupported";

impl Distro {
    /// The type hash of `type_name` (`sensor_msgs/msg/Image`) as this distribution writes it.
    pub fn type_hash(self, type_name: &str) -> Result<String, NameError> {
        match self {
            Distro::Humble => Ok(NO_TYPE_HASH.to_string()),
            Distro::Jazzy => {
                typehash::rihs01(type_name).ok_or_else(|| NameError::UnknownType(type_name.into()))
            }
        }
    }
}

/// Checks a ROS 2 domain id.
pub fn check_domain(domain: u32) -> Result<u32, NameError> {
    if domain > 232 {
        return Err(NameError::Domain(domain));
    }
    Ok(domain)
}

/// An absolute ROS 2 topic name: `/` then tokens of letters, digits and `_` (not starting with
/// a digit) separated by single `/`.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct TopicName(String);

impl TopicName {
    pub fn parse(name: &str) -> Result<Self, NameError> {
        let err = |reason| NameError::Topic {
            name: name.to_string(),
            reason,
        };
        let Some(rest) = name.strip_prefix('/') else {
            return Err(err("must be absolute (start with '/')"));
        };
        if rest.is_empty() {
            return Err(err("is empty"));
        }
        for token in rest.split('/') {
            if token.is_empty() {
                return Err(err("has an empty token ('//' or a trailing '/')"));
            }
            if !token
                .bytes()
                .all(|b| b.is_ascii_alphanumeric() || b == b'_')
            {
                return Err(err("may hold only letters, digits, '_' and '/'"));
            }
            if token.as_bytes()[0].is_ascii_digit() {
                return Err(err("a token may not start with a digit"));
            }
        }
        Ok(Self(name.to_string()))
    }

    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// The name without its leading `/`, as it appears in a topic key.
    pub fn stripped(&self) -> &str {
        &self.0[1..]
    }
}

impl std::fmt::Display for TopicName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

/// `name` made a valid ROS 2 name token: every other character becomes `_`, and a leading
/// digit gets a `_` before it (`robot-1` -> `robot_1`).
pub fn name_token(name: &str) -> String {
    let mut out: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if out.is_empty() || out.as_bytes()[0].is_ascii_digit() {
        out.insert(0, '_');
    }
    out
}

/// The DDS type name rmw_zenoh writes: `sensor_msgs/msg/Image` -> `sensor_msgs::msg::dds_::Image_`.
pub fn dds_type(type_name: &str) -> String {
    match type_name.rsplit_once('/') {
        Some((ns, name)) => format!("{}::dds_::{name}_", ns.replace('/', "::")),
        None => format!("dds_::{type_name}_"),
    }
}

/// The Zenoh key of a topic's samples.
pub fn topic_key(domain: u32, topic: &TopicName, type_name: &str, type_hash: &str) -> String {
    format!(
        "{domain}/{}/{}/{type_hash}",
        topic.stripped(),
        dds_type(type_name)
    )
}

/// The Zenoh key of a topic's samples whatever their type hash (a subscriber that accepts Humble
/// and Jazzy publishers alike: the CDR layout of the message types it reads is the same).
pub fn topic_key_any_hash(domain: u32, topic: &TopicName, type_name: &str) -> String {
    topic_key(domain, topic, type_name, "*")
}

fn mangle(name: &str) -> String {
    name.replace('/', "%")
}

/// QoS reliability (`rmw_qos_reliability_policy_e`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reliability {
    Reliable = 1,
    BestEffort = 2,
}

/// QoS durability (`rmw_qos_durability_policy_e`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Durability {
    TransientLocal = 1,
    Volatile = 2,
}

/// The QoS an endpoint announces in its token (history is always keep-last).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    pub reliability: Reliability,
    pub durability: Durability,
    pub depth: usize,
}

impl Qos {
    /// `rmw_qos_profile_default`: reliable, volatile, keep last 10.
    pub const DEFAULT: Qos = Qos {
        reliability: Reliability::Reliable,
        durability: Durability::Volatile,
        depth: 10,
    };
    /// `rmw_qos_profile_sensor_data`: best effort, volatile, keep last 5.
    pub const SENSOR_DATA: Qos = Qos {
        reliability: Reliability::BestEffort,
        durability: Durability::Volatile,
        depth: 5,
    };

    /// rmw_zenoh's QoS string: `<reliability>:<durability>:<history>,<depth>:<deadline s>,<ns>:
    /// <lifespan s>,<ns>:<liveliness>,<lease s>,<ns>`, each value left empty where it is the
    /// default profile's.
    pub fn to_keyexpr(self) -> String {
        let d = Self::DEFAULT;
        let opt = |differs: bool, v: usize| {
            if differs {
                v.to_string()
            } else {
                String::new()
            }
        };
        format!(
            "{}:{}:,{}:,:,:,,",
            opt(self.reliability != d.reliability, self.reliability as usize),
            opt(self.durability != d.durability, self.durability as usize),
            opt(self.depth != d.depth, self.depth),
        )
    }
}

/// A node as its liveliness tokens name it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeName {
    pub domain: u32,
    /// The Zenoh session id, as Zenoh prints it.
    pub zid: String,
    /// The node's id within its session.
    pub node_id: u64,
    /// Absolute namespace (`/` for the root).
    pub namespace: String,
    pub name: String,
}

/// The kind of an endpoint token.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Endpoint {
    Publisher,
    Subscription,
}

impl NodeName {
    fn prefix(&self, entity_id: u64, kind: &str) -> String {
        format!(
            "@ros2_lv/{}/{}/{}/{entity_id}/{kind}/%/{}/{}",
            self.domain,
            self.zid,
            self.node_id,
            mangle(&self.namespace),
            mangle(&self.name)
        )
    }

    /// The node's own liveliness token.
    pub fn token(&self) -> String {
        self.prefix(self.node_id, "NN")
    }

    /// The liveliness token of one of the node's publishers or subscriptions.
    pub fn endpoint_token(
        &self,
        entity_id: u64,
        kind: Endpoint,
        topic: &TopicName,
        type_name: &str,
        type_hash: &str,
        qos: Qos,
    ) -> String {
        let kind = match kind {
            Endpoint::Publisher => "MP",
            Endpoint::Subscription => "MS",
        };
        format!(
            "{}/{}/{}/{type_hash}/{}",
            self.prefix(entity_id, kind),
            mangle(topic.as_str()),
            mangle(&dds_type(type_name)),
            qos.to_keyexpr()
        )
    }
}

/// The 16-byte GID rmw_zenoh derives from an entity's liveliness token: XXH3-128 of the token,
/// low 64 bits then high 64 bits, each little-endian.
pub fn gid(token: &str) -> [u8; 16] {
    let h = xxhash_rust::xxh3::xxh3_128(token.as_bytes());
    let mut out = [0u8; 16];
    out[..8].copy_from_slice(&(h as u64).to_le_bytes());
    out[8..].copy_from_slice(&((h >> 64) as u64).to_le_bytes());
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_and_tokens_are_rmw_zenohs() {
        let topic = TopicName::parse("/camera/camera/color/image_raw").unwrap();
        let hash = Distro::Jazzy.type_hash("sensor_msgs/msg/Image").unwrap();
        assert_eq!(
            topic_key(0, &topic, "sensor_msgs/msg/Image", &hash),
            "0/camera/camera/color/image_raw/sensor_msgs::msg::dds_::Image_/\
             RIHS01_d31d41a9a4c4bc8eae9be757b0beed306564f7526c88ea6a4588fb9582527d47"
        );
        assert_eq!(
            topic_key_any_hash(3, &topic, "sensor_msgs/msg/Image"),
            "3/camera/camera/color/image_raw/sensor_msgs::msg::dds_::Image_/*"
        );
        assert_eq!(
            Distro::Humble.type_hash("sensor_msgs/msg/Image").unwrap(),
            "TypeHashNotSupported"
        );
        let node = NodeName {
            domain: 0,
            zid: "a1b2".into(),
            node_id: 0,
            namespace: "/".into(),
            name: "hdf3d".into(),
        };
        assert_eq!(node.token(), "@ros2_lv/0/a1b2/0/0/NN/%/%/hdf3d");
        let node = NodeName {
            namespace: "/robot_1".into(),
            ..node
        };
        assert_eq!(
            node.endpoint_token(
                2,
                Endpoint::Subscription,
                &topic,
                "sensor_msgs/msg/Image",
                "H",
                Qos::SENSOR_DATA
            ),
            "@ros2_lv/0/a1b2/0/2/MS/%/%robot_1/hdf3d/%camera%camera%color%image_raw/\
             sensor_msgs::msg::dds_::Image_/H/2::,5:,:,:,,"
        );
        assert_eq!(Qos::DEFAULT.to_keyexpr(), "::,:,:,:,,");
    }

    #[test]
    fn topic_names_are_checked_and_names_made_tokens() {
        for bad in [
            "camera",
            "/",
            "/a//b",
            "/a/",
            "/robot-1/x",
            "/1robot",
            "/a b",
        ] {
            assert!(TopicName::parse(bad).is_err(), "{bad}");
        }
        assert_eq!(
            TopicName::parse("/robot_1/front/detections_3d")
                .unwrap()
                .stripped(),
            "robot_1/front/detections_3d"
        );
        assert_eq!(name_token("robot-1"), "robot_1");
        assert_eq!(name_token("7cam"), "_7cam");
        assert_eq!(
            dds_type("vision_msgs/msg/Detection3DArray"),
            "vision_msgs::msg::dds_::Detection3DArray_"
        );
        assert_eq!(check_domain(233), Err(NameError::Domain(233)));
    }

    #[test]
    fn the_gid_is_the_tokens_xxh3_128() {
        // XXH3-128 of the empty input is 0x99aa06d3014798d86001c324468d497f.
        let g = gid("");
        assert_eq!(&g[..8], &0x6001c324468d497fu64.to_le_bytes());
        assert_eq!(&g[8..], &0x99aa06d3014798d8u64.to_le_bytes());
        assert_ne!(gid("a"), gid("b"));
    }
}
