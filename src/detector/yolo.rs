//! [`YoloDetector`]: Ultralytics YOLO11 / YOLOv8 detect and segment models on ONNX Runtime.
//!
//! A model has one input `images [1, 3, H, W]` (float RGB in `[0, 1]`) and either one output
//! (`output0 [1, 4 + nc, N]`, detect) or two (also `output1 [1, nm, H/4, W/4]` mask prototypes,
//! segment, with `nm` coefficients per anchor at the end of `output0`). The input size comes from
//! the model; a dynamic input takes [`YoloConfig::input_size`], 640 x 640 by default. Class
//! names come from the model's `names` metadata unless the config gives them.
//!
//! One detector owns one session and all per-frame buffers: run it on one thread (`&mut self`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use ort::session::Session;
use ort::value::{TensorRef, ValueType};

use crate::detector::letterbox::{letterbox_chw_into, Letterbox, ResizeScratch};
use crate::detector::mask::{decode_mask, MaskScratch, ProtoLayout};
use crate::detector::names::parse_names;
use crate::detector::postprocess::{decode, nms, Candidate, DecodeScratch, OutputLayout};
use crate::detector::runtime::{open_session, RuntimeConfig};
use crate::detector::{BoxMask, Detection2D, Detector, DetectorError};
use crate::frame::CameraFrame;
use crate::image::{PixelBox, RgbImage};

fn default_confidence() -> f32 {
    0.25
}
fn default_iou() -> f32 {
    0.7
}
fn default_max_detections() -> usize {
    300
}
fn default_true() -> bool {
    true
}

/// The largest model input side, fixed or asked for (`--imgsz`): a 4096 x 4096 input is 192 MiB
/// of `f32`, and ONNX Runtime's activations grow with the input's area (YOLO11n took 16.7 GB at
/// 16000 a side, about 1 GB at 4096). A larger size is refused before any buffer is allocated.
pub const MAX_INPUT_SIDE: usize = 4096;

/// The input side a model with a dynamic input runs at when no size is given: 640, the size
/// Ultralytics exports and predicts at by default.
pub const DEFAULT_INPUT_SIDE: usize = 640;

/// Configuration of a [`YoloDetector`].
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct YoloConfig {
    /// The `.onnx` model file.
    pub model: PathBuf,
    #[serde(default)]
    pub runtime: RuntimeConfig,
    /// `[width, height]` of the input for models with a dynamic input size (ignored otherwise);
    /// `None` is [`DEFAULT_INPUT_SIDE`] square.
    #[serde(default)]
    pub input_size: Option<[usize; 2]>,
    /// Class names by id, overriding the model's `names` metadata.
    #[serde(default)]
    pub class_names: Option<Vec<String>>,
    /// Minimum score (exclusive) of a detection.
    #[serde(default = "default_confidence")]
    pub confidence: f32,
    /// Per-class minimum scores by class name, overriding `confidence`.
    #[serde(default)]
    pub class_confidence: BTreeMap<String, f32>,
    /// NMS IoU threshold: a box overlapping a better box of its class by more is dropped.
    #[serde(default = "default_iou")]
    pub iou: f32,
    /// NMS per class (Ultralytics' default); `false` suppresses across classes (`agnostic_nms`).
    #[serde(default = "default_true")]
    pub class_aware_nms: bool,
    #[serde(default = "default_max_detections")]
    pub max_detections: usize,
    /// Decode instance masks when the model is a segment model.
    #[serde(default = "default_true")]
    pub masks: bool,
}

impl YoloConfig {
    /// The defaults of Ultralytics' `predict` (confidence 0.25, IoU 0.7, 300 detections).
    pub fn new(model: impl Into<PathBuf>) -> Self {
        Self {
            model: model.into(),
            runtime: RuntimeConfig::default(),
            input_size: None,
            class_names: None,
            confidence: default_confidence(),
            class_confidence: BTreeMap::new(),
            iou: default_iou(),
            class_aware_nms: true,
            max_detections: default_max_detections(),
            masks: true,
        }
    }
}

/// What a model outputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelKind {
    Detect,
    /// Segment model with `num_masks` prototype channels.
    Segment {
        num_masks: usize,
    },
}

/// Per-frame buffers, kept between frames.
#[derive(Debug, Default)]
struct FrameState {
    resize: ResizeScratch,
    input: Vec<f32>,
    decode: DecodeScratch,
    candidates: Vec<Candidate>,
    coeffs: Vec<f32>,
    mask: MaskScratch,
    mask_pool: Vec<Vec<u8>>,
}

impl FrameState {
    /// Takes last frame's detections out of `out`, keeping their mask buffers for reuse.
    fn recycle(&mut self, out: &mut Vec<Detection2D>) {
        self.mask_pool
            .extend(out.drain(..).filter_map(|d| d.mask.map(|m| m.data)));
    }
}

/// A YOLO detector on one ONNX Runtime session.
pub struct YoloDetector {
    session: Session,
    name: String,
    class_names: Vec<String>,
    input_width: usize,
    input_height: usize,
    /// Index of `output0` and (segment) `output1` among the session outputs.
    pred_output: usize,
    proto_output: Option<usize>,
    /// How `session.run`'s outputs become detections.
    post: Post,
    masks: bool,
    state: FrameState,
}

impl std::fmt::Debug for YoloDetector {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("YoloDetector")
            .field("name", &self.name)
            .field("kind", &self.post.kind)
            .field("input", &(self.input_width, self.input_height))
            .field("class_names", &self.class_names)
            .finish_non_exhaustive()
    }
}

fn tensor_shape(t: &ValueType) -> Option<&[i64]> {
    match t {
        ValueType::Tensor { shape, .. } => Some(shape),
        _ => None,
    }
}

/// A positive dimension, or `None` for a dynamic one.
fn dim(d: i64) -> Option<usize> {
    usize::try_from(d).ok().filter(|&d| d > 0)
}

impl YoloDetector {
    /// Loads ONNX Runtime (once per process) and the model, and checks the model is a YOLO detect
    /// or segment export.
    pub fn new(config: &YoloConfig) -> Result<Self, DetectorError> {
        let path = config.model.as_path();
        let model_err = |reason: String| DetectorError::Model {
            path: path.display().to_string(),
            reason,
        };
        if !path.is_file() {
            return Err(model_err("file does not exist".into()));
        }
        let config_err = |reason: String| DetectorError::Config(reason);
        if !(0.0..=1.0).contains(&config.confidence) {
            return Err(config_err(format!(
                "confidence {} is not in [0, 1]",
                config.confidence
            )));
        }
        if !(0.0..=1.0).contains(&config.iou) {
            return Err(config_err(format!("iou {} is not in [0, 1]", config.iou)));
        }
        if config.max_detections == 0 {
            return Err(config_err("max_detections must be at least 1".into()));
        }

        let session = open_session(&config.runtime, path)?;

        // Input: [1, 3, H, W].
        let [input] = session.inputs() else {
            return Err(model_err(format!(
                "expected one input (images [1,3,H,W]), found {}",
                session.inputs().len()
            )));
        };
        let shape = tensor_shape(input.dtype())
            .filter(|s| s.len() == 4 && dim(s[1]) == Some(3) && s[0] != 0 && s[0] <= 1)
            .ok_or_else(|| {
                model_err(format!("input {} is not a [1,3,H,W] tensor", input.name()))
            })?;
        let (input_width, input_height) = match (dim(shape[3]), dim(shape[2]), config.input_size) {
            (Some(w), Some(h), _) if w <= MAX_INPUT_SIDE && h <= MAX_INPUT_SIDE => (w, h),
            (Some(w), Some(h), _) => {
                return Err(model_err(format!(
                    "the model's input is {w}x{h}; at most {MAX_INPUT_SIDE} a side is supported"
                )))
            }
            (_, _, Some([w, h]))
                if (32..=MAX_INPUT_SIDE).contains(&w)
                    && (32..=MAX_INPUT_SIDE).contains(&h)
                    && w % 32 == 0
                    && h % 32 == 0 =>
            {
                (w, h)
            }
            (_, _, Some([w, h])) => {
                let bound = format!("a multiple of 32 in 32..={MAX_INPUT_SIDE}");
                return Err(config_err(format!(
                    "input size {w}x{h}: each side must be {bound}"
                )));
            }
            // A dynamic input without a size: Ultralytics' default export and predict size.
            _ => {
                tracing::info!(model = %path.display(), side = DEFAULT_INPUT_SIDE, "dynamic input size; using the default");
                (DEFAULT_INPUT_SIDE, DEFAULT_INPUT_SIDE)
            }
        };

        // Outputs: the 3-D predictions and, for segment models, the 4-D prototypes.
        let outputs = session.outputs();
        let rank = |i: usize| tensor_shape(outputs[i].dtype()).map_or(0, <[i64]>::len);
        let pred_output = (0..outputs.len())
            .find(|&i| rank(i) == 3)
            .ok_or_else(|| model_err("no [1, 4+nc, N] prediction output".into()))?;
        let proto_output = (0..outputs.len()).find(|&i| rank(i) == 4);
        let num_masks = match proto_output {
            Some(i) => tensor_shape(outputs[i].dtype())
                .and_then(|s| dim(s[1]))
                .ok_or_else(|| {
                    model_err(format!(
                        "prototype output {} has no fixed channel count",
                        outputs[i].name()
                    ))
                })?,
            None => 0,
        };
        let rows = tensor_shape(outputs[pred_output].dtype()).and_then(|s| dim(s[1]));
        if let Some(rows) = rows.filter(|&r| r <= 4 + num_masks) {
            return Err(model_err(format!(
                "output {} has {rows} channels: a YOLO output needs 4 box channels{}, then one per \
                 class (at least one)",
                outputs[pred_output].name(),
                if num_masks > 0 {
                    format!(" and {num_masks} mask coefficients")
                } else {
                    String::new()
                }
            )));
        }

        // Class names: config, else metadata, else from the output size.
        let metadata_names = session
            .metadata()
            .ok()
            .and_then(|m| m.custom("names"))
            .map(|s| parse_names(&s).map_err(|e| model_err(e.to_string())))
            .transpose()?;
        let class_names = match (&config.class_names, metadata_names, rows) {
            (Some(names), _, _) => names.clone(),
            (None, Some(names), _) => names,
            (None, None, Some(rows)) if rows > 4 + num_masks => {
                tracing::warn!(model = %path.display(), "model has no `names` metadata; classes are named class0..");
                (0..rows - 4 - num_masks)
                    .map(|i| format!("class{i}"))
                    .collect()
            }
            _ => {
                return Err(model_err(
                    "no `names` metadata and no class_names in the config".into(),
                ))
            }
        };
        if class_names.is_empty() {
            return Err(config_err("class_names is empty".into()));
        }
        if let Some(rows) = rows {
            if rows != 4 + class_names.len() + num_masks {
                return Err(model_err(format!(
                    "output {} has {rows} rows but {} classes{} need {}",
                    outputs[pred_output].name(),
                    class_names.len(),
                    if num_masks > 0 {
                        format!(" and {num_masks} mask coefficients")
                    } else {
                        String::new()
                    },
                    4 + class_names.len() + num_masks
                )));
            }
        }

        let mut thresholds = vec![config.confidence; class_names.len()];
        for (name, &t) in &config.class_confidence {
            let id = class_names
                .iter()
                .position(|n| n == name)
                .ok_or_else(|| DetectorError::UnknownClass(name.clone()))?;
            if !(0.0..=1.0).contains(&t) {
                return Err(config_err(format!(
                    "class_confidence.{name} = {t} is not in [0, 1]"
                )));
            }
            thresholds[id] = t;
        }

        let kind = match proto_output {
            Some(_) => ModelKind::Segment { num_masks },
            None => ModelKind::Detect,
        };
        tracing::info!(model = %path.display(), ?kind, input_width, input_height, classes = class_names.len(), "loaded YOLO model");
        let num_classes = class_names.len();
        Ok(Self {
            session,
            name: path.display().to_string(),
            class_names,
            input_width,
            input_height,
            pred_output,
            proto_output,
            post: Post {
                num_classes,
                kind,
                thresholds,
                iou: config.iou,
                class_aware_nms: config.class_aware_nms,
                max_detections: config.max_detections,
            },
            masks: config.masks,
            state: FrameState::default(),
        })
    }

    pub fn kind(&self) -> ModelKind {
        self.post.kind
    }

    /// The model input `(width, height)`.
    pub fn input_size(&self) -> (usize, usize) {
        (self.input_width, self.input_height)
    }

    /// Detects objects in an RGB image, replacing `out`, highest score first.
    pub fn detect_rgb(
        &mut self,
        rgb: &RgbImage,
        out: &mut Vec<Detection2D>,
    ) -> Result<(), DetectorError> {
        let lb = self.prepare(rgb, out)?;
        let (w, h) = (self.input_width, self.input_height);
        let Self {
            session,
            state,
            pred_output,
            proto_output,
            ..
        } = self;
        let rt = |e: ort::Error| DetectorError::Runtime(e.to_string());
        let tensor =
            TensorRef::from_array_view(([1usize, 3, h, w], state.input.as_slice())).map_err(rt)?;
        let outputs = session.run(ort::inputs![tensor]).map_err(rt)?;
        let pred = outputs[*pred_output]
            .try_extract_tensor::<f32>()
            .map_err(rt)?;
        let protos = match (*proto_output, self.masks) {
            (Some(i), true) => Some(outputs[i].try_extract_tensor::<f32>().map_err(rt)?),
            _ => None,
        };
        self.post.run(
            state,
            &lb,
            (rgb.width, rgb.height),
            (&pred.0[..], pred.1),
            protos.as_ref().map(|p| (&p.0[..], p.1)),
            out,
        )
    }

    /// What [`Self::detect_rgb`] does after `session.run`, on outputs kept from it: decode,
    /// NMS and masks for the `width` x `height` image it letterboxed (`output0`'s shape and
    /// data, and `output1`'s for a segment model with masks on). For benches and tests; the
    /// shapes are checked as `detect_rgb` checks them.
    pub fn decode_outputs(
        &mut self,
        (width, height): (usize, usize),
        pred: (&[i64], &[f32]),
        protos: Option<(&[i64], &[f32])>,
        out: &mut Vec<Detection2D>,
    ) -> Result<(), DetectorError> {
        // As `detect_rgb`: last frame's detections go first, so an error leaves `out` empty.
        self.state.recycle(out);
        let lb = self.letterbox(width, height)?;
        let protos = protos.filter(|_| self.masks);
        self.post
            .run(&mut self.state, &lb, (width, height), pred, protos, out)
    }

    /// What [`Self::detect_rgb`] does before `session.run`: last frame's mask buffers taken
    /// back from `out`, `rgb` checked and letterboxed into the input tensor's buffer.
    fn prepare(
        &mut self,
        rgb: &RgbImage,
        out: &mut Vec<Detection2D>,
    ) -> Result<Letterbox, DetectorError> {
        self.state.recycle(out);
        if rgb.width == 0 || rgb.height == 0 || rgb.rgb.len() != rgb.width * rgb.height * 3 {
            return Err(DetectorError::BadInput(format!(
                "RGB image {}x{} with {} bytes",
                rgb.width,
                rgb.height,
                rgb.rgb.len()
            )));
        }
        let lb = self.letterbox(rgb.width, rgb.height)?;
        let st = &mut self.state;
        letterbox_chw_into(rgb, &lb, &mut st.resize, &mut st.input);
        Ok(lb)
    }

    /// Where a `width` x `height` image lands in the model's input.
    fn letterbox(&self, width: usize, height: usize) -> Result<Letterbox, DetectorError> {
        Letterbox::new(width, height, self.input_width, self.input_height)
            .ok_or_else(|| DetectorError::BadInput("empty image".into()))
    }
}

/// How a [`YoloDetector`] turns its outputs into detections: its classes, kind, per-class
/// score thresholds and NMS settings.
#[derive(Debug)]
struct Post {
    num_classes: usize,
    kind: ModelKind,
    thresholds: Vec<f32>,
    iou: f32,
    class_aware_nms: bool,
    max_detections: usize,
}

impl Post {
    /// Decode, NMS and (with `protos`) masks of one frame's outputs into `out`, for an
    /// original image of `width` x `height` letterboxed by `lb`.
    fn run(
        &self,
        st: &mut FrameState,
        lb: &Letterbox,
        (width, height): (usize, usize),
        (shape, pred): (&[i64], &[f32]),
        protos: Option<(&[i64], &[f32])>,
        out: &mut Vec<Detection2D>,
    ) -> Result<(), DetectorError> {
        let num_masks = match self.kind {
            ModelKind::Segment { num_masks } => num_masks,
            ModelKind::Detect => 0,
        };
        let layout = OutputLayout {
            num_classes: self.num_classes,
            num_masks,
            num_anchors: shape
                .get(2)
                .and_then(|&d| usize::try_from(d).ok())
                .unwrap_or(0),
        };
        if shape.len() != 3
            || shape[0] != 1
            || dim(shape[1]) != Some(layout.rows())
            || pred.len() != layout.len()
        {
            return Err(DetectorError::Runtime(format!(
                "prediction output has shape {shape:?}, expected [1, {}, N]",
                layout.rows()
            )));
        }
        decode(
            pred,
            &layout,
            &self.thresholds,
            &mut st.decode,
            &mut st.candidates,
        );
        nms(
            &mut st.candidates,
            self.iou,
            self.max_detections,
            self.class_aware_nms,
        );

        let protos = match protos {
            Some((pshape, pdata)) if num_masks > 0 => {
                let p = ProtoLayout {
                    num_masks,
                    height: pshape.get(2).and_then(|&d| dim(d)).unwrap_or(0),
                    width: pshape.get(3).and_then(|&d| dim(d)).unwrap_or(0),
                };
                if pshape.len() != 4
                    || dim(pshape[1]) != Some(num_masks)
                    || pdata.len() != p.len()
                    || p.is_empty()
                {
                    return Err(DetectorError::Runtime(format!(
                        "prototype output has shape {pshape:?}, expected [1, {num_masks}, H, W]"
                    )));
                }
                Some((p, pdata))
            }
            _ => None,
        };

        for c in &st.candidates {
            let box_xyxy = lb.box_to_original(c.xyxy);
            let Some(bbox) = pixel_box(&box_xyxy, width, height) else {
                continue;
            };
            let mask = protos.map(|(p, pdata)| {
                st.coeffs.clear();
                let n = layout.num_anchors;
                let first = 4 + layout.num_classes;
                st.coeffs
                    .extend((first..first + num_masks).map(|r| pred[r * n + c.anchor]));
                let mut m = BoxMask {
                    data: st.mask_pool.pop().unwrap_or_default(),
                };
                decode_mask(&st.coeffs, pdata, &p, lb, &bbox, &mut st.mask, &mut m);
                m
            });
            out.push(Detection2D {
                class_id: c.class_id,
                score: c.score,
                box_xyxy,
                bbox,
                mask,
            });
        }
        tracing::trace!(
            detections = out.len(),
            candidates = st.candidates.len(),
            "detected"
        );
        Ok(())
    }
}

/// The inclusive pixels a box `[x1, y1, x2, y2]` (original pixels, already clipped) covers:
/// columns `floor(x1)..ceil(x2)`. `None` for a box of zero width or height.
pub fn pixel_box(xyxy: &[f32; 4], width: usize, height: usize) -> Option<PixelBox> {
    let [x1, y1, x2, y2] = *xyxy;
    if !(x2 > x1 && y2 > y1) {
        return None;
    }
    // Finite (x2 > x1 is false for NaN) and clipped to the image, so the casts are in range.
    let (ix1, iy1) = (x1.floor() as i64, y1.floor() as i64);
    let ix2 = (x2.ceil() as i64 - 1).max(ix1);
    let iy2 = (y2.ceil() as i64 - 1).max(iy1);
    PixelBox::from_corners_clipped(ix1, iy1, ix2, iy2, width, height)
}

impl Detector for YoloDetector {
    fn name(&self) -> &str {
        &self.name
    }

    fn class_names(&self) -> &[String] {
        &self.class_names
    }

    fn detect(
        &mut self,
        frame: &CameraFrame,
        out: &mut Vec<Detection2D>,
    ) -> Result<(), DetectorError> {
        self.detect_rgb(&frame.rgb, out)
    }
}

/// Loads `path` with the default configuration (for tools and tests).
pub fn load(path: &Path) -> Result<YoloDetector, DetectorError> {
    YoloDetector::new(&YoloConfig::new(path))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pixel_boxes_cover_the_box() {
        let b = pixel_box(&[10.0, 20.0, 30.0, 40.0], 100, 100).unwrap();
        assert_eq!((b.x1, b.y1, b.x2, b.y2), (10, 20, 29, 39));
        let b = pixel_box(&[10.2, 20.7, 10.9, 21.1], 100, 100).unwrap();
        assert_eq!((b.x1, b.y1, b.x2, b.y2), (10, 20, 10, 21));
        let b = pixel_box(&[90.5, 0.0, 100.0, 100.0], 100, 100).unwrap();
        assert_eq!((b.x1, b.x2, b.y2), (90, 99, 99));
        assert!(pixel_box(&[5.0, 5.0, 5.0, 9.0], 100, 100).is_none());
        assert!(pixel_box(&[f32::NAN, 5.0, 7.0, 9.0], 100, 100).is_none());
    }

    #[test]
    fn config_defaults_and_unknown_keys() {
        let c: YoloConfig = toml::from_str("model = \"m.onnx\"").unwrap();
        assert_eq!(c, YoloConfig::new("m.onnx"));
        assert!(toml::from_str::<YoloConfig>("model = \"m.onnx\"\nconf = 0.3").is_err());
        let c: YoloConfig = toml::from_str(
            "model = \"m.onnx\"\ninput_size = [320, 320]\n[class_confidence]\npallet = 0.5\n[runtime]\nintra_threads = 2",
        )
        .unwrap();
        assert_eq!(c.input_size, Some([320, 320]));
        assert_eq!(c.class_confidence["pallet"], 0.5);
        assert_eq!(c.runtime.intra_threads, 2);
    }
}
