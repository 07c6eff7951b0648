//! rosbag2 MCAP replay: a bag's colour, aligned depth and camera info topics (CDR, as
//! `ros2 bag record` writes them, chunks uncompressed, zstd or lz4; one `.mcap` file or a
//! rosbag2 bag directory, whose `.mcap` files play in name order) played through the same
//! pairing as a live camera ([`crate::ros2::frames`]), at the recorded pace (gaps longer than
//! [`MAX_GAP`] shortened to it) or at a fixed rate, once or in a loop.
//!
//! The file is streamed, never read whole: records larger than [`MAX_RECORD`] are refused, and
//! the pairing holds at most a few messages per topic.

use std::collections::{BTreeSet, HashMap};
use std::fs::File;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use mcap::records::Record;
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};

use super::ros2::{Topics, INBOX_CAPACITY};
use super::{interval_from_rate, FrameSource, SourceError};
use crate::frame::CameraFrame;
use crate::ros2::frames::{decode_pair, InfoCache, Pairer, Stream};
use crate::ros2::{CAMERA_INFO, IMAGE};

/// The largest record (or decompressed chunk) read, bytes.
pub const MAX_RECORD: usize = 256 << 20;

/// At the recorded pace, a longer gap between two frames is played as this long.
pub const MAX_GAP: Duration = Duration::from_secs(1);

/// How a bag is played.
#[derive(Debug, Clone, PartialEq)]
pub struct BagOptions {
    pub path: PathBuf,
    pub topics: Topics,
    /// Frames per second; `None`: the recorded pace.
    pub rate_hz: Option<f64>,
    pub looping: bool,
    /// Colour and depth images pair when their stamps differ by at most this.
    pub tolerance: Duration,
}

struct Reader {
    file: File,
    linear: LinearReader,
    schemas: HashMap<u16, String>,
    channels: HashMap<u16, Stream>,
}

fn bag_err(path: &Path, reason: impl std::fmt::Display) -> SourceError {
    SourceError::Bag {
        path: path.display().to_string(),
        reason: reason.to_string(),
    }
}

impl Reader {
    fn open(path: &Path) -> Result<Self, SourceError> {
        let file = File::open(path).map_err(|e| bag_err(path, e))?;
        let options = LinearReaderOptions::default().with_record_length_limit(MAX_RECORD);
        Ok(Self {
            file,
            linear: LinearReader::new_with_options(options),
            schemas: HashMap::new(),
            channels: HashMap::new(),
        })
    }

    /// The next message of one of `topics`: its stream and CDR payload; `None` at the end.
    fn next(
        &mut self,
        path: &Path,
        topics: &Topics,
        seen: &mut BTreeSet<String>,
    ) -> Result<Option<(Stream, Vec<u8>)>, SourceError> {
        loop {
            let Some(event) = self.linear.next_event() else {
                return Ok(None);
            };
            match event.map_err(|e| bag_err(path, e))? {
                LinearReadEvent::ReadRequest(n) => {
                    let buf = self.linear.insert(n);
                    let got = self.file.read(buf).map_err(|e| bag_err(path, e))?;
                    self.linear.notify_read(got);
                }
                LinearReadEvent::Record { data, opcode } => {
                    match mcap::parse_record(opcode, data).map_err(|e| bag_err(path, e))? {
                        Record::Schema { header, .. } => {
                            self.schemas.insert(header.id, header.name);
                        }
                        Record::Channel(ch) => {
                            seen.insert(ch.topic.clone());
                            let (stream, want) = if ch.topic == topics.colour {
                                (Stream::Colour, IMAGE)
                            } else if ch.topic == topics.depth {
                                (Stream::Depth, IMAGE)
                            } else if ch.topic == topics.info {
                                (Stream::Info, CAMERA_INFO)
                            } else {
                                continue;
                            };
                            if ch.message_encoding != "cdr" {
                                return Err(bag_err(
                                    path,
                                    format!(
                                        "topic {} is encoded {:?}, not \"cdr\"",
                                        ch.topic, ch.message_encoding
                                    ),
                                ));
                            }
                            if let Some(schema) = self.schemas.get(&ch.schema_id) {
                                if schema != want {
                                    return Err(bag_err(
                                        path,
                                        format!("topic {} is {schema}, not {want}", ch.topic),
                                    ));
                                }
                            }
                            self.channels.insert(ch.id, stream);
                        }
                        Record::Message { header, data } => {
                            if let Some(&stream) = self.channels.get(&header.channel_id) {
                                return Ok(Some((stream, data.into_owned())));
                            }
                        }
                        _ => {}
                    }
                }
            }
        }
    }
}

/// The `.mcap` files of `path`: the file itself, or a bag directory's in name order.
fn bag_files(path: &Path) -> Result<Vec<PathBuf>, SourceError> {
    if !path.is_dir() {
        return Ok(vec![path.to_path_buf()]);
    }
    let mut files: Vec<PathBuf> = std::fs::read_dir(path)
        .map_err(|e| bag_err(path, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(bag_err(path, "the directory holds no .mcap file"));
    }
    Ok(files)
}

/// Frames from a rosbag2 MCAP file.
pub struct BagSource {
    options: BagOptions,
    /// The bag's files, in play order, and the one being read.
    files: Vec<PathBuf>,
    file: usize,
    reader: Reader,
    pairer: Pairer,
    info: InfoCache,
    seq: u64,
    frames_this_pass: u64,
    topics_seen: BTreeSet<String>,
    /// The last frame's stamp and when it was given out (recorded pace).
    paced: Option<(u64, Instant)>,
    /// A pass gave no frame: that was reported once, and the stream has ended.
    exhausted: bool,
}

impl BagSource {
    pub fn open(options: BagOptions) -> Result<Self, SourceError> {
        if let Some(r) = options.rate_hz {
            if !(r.is_finite() && r > 0.0 && r <= 1000.0) {
                return Err(bag_err(
                    &options.path,
                    format!("rate must be in (0, 1000] frames per second, got {r}"),
                ));
            }
        }
        let files = bag_files(&options.path)?;
        let reader = Reader::open(&files[0])?;
        let tolerance_ns = u64::try_from(options.tolerance.as_nanos()).unwrap_or(u64::MAX);
        Ok(Self {
            files,
            file: 0,
            reader,
            pairer: Pairer::new(INBOX_CAPACITY, tolerance_ns),
            options,
            info: InfoCache::default(),
            seq: 0,
            frames_this_pass: 0,
            topics_seen: BTreeSet::new(),
            paced: None,
            exhausted: false,
        })
    }

    fn pace(&mut self, stamp_ns: u64) {
        if self.options.rate_hz.is_some() {
            return;
        }
        if let Some((last, at)) = self.paced {
            let gap = Duration::from_nanos(stamp_ns.saturating_sub(last)).min(MAX_GAP);
            let due = at + gap;
            let now = Instant::now();
            if due > now {
                std::thread::sleep(due - now);
            }
        }
        self.paced = Some((stamp_ns, Instant::now()));
    }

    fn no_frames(&self) -> SourceError {
        let t = &self.options.topics;
        let seen: Vec<&str> = self.topics_seen.iter().map(String::as_str).collect();
        bag_err(
            &self.options.path,
            format!(
                "no colour and depth images with camera info on {} + {} + {} (stamps within \
                 {} ms); the bag's topics: {}",
                t.colour,
                t.depth,
                t.info,
                self.options.tolerance.as_millis(),
                if seen.is_empty() {
                    "none".to_string()
                } else {
                    seen.join(", ")
                }
            ),
        )
    }
}

impl FrameSource for BagSource {
    fn describe(&self) -> String {
        format!(
            "bag {} ({} + {} + {})",
            self.options.path.display(),
            self.options.topics.colour,
            self.options.topics.depth,
            self.options.topics.info
        )
    }

    fn class_names(&self) -> Option<Vec<String>> {
        None
    }

    fn interval(&self) -> Option<Duration> {
        self.options.rate_hz.map(interval_from_rate)
    }

    fn dropped(&self) -> u64 {
        self.pairer.dropped
    }

    fn next_frame(&mut self, frame: &mut CameraFrame) -> Result<bool, SourceError> {
        if self.exhausted {
            return Ok(false);
        }
        loop {
            // A pair waits for the first camera info (bags often record it after the images).
            let pair = if self.pairer.waiting(Stream::Info) {
                self.pairer.take_pair()
            } else {
                None
            };
            if let Some((colour, depth)) = pair {
                self.info.update(self.pairer.info()).map_err(|e| {
                    SourceError::Ros2(format!("camera info on {}: {e}", self.options.topics.info))
                })?;
                decode_pair(&colour, &depth, self.info.get(), frame)
                    .map_err(|e| SourceError::Ros2(e.to_string()))?;
                self.pace(frame.capture_time_ns);
                frame.seq = self.seq;
                self.seq += 1;
                self.frames_this_pass += 1;
                return Ok(true);
            }
            let path = self.files[self.file].clone();
            match self
                .reader
                .next(&path, &self.options.topics, &mut self.topics_seen)?
            {
                Some((stream, payload)) => self.pairer.push(stream, payload),
                None if self.file + 1 < self.files.len() => {
                    self.file += 1;
                    self.reader = Reader::open(&self.files[self.file])?;
                }
                None => {
                    if self.frames_this_pass == 0 {
                        self.exhausted = true;
                        return Err(self.no_frames());
                    }
                    if !self.options.looping {
                        return Ok(false);
                    }
                    self.file = 0;
                    self.reader = Reader::open(&self.files[0])?;
                    self.frames_this_pass = 0;
                    self.paced = None;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros2::testing::{image_2x2, info_2x2};
    use mcap::records::MessageHeader;

    fn topics() -> Topics {
        Topics {
            colour: "/cam/color".into(),
            depth: "/cam/depth".into(),
            info: "/cam/info".into(),
        }
    }

    /// A bag written by the `mcap` crate (zstd chunks): `frames` colour + depth pairs 50 ms
    /// apart and one camera info.
    fn write_bag(path: &Path, frames: u64) {
        let file = std::io::BufWriter::new(File::create(path).unwrap());
        let mut w = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .create(file)
            .unwrap();
        let image_schema = w.add_schema(IMAGE, "ros2msg", b"").unwrap();
        let info_schema = w.add_schema(CAMERA_INFO, "ros2msg", b"").unwrap();
        let meta = Default::default();
        let t = topics();
        let colour = w
            .add_channel(image_schema, &t.colour, "cdr", &meta)
            .unwrap();
        let depth = w.add_channel(image_schema, &t.depth, "cdr", &meta).unwrap();
        let info = w.add_channel(info_schema, &t.info, "cdr", &meta).unwrap();
        let other = w.add_channel(info_schema, "/other", "cdr", &meta).unwrap();
        let info_msg = info_2x2();
        let put = |w: &mut mcap::Writer<_>, channel_id: u16, t: u64, data: &[u8]| {
            let header = MessageHeader {
                channel_id,
                sequence: 0,
                log_time: t,
                publish_time: t,
            };
            w.write_to_known_channel(&header, data).unwrap();
        };
        put(&mut w, info, 0, &info_msg);
        put(&mut w, other, 0, &info_msg);
        for i in 0..frames {
            let t = 1_000_000_000 + i * 50_000_000;
            put(&mut w, colour, t, &image_2x2(t, "rgb8", 3, 7));
            put(
                &mut w,
                depth,
                t + 1,
                &image_2x2(t + 1_000_000, "16UC1", 2, 7),
            );
        }
        w.finish().unwrap();
    }

    fn options(path: &Path) -> BagOptions {
        BagOptions {
            path: path.to_path_buf(),
            topics: topics(),
            rate_hz: Some(1000.0),
            looping: false,
            tolerance: Duration::from_millis(5),
        }
    }

    #[test]
    fn a_bag_plays_its_pairs_in_order_then_loops_or_ends() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.mcap");
        write_bag(&path, 3);
        let mut src = BagSource::open(options(&path)).unwrap();
        let mut frame = CameraFrame::default();
        let mut stamps = Vec::new();
        while src.next_frame(&mut frame).unwrap() {
            stamps.push((frame.seq, frame.capture_time_ns));
        }
        assert_eq!(
            stamps,
            [(0, 1_000_000_000), (1, 1_050_000_000), (2, 1_100_000_000)]
        );
        assert_eq!(frame.depth.get(0, 0), Some(f64::from(0x0707u16) / 1000.0));
        let mut looping = BagSource::open(BagOptions {
            looping: true,
            rate_hz: None,
            ..options(&path)
        })
        .unwrap();
        let t0 = Instant::now();
        for _ in 0..7 {
            assert!(looping.next_frame(&mut frame).unwrap());
        }
        assert_eq!(frame.seq, 6);
        assert_eq!(frame.capture_time_ns, 1_000_000_000);
        // The recorded pace: 50 ms between frames within a pass.
        assert!(
            t0.elapsed() >= Duration::from_millis(200),
            "{:?}",
            t0.elapsed()
        );
    }

    #[test]
    fn a_bag_without_the_topics_says_which_it_has() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.mcap");
        write_bag(&path, 1);
        let mut opts = options(&path);
        opts.topics.colour = "/camera/camera/color/image_raw".into();
        let mut src = BagSource::open(opts).unwrap();
        let mut frame = CameraFrame::default();
        let e = src.next_frame(&mut frame).unwrap_err().to_string();
        assert!(
            e.contains("the bag's topics: /cam/color, /cam/depth, /cam/info, /other"),
            "{e}"
        );
        assert!(!src.next_frame(&mut frame).unwrap());
        std::fs::write(&path, b"not an mcap file").unwrap();
        let e = BagSource::open(options(&path))
            .unwrap()
            .next_frame(&mut frame)
            .unwrap_err();
        assert!(e.to_string().starts_with("bag "), "{e}");
        let e = BagSource::open(options(&dir.path().join("missing.mcap")))
            .err()
            .unwrap();
        assert!(e.to_string().contains("missing.mcap"), "{e}");
    }
}
