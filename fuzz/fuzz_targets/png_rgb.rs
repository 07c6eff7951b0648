//! An RGB image file of arbitrary bytes (PNG or JPEG, by content): read as `hdf3d detect` reads
//! its image (`read_rgb_image`, any size within the cap) and as a recording's frame (its size
//! checked against `camera.json` before decoding), then scored as `hdf3d eval` does. A typed
//! error or an image, never a panic or unbounded memory.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let root = hdf3d_fuzz::dataset_with("test/000001/rgb/000000.png", data);
    if let Ok(image) = hdf3d::recording::read_rgb_image(&root.join("test/000001/rgb/000000.png")) {
        assert_eq!(image.rgb.len(), image.width * image.height * 3);
    }
    hdf3d_fuzz::evaluate_dataset(root, data.len());
});
