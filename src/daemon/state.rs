//! Persistence of remote config changes: a JSON state file mapping `ROBOT/CAMERA` to the
//! camera's current [`Settings`], written on every accepted change and read at start, where it
//! takes precedence over the TOML config.
//!
//! One daemon owns a state file: [`StateFile::load`] takes an exclusive lock (`flock`) on
//! `<state file>.lock` beside it and holds it for the daemon's lifetime, so a second daemon given
//! the same file refuses to start ([`StateError::Locked`]) instead of overwriting the first's
//! accepted changes. Writes are durable: a temporary file with a unique name in the same
//! directory, written and fsynced, renamed over the state file, then the directory fsynced; an
//! acknowledged change survives a crash or a power loss.

use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

use serde::{Deserialize, Serialize};

use super::config::Settings;

/// Why the state file could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum StateError {
    #[error("state file {path}: {reason}")]
    Io { path: String, reason: String },
    #[error("state file {path}: {reason}")]
    Parse { path: String, reason: String },
    #[error(
        "state file {path} is in use by another hdf3d daemon (it holds the lock {lock}); \
         give each daemon its own state_file"
    )]
    Locked { path: String, lock: String },
}

#[derive(Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct StateDoc {
    version: u32,
    /// Settings by `ROBOT/CAMERA`.
    cameras: BTreeMap<String, Settings>,
}

/// Rewrites the floor height and pitch that state files before the mounting held
/// (`floor.height_m`, `floor.pitch_deg`, written with every camera's settings) into the
/// camera's `mounting` (`translation_m = [0, 0, height]`, `rpy_deg = [0, pitch, 0]`, the same
/// floor plane), unless the entry already has a mounting; then the old keys are dropped.
fn migrate_floor_mounting(doc: &mut serde_json::Value, path: &Path) {
    let Some(cameras) = doc.get_mut("cameras").and_then(|c| c.as_object_mut()) else {
        return;
    };
    for (camera, settings) in cameras.iter_mut() {
        let Some(entry) = settings.as_object_mut() else {
            continue;
        };
        let Some(floor) = entry.get_mut("floor").and_then(|f| f.as_object_mut()) else {
            continue;
        };
        let height = floor.remove("height_m");
        let pitch = floor.remove("pitch_deg");
        if height.is_none() && pitch.is_none() {
            continue;
        }
        if entry.contains_key("mounting") {
            continue;
        }
        let number = |v: Option<serde_json::Value>, default: f64| {
            v.and_then(|v| v.as_f64()).unwrap_or(default)
        };
        let (h, p) = (number(height, 1.0), number(pitch, 0.0));
        tracing::info!(
            state_file = %path.display(),
            camera = %camera,
            height_m = h,
            pitch_deg = p,
            "state file: floor.height_m / floor.pitch_deg moved to the camera's mounting"
        );
        entry.insert(
            "mounting".into(),
            serde_json::json!({ "translation_m": [0.0, 0.0, h], "rpy_deg": [0.0, p, 0.0] }),
        );
    }
}

/// The state file and what it holds; owns the file's lock while it lives.
#[derive(Debug)]
pub struct StateFile {
    path: PathBuf,
    doc: Mutex<StateDoc>,
    /// `<state file>.lock`, locked exclusively; the lock goes with the file handle (and with
    /// the process, however it ends).
    _lock: File,
}

fn entry_key(robot: &str, camera: &str) -> String {
    format!("{robot}/{camera}")
}

/// The directory holding `path` (`.` for a bare file name).
fn parent_dir(path: &Path) -> &Path {
    path.parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
}

/// Temporary files of this process get distinct names.
static TMP_COUNTER: AtomicU64 = AtomicU64::new(0);

impl StateFile {
    /// Locks the state file (creating its directory and `<file>.lock` when missing), then reads
    /// it; a missing file is an empty state. Another daemon holding the lock is
    /// [`StateError::Locked`].
    pub fn load(path: &Path) -> Result<Self, StateError> {
        let io = |e: std::io::Error| StateError::Io {
            path: path.display().to_string(),
            reason: e.to_string(),
        };
        let name = path.file_name().ok_or_else(|| StateError::Io {
            path: path.display().to_string(),
            reason: "not a file name".into(),
        })?;
        std::fs::create_dir_all(parent_dir(path)).map_err(io)?;
        let mut lock_name = name.to_os_string();
        lock_name.push(".lock");
        let lock_path = path.with_file_name(lock_name);
        let lock = OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&lock_path)
            .map_err(|e| StateError::Io {
                path: path.display().to_string(),
                reason: format!("lock {}: {e}", lock_path.display()),
            })?;
        match lock.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                return Err(StateError::Locked {
                    path: path.display().to_string(),
                    lock: lock_path.display().to_string(),
                })
            }
            Err(std::fs::TryLockError::Error(e)) => {
                return Err(StateError::Io {
                    path: path.display().to_string(),
                    reason: format!("locking {}: {e}", lock_path.display()),
                })
            }
        }
        let parse_err = |e: serde_json::Error| StateError::Parse {
            path: path.display().to_string(),
            reason: e.to_string(),
        };
        let doc = match std::fs::read_to_string(path) {
            Ok(text) => {
                let mut value: serde_json::Value =
                    serde_json::from_str(&text).map_err(parse_err)?;
                migrate_floor_mounting(&mut value, path);
                serde_json::from_value(value).map_err(parse_err)?
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => StateDoc {
                version: 1,
                ..Default::default()
            },
            Err(e) => return Err(io(e)),
        };
        Ok(Self {
            path: path.to_path_buf(),
            doc: Mutex::new(doc),
            _lock: lock,
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The persisted settings of a camera, if any.
    pub fn get(&self, robot: &str, camera: &str) -> Option<Settings> {
        self.lock().cameras.get(&entry_key(robot, camera)).cloned()
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, StateDoc> {
        self.doc.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Records a camera's settings and writes the file durably. On error the file and the
    /// in-memory state are as before.
    pub fn store(&self, robot: &str, camera: &str, settings: &Settings) -> Result<(), StateError> {
        let mut doc = self.lock();
        let key = entry_key(robot, camera);
        let previous = doc.cameras.insert(key.clone(), settings.clone());
        doc.version = 1;
        let result = serde_json::to_string_pretty(&*doc)
            .map_err(|e| StateError::Parse {
                path: self.path.display().to_string(),
                reason: e.to_string(),
            })
            .and_then(|text| self.write_durably(text.as_bytes()));
        if result.is_err() {
            match previous {
                Some(p) => doc.cameras.insert(key, p),
                None => doc.cameras.remove(&key),
            };
        }
        result
    }

    /// Write a uniquely named temporary file, fsync it, rename it over the state file, fsync
    /// the directory (so the rename itself is on disk).
    fn write_durably(&self, bytes: &[u8]) -> Result<(), StateError> {
        let io = |what: &str, e: std::io::Error| StateError::Io {
            path: self.path.display().to_string(),
            reason: format!("{what}: {e}"),
        };
        let dir = parent_dir(&self.path);
        let name = self
            .path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let tmp = dir.join(format!(
            ".{name}.{}.{}.tmp",
            std::process::id(),
            TMP_COUNTER.fetch_add(1, Ordering::Relaxed)
        ));
        let written = (|| {
            let mut f = OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&tmp)
                .map_err(|e| io("creating a temporary file", e))?;
            f.write_all(bytes).map_err(|e| io("writing", e))?;
            f.sync_all().map_err(|e| io("fsync", e))?;
            std::fs::rename(&tmp, &self.path).map_err(|e| io("renaming", e))
        })();
        if written.is_err() {
            let _ = std::fs::remove_file(&tmp);
            return written;
        }
        File::open(dir)
            .and_then(|d| d.sync_all())
            .map_err(|e| io("fsync of the directory", e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_survive_a_reload() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("sub/state.json");
        let s = StateFile::load(&path).unwrap();
        assert!(s.get("r", "c").is_none());
        let settings = Settings {
            min_score: 0.5,
            ..Default::default()
        };
        s.store("r", "c", &settings).unwrap();
        drop(s);
        let again = StateFile::load(&path).unwrap();
        assert_eq!(again.get("r", "c"), Some(settings));
        drop(again);
        std::fs::write(
            &path,
            "{\"version\": 1, \"cameras\": {\"r/c\": {\"colour\": 1}}}",
        )
        .unwrap();
        let e = StateFile::load(&path).unwrap_err();
        assert!(
            e.to_string().contains("state.json") && e.to_string().contains("colour"),
            "{e}"
        );
    }

    #[test]
    fn an_old_floor_height_and_pitch_become_the_mounting() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("state.json");
        std::fs::write(
            &path,
            r#"{"version": 1, "cameras": {
                "r/a": {"floor": {"mode": "mounting", "height_m": 0.8, "pitch_deg": 12.5}},
                "r/b": {"floor": {"height_m": 2.0},
                        "mounting": {"translation_m": [0.1, 0.0, 1.5]}}}}"#,
        )
        .unwrap();
        let s = StateFile::load(&path).unwrap();
        let a = s.get("r", "a").unwrap();
        assert_eq!(a.floor.mode, crate::perception::FloorMode::Mounting);
        assert_eq!(
            a.mounting,
            crate::geometry::Mounting::height_pitch(0.8, 12.5)
        );
        // The same floor plane as the old keys made.
        let old = crate::geometry::floor::FloorPlane::from_height_pitch(0.8, 12.5f64.to_radians())
            .unwrap();
        let new = a.mounting.floor().unwrap();
        assert!((new.offset_m - old.offset_m).abs() < 1e-12);
        assert!(new
            .normal
            .iter()
            .zip(old.normal)
            .all(|(x, y)| (x - y).abs() < 1e-12));
        // A mounting already there wins; the old key is dropped.
        let b = s.get("r", "b").unwrap();
        assert_eq!(b.mounting.translation_m, [0.1, 0.0, 1.5]);
        assert!(b.validate(None).is_ok());
    }

    #[test]
    fn a_second_owner_of_the_state_file_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("state.json");
        let first = StateFile::load(&path).unwrap();
        let settings = Settings {
            min_score: 0.5,
            ..Default::default()
        };
        first.store("r", "a", &settings).unwrap();
        // A second daemon on the same file would rewrite it from its own memory, dropping r/a.
        let e = StateFile::load(&path).unwrap_err();
        assert!(matches!(&e, StateError::Locked { .. }), "{e:?}");
        assert!(
            e.to_string().contains("state.json") && e.to_string().contains("another"),
            "{e}"
        );
        // Once the first is gone, the file opens with what it acknowledged.
        drop(first);
        let second = StateFile::load(&path).unwrap();
        assert_eq!(second.get("r", "a"), Some(settings));
    }

    #[test]
    fn writes_go_through_a_unique_temporary_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("state.json");
        // Something squatting on a fixed temporary name does not block the writes.
        std::fs::create_dir(dir.path().join("state.json.tmp")).unwrap();
        let s = StateFile::load(&path).unwrap();
        for i in 0..3 {
            let settings = Settings {
                min_points: 10 + i,
                ..Default::default()
            };
            s.store("r", "c", &settings).unwrap();
        }
        drop(s);
        assert_eq!(
            StateFile::load(&path)
                .unwrap()
                .get("r", "c")
                .unwrap()
                .min_points,
            12
        );
        // No temporary file is left behind.
        let mut names: Vec<String> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        assert_eq!(names, ["state.json", "state.json.lock", "state.json.tmp"]);
    }
}
