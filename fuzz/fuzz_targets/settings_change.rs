//! A remote config change as the daemon's config queryable receives it: arbitrary payload
//! bytes parsed as JSON, merged into the current settings (`Settings::apply_change`) and
//! compiled. A typed error naming the field, never a panic; an accepted change leaves valid
//! settings that survive their own JSON round trip, and applying them again as a change is a
//! no-op.
#![no_main]

use hdf3d::detector::ground_truth::GroundTruthDetector;
use hdf3d::perception::{Compiled, Settings};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(change) = serde_json::from_slice::<serde_json::Value>(data) else {
        return;
    };
    let names = GroundTruthDetector::class_table(std::iter::empty::<String>());
    let current = Settings::default();
    let _ = current.apply_change(&change, None);
    let Ok(next) = current.apply_change(&change, Some(&names)) else {
        return;
    };
    next.validate(Some(&names))
        .expect("accepted settings are valid");
    let _ = Compiled::new(next.clone(), &names);
    let as_json = serde_json::to_value(&next).expect("settings serialise");
    let back: Settings = serde_json::from_value(as_json.clone()).expect("settings deserialise");
    assert_eq!(back, next);
    let same = next
        .apply_change(&as_json, Some(&names))
        .expect("settings applied to themselves are accepted");
    assert_eq!(same, next);
});
