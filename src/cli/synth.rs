//! `hdf3d synth`: generates synthetic warehouse recordings with exact ground truth, in the BOP
//! layout.

use std::path::PathBuf;

use anyhow::Context;

use crate::synth::dataset::DEFAULT_MIN_VISIB_FRACT;
use crate::synth::{
    write_family_dataset_with, write_yolo_dataset, Family, LabelPolicy, Motion, Randomisation,
    SensorKind, SynthConfig, YoloSplit,
};

/// The depth sensor model, as the command line names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SensorArg {
    /// Exact depth.
    Ideal,
    /// Azure Kinect-like time of flight: 5.5 m range, noise growing with distance, edge holes.
    Kinect,
    /// ZED2-like stereo: disparity noise, texture-less holes.
    Stereo,
}

impl From<SensorArg> for SensorKind {
    fn from(s: SensorArg) -> Self {
        match s {
            SensorArg::Ideal => SensorKind::Ideal,
            SensorArg::Kinect => SensorKind::Kinect,
            SensorArg::Stereo => SensorKind::Stereo,
        }
    }
}

/// The scene family, as the command line names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FamilyArg {
    /// Pallet-racking aisles driven straight down (camera 0.5-1.5 m high, pitched 2-12
    /// degrees); obj_ids 1-7. The same seed writes the same bytes as before families existed.
    Aisle,
    /// Open staging / block-stacking halls crossed diagonally on turning paths (camera 0.3-2.5 m
    /// high, pitched 0-25 degrees, rolled up to 2.5), every class in several standard sizes
    /// (obj_ids 1-19).
    Staging,
}

impl From<FamilyArg> for Family {
    fn from(f: FamilyArg) -> Self {
        match f {
            FamilyArg::Aisle => Family::Aisle,
            FamilyArg::Staging => Family::Staging,
        }
    }
}

/// Arguments of `hdf3d synth`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Output directory (the data set root; created if missing, files in it overwritten).
    #[arg(long)]
    pub out: PathBuf,
    /// Scene family: what kind of place the scenes show.
    #[arg(long, value_enum, default_value_t = FamilyArg::Aisle)]
    pub family: FamilyArg,
    /// Number of scenes (each a separate warehouse aisle or hall and camera drive).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=999_999))]
    pub scenes: u32,
    /// Images per scene, played in order along the camera path.
    #[arg(long, default_value_t = 20, value_parser = clap::value_parser!(u32).range(1..=999_999))]
    pub images: u32,
    /// Seed: the same seed and arguments write the same bytes.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Depth sensor model.
    #[arg(long, value_enum, default_value_t = SensorArg::Ideal)]
    pub sensor: SensorArg,
    /// Image width, pixels.
    #[arg(long, default_value_t = 640, value_parser = clap::value_parser!(u32).range(16..=8192))]
    pub width: u32,
    /// Image height, pixels.
    #[arg(long, default_value_t = 480, value_parser = clap::value_parser!(u32).range(16..=8192))]
    pub height: u32,
    /// Label an instance only with at least this many visible pixels (default 400 at 640 x 480,
    /// scaled with the image area; 0 with --min-visib-fract 0: every instance in view, fully
    /// occluded ones included).
    #[arg(long = "min-visib-px")]
    pub min_visib_px: Option<u64>,
    /// Label an instance only with at least this share of its silhouette visible (0..=1).
    #[arg(long = "min-visib-fract", default_value_t = DEFAULT_MIN_VISIB_FRACT)]
    pub min_visib_fract: f64,
    /// Domain randomisation for detector training: lights and light colour, object and surface
    /// colours, image-space textures, distractor clutter, camera height / pitch / roll / heading
    /// and field of view, exposure, blur, noise and JPEG artefacts (see `synth::randomise`).
    /// Without it the output is the plain generator's, byte for byte.
    #[arg(long)]
    pub randomise: bool,
    /// Write the Ultralytics YOLO segmentation layout to --out instead of BOP: images/{train,val},
    /// labels/{train,val} (one polygon row per labelled instance), data.yaml.
    #[arg(long)]
    pub yolo: bool,
    /// With --yolo: the last this many scenes go to the val split.
    #[arg(long = "val-scenes", default_value_t = 0)]
    pub val_scenes: u32,
    /// Forklifts and pallet trucks driving through each scene at constant velocity (up to this
    /// many: placements that would pass through something or out of view are left out), for
    /// tracking ground truth (`vel_w_mps` in scene_gt.json). 0: every object stands, and the
    /// images are the same as before movers existed.
    #[arg(long, default_value_t = 0, value_parser = clap::value_parser!(u32).range(0..=16))]
    pub movers: u32,
    /// The robot's speed along its path, m/s: sets each image's `time_s` in scene_camera.json
    /// (the images are evenly spaced along the path).
    #[arg(long = "robot-speed", default_value_t = crate::synth::motion::DEFAULT_ROBOT_SPEED_MPS)]
    pub robot_speed: f64,
}

/// Runs `hdf3d synth`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let cfg = SynthConfig {
        out: args.out.clone(),
        scenes: args.scenes,
        images_per_scene: args.images,
        seed: args.seed,
        sensor: args.sensor.into(),
        width: args.width as usize,
        height: args.height as usize,
        labels: LabelPolicy {
            min_visib_px: args.min_visib_px.unwrap_or(
                LabelPolicy::default_for(args.width as usize, args.height as usize).min_visib_px,
            ),
            min_visib_fract: args.min_visib_fract,
        },
        motion: Motion {
            movers: args.movers,
            robot_speed_mps: args.robot_speed,
        },
    };
    let started = std::time::Instant::now();
    let family = Family::from(args.family);
    let randomise = args.randomise.then(Randomisation::broad);
    let summary = if args.yolo {
        write_yolo_dataset(
            &cfg,
            family,
            randomise.as_ref(),
            YoloSplit {
                val_scenes: args.val_scenes,
            },
        )
    } else {
        write_family_dataset_with(&cfg, family, randomise.as_ref())
    }
    .with_context(|| format!("generating a synthetic data set in {}", args.out.display()))?;
    let per_class: Vec<String> = summary
        .visible_per_class
        .iter()
        .map(|(k, v)| format!("{k} {v}"))
        .collect();
    println!(
        "wrote {} images ({} {} scenes, sensor {}, {}x{}) to {} in {:.1} s: {} ground-truth entries, visible: {}",
        summary.images,
        cfg.scenes,
        family.name(),
        cfg.sensor.name(),
        cfg.width,
        cfg.height,
        cfg.out.display(),
        started.elapsed().as_secs_f64(),
        summary.instances,
        per_class.join(", ")
    );
    Ok(())
}
