//! Writing recordings in the BOP layout that [`super::Dataset`] reads.
//!
//! ```no_run
//! # fn main() -> Result<(), hdf3d::recording::RecordingError> {
//! use std::collections::BTreeMap;
//! use hdf3d::geometry::Intrinsics;
//! use hdf3d::image::RgbImage;
//! use hdf3d::recording::{writer::{DatasetWriter, FrameToWrite}, SceneCamera};
//! let rgb = RgbImage { width: 2, height: 1, rgb: vec![0; 6] };
//! let depth_raw = vec![1500u16, 0];
//! let intrinsics = Intrinsics { fx: 500.0, fy: 500.0, cx: 1.0, cy: 0.5 };
//! let camera = SceneCamera { intrinsics, depth_scale: 1.0, cam_r_w2c: None, cam_t_w2c_mm: None, time_s: None };
//! let classes = BTreeMap::from([(1, "pallet".to_string())]);
//! let writer = DatasetWriter::create("out/demo", &classes, None, None)?;
//! let mut scene = writer.scene("test", 1)?;
//! scene.write_frame(0, &FrameToWrite { rgb: &rgb, depth_raw: &depth_raw, camera, instances: None })?;
//! scene.finish()?; // writes scene_camera.json (and scene_gt*.json when instances were given)
//! # Ok(()) }
//! ```
//!
//! Output bytes are deterministic: JSON keys in a fixed order (ids ascending, struct fields in
//! declaration order), PNGs with fixed encoder settings.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::{ExtendedColorType, ImageEncoder};
use serde::Serialize;

use super::{bop_id, DatasetCamera, GtInfo, GtPose, ModelInfo, RecordingError, SceneCamera};
use crate::image::{is_valid_depth, DepthImage, RgbImage};

/// One ground-truth instance of a frame to write.
#[derive(Debug, Clone, Copy)]
pub struct InstanceToWrite<'a> {
    pub pose: GtPose,
    pub info: GtInfo,
    /// The visible mask, full image, row-major, one byte a pixel (non-zero = visible); written to
    /// `mask_visib/IMID_GTIDX.png` as 0/255. `None` writes no mask file.
    pub mask_visib: Option<&'a [u8]>,
}

/// One frame to write.
#[derive(Debug, Clone, Copy)]
pub struct FrameToWrite<'a> {
    pub rgb: &'a RgbImage,
    /// Raw 16-bit depth, `rgb`-sized: millimetres = raw * `camera.depth_scale`; 0 = no reading.
    /// [`depth_to_raw`] converts from metres.
    pub depth_raw: &'a [u16],
    pub camera: SceneCamera,
    /// Ground truth, in `GTIDX` order; `None` for a recording without ground truth.
    pub instances: Option<&'a [InstanceToWrite<'a>]>,
}

/// Converts depth in metres to raw 16-bit units of `depth_scale` mm: `round(d * 1000 / scale)`.
/// Invalid depth, and depth beyond the 16-bit range, becomes 0 (no reading), as a sensor reports
/// it. A non-positive or non-finite `depth_scale` gives all zeros.
pub fn depth_to_raw(depth: &DepthImage, depth_scale: f64, out: &mut Vec<u16>) {
    out.clear();
    let ok_scale = depth_scale.is_finite() && depth_scale > 0.0;
    out.extend((0..depth.len()).map(|i| depth.metres_at_index(i)).map(|d| {
        if !ok_scale || !is_valid_depth(d) {
            return 0;
        }
        let raw = (d * 1000.0 / depth_scale).round();
        if (1.0..=f64::from(u16::MAX)).contains(&raw) {
            raw as u16
        } else {
            0
        }
    }));
}

/// The BOP box `[x, y, w, h]` and pixel count of the non-zero pixels of a full-image mask; the
/// box is `[-1, -1, 0, 0]` (what BOP writes) when the mask is empty.
pub fn mask_box_and_count(mask: &[u8], width: usize) -> ([i64; 4], u64) {
    let (mut x1, mut y1, mut x2, mut y2) = (usize::MAX, usize::MAX, 0, 0);
    let mut count = 0u64;
    if width > 0 {
        for (i, &m) in mask.iter().enumerate() {
            if m != 0 {
                let (x, y) = (i % width, i / width);
                x1 = x1.min(x);
                y1 = y1.min(y);
                x2 = x2.max(x);
                y2 = y2.max(y);
                count += 1;
            }
        }
    }
    if count == 0 {
        return ([-1, -1, 0, 0], 0);
    }
    (
        [
            x1 as i64,
            y1 as i64,
            (x2 - x1 + 1) as i64,
            (y2 - y1 + 1) as i64,
        ],
        count,
    )
}

/// Writes a full-image 8-bit mask PNG (non-zero samples written as 255), with the writer's fixed
/// PNG settings: what `mask_visib/` holds, and what `hdf3d eval --dump-masks` writes.
pub fn write_mask_png(
    path: &Path,
    mask: &[u8],
    width: usize,
    height: usize,
) -> Result<(), RecordingError> {
    let data: Vec<u8> = mask.iter().map(|&m| if m != 0 { 255 } else { 0 }).collect();
    write_png(path, &data, width, height, ExtendedColorType::L8)
}

/// Creates a dataset root and its scenes.
#[derive(Debug, Clone)]
pub struct DatasetWriter {
    root: PathBuf,
}

#[derive(Serialize)]
struct CameraJson {
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    width: usize,
    height: usize,
    depth_scale: f64,
}

#[derive(Serialize)]
struct ModelInfoJson {
    diameter: f64,
    min_x: f64,
    min_y: f64,
    min_z: f64,
    size_x: f64,
    size_y: f64,
    size_z: f64,
}

#[derive(Serialize)]
#[allow(non_snake_case)]
struct SceneCameraJson {
    cam_K: [f64; 9],
    depth_scale: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    cam_R_w2c: Option<[f64; 9]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    cam_t_w2c: Option<[f64; 3]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    time_s: Option<f64>,
}

#[derive(Serialize)]
#[allow(non_snake_case)]
struct GtJson {
    cam_R_m2c: [f64; 9],
    cam_t_m2c: [f64; 3],
    obj_id: u32,
    #[serde(skip_serializing_if = "Option::is_none")]
    inst_id: Option<u32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    vel_w_mps: Option<[f64; 3]>,
}

#[derive(Serialize)]
struct GtInfoJson {
    bbox_obj: [i64; 4],
    bbox_visib: [i64; 4],
    px_count_all: u64,
    px_count_valid: u64,
    px_count_visib: u64,
    visib_fract: f64,
}

fn write_error(path: &Path, reason: impl std::fmt::Display) -> RecordingError {
    RecordingError::Write {
        path: path.to_path_buf(),
        reason: reason.to_string(),
    }
}

fn create_dir(path: &Path) -> Result<(), RecordingError> {
    std::fs::create_dir_all(path).map_err(|e| write_error(path, e))
}

fn write_json(path: &Path, value: &impl Serialize) -> Result<(), RecordingError> {
    let mut bytes = serde_json::to_vec_pretty(value).map_err(|e| write_error(path, e))?;
    bytes.push(b'\n');
    std::fs::write(path, bytes).map_err(|e| write_error(path, e))
}

/// Writes a PNG with fixed settings. `data` must hold exactly `w * h` samples of `color`.
fn write_png(
    path: &Path,
    data: &[u8],
    width: usize,
    height: usize,
    color: ExtendedColorType,
) -> Result<(), RecordingError> {
    let (w, h) = (
        u32::try_from(width).map_err(|_| write_error(path, "image too wide"))?,
        u32::try_from(height).map_err(|_| write_error(path, "image too tall"))?,
    );
    if w == 0 || h == 0 {
        return Err(write_error(path, "empty image"));
    }
    let expected = u64::from(w) * u64::from(h) * u64::from(color.bits_per_pixel()).div_ceil(8);
    if data.len() as u64 != expected {
        return Err(write_error(
            path,
            format!(
                "{width}x{height} {color:?} needs {expected} bytes, got {}",
                data.len()
            ),
        ));
    }
    let file = std::fs::File::create(path).map_err(|e| write_error(path, e))?;
    let mut out = std::io::BufWriter::new(file);
    PngEncoder::new_with_quality(&mut out, CompressionType::Default, FilterType::Adaptive)
        .write_image(data, w, h, color)
        .map_err(|e| write_error(path, e))?;
    out.flush().map_err(|e| write_error(path, e))
}

impl DatasetWriter {
    /// Creates `root` (and parents) and writes `classes.json`, plus `models_info.json` and
    /// `camera.json` when given. Existing files are overwritten.
    pub fn create(
        root: impl AsRef<Path>,
        classes: &BTreeMap<u32, String>,
        models_info: Option<&BTreeMap<u32, ModelInfo>>,
        camera: Option<&DatasetCamera>,
    ) -> Result<Self, RecordingError> {
        let root = root.as_ref().to_path_buf();
        create_dir(&root)?;
        write_json(&root.join("classes.json"), classes)?;
        if let Some(models) = models_info {
            let json: BTreeMap<u32, ModelInfoJson> = models
                .iter()
                .map(|(&id, m)| {
                    let diameter = m.diameter_mm.unwrap_or_else(|| {
                        let [x, y, z] = m.size_mm;
                        (x * x + y * y + z * z).sqrt()
                    });
                    (
                        id,
                        ModelInfoJson {
                            diameter,
                            min_x: m.min_mm[0],
                            min_y: m.min_mm[1],
                            min_z: m.min_mm[2],
                            size_x: m.size_mm[0],
                            size_y: m.size_mm[1],
                            size_z: m.size_mm[2],
                        },
                    )
                })
                .collect();
            write_json(&root.join("models_info.json"), &json)?;
        }
        if let Some(c) = camera {
            write_json(
                &root.join("camera.json"),
                &CameraJson {
                    fx: c.intrinsics.fx,
                    fy: c.intrinsics.fy,
                    cx: c.intrinsics.cx,
                    cy: c.intrinsics.cy,
                    width: c.width,
                    height: c.height,
                    depth_scale: c.depth_scale,
                },
            )?;
        }
        Ok(Self { root })
    }

    pub fn root(&self) -> &Path {
        &self.root
    }

    /// Starts scene `SPLIT/SCENE_ID/` (creates `rgb/`, `depth/`, `mask_visib/`).
    pub fn scene(&self, split: &str, scene_id: u32) -> Result<SceneWriter, RecordingError> {
        let dir = self.root.join(split).join(bop_id(scene_id));
        for sub in ["rgb", "depth", "mask_visib"] {
            create_dir(&dir.join(sub))?;
        }
        Ok(SceneWriter {
            dir,
            cameras: BTreeMap::new(),
            gt: BTreeMap::new(),
            gt_info: BTreeMap::new(),
            has_gt: false,
            mask_buf: Vec::new(),
        })
    }
}

/// Writes one scene's frames; the JSON files are written by [`SceneWriter::finish`].
#[derive(Debug)]
pub struct SceneWriter {
    dir: PathBuf,
    cameras: BTreeMap<u32, SceneCamera>,
    gt: BTreeMap<u32, Vec<GtPose>>,
    gt_info: BTreeMap<u32, Vec<GtInfo>>,
    has_gt: bool,
    mask_buf: Vec<u8>,
}

impl SceneWriter {
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Writes `rgb/IMID.png` (8-bit RGB), `depth/IMID.png` (16-bit) and, for each instance with a
    /// mask, `mask_visib/IMID_GTIDX.png` (8-bit); records the camera and ground truth for
    /// [`SceneWriter::finish`]. Sizes must agree: `depth_raw` and every mask `rgb`-sized.
    pub fn write_frame(
        &mut self,
        im_id: u32,
        frame: &FrameToWrite<'_>,
    ) -> Result<(), RecordingError> {
        let (w, h) = (frame.rgb.width, frame.rgb.height);
        let name = format!("{}.png", bop_id(im_id));
        let rgb_path = self.dir.join("rgb").join(&name);
        write_png(&rgb_path, &frame.rgb.rgb, w, h, ExtendedColorType::Rgb8)?;
        let depth_path = self.dir.join("depth").join(&name);
        if frame.depth_raw.len() != w * h {
            return Err(write_error(
                &depth_path,
                format!(
                    "depth has {} pixels, the RGB image {}",
                    frame.depth_raw.len(),
                    w * h
                ),
            ));
        }
        let depth_bytes: Vec<u8> = frame
            .depth_raw
            .iter()
            .flat_map(|v| v.to_ne_bytes())
            .collect();
        write_png(&depth_path, &depth_bytes, w, h, ExtendedColorType::L16)?;
        if let Some(instances) = frame.instances {
            self.has_gt = true;
            for (gt_idx, inst) in instances.iter().enumerate() {
                if let Some(mask) = inst.mask_visib {
                    let path = self.dir.join("mask_visib").join(format!(
                        "{}_{:06}.png",
                        bop_id(im_id),
                        gt_idx
                    ));
                    self.mask_buf.clear();
                    self.mask_buf
                        .extend(mask.iter().map(|&m| if m != 0 { 255 } else { 0 }));
                    write_png(&path, &self.mask_buf, w, h, ExtendedColorType::L8)?;
                }
            }
            self.gt
                .insert(im_id, instances.iter().map(|i| i.pose).collect());
            self.gt_info
                .insert(im_id, instances.iter().map(|i| i.info).collect());
        }
        self.cameras.insert(im_id, frame.camera);
        Ok(())
    }

    /// Writes `scene_camera.json` and, when any frame had ground truth, `scene_gt.json` and
    /// `scene_gt_info.json` (frames without ground truth get empty lists).
    pub fn finish(self) -> Result<(), RecordingError> {
        let cameras: BTreeMap<u32, SceneCameraJson> = self
            .cameras
            .iter()
            .map(|(&id, c)| {
                (
                    id,
                    SceneCameraJson {
                        cam_K: c.cam_k(),
                        depth_scale: c.depth_scale,
                        cam_R_w2c: c.cam_r_w2c,
                        cam_t_w2c: c.cam_t_w2c_mm,
                        time_s: c.time_s,
                    },
                )
            })
            .collect();
        write_json(&self.dir.join("scene_camera.json"), &cameras)?;
        if !self.has_gt {
            return Ok(());
        }
        let mut gt: BTreeMap<u32, Vec<GtJson>> = BTreeMap::new();
        let mut info: BTreeMap<u32, Vec<GtInfoJson>> = BTreeMap::new();
        for &id in self.cameras.keys() {
            let poses = self.gt.get(&id).map(Vec::as_slice).unwrap_or(&[]);
            gt.insert(
                id,
                poses
                    .iter()
                    .map(|p| GtJson {
                        cam_R_m2c: p.cam_r_m2c,
                        cam_t_m2c: p.cam_t_m2c_mm,
                        obj_id: p.obj_id,
                        inst_id: p.inst_id,
                        vel_w_mps: p.vel_w_mps,
                    })
                    .collect(),
            );
            let infos = self.gt_info.get(&id).map(Vec::as_slice).unwrap_or(&[]);
            info.insert(
                id,
                infos
                    .iter()
                    .map(|i| GtInfoJson {
                        bbox_obj: i.bbox_obj,
                        bbox_visib: i.bbox_visib,
                        px_count_all: i.px_count_all,
                        px_count_valid: i.px_count_valid,
                        px_count_visib: i.px_count_visib,
                        visib_fract: i.visib_fract,
                    })
                    .collect(),
            );
        }
        write_json(&self.dir.join("scene_gt.json"), &gt)?;
        write_json(&self.dir.join("scene_gt_info.json"), &info)
    }
}
