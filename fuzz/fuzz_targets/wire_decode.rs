//! `wire::decode_frame` on arbitrary bytes: a typed error or a frame, never a panic. A decoded
//! frame the encoder can represent encodes and decodes to itself (point counts saturated at
//! `MAX_POINT_COUNT`, as the encoder documents; the up vector within one of its quanta: the
//! decoder scales an `up_e4` within 1 % of unit length to unit length, and that vector's
//! components need not round to the codes it came from).
#![no_main]

use hdf3d::wire::{decode_frame, frame_to_wire, FrameEncoder, MAX_POINT_COUNT, UP_SCALE};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(frame) = decode_frame(data) else {
        return;
    };
    // The decoder takes any class id, pixel, centre and size the schema allows; the encoder
    // refuses those outside its documented ranges.
    if frame_to_wire(&frame).is_err() {
        return;
    }
    let mut encoder = FrameEncoder::new();
    let bytes = encoder.encode(&frame).to_vec();
    assert!(
        encoder.last_skipped.is_empty(),
        "{:?}",
        encoder.last_skipped
    );
    let mut again = decode_frame(&bytes).expect("an encoded frame decodes");
    let mut expected = frame;
    for (d, a) in expected.detections.iter_mut().zip(&mut again.detections) {
        d.pose.points = d.pose.points.min(MAX_POINT_COUNT as usize);
        // One quantum, and the renormalisation's own rounding.
        let close = d
            .pose
            .up
            .iter()
            .zip(&a.pose.up)
            .all(|(x, y)| (x - y).abs() <= 1.5 / UP_SCALE);
        assert!(close, "up {:?} came back as {:?}", d.pose.up, a.pose.up);
        a.pose.up = d.pose.up;
    }
    assert_eq!(again, expected);
});
