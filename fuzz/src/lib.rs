//! Helpers shared by the fuzz targets: a scratch copy of the committed BOP fixture
//! (`tests/data/bop_small`) in which a target replaces one file with its input, and the walk
//! over that dataset that `hdf3d eval` does (every frame, mask and ground-truth box read and
//! scored).
//!
//! The scratch copy is made once per fuzzing process, in `hdf3d-fuzz-PID` under
//! `$HDF3D_FUZZ_SCRATCH` (`scripts/fuzz.sh` points it at a directory it removes when done) or
//! else the system's temporary directory.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use hdf3d::eval::tracks::TrackEval;
use hdf3d::eval::{evaluate, EvalConfig, Selection};
use hdf3d::geometry::floor::RansacParams;
use hdf3d::geometry::PoseMode;
use hdf3d::perception::Settings;
use hdf3d::recording::Dataset;
use hdf3d::tracking::TrackerConfig;

/// The committed fixture the scratch copies start from.
pub fn fixture_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/bop_small")
}

fn copy_dir(from: &Path, to: &Path) -> std::io::Result<()> {
    std::fs::create_dir_all(to)?;
    for entry in std::fs::read_dir(from)? {
        let entry = entry?;
        let target = to.join(entry.file_name());
        if entry.file_type()?.is_dir() {
            copy_dir(&entry.path(), &target)?;
        } else {
            std::fs::copy(entry.path(), target)?;
        }
    }
    Ok(())
}

/// This process's scratch copy of the fixture.
fn scratch() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let base = std::env::var_os("HDF3D_FUZZ_SCRATCH")
            .map(PathBuf::from)
            .unwrap_or_else(std::env::temp_dir);
        let dir = base.join(format!("hdf3d-fuzz-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        copy_dir(&fixture_dir(), &dir).expect("copy the BOP fixture into a scratch directory");
        dir
    })
}

/// The scratch dataset with `relative` (a path inside the fixture, such as
/// `test/000001/scene_gt.json`) holding `data`; every other file is the fixture's.
pub fn dataset_with(relative: &str, data: &[u8]) -> &'static Path {
    let root = scratch();
    std::fs::write(root.join(relative), data)
        .expect("write the fuzz input into the scratch dataset");
    root
}

/// What `hdf3d eval --boxes gt` does with a dataset: opens it, reads every frame of every
/// scene with its masks and ground truth, filters and scores each instance. Errors are the
/// expected outcome for most inputs; only a panic, an abort or unbounded memory is a failure.
/// `pick` chooses the pose mode (modulo 3: paper, oriented, amodal; all three are exercised
/// across inputs). With the amodal pose, the daemon's default, the frames' detections are also
/// tracked and scored as `eval --tracks` does.
pub fn evaluate_dataset(root: &Path, pick: usize) {
    let Ok(dataset) = Dataset::open(root) else {
        return;
    };
    let pose = match pick % 3 {
        0 => PoseMode::Paper,
        1 => PoseMode::Oriented,
        _ => PoseMode::Amodal,
    };
    let config = EvalConfig {
        selection: Selection::default(),
        settings: Settings {
            pose,
            min_score: 0.0,
            ..Settings::default()
        },
        ransac: RansacParams::default(),
        dump_masks: None,
    };
    let mut tracks = (pose == PoseMode::Amodal).then(|| {
        TrackEval::new(
            TrackerConfig::default(),
            None,
            config.settings.mounting.base_from_optical(),
        )
    });
    let _ = evaluate(&dataset, &config, tracks.as_mut(), |_, _| Ok(()));
}
