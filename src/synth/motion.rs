//! Moving objects, the ground truth for tracking: forklifts and pallet trucks driving through a
//! scene at constant velocity while the robot drives its path ([`Motion`]).
//!
//! Time: the robot drives its path at [`Motion::robot_speed_mps`], so image `i` is taken at
//! `distance_m(i) / speed` seconds ([`image_time_s`]). A mover stands, drives in a straight line
//! heading where it goes for 3 s or more (up to the whole scene), and stands again, like a forklift
//! between two pick-ups. It is placed where the camera sees it in at least a quarter of the images,
//! three of them while it drives: within the field of view, and with nothing of the scene on the
//! line of sight to it (a mover in the next aisle, behind the racking, is never in sight); it never
//! passes through anything standing on the floor (every box reaching into the mover's height,
//! racks, walls and the other movers included), and never comes within a metre of the camera.
//! Placements that cannot be found within a bounded number of tries are left out (a scene may hold
//! fewer movers than asked for).
//!
//! Movers are drawn from their own random stream after the scene is built, so a scene without
//! movers is the same scene as before they existed.

use super::model::{Look, ModelKind};
use super::render::Rigid;
use super::rng::Rng;
use super::scene::{Instance, Mover, Scene};
use super::sight::Blockers;

/// How a data set's scenes move.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion {
    /// Movers asked for per scene.
    pub movers: u32,
    /// The robot's speed along its path, m/s: sets the time between images.
    pub robot_speed_mps: f64,
}

/// The default robot speed: the top of the tracking goals' range.
pub const DEFAULT_ROBOT_SPEED_MPS: f64 = 1.5;
/// The fastest robot accepted, m/s.
pub const MAX_ROBOT_SPEED_MPS: f64 = 10.0;
/// Most movers a scene may ask for.
pub const MAX_MOVERS: u32 = 16;
/// The movers' speeds, m/s (a walking pallet truck to a forklift at a brisk drive).
pub const MOVER_SPEED_MPS: (f64, f64) = (0.3, 2.0);

impl Default for Motion {
    fn default() -> Self {
        Self {
            movers: 0,
            robot_speed_mps: DEFAULT_ROBOT_SPEED_MPS,
        }
    }
}

/// When image `index` of `count` is taken, seconds from the scene's start.
pub fn image_time_s(scene: &Scene, index: usize, count: usize, robot_speed_mps: f64) -> f64 {
    if robot_speed_mps > 0.0 {
        scene.path.distance_m(index, count) / robot_speed_mps
    } else {
        0.0
    }
}

/// Placement tries per mover.
const TRIES: usize = 600;
/// The shortest drive, seconds.
const MIN_DRIVE_S: f64 = 3.0;
/// Heights that block a mover, metres (above painted floor marks, below a forklift's guard).
const BLOCK_Z: (f64, f64) = (0.03, 2.3);
/// Closest a mover's footprint circle comes to the camera, metres.
const CAMERA_CLEARANCE_M: f64 = 1.0;

/// Adds up to `n` movers to `scene` (images `count`, field of view `hfov_rad`), drawn from
/// `rng`. Returns how many were added.
pub fn add_movers(
    scene: &mut Scene,
    rng: &mut Rng,
    n: u32,
    count: usize,
    robot_speed_mps: f64,
    hfov_rad: f64,
) -> usize {
    let count = count.max(1);
    let cams: Vec<Rigid> = (0..count)
        .map(|i| scene.path.world_to_camera(i, count))
        .collect();
    let centres: Vec<[f64; 3]> = cams.iter().map(|c| c.inverse().t).collect();
    let times: Vec<f64> = (0..count)
        .map(|i| image_time_s(scene, i, count, robot_speed_mps))
        .collect();
    let obstacles = scene.world.box_bounds_between(BLOCK_Z.0, BLOCK_Z.1);
    // What may stand between the camera and a mover: everything above the floor's marks.
    let blockers = Blockers::new(&scene.world.box_bounds_between(BLOCK_Z.0, f64::INFINITY));
    let sight = Sight {
        times: &times,
        cams: &cams,
        centres: &centres,
        tan_half: (0.5 * hfov_rad).tan(),
        blockers: &blockers,
    };
    let mut added = 0;
    let t_end = times.last().copied().unwrap_or(0.0);
    // The footprint-centre paths and radii of the movers placed so far.
    let mut placed: Vec<(Lane, f64)> = Vec::new();
    for _ in 0..n.min(MAX_MOVERS) {
        let kind = if rng.chance(0.55) {
            ModelKind::Forklift
        } else {
            ModelKind::PalletTruck
        };
        let (lo, size) = kind.model_box();
        let half = [0.5 * size[0] + 0.05, 0.5 * size[1] + 0.05];
        let radius = half[0].hypot(half[1]);
        // The model box's centre in the model frame (the frame's origin is under it).
        let mid = [lo[0] + 0.5 * size[0], lo[1] + 0.5 * size[1]];
        let mut found = None;
        for _ in 0..TRIES {
            let k = rng.int(0, count - 1);
            let fwd = cams[k].r[2];
            let heading = fwd[1].atan2(fwd[0]);
            let dist = rng.range(3.0, 10.0);
            let bearing = heading + rng.range(-0.8, 0.8) * (0.5 * hfov_rad);
            let at = [
                centres[k][0] + dist * bearing.cos(),
                centres[k][1] + dist * bearing.sin(),
            ];
            let course = if rng.chance(0.5) {
                heading
                    + if rng.chance(0.5) {
                        0.0
                    } else {
                        std::f64::consts::PI
                    }
            } else {
                rng.range(0.0, std::f64::consts::TAU)
            } + rng.normal() * 0.05;
            let speed = rng.range(MOVER_SPEED_MPS.0, MOVER_SPEED_MPS.1);
            let v = [speed * course.cos(), speed * course.sin()];
            // A drive window around image k's time.
            let drive = if t_end <= MIN_DRIVE_S {
                (0.0, t_end.max(MIN_DRIVE_S))
            } else {
                let d = rng.range(MIN_DRIVE_S, t_end);
                let t0 = (times[k] - rng.range(0.0, d)).clamp(0.0, t_end - d);
                (t0, t0 + d)
            };
            let lane = Lane {
                start: [
                    at[0] - v[0] * (times[k] - drive.0),
                    at[1] - v[1] * (times[k] - drive.0),
                ],
                v,
                drive,
            };
            let ok = clear_path(
                &lane, course, half, &times, &centres, &obstacles, &placed, radius,
            ) && sight.seen_enough(&lane);
            if ok {
                found = Some((lane, course));
                break;
            }
        }
        let Some((lane, course)) = found else {
            continue;
        };
        let start = lane.start;
        let v = lane.v;
        let Ok(id) = u16::try_from(scene.instances.len() + 1) else {
            break;
        };
        // The model frame's origin goes where the footprint's centre minus its offset lands.
        let (s, c) = course.sin_cos();
        let origin = [
            start[0] - (c * mid[0] - s * mid[1]),
            start[1] - (s * mid[0] + c * mid[1]),
            0.0,
        ];
        let model_to_world = Rigid::yaw_translation(course, origin);
        let look = Look::random(kind, rng);
        let parts = kind.parts(&look);
        let light = scene.light;
        let group = scene.world.add_object(&parts, &model_to_world, id, &light);
        let mover = Mover {
            instance: scene.instances.len(),
            start: model_to_world,
            velocity_mps: [v[0], v[1], 0.0],
            drive_s: lane.drive,
        };
        scene.movers.push(mover);
        scene.instances.push(Instance {
            kind,
            model_to_world,
            group,
            velocity_mps: mover.at(0.0).1,
        });
        placed.push((lane, radius));
        added += 1;
    }
    added
}

/// A mover's footprint centre: at `start` until `drive.0`, then at velocity `v` until
/// `drive.1`, then standing.
#[derive(Debug, Clone, Copy)]
struct Lane {
    start: [f64; 2],
    v: [f64; 2],
    drive: (f64, f64),
}

impl Lane {
    fn at(&self, t: f64) -> [f64; 2] {
        let s = t.clamp(self.drive.0, self.drive.1) - self.drive.0;
        [self.start[0] + self.v[0] * s, self.start[1] + self.v[1] * s]
    }
}

/// Whether a mover with footprint half extents `half` on `lane`, heading `course`, stays clear
/// of the obstacles along its whole drive, and of the camera and the other movers at every image
/// time.
#[allow(clippy::too_many_arguments)]
fn clear_path(
    lane: &Lane,
    course: f64,
    half: [f64; 2],
    times: &[f64],
    cameras: &[[f64; 3]],
    obstacles: &[([f64; 3], [f64; 3])],
    others: &[(Lane, f64)],
    radius: f64,
) -> bool {
    let (s, c) = course.sin_cos();
    // The footprint's axis-aligned reach.
    let reach = [
        half[0] * c.abs() + half[1] * s.abs(),
        half[0] * s.abs() + half[1] * c.abs(),
    ];
    let (t0, t1) = lane.drive;
    let (a, b) = (lane.at(t0), lane.at(t1));
    let swept_lo = [a[0].min(b[0]) - reach[0], a[1].min(b[1]) - reach[1]];
    let swept_hi = [a[0].max(b[0]) + reach[0], a[1].max(b[1]) + reach[1]];
    let near: Vec<&([f64; 3], [f64; 3])> = obstacles
        .iter()
        .filter(|(lo, hi)| {
            lo[0] < swept_hi[0] && hi[0] > swept_lo[0] && lo[1] < swept_hi[1] && hi[1] > swept_lo[1]
        })
        .collect();
    // Samples every 0.1 m of the drive.
    let length = (b[0] - a[0]).hypot(b[1] - a[1]);
    let steps = ((length / 0.1).ceil() as usize).clamp(1, 10_000);
    for k in 0..=steps {
        let p = lane.at(t0 + (t1 - t0) * k as f64 / steps as f64);
        let (lo, hi) = (
            [p[0] - reach[0], p[1] - reach[1]],
            [p[0] + reach[0], p[1] + reach[1]],
        );
        if near
            .iter()
            .any(|(a, b)| a[0] < hi[0] && b[0] > lo[0] && a[1] < hi[1] && b[1] > lo[1])
        {
            return false;
        }
    }
    for (&t, cam) in times.iter().zip(cameras) {
        let p = lane.at(t);
        if (p[0] - cam[0]).hypot(p[1] - cam[1]) < radius + CAMERA_CLEARANCE_M {
            return false;
        }
        for (other, r) in others {
            let q = other.at(t);
            if (p[0] - q[0]).hypot(p[1] - q[1]) < radius + r + 0.3 {
                return false;
            }
        }
    }
    true
}

/// The camera's views along its path, and what may block them.
struct Sight<'a> {
    /// Each image's time, world-to-camera transform and camera centre.
    times: &'a [f64],
    cams: &'a [Rigid],
    centres: &'a [[f64; 3]],
    /// `tan` of half the horizontal field of view.
    tan_half: f64,
    /// The boxes that may stand in the line of sight.
    blockers: &'a Blockers,
}

/// The height of a mover's point that must be in sight, metres (below a pallet truck's top).
const SIGHT_Z_M: f64 = 0.8;

impl Sight<'_> {
    /// Whether the footprint centre (at [`SIGHT_Z_M`]) is in front of the camera, within the
    /// horizontal field of view and 12 m, with no blocker on the line of sight to it, in at
    /// least a quarter of the images (and at least three), three of them while it drives.
    fn seen_enough(&self, lane: &Lane) -> bool {
        let need = (self.times.len() / 4).max(3).min(self.times.len());
        let (mut seen, mut seen_driving) = (0, 0);
        for ((&t, cam), &eye) in self.times.iter().zip(self.cams).zip(self.centres) {
            let q = lane.at(t);
            let target = [q[0], q[1], SIGHT_Z_M];
            let p = cam.apply(target);
            let in_view = p[2] > 1.0 && p[2] < 12.0 && p[0].abs() < self.tan_half * p[2];
            if in_view && self.blockers.clear(eye, target) {
                seen += 1;
                seen_driving += usize::from((lane.drive.0..lane.drive.1).contains(&t));
            }
        }
        seen >= need && seen_driving >= need.min(3)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::scene::{build_family_scene, Family, LayoutParams};
    use crate::synth::sight::segment_hits_box;

    fn scene_with_movers(family: Family, seed: u64, images: usize) -> (Scene, usize) {
        let mut scene = build_family_scene(family, seed, 1, &LayoutParams { images });
        let mut rng = Rng::for_stream(seed, &[9, 1]);
        let n = add_movers(&mut scene, &mut rng, 3, images, 1.5, 70f64.to_radians());
        (scene, n)
    }

    #[test]
    fn both_families_get_movers_that_drive_and_keep_clear_of_the_camera() {
        for family in [Family::Aisle, Family::Staging] {
            let mut total = 0;
            for seed in 1..=4 {
                let images = 40;
                let (mut scene, n) = scene_with_movers(family, seed, images);
                total += n;
                assert_eq!(scene.movers.len(), n);
                for m in scene.movers.clone() {
                    let v = m.velocity_mps;
                    let speed = v[0].hypot(v[1]);
                    assert!(
                        (MOVER_SPEED_MPS.0..=MOVER_SPEED_MPS.1).contains(&speed),
                        "{speed}"
                    );
                    assert_eq!(v[2], 0.0);
                    let (t0, t1) = m.drive_s;
                    assert!(t1 - t0 >= MIN_DRIVE_S - 1e-9 && t0 >= 0.0, "{t0} {t1}");
                    // Heading where it goes.
                    let inst = scene.instances[m.instance];
                    let x = inst.model_to_world.rotate([1.0, 0.0, 0.0]);
                    let along = (x[0] * v[0] + x[1] * v[1]) / speed;
                    assert!((along - 1.0).abs() < 1e-9, "{along}");
                    // While it drives: the instance and its render group are where v * t says,
                    // with velocity v; after it stops: at the end, standing.
                    let (lo0, _) = scene.world.group_bounds(inst.group).unwrap();
                    let mid = 0.5 * (t0 + t1);
                    scene.set_time(mid);
                    let moved = scene.instances[m.instance];
                    let (lo1, _) = scene.world.group_bounds(inst.group).unwrap();
                    assert_eq!(moved.velocity_mps, v);
                    for i in 0..3 {
                        let d = v[i] * (mid - t0);
                        assert!((moved.model_to_world.t[i] - m.start.t[i] - d).abs() < 1e-9);
                        assert!((lo1[i] - lo0[i] - d).abs() < 1e-9);
                    }
                    scene.set_time(t1 + 1.0);
                    let stopped = scene.instances[m.instance];
                    assert_eq!(stopped.velocity_mps, [0.0; 3]);
                    let d = v[0] * (t1 - t0);
                    assert!((stopped.model_to_world.t[0] - m.start.t[0] - d).abs() < 1e-9);
                    scene.set_time(0.0);
                    let back = scene.instances[m.instance];
                    assert!((back.model_to_world.t[0] - m.start.t[0]).abs() < 1e-9);
                }
            }
            assert!(total >= 6, "{family:?}: only {total} movers in 4 scenes");
        }
    }

    #[test]
    fn a_mover_is_placed_only_where_the_camera_sees_it_past_the_scene() {
        // Every mover's footprint centre has a clear line of sight from the camera in at least
        // a quarter of the images, with every box of the scene as it stood before the movers.
        for family in [Family::Aisle, Family::Staging] {
            for seed in 1..=3 {
                let images = 40;
                let plain = build_family_scene(family, seed, 1, &LayoutParams { images });
                // Every box tested one by one, not through the grid the placement used.
                let boxes = plain.world.box_bounds_between(BLOCK_Z.0, f64::INFINITY);
                let (mut scene, _) = scene_with_movers(family, seed, images);
                for m in scene.movers.clone() {
                    let mut clear = 0;
                    for i in 0..images {
                        let t = image_time_s(&scene, i, images, 1.5);
                        scene.set_time(t);
                        let at = scene.instances[m.instance].model_to_world;
                        let cam = scene.path.world_to_camera(i, images);
                        let eye = cam.inverse().t;
                        // The model box's centre, on the floor, lifted to the sight height.
                        let (lo, size) = scene.instances[m.instance].kind.model_box();
                        let mid = at.apply([lo[0] + 0.5 * size[0], lo[1] + 0.5 * size[1], 0.0]);
                        let target = [mid[0], mid[1], SIGHT_Z_M];
                        if boxes.iter().all(|b| !segment_hits_box(eye, target, b)) {
                            clear += 1;
                        }
                    }
                    assert!(clear >= images / 4, "{family:?} seed {seed}: {clear} clear");
                }
            }
        }
    }

    #[test]
    fn movers_do_not_change_the_rest_of_the_scene() {
        let plain = build_family_scene(Family::Aisle, 3, 1, &LayoutParams { images: 30 });
        let (moving, n) = scene_with_movers(Family::Aisle, 3, 30);
        assert_eq!(moving.instances.len(), plain.instances.len() + n);
        assert_eq!(
            moving.instances[..plain.instances.len()],
            plain.instances[..]
        );
    }

    #[test]
    fn image_times_follow_the_robot_speed() {
        let scene = build_family_scene(Family::Staging, 2, 1, &LayoutParams { images: 41 });
        let d = scene.path.distance_m(40, 41);
        assert!((image_time_s(&scene, 40, 41, 2.0) - d / 2.0).abs() < 1e-12);
        assert_eq!(image_time_s(&scene, 0, 41, 2.0), 0.0);
    }
}
