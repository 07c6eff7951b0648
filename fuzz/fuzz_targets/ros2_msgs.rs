//! ROS 2 CDR messages on arbitrary bytes (the first byte picks the message): `sensor_msgs/Image`
//! decoded and converted as colour and as depth, `sensor_msgs/CameraInfo` decoded and its
//! intrinsics checked, a colour + depth + info pair made a frame, `vision_msgs/Detection3DArray`
//! decoded, `tf2_msgs/TFMessage` decoded and its transforms put in a transform tree; a typed
//! error or a value, never a panic, and a decoded detection array or TF message encodes and
//! decodes to itself.
#![no_main]

use hdf3d::frame::CameraFrame;
use hdf3d::image::{DepthImage, RgbImage};
use hdf3d::pose::tf::TfTree;
use hdf3d::ros2::frames::{colour_into, decode_pair, depth_into, intrinsics};
use hdf3d::ros2::msgs::{CameraInfo, Detection3DArray, Image, TfMessage};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some((&which, payload)) = data.split_first() else {
        return;
    };
    match which % 5 {
        0 => {
            if let Ok(img) = Image::decode(payload) {
                let _ = colour_into(&img, &mut RgbImage::default());
                let _ = depth_into(&img, &mut DepthImage::default());
            }
        }
        1 => {
            if let Ok(info) = CameraInfo::decode(payload) {
                let _ = intrinsics(&info);
            }
        }
        2 => {
            // Thirds of the input as colour, depth and camera info.
            let n = payload.len() / 3;
            let (c, rest) = payload.split_at(n);
            let (d, i) = rest.split_at(n);
            let info = CameraInfo::decode(i).ok();
            let _ = decode_pair(c, d, info.as_ref(), &mut CameraFrame::default());
        }
        4 => {
            if let Ok(msg) = TfMessage::decode(payload) {
                // Bytes, not values: a NaN is not equal to itself.
                let (mut once, mut twice) = (Vec::new(), Vec::new());
                msg.encode(&mut once);
                TfMessage::decode(&once).unwrap().encode(&mut twice);
                assert_eq!(once, twice);
                let mut tree = TfTree::new();
                for t in &msg.transforms {
                    let h = &t.header;
                    let _ = tree.insert(
                        &h.frame_id,
                        &t.child_frame_id,
                        h.stamp.to_ns(),
                        t.translation,
                        t.rotation,
                    );
                    let _ = tree.lookup(&h.frame_id, &t.child_frame_id);
                }
            }
        }
        _ => {
            if let Ok(arr) = Detection3DArray::decode(payload) {
                let mut buf = Vec::new();
                arr.encode(&mut buf);
                let again = Detection3DArray::decode(&buf).expect("an encoded array decodes");
                // NaN scores and sizes are not equal to themselves: compare the bytes instead.
                let mut buf2 = Vec::new();
                again.encode(&mut buf2);
                assert_eq!(buf, buf2);
            }
        }
    }
});
