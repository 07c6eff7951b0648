//! One rendered image with its ground truth: the ideal render, the sensor model, and BOP's
//! per-instance statistics, all from reusable buffers ([`FrameGenerator`]).
//!
//! Ground truth comes from the ideal geometry, before the sensor model touches the depth:
//! - the visible mask of an instance is the set of pixels whose nearest surface is that
//!   instance; `bbox_visib` is its bounding box and `px_count_visib` its size;
//! - `px_count_all` is the size of the instance's silhouette rendered alone (within the image),
//!   `px_count_valid` the part of the silhouette with a valid depth reading in the written depth
//!   image (BOP's meaning), `visib_fract = px_count_visib / px_count_all`;
//! - `bbox_obj` bounds the whole silhouette's projection, not clipped to the image (like BOP,
//!   which renders into an enlarged image for it).
//!
//! Listing: an image lists the scene's instances whose silhouette covers at least one pixel of
//! the image (so also fully occluded ones, with `px_count_visib` 0 and `bbox_visib`
//! `[-1, -1, 0, 0]`), in the scene's instance order. BOP lists every object of a scene in
//! every image; we leave out the ones outside the field of view to keep the files small. The
//! data set's [`super::LabelPolicy`] then decides which of these an image's files list.

use super::render::{Renderer, Rigid};
use super::rng::Rng;
use super::scene::Scene;
use super::sensor::{SensorKind, SensorModel};
use crate::geometry::Intrinsics;

/// Ground truth of one instance in one image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InstanceGt {
    /// Index into [`Scene::instances`]; the visible mask is `ids == instance + 1`.
    pub instance: usize,
    pub obj_id: u32,
    /// Model-to-camera rotation, row-major.
    pub r_m2c: [f64; 9],
    /// Model-to-camera translation, millimetres.
    pub t_m2c_mm: [f64; 3],
    pub bbox_obj: [i64; 4],
    pub bbox_visib: [i64; 4],
    pub px_count_all: u64,
    pub px_count_valid: u64,
    pub px_count_visib: u64,
    pub visib_fract: f64,
    /// The instance's world-frame velocity, m/s.
    pub velocity_mps: [f64; 3],
}

/// The camera of a generated data set.
pub fn intrinsics_for(sensor: SensorKind, width: usize, height: usize) -> Intrinsics {
    let f = 0.5 * width as f64 / (0.5 * sensor.hfov_deg().to_radians()).tan();
    Intrinsics {
        fx: f,
        fy: f,
        cx: (width as f64 - 1.0) / 2.0,
        cy: (height as f64 - 1.0) / 2.0,
    }
}

/// Millimetres per raw depth unit in the written depth PNGs (1 mm, up to 65.5 m).
pub const DEPTH_SCALE_MM: f64 = 1.0;

/// Renders frames and computes their ground truth; every buffer is reused.
#[derive(Debug, Clone)]
pub struct FrameGenerator {
    pub renderer: Renderer,
    sensor: SensorModel,
    ideal_m: Vec<f64>,
    measured_m: Vec<f64>,
    /// Instance id per pixel: 0 = no ground truth, else instance index + 1.
    pub ids: Vec<u16>,
    /// RGB, 3 bytes a pixel.
    pub rgb: Vec<u8>,
    ir: Vec<u8>,
    /// Raw depth as written: millimetres / [`DEPTH_SCALE_MM`], 0 = no reading.
    pub depth_raw: Vec<u16>,
    pub gt: Vec<InstanceGt>,
    /// The last frame's world-to-camera transform.
    pub world_to_camera: Rigid,
    visib: Vec<(u64, [usize; 4])>,
}

impl FrameGenerator {
    pub fn new(width: usize, height: usize, sensor: SensorKind) -> Self {
        Self {
            renderer: Renderer::new(width, height, intrinsics_for(sensor, width, height)),
            sensor: SensorModel::new(sensor),
            ideal_m: Vec::new(),
            measured_m: Vec::new(),
            ids: Vec::new(),
            rgb: Vec::new(),
            ir: Vec::new(),
            depth_raw: Vec::new(),
            gt: Vec::new(),
            world_to_camera: Rigid::IDENTITY,
            visib: Vec::new(),
        }
    }

    pub fn width(&self) -> usize {
        self.renderer.width
    }

    pub fn height(&self) -> usize {
        self.renderer.height
    }

    pub fn intrinsics(&self) -> Intrinsics {
        self.renderer.intrinsics
    }

    /// The ideal planar depth of the last frame, metres (0 = no surface).
    pub fn ideal_depth_m(&self) -> &[f64] {
        &self.ideal_m
    }

    /// Renders image `index` of `count` of `scene`, applies the sensor model with noise from
    /// `rng`, and computes the ground truth.
    pub fn generate(&mut self, scene: &Scene, index: usize, count: usize, rng: &mut Rng) {
        let cam = scene.path.world_to_camera(index, count);
        self.generate_from(scene, &cam, rng);
    }

    /// Like [`FrameGenerator::generate`] from an explicit camera pose.
    pub fn generate_from(&mut self, scene: &Scene, world_to_camera: &Rigid, rng: &mut Rng) {
        let (w, h) = (self.width(), self.height());
        self.world_to_camera = *world_to_camera;
        self.renderer.render(&scene.world, world_to_camera);
        self.renderer.depth_into(&mut self.ideal_m);
        self.renderer
            .resolve(&scene.world, &mut self.ids, &mut self.rgb, &mut self.ir);
        let fx = self.renderer.intrinsics.fx;
        self.sensor.apply(
            &self.ideal_m,
            &self.ir,
            (w, h),
            fx,
            rng,
            &mut self.measured_m,
        );
        self.depth_raw.clear();
        self.depth_raw.extend(self.measured_m.iter().map(|&d| {
            let raw = (d * 1000.0 / DEPTH_SCALE_MM).round();
            if d.is_finite() && (1.0..=f64::from(u16::MAX)).contains(&raw) {
                raw as u16
            } else {
                0
            }
        }));
        // Visible counts and boxes, one pass over the id buffer.
        let n_inst = scene.instances.len();
        self.visib.clear();
        self.visib
            .resize(n_inst + 1, (0, [usize::MAX, usize::MAX, 0, 0]));
        for (i, &id) in self.ids.iter().enumerate() {
            if id != 0 {
                if let Some((count, b)) = self.visib.get_mut(usize::from(id)) {
                    let (u, v) = (i % w, i / w);
                    *count += 1;
                    b[0] = b[0].min(u);
                    b[1] = b[1].min(v);
                    b[2] = b[2].max(u);
                    b[3] = b[3].max(v);
                }
            }
        }
        self.gt.clear();
        for (k, inst) in scene.instances.iter().enumerate() {
            let raw = &self.depth_raw;
            let cov = self
                .renderer
                .coverage(&scene.world, inst.group, world_to_camera, |i| raw[i] != 0);
            if cov.px_all == 0 {
                continue;
            }
            let (px_visib, b) = self.visib[k + 1];
            let bbox_visib = if px_visib > 0 {
                [
                    b[0] as i64,
                    b[1] as i64,
                    (b[2] - b[0] + 1) as i64,
                    (b[3] - b[1] + 1) as i64,
                ]
            } else {
                [-1, -1, 0, 0]
            };
            let bbox_obj = cov
                .bbox
                .map(|[x1, y1, x2, y2]| [x1, y1, x2 - x1 + 1, y2 - y1 + 1])
                .unwrap_or([-1, -1, 0, 0]);
            let m2c = world_to_camera.compose(&inst.model_to_world);
            let mut r_m2c = [0.0; 9];
            for i in 0..3 {
                for j in 0..3 {
                    r_m2c[3 * i + j] = m2c.r[i][j];
                }
            }
            self.gt.push(InstanceGt {
                instance: k,
                obj_id: inst.kind.obj_id(),
                r_m2c,
                t_m2c_mm: m2c.t.map(|v| v * 1000.0),
                bbox_obj,
                bbox_visib,
                px_count_all: cov.px_all as u64,
                px_count_valid: cov.px_valid as u64,
                px_count_visib: px_visib,
                visib_fract: px_visib as f64 / cov.px_all as f64,
                velocity_mps: inst.velocity_mps,
            });
        }
    }

    /// Writes the visible mask of ground-truth entry `gt` (0/255 per pixel) into `out`.
    pub fn mask_into(&self, gt: &InstanceGt, out: &mut Vec<u8>) {
        let id = gt.instance + 1;
        out.clear();
        out.extend(
            self.ids
                .iter()
                .map(|&v| if usize::from(v) == id { 255 } else { 0 }),
        );
    }
}
