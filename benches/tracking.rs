//! The tracker's cost per frame: 30 tracks of 5 classes moving at up to 1.5 m/s, each seen in
//! every frame with centimetre jitter (prediction, per-class optimal assignment, updates), and
//! 30 tracks with a third of them unseen each frame (lost and re-found), and 30 tracks of one
//! class (one 30 x 60 assignment instead of five small ones), and the first case with the
//! camera's view, as the daemon passes it (each track's last 2D box moved to where its predicted
//! centre projects before the overlap cue), and the first case with the fitted velocity
//! (`velocity_fit`, the daemon's default: a line through each track's last 16 surface points;
//! the other cases turn it off), and the first case with each
//! track's length axis held (`hold_length_axis`: every detection's prior allows either axis,
//! and half of them take the other one every other frame, so are turned back to their track's).
//! Issue 13 asks for at most 50 us per frame for 30 tracks.
//!
//! `cargo bench --bench tracking`

use criterion::{criterion_group, criterion_main, Criterion};
use hdf3d::geometry::{Intrinsics, Rigid};
use hdf3d::tracking::{LengthAxis, Measurement, Tracker, TrackerConfig, View};
use std::f64::consts::FRAC_PI_2;

fn scene(k: u64, n: usize, skip_every: usize, classes: usize, open: bool) -> Vec<Measurement> {
    let t = k as f64 * 0.1;
    (0..n)
        .filter(|&i| skip_every == 0 || !(i + k as usize).is_multiple_of(skip_every))
        .map(|i| {
            let lane = i as f64;
            let speed = 1.5 * ((i % 3) as f64 - 1.0);
            // A deterministic centimetre-scale jitter.
            let j = ((k as usize * 31 + i * 17) % 7) as f64 * 0.005;
            // With open axes, half the objects take the other axis every other frame.
            let quarter = open && i % 2 == 0 && k % 2 == 1;
            let center_m = [
                2.0 * lane - 30.0 + speed * t + j,
                0.0,
                3.0 + (i % 4) as f64 + j,
            ];
            Measurement {
                class_id: (i % classes) as u32,
                center_m,
                camera_m: [0.0; 3],
                yaw_rad: 0.1 * lane + if quarter { FRAC_PI_2 } else { 0.0 },
                // Length, height, width; a pallet's with open axes.
                size_m: match (open, quarter) {
                    (false, _) => [1.2, 0.8, 0.15],
                    (true, false) => [1.2, 0.15, 0.8],
                    (true, true) => [0.8, 0.15, 1.2],
                },
                // Boxes side by side, drifting with the object (the image-overlap cue's work).
                box_px: Some([
                    40.0 * lane + 10.0 * speed * t,
                    100.0,
                    40.0 * lane + 10.0 * speed * t + 36.0,
                    160.0,
                ]),
                axis: if open {
                    LengthAxis::Open { turnable: true }
                } else {
                    LengthAxis::Unknown
                },
                surface_m: center_m,
                surface: hdf3d::geometry::SurfacePoint::Median,
                points: 2000,
                cut_by_image: false,
                // Vehicles: with the fitted velocity, its direction is checked against the
                // length axis.
                motion: hdf3d::geometry::ClassMotion::Drives,
            }
        })
        .collect()
}

fn tracker(c: &mut Criterion) {
    let mut group = c.benchmark_group("tracking");
    // A VGA camera at the tracking frame's origin.
    let vga = View {
        camera_from_tracking: Rigid::IDENTITY,
        intrinsics: Intrinsics {
            fx: 525.0,
            fy: 525.0,
            cx: 319.5,
            cy: 239.5,
        },
        image_px: Some([640.0, 480.0]),
    };
    for (name, skip, classes, view, velocity_fit, hold) in [
        ("30_tracks_all_seen", 0, 5, None, false, false),
        ("30_tracks_a_third_unseen", 3, 5, None, false, false),
        ("30_tracks_one_class", 0, 1, None, false, false),
        (
            "30_tracks_all_seen_with_view",
            0,
            5,
            Some(&vga),
            false,
            false,
        ),
        ("30_tracks_all_seen_velocity_fit", 0, 5, None, true, false),
        ("30_tracks_all_seen_hold_axis", 0, 5, None, false, true),
    ] {
        let frames: Vec<Vec<Measurement>> = (0..2000)
            .map(|k| scene(k, 30, skip, classes, hold))
            .collect();
        let mut t = Tracker::new(TrackerConfig {
            velocity_fit,
            hold_length_axis: hold,
            ..Default::default()
        });
        let (mut out, mut ev) = (Vec::new(), Vec::new());
        // The perception core's side: a detection turned a quarter, its footprint swapped.
        let turned = |f: &[Measurement], j: usize| {
            f.get(j).map(|m| Measurement {
                yaw_rad: m.yaw_rad + FRAC_PI_2,
                size_m: [m.size_m[2], m.size_m[1], m.size_m[0]],
                axis: LengthAxis::Open { turnable: false },
                ..*m
            })
        };
        // Warm: the tracks exist and are confirmed.
        for (k, f) in frames.iter().enumerate().take(10) {
            let time = k as u64 * 100_000_000;
            t.update_turning(0, time, view, f, &mut |j| turned(f, j), &mut out, &mut ev);
        }
        let mut k = 10u64;
        group.bench_function(name, |b| {
            b.iter(|| {
                let f = &frames[(k % 2000) as usize];
                // Time runs on; every 200 s the objects jump back to their start (new tracks).
                let time = k * 100_000_000;
                t.update_turning(0, time, view, f, &mut |j| turned(f, j), &mut out, &mut ev);
                k += 1;
                out.len()
            })
        });
    }
    group.finish();
}

criterion_group!(benches, tracker);
criterion_main!(benches);
