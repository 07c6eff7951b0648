//! `hdf3d detect`: the 2D detector on one image, boxes printed as text or one JSON array.

use std::path::PathBuf;

use anyhow::Context;

use crate::detector::yolo::{YoloConfig, YoloDetector};
use crate::detector::Detector;
use crate::recording::read_rgb_image;

/// Arguments of `hdf3d detect`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The YOLO `.onnx` model (Ultralytics detect or segment export).
    #[arg(long)]
    pub model: PathBuf,
    /// The RGB image (PNG or JPEG).
    #[arg(long)]
    pub image: PathBuf,
    /// Print one JSON array instead of text.
    #[arg(long)]
    pub json: bool,
    /// Also write the image with the detections drawn (masks, boxes, class and score) as PNG.
    #[arg(long)]
    pub draw: Option<PathBuf>,
    /// Minimum score.
    #[arg(long, default_value_t = 0.25)]
    pub conf: f32,
    #[command(flatten)]
    pub model_options: ModelOptions,
    /// Intra-op threads (0 = ONNX Runtime's default).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
}

/// Detector options shared by `hdf3d detect` and `hdf3d eval --boxes model`.
#[derive(Debug, Clone, clap::Args)]
pub struct ModelOptions {
    /// NMS IoU threshold.
    #[arg(long, default_value_t = 0.7)]
    pub iou: f32,
    /// NMS across classes (Ultralytics' `agnostic_nms`); default: per class.
    #[arg(long = "agnostic-nms")]
    pub agnostic_nms: bool,
    /// Input size (square) for models with a dynamic input.
    #[arg(long)]
    pub imgsz: Option<usize>,
    /// The ONNX Runtime library (default: ORT_DYLIB_PATH).
    #[arg(long)]
    pub ort_library: Option<PathBuf>,
}

impl ModelOptions {
    /// The detector config for `model` with minimum score `confidence`.
    pub fn yolo_config(&self, model: &std::path::Path, confidence: f32) -> YoloConfig {
        let mut config = YoloConfig::new(model);
        config.confidence = confidence;
        config.iou = self.iou;
        config.class_aware_nms = !self.agnostic_nms;
        config.input_size = self.imgsz.map(|s| [s, s]);
        config.runtime.library = self.ort_library.clone();
        config
    }
}

#[derive(serde::Serialize)]
struct JsonDetection<'a> {
    class: &'a str,
    class_id: u32,
    score: f32,
    #[serde(rename = "box")]
    box_xyxy: [f32; 4],
}

/// Runs `hdf3d detect`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let mut config = args.model_options.yolo_config(&args.model, args.conf);
    config.runtime.intra_threads = args.threads;
    let mut detector = YoloDetector::new(&config)?;

    // Bounded: the header's size is checked against a memory cap before anything is decoded.
    let rgb = read_rgb_image(&args.image)
        .with_context(|| format!("reading image {}", args.image.display()))?;
    let mut detections = Vec::new();
    detector.detect_rgb(&rgb, &mut detections)?;

    let names = detector.class_names();
    if let Some(out) = &args.draw {
        let mut canvas = rgb.clone();
        crate::viz::draw::draw_detections(&mut canvas, &detections, names);
        image::save_buffer(
            out,
            &canvas.rgb,
            canvas.width as u32,
            canvas.height as u32,
            image::ExtendedColorType::Rgb8,
        )
        .with_context(|| format!("writing {}", out.display()))?;
    }
    let name = |id: u32| names.get(id as usize).map_or("?", String::as_str);
    if args.json {
        let out: Vec<JsonDetection> = detections
            .iter()
            .map(|d| JsonDetection {
                class: name(d.class_id),
                class_id: d.class_id,
                score: d.score,
                box_xyxy: d.box_xyxy,
            })
            .collect();
        println!("{}", serde_json::to_string(&out)?);
    } else {
        for d in &detections {
            let [x1, y1, x2, y2] = d.box_xyxy;
            let mask = d.mask.as_ref().map_or(String::new(), |m| {
                format!("  mask {} px", m.data.iter().filter(|&&v| v > 0).count())
            });
            println!(
                "{:<20} {:.3}  [{x1:.1}, {y1:.1}, {x2:.1}, {y2:.1}]{mask}",
                name(d.class_id),
                d.score
            );
        }
        eprintln!("{} detections", detections.len());
    }
    Ok(())
}
