//! `DaemonConfig::from_toml` on arbitrary text, and every accepted camera's settings compiled
//! as the daemon does at start: a typed error naming the key, never a panic. An accepted config
//! written back as TOML parses to itself.
#![no_main]

use hdf3d::daemon::config::DaemonConfig;
use hdf3d::detector::ground_truth::GroundTruthDetector;
use hdf3d::perception::Compiled;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(config) = DaemonConfig::from_toml(text) else {
        return;
    };
    let names = GroundTruthDetector::class_table(std::iter::empty::<String>());
    for camera in &config.cameras {
        let _ = Compiled::new(camera.settings.clone(), &names);
    }
    let written = toml::to_string(&config).expect("an accepted config serialises to TOML");
    let again = DaemonConfig::from_toml(&written).expect("a written config parses");
    assert_eq!(again, config);
});
