//! Recorded RGB-D frames in the BOP layout of `shared/docs/recording-format.md`: the reader
//! ([`Dataset`], [`Scene`]), the writer ([`writer`]) and the ground-truth 3D box of an instance
//! ([`model_box`]).
//!
//! Owns every file format detail of a recording: the JSON files, the PNG/JPEG images, the depth
//! scale (raw 16-bit depth times `depth_scale` is millimetres; frames leave here in metres) and
//! the ground truth (poses, `scene_gt_info.json`, `mask_visib`). Bad input is a
//! [`RecordingError`] naming the file and the field; nothing here panics on file contents.
//!
//! ```no_run
//! # fn main() -> Result<(), hdf3d::recording::RecordingError> {
//! use hdf3d::{frame::CameraFrame, recording::Dataset};
//! let dataset = Dataset::open("recordings/demo")?;
//! let mut frame = CameraFrame::default();
//! for scene_id in dataset.scene_ids("test")? {
//!     let mut scene = dataset.open_scene("test", scene_id)?;
//!     for im_id in scene.image_ids().to_vec() {
//!         scene.read_frame(im_id, &mut frame)?;
//!         // frame.depth is in metres, frame.ground_truth holds the bbox_visib boxes.
//!     }
//! }
//! # Ok(()) }
//! ```

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use nalgebra::{Matrix3, Vector3};

use crate::frame::{CameraFrame, GroundTruthBox};
use crate::geometry::floor::FloorPlane;
use crate::geometry::{Intrinsics, IntrinsicsError, Rigid};
use crate::image::PixelBox;
use crate::num::Shown;

mod decode;
mod json;
pub use decode::{read_rgb_image, MAX_DECODED_BYTES, MAX_IMAGE_PIXELS};
pub use json::kind as json_kind;
pub mod model_box;
pub mod writer;
pub mod yolo;

use decode::{read_depth_raw, read_gray8, read_rgb, Expected, ExpectedFrom};
use json::{io_error, read_json, root, Field};

/// What was wrong with a recording. Every variant names the file; field errors name the field.
///
/// The message of a wrapped error (`Io`, `Json`) is part of this one's, so no variant exposes it
/// again as its [`std::error::Error::source`]: a chain printed with `{:#}` says it once.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    #[error("{}: missing file", path.display())]
    MissingFile { path: PathBuf },
    #[error("{}: {error}", path.display())]
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    #[error("{}: malformed JSON: {error}", path.display())]
    Json {
        path: PathBuf,
        error: serde_json::Error,
    },
    #[error("{}: field {field}: {reason}", path.display())]
    Field {
        path: PathBuf,
        field: String,
        reason: String,
    },
    #[error("{}: field {field}: obj_id {obj_id} is not named in classes.json", path.display())]
    UnknownObjId {
        path: PathBuf,
        field: String,
        obj_id: u32,
    },
    #[error("{}: cannot decode image: {reason}", path.display())]
    Image { path: PathBuf, reason: String },
    #[error("{}: depth PNG must be 16-bit grayscale, found {found}", path.display())]
    DepthNot16Bit { path: PathBuf, found: String },
    #[error("{}: {what} must be 8-bit, found {found}", path.display())]
    Not8Bit {
        path: PathBuf,
        what: &'static str,
        found: String,
    },
    #[error(
        "{}: image is {found_w}x{found_h} but {expected_from} says {expected_w}x{expected_h}",
        path.display()
    )]
    SizeMismatch {
        path: PathBuf,
        found_w: usize,
        found_h: usize,
        expected_from: String,
        expected_w: usize,
        expected_h: usize,
    },
    #[error(
        "{}: image header declares {width}x{height}, more than the {max_pixels}-pixel limit",
        path.display()
    )]
    ImageTooLarge {
        path: PathBuf,
        width: usize,
        height: usize,
        max_pixels: u64,
    },
    #[error("{}: no image {im_id} in this scene", path.display())]
    UnknownImage { path: PathBuf, im_id: u32 },
    #[error("{}: ground truth needed but missing (no scene_gt.json / scene_gt_info.json)", path.display())]
    NoGroundTruth { path: PathBuf },
    #[error("{}: {reason}", path.display())]
    Write { path: PathBuf, reason: String },
}

/// Camera defaults of a dataset (`camera.json`, optional).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DatasetCamera {
    pub intrinsics: Intrinsics,
    pub width: usize,
    pub height: usize,
    /// Millimetres per raw depth unit.
    pub depth_scale: f64,
}

/// A model's box in its own frame (`models_info.json`), millimetres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelInfo {
    /// `[min_x, min_y, min_z]`, mm.
    pub min_mm: [f64; 3],
    /// `[size_x, size_y, size_z]`, mm.
    pub size_mm: [f64; 3],
    /// Model diameter, mm, when given.
    pub diameter_mm: Option<f64>,
}

/// One image's camera (`scene_camera.json`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SceneCamera {
    pub intrinsics: Intrinsics,
    /// Millimetres per raw depth unit.
    pub depth_scale: f64,
    /// World-to-camera rotation, row-major, when given.
    pub cam_r_w2c: Option<[f64; 9]>,
    /// World-to-camera translation, mm, when given.
    pub cam_t_w2c_mm: Option<[f64; 3]>,
    /// When the image was taken, seconds from the scene's start (`time_s`, our extension field:
    /// `hdf3d synth` writes it; tracking evaluation needs it).
    pub time_s: Option<f64>,
}

impl SceneCamera {
    /// The `cam_K` matrix, row-major, as BOP writes it.
    pub fn cam_k(&self) -> [f64; 9] {
        let k = &self.intrinsics;
        [k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0]
    }
}

/// One ground-truth instance's pose (`scene_gt.json`): model frame to camera frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GtPose {
    pub obj_id: u32,
    /// Rotation, row-major (`cam_R_m2c`).
    pub cam_r_m2c: [f64; 9],
    /// Translation, mm (`cam_t_m2c`).
    pub cam_t_m2c_mm: [f64; 3],
    /// The instance's id, stable across the scene's images (`inst_id`, our extension field:
    /// `hdf3d synth` writes it; tracking evaluation needs it).
    pub inst_id: Option<u32>,
    /// The instance's velocity in the world frame, m/s (`vel_w_mps`, our extension field; `[0,
    /// 0, 0]` for a standing object).
    pub vel_w_mps: Option<[f64; 3]>,
}

impl GtPose {
    pub fn rotation(&self) -> Matrix3<f64> {
        Matrix3::from_row_slice(&self.cam_r_m2c)
    }

    /// Translation in metres.
    pub fn translation_m(&self) -> Vector3<f64> {
        Vector3::from_column_slice(&self.cam_t_m2c_mm) / 1000.0
    }
}

/// One ground-truth instance's image statistics (`scene_gt_info.json`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GtInfo {
    /// `[x, y, w, h]` of the whole object's projection.
    pub bbox_obj: [i64; 4],
    /// `[x, y, w, h]` of the visible part.
    pub bbox_visib: [i64; 4],
    pub px_count_all: u64,
    pub px_count_valid: u64,
    pub px_count_visib: u64,
    /// Visible fraction, `px_count_visib / px_count_all` as BOP defines it.
    pub visib_fract: f64,
}

impl GtInfo {
    /// `px_count_visib / px_count_all`, 0 when nothing of the object projects into the image
    /// (what the writer stores as `visib_fract`).
    pub fn visib_fract_from_counts(&self) -> f64 {
        if self.px_count_all == 0 {
            0.0
        } else {
            self.px_count_visib as f64 / self.px_count_all as f64
        }
    }

    /// The visible box as inclusive pixels clipped to a `width` x `height` image.
    pub fn visible_box(&self, width: usize, height: usize) -> Option<PixelBox> {
        let [x, y, w, h] = self.bbox_visib;
        PixelBox::from_xywh(x, y, w, h, width, height)
    }
}

/// One ground-truth instance: its pose, its class and (when `scene_gt_info.json` is there) its
/// image statistics. `gt_idx` is its position in the image's lists (BOP `GTIDX`).
#[derive(Debug, Clone, PartialEq)]
pub struct GtInstance {
    pub gt_idx: usize,
    pub class_name: String,
    pub pose: GtPose,
    pub info: Option<GtInfo>,
}

/// A BOP dataset root: `classes.json`, optional `camera.json` and `models_info.json`, splits.
#[derive(Debug, Clone)]
pub struct Dataset {
    root: PathBuf,
    classes: Arc<BTreeMap<u32, String>>,
    camera: Option<DatasetCamera>,
    models_info: Option<BTreeMap<u32, ModelInfo>>,
}

/// Whether a file name is a BOP id: six ASCII digits.
fn parse_six_digits(name: &str) -> Option<u32> {
    if name.len() == 6 && name.bytes().all(|b| b.is_ascii_digit()) {
        name.parse().ok()
    } else {
        None
    }
}

/// Six-digit, zero-padded BOP id.
pub fn bop_id(id: u32) -> String {
    format!("{id:06}")
}

impl Dataset {
    /// Opens a dataset root: reads `classes.json` (required), `camera.json` and
    /// `models_info.json` (optional).
    pub fn open(dir: impl AsRef<Path>) -> Result<Self, RecordingError> {
        let root_dir = dir.as_ref().to_path_buf();
        if !root_dir.is_dir() {
            return Err(RecordingError::MissingFile { path: root_dir });
        }
        let classes = read_classes(&root_dir.join("classes.json"))?;
        let camera_path = root_dir.join("camera.json");
        let camera = if camera_path.exists() {
            Some(read_dataset_camera(&camera_path)?)
        } else {
            None
        };
        let models_path = root_dir.join("models_info.json");
        let models_info = if models_path.exists() {
            Some(read_models_info(&models_path)?)
        } else {
            None
        };
        Ok(Self {
            root: root_dir,
            classes: Arc::new(classes),
            camera,
            models_info,
        })
    }

    pub fn root(&self) -> &Path {
        &self.root
    }

    /// `obj_id` -> class name, from `classes.json`.
    pub fn classes(&self) -> &BTreeMap<u32, String> {
        &self.classes
    }

    pub fn class_name(&self, obj_id: u32) -> Option<&str> {
        self.classes.get(&obj_id).map(String::as_str)
    }

    pub fn camera(&self) -> Option<&DatasetCamera> {
        self.camera.as_ref()
    }

    /// `obj_id` -> model box, when `models_info.json` is there.
    pub fn models_info(&self) -> Option<&BTreeMap<u32, ModelInfo>> {
        self.models_info.as_ref()
    }

    /// The splits: sub-directories that hold at least one six-digit scene directory, sorted.
    pub fn splits(&self) -> Result<Vec<String>, RecordingError> {
        let mut out = Vec::new();
        for entry in read_dir_sorted(&self.root)? {
            if entry.is_dir() && !scene_dirs(&entry)?.is_empty() {
                if let Some(name) = entry.file_name().and_then(|n| n.to_str()) {
                    out.push(name.to_string());
                }
            }
        }
        Ok(out)
    }

    /// The scene ids of `split`, ascending. A missing split is [`RecordingError::MissingFile`].
    pub fn scene_ids(&self, split: &str) -> Result<Vec<u32>, RecordingError> {
        let dir = self.root.join(split);
        if !dir.is_dir() {
            return Err(RecordingError::MissingFile { path: dir });
        }
        Ok(scene_dirs(&dir)?.into_iter().map(|(id, _)| id).collect())
    }

    /// Opens one scene: reads `scene_camera.json` and, when present, `scene_gt.json` and
    /// `scene_gt_info.json`, checking every `obj_id` against `classes.json`.
    pub fn open_scene(&self, split: &str, scene_id: u32) -> Result<Scene, RecordingError> {
        let dir = self.root.join(split).join(bop_id(scene_id));
        if !dir.is_dir() {
            return Err(RecordingError::MissingFile { path: dir });
        }
        let camera_path = dir.join("scene_camera.json");
        let cameras = read_scene_camera(&camera_path, self.camera.as_ref())?;
        let gt_path = dir.join("scene_gt.json");
        let info_path = dir.join("scene_gt_info.json");
        let poses = if gt_path.exists() {
            Some(read_scene_gt(&gt_path, &self.classes)?)
        } else {
            None
        };
        let infos = if info_path.exists() {
            Some(read_scene_gt_info(&info_path)?)
        } else {
            None
        };
        let ground_truth = match (poses, infos) {
            (None, None) => None,
            (None, Some(_)) => return Err(RecordingError::MissingFile { path: gt_path }),
            (Some(poses), infos) => Some(join_ground_truth(
                &info_path,
                poses,
                infos.as_ref(),
                &self.classes,
            )?),
        };
        let image_ids = cameras.keys().copied().collect();
        Ok(Scene {
            dir,
            scene_id,
            cameras,
            image_ids,
            ground_truth,
            dataset_camera: self.camera,
            scratch: Vec::new(),
            raw_depth: Vec::new(),
        })
    }
}

/// One scene of a split: its cameras, its ground truth when present, and its frames.
#[derive(Debug)]
pub struct Scene {
    dir: PathBuf,
    scene_id: u32,
    cameras: BTreeMap<u32, SceneCamera>,
    image_ids: Vec<u32>,
    ground_truth: Option<BTreeMap<u32, Vec<GtInstance>>>,
    dataset_camera: Option<DatasetCamera>,
    /// Decode buffer, reused across frames.
    scratch: Vec<u8>,
    raw_depth: Vec<u16>,
}

impl Scene {
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    pub fn scene_id(&self) -> u32 {
        self.scene_id
    }

    /// The scene's image ids in play order (ascending `IM_ID`).
    pub fn image_ids(&self) -> &[u32] {
        &self.image_ids
    }

    pub fn camera(&self, im_id: u32) -> Option<&SceneCamera> {
        self.cameras.get(&im_id)
    }

    /// Whether the scene has `scene_gt.json`.
    pub fn has_ground_truth(&self) -> bool {
        self.ground_truth.is_some()
    }

    /// Whether the scene's ground truth carries `scene_gt_info.json` (boxes, pixel counts).
    pub fn has_gt_info(&self) -> bool {
        self.ground_truth
            .as_ref()
            .is_some_and(|gt| gt.values().flatten().all(|g| g.info.is_some()))
    }

    /// The ground-truth instances of an image, in `GTIDX` order. An image without an entry has
    /// none. A scene without `scene_gt.json` is [`RecordingError::NoGroundTruth`].
    pub fn ground_truth(&self, im_id: u32) -> Result<&[GtInstance], RecordingError> {
        let gt = self
            .ground_truth
            .as_ref()
            .ok_or_else(|| RecordingError::NoGroundTruth {
                path: self.dir.join("scene_gt.json"),
            })?;
        Ok(gt.get(&im_id).map(Vec::as_slice).unwrap_or(&[]))
    }

    /// `rgb/IMID.png` (or `.jpg` when there is no PNG).
    pub fn rgb_path(&self, im_id: u32) -> PathBuf {
        let png = self.dir.join("rgb").join(format!("{}.png", bop_id(im_id)));
        if png.exists() {
            return png;
        }
        let jpg = self.dir.join("rgb").join(format!("{}.jpg", bop_id(im_id)));
        if jpg.exists() {
            jpg
        } else {
            png
        }
    }

    pub fn depth_path(&self, im_id: u32) -> PathBuf {
        self.dir
            .join("depth")
            .join(format!("{}.png", bop_id(im_id)))
    }

    pub fn mask_visib_path(&self, im_id: u32, gt_idx: usize) -> PathBuf {
        self.dir
            .join("mask_visib")
            .join(format!("{}_{:06}.png", bop_id(im_id), gt_idx))
    }

    /// Loads image `im_id` into `frame`, reusing its buffers: RGB, depth in metres
    /// (`raw * depth_scale / 1000`), intrinsics, and the ground-truth boxes (`bbox_visib`,
    /// clipped; empty boxes left out) when the scene has `scene_gt_info.json`. `seq` is the
    /// image's position in play order; `capture_time_ns` is 0 (BOP stores no time).
    pub fn read_frame(
        &mut self,
        im_id: u32,
        frame: &mut CameraFrame,
    ) -> Result<(), RecordingError> {
        let camera = *self
            .cameras
            .get(&im_id)
            .ok_or_else(|| RecordingError::UnknownImage {
                path: self.dir.join("scene_camera.json"),
                im_id,
            })?;
        let rgb_path = self.rgb_path(im_id);
        // Every image's header is checked against the size it must have before it is decoded.
        let expected = self.dataset_camera.map(|cam| Expected {
            width: cam.width,
            height: cam.height,
            from: ExpectedFrom::CameraJson,
        });
        let (w, h) = read_rgb(&rgb_path, expected, &mut self.scratch, &mut frame.rgb.rgb)?;
        frame.rgb.width = w;
        frame.rgb.height = h;
        if self.dataset_camera.is_none() {
            // Without camera.json the principal point is checked against each image's size.
            camera.intrinsics.validate(Some((w, h))).map_err(|e| {
                intrinsics_error(
                    &self.dir.join("scene_camera.json"),
                    &format!("\"{im_id}\""),
                    &e,
                    |f| format!(".\"cam_K\"[{}] ({f})", cam_k_index(f)),
                )
            })?;
        }
        let depth_path = self.depth_path(im_id);
        let expected = Expected {
            width: w,
            height: h,
            from: ExpectedFrom::RgbImage(&rgb_path),
        };
        let (dw, dh) = read_depth_raw(
            &depth_path,
            Some(expected),
            &mut self.scratch,
            &mut self.raw_depth,
        )?;
        // The decoded raw depth becomes the frame's; the frame's old buffer is decoded into next.
        let mut raw = frame.depth.take_raw_buffer();
        std::mem::swap(&mut raw, &mut self.raw_depth);
        frame
            .depth
            .set_raw_u16(dw, dh, raw, camera.depth_scale)
            .map_err(|e| RecordingError::Field {
                path: self.dir.join("scene_camera.json"),
                field: format!("{im_id}.depth_scale"),
                reason: e.to_string(),
            })?;
        frame.intrinsics = Some(camera.intrinsics);
        frame.floor_from_extrinsics = camera
            .cam_r_w2c
            .zip(camera.cam_t_w2c_mm)
            .and_then(|(r, t)| FloorPlane::from_world_to_camera(&r, &t.map(|v| v / 1000.0)).ok());
        frame.world_from_camera = camera
            .cam_r_w2c
            .zip(camera.cam_t_w2c_mm)
            .map(|(r, t)| Rigid::camera_to_world(&r, &t.map(|v| v / 1000.0)));
        frame.seq = self.image_ids.binary_search(&im_id).unwrap_or(0) as u64;
        frame.capture_time_ns = 0;
        let boxes = match &self.ground_truth {
            Some(gt) if self.has_gt_info() => {
                let mut boxes = frame.ground_truth.take().unwrap_or_default();
                boxes.clear();
                for inst in gt.get(&im_id).map(Vec::as_slice).unwrap_or(&[]) {
                    let Some(info) = &inst.info else { continue };
                    if let Some(bbox) = info.visible_box(w, h) {
                        boxes.push(GroundTruthBox {
                            gt_idx: inst.gt_idx,
                            class_name: inst.class_name.clone(),
                            bbox,
                        });
                    }
                }
                Some(boxes)
            }
            _ => None,
        };
        frame.ground_truth = boxes;
        Ok(())
    }

    /// Reads `mask_visib/IMID_GTIDX.png` into `mask_out` (row-major, one byte a pixel, 255 =
    /// visible; any non-zero value is normalised to 255). The mask must be `width` x `height`.
    pub fn read_mask_visib(
        &mut self,
        im_id: u32,
        gt_idx: usize,
        width: usize,
        height: usize,
        mask_out: &mut Vec<u8>,
    ) -> Result<(), RecordingError> {
        let path = self.mask_visib_path(im_id, gt_idx);
        let expected = Expected {
            width,
            height,
            from: ExpectedFrom::Frame,
        };
        read_gray8(&path, "mask_visib PNG", Some(expected), mask_out)?;
        for m in mask_out.iter_mut() {
            if *m != 0 {
                *m = 255;
            }
        }
        Ok(())
    }
}

fn read_dir_sorted(dir: &Path) -> Result<Vec<PathBuf>, RecordingError> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(|e| io_error(dir, e))? {
        out.push(entry.map_err(|e| io_error(dir, e))?.path());
    }
    out.sort();
    Ok(out)
}

/// Six-digit sub-directories of `dir`, ascending by id.
fn scene_dirs(dir: &Path) -> Result<Vec<(u32, PathBuf)>, RecordingError> {
    let mut out: Vec<(u32, PathBuf)> = read_dir_sorted(dir)?
        .into_iter()
        .filter(|p| p.is_dir())
        .filter_map(|p| {
            let id = parse_six_digits(p.file_name()?.to_str()?)?;
            Some((id, p))
        })
        .collect();
    out.sort_by_key(|(id, _)| *id);
    Ok(out)
}

fn parse_id_key(field: &Field<'_>, key: &str) -> Result<u32, RecordingError> {
    key.trim()
        .parse::<u32>()
        .map_err(|_| field.error(format!("key {key:?} is not a non-negative integer id")))
}

fn read_classes(path: &Path) -> Result<BTreeMap<u32, String>, RecordingError> {
    let value = read_json(path)?;
    root(path, &value, |f| {
        let mut out = BTreeMap::new();
        f.each_member(|key, member| {
            let id = parse_id_key(&member, key)?;
            let name = member.string()?;
            if name.is_empty() {
                return Err(member.error("empty class name"));
            }
            out.insert(id, name.to_string());
            Ok(())
        })?;
        Ok(out)
    })
}

/// The `depth_scale` range accepted, millimetres per raw unit: from a raw unit of a nanometre
/// (below it a 16-bit image spans under 0.07 mm) to one of a metre (65 km at full scale).
pub const DEPTH_SCALE_RANGE: std::ops::RangeInclusive<f64> = 1e-6..=1000.0;

fn check_depth_scale(field: Field<'_>) -> Result<f64, RecordingError> {
    let s = field.f64()?;
    if DEPTH_SCALE_RANGE.contains(&s) {
        Ok(s)
    } else {
        Err(field.error(format!(
            "depth_scale must be in [{:e}, {}] mm per raw unit, got {}",
            DEPTH_SCALE_RANGE.start(),
            DEPTH_SCALE_RANGE.end(),
            Shown(s)
        )))
    }
}

/// A [`RecordingError::Field`] for senseless intrinsics, the field named by `name_of`.
fn intrinsics_error(
    path: &Path,
    prefix: &str,
    e: &IntrinsicsError,
    name_of: impl Fn(&str) -> String,
) -> RecordingError {
    RecordingError::Field {
        path: path.to_path_buf(),
        field: format!("{prefix}{}", name_of(e.field)),
        reason: format!("{}, got {}", e.reason, Shown(e.value)),
    }
}

/// `cam_K`'s index of an intrinsics field.
fn cam_k_index(field: &str) -> usize {
    match field {
        "fx" => 0,
        "cx" => 2,
        "fy" => 4,
        _ => 5,
    }
}

fn check_size(field: Field<'_>) -> Result<usize, RecordingError> {
    let v = field.u64()?;
    if v == 0 || v > 1 << 16 {
        return Err(field.error(format!("image size must be in 1..=65536, got {v}")));
    }
    Ok(v as usize)
}

fn read_dataset_camera(path: &Path) -> Result<DatasetCamera, RecordingError> {
    let value = read_json(path)?;
    root(path, &value, |f| {
        let fx = f.key("fx", |g| g.f64())?;
        let fy = f.key("fy", |g| g.f64())?;
        let cx = f.key("cx", |g| g.f64())?;
        let cy = f.key("cy", |g| g.f64())?;
        let width = f.key("width", check_size)?;
        let height = f.key("height", check_size)?;
        let depth_scale = f.key_opt("depth_scale", check_depth_scale)?.unwrap_or(1.0);
        let intrinsics = Intrinsics { fx, fy, cx, cy };
        intrinsics
            .validate(Some((width, height)))
            .map_err(|e| intrinsics_error(path, "", &e, |k| format!("\"{k}\"")))?;
        Ok(DatasetCamera {
            intrinsics,
            width,
            height,
            depth_scale,
        })
    })
}

fn read_models_info(path: &Path) -> Result<BTreeMap<u32, ModelInfo>, RecordingError> {
    let value = read_json(path)?;
    root(path, &value, |f| {
        let mut out = BTreeMap::new();
        f.each_member(|key, m| {
            let id = parse_id_key(&m, key)?;
            let mut min_mm = [0.0; 3];
            let mut size_mm = [0.0; 3];
            for (a, axis) in ["x", "y", "z"].iter().enumerate() {
                min_mm[a] = m.key(&format!("min_{axis}"), |g| g.f64())?;
                size_mm[a] = m.key(&format!("size_{axis}"), |g| {
                    let v = g.f64()?;
                    if v < 0.0 {
                        Err(g.error(format!("size must not be negative, got {}", Shown(v))))
                    } else {
                        Ok(v)
                    }
                })?;
            }
            let diameter_mm = m.key_opt("diameter", |g| g.f64())?;
            out.insert(
                id,
                ModelInfo {
                    min_mm,
                    size_mm,
                    diameter_mm,
                },
            );
            Ok(())
        })?;
        Ok(out)
    })
}

/// The latest `time_s` accepted: about 31 years of one scene.
const MAX_TIME_S: f64 = 1e9;
/// The fastest ground-truth velocity component accepted, m/s.
const MAX_SPEED_MPS: f64 = 100.0;

fn read_scene_camera(
    path: &Path,
    defaults: Option<&DatasetCamera>,
) -> Result<BTreeMap<u32, SceneCamera>, RecordingError> {
    let value = read_json(path)?;
    root(path, &value, |f| {
        let mut out = BTreeMap::new();
        f.each_member(|key, m| {
            let im_id = parse_id_key(&m, key)?;
            let k = m.key("cam_K", |g| g.f64_array::<9>())?;
            let intrinsics = Intrinsics {
                fx: k[0],
                fy: k[4],
                cx: k[2],
                cy: k[5],
            };
            intrinsics
                .validate(defaults.map(|d| (d.width, d.height)))
                .map_err(|e| {
                    intrinsics_error(path, &m.name(), &e, |f| {
                        format!(".\"cam_K\"[{}] ({f})", cam_k_index(f))
                    })
                })?;
            // BOP always writes depth_scale here; camera.json's is the fallback.
            let depth_scale = match defaults {
                Some(d) => m
                    .key_opt("depth_scale", check_depth_scale)?
                    .unwrap_or(d.depth_scale),
                None => m.key("depth_scale", check_depth_scale)?,
            };
            let cam_r_w2c = m.key_opt("cam_R_w2c", |g| g.f64_array::<9>())?;
            let cam_t_w2c_mm = m.key_opt("cam_t_w2c", |g| g.f64_array::<3>())?;
            let time_s = m.key_opt("time_s", |g| {
                let t = g.f64()?;
                if (0.0..=MAX_TIME_S).contains(&t) {
                    Ok(t)
                } else {
                    Err(g.error(format!(
                        "time must be in [0, {MAX_TIME_S}] seconds, got {}",
                        Shown(t)
                    )))
                }
            })?;
            out.insert(
                im_id,
                SceneCamera {
                    intrinsics,
                    depth_scale,
                    cam_r_w2c,
                    cam_t_w2c_mm,
                    time_s,
                },
            );
            Ok(())
        })?;
        Ok(out)
    })
}

/// Reads a per-image file of BOP's shape `{"IM_ID": [item, ...], ...}` (`scene_gt.json`,
/// `scene_gt_info.json`), each item parsed by `parse`.
fn read_per_image_lists<T>(
    path: &Path,
    mut parse: impl FnMut(Field<'_>) -> Result<T, RecordingError>,
) -> Result<BTreeMap<u32, Vec<T>>, RecordingError> {
    let value = read_json(path)?;
    root(path, &value, |f| {
        let mut out = BTreeMap::new();
        f.each_member(|key, m| {
            let im_id = parse_id_key(&m, key)?;
            let items = m.array()?;
            let mut list = Vec::with_capacity(items.len());
            for (i, item) in items.iter().enumerate() {
                list.push(m.index(i, item, &mut parse)?);
            }
            out.insert(im_id, list);
            Ok(())
        })?;
        Ok(out)
    })
}

fn read_scene_gt(
    path: &Path,
    classes: &BTreeMap<u32, String>,
) -> Result<BTreeMap<u32, Vec<GtPose>>, RecordingError> {
    read_per_image_lists(path, |g| {
        let obj_id = g.key("obj_id", |h| {
            let id = h.u32()?;
            if classes.contains_key(&id) {
                Ok(id)
            } else {
                Err(RecordingError::UnknownObjId {
                    path: path.to_path_buf(),
                    field: h.name(),
                    obj_id: id,
                })
            }
        })?;
        let vel_w_mps = g.key_opt("vel_w_mps", |h| {
            let v = h.f64_array::<3>()?;
            if v.iter().all(|c| c.abs() <= MAX_SPEED_MPS) {
                Ok(v)
            } else {
                Err(h.error(format!(
                    "velocity components must be within +-{MAX_SPEED_MPS} m/s, got {v:?}"
                )))
            }
        })?;
        Ok(GtPose {
            obj_id,
            cam_r_m2c: g.key("cam_R_m2c", |h| h.f64_array::<9>())?,
            cam_t_m2c_mm: g.key("cam_t_m2c", |h| h.f64_array::<3>())?,
            inst_id: g.key_opt("inst_id", |h| h.u32())?,
            vel_w_mps,
        })
    })
}

fn read_scene_gt_info(path: &Path) -> Result<BTreeMap<u32, Vec<GtInfo>>, RecordingError> {
    read_per_image_lists(path, |g| {
        let bbox = |h: Field<'_>| {
            let b = h.i64_array::<4>()?;
            if b[2] < 0 || b[3] < 0 {
                Err(h.error(format!(
                    "box width and height must not be negative, got {b:?}"
                )))
            } else {
                Ok(b)
            }
        };
        let px_count_all = g.key_opt("px_count_all", |h| h.u64())?.unwrap_or(0);
        let px_count_visib = g.key("px_count_visib", |h| h.u64())?;
        let visib = g.key_opt("visib_fract", |h| h.f64())?;
        let mut info = GtInfo {
            bbox_obj: g.key_opt("bbox_obj", bbox)?.unwrap_or([-1, -1, 0, 0]),
            bbox_visib: g.key("bbox_visib", bbox)?,
            px_count_all,
            px_count_valid: g.key_opt("px_count_valid", |h| h.u64())?.unwrap_or(0),
            px_count_visib,
            visib_fract: 0.0,
        };
        info.visib_fract = visib.unwrap_or_else(|| info.visib_fract_from_counts());
        Ok(info)
    })
}

fn join_ground_truth(
    info_path: &Path,
    poses: BTreeMap<u32, Vec<GtPose>>,
    infos: Option<&BTreeMap<u32, Vec<GtInfo>>>,
    classes: &BTreeMap<u32, String>,
) -> Result<BTreeMap<u32, Vec<GtInstance>>, RecordingError> {
    let mut out = BTreeMap::new();
    for (im_id, poses) in poses {
        let image_infos = match infos {
            None => None,
            Some(infos) => {
                let list = infos.get(&im_id).map(Vec::as_slice).unwrap_or(&[]);
                if list.len() != poses.len() {
                    return Err(RecordingError::Field {
                        path: info_path.to_path_buf(),
                        field: format!("\"{im_id}\""),
                        reason: format!(
                            "{} entries, but scene_gt.json lists {} instances for this image",
                            list.len(),
                            poses.len()
                        ),
                    });
                }
                Some(list)
            }
        };
        let instances = poses
            .into_iter()
            .enumerate()
            .map(|(gt_idx, pose)| GtInstance {
                gt_idx,
                // Checked against classes.json when scene_gt.json was read.
                class_name: classes.get(&pose.obj_id).cloned().unwrap_or_default(),
                pose,
                info: image_infos.map(|l| l[gt_idx]),
            })
            .collect();
        out.insert(im_id, instances);
    }
    Ok(out)
}

#[cfg(test)]
mod tests;
