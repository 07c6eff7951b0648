//! ROS 2 type hashes (REP-2016, `RIHS01_<sha256>`), computed from the type descriptions of the
//! messages the daemon uses, exactly as `rosidl_generator_type_description` computes them: the
//! description of the type and of every type it references (sorted by name), as JSON with
//! Python's default separators and without default values, hashed with SHA-256.
//!
//! rmw_zenoh puts the hash in every topic key (Humble's sends `TypeHashNotSupported`), so a
//! subscriber whose hash differs from the publisher's receives nothing.

use std::collections::BTreeMap;
use std::fmt::Write;

use sha2::{Digest, Sha256};

/// A field's type: a primitive (its `FieldType` id) or a nested message.
#[derive(Debug, Clone, Copy)]
enum Kind {
    Prim(u8),
    Nested(&'static str),
}

/// How many of it the field holds.
#[derive(Debug, Clone, Copy)]
enum Count {
    One,
    Array(u32),
    Sequence,
}

struct Field {
    name: &'static str,
    kind: Kind,
    count: Count,
}

// `type_description_interfaces/FieldType` ids.
const UINT8: u8 = 3;
const INT32: u8 = 6;
const UINT32: u8 = 7;
const FLOAT64: u8 = 11;
const BOOLEAN: u8 = 15;
const STRING: u8 = 17;
const NESTED: u8 = 1;
const ARRAY_OFFSET: u8 = 48;
const SEQUENCE_OFFSET: u8 = 144;

const fn f(name: &'static str, kind: Kind) -> Field {
    Field {
        name,
        kind,
        count: Count::One,
    }
}

const fn arr(name: &'static str, kind: Kind, n: u32) -> Field {
    Field {
        name,
        kind,
        count: Count::Array(n),
    }
}

const fn seq(name: &'static str, kind: Kind) -> Field {
    Field {
        name,
        kind,
        count: Count::Sequence,
    }
}

use Kind::{Nested as N, Prim as P};

/// The type descriptions the daemon needs, by fully qualified name.
const TYPES: &[(&str, &[Field])] = &[
    (
        "builtin_interfaces/msg/Time",
        &[f("sec", P(INT32)), f("nanosec", P(UINT32))],
    ),
    (
        "std_msgs/msg/Header",
        &[
            f("stamp", N("builtin_interfaces/msg/Time")),
            f("frame_id", P(STRING)),
        ],
    ),
    (
        "sensor_msgs/msg/Image",
        &[
            f("header", N("std_msgs/msg/Header")),
            f("height", P(UINT32)),
            f("width", P(UINT32)),
            f("encoding", P(STRING)),
            f("is_bigendian", P(UINT8)),
            f("step", P(UINT32)),
            seq("data", P(UINT8)),
        ],
    ),
    (
        "sensor_msgs/msg/RegionOfInterest",
        &[
            f("x_offset", P(UINT32)),
            f("y_offset", P(UINT32)),
            f("height", P(UINT32)),
            f("width", P(UINT32)),
            f("do_rectify", P(BOOLEAN)),
        ],
    ),
    (
        "sensor_msgs/msg/CameraInfo",
        &[
            f("header", N("std_msgs/msg/Header")),
            f("height", P(UINT32)),
            f("width", P(UINT32)),
            f("distortion_model", P(STRING)),
            seq("d", P(FLOAT64)),
            arr("k", P(FLOAT64), 9),
            arr("r", P(FLOAT64), 9),
            arr("p", P(FLOAT64), 12),
            f("binning_x", P(UINT32)),
            f("binning_y", P(UINT32)),
            f("roi", N("sensor_msgs/msg/RegionOfInterest")),
        ],
    ),
    (
        "geometry_msgs/msg/Point",
        &[f("x", P(FLOAT64)), f("y", P(FLOAT64)), f("z", P(FLOAT64))],
    ),
    (
        "geometry_msgs/msg/Vector3",
        &[f("x", P(FLOAT64)), f("y", P(FLOAT64)), f("z", P(FLOAT64))],
    ),
    (
        "geometry_msgs/msg/Quaternion",
        &[
            f("x", P(FLOAT64)),
            f("y", P(FLOAT64)),
            f("z", P(FLOAT64)),
            f("w", P(FLOAT64)),
        ],
    ),
    (
        "geometry_msgs/msg/Pose",
        &[
            f("position", N("geometry_msgs/msg/Point")),
            f("orientation", N("geometry_msgs/msg/Quaternion")),
        ],
    ),
    (
        "geometry_msgs/msg/PoseWithCovariance",
        &[
            f("pose", N("geometry_msgs/msg/Pose")),
            arr("covariance", P(FLOAT64), 36),
        ],
    ),
    (
        "geometry_msgs/msg/Twist",
        &[
            f("linear", N("geometry_msgs/msg/Vector3")),
            f("angular", N("geometry_msgs/msg/Vector3")),
        ],
    ),
    (
        "geometry_msgs/msg/TwistWithCovariance",
        &[
            f("twist", N("geometry_msgs/msg/Twist")),
            arr("covariance", P(FLOAT64), 36),
        ],
    ),
    (
        "nav_msgs/msg/Odometry",
        &[
            f("header", N("std_msgs/msg/Header")),
            f("child_frame_id", P(STRING)),
            f("pose", N("geometry_msgs/msg/PoseWithCovariance")),
            f("twist", N("geometry_msgs/msg/TwistWithCovariance")),
        ],
    ),
    (
        "geometry_msgs/msg/Transform",
        &[
            f("translation", N("geometry_msgs/msg/Vector3")),
            f("rotation", N("geometry_msgs/msg/Quaternion")),
        ],
    ),
    (
        "geometry_msgs/msg/TransformStamped",
        &[
            f("header", N("std_msgs/msg/Header")),
            f("child_frame_id", P(STRING)),
            f("transform", N("geometry_msgs/msg/Transform")),
        ],
    ),
    (
        "tf2_msgs/msg/TFMessage",
        &[seq("transforms", N("geometry_msgs/msg/TransformStamped"))],
    ),
    (
        "vision_msgs/msg/ObjectHypothesis",
        &[f("class_id", P(STRING)), f("score", P(FLOAT64))],
    ),
    (
        "vision_msgs/msg/ObjectHypothesisWithPose",
        &[
            f("hypothesis", N("vision_msgs/msg/ObjectHypothesis")),
            f("pose", N("geometry_msgs/msg/PoseWithCovariance")),
        ],
    ),
    (
        "vision_msgs/msg/BoundingBox3D",
        &[
            f("center", N("geometry_msgs/msg/Pose")),
            f("size", N("geometry_msgs/msg/Vector3")),
        ],
    ),
    (
        "vision_msgs/msg/Detection3D",
        &[
            f("header", N("std_msgs/msg/Header")),
            seq("results", N("vision_msgs/msg/ObjectHypothesisWithPose")),
            f("bbox", N("vision_msgs/msg/BoundingBox3D")),
            f("id", P(STRING)),
        ],
    ),
    (
        "vision_msgs/msg/Detection3DArray",
        &[
            f("header", N("std_msgs/msg/Header")),
            seq("detections", N("vision_msgs/msg/Detection3D")),
        ],
    ),
];

fn fields_of(name: &str) -> Option<&'static [Field]> {
    TYPES.iter().find(|(n, _)| *n == name).map(|(_, f)| *f)
}

fn describe(out: &mut String, name: &str, fields: &[Field]) {
    let _ = write!(out, "{{\"type_name\": \"{name}\", \"fields\": [");
    for (i, field) in fields.iter().enumerate() {
        let (base, nested) = match field.kind {
            Kind::Prim(id) => (id, ""),
            Kind::Nested(n) => (NESTED, n),
        };
        let (type_id, capacity) = match field.count {
            Count::One => (base, 0),
            Count::Array(n) => (base + ARRAY_OFFSET, n),
            Count::Sequence => (base + SEQUENCE_OFFSET, 0),
        };
        if i > 0 {
            out.push_str(", ");
        }
        let _ = write!(
            out,
            "{{\"name\": \"{}\", \"type\": {{\"type_id\": {type_id}, \"capacity\": {capacity}, \
             \"string_capacity\": 0, \"nested_type_name\": \"{nested}\"}}}}",
            field.name
        );
    }
    out.push_str("]}");
}

fn collect(name: &'static str, into: &mut BTreeMap<&'static str, &'static [Field]>) -> bool {
    let Some(fields) = fields_of(name) else {
        return false;
    };
    if into.insert(name, fields).is_some() {
        return true;
    }
    fields.iter().all(|field| match field.kind {
        Kind::Nested(n) => collect(n, into),
        Kind::Prim(_) => true,
    })
}

/// The `RIHS01_…` hash of a type this module describes (`sensor_msgs/msg/Image`, …); `None`
/// for any other.
pub fn rihs01(type_name: &str) -> Option<String> {
    let (name, fields) = TYPES.iter().find(|(n, _)| *n == type_name)?;
    let mut referenced = BTreeMap::new();
    for field in *fields {
        if let Kind::Nested(n) = field.kind {
            if !collect(n, &mut referenced) {
                return None;
            }
        }
    }
    referenced.remove(name);
    let mut json = String::with_capacity(4096);
    json.push_str("{\"type_description\": ");
    describe(&mut json, name, fields);
    json.push_str(", \"referenced_type_descriptions\": [");
    for (i, (n, f)) in referenced.iter().enumerate() {
        if i > 0 {
            json.push_str(", ");
        }
        describe(&mut json, n, f);
    }
    json.push_str("]}");
    let digest = Sha256::digest(json.as_bytes());
    let mut out = String::from("RIHS01_");
    for b in digest {
        let _ = write!(out, "{b:02x}");
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The published Jazzy values (`ros2 interface` / the Jazzy type description files), and
    /// for vision_msgs 4.1 and tf2_msgs / `TransformStamped` the values Python `rosbags`
    /// computes from the .msg files (`Typestore.hash_rihs01`, 0.11.9; its Jazzy store agrees
    /// with the published Odometry and Image values above).
    #[test]
    fn hashes_match_the_published_values() {
        for (name, hash) in [
            (
                "sensor_msgs/msg/Image",
                "RIHS01_d31d41a9a4c4bc8eae9be757b0beed306564f7526c88ea6a4588fb9582527d47",
            ),
            (
                "sensor_msgs/msg/CameraInfo",
                "RIHS01_b3dfd68ff46c9d56c80fd3bd4ed22c7a4ddce8c8348f2f59c299e73118e7e275",
            ),
            (
                "std_msgs/msg/Header",
                "RIHS01_f49fb3ae2cf070f793645ff749683ac6b06203e41c891e17701b1cb597ce6a01",
            ),
            (
                "geometry_msgs/msg/Pose",
                "RIHS01_d501954e9476cea2996984e812054b68026ae0bfae789d9a10b23daf35cc90fa",
            ),
            (
                "nav_msgs/msg/Odometry",
                "RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0",
            ),
            (
                "tf2_msgs/msg/TFMessage",
                "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087",
            ),
            (
                "geometry_msgs/msg/TransformStamped",
                "RIHS01_0a241f87d04668d94099cbb5ba11691d5ad32c2f29682e4eb5653424bd275206",
            ),
            (
                "vision_msgs/msg/Detection3DArray",
                "RIHS01_793f5eab9595ac1c0da07873cc859db42eae51f0ee76056db8562515d830e018",
            ),
            (
                "vision_msgs/msg/Detection3D",
                "RIHS01_ddd703be132ab0b69d33121f1bb034132bfbb3b0ac5f9fb1516005ba1c8a265b",
            ),
        ] {
            assert_eq!(rihs01(name).as_deref(), Some(hash), "{name}");
        }
        assert_eq!(rihs01("std_msgs/msg/String"), None);
    }
}
