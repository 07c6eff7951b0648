//! The ROS 2 messages the daemon reads and writes, with their CDR layout: `sensor_msgs/Image`
//! and `sensor_msgs/CameraInfo` in (borrowing the image bytes from the payload), `nav_msgs/Odometry`
//! and `tf2_msgs/TFMessage` in (a robot's pose), and `vision_msgs/Detection3DArray` out. Field order and types are those of the Jazzy
//! definitions (`common_interfaces` 5.3, `vision_msgs` 4.1); [`super::typehash`] holds the same
//! definitions for the type hashes.

use super::cdr::{CdrError, CdrReader, CdrWriter};

/// `builtin_interfaces/Time`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Time {
    pub sec: i32,
    pub nanosec: u32,
}

impl Time {
    /// Unix nanoseconds (0 for times before 1970).
    pub fn to_ns(self) -> u64 {
        u64::try_from(self.sec)
            .unwrap_or(0)
            .saturating_mul(1_000_000_000)
            .saturating_add(u64::from(self.nanosec))
    }

    /// From Unix nanoseconds (saturating at `i32::MAX` seconds, the year 2038).
    pub fn from_ns(ns: u64) -> Self {
        Self {
            sec: i32::try_from(ns / 1_000_000_000).unwrap_or(i32::MAX),
            nanosec: (ns % 1_000_000_000) as u32,
        }
    }
}

/// `std_msgs/Header`.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Header {
    pub stamp: Time,
    pub frame_id: String,
}

fn read_time(r: &mut CdrReader<'_>) -> Result<Time, CdrError> {
    Ok(Time {
        sec: r.i32("header.stamp.sec")?,
        nanosec: r.u32("header.stamp.nanosec")?,
    })
}

fn read_header(r: &mut CdrReader<'_>) -> Result<Header, CdrError> {
    Ok(Header {
        stamp: read_time(r)?,
        frame_id: r.str("header.frame_id")?.to_string(),
    })
}

fn write_header(w: &mut CdrWriter<'_>, h: &Header) {
    w.i32(h.stamp.sec);
    w.u32(h.stamp.nanosec);
    w.str(&h.frame_id);
}

/// `sensor_msgs/Image`, its pixels borrowed from the payload.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Image<'a> {
    pub header: Header,
    pub height: u32,
    pub width: u32,
    pub encoding: &'a str,
    pub is_bigendian: bool,
    /// Bytes per row.
    pub step: u32,
    pub data: &'a [u8],
}

impl<'a> Image<'a> {
    pub fn decode(payload: &'a [u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::new(payload)?;
        Ok(Self {
            header: read_header(&mut r)?,
            height: r.u32("height")?,
            width: r.u32("width")?,
            encoding: r.str("encoding")?,
            is_bigendian: r.u8("is_bigendian")? != 0,
            step: r.u32("step")?,
            data: r.bytes("data")?,
        })
    }

    pub fn encode(&self, buf: &mut Vec<u8>) {
        let mut w = CdrWriter::new(buf);
        write_header(&mut w, &self.header);
        w.u32(self.height);
        w.u32(self.width);
        w.str(self.encoding);
        w.u8(u8::from(self.is_bigendian));
        w.u32(self.step);
        w.bytes(self.data);
    }
}

/// `sensor_msgs/RegionOfInterest`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RegionOfInterest {
    pub x_offset: u32,
    pub y_offset: u32,
    pub height: u32,
    pub width: u32,
    pub do_rectify: bool,
}

/// `sensor_msgs/CameraInfo`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CameraInfo {
    pub header: Header,
    pub height: u32,
    pub width: u32,
    pub distortion_model: String,
    pub d: Vec<f64>,
    /// Row-major 3x3 intrinsic matrix `[fx 0 cx; 0 fy cy; 0 0 1]`.
    pub k: [f64; 9],
    pub r: [f64; 9],
    pub p: [f64; 12],
    pub binning_x: u32,
    pub binning_y: u32,
    pub roi: RegionOfInterest,
}

impl CameraInfo {
    pub fn decode(payload: &[u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::new(payload)?;
        Ok(Self {
            header: read_header(&mut r)?,
            height: r.u32("height")?,
            width: r.u32("width")?,
            distortion_model: r.str("distortion_model")?.to_string(),
            d: r.f64_seq("d")?,
            k: r.f64_array("k")?,
            r: r.f64_array("r")?,
            p: r.f64_array("p")?,
            binning_x: r.u32("binning_x")?,
            binning_y: r.u32("binning_y")?,
            roi: RegionOfInterest {
                x_offset: r.u32("roi.x_offset")?,
                y_offset: r.u32("roi.y_offset")?,
                height: r.u32("roi.height")?,
                width: r.u32("roi.width")?,
                do_rectify: r.bool("roi.do_rectify")?,
            },
        })
    }

    pub fn encode(&self, buf: &mut Vec<u8>) {
        let mut w = CdrWriter::new(buf);
        write_header(&mut w, &self.header);
        w.u32(self.height);
        w.u32(self.width);
        w.str(&self.distortion_model);
        w.f64_seq(&self.d);
        w.f64_array(&self.k);
        w.f64_array(&self.r);
        w.f64_array(&self.p);
        w.u32(self.binning_x);
        w.u32(self.binning_y);
        w.u32(self.roi.x_offset);
        w.u32(self.roi.y_offset);
        w.u32(self.roi.height);
        w.u32(self.roi.width);
        w.bool(self.roi.do_rectify);
    }
}

/// One `vision_msgs/Detection3D` with a single hypothesis (the way the daemon fills it):
/// `results[0].hypothesis` is the class and score, `results[0].pose` the box centre with zero
/// covariance, `bbox` the box.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Detection3D {
    pub class_id: String,
    pub score: f64,
    /// Box centre, metres, in the header's frame.
    pub position: [f64; 3],
    /// Box orientation as a unit quaternion `[x, y, z, w]`.
    pub orientation: [f64; 4],
    /// Box extent along its own x, y, z axes, metres.
    pub size: [f64; 3],
    /// The track id when the detection belongs to a track; empty otherwise.
    pub id: String,
}

/// `vision_msgs/Detection3DArray`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Detection3DArray {
    pub header: Header,
    pub detections: Vec<Detection3D>,
}

impl Detection3DArray {
    /// Encodes into `buf` (cleared first). Every detection carries the array's header.
    pub fn encode(&self, buf: &mut Vec<u8>) {
        let mut w = CdrWriter::new(buf);
        write_header(&mut w, &self.header);
        w.seq_len(self.detections.len());
        for d in &self.detections {
            write_header(&mut w, &self.header);
            // results: one ObjectHypothesisWithPose.
            w.seq_len(1);
            w.str(&d.class_id);
            w.f64(d.score);
            w.f64_array(&d.position);
            w.f64_array(&d.orientation);
            w.f64_array(&[0.0; 36]);
            // bbox
            w.f64_array(&d.position);
            w.f64_array(&d.orientation);
            w.f64_array(&d.size);
            w.str(&d.id);
        }
    }

    /// Decodes a payload (any number of hypotheses; the first one's class and score are kept,
    /// the detection's own header is read and dropped).
    pub fn decode(payload: &[u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::new(payload)?;
        let header = read_header(&mut r)?;
        // A Detection3D is at least 8 + 4 + 4 + 80 + 4 bytes.
        let n = r.seq_len("detections", 100)?;
        let mut detections = Vec::with_capacity(n);
        for _ in 0..n {
            let _own = read_header(&mut r)?;
            let results = r.seq_len("results", 4 + 8 + 56 + 288)?;
            let mut d = Detection3D::default();
            for i in 0..results {
                let class_id = r.str("results.hypothesis.class_id")?;
                let score = r.f64("results.hypothesis.score")?;
                let _pose: [f64; 7] = r.f64_array("results.pose.pose")?;
                let _cov: [f64; 36] = r.f64_array("results.pose.covariance")?;
                if i == 0 {
                    d.class_id = class_id.to_string();
                    d.score = score;
                }
            }
            d.position = r.f64_array("bbox.center.position")?;
            d.orientation = r.f64_array("bbox.center.orientation")?;
            d.size = r.f64_array("bbox.size")?;
            d.id = r.str("id")?.to_string();
            detections.push(d);
        }
        Ok(Self { header, detections })
    }
}

/// `nav_msgs/Odometry`: the base (`child_frame_id`) in the odometry's frame
/// (`header.frame_id`), with its velocity.
#[derive(Debug, Clone, PartialEq)]
pub struct Odometry {
    pub header: Header,
    pub child_frame_id: String,
    /// `pose.pose.position`, metres.
    pub position: [f64; 3],
    /// `pose.pose.orientation`, quaternion `[x, y, z, w]`.
    pub orientation: [f64; 4],
    /// `pose.covariance`, row-major 6x6.
    pub pose_covariance: [f64; 36],
    /// `twist.twist.linear`, m/s, and `twist.twist.angular`, rad/s, in the child frame.
    pub linear: [f64; 3],
    pub angular: [f64; 3],
    /// `twist.covariance`, row-major 6x6.
    pub twist_covariance: [f64; 36],
}

impl Default for Odometry {
    fn default() -> Self {
        Self {
            header: Header::default(),
            child_frame_id: String::new(),
            position: [0.0; 3],
            orientation: [0.0, 0.0, 0.0, 1.0],
            pose_covariance: [0.0; 36],
            linear: [0.0; 3],
            angular: [0.0; 3],
            twist_covariance: [0.0; 36],
        }
    }
}

impl Odometry {
    /// Decodes a payload (strings and arrays bounded by the payload's length).
    pub fn decode(payload: &[u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::new(payload)?;
        Ok(Self {
            header: read_header(&mut r)?,
            child_frame_id: r.str("child_frame_id")?.to_string(),
            position: r.f64_array("pose.pose.position")?,
            orientation: r.f64_array("pose.pose.orientation")?,
            pose_covariance: r.f64_array("pose.covariance")?,
            linear: r.f64_array("twist.twist.linear")?,
            angular: r.f64_array("twist.twist.angular")?,
            twist_covariance: r.f64_array("twist.covariance")?,
        })
    }

    pub fn encode(&self, buf: &mut Vec<u8>) {
        let mut w = CdrWriter::new(buf);
        write_header(&mut w, &self.header);
        w.str(&self.child_frame_id);
        w.f64_array(&self.position);
        w.f64_array(&self.orientation);
        w.f64_array(&self.pose_covariance);
        w.f64_array(&self.linear);
        w.f64_array(&self.angular);
        w.f64_array(&self.twist_covariance);
    }
}

/// One `geometry_msgs/TransformStamped`: the child frame in the parent (`header.frame_id`).
#[derive(Debug, Clone, PartialEq)]
pub struct TransformStamped {
    pub header: Header,
    pub child_frame_id: String,
    /// `transform.translation`, metres.
    pub translation: [f64; 3],
    /// `transform.rotation`, quaternion `[x, y, z, w]`.
    pub rotation: [f64; 4],
}

/// `tf2_msgs/TFMessage`: a batch of transforms (`/tf`, `/tf_static`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TfMessage {
    pub transforms: Vec<TransformStamped>,
}

impl TfMessage {
    /// Decodes a payload (the transform count bounded by the payload's length: each is at least
    /// 8 + 4 + 4 + 56 bytes).
    pub fn decode(payload: &[u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::new(payload)?;
        let n = r.seq_len("transforms", 72)?;
        let mut transforms = Vec::with_capacity(n);
        for _ in 0..n {
            transforms.push(TransformStamped {
                header: read_header(&mut r)?,
                child_frame_id: r.str("transforms.child_frame_id")?.to_string(),
                translation: r.f64_array("transforms.transform.translation")?,
                rotation: r.f64_array("transforms.transform.rotation")?,
            });
        }
        Ok(Self { transforms })
    }

    pub fn encode(&self, buf: &mut Vec<u8>) {
        let mut w = CdrWriter::new(buf);
        w.seq_len(self.transforms.len());
        for t in &self.transforms {
            write_header(&mut w, &t.header);
            w.str(&t.child_frame_id);
            w.f64_array(&t.translation);
            w.f64_array(&t.rotation);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tf_message_round_trips_and_a_short_or_lying_payload_is_an_error() {
        let t = |parent: &str, child: &str, x: f64| TransformStamped {
            header: Header {
                stamp: Time {
                    sec: 1_765_000_000,
                    nanosec: 5,
                },
                frame_id: parent.into(),
            },
            child_frame_id: child.into(),
            translation: [x, -2.0, 0.25],
            rotation: [0.0, 0.0, 0.6, 0.8],
        };
        let msg = TfMessage {
            transforms: vec![t("map", "odom", 1.0), t("odom", "base_link", 2.5)],
        };
        let mut buf = Vec::new();
        msg.encode(&mut buf);
        assert_eq!(TfMessage::decode(&buf).unwrap(), msg);
        for cut in [0, 3, 8, buf.len() / 2, buf.len() - 1] {
            assert!(TfMessage::decode(&buf[..cut]).is_err(), "cut at {cut}");
        }
        // A count the payload cannot hold is refused before anything is allocated.
        let mut lying = buf.clone();
        lying[4..8].copy_from_slice(&u32::MAX.to_le_bytes());
        let e = TfMessage::decode(&lying).unwrap_err();
        assert!(e.to_string().contains("transforms"), "{e}");
    }

    #[test]
    fn odometry_round_trips_and_a_short_payload_is_an_error() {
        let mut odom = Odometry {
            header: Header {
                stamp: Time {
                    sec: 1_765_000_000,
                    nanosec: 250_000_000,
                },
                frame_id: "map".into(),
            },
            child_frame_id: "base_link".into(),
            position: [1.5, -2.0, 0.0],
            orientation: [0.0, 0.0, 0.6, 0.8],
            linear: [0.4, 0.0, 0.0],
            angular: [0.0, 0.0, 0.1],
            ..Default::default()
        };
        odom.pose_covariance[0] = 0.01;
        odom.twist_covariance[35] = 0.02;
        let mut buf = Vec::new();
        odom.encode(&mut buf);
        assert_eq!(Odometry::decode(&buf).unwrap(), odom);
        for cut in [buf.len() - 1, buf.len() / 2, 12] {
            let e = Odometry::decode(&buf[..cut]).unwrap_err();
            assert!(!e.to_string().is_empty());
        }
    }

    /// A 640x480 plumb-bob camera info.
    fn sample_info(header: &Header) -> CameraInfo {
        CameraInfo {
            header: header.clone(),
            height: 480,
            width: 640,
            distortion_model: "plumb_bob".into(),
            d: vec![0.1, 0.0, 0.0, 0.0, 0.0],
            k: [600.0, 0.0, 320.0, 0.0, 601.0, 240.0, 0.0, 0.0, 1.0],
            roi: RegionOfInterest {
                do_rectify: true,
                ..Default::default()
            },
            ..Default::default()
        }
    }

    #[test]
    fn time_converts_to_and_from_unix_nanoseconds() {
        let t = Time::from_ns(1_700_000_000_123_456_789);
        assert_eq!(
            t,
            Time {
                sec: 1_700_000_000,
                nanosec: 123_456_789
            }
        );
        assert_eq!(t.to_ns(), 1_700_000_000_123_456_789);
        assert_eq!(
            Time {
                sec: -5,
                nanosec: 1
            }
            .to_ns(),
            1
        );
    }

    #[test]
    fn image_camera_info_and_detections_round_trip() {
        let header = Header {
            stamp: Time {
                sec: 12,
                nanosec: 34,
            },
            frame_id: "camera_color_optical_frame".into(),
        };
        let data = [1u8, 2, 3, 4, 5, 6];
        let img = Image {
            header: header.clone(),
            height: 1,
            width: 2,
            encoding: "rgb8",
            is_bigendian: false,
            step: 6,
            data: &data,
        };
        let mut buf = Vec::new();
        img.encode(&mut buf);
        assert_eq!(Image::decode(&buf).unwrap(), img);

        let info = sample_info(&header);
        info.encode(&mut buf);
        assert_eq!(CameraInfo::decode(&buf).unwrap(), info);

        let arr = Detection3DArray {
            header,
            detections: vec![Detection3D {
                class_id: "pallet".into(),
                score: 0.5,
                position: [1.0, 2.0, 3.0],
                orientation: [0.0, 0.0, 0.0, 1.0],
                size: [1.2, 0.8, 0.144],
                id: String::new(),
            }],
        };
        arr.encode(&mut buf);
        assert_eq!(Detection3DArray::decode(&buf).unwrap(), arr);
        // A payload cut anywhere is an error, never a panic.
        for cut in 0..buf.len() {
            assert!(Detection3DArray::decode(&buf[..cut]).is_err());
        }
    }

    proptest::proptest! {
        /// Any bytes after a valid header decode to a message or a typed error, never a panic,
        /// and never allocate beyond the payload (the sequence lengths are checked first).
        #[test]
        fn any_payload_decodes_or_is_refused(body in proptest::collection::vec(0u8..=255, 0..512)) {
            let mut payload = crate::ros2::cdr::CDR_LE.to_vec();
            payload.extend_from_slice(&body);
            let _ = Image::decode(&payload);
            let _ = CameraInfo::decode(&payload);
            if let Ok(arr) = Detection3DArray::decode(&payload) {
                let mut buf = Vec::new();
                arr.encode(&mut buf);
                proptest::prop_assert!(Detection3DArray::decode(&buf).is_ok());
            }
        }
    }

    fn unhex(s: &str) -> Vec<u8> {
        (0..s.len() / 2)
            .map(|i| u8::from_str_radix(&s[2 * i..2 * i + 2], 16).unwrap())
            .collect()
    }

    /// The bytes Python rosbags 0.11.9 serialises for the same messages
    /// (`scripts/ros2_fixtures.py` prints them).
    #[test]
    fn bytes_match_rosbags() {
        let header = Header {
            stamp: Time {
                sec: 12,
                nanosec: 34,
            },
            frame_id: "cam".into(),
        };
        let mut buf = Vec::new();
        let data = [1u8, 2, 3, 4, 5, 6];
        Image {
            header: header.clone(),
            height: 1,
            width: 2,
            encoding: "rgb8",
            is_bigendian: false,
            step: 6,
            data: &data,
        }
        .encode(&mut buf);
        assert_eq!(buf, unhex(IMAGE_HEX));

        let mut info = sample_info(&header);
        info.r[0] = 1.0;
        info.r[4] = 1.0;
        info.r[8] = 1.0;
        info.encode(&mut buf);
        assert_eq!(buf, unhex(INFO_HEX));
        assert_eq!(CameraInfo::decode(&unhex(INFO_HEX)).unwrap(), info);

        let arr = Detection3DArray {
            header,
            detections: vec![Detection3D {
                class_id: "pallet".into(),
                score: 0.5,
                position: [1.0, 2.0, 3.0],
                orientation: [0.0, 0.0, 0.0, 1.0],
                size: [1.2, 0.8, 0.144],
                id: "7".into(),
            }],
        };
        arr.encode(&mut buf);
        assert_eq!(buf, unhex(DETECTIONS_HEX));
    }

    const IMAGE_HEX: &str =
        "000100000c000000220000000400000063616d00010000000200000005000000726762380000000006000000\
             06000000010203040506";
    const INFO_HEX: &str = "000100000c000000220000000400000063616d00e0010000800200000a000000706c756d625f626f62000000\
             05000000000000009a9999999999b93f00000000000000000000000000000000000000000000000000000000\
             000000000000000000c082400000000000000000000000000000744000000000000000000000000000c88240\
             0000000000006e4000000000000000000000000000000000000000000000f03f000000000000f03f00000000\
             0000000000000000000000000000000000000000000000000000f03f00000000000000000000000000000000\
             0000000000000000000000000000f03f00000000000000000000000000000000000000000000000000000000\
             0000000000000000000000000000000000000000000000000000000000000000000000000000000000000000\
             0000000000000000000000000000000000000000000000000000000000000000000000000000000000000000\
             0000000001";
    const DETECTIONS_HEX: &str = "000100000c000000220000000400000063616d00010000000c000000220000000400000063616d0001000000\
             0700000070616c6c6574000000000000000000000000e03f000000000000f03f000000000000004000000000\
             00000840000000000000000000000000000000000000000000000000000000000000f03f0000000000000000\
             0000000000000000000000000000000000000000000000000000000000000000000000000000000000000000\
             0000000000000000000000000000000000000000000000000000000000000000000000000000000000000000\
             0000000000000000000000000000000000000000000000000000000000000000000000000000000000000000\
             0000000000000000000000000000000000000000000000000000000000000000000000000000000000000000\
             0000000000000000000000000000000000000000000000000000000000000000000000000000000000000000\
             0000000000000000000000000000000000000000000000000000000000000000000000000000000000000000\
             00000000000000000000000000000000000000000000f03f0000000000000040000000000000084000000000\
             0000000000000000000000000000000000000000000000000000f03f333333333333f33f9a9999999999e93f\
             3bdf4f8d976ec23f020000003700";
}
