//! Perception-core speed (filter + pose, through `Perception::process`, the daemon's and eval's
//! code) on realistic crops of a generated 640 x 480 frame: a level camera 1 m above a floor, a
//! back wall at 9 m, and ten box-shaped objects (some yawed) at 1.5-7 m, with sensor-like noise
//! and holes, as raw 16-bit millimetres like a depth camera or a BOP depth PNG gives them (and
//! the same frame as `f32` metres, the ROS `32FC1` / ZED type). The `masked` rows give each
//! detection its object's silhouette in the box, as a segmentation model's mask (the daemon's
//! `roi = "mask"` with the shipped model).
//!
//! Goals (issue 8): filter + paper pose <= 50 us for a 200 x 150 box, <= 0.5 ms for the full
//! frame with 10 boxes, on one core; (issue 9) the amodal pose at most 2x the paper pose (and
//! what the depth gate adds to it: `_gate`). Run:
//! `cargo bench --bench filter`. The ratio against the
//! NumPy reference on the same crops is `scripts/bench-vs-numpy.sh`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use hdf3d::detections::{BoxMask, Detection2D};
use hdf3d::detector::LOCO_CLASSES;
use hdf3d::frame::CameraFrame;
use hdf3d::geometry::{Intrinsics, PoseMode, SurfacePoint};
use hdf3d::hdf::HdfParams;
use hdf3d::image::{DepthImage, PixelBox};
use hdf3d::perception::{Compiled, DepthGate, Perception, Settings};

const W: usize = 640;
const H: usize = 480;

fn intrinsics() -> Intrinsics {
    Intrinsics {
        fx: 525.0,
        fy: 525.0,
        cx: 319.5,
        cy: 239.5,
    }
}

/// Deterministic pseudo-random numbers (xorshift), uniform in [0, 1).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A box object standing on the floor: centre (x, z) on the floor, size (length, height,
/// width), yaw about Y.
struct Object {
    x: f64,
    z: f64,
    length: f64,
    height: f64,
    width: f64,
    yaw: f64,
}

const CAMERA_HEIGHT: f64 = 1.0;
const WALL_Z: f64 = 9.0;

fn objects() -> Vec<Object> {
    let spec = [
        (-1.2, 2.0, 1.2, 0.15, 0.8, 0.0), // pallet
        (0.6, 2.4, 0.6, 0.4, 0.4, 0.3),   // small load carrier
        (2.0, 3.5, 1.2, 1.0, 0.8, -0.4),  // stillage
        (-2.5, 4.0, 2.0, 2.1, 1.0, 0.2),  // forklift-sized box
        (0.0, 5.0, 1.2, 0.15, 0.8, 0.6),  // pallet
        (3.5, 6.0, 1.5, 1.2, 0.6, 0.0),   // pallet truck-sized box
        (-0.9, 3.0, 0.4, 0.3, 0.3, -0.8), // small carrier
        (1.4, 1.6, 0.5, 0.5, 0.5, 0.1),   // near carrier
        (-3.5, 6.5, 1.2, 1.5, 0.8, 0.0),  // stacked pallets
        (0.8, 7.0, 1.2, 1.0, 0.8, -0.2),  // stillage far
    ];
    spec.iter()
        .map(|&(x, z, length, height, width, yaw)| Object {
            x,
            z,
            length,
            height,
            width,
            yaw,
        })
        .collect()
}

/// Ray-casts the scene: floor at Y = +CAMERA_HEIGHT (Y points down), wall at Z = WALL_Z, boxes.
/// With it, which object each pixel sees (its index + 1; 0 for the floor or the wall).
fn render(objects: &[Object]) -> (DepthImage, Vec<u8>) {
    let k = intrinsics();
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let mut raw = vec![0u16; W * H];
    let mut seen = vec![0u8; W * H];
    for v in 0..H {
        for u in 0..W {
            let (dx, dy) = ((u as f64 - k.cx) / k.fx, (v as f64 - k.cy) / k.fy);
            // Ray (dx, dy, 1) * z.
            let mut z = WALL_Z;
            if dy > 0.0 {
                z = z.min(CAMERA_HEIGHT / dy);
            }
            for (id, o) in (1u8..).zip(objects) {
                // Slab test in the box's frame: X-Z rotated by -yaw, Y from floor up.
                let (c, s) = (o.yaw.cos(), o.yaw.sin());
                let (ox, oz) = (-o.x, -o.z);
                let (rx0, rz0) = (ox * c + oz * s, -ox * s + oz * c);
                let (rdx, rdz) = (dx * c + s, -dx * s + c);
                let mut t0: f64 = 0.0;
                let mut t1 = f64::INFINITY;
                for (p0, d, half) in [(rx0, rdx, o.length / 2.0), (rz0, rdz, o.width / 2.0)] {
                    if d.abs() < 1e-12 {
                        if p0.abs() > half {
                            t1 = -1.0;
                        }
                    } else {
                        let (a, b) = ((-half - p0) / d, (half - p0) / d);
                        t0 = t0.max(a.min(b));
                        t1 = t1.min(a.max(b));
                    }
                }
                let (y_top, y_bottom) = (CAMERA_HEIGHT - o.height, CAMERA_HEIGHT);
                if dy.abs() > 1e-12 {
                    let (a, b) = (y_top / dy, y_bottom / dy);
                    t0 = t0.max(a.min(b));
                    t1 = t1.min(a.max(b));
                } else if !(y_top..=y_bottom).contains(&0.0) {
                    t1 = -1.0;
                }
                if t0 <= t1 && t0 > 0.0 && t0 < z {
                    z = t0;
                    seen[v * W + u] = id;
                }
            }
            // Noise growing with distance, holes, millimetre quantisation.
            let noisy = z * (1.0 + 0.002 * z * (rng.next() - 0.5));
            let hole = rng.next() < 0.02;
            raw[v * W + u] = if hole {
                0
            } else {
                (noisy * 1000.0).round().clamp(1.0, 65535.0) as u16
            };
        }
    }
    let depth = DepthImage::from_raw_u16(W, H, raw, 1.0).expect("a 640 x 480 frame");
    (depth, seen)
}

/// The objects' 2D boxes, padded by 8 pixels like a detector's, clipped to the image.
fn boxes(objects: &[Object]) -> Vec<PixelBox> {
    let k = intrinsics();
    objects
        .iter()
        .filter_map(|o| {
            let (c, s) = (o.yaw.cos(), o.yaw.sin());
            let (mut u0, mut v0, mut u1, mut v1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
            for (a, b) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                let x = o.x + a * o.length / 2.0 * c - b * o.width / 2.0 * s;
                let z = o.z + a * o.length / 2.0 * s + b * o.width / 2.0 * c;
                for y in [CAMERA_HEIGHT - o.height, CAMERA_HEIGHT] {
                    let (u, v) = k.project([x, y, z])?;
                    u0 = u0.min(u);
                    v0 = v0.min(v);
                    u1 = u1.max(u);
                    v1 = v1.max(v);
                }
            }
            PixelBox::from_corners_clipped(
                u0 as i64 - 8,
                v0 as i64 - 8,
                u1 as i64 + 8,
                v1 as i64 + 8,
                W,
                H,
            )
        })
        .collect()
}

/// A 200 x 150 box around the forklift-sized box (half of its pixels), the small carrier
/// before it and the floor.
fn box_200x150() -> PixelBox {
    PixelBox {
        x1: 20,
        y1: 250,
        x2: 219,
        y2: 399,
    }
}

/// `detections`, each with the silhouette of object `ids[i]` (its index + 1 in `seen`, the
/// renderer's) inside its box as its mask; those it hides wholly (a segmenter would not see
/// them) left out.
fn masked(detections: &[Detection2D], ids: &[u8], seen: &[u8]) -> Vec<Detection2D> {
    detections
        .iter()
        .zip(ids)
        .filter_map(|(d, &id)| {
            let b = d.bbox;
            let data: Vec<u8> = (b.y1..=b.y2)
                .flat_map(|v| seen[v * W + b.x1..=v * W + b.x2].iter())
                .map(|&s| if s == id { 255 } else { 0 })
                .collect();
            data.contains(&255).then(|| Detection2D {
                mask: Some(BoxMask { data }),
                ..d.clone()
            })
        })
        .collect()
}

/// The boxes as a detector's detections (class 0, score 1).
fn detections(boxes: &[PixelBox]) -> Vec<Detection2D> {
    boxes
        .iter()
        .map(|&bbox| Detection2D {
            class_id: 0,
            score: 1.0,
            box_xyxy: [0.0; 4],
            bbox,
            mask: None,
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let objs = objects();
    let (depth, seen) = render(&objs);
    let all = boxes(&objs);
    assert_eq!(all.len(), 10, "every object is in view");
    let crop = box_200x150();
    assert_eq!((crop.width(), crop.height()), (200, 150));
    let pixels: usize = all.iter().map(PixelBox::area).sum();
    eprintln!(
        "full frame: 10 boxes, {pixels} pixels ({:.0} % of the frame); box sizes {:?}",
        100.0 * pixels as f64 / (W * H) as f64,
        all.iter()
            .map(|b| (b.width(), b.height()))
            .collect::<Vec<_>>()
    );
    let raw_frame = CameraFrame {
        depth: depth.clone(),
        intrinsics: Some(intrinsics()),
        ..CameraFrame::default()
    };
    let metres: Vec<f32> = depth.to_metres().into_iter().map(|m| m as f32).collect();
    let metric_frame = CameraFrame {
        depth: DepthImage::from_metres(W, H, metres).expect("a 640 x 480 frame"),
        ..raw_frame.clone()
    };
    let names: Vec<String> = LOCO_CLASSES.iter().map(|s| s.to_string()).collect();
    let one = detections(&[crop]);
    let ten = detections(&all);
    // The crop's object is the forklift-sized box (object 4); box `i` is object `i + 1`'s.
    let one_masked = masked(&one, &[4], &seen);
    let ids: Vec<u8> = (1..=10).collect();
    let ten_masked = masked(&ten, &ids, &seen);
    assert_eq!(one_masked.len(), 1, "the crop's object is in view");
    eprintln!(
        "masked: {} of the 10 objects show pixels in their box",
        ten_masked.len()
    );
    let mut core = Perception::new();
    let mut out = Vec::new();

    for (name, params) in [
        ("r1_p5_bg", HdfParams::default()),
        (
            "r100_p5_bg",
            HdfParams {
                resolution: 100.0,
                ..HdfParams::default()
            },
        ),
    ] {
        // Amodal six times: with the camera's mounting as its floor (the pose alone), the same
        // without the free-space check (`_nofs`), the same with the depth gate (the daemon's
        // default), that without one length axis a stack (`_noalign`), that without the frame
        // check (`_noframe`; every other row has it, as the daemon does: paper mode never
        // checks), and with floor removal off, when it fits a RANSAC floor on each frame for
        // its up.
        for (mode, mounted, gate, free_space, align_stacks, frame_check) in [
            (PoseMode::Paper, false, DepthGate::Off, true, true, true),
            (PoseMode::Oriented, false, DepthGate::Off, true, true, true),
            (PoseMode::Amodal, true, DepthGate::Off, true, true, true),
            (PoseMode::Amodal, true, DepthGate::Off, false, true, true),
            (PoseMode::Amodal, true, DepthGate::Floor, true, true, true),
            (PoseMode::Amodal, true, DepthGate::Floor, true, false, true),
            (PoseMode::Amodal, true, DepthGate::Floor, true, true, false),
            (PoseMode::Amodal, false, DepthGate::Off, true, true, true),
        ] {
            let floor = if mounted {
                hdf3d::perception::FloorSettings {
                    mode: hdf3d::perception::FloorMode::Mounting,
                    classes: Vec::new(),
                    ..Default::default()
                }
            } else {
                Default::default()
            };
            let settings = Settings {
                pose: mode,
                default: params,
                min_points: 2,
                floor,
                depth_gate: gate,
                free_space,
                align_stacks,
                frame_check,
                ..Settings::default()
            };
            let config = Compiled::new(settings, &names).expect("valid settings");
            let ransac = if mode == PoseMode::Amodal && !mounted {
                "_ransac"
            } else {
                ""
            };
            let gated = if gate == DepthGate::Floor {
                "_gate"
            } else {
                ""
            };
            let checked = if free_space { "" } else { "_nofs" };
            let aligned = if align_stacks { "" } else { "_noalign" };
            let framed = if frame_check { "" } else { "_noframe" };
            let label =
                format!("{name}_{mode:?}{ransac}{gated}{checked}{aligned}{framed}").to_lowercase();
            for (kind, frame) in [("", &raw_frame), (" f32", &metric_frame)] {
                c.bench_function(&format!("filter+pose 200x150 {label}{kind}"), |b| {
                    b.iter(|| {
                        core.process(black_box(frame), black_box(&one), &config, &mut out)
                            .expect("a valid frame");
                        black_box(out.len())
                    })
                });
                c.bench_function(
                    &format!("filter+pose 640x480 10 boxes {label}{kind}"),
                    |b| {
                        b.iter(|| {
                            core.process(black_box(frame), black_box(&ten), &config, &mut out)
                                .expect("a valid frame");
                            black_box(out.len())
                        })
                    },
                );
            }
            // Mask reads (the daemon's default roi with a segmentation model), the paper pose
            // and the daemon's.
            if label == "r1_p5_bg_paper" || label == "r1_p5_bg_amodal_gate" {
                for (what, dets) in [("200x150", &one_masked), ("640x480 10 boxes", &ten_masked)] {
                    c.bench_function(&format!("filter+pose {what} masked {label}"), |b| {
                        b.iter(|| {
                            core.process(black_box(&raw_frame), black_box(dets), &config, &mut out)
                                .expect("a valid frame");
                            black_box(out.len())
                        })
                    });
                }
            }
            // The daemon's default, the crop moved to the image's left border (its surface
            // point the silhouette on the right, `geometry::SurfacePoint`) against the same
            // crop 3 px in (the median): what reading the edge costs.
            if label == "r1_p5_bg_amodal_gate" {
                for (place, x1, surface) in [
                    ("at the left border", 0, SurfacePoint::RightEdge),
                    ("3 px in", 3, SurfacePoint::Median),
                ] {
                    let moved = detections(&[PixelBox {
                        x1,
                        x2: x1 + crop.width() - 1,
                        ..crop
                    }]);
                    core.process(&raw_frame, &moved, &config, &mut out)
                        .expect("a valid frame");
                    assert_eq!(
                        out.first().map(|d| d.pose.surface),
                        Some(surface),
                        "{place}"
                    );
                    c.bench_function(&format!("filter+pose 200x150 {place} {label}"), |b| {
                        b.iter(|| {
                            core.process(
                                black_box(&raw_frame),
                                black_box(&moved),
                                &config,
                                &mut out,
                            )
                            .expect("a valid frame");
                            black_box(out.len())
                        })
                    });
                }
            }
        }
    }
    // A floor for the figures above on this machine: one pass summing the crop's raw depth.
    let hdf3d::image::DepthPixels::Raw16 { raw, .. } = depth.pixels() else {
        unreachable!("rendered as raw depth")
    };
    c.bench_function("baseline one pass 200x150", |b| {
        b.iter(|| {
            let b = black_box(crop);
            let mut sum = 0u64;
            for v in b.y1..=b.y2 {
                for &r in &raw[v * W + b.x1..=v * W + b.x2] {
                    sum += u64::from(r);
                }
            }
            black_box(sum)
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
