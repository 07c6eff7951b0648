//! Writing a whole synthetic data set in the BOP layout through [`crate::recording::writer`]:
//! `classes.json`, `models_info.json`, `camera.json`, then `test/SCENE_ID/` for each scene with
//! its images, masks and ground-truth JSON.
//!
//! Ids: scenes `000001..`, images `000000..` within a scene. Object ids 1-5 are the LOCO classes
//! in [`crate::detections::LOCO_CLASSES`] order; 6 and 7 are the two smaller KLT sizes, also named
//! `small_load_carrier` in `classes.json` (one BOP model per distinct box size). An `aisle` data
//! set lists obj_ids 1-7; a `staging` one all 19 of [`super::model::ModelKind::ALL`], 8-19 being the other
//! standard sizes of each class, named by their class.

use std::collections::BTreeMap;
use std::path::PathBuf;

use super::frame::{FrameGenerator, InstanceGt, DEPTH_SCALE_MM};
use super::motion::{self, Motion, MAX_MOVERS, MAX_ROBOT_SPEED_MPS};
use super::randomise::Randomisation;
use super::rng::Rng;
use super::scene::{build_family_scene, Family, LayoutParams, Scene};
use super::sensor::SensorKind;
use crate::image::RgbImage;
use crate::recording::writer::{DatasetWriter, FrameToWrite, InstanceToWrite};
use crate::recording::{DatasetCamera, GtInfo, GtPose, ModelInfo, RecordingError, SceneCamera};

/// The split the generator writes.
pub const SPLIT: &str = "test";

/// Largest image side accepted.
pub const MAX_SIDE: usize = 8192;
/// Most scenes, and most images a scene, that six-digit BOP ids can name.
pub const MAX_IDS: u32 = 999_999;

/// What to generate.
#[derive(Debug, Clone, PartialEq)]
pub struct SynthConfig {
    pub out: PathBuf,
    pub scenes: u32,
    pub images_per_scene: u32,
    pub seed: u64,
    pub sensor: SensorKind,
    pub width: usize,
    pub height: usize,
    /// Which instances each image labels.
    pub labels: LabelPolicy,
    /// Moving objects, and the robot's speed (the time between images).
    pub motion: Motion,
}

/// The default visible-pixel minimum at 640 x 480: a 20 x 20 patch.
pub const DEFAULT_MIN_VISIB_PX_VGA: u64 = 400;
/// The default visible share: BOP's evaluation threshold.
pub const DEFAULT_MIN_VISIB_FRACT: f64 = 0.1;

/// Which instances in view an image labels (lists in `scene_gt.json`), like an annotator who
/// boxes what can be recognised: at least `min_visib_px` visible pixels and at least
/// `min_visib_fract` of the silhouette visible. Unlabelled instances are scene content like any
/// distractor. `LabelPolicy::ALL` lists every instance in view, fully occluded ones included
/// (BOP's own listing).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LabelPolicy {
    pub min_visib_px: u64,
    pub min_visib_fract: f64,
}

impl LabelPolicy {
    pub const ALL: Self = Self {
        min_visib_px: 0,
        min_visib_fract: 0.0,
    };

    /// Whether entry `gt` is labelled.
    pub fn labels(&self, gt: &InstanceGt) -> bool {
        gt.px_count_visib >= self.min_visib_px && gt.visib_fract >= self.min_visib_fract
    }

    /// The default policy for `width` x `height` images: [`DEFAULT_MIN_VISIB_PX_VGA`] scaled
    /// with the image area (at least 1 pixel), and [`DEFAULT_MIN_VISIB_FRACT`].
    pub fn default_for(width: usize, height: usize) -> Self {
        let scaled = DEFAULT_MIN_VISIB_PX_VGA as f64 * (width * height) as f64 / (640.0 * 480.0);
        Self {
            min_visib_px: (scaled.round() as u64).max(1),
            min_visib_fract: DEFAULT_MIN_VISIB_FRACT,
        }
    }
}

/// Why a data set could not be generated.
#[derive(Debug, thiserror::Error)]
pub enum SynthError {
    #[error("invalid {field}: {reason}")]
    Invalid { field: &'static str, reason: String },
    #[error(transparent)]
    Recording(#[from] RecordingError),
    #[error("encoding an image: {0}")]
    Image(#[from] image::ImageError),
}

/// What was written.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SynthSummary {
    pub images: u64,
    /// Ground-truth entries written (the instances in view that [`LabelPolicy`] labels).
    pub instances: u64,
    /// Entries with at least one visible pixel, per class name.
    pub visible_per_class: BTreeMap<String, u64>,
}

impl SynthConfig {
    /// Checks the numbers before anything is written.
    pub fn validate(&self) -> Result<(), SynthError> {
        let bad = |field, reason: String| Err(SynthError::Invalid { field, reason });
        if self.scenes == 0 || self.scenes > MAX_IDS {
            return bad("scenes", format!("{} (must be 1..={MAX_IDS})", self.scenes));
        }
        if self.images_per_scene == 0 || self.images_per_scene > MAX_IDS {
            return bad(
                "images",
                format!("{} (must be 1..={MAX_IDS})", self.images_per_scene),
            );
        }
        let speed = self.motion.robot_speed_mps;
        if !(speed > 0.0 && speed <= MAX_ROBOT_SPEED_MPS) {
            return bad(
                "robot-speed",
                format!("{speed} m/s (must be in (0, {MAX_ROBOT_SPEED_MPS}])"),
            );
        }
        if self.motion.movers > MAX_MOVERS {
            return bad(
                "movers",
                format!("{} (must be 0..={MAX_MOVERS})", self.motion.movers),
            );
        }
        let f = self.labels.min_visib_fract;
        if !(0.0..=1.0).contains(&f) || f.is_nan() {
            return bad("min-visib-fract", format!("{f} (must be 0..=1)"));
        }
        for (field, v) in [("width", self.width), ("height", self.height)] {
            if !(16..=MAX_SIDE).contains(&v) {
                return bad(field, format!("{v} pixels (must be 16..={MAX_SIDE})"));
            }
        }
        Ok(())
    }
}

/// The class table of the `aisle` family: every model's `obj_id` and class name.
pub fn classes() -> BTreeMap<u32, String> {
    classes_for(Family::Aisle)
}

/// The class table of `family`'s data sets.
pub fn classes_for(family: Family) -> BTreeMap<u32, String> {
    family
        .models()
        .iter()
        .map(|k| (k.obj_id(), k.class_name().to_string()))
        .collect()
}

/// Every `aisle` model's box in millimetres.
pub fn models_info() -> BTreeMap<u32, ModelInfo> {
    models_info_for(Family::Aisle)
}

/// The model boxes of `family`'s data sets, millimetres.
pub fn models_info_for(family: Family) -> BTreeMap<u32, ModelInfo> {
    family
        .models()
        .iter()
        .map(|k| {
            let (min, size) = k.model_box();
            (
                k.obj_id(),
                ModelInfo {
                    min_mm: min.map(|v| round_um(v * 1000.0)),
                    size_mm: size.map(|v| round_um(v * 1000.0)),
                    diameter_mm: None,
                },
            )
        })
        .collect()
}

/// Rounds to six decimals: seconds to microseconds, m/s to micrometres per second.
fn round6(v: f64) -> f64 {
    (v * 1e6).round() / 1e6
}

/// Rounds millimetres to micrometres, so that `1200.0000000000002` is written as `1200.0`.
fn round_um(mm: f64) -> f64 {
    (mm * 1000.0).round() / 1000.0
}

/// Generates and writes the `aisle` data set of `cfg`. The same configuration writes the same
/// bytes.
pub fn write_dataset(cfg: &SynthConfig) -> Result<SynthSummary, SynthError> {
    write_family_dataset(cfg, Family::Aisle)
}

/// Generates and writes the data set of `cfg` with scenes of `family`. The same configuration
/// and family write the same bytes.
pub fn write_family_dataset(cfg: &SynthConfig, family: Family) -> Result<SynthSummary, SynthError> {
    write_family_dataset_with(cfg, family, None)
}

/// A scene of a data set being generated, and its randomisation's light colour when randomised.
struct SceneFrames<'a> {
    scene: Scene,
    scene_id: u32,
    randomise: Option<(&'a Randomisation, [f32; 3])>,
}

impl<'a> SceneFrames<'a> {
    fn new(
        cfg: &SynthConfig,
        family: Family,
        scene_id: u32,
        randomise: Option<&'a Randomisation>,
    ) -> Self {
        let count = cfg.images_per_scene as usize;
        let mut scene = build_family_scene(
            family,
            cfg.seed,
            u64::from(scene_id),
            &LayoutParams { images: count },
        );
        if cfg.motion.movers > 0 {
            // Stream 9: movers, drawn after the scene so that it is the same scene without them,
            // in the narrowest sensor's view so that they are the same for every sensor.
            let mut rng = Rng::for_stream(cfg.seed, &[9, u64::from(scene_id)]);
            motion::add_movers(
                &mut scene,
                &mut rng,
                cfg.motion.movers,
                count,
                cfg.motion.robot_speed_mps,
                SensorKind::narrowest_hfov_deg().to_radians(),
            );
        }
        let randomise = randomise.map(|r| {
            let tint = r.apply_to_scene(&mut scene, cfg.seed, u64::from(scene_id), count);
            (r, tint)
        });
        tracing::info!(
            scene_id,
            instances = scene.instances.len(),
            movers = scene.movers.len(),
            boxes = scene.world.box_count(),
            "synth: scene"
        );
        Self {
            scene,
            scene_id,
            randomise,
        }
    }

    /// When image `im` is taken, seconds from the scene's start.
    fn time_s(&self, cfg: &SynthConfig, im: u32) -> f64 {
        motion::image_time_s(
            &self.scene,
            im as usize,
            cfg.images_per_scene as usize,
            cfg.motion.robot_speed_mps,
        )
    }

    /// Renders image `im` into `gen` (the movers where they are then) and keeps the ground truth
    /// `cfg.labels` labels. With randomisation, returns the image as the JPEG it was degraded to.
    fn render(
        &mut self,
        gen: &mut FrameGenerator,
        cfg: &SynthConfig,
        im: u32,
        scratch: &mut Vec<f32>,
    ) -> Result<Option<Vec<u8>>, SynthError> {
        let count = cfg.images_per_scene as usize;
        if !self.scene.movers.is_empty() {
            let t = self.time_s(cfg, im);
            self.scene.set_time(t);
        }
        let mut rng = Rng::for_stream(cfg.seed, &[2, u64::from(self.scene_id), u64::from(im)]);
        let jpeg = match self.randomise {
            Some((r, tint)) => {
                let mut frame_rng =
                    Rng::for_stream(cfg.seed, &[8, u64::from(self.scene_id), u64::from(im)]);
                let base = self.scene.path.world_to_camera(im as usize, count);
                let (pose, intr) = r.camera(&base, cfg.width, cfg.height, &mut frame_rng);
                gen.renderer.intrinsics = intr;
                gen.generate_from(&self.scene, &pose, &mut rng);
                Some(r.degrade(gen, tint, &mut frame_rng, scratch)?)
            }
            None => {
                gen.generate(&self.scene, im as usize, count, &mut rng);
                None
            }
        };
        gen.gt.retain(|g| cfg.labels.labels(g));
        Ok(jpeg)
    }
}

/// Like [`write_family_dataset`], with the images and scenes randomised by `randomise` when
/// given (see [`super::randomise`]; every frame then has its own intrinsics in
/// `scene_camera.json`, and its RGB is the decoded JPEG).
pub fn write_family_dataset_with(
    cfg: &SynthConfig,
    family: Family,
    randomise: Option<&Randomisation>,
) -> Result<SynthSummary, SynthError> {
    cfg.validate()?;
    let mut gen = FrameGenerator::new(cfg.width, cfg.height, cfg.sensor);
    let intrinsics = gen.intrinsics();
    let writer = DatasetWriter::create(
        &cfg.out,
        &classes_for(family),
        Some(&models_info_for(family)),
        Some(&DatasetCamera {
            intrinsics,
            width: cfg.width,
            height: cfg.height,
            depth_scale: DEPTH_SCALE_MM,
        }),
    )?;
    let names = classes_for(family);
    let mut summary = SynthSummary::default();
    let mut rgb = RgbImage {
        width: cfg.width,
        height: cfg.height,
        rgb: Vec::new(),
    };
    let mut masks: Vec<Vec<u8>> = Vec::new();
    let mut scratch = Vec::new();
    for scene_id in 1..=cfg.scenes {
        let mut frames = SceneFrames::new(cfg, family, scene_id, randomise);
        let mut sw = writer.scene(SPLIT, scene_id)?;
        for im in 0..cfg.images_per_scene {
            frames.render(&mut gen, cfg, im, &mut scratch)?;
            std::mem::swap(&mut rgb.rgb, &mut gen.rgb);
            while masks.len() < gen.gt.len() {
                masks.push(Vec::new());
            }
            for (g, m) in gen.gt.iter().zip(masks.iter_mut()) {
                gen.mask_into(g, m);
            }
            let instances: Vec<InstanceToWrite<'_>> = gen
                .gt
                .iter()
                .zip(&masks)
                .map(|(g, m)| InstanceToWrite {
                    pose: GtPose {
                        obj_id: g.obj_id,
                        cam_r_m2c: g.r_m2c,
                        cam_t_m2c_mm: g.t_m2c_mm,
                        inst_id: u32::try_from(g.instance + 1).ok(),
                        vel_w_mps: Some(g.velocity_mps.map(round6)),
                    },
                    info: GtInfo {
                        bbox_obj: g.bbox_obj,
                        bbox_visib: g.bbox_visib,
                        px_count_all: g.px_count_all,
                        px_count_valid: g.px_count_valid,
                        px_count_visib: g.px_count_visib,
                        visib_fract: g.visib_fract,
                    },
                    mask_visib: Some(m.as_slice()),
                })
                .collect();
            let cam = gen.world_to_camera;
            let mut r_w2c = [0.0; 9];
            for i in 0..3 {
                for j in 0..3 {
                    r_w2c[3 * i + j] = cam.r[i][j];
                }
            }
            sw.write_frame(
                im,
                &FrameToWrite {
                    rgb: &rgb,
                    depth_raw: &gen.depth_raw,
                    camera: SceneCamera {
                        intrinsics: gen.intrinsics(),
                        depth_scale: DEPTH_SCALE_MM,
                        cam_r_w2c: Some(r_w2c),
                        cam_t_w2c_mm: Some(cam.t.map(|v| v * 1000.0)),
                        time_s: Some(round6(frames.time_s(cfg, im))),
                    },
                    instances: Some(&instances),
                },
            )?;
            std::mem::swap(&mut rgb.rgb, &mut gen.rgb);
            summary.images += 1;
            summary.instances += gen.gt.len() as u64;
            for g in gen.gt.iter().filter(|g| g.px_count_visib > 0) {
                let name = names.get(&g.obj_id).cloned().unwrap_or_default();
                *summary.visible_per_class.entry(name).or_insert(0) += 1;
            }
        }
        sw.finish()?;
    }
    Ok(summary)
}

/// Where the images of a YOLO export go: the last `val_scenes` scenes of the run to `val`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct YoloSplit {
    pub val_scenes: u32,
}

/// Generates the data set of `cfg` (randomised by `randomise` when given) and writes it in the
/// Ultralytics YOLO segmentation layout under `cfg.out` (see [`crate::recording::yolo`]):
/// images as JPEG (the randomised JPEG itself, or quality 95 without randomisation), one polygon
/// row per labelled instance from its visible mask, class ids in
/// [`crate::detections::LOCO_CLASSES`] order. Image names are
/// `FAMILY-SENSOR-sSEED-SCENE-IMAGE`, so runs with other seeds, families or sensors can share one
/// root.
pub fn write_yolo_dataset(
    cfg: &SynthConfig,
    family: Family,
    randomise: Option<&Randomisation>,
    split: YoloSplit,
) -> Result<SynthSummary, SynthError> {
    use crate::recording::yolo::{label_row, mask_polygon, Split, YoloWriter};
    cfg.validate()?;
    let writer = YoloWriter::create(&cfg.out, &crate::detections::LOCO_CLASSES)?;
    let mut gen = FrameGenerator::new(cfg.width, cfg.height, cfg.sensor);
    let mut summary = SynthSummary::default();
    let mut mask = Vec::new();
    let mut scratch = Vec::new();
    let mut rows = Vec::new();
    for scene_id in 1..=cfg.scenes {
        let mut frames = SceneFrames::new(cfg, family, scene_id, randomise);
        let to = if scene_id + split.val_scenes > cfg.scenes {
            Split::Val
        } else {
            Split::Train
        };
        for im in 0..cfg.images_per_scene {
            let jpeg = match frames.render(&mut gen, cfg, im, &mut scratch)? {
                Some(j) => j,
                None => {
                    let mut j = Vec::new();
                    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut j, 95).encode(
                        &gen.rgb,
                        cfg.width as u32,
                        cfg.height as u32,
                        image::ExtendedColorType::Rgb8,
                    )?;
                    j
                }
            };
            rows.clear();
            for g in &gen.gt {
                let Some(kind) = frames.scene.instances.get(g.instance).map(|i| i.kind) else {
                    continue;
                };
                let Some(class) = crate::detections::LOCO_CLASSES
                    .iter()
                    .position(|c| *c == kind.class_name())
                else {
                    continue;
                };
                gen.mask_into(g, &mut mask);
                let poly = mask_polygon(&mask, cfg.width, cfg.height);
                if let Some(row) = label_row(class, &poly, cfg.width, cfg.height) {
                    rows.push(row);
                    *summary
                        .visible_per_class
                        .entry(kind.class_name().to_string())
                        .or_insert(0) += 1;
                }
            }
            let name = format!(
                "{}-{}-s{}-{:06}-{:06}",
                family.name(),
                cfg.sensor.name(),
                cfg.seed,
                scene_id,
                im
            );
            writer.write(to, &name, "jpg", &jpeg, &rows)?;
            summary.images += 1;
            summary.instances += rows.len() as u64;
        }
    }
    Ok(summary)
}
