use super::*;

/// A small deterministic normal noise source (LCG + Box-Muller).
struct Noise(u64);

impl Noise {
    fn uniform(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    fn normal(&mut self, sigma: f64) -> f64 {
        let (a, b) = (self.uniform(), self.uniform());
        sigma * (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
    }
}

fn det(class_id: u32, c: [f64; 3]) -> Measurement {
    Measurement {
        class_id,
        center_m: c,
        camera_m: [0.0, 0.0, 0.0],
        yaw_rad: 0.3,
        size_m: [1.2, 0.8, 0.15],
        box_px: None,
        axis: LengthAxis::Unknown,
        surface_m: c,
        surface: SurfacePoint::Median,
        points: 1000,
        cut_by_image: false,
        motion: ClassMotion::Any,
    }
}

const DT_NS: u64 = 100_000_000;

#[test]
fn a_standing_object_keeps_one_id_and_a_near_zero_velocity() {
    let mut t = Tracker::new(TrackerConfig::default());
    let mut noise = Noise(1);
    let (mut out, mut ev) = (Vec::new(), Vec::new());
    // 5 cm of jitter per axis at 10 Hz; the speed's RMS over the last 3 s.
    let mut sq = 0.0;
    for k in 0..80u64 {
        let j = [noise.normal(0.05), noise.normal(0.05), noise.normal(0.05)];
        t.update(
            k * DT_NS,
            &[det(1, [3.0 + j[0], 0.5 + j[1], j[2]])],
            &mut out,
            &mut ev,
        );
        assert_eq!(out[0].id, 1);
        assert_eq!(out[0].confirmed, k >= 2, "frame {k}");
        assert_eq!(out[0].age_frames as u64, k + 1);
        if k >= 50 {
            sq += out[0].velocity_mps.iter().map(|v| v * v).sum::<f64>();
        }
    }
    let rms = (sq / 30.0).sqrt();
    assert!(rms < 0.15, "{rms}");
    assert!((out[0].yaw_rad - 0.3).abs() < 1e-9);
}

#[test]
fn a_driving_forklifts_velocity_is_estimated() {
    let mut t = Tracker::new(TrackerConfig::default());
    let mut noise = Noise(7);
    let (mut out, mut ev) = (Vec::new(), Vec::new());
    for k in 0..40u64 {
        let s = k as f64 * 0.1;
        let c = [
            1.5 * s + noise.normal(0.1),
            noise.normal(0.1),
            5.0 + noise.normal(0.1),
        ];
        t.update(k * DT_NS, &[det(0, c)], &mut out, &mut ev);
        assert_eq!(out[0].id, 1, "frame {k}");
    }
    let v = out[0].velocity_mps;
    assert!(
        (v[0] - 1.5).abs() < 0.2 && v[1].abs() < 0.2 && v[2].abs() < 0.2,
        "{v:?}"
    );
}

#[test]
fn crossing_objects_keep_their_ids_and_classes_never_mix() {
    let mut t = Tracker::new(TrackerConfig::default());
    let mut noise = Noise(3);
    let (mut out, mut ev) = (Vec::new(), Vec::new());
    let mut ids = None;
    for k in 0..60u64 {
        let s = k as f64 * 0.1;
        // Two pallet trucks driving towards each other 0.6 m apart, and a pallet where they
        // cross.
        let a = [-3.0 + 1.2 * s + noise.normal(0.05), 0.0, 4.0];
        let b = [4.0 - 1.2 * s + noise.normal(0.05), 0.0, 4.6];
        let p = [0.5, 0.0, 4.3];
        t.update(
            k * DT_NS,
            &[det(2, a), det(2, b), det(1, p)],
            &mut out,
            &mut ev,
        );
        let now = (out[0].id, out[1].id, out[2].id);
        assert!(now.0 != now.1 && now.1 != now.2 && now.0 != now.2);
        match ids {
            None => ids = Some(now),
            Some(first) => assert_eq!(now, first, "frame {k}"),
        }
    }
    assert_eq!(t.len(), 3);
}

#[test]
fn a_lost_track_is_removed_after_max_lost_and_ids_are_never_reused() {
    let mut t = Tracker::new(TrackerConfig {
        max_lost_s: 1.0,
        ..Default::default()
    });
    let (mut out, mut ev) = (Vec::new(), Vec::new());
    for k in 0..5u64 {
        t.update(k * DT_NS, &[det(1, [2.0, 0.0, 3.0])], &mut out, &mut ev);
    }
    assert!(out[0].confirmed);
    // Unseen: lost at once, removed after 1 s.
    t.update(5 * DT_NS, &[], &mut out, &mut ev);
    assert_eq!(
        ev,
        [TrackEvent {
            id: 1,
            class_id: 1,
            state: TrackState::Lost
        }]
    );
    // Seen again within the second: the same id, confirmed again.
    t.update(8 * DT_NS, &[det(1, [2.0, 0.0, 3.0])], &mut out, &mut ev);
    assert_eq!((out[0].id, out[0].confirmed), (1, true));
    let mut removed = false;
    for k in 9..30u64 {
        t.update(k * DT_NS, &[], &mut out, &mut ev);
        removed |= ev
            .iter()
            .any(|e| e.state == TrackState::Removed && e.id == 1);
    }
    assert!(removed && t.is_empty());
    // A spurious detection is a tentative track, removed after 1 s unseen; ids go on counting.
    t.update(40 * DT_NS, &[det(3, [0.0, 0.0, 1.0])], &mut out, &mut ev);
    assert_eq!((out[0].id, out[0].confirmed), (2, false));
    for k in 41..=50u64 {
        t.update(k * DT_NS, &[], &mut out, &mut ev);
        assert!(ev.is_empty(), "frame {k}: {ev:?}");
    }
    t.update(51 * DT_NS, &[], &mut out, &mut ev);
    assert_eq!(ev[0].state, TrackState::Removed);
    t.update(52 * DT_NS, &[det(1, [2.0, 0.0, 3.0])], &mut out, &mut ev);
    assert_eq!(out[0].id, 3);
}

#[test]
fn a_tentative_track_missed_keeps_its_id_and_without_keep_tentative_is_removed_at_once() {
    // Seen twice, hidden for 0.8 s, seen again: the same id, confirmed on its third sighting.
    let run = |keep_tentative: bool| {
        let mut t = Tracker::new(TrackerConfig {
            keep_tentative,
            ..Default::default()
        });
        let (mut out, mut ev) = (Vec::new(), Vec::new());
        let mut seen = Vec::new();
        let d = [det(2, [1.0, 0.0, 4.0])];
        for k in 0..12u64 {
            let dets: &[Measurement] = if [0, 1, 10, 11].contains(&k) { &d } else { &[] };
            t.update(k * DT_NS, dets, &mut out, &mut ev);
            if let Some(info) = out.first() {
                seen.push((info.id, info.confirmed));
            }
        }
        (seen, t.len())
    };
    let (kept, alive) = run(true);
    assert_eq!(kept, [(1, false), (1, false), (1, true), (1, true)]);
    assert_eq!(alive, 1);
    let (removed, alive) = run(false);
    assert_eq!(removed, [(1, false), (1, false), (2, false), (2, false)]);
    assert_eq!(alive, 1);
}

#[test]
fn far_or_invalid_detections_start_no_false_matches() {
    let mut t = Tracker::new(TrackerConfig::default());
    let (mut out, mut ev) = (Vec::new(), Vec::new());
    t.update(0, &[det(1, [0.0, 0.0, 2.0])], &mut out, &mut ev);
    // 3 m away: beyond the gate, a new track.
    t.update(DT_NS, &[det(1, [3.0, 0.0, 2.0])], &mut out, &mut ev);
    assert_eq!(out[0].id, 2);
    t.update(
        2 * DT_NS,
        &[det(1, [f64::NAN, 0.0, 2.0])],
        &mut out,
        &mut ev,
    );
    assert_eq!(out[0].id, 0);
    // Yaw near +-90 degrees is one direction modulo 180.
    let mut t = Tracker::new(TrackerConfig::default());
    for (k, yaw) in [1.55f64, -1.55, 1.56, -1.56].into_iter().enumerate() {
        let mut d = det(1, [0.0, 0.0, 2.0]);
        d.yaw_rad = yaw;
        t.update(k as u64 * DT_NS, &[d], &mut out, &mut ev);
    }
    let y = out[0].yaw_rad;
    assert!((y.abs() - std::f64::consts::FRAC_PI_2).abs() < 0.05, "{y}");
}

#[test]
fn a_replay_starting_over_starts_new_tracks() {
    let mut t = Tracker::new(TrackerConfig::default());
    let (mut out, mut ev) = (Vec::new(), Vec::new());
    for k in 50..60u64 {
        t.update(k * DT_NS, &[det(1, [2.0, 0.0, 3.0])], &mut out, &mut ev);
    }
    assert_eq!(out[0].id, 1);
    // Back to the start of the bag, 5 s earlier: the old track is removed, a new one begins.
    t.update(10 * DT_NS, &[det(1, [2.0, 0.0, 3.0])], &mut out, &mut ev);
    assert_eq!(ev[0].state, TrackState::Removed);
    assert_eq!((out[0].id, out[0].age_frames), (2, 1));
    // A frame a little late is simply simultaneous.
    t.update(9 * DT_NS, &[det(1, [2.0, 0.0, 3.0])], &mut out, &mut ev);
    assert_eq!(out[0].id, 2);
}

/// One camera-frame detection of an object at `map_point`, seen by a camera at `map_from_camera`.
fn seen(map_from_camera: &crate::geometry::Rigid, map_point: [f64; 3]) -> DetectionFrame {
    let c = map_from_camera.inverse().apply(map_point);
    DetectionFrame {
        detections: vec![crate::detections::Detection3D {
            class_id: 1,
            score: 0.9,
            bbox: crate::image::PixelBox {
                x1: 0,
                y1: 0,
                x2: 1,
                y2: 1,
            },
            pose: crate::geometry::Pose3D {
                center_m: c,
                surface_m: c,
                surface: crate::geometry::SurfacePoint::Median,
                size_m: [1.2, 0.15, 0.8],
                yaw_rad: 0.0,
                points: 100,
                up: crate::geometry::CAMERA_UP,
                assumed: Default::default(),
                mode: crate::geometry::PoseMode::Oriented,
            },
            track: None,
        }],
        ..Default::default()
    }
}

#[test]
fn in_the_map_a_moving_robots_standing_object_stands_still() {
    use crate::geometry::{Mounting, Rigid};
    let base_from_camera = Mounting::default().base_from_optical();
    let object = [6.0, 1.0, 0.5];
    let mut in_map = FrameTracker::new(TrackerConfig::default());
    let mut in_base = FrameTracker::new(TrackerConfig::default());
    let (mut v_map, mut v_base) = ([0.0; 3], [0.0; 3]);
    // The robot drives along the map's X at 1 m/s.
    for k in 0..20u64 {
        let map_from_base = Rigid::from_rpy([0.0; 3], [k as f64 * 0.1, 0.0, 0.0]);
        let map_from_camera = map_from_base.compose(&base_from_camera);
        let mut f = seen(&map_from_camera, object);
        let map = TrackingFrame {
            from_camera: map_from_camera,
            in_map: true,
            source: 0,
            intrinsics: None,
            image_px: None,
        };
        in_map.track(k * DT_NS, &map, &mut f);
        v_map = f.detections[0].track.unwrap().velocity_mps;
        assert!(f.detections[0].track.unwrap().in_world);
        let mut f = seen(&map_from_camera, object);
        let base = TrackingFrame {
            from_camera: base_from_camera,
            in_map: false,
            source: 0,
            intrinsics: None,
            image_px: None,
        };
        in_base.track(k * DT_NS, &base, &mut f);
        v_base = f.detections[0].track.unwrap().velocity_mps;
    }
    assert!(v_map.iter().all(|v| v.abs() < 0.05), "{v_map:?}");
    // In the base it comes towards the robot at the robot's speed.
    assert!((v_base[0] + 1.0).abs() < 0.1, "{v_base:?}");
    // Switching to the base (the pose went stale) ends the map's tracks; ids go on.
    let mut f = seen(&base_from_camera, object);
    let base = TrackingFrame {
        from_camera: base_from_camera,
        in_map: false,
        source: 0,
        intrinsics: None,
        image_px: None,
    };
    in_map.track(20 * DT_NS, &base, &mut f);
    assert_eq!(f.detections[0].track.unwrap().id, 2);
    assert!(in_map
        .events
        .iter()
        .any(|e| e.id == 1 && e.state == TrackState::Removed));
}

fn boxed(c: [f64; 3], b: [f64; 4]) -> Measurement {
    Measurement {
        box_px: Some(b),
        axis: LengthAxis::Unknown,
        ..det(1, c)
    }
}

#[test]
fn a_3d_estimate_that_jumps_keeps_its_track_by_its_2d_box_and_moves_it_little() {
    let mut t = Tracker::new(TrackerConfig::default());
    let (mut out, mut ev) = (Vec::new(), Vec::new());
    let b = [100.0, 80.0, 180.0, 140.0];
    for k in 0..10u64 {
        t.update(k * DT_NS, &[boxed([3.0, 0.5, 0.0], b)], &mut out, &mut ev);
    }
    // The depth filter picks the wall behind: 3 m further, beyond the 3D gate, same box.
    t.update(10 * DT_NS, &[boxed([6.0, 0.5, 0.0], b)], &mut out, &mut ev);
    assert_eq!(out[0].id, 1, "the 2D overlap keeps the track");
    let speed = out[0]
        .velocity_mps
        .iter()
        .map(|v| v * v)
        .sum::<f64>()
        .sqrt();
    assert!(speed < 0.05, "an outlier became a velocity: {speed}");
    assert!(
        (out[0].center_m[0] - 3.0).abs() < 0.05,
        "{:?}",
        out[0].center_m
    );
    // Without a box the same jump starts a new track.
    let mut t = Tracker::new(TrackerConfig::default());
    for k in 0..10u64 {
        t.update(k * DT_NS, &[det(1, [3.0, 0.5, 0.0])], &mut out, &mut ev);
    }
    t.update(10 * DT_NS, &[det(1, [6.0, 0.5, 0.0])], &mut out, &mut ev);
    assert_eq!(out[0].id, 2);
}

/// A tracker under `config` with one track standing at 7 m, its box at `[100, 80, 180, 140]`,
/// seen for 10 frames (the next frame is frame 10); its output and event buffers.
fn standing_at_7m(config: TrackerConfig) -> (Tracker, Vec<TrackInfo>, Vec<TrackEvent>) {
    let mut t = Tracker::new(config);
    let (mut out, mut ev) = (Vec::new(), Vec::new());
    let b = [100.0, 80.0, 180.0, 140.0];
    for k in 0..10u64 {
        t.update(k * DT_NS, &[boxed([7.0, 0.5, 0.0], b)], &mut out, &mut ev);
    }
    (t, out, ev)
}

/// A standing track at 7 m ([`standing_at_7m`]) whose next detections, by an overlapping box,
/// are 4 m nearer: `far` of them, then back at 7 m for the rest of 6 frames, tracked with
/// `restart_after`. Per frame: the track's id, published centre and speed.
fn detections_far_off(restart_after: u32, far: u64) -> Vec<(u32, [f64; 3], f64)> {
    let (mut t, mut out, mut ev) = standing_at_7m(TrackerConfig {
        restart_after,
        velocity_fit: false,
        ..TrackerConfig::default()
    });
    (0..6u64)
        .map(|k| {
            let x = if k < far { 3.0 } else { 7.0 };
            // The box a little to the side, overlapping the track's by IoU 0.88.
            let bk = [105.0, 80.0, 185.0, 140.0];
            t.update(
                (10 + k) * DT_NS,
                &[boxed([x, 0.5, 0.0], bk)],
                &mut out,
                &mut ev,
            );
            let v = out[0].velocity_mps;
            (out[0].id, out[0].center_m, v[0].hypot(v[1]).hypot(v[2]))
        })
        .collect()
}

#[test]
fn a_track_whose_detections_stay_far_off_restarts_its_filter_at_them() {
    // One far detection moves nothing (a wrong 3D estimate), with or without the restart.
    for restart_after in [0, 2] {
        let once = detections_far_off(restart_after, 1);
        assert!(once.iter().all(|(id, ..)| *id == 1), "{once:?}");
        assert!(
            once.iter().all(|(_, c, _)| (c[0] - 7.0).abs() < 0.05),
            "{once:?}"
        );
    }
    // Two in a row: the filter starts again at the second, under the same id, standing.
    let kept = detections_far_off(2, 6);
    assert!(kept.iter().all(|(id, ..)| *id == 1), "{kept:?}");
    assert!((kept[0].1[0] - 7.0).abs() < 0.05, "{kept:?}");
    for (_, c, speed) in &kept[1..] {
        assert!((c[0] - 3.0).abs() < 0.05, "{kept:?}");
        assert!(*speed < 0.05, "the restart became a velocity: {kept:?}");
    }
    // Without the restart the filter stays behind, at the object it lost.
    let stuck = detections_far_off(0, 6);
    assert!(stuck.iter().all(|(id, ..)| *id == 1), "{stuck:?}");
    assert!(
        stuck.iter().all(|(_, c, _)| (c[0] - 7.0).abs() < 0.05),
        "{stuck:?}"
    );
}

#[test]
fn a_centre_that_is_not_finite_keeps_its_track_and_moves_nothing() {
    for bad in [f64::INFINITY, f64::NAN] {
        let (mut t, mut out, mut ev) = standing_at_7m(TrackerConfig::default());
        let b = [100.0, 80.0, 180.0, 140.0];
        for k in 10..13u64 {
            t.update(k * DT_NS, &[boxed([bad, 0.5, 0.0], b)], &mut out, &mut ev);
        }
        t.update(13 * DT_NS, &[boxed([7.0, 0.5, 0.0], b)], &mut out, &mut ev);
        assert_eq!(out[0].id, 1, "{bad}");
        assert!(
            out[0].velocity_mps.iter().all(|v| v.is_finite()),
            "{bad}: {:?}",
            out[0]
        );
        assert!(
            (out[0].center_m[0] - 7.0).abs() < 0.05,
            "{bad}: {:?}",
            out[0]
        );
    }
}

#[test]
fn the_2d_cue_needs_the_previous_frames_box_and_enough_overlap() {
    let mut t = Tracker::new(TrackerConfig::default());
    let (mut out, mut ev) = (Vec::new(), Vec::new());
    for k in 0..5u64 {
        t.update(
            k * DT_NS,
            &[boxed([3.0, 0.5, 0.0], [100.0, 80.0, 180.0, 140.0])],
            &mut out,
            &mut ev,
        );
    }
    // A box beside it (IoU 0) 3 m away: a new object, not the track.
    t.update(
        5 * DT_NS,
        &[boxed([6.0, 0.5, 0.0], [200.0, 80.0, 280.0, 140.0])],
        &mut out,
        &mut ev,
    );
    assert_eq!(out[0].id, 2);
}

/// A forklift at 6 Hz standing 2 s, then driving 2 m/s at once (the worst case for the speed
/// prior and the outlier rejection), its centre jittering 15 cm and its surface point
/// `surface_jitter`, with a box that follows it, tracked under `config`. Per frame: the
/// track's id and published velocity.
fn forklift_drives_off(config: TrackerConfig, surface_jitter: f64) -> Vec<(u32, [f64; 3])> {
    let mut t = Tracker::new(config);
    let mut noise = Noise(11);
    let (mut out, mut ev) = (Vec::new(), Vec::new());
    let dt = 1.0 / 6.0;
    (0..42u64)
        .map(|k| {
            let s = k as f64 * dt;
            let x = 4.0 + 2.0 * (s - 2.0).max(0.0);
            let truth = [x, 0.0, 5.0];
            let c = truth.map(|v| v + noise.normal(0.15));
            let u = 100.0 + 40.0 * (x - 4.0);
            let mut m = boxed(c, [u, 80.0, u + 120.0, 160.0]);
            m.surface_m = truth.map(|v| v + noise.normal(surface_jitter));
            t.update((s * 1e9) as u64, &[m], &mut out, &mut ev);
            (out[0].id, out[0].velocity_mps)
        })
        .collect()
}

#[test]
fn a_forklift_that_stands_then_drives_off_keeps_its_id_and_gets_its_speed() {
    let near =
        |v: [f64; 3], tol: f64| (v[0] - 2.0).abs() < tol && v[1].abs() < tol && v[2].abs() < tol;
    // The motion filter alone.
    let filter = forklift_drives_off(
        TrackerConfig {
            velocity_fit: false,
            ..Default::default()
        },
        0.15,
    );
    assert!(filter.iter().all(|(id, _)| *id == 1), "{filter:?}");
    let v = filter[41].1;
    assert!(near(v, 0.3), "{v:?}");
    // The fitted velocity, from surface points jittering 2 cm: the same id, and the speed
    // within 0.1 m/s from 1 s after the start, while the filter's is still off by more.
    let fit = forklift_drives_off(TrackerConfig::default(), 0.02);
    assert!(fit.iter().all(|(id, _)| *id == 1), "{fit:?}");
    for (k, (_, v)) in fit.iter().enumerate().skip(18) {
        assert!(near(*v, 0.1), "frame {k}: {v:?}");
    }
    assert!(!near(filter[18].1, 0.1), "{:?}", filter[18].1);
}

/// Frames from cameras 0 and 1 of one robot, alternating, 50 ms apart.
const HALF_NS: u64 = DT_NS / 2;

#[test]
fn two_cameras_seeing_one_object_give_it_one_track_that_is_never_lost() {
    let mut t = Tracker::new(TrackerConfig::default());
    let (mut out, mut ev) = (Vec::new(), Vec::new());
    for k in 0..40u64 {
        let source = (k % 2) as u8;
        // The two cameras' calibrations disagree by 10 cm.
        let c = [3.0 + 0.1 * f64::from(source), 0.5, 0.0];
        t.update_from(source, k * HALF_NS, None, &[det(1, c)], &mut out, &mut ev);
        assert_eq!(out[0].id, 1, "frame {k}");
        assert_eq!(out[0].confirmed, k >= 2, "frame {k}");
        assert!(ev.is_empty(), "frame {k}: {ev:?}");
    }
    assert_eq!(t.len(), 1);
    // Two separate trackers would each have given it id 1; a third object is id 2.
    t.update_from(
        1,
        40 * HALF_NS,
        None,
        &[det(2, [0.0, 4.0, 0.0])],
        &mut out,
        &mut ev,
    );
    assert_eq!(out[0].id, 2);
}

#[test]
fn a_track_only_one_camera_sees_is_not_lost_in_the_other_cameras_frames() {
    let config = TrackerConfig {
        max_lost_s: 1.0,
        ..Default::default()
    };
    let mut t = Tracker::new(config);
    let (mut out, mut ev) = (Vec::new(), Vec::new());
    let (a, b) = ([3.0, 0.5, 0.0], [-2.0, 0.0, 0.0]);
    for k in 0..20u64 {
        let (source, c, want) = if k % 2 == 0 { (0, a, 1) } else { (1, b, 2) };
        t.update_from(source, k * HALF_NS, None, &[det(1, c)], &mut out, &mut ev);
        assert_eq!(out[0].id, want, "frame {k}");
        assert!(ev.is_empty(), "frame {k}: {ev:?}");
        if k >= 4 {
            assert!(out[0].confirmed, "frame {k}");
        }
    }
    // Camera 0 stops seeing its object: lost in camera 0's next frame, not in camera 1's.
    t.update_from(0, 20 * HALF_NS, None, &[], &mut out, &mut ev);
    assert_eq!(
        ev,
        vec![TrackEvent {
            id: 1,
            class_id: 1,
            state: TrackState::Lost
        }]
    );
    // Camera 1 goes on seeing its own; track 1 is removed only once it has not been seen for
    // `max_lost_s`, whichever camera's frame finds it so.
    let mut removed_at = None;
    for k in 21..60u64 {
        let source = (k % 2) as u8;
        let dets = if source == 1 { vec![det(1, b)] } else { vec![] };
        t.update_from(source, k * HALF_NS, None, &dets, &mut out, &mut ev);
        if source == 1 {
            assert_eq!(out[0].id, 2);
            assert!(out[0].confirmed);
        }
        assert!(ev.iter().all(|e| e.id == 1), "{ev:?}");
        if ev.iter().any(|e| e.state == TrackState::Removed) {
            removed_at.get_or_insert(k);
        }
    }
    let removed_at = removed_at.expect("track 1 was never removed");
    let unseen_s = (removed_at - 18) as f64 * HALF_NS as f64 * 1e-9;
    assert!(
        unseen_s > config.max_lost_s && unseen_s <= config.max_lost_s + 0.1,
        "{unseen_s}"
    );
    assert_eq!(t.len(), 1);
}

#[test]
fn an_object_handed_over_between_cameras_keeps_its_id_and_its_velocity() {
    let mut t = Tracker::new(TrackerConfig::default());
    let (mut out, mut ev) = (Vec::new(), Vec::new());
    // 1 m/s along X: camera 0 sees it first, both in the middle, camera 1 alone at the end.
    for k in 0..60u64 {
        let time = k * HALF_NS;
        let c = [time as f64 * 1e-9, 0.0, 0.0];
        let source = (k % 2) as u8;
        let sees = match source {
            0 => k < 30,
            _ => k >= 20,
        };
        let dets = if sees { vec![det(1, c)] } else { vec![] };
        t.update_from(source, time, None, &dets, &mut out, &mut ev);
        assert!(ev.is_empty(), "frame {k}: {ev:?}");
        if sees {
            assert_eq!(out[0].id, 1, "frame {k}");
        }
    }
    assert!((out[0].velocity_mps[0] - 1.0).abs() < 0.1, "{:?}", out[0]);
}

#[test]
fn the_2d_box_cue_compares_boxes_of_one_camera_only() {
    let mut t = Tracker::new(TrackerConfig::default());
    let (mut out, mut ev) = (Vec::new(), Vec::new());
    let b = [100.0, 80.0, 180.0, 140.0];
    for k in 0..10u64 {
        t.update_from(
            0,
            k * DT_NS,
            None,
            &[boxed([3.0, 0.5, 0.0], b)],
            &mut out,
            &mut ev,
        );
    }
    // The same pixels in another camera are another place: beyond the gate, a new track.
    t.update_from(
        1,
        10 * DT_NS,
        None,
        &[boxed([6.0, 3.5, 0.0], b)],
        &mut out,
        &mut ev,
    );
    assert_eq!(out[0].id, 2);
    // In camera 0, its next frame, they are the jump the cue exists for.
    t.update_from(
        0,
        11 * DT_NS,
        None,
        &[boxed([6.0, 0.5, 0.0], b)],
        &mut out,
        &mut ev,
    );
    assert_eq!(out[0].id, 1);
}

/// A 640 x 480 camera with a 500-pixel focal length.
const VGA: Intrinsics = Intrinsics {
    fx: 500.0,
    fy: 500.0,
    cx: 320.0,
    cy: 240.0,
};

/// A camera driving sideways past a standing object (0.4 m wide, 3 m ahead) at 0.3 m a frame:
/// its box moves 50 px a frame, more than the 67-px box overlaps itself. In frame 6 the 3D
/// estimate jumps 2.5 m deep (the depth filter took the wall behind): only the box can keep
/// the track, and only when it is moved to where the track now projects.
fn driving_past(view: bool) -> Vec<u32> {
    let k = VGA;
    let object = [1.0, 0.0, 3.0];
    let mut t = Tracker::new(TrackerConfig::default());
    let (mut out, mut ev) = (Vec::new(), Vec::new());
    let mut ids = Vec::new();
    for f in 0..10u64 {
        let cam_x = 0.3 * f as f64;
        let camera_from_tracking = Rigid {
            t_m: [-cam_x, 0.0, 0.0],
            ..Rigid::IDENTITY
        };
        let c = camera_from_tracking.apply(object);
        let (u, v) = k.project(c).unwrap();
        let half = 0.5 * 0.4 * k.fx / c[2];
        let mut m = det(1, object);
        m.camera_m = [cam_x, 0.0, 0.0];
        m.box_px = Some([u - half, v - half, u + half, v + half]);
        if f == 6 {
            m.center_m[2] += 2.5;
        }
        let v = View {
            camera_from_tracking,
            intrinsics: k,
            image_px: None,
        };
        t.update_from(0, f * DT_NS, view.then_some(&v), &[m], &mut out, &mut ev);
        ids.push(out[0].id);
    }
    ids
}

#[test]
fn a_box_moved_with_the_camera_keeps_a_track_whose_3d_estimate_jumped() {
    assert_eq!(driving_past(true), vec![1; 10]);
    // Without the view the boxes of consecutive frames overlap by IoU 0.15, below the cue's
    // 0.3: the jump starts a new track.
    let without = driving_past(false);
    assert_eq!(without[..6], [1; 6]);
    assert_ne!(without[6], 1, "{without:?}");
}

#[test]
fn a_moved_box_follows_the_projection_and_scales_with_depth() {
    let k = VGA;
    // The camera 1 m nearer: a box about a centre at 4 m grows by 4/3 about where it projects.
    let v = View {
        camera_from_tracking: Rigid {
            t_m: [0.0, 0.0, -1.0],
            ..Rigid::IDENTITY
        },
        intrinsics: k,
        image_px: None,
    };
    let from = [370.0, 240.0, 4.0];
    let b = v
        .moved_box(&[350.0, 220.0, 390.0, 260.0], from, [0.4, 0.0, 4.0])
        .unwrap();
    // The centre (0.4, 0, 4) is now 3 m ahead: u = 320 + 500 * 0.4 / 3.
    let u = 320.0 + 500.0 * 0.4 / 3.0;
    let s = 4.0 / 3.0;
    let want = [
        u - 20.0 * s,
        240.0 - 20.0 * s,
        u + 20.0 * s,
        240.0 + 20.0 * s,
    ];
    for (a, w) in b.iter().zip(want) {
        assert!((a - w).abs() < 1e-9, "{b:?} vs {want:?}");
    }
    // Behind the camera: no box.
    assert_eq!(
        v.moved_box(&[0.0, 0.0, 1.0, 1.0], from, [0.0, 0.0, 0.5]),
        None
    );
}

#[test]
fn a_moved_box_is_clipped_to_the_image_as_detections_are() {
    let v = View {
        camera_from_tracking: Rigid::IDENTITY,
        intrinsics: VGA,
        image_px: Some([640.0, 480.0]),
    };
    // A centre 3 m ahead on the optical axis: the box moves to (320, 240).
    let from = [100.0, 100.0, 3.0];
    let now = [0.0, 0.0, 3.0];
    let b = v.moved_box(&[80.0, 90.0, 120.0, 110.0], from, now).unwrap();
    assert_eq!(b, [300.0, 230.0, 340.0, 250.0]);
    // Centred on the left edge: clipped there; wholly past it: none.
    let left = [-1.92, 0.0, 3.0];
    let b = v
        .moved_box(&[80.0, 90.0, 120.0, 110.0], from, left)
        .unwrap();
    assert_eq!(b, [0.0, 230.0, 20.0, 250.0]);
    assert_eq!(
        v.moved_box(&[80.0, 90.0, 120.0, 110.0], from, [-2.2, 0.0, 3.0]),
        None
    );
}

/// Two KLT-sized objects side by side, 0.35 m apart, 3 m ahead, seen for five frames; then
/// neither for three; then the camera has moved on and the first comes back at the image's
/// left border, cut off by it: its box clipped there, its amodal centre 0.25 m off towards the
/// second (grown past the border). The ids it gets in the last frame, and the first's id.
fn back_at_the_border(image_px: Option<[f64; 2]>) -> (u32, u32) {
    let k = VGA;
    let (a, b) = ([0.0, 0.0, 3.0], [-0.35, 0.0, 3.0]);
    let mut t = Tracker::new(TrackerConfig::default());
    let (mut out, mut ev) = (Vec::new(), Vec::new());
    let seen = |c: [f64; 3], cam_x: f64, centre: [f64; 3]| {
        let (u, v) = k.project([c[0] - cam_x, c[1], c[2]]).unwrap();
        let half = 0.5 * 0.4 * k.fx / c[2];
        let mut m = Measurement {
            size_m: [0.4, 0.3, 0.3],
            camera_m: [cam_x, 0.0, 0.0],
            ..det(3, centre)
        };
        m.box_px = Some([
            (u - half).max(0.0),
            v - half,
            (u + half).min(640.0),
            v + half,
        ]);
        m
    };
    let view = |cam_x: f64| View {
        camera_from_tracking: Rigid {
            t_m: [-cam_x, 0.0, 0.0],
            ..Rigid::IDENTITY
        },
        intrinsics: k,
        image_px,
    };
    let mut first = 0;
    for f in 0..5u64 {
        let dets = [seen(a, 0.0, a), seen(b, 0.0, b)];
        t.update_from(0, f * DT_NS, Some(&view(0.0)), &dets, &mut out, &mut ev);
        first = out[0].id;
    }
    for f in 5..8u64 {
        t.update_from(0, f * DT_NS, Some(&view(0.0)), &[], &mut out, &mut ev);
    }
    // The camera 1.92 m to the right: the first's centre projects onto the left border (the
    // second's box lies wholly past it, unseen).
    let cam_x = 1.92;
    let back = seen(a, cam_x, [a[0] - 0.25, a[1], a[2]]);
    t.update_from(0, 8 * DT_NS, Some(&view(cam_x)), &[back], &mut out, &mut ev);
    (out[0].id, first)
}

#[test]
fn an_object_back_at_the_image_border_keeps_its_id_beside_a_neighbours_track() {
    let (id, first) = back_at_the_border(Some([640.0, 480.0]));
    assert_eq!(id, first);
    // Unclipped, the first's track box reaches past the border and overlaps the clipped
    // detection by only half: the neighbour's nearer centre takes it.
    let (id, first) = back_at_the_border(None);
    assert_ne!(id, first);
}

/// A forklift's detection (3.2 m x 1.15 m footprint: 1.7 m is half its diagonal) at `c`.
fn forklift(c: [f64; 3]) -> Measurement {
    Measurement {
        size_m: [3.2, 2.2, 1.15],
        ..det(0, c)
    }
}

/// The ids a track seen standing at the origin for 10 frames, then one frame at `jump`, gets
/// under `config` (with `also` beside the jumped one in that frame).
fn ids_after_a_jump(
    config: TrackerConfig,
    make: fn([f64; 3]) -> Measurement,
    jump: [f64; 3],
    also: &[Measurement],
) -> (u32, Vec<u32>) {
    let mut t = Tracker::new(config);
    let (mut out, mut ev) = (Vec::new(), Vec::new());
    for k in 0..10u64 {
        t.update(k * DT_NS, &[make([0.0, 0.0, 6.0])], &mut out, &mut ev);
    }
    let first = out[0].id;
    let mut frame = vec![make(jump)];
    frame.extend_from_slice(also);
    t.update(10 * DT_NS, &frame, &mut out, &mut ev);
    (first, out.iter().map(|i| i.id).collect())
}

/// Whether a track seen standing for 10 frames keeps its id when its object's next centre is
/// at `jump` (no other detection in that frame).
fn keeps_its_id(config: TrackerConfig, make: fn([f64; 3]) -> Measurement, jump: [f64; 3]) -> bool {
    let (first, now) = ids_after_a_jump(config, make, jump, &[]);
    now == vec![first]
}

#[test]
fn a_long_object_whose_centre_jumps_past_the_gate_keeps_its_id() {
    // 1.65 m: past the 1.5 m gate, within half the forklift's footprint diagonal.
    let jump = [1.65, 0.0, 6.0];
    let on = TrackerConfig::default();
    assert!(keeps_its_id(on, forklift, jump));
    // Without the second association it is a new track, as it is for a pallet (whose
    // diagonal does not widen the gate) with it, and for a forklift past the widened gate.
    let off = TrackerConfig {
        reacquire_diag: 0.0,
        ..on
    };
    assert!(!keeps_its_id(off, forklift, jump));
    assert!(!keeps_its_id(on, |c| det(1, c), jump));
    assert!(!keeps_its_id(on, forklift, [1.9, 0.0, 6.0]));
}

#[test]
fn the_second_association_takes_only_what_the_first_left() {
    // The forklift is seen where it stood and, in the same frame, another one 1.65 m from it:
    // the first keeps the track, the second is a new one, not a steal of it.
    let (first, now) = ids_after_a_jump(
        TrackerConfig::default(),
        forklift,
        [1.65, 0.0, 6.0],
        &[forklift([0.05, 0.0, 6.0])],
    );
    assert_eq!(now[1], first);
    assert_ne!(now[0], first);
    assert_ne!(now[0], now[1]);
}

/// A KLT's detection (0.6 m x 0.4 m footprint, 0.72 m diagonal) at `c`.
fn klt(c: [f64; 3]) -> Measurement {
    Measurement {
        size_m: [0.6, 0.28, 0.4],
        ..det(3, c)
    }
}

#[test]
fn a_small_objects_gate_is_its_size() {
    // 1.0 m: within gate_m, but more than the KLT's diagonal: among a stack of KLTs that is a
    // neighbour's centre, so it starts a track of its own (with `gate_m` for every track it
    // does not). Within its diagonal it keeps its id; a forklift's gate stays `gate_m`.
    let on = TrackerConfig::default();
    let off = TrackerConfig {
        size_gate_diag: 0.0,
        ..on
    };
    assert!(!keeps_its_id(on, klt, [1.0, 0.0, 6.0]));
    assert!(keeps_its_id(off, klt, [1.0, 0.0, 6.0]));
    assert!(keeps_its_id(on, klt, [0.6, 0.0, 6.0]));
    assert!(keeps_its_id(on, forklift, [1.4, 0.0, 6.0]));
}

#[test]
fn a_centre_above_a_track_is_farther_than_one_beside_it() {
    // A KLT's next centre 0.36 m higher and 0.2 m aside (0.41 m away, within its 0.72 m gate):
    // in a tower of KLTs that is the one on top of it, so it starts a track of its own. With
    // the plain distance it takes this track's id. A centre 0.6 m aside (what is assumed of
    // the box changed) keeps the id.
    let on = TrackerConfig::default();
    assert_eq!(on.vertical_weight, 2.0);
    let plain = TrackerConfig {
        vertical_weight: 1.0,
        ..on
    };
    let above = [0.2, 0.0, 6.36];
    assert!(!keeps_its_id(on, klt, above));
    assert!(keeps_its_id(plain, klt, above));
    assert!(keeps_its_id(on, klt, [0.6, 0.0, 6.0]));
}

/// A pallet truck at 6 Hz standing 2 s, then driving 1.4 m/s along x (its length), its centre
/// jittering 1 cm and, every fourth frame, its pose a quarter turn round with the centre 0.5 m
/// aside (an amodal pose whose length axis flipped; its surface point, read from the same
/// points, does not move with it). Per frame: the track's id, centre and published velocity.
fn start_with_flips(velocity_fit: bool) -> Vec<(u32, [f64; 3], [f64; 3])> {
    start_with_flips_as(velocity_fit, ClassMotion::Any)
}

/// [`start_with_flips`] for a class that moves as `motion`.
fn start_with_flips_as(velocity_fit: bool, motion: ClassMotion) -> Vec<(u32, [f64; 3], [f64; 3])> {
    let mut t = Tracker::new(TrackerConfig {
        velocity_fit,
        ..Default::default()
    });
    let mut noise = Noise(5);
    let (mut out, mut ev) = (Vec::new(), Vec::new());
    let dt = 1.0 / 6.0;
    (0..36u64)
        .map(|k| {
            let s = k as f64 * dt;
            let flipped = k % 4 == 3;
            let x = 4.0 + 1.4 * (s - 2.0).max(0.0);
            let mut m = det(2, [x + noise.normal(0.01), noise.normal(0.01), 0.6]);
            m.camera_m = [0.0, -5.0, 1.0];
            m.size_m = [1.6, 1.3, 0.6];
            (m.yaw_rad, m.motion) = (0.0, motion);
            if flipped {
                m.center_m[1] += 0.5;
                m.yaw_rad += std::f64::consts::FRAC_PI_2;
            }
            t.update((s * 1e9) as u64, &[m], &mut out, &mut ev);
            (out[0].id, out[0].center_m, out[0].velocity_mps)
        })
        .collect()
}

/// How far velocity `v` published in frame `k` of [`start_with_flips`] is from the truth: 0
/// until frame 12, then 1.4 m/s along x.
fn start_error(v: [f64; 3], k: usize) -> f64 {
    let truth = if k > 12 { 1.4 } else { 0.0 };
    ((v[0] - truth).powi(2) + v[1].powi(2) + v[2].powi(2)).sqrt()
}

#[test]
fn the_fitted_velocity_reads_a_start_through_pose_flips_sooner_and_changes_nothing_else() {
    let (fit, filter) = (start_with_flips(true), start_with_flips(false));
    for (k, (a, b)) in fit.iter().zip(&filter).enumerate() {
        assert_eq!(
            (a.0, a.1),
            (b.0, b.1),
            "frame {k}: the same track and centre"
        );
        if k <= 12 {
            assert!(start_error(a.2, k) < 0.05, "frame {k} standing: {:?}", a.2);
        }
    }
    // For the first four frames after the start the filter gives the object less than
    // FIT_MIN_MOVING_PROB of moving, and the filter's velocity is published; from then on the
    // fitted one, within 0.05 m/s, while the filter's is still more than 0.4 m/s off.
    for k in 13..17 {
        assert_eq!(fit[k].2, filter[k].2, "frame {k}");
    }
    for (k, (a, b)) in fit.iter().zip(&filter).enumerate().skip(17) {
        assert!(start_error(a.2, k) < 0.05, "frame {k}: {:?}", a.2);
        if k <= 22 {
            assert!(start_error(b.2, k) > 0.4, "frame {k}: {:?}", b.2);
        }
    }
}

/// A pallet seen with `yaw` as its length axis (its measured footprint follows it), with
/// `axis` evidence.
fn pallet_at(yaw_deg: f64, axis: LengthAxis) -> Measurement {
    let quarter = (yaw_deg.rem_euclid(180.0) - 90.0).abs() < 45.0;
    Measurement {
        yaw_rad: yaw_deg.to_radians(),
        size_m: if quarter {
            [0.8, 0.15, 1.2]
        } else {
            [1.2, 0.15, 0.8]
        },
        axis,
        ..det(1, [3.0, 0.5, 0.0])
    }
}

#[test]
fn a_track_holds_its_length_axis_and_turns_an_open_detection_to_it() {
    let open = LengthAxis::Open { turnable: true };
    let hold = TrackerConfig {
        hold_length_axis: true,
        ..TrackerConfig::default()
    };
    assert!(!TrackerConfig::default().hold_length_axis);
    let run = |config: TrackerConfig, frames: &[Measurement]| {
        let mut t = Tracker::new(config);
        let (mut out, mut ev) = (Vec::new(), Vec::new());
        let mut calls = Vec::new();
        for (k, m) in frames.iter().enumerate() {
            t.update_turning(
                0,
                k as u64 * DT_NS,
                None,
                std::slice::from_ref(m),
                &mut |j| {
                    calls.push(k);
                    // The same detection turned a quarter.
                    Some(Measurement {
                        axis: LengthAxis::Open { turnable: false },
                        ..pallet_at(frames[k].yaw_rad.to_degrees() + 90.0, open)
                    })
                    .filter(|_| j == 0)
                },
                &mut out,
                &mut ev,
            );
            assert_eq!(out[0].id, 1);
        }
        (calls, out[0])
    };
    // Settled at 0 degrees, then open frames at 91 degrees: each is turned, and the track's
    // footprint stays the settled one's.
    let frames = [
        pallet_at(0.0, LengthAxis::Settled),
        pallet_at(91.0, open),
        pallet_at(91.0, open),
        pallet_at(1.0, open),
        pallet_at(91.0, open),
    ];
    let (calls, info) = run(hold, &frames);
    assert_eq!(calls, [1, 2, 4]);
    assert!((info.size_m[0] - 1.2).abs() < 1e-9, "{:?}", info.size_m);
    // Without the setting (or boxes that cannot turn), nothing is turned.
    let (calls, info) = run(TrackerConfig::default(), &frames);
    assert!(calls.is_empty());
    assert!(info.size_m[0] < 1.1, "{:?}", info.size_m);
    let fixed = frames.map(|m| Measurement {
        axis: match m.axis {
            LengthAxis::Open { .. } => LengthAxis::Open { turnable: false },
            a => a,
        },
        ..m
    });
    assert!(run(hold, &fixed).0.is_empty());
    // A frame whose orientation is 30 degrees off the track's (its faces misread) is not.
    let stray = [pallet_at(0.0, LengthAxis::Settled), pallet_at(120.0, open)];
    assert!(run(hold, &stray).0.is_empty());
    // Open frames alone: the axis that leads is held. The first frame leads by one, so the
    // second is turned to it; then they tie (nothing held), and the third leads again, so the
    // fourth is turned.
    let votes = [
        pallet_at(0.0, open),
        pallet_at(90.0, open),
        pallet_at(0.0, open),
        pallet_at(90.0, open),
        pallet_at(90.0, open),
        pallet_at(90.0, open),
        pallet_at(0.0, open),
    ];
    // Frame 4 (a tie before it) puts 90 degrees ahead and frame 5 agrees: frame 6 is turned.
    assert_eq!(run(hold, &votes).0, [1, 3, 6]);
    // Unknown evidence (not an amodal box) neither votes nor turns.
    let unknown = [
        pallet_at(0.0, LengthAxis::Unknown),
        pallet_at(90.0, LengthAxis::Unknown),
    ];
    assert!(run(hold, &unknown).0.is_empty());
}

/// Length axes of a frame's detections for [`FrameTracker::track_with`]: every detection open,
/// turned by a quarter about the camera's up with its footprint swapped.
struct QuarterTurns {
    poses: Vec<crate::geometry::Pose3D>,
}

impl LengthAxes for QuarterTurns {
    fn axis(&self, _: usize) -> LengthAxis {
        LengthAxis::Open { turnable: true }
    }

    fn turn(&mut self, i: usize) -> Option<Pose3D> {
        let p = self.poses.get(i)?;
        Some(Pose3D {
            yaw_rad: p.yaw_rad + std::f64::consts::FRAC_PI_2,
            size_m: [p.size_m[2], p.size_m[1], p.size_m[0]],
            ..*p
        })
    }
}

#[test]
fn a_frame_trackers_turned_detections_get_their_turned_pose() {
    use crate::geometry::Mounting;
    let base = TrackingFrame {
        from_camera: Mounting::default().base_from_optical(),
        in_map: false,
        source: 0,
        intrinsics: None,
        image_px: None,
    };
    let mut t = FrameTracker::new(TrackerConfig {
        hold_length_axis: true,
        ..TrackerConfig::default()
    });
    let first = seen(&base.from_camera, [4.0, 0.0, 0.07]);
    let mut f = first.clone();
    t.track(0, &base, &mut f);
    let mut axes = QuarterTurns {
        poses: vec![first.detections[0].pose],
    };
    t.track_with(DT_NS, &base, &mut f, &mut axes);
    // `track` gives no evidence; this frame is the first vote (for its own axis).
    assert!(t.turned().is_empty());
    // Seen turned a quarter twice, by open frames: the first is turned back; the second
    // (a tie, one vote each, no axis held) is not.
    let mut quarter = first.clone();
    quarter.detections[0].pose = axes.turn(0).unwrap();
    axes.poses = vec![quarter.detections[0].pose];
    let mut f = quarter.clone();
    t.track_with(2 * DT_NS, &base, &mut f, &mut axes);
    assert_eq!(t.turned().len(), 1);
    assert_eq!(f.detections[0].pose, axes.turn(0).unwrap());
    assert!((f.detections[0].pose.size_m[0] - 1.2).abs() < 1e-9);
    let mut f = quarter.clone();
    t.track_with(3 * DT_NS, &base, &mut f, &mut axes);
    assert!(t.turned().is_empty());
    assert_eq!(f.detections[0].pose, quarter.detections[0].pose);
}

/// A pallet truck at 6 Hz driving 1.5 m/s along x from its first frame, its centre and
/// surface point exact; from frame `cut_from` on its box reaches the image's border. Per
/// frame: the published velocity, with and without `velocity_fit`.
fn truck_into_the_border(cut_from: u64) -> Vec<([f64; 3], [f64; 3])> {
    let run = |velocity_fit: bool| {
        let mut t = Tracker::new(TrackerConfig {
            velocity_fit,
            ..Default::default()
        });
        let (mut out, mut ev) = (Vec::new(), Vec::new());
        (0..24u64)
            .map(|k| {
                let s = k as f64 / 6.0;
                let mut m = det(2, [4.0 + 1.5 * s, 0.0, 0.6]);
                m.cut_by_image = k >= cut_from;
                t.update((s * 1e9) as u64, &[m], &mut out, &mut ev);
                out[0].velocity_mps
            })
            .collect::<Vec<_>>()
    };
    run(true).into_iter().zip(run(false)).collect()
}

#[test]
fn a_detection_cut_off_by_the_image_publishes_the_filters_velocity() {
    let v = truck_into_the_border(8);
    // Before the cut the fit reads the speed; the filter (whose speed prior starts a new track
    // standing give or take 0.5 m/s) has not caught up yet.
    let (fit, filter) = v[7];
    assert!((fit[0] - 1.5).abs() < 0.01, "{fit:?}");
    assert!((filter[0] - 1.5).abs() > 0.3, "{filter:?}");
    // From the cut on the fitted points are forgotten: the filter's velocity is published.
    for (k, (fit, filter)) in v.iter().enumerate().skip(8) {
        assert_eq!(fit, filter, "frame {k}");
    }
    // Never cut: the fit goes on.
    let (fit, filter) = truck_into_the_border(u64::MAX)[12];
    assert!(
        (fit[0] - 1.5).abs() < 0.01 && fit != filter,
        "{fit:?} {filter:?}"
    );
}

/// One track's published velocity after each of `frames` detections at 6 Hz, the `k`-th
/// made by `make(k, seconds, noise)`, with the default tracker.
fn velocities(
    seed: u64,
    frames: u64,
    mut make: impl FnMut(u64, f64, &mut Noise) -> Measurement,
) -> Vec<[f64; 3]> {
    let mut t = Tracker::new(TrackerConfig::default());
    let mut noise = Noise(seed);
    let (mut out, mut ev) = (Vec::new(), Vec::new());
    (0..frames)
        .map(|k| {
            let s = k as f64 / 6.0;
            let m = make(k, s, &mut noise);
            t.update((s * 1e9) as u64, &[m], &mut out, &mut ev);
            out[0].velocity_mps
        })
        .collect()
}

/// How far a detection's amodal centre sits off the object's in frame `k` when its pose
/// flips every other frame (an extent measured, then taken from the prior): no line holds
/// such centres, and the surface point's fit is the one published.
fn flip_m(k: u64) -> f64 {
    if k % 2 == 1 {
        0.2
    } else {
        0.0
    }
}

#[test]
fn a_standing_objects_sliding_surface_point_is_not_published_as_motion() {
    // A pallet standing still whose surface point slides 0.3 m/s along it, as when the robot
    // drives past and the view turns: a line holds the points.
    let run = |flips: bool| {
        velocities(3, 30, |k, s, noise| {
            let off = if flips { flip_m(k) } else { 0.0 };
            let mut m = det(
                1,
                [5.0 + off + noise.normal(0.01), noise.normal(0.01), 0.07],
            );
            m.surface_m = [5.0 + 0.3 * s, 0.0, 0.07];
            m
        })
    };
    // (The flipping centres move the filter's velocity by up to 2.5 cm/s.)
    let still = |v: &[f64; 3]| v.iter().all(|x| x.abs() < 0.025);
    // Its centre flipping: a new track may move (a probability of 0.5), and for its first
    // second the surface point's fit is published; then the filter gives it less than
    // FIT_MIN_MOVING_PROB of moving, and its velocity (near zero) is.
    let flipping = run(true);
    assert!(flipping[3..7].iter().all(|v| v[0] > 0.15), "{flipping:?}");
    assert!(flipping[7..].iter().all(still), "{flipping:?}");
    // Its centre jittering 1 cm: from the fifth frame the centres' line, as long as the
    // surface point's, is published (CENTRE_FIT_MIN_POINTS).
    let steady = run(false);
    assert!(steady[3][0] > 0.15, "{steady:?}");
    assert!(steady[4..].iter().all(still), "{steady:?}");
}

#[test]
fn a_box_at_the_images_border_is_cut_off_by_it() {
    let mut f = seen(&crate::geometry::Rigid::IDENTITY, [0.0, 0.0, 4.0]);
    let d = &mut f.detections[0];
    let image = Some([640, 480]);
    let cut_as = |d: &crate::detections::Detection3D, image: Option<[usize; 2]>, motion| {
        measurement(
            &crate::geometry::Rigid::IDENTITY,
            d,
            &d.pose,
            (LengthAxis::Unknown, motion),
            image,
        )
        .cut_by_image
    };
    let cut = |d: &crate::detections::Detection3D, image| cut_as(d, image, ClassMotion::Any);
    for (b, at_border) in [
        ([3, 3, 636, 476], false),
        ([2, 100, 300, 200], true),
        ([100, 2, 300, 200], true),
        ([100, 100, 637, 200], true),
        ([100, 100, 300, 477], true),
        ([0, 0, 639, 479], true),
    ] {
        d.bbox = crate::image::PixelBox {
            x1: b[0],
            y1: b[1],
            x2: b[2],
            y2: b[3],
        };
        d.pose.surface = SurfacePoint::Median;
        assert_eq!(cut(d, image), at_border, "{b:?}");
        assert!(!cut(d, None), "no image size: never cut");
        // A surface point on the silhouette away from a left or right border is the object's
        // own (geometry chose it for a box at one of those borders): only a cut above or below
        // still counts.
        d.pose.surface = SurfacePoint::LeftEdge;
        assert_eq!(cut(d, image), b[1] <= 2 || b[3] >= 477, "{b:?}");
        // A vehicle's published velocity has no vertical part, so a cut above or below (its
        // surface point sliding up or down as more of it comes into view) does not count; a
        // median at a left or right border still does.
        assert!(!cut_as(d, image, ClassMotion::Drives), "{b:?}");
        d.pose.surface = SurfacePoint::Median;
        let sideways = b[0] <= 2 || b[2] >= 637;
        assert_eq!(cut_as(d, image, ClassMotion::Drives), sideways, "{b:?}");
        assert_eq!(cut_as(d, image, ClassMotion::Carried), at_border, "{b:?}");
    }
    d.pose.surface = SurfacePoint::Median;
    // The surface point and the points reach the tracker with it.
    let m = measurement(
        &crate::geometry::Rigid::IDENTITY,
        d,
        &d.pose,
        (LengthAxis::Unknown, ClassMotion::Any),
        image,
    );
    assert_eq!(
        (m.surface_m, m.surface, m.points),
        (d.pose.surface_m, d.pose.surface, d.pose.points)
    );
}

#[test]
fn a_mover_coming_in_at_the_border_is_fitted_through_its_edge() {
    // A forklift at 6 Hz driving 1.2 m/s along x into the image from its left border: for its
    // first 12 frames the box reaches that border and the surface point is the silhouette
    // still in view (its front, moving with it), then the whole is in view and the median of
    // its visible side (half a metre behind, which the run's own offset absorbs) is. From
    // the fifth frame on, the fitted velocity reads the speed, through the change of kind.
    let mut t = Tracker::new(TrackerConfig::default());
    let (mut out, mut ev) = (Vec::new(), Vec::new());
    for k in 0..24u64 {
        let s = k as f64 / 6.0;
        let front = 2.0 + 1.2 * s;
        let mut m = det(4, [front - 1.6, 6.0, 1.1]);
        if k < 12 {
            m.surface = SurfacePoint::RightEdge;
            m.surface_m = [front, 5.4, 1.0];
            // The kept points grow as the forklift comes into view: no new run for an edge.
            m.points = 200 + 300 * k as usize;
        } else {
            m.surface_m = [front - 0.5, 5.4, 1.0];
        }
        t.update((s * 1e9) as u64, &[m], &mut out, &mut ev);
        let v = out[0].velocity_mps;
        if k >= 4 {
            assert!(
                (v[0] - 1.2).abs() < 0.05 && v[1].abs() < 0.01,
                "frame {k}: {v:?}"
            );
        }
    }
}

#[test]
fn two_cameras_in_turn_give_the_filters_velocity_not_a_line_through_both_views() {
    // One robot's two cameras see a pallet truck driving 1.5 m/s in alternate frames, their
    // surface points 0.3 m apart (each sees another side). Every change of camera starts a
    // run, so no line holds three points of one view: the filter's velocity is published,
    // never one from the step between the views.
    let run = |velocity_fit: bool| {
        let mut t = Tracker::new(TrackerConfig {
            velocity_fit,
            ..Default::default()
        });
        let (mut out, mut ev) = (Vec::new(), Vec::new());
        (0..40u64)
            .map(|k| {
                let s = k as f64 * 0.05;
                let source = (k % 2) as u8;
                let mut m = det(2, [4.0 + 1.5 * s, 0.0, 0.6]);
                m.surface_m[1] += 0.3 * f64::from(source);
                t.update_from(source, (s * 1e9) as u64, None, &[m], &mut out, &mut ev);
                (out[0].id, out[0].velocity_mps)
            })
            .collect::<Vec<_>>()
    };
    assert_eq!(run(true), run(false));
}

#[test]
fn a_vehicle_that_drives_off_along_its_length_reads_its_speed_a_frame_after_its_start() {
    // The pallet truck of `start_with_flips` (its length along x, driving off at 1.4 m/s after
    // frame 12), as a class that drives and as one of which nothing is known.
    let (drives, any) = (
        start_with_flips_as(true, ClassMotion::Drives),
        start_with_flips(true),
    );
    for (k, (d, a)) in drives.iter().zip(&any).enumerate() {
        assert_eq!(
            (d.0, d.1),
            (a.0, a.1),
            "frame {k}: the same track and centre"
        );
        match k {
            ..=12 => assert!(start_error(d.2, k) < 0.05, "frame {k} standing: {:?}", d.2),
            // The fit's line along the length is published at once, while the filter is not
            // yet sure enough of the motion for a class that may not drive.
            14..=16 => {
                assert!(start_error(d.2, k) < 0.1, "frame {k}: {:?}", d.2);
                assert!(start_error(a.2, k) > 1.3, "frame {k}: {:?}", a.2);
            }
            // The filter agrees; a vehicle's velocity has no vertical part (the test below).
            17.. => assert_eq!(d.2, [a.2[0], a.2[1], 0.0], "frame {k}: {:?}", a.2),
            _ => {}
        }
    }
}

#[test]
fn a_vehicles_velocity_has_no_vertical_part() {
    // A pallet truck driving 1 m/s along its length (x) for 3 s at 6 Hz, its surface point
    // rising 0.2 m/s as more of it comes into view from above, its centre's height jittering
    // 5 cm and its pose flipping (`flip_m`): the fitted line climbs, but a vehicle drives on
    // the floor.
    let run = |motion: ClassMotion| {
        let mut t = Tracker::new(TrackerConfig::default());
        let mut noise = Noise(7);
        let (mut out, mut ev) = (Vec::new(), Vec::new());
        let mut v = [0.0; 3];
        for k in 0..18u64 {
            let s = k as f64 / 6.0;
            let mut m = det(2, [4.0 + s + flip_m(k), 0.0, 0.6 + noise.normal(0.05)]);
            (m.yaw_rad, m.motion) = (0.0, motion);
            m.surface_m = [4.0 + s, 0.0, 0.4 + 0.2 * s];
            t.update((s * 1e9) as u64, &[m], &mut out, &mut ev);
            v = out[0].velocity_mps;
        }
        v
    };
    let (drives, any) = (run(ClassMotion::Drives), run(ClassMotion::Any));
    assert!((any[2] - 0.2).abs() < 0.02, "{any:?}");
    assert_eq!(drives[2], 0.0, "{drives:?}");
    assert_eq!(drives, [any[0], any[1], 0.0]);
    assert!((drives[0] - 1.0).abs() < 0.05, "{drives:?}");
}

#[test]
fn how_a_class_moves_decides_when_a_sliding_surface_point_is_published() {
    // The standing pallet of
    // `a_standing_objects_sliding_surface_point_is_not_published_as_motion` (centre jittering
    // 1 cm and flipping, here its length along x), its surface point sliding 0.3 m/s across
    // its length or along it, as a class of each motion.
    let run = |motion: ClassMotion, along: bool| {
        velocities(3, 30, |k, s, noise| {
            let c = [
                5.0 + flip_m(k) + noise.normal(0.01),
                noise.normal(0.01),
                0.07,
            ];
            let mut m = det(1, c);
            (m.yaw_rad, m.motion) = (0.0, motion);
            m.surface_m = if along {
                [5.0 + 0.3 * s, 0.0, 0.07]
            } else {
                [5.0, 0.3 * s, 0.07]
            };
            m
        })
    };
    // (The flipping centres move the filter's velocity by up to 2.5 cm/s.)
    let still = |v: &[f64; 3]| v.iter().all(|x| x.abs() < 0.025);
    for along in [false, true] {
        let any = run(ClassMotion::Any, along);
        // A new track may move (0.5): for its first second the fit is published.
        assert!(any[3..7].iter().all(|v| v[0].hypot(v[1]) > 0.15), "{any:?}");
        assert!(any[7..].iter().all(still), "{any:?}");
        // A carried class waits for the filter to give it even odds of moving: never here.
        let carried = run(ClassMotion::Carried, along);
        assert!(carried.iter().all(still), "{carried:?}");
    }
    // A vehicle whose fit runs across its length is published as any class is; one whose fit
    // runs along it, faster than DRIVE_MIN_SPEED_MPS, is taken to drive (what it costs: a
    // standing vehicle whose surface point slides along it reads as driving).
    let horizontal = |vs: Vec<[f64; 3]>| vs.iter().map(|v| [v[0], v[1]]).collect::<Vec<_>>();
    assert_eq!(
        horizontal(run(ClassMotion::Drives, false)),
        horizontal(run(ClassMotion::Any, false))
    );
    let along = run(ClassMotion::Drives, true);
    assert!(
        along[7..]
            .iter()
            .all(|v| (0.25..0.3).contains(&v[0]) && v[1].abs() < 1e-9),
        "{along:?}"
    );
}

#[test]
fn a_fitted_velocity_is_published_by_its_classs_motion() {
    let at = |deg: f64, speed: f64| {
        let a = deg.to_radians();
        [speed * a.cos(), speed * a.sin(), 0.0]
    };
    let yaw = 30f64.to_radians();
    // Any class: the filter's probability alone.
    assert!(!publishes_fit(ClassMotion::Any, 0.19, &at(30.0, 1.0), yaw));
    assert!(publishes_fit(ClassMotion::Any, 0.2, &at(120.0, 1.0), yaw));
    // Carried: even odds.
    assert!(!publishes_fit(
        ClassMotion::Carried,
        0.49,
        &at(30.0, 1.0),
        yaw
    ));
    assert!(publishes_fit(
        ClassMotion::Carried,
        0.5,
        &at(120.0, 1.0),
        yaw
    ));
    // Drives: along the length axis (either way), fast enough, whatever the filter says.
    let drives = |p, v: [f64; 3]| publishes_fit(ClassMotion::Drives, p, &v, yaw);
    assert!(drives(0.01, at(40.0, 0.3)));
    assert!(drives(0.01, at(30.0 + 180.0 - 14.0, 0.3)), "backwards");
    assert!(!drives(0.01, at(50.0, 0.3)), "20 degrees off");
    assert!(
        !drives(0.01, at(30.0, 0.2)),
        "slower than DRIVE_MIN_SPEED_MPS"
    );
    assert!(drives(0.2, at(120.0, 0.3)), "across, as any class");
    // Up does not count towards the speed.
    assert!(!drives(0.01, [0.1, 0.1 * yaw.tan(), 1.0]));
}

#[test]
fn a_vehicle_whose_surface_point_slides_back_along_it_reads_its_centres_speed() {
    // A forklift driving 1 m/s along its length (x) at 6 Hz, coming nearer: a little more of
    // it comes into view each frame (its kept points grow 5 % a frame, one view), and its
    // surface point slides back along it, moving 0.6 m/s. Its amodal centre jitters 1 cm, or
    // also flips (`flip_m`).
    let run = |flips: bool| {
        let speeds = velocities(11, 18, |k, s, noise| {
            let off = if flips { flip_m(k) } else { 0.0 };
            let mut m = det(
                3,
                [4.0 + s + off + noise.normal(0.01), noise.normal(0.01), 0.9],
            );
            (m.yaw_rad, m.motion) = (0.0, ClassMotion::Drives);
            m.surface_m = [3.0 + 0.6 * s, 0.0, 0.9];
            m.points = (1000.0 * 1.05f64.powi(k as i32)) as usize;
            m
        });
        speeds.iter().map(|v| v[0]).collect::<Vec<_>>()
    };
    // The centres' line is as long as the surface point's from the fifth frame on (shrunk a
    // little by its significance there).
    let steady = run(false);
    assert!(steady[4] > 0.9, "{steady:?}");
    assert!(
        steady[5..].iter().all(|v| (v - 1.0).abs() < 0.05),
        "{steady:?}"
    );
    // Flipping centres hold no line: the surface point's fit is published, and reads its
    // slide.
    let flipping = run(true);
    assert!(
        flipping[6..].iter().all(|v| (v - 0.6).abs() < 0.03),
        "{flipping:?}"
    );
}

#[test]
fn the_centres_line_is_published_when_it_is_longer_or_as_long_and_long_enough() {
    let f = |v: f64, points: usize| {
        Some(fit::Fitted {
            velocity: [v, 0.0, 0.0],
            points,
        })
    };
    let n = CENTRE_FIT_MIN_POINTS;
    let speed = |p: Option<fit::Fitted>| p.map(|p| p.velocity[0]);
    // (surface, centre) -> which is published (1.0: the surface point's, 2.0: the centres').
    for (surface, centre, published) in [
        (f(1.0, 3), f(2.0, 4), Some(2.0)),
        (f(1.0, 4), f(2.0, 4), Some(1.0)),
        (f(1.0, n), f(2.0, n), Some(2.0)),
        (f(1.0, n + 1), f(2.0, n), Some(1.0)),
        (None, f(2.0, n - 1), None),
        (None, f(2.0, n), Some(2.0)),
        (f(1.0, 3), None, Some(1.0)),
        (None, None, None),
    ] {
        assert_eq!(
            speed(published_fit(surface, centre)),
            published,
            "{surface:?} {centre:?}"
        );
    }
    // A stretch of centres shorter than `centre_fit_least` (not searched for) is never the
    // one published.
    for surface in [None, f(1.0, 3), f(1.0, n - 1), f(1.0, n), f(1.0, 16)] {
        for points in 3..=16 {
            let centres = speed(published_fit(surface, f(2.0, points))) == Some(2.0);
            assert_eq!(
                centres,
                points >= centre_fit_least(surface),
                "{surface:?} {points}"
            );
        }
    }
}
