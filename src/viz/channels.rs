//! The Foxglove channels of cameras on one SDK context: the same code feeds the live server and
//! `hdf3d record`'s MCAP files, so both carry the same topics and schemas. Channels are made
//! the first time a camera is seen and logged with the capture time as log time.

use std::collections::HashMap;
use std::sync::Arc;

use foxglove::messages::{
    CameraCalibration, CompressedImage, FrameTransform, ImageAnnotations, SceneUpdate,
};
use foxglove::{Channel, Context};

use super::scene;
use crate::detections::DetectionFrame;
use crate::geometry::Intrinsics;

/// A camera's topic names.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Topics {
    pub boxes: String,
    pub image: String,
    pub annotations: String,
    pub calibration: String,
}

/// The shared transform topic.
pub const TF_TOPIC: &str = "/tf";

impl Topics {
    /// `/ROBOT/CAMERA/{boxes,image,annotations,calibration}`.
    pub fn new(robot: &str, camera: &str) -> Self {
        let root = format!("/{robot}/{camera}");
        Self {
            boxes: format!("{root}/boxes"),
            image: format!("{root}/image"),
            annotations: format!("{root}/annotations"),
            calibration: format!("{root}/calibration"),
        }
    }
}

/// One camera's channels, and what it logged last.
pub struct CameraChannels {
    robot: String,
    camera: String,
    boxes: Channel<SceneUpdate>,
    image: Channel<CompressedImage>,
    annotations: Channel<ImageAnnotations>,
    calibration: Channel<CameraCalibration>,
    tf: Arc<Channel<FrameTransform>>,
    /// The entity ids of the last `SceneUpdate`: those the next one lacks are deleted.
    last_entities: Vec<String>,
}

impl CameraChannels {
    /// The camera's channels on `ctx`; `tf` is the context's shared `/tf` channel.
    pub fn new(
        ctx: &Arc<Context>,
        tf: &Arc<Channel<FrameTransform>>,
        robot: &str,
        camera: &str,
    ) -> Self {
        let t = Topics::new(robot, camera);
        Self {
            robot: robot.to_string(),
            camera: camera.to_string(),
            boxes: ctx.channel_builder(t.boxes).build(),
            image: ctx.channel_builder(t.image).build(),
            annotations: ctx.channel_builder(t.annotations).build(),
            calibration: ctx.channel_builder(t.calibration).build(),
            tf: Arc::clone(tf),
            last_entities: Vec::new(),
        }
    }

    /// The `/tf` channel for `ctx` (one per context).
    pub fn tf_channel(ctx: &Arc<Context>) -> Arc<Channel<FrameTransform>> {
        Arc::new(ctx.channel_builder(TF_TOPIC).build())
    }

    /// Logs a frame's 3D boxes, its 2D boxes and the camera's transform.
    pub fn log_detections(&mut self, frame: &DetectionFrame, classes: &[String]) {
        let t = frame.capture_time_ns;
        let update = scene::scene_update(frame, classes, &mut self.last_entities);
        self.boxes.log_with_time(&update, t);
        self.annotations
            .log_with_time(&scene::image_annotations(frame, classes), t);
        self.tf.log_with_time(&scene::camera_transform(frame, t), t);
        if let Some(robot) = scene::robot_transform(frame, t) {
            self.tf.log_with_time(&robot, t);
        }
    }

    /// Logs a JPEG of the colour image and, with intrinsics, the camera's calibration.
    pub fn log_image(
        &self,
        capture_time_ns: u64,
        width: usize,
        height: usize,
        jpeg: &[u8],
        intrinsics: Option<&Intrinsics>,
    ) {
        let frame_id = scene::camera_frame_id(&self.robot, &self.camera);
        let ts = scene::timestamp(capture_time_ns);
        self.image.log_with_time(
            &CompressedImage {
                timestamp: Some(ts),
                frame_id: frame_id.clone(),
                data: jpeg.to_vec().into(),
                format: "jpeg".to_string(),
            },
            capture_time_ns,
        );
        if let Some(k) = intrinsics {
            self.calibration.log_with_time(
                &scene::camera_calibration(&frame_id, capture_time_ns, width, height, k),
                capture_time_ns,
            );
        }
    }
}

/// Every camera's channels on one context, made as cameras appear (the recorder's use: cameras
/// are discovered from the frames that arrive).
pub struct Fleet {
    ctx: Arc<Context>,
    tf: Arc<Channel<FrameTransform>>,
    cameras: HashMap<(String, String), CameraChannels>,
}

impl Fleet {
    pub fn new(ctx: &Arc<Context>) -> Self {
        Self {
            ctx: Arc::clone(ctx),
            tf: CameraChannels::tf_channel(ctx),
            cameras: HashMap::new(),
        }
    }

    /// The channels of `robot/camera`, made on first use.
    pub fn camera(&mut self, robot: &str, camera: &str) -> &mut CameraChannels {
        let (ctx, tf) = (&self.ctx, &self.tf);
        self.cameras
            .entry((robot.to_string(), camera.to_string()))
            .or_insert_with(|| CameraChannels::new(ctx, tf, robot, camera))
    }

    /// How many cameras have channels.
    pub fn len(&self) -> usize {
        self.cameras.len()
    }

    pub fn is_empty(&self) -> bool {
        self.cameras.is_empty()
    }
}
