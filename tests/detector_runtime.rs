//! Loading the ONNX Runtime library: every bad library is a typed error, never a panic, and the
//! real library (ORT_DYLIB_PATH, as `make test` sets it) then loads. One test function, because
//! the library is loaded once per process and the failures must be tried before it is.

use std::path::{Path, PathBuf};
use std::process::Command;

use hdf3d::detector::runtime::{environment, RuntimeError};
use hdf3d::detector::yolo::{YoloConfig, YoloDetector};
use hdf3d::detector::DetectorError;

fn ort_library() -> PathBuf {
    let path = std::env::var_os("ORT_DYLIB_PATH").expect(
        "ORT_DYLIB_PATH is not set: these tests run against the real ONNX Runtime library; \
         run `make test` or export ORT_DYLIB_PATH=$(scripts/fetch-ort.sh)",
    );
    PathBuf::from(path)
}

/// Compiles tests/fixtures/fake_ort.c into a shared library.
fn fake_library(dir: &Path, old: bool) -> PathBuf {
    let out = dir.join(if old {
        "libfake_old_ort.so"
    } else {
        "libnot_ort.so"
    });
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/fake_ort.c");
    let mut cmd = Command::new(std::env::var("CC").unwrap_or_else(|_| "cc".into()));
    cmd.args(["-shared", "-fPIC", "-o"]).arg(&out).arg(&src);
    if old {
        cmd.arg("-DOLD");
    }
    let status = cmd
        .status()
        .expect("a C compiler (cc) is needed to build the fake library");
    assert!(status.success(), "cc failed on {}", src.display());
    out
}

#[test]
fn bad_libraries_are_typed_errors_then_the_real_one_loads() {
    let real = ort_library();
    let dir = tempfile::tempdir().unwrap();

    let missing = dir.path().join("libonnxruntime.so.1.32.0");
    assert_eq!(
        environment(Some(&missing)).unwrap_err(),
        RuntimeError::LibraryMissing {
            path: missing.clone()
        }
    );

    let text = dir.path().join("libonnxruntime.so");
    std::fs::write(&text, "not a shared library").unwrap();
    let e = environment(Some(&text)).unwrap_err();
    assert!(matches!(e, RuntimeError::NotLoadable { .. }), "{e:?}");
    assert!(e.to_string().contains("libonnxruntime.so"), "{e}");

    let not_ort = fake_library(dir.path(), false);
    let e = environment(Some(&not_ort)).unwrap_err();
    assert!(matches!(e, RuntimeError::NotOnnxRuntime { .. }), "{e:?}");

    let old = fake_library(dir.path(), true);
    let e = environment(Some(&old)).unwrap_err();
    match &e {
        RuntimeError::TooOld { version, .. } => assert_eq!(version, "1.20.0"),
        other => panic!("expected TooOld, got {other:?}"),
    }
    assert!(e.to_string().contains("1.31"), "{e}");

    // Through the detector: the error names the library.
    let mut config =
        YoloConfig::new(Path::new(env!("CARGO_MANIFEST_DIR")).join("models/tiny-detect.onnx"));
    config.runtime.library = Some(old.clone());
    match YoloDetector::new(&config) {
        Err(DetectorError::Library(RuntimeError::TooOld { .. })) => {}
        other => panic!("expected a TooOld library error, got {other:?}"),
    }

    // The real library loads, twice (same environment), and a second, different one is refused.
    environment(Some(&real)).unwrap();
    environment(Some(&real)).unwrap();
    let e = environment(Some(&old)).unwrap_err();
    assert!(matches!(e, RuntimeError::AlreadyLoaded { .. }), "{e:?}");
    config.runtime.library = Some(real);
    YoloDetector::new(&config).unwrap();
}
