//! The two scene families of `hdf3d synth`, read back through the BOP reader:
//! - the `aisle` family's bytes are pinned: a tiny set per sensor hashes to the values recorded
//!   below, which were made with the generator before families existed (commit abee550):
//!
//!   ```text
//!   hdf3d synth --out DIR --scenes 1 --images 2 --seed 1 --width 64 --height 48 --sensor S
//!   cd DIR && find . -type f -printf '%P\n' | LC_ALL=C sort | xargs sha256sum | sha256sum
//!   ```
//!
//!   (the default label policy, which at 64 x 48 is 4 visible pixels and 10 % visible). The README
//!   tables and `scripts/synth-tables.sh` depend on these bytes: if this test fails, the
//!   `aisle` output moved;
//! - a `staging` set lists obj_ids 1-19, every one named by its LOCO class, with its standard
//!   box in `models_info.json`; its ground-truth boxes are those sizes.

mod files_common;

use std::path::Path;

use hdf3d::recording::Dataset;
use hdf3d::synth::model::{ModelKind, STANDARD_SIZES};
use hdf3d::synth::{write_family_dataset, Family, LabelPolicy, SensorKind, SynthConfig};

/// SHA-256 (FIPS 180-4), enough for pinning a few kilobytes in a test.
fn sha256(data: &[u8]) -> [u8; 32] {
    const K: [u32; 64] = [
        0x428a2f98, 0x71374491, 0xb5c0fbcf, 0xe9b5dba5, 0x3956c25b, 0x59f111f1, 0x923f82a4,
        0xab1c5ed5, 0xd807aa98, 0x12835b01, 0x243185be, 0x550c7dc3, 0x72be5d74, 0x80deb1fe,
        0x9bdc06a7, 0xc19bf174, 0xe49b69c1, 0xefbe4786, 0x0fc19dc6, 0x240ca1cc, 0x2de92c6f,
        0x4a7484aa, 0x5cb0a9dc, 0x76f988da, 0x983e5152, 0xa831c66d, 0xb00327c8, 0xbf597fc7,
        0xc6e00bf3, 0xd5a79147, 0x06ca6351, 0x14292967, 0x27b70a85, 0x2e1b2138, 0x4d2c6dfc,
        0x53380d13, 0x650a7354, 0x766a0abb, 0x81c2c92e, 0x92722c85, 0xa2bfe8a1, 0xa81a664b,
        0xc24b8b70, 0xc76c51a3, 0xd192e819, 0xd6990624, 0xf40e3585, 0x106aa070, 0x19a4c116,
        0x1e376c08, 0x2748774c, 0x34b0bcb5, 0x391c0cb3, 0x4ed8aa4a, 0x5b9cca4f, 0x682e6ff3,
        0x748f82ee, 0x78a5636f, 0x84c87814, 0x8cc70208, 0x90befffa, 0xa4506ceb, 0xbef9a3f7,
        0xc67178f2,
    ];
    let mut h: [u32; 8] = [
        0x6a09e667, 0xbb67ae85, 0x3c6ef372, 0xa54ff53a, 0x510e527f, 0x9b05688c, 0x1f83d9ab,
        0x5be0cd19,
    ];
    let mut msg = data.to_vec();
    msg.push(0x80);
    while msg.len() % 64 != 56 {
        msg.push(0);
    }
    msg.extend_from_slice(&((data.len() as u64) * 8).to_be_bytes());
    for block in msg.chunks(64) {
        let mut w = [0u32; 64];
        for i in 0..16 {
            w[i] = u32::from_be_bytes([
                block[4 * i],
                block[4 * i + 1],
                block[4 * i + 2],
                block[4 * i + 3],
            ]);
        }
        for i in 16..64 {
            let s0 = w[i - 15].rotate_right(7) ^ w[i - 15].rotate_right(18) ^ (w[i - 15] >> 3);
            let s1 = w[i - 2].rotate_right(17) ^ w[i - 2].rotate_right(19) ^ (w[i - 2] >> 10);
            w[i] = w[i - 16]
                .wrapping_add(s0)
                .wrapping_add(w[i - 7])
                .wrapping_add(s1);
        }
        let [mut a, mut b, mut c, mut d, mut e, mut f, mut g, mut hh] = h;
        for i in 0..64 {
            let s1 = e.rotate_right(6) ^ e.rotate_right(11) ^ e.rotate_right(25);
            let ch = (e & f) ^ (!e & g);
            let t1 = hh
                .wrapping_add(s1)
                .wrapping_add(ch)
                .wrapping_add(K[i])
                .wrapping_add(w[i]);
            let s0 = a.rotate_right(2) ^ a.rotate_right(13) ^ a.rotate_right(22);
            let maj = (a & b) ^ (a & c) ^ (b & c);
            let t2 = s0.wrapping_add(maj);
            hh = g;
            g = f;
            f = e;
            e = d.wrapping_add(t1);
            d = c;
            c = b;
            b = a;
            a = t1.wrapping_add(t2);
        }
        for (x, y) in h.iter_mut().zip([a, b, c, d, e, f, g, hh]) {
            *x = x.wrapping_add(y);
        }
    }
    let mut out = [0u8; 32];
    for (i, v) in h.iter().enumerate() {
        out[4 * i..4 * i + 4].copy_from_slice(&v.to_be_bytes());
    }
    out
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// `find . -type f -printf '%P\n' | LC_ALL=C sort | xargs sha256sum | sha256sum` of `dir`.
fn tree_hash(dir: &Path) -> String {
    let files = files_common::tree(dir);
    let listing: String = files
        .iter()
        .map(|(name, bytes)| format!("{}  {name}\n", hex(&sha256(bytes))))
        .collect();
    hex(&sha256(listing.as_bytes()))
}

/// `text` (serde_json's pretty printing) without our tracking extension fields (`inst_id`,
/// `vel_w_mps`, `time_s`, each the last fields of their object): the bytes from before they
/// existed.
fn without_extensions(text: &str) -> String {
    let mut kept: Vec<&str> = Vec::new();
    let mut lines = text.split('\n');
    let mut dropped = false;
    while let Some(line) = lines.next() {
        let t = line.trim_start();
        if t.starts_with("\"inst_id\":") || t.starts_with("\"time_s\":") {
            dropped = true;
            continue;
        }
        if t.starts_with("\"vel_w_mps\":") {
            for inner in lines.by_ref() {
                if inner.trim_start().starts_with(']') {
                    break;
                }
            }
            dropped = true;
            continue;
        }
        if dropped {
            // The field before the dropped ones is now the object's last: no comma.
            if let Some(last) = kept.last_mut() {
                *last = last.strip_suffix(',').unwrap_or(last);
            }
            dropped = false;
        }
        kept.push(line);
    }
    kept.join("\n")
}

/// [`tree_hash`] of `dir` with its JSON files [`without_extensions`].
fn tree_hash_without_extensions(dir: &Path) -> String {
    let files = files_common::tree(dir);
    let listing: String = files
        .iter()
        .map(|(name, bytes)| {
            let bytes = if name.ends_with(".json") {
                without_extensions(std::str::from_utf8(bytes).unwrap()).into_bytes()
            } else {
                bytes.clone()
            };
            format!("{}  {name}\n", hex(&sha256(&bytes)))
        })
        .collect();
    hex(&sha256(listing.as_bytes()))
}

fn tiny(out: &Path, sensor: SensorKind) -> SynthConfig {
    SynthConfig {
        out: out.to_path_buf(),
        scenes: 1,
        images_per_scene: 2,
        seed: 1,
        sensor,
        width: 64,
        height: 48,
        labels: LabelPolicy::default_for(64, 48),
        motion: Default::default(),
    }
}

#[test]
fn sha256_matches_the_standard_vectors() {
    assert_eq!(
        hex(&sha256(b"abc")),
        "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
    );
    assert_eq!(
        hex(&sha256(&[b'a'; 1000])),
        "41edece42d63e8d9bf515a9ba6932e1c20cbc9f5a5d134645adb5db1b9737ea3"
    );
}

#[test]
fn aisle_output_is_byte_identical_to_before_families() {
    let pinned = [
        (
            SensorKind::Ideal,
            "3bcc71dfdec5af076cb5a0fb9aaff6fb3e0d96090e99107bba2e06fd405b9ac7",
        ),
        (
            SensorKind::Kinect,
            "c53602bb8a811c6ebfecc7d1a203c3b74c7215760d7ad71480501be3d5a34ec2",
        ),
        (
            SensorKind::Stereo,
            "1bdc1dc46c902eaa09ce502f1e25445b7591aed06033891726b154928944d93d",
        ),
    ];
    for (sensor, want) in pinned {
        let tmp = tempfile::tempdir().unwrap();
        let cfg = tiny(tmp.path(), sensor);
        // `write_dataset` is the aisle family; both entry points write the same bytes.
        hdf3d::synth::write_dataset(&cfg).unwrap();
        // Images, masks and BOP's own fields as before the tracking fields were added.
        assert_eq!(tree_hash_without_extensions(tmp.path()), want, "{sensor:?}");
        let tmp2 = tempfile::tempdir().unwrap();
        write_family_dataset(&tiny(tmp2.path(), sensor), Family::Aisle).unwrap();
        assert_eq!(tree_hash(tmp2.path()), tree_hash(tmp.path()), "{sensor:?}");
    }
}

#[test]
fn staging_sets_name_every_size_by_its_class_and_state_its_box() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = SynthConfig {
        out: tmp.path().to_path_buf(),
        scenes: 2,
        images_per_scene: 3,
        seed: 5,
        sensor: SensorKind::Ideal,
        width: 160,
        height: 120,
        labels: LabelPolicy::default_for(160, 120),
        motion: Default::default(),
    };
    let summary = write_family_dataset(&cfg, Family::Staging).unwrap();
    assert_eq!(summary.images, 6);
    assert!(summary.instances > 10, "{summary:?}");
    let ds = Dataset::open(tmp.path()).unwrap();
    assert_eq!(ds.classes().len(), 19);
    let info = ds.models_info().expect("models_info.json");
    for kind in ModelKind::ALL {
        assert_eq!(ds.class_name(kind.obj_id()), Some(kind.class_name()));
        let (_, size) = kind.model_box();
        let got = info[&kind.obj_id()].size_mm;
        for i in 0..3 {
            assert!((got[i] - size[i] * 1000.0).abs() < 1e-3, "{kind:?} {got:?}");
        }
    }
    for (kind, want) in STANDARD_SIZES {
        let got = info[&kind.obj_id()].size_mm;
        for i in 0..3 {
            assert!((got[i] - want[i] * 1000.0).abs() < 1.0, "{kind:?} {got:?}");
        }
    }
    // The aisle family's table is unchanged: obj_ids 1-7 only.
    let tmp_a = tempfile::tempdir().unwrap();
    write_family_dataset(&tiny(tmp_a.path(), SensorKind::Ideal), Family::Aisle).unwrap();
    let aisle = Dataset::open(tmp_a.path()).unwrap();
    assert_eq!(
        aisle.classes().keys().copied().collect::<Vec<_>>(),
        (1..=7).collect::<Vec<_>>()
    );
}

#[test]
fn staging_same_seed_same_bytes_other_seed_other_bytes() {
    let dirs = [
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
    ];
    for (d, seed) in dirs.iter().zip([2, 2, 3]) {
        let mut cfg = tiny(d.path(), SensorKind::Stereo);
        cfg.seed = seed;
        write_family_dataset(&cfg, Family::Staging).unwrap();
    }
    let [a, b, c] = dirs.each_ref().map(|d| tree_hash(d.path()));
    assert_eq!(a, b);
    assert_ne!(a, c);
    // Nor is a staging set the aisle set of the same seed.
    let d = tempfile::tempdir().unwrap();
    let mut cfg = tiny(d.path(), SensorKind::Stereo);
    cfg.seed = 2;
    write_family_dataset(&cfg, Family::Aisle).unwrap();
    assert_ne!(a, tree_hash(d.path()));
}
