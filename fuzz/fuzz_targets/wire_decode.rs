//! `wire::decode_frame` on arbitrary bytes: a typed error or a frame, never a panic. A decoded
//! frame the encoder can represent encodes and decodes to itself (point counts saturated at
//! `MAX_POINT_COUNT`, as the encoder documents).
#![no_main]

use hdf3d::wire::{decode_frame, frame_to_wire, FrameEncoder, MAX_POINT_COUNT};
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
    let again = decode_frame(&bytes).expect("an encoded frame decodes");
    let mut expected = frame;
    for d in &mut expected.detections {
        d.pose.points = d.pose.points.min(MAX_POINT_COUNT as usize);
    }
    assert_eq!(again, expected);
});
