//! `hdf3d synth` on the command line: it writes a data set, and refuses bad arguments with a
//! message naming the argument.

use std::process::Command;

fn synth(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_hdf3d"))
        .arg("synth")
        .args(args)
        .env("RUST_LOG", "warn")
        .output()
        .expect("run hdf3d");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn writes_a_small_data_set() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("set");
    let d = dir.to_str().unwrap();
    let (ok, stdout, stderr) = synth(&[
        "--out", d, "--scenes", "1", "--images", "2", "--seed", "5", "--sensor", "stereo",
        "--width", "96", "--height", "64",
    ]);
    assert!(ok, "{stderr}");
    assert!(stdout.contains("wrote 2 images"), "{stdout}");
    for f in [
        "classes.json",
        "models_info.json",
        "camera.json",
        "test/000001/scene_camera.json",
        "test/000001/scene_gt.json",
        "test/000001/scene_gt_info.json",
        "test/000001/rgb/000000.png",
        "test/000001/depth/000001.png",
        "test/000001/mask_visib/000000_000000.png",
    ] {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
}

#[test]
fn refuses_bad_arguments_clearly() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().to_str().unwrap();
    let cases: [(&[&str], &str); 8] = [
        (&["--out", d, "--min-visib-fract", "1.5"], "min-visib-fract"),
        (&["--out", d, "--min-visib-px=-1"], "--min-visib-px"),
        (&["--out", d, "--scenes", "0"], "--scenes"),
        (&["--out", d, "--images=-3"], "--images"),
        (&["--out", d, "--sensor", "lidar"], "lidar"),
        (&["--out", d, "--width", "8"], "--width"),
        (&["--out", d, "--height", "abc"], "--height"),
        (&["--scenes", "1"], "--out"),
    ];
    for (args, needle) in cases {
        let (ok, _, stderr) = synth(args);
        assert!(!ok, "{args:?} was accepted");
        assert!(stderr.contains(needle), "{args:?}: {stderr}");
    }
    // A file where the output directory should be.
    let file = tmp.path().join("plain-file");
    std::fs::write(&file, b"x").unwrap();
    let (ok, _, stderr) = synth(&["--out", file.to_str().unwrap(), "--images", "1"]);
    assert!(!ok);
    assert!(stderr.contains("plain-file"), "{stderr}");
}
