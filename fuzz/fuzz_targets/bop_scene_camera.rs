//! `test/000001/scene_camera.json` of a BOP recording replaced by arbitrary bytes, then the dataset read and scored as
//! `hdf3d eval --boxes gt` does: a typed error or a report, never a panic or unbounded memory.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let root = hdf3d_fuzz::dataset_with("test/000001/scene_camera.json", data);
    hdf3d_fuzz::evaluate_dataset(root, data.len());
});
