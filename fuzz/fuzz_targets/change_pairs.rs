//! `hdf3d config set` arguments: arbitrary text split into `key=value` pairs (one a line),
//! turned into a change (`change_from_pairs`) and applied to the default settings. A typed
//! error, never a panic.
#![no_main]

use hdf3d::detector::ground_truth::GroundTruthDetector;
use hdf3d::perception::{change_from_pairs, Settings};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let pairs: Vec<&str> = text.lines().collect();
    let Ok(change) = change_from_pairs(&pairs) else {
        return;
    };
    assert!(change.is_object());
    let names = GroundTruthDetector::class_table(std::iter::empty::<String>());
    let _ = Settings::default().apply_change(&change, Some(&names));
});
