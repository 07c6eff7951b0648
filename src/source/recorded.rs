//! The recorded-frame source: replays one scene of a BOP recording (see
//! `shared/docs/recording-format.md`) in ascending image id order, once or in a loop, at the rate
//! the caller paces it with ([`FrameSource::interval`]). Frames carry the recording's
//! ground-truth boxes when it has them, and are stamped with the time they are read.

use std::path::{Path, PathBuf};
use std::time::Duration;

use super::{interval_from_rate, unix_now_ns, FrameSource, SourceError};
use crate::frame::CameraFrame;
use crate::recording::{Dataset, RecordingError, Scene};

/// Plays one scene of a recording.
pub struct RecordedSource {
    dataset_dir: PathBuf,
    split: String,
    scene: Scene,
    image_ids: Vec<u32>,
    class_names: Option<Vec<String>>,
    interval: Duration,
    looping: bool,
    next: usize,
    seq: u64,
}

fn err(dir: &Path, e: RecordingError) -> SourceError {
    SourceError::Recording {
        path: dir.display().to_string(),
        reason: e.to_string(),
    }
}

impl RecordedSource {
    /// Opens scene `scene` (the split's first scene when `None`) of the recording at `dataset`.
    pub fn open(
        dataset: &Path,
        split: &str,
        scene: Option<u32>,
        rate_hz: f64,
        looping: bool,
    ) -> Result<Self, SourceError> {
        let ds = Dataset::open(dataset).map_err(|e| err(dataset, e))?;
        let scene_id = match scene {
            Some(id) => id,
            None => *ds
                .scene_ids(split)
                .map_err(|e| err(dataset, e))?
                .first()
                .ok_or_else(|| SourceError::Recording {
                    path: dataset.join(split).display().to_string(),
                    reason: "no scenes in this split".into(),
                })?,
        };
        let scene = ds
            .open_scene(split, scene_id)
            .map_err(|e| err(dataset, e))?;
        let image_ids = scene.image_ids().to_vec();
        if image_ids.is_empty() {
            return Err(SourceError::Recording {
                path: scene.dir().display().to_string(),
                reason: "the scene has no images".into(),
            });
        }
        let class_names = scene
            .has_ground_truth()
            .then(|| ds.classes().values().cloned().collect());
        Ok(Self {
            dataset_dir: dataset.to_path_buf(),
            split: split.to_string(),
            scene,
            image_ids,
            class_names,
            interval: interval_from_rate(rate_hz),
            looping,
            next: 0,
            seq: 0,
        })
    }

    /// Number of images in the scene.
    pub fn len(&self) -> usize {
        self.image_ids.len()
    }

    pub fn is_empty(&self) -> bool {
        self.image_ids.is_empty()
    }
}

impl FrameSource for RecordedSource {
    fn describe(&self) -> String {
        format!(
            "recording {} {}/{:06} ({} frames{})",
            self.dataset_dir.display(),
            self.split,
            self.scene.scene_id(),
            self.image_ids.len(),
            if self.looping { ", looping" } else { "" }
        )
    }

    fn class_names(&self) -> Option<Vec<String>> {
        self.class_names.clone()
    }

    fn interval(&self) -> Option<Duration> {
        Some(self.interval)
    }

    fn next_frame(&mut self, frame: &mut CameraFrame) -> Result<bool, SourceError> {
        if self.next >= self.image_ids.len() {
            if !self.looping {
                return Ok(false);
            }
            self.next = 0;
        }
        let im_id = self.image_ids[self.next];
        self.next += 1;
        let seq = self.seq;
        self.seq += 1;
        self.scene
            .read_frame(im_id, frame)
            .map_err(|e| err(&self.dataset_dir, e))?;
        frame.seq = seq;
        frame.capture_time_ns = unix_now_ns();
        Ok(true)
    }
}
