//! Persistence of remote config changes: a JSON state file mapping `ROBOT/CAMERA` to the
//! camera's current [`Settings`], written atomically (temporary file, then rename) on every
//! accepted change and read at start, where it takes precedence over the TOML config.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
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
}

#[derive(Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct StateDoc {
    version: u32,
    /// Settings by `ROBOT/CAMERA`.
    cameras: BTreeMap<String, Settings>,
}

/// The state file and what it holds.
#[derive(Debug)]
pub struct StateFile {
    path: PathBuf,
    doc: Mutex<StateDoc>,
}

fn entry_key(robot: &str, camera: &str) -> String {
    format!("{robot}/{camera}")
}

impl StateFile {
    /// Reads the state file; a missing file is an empty state.
    pub fn load(path: &Path) -> Result<Self, StateError> {
        let doc = match std::fs::read_to_string(path) {
            Ok(text) => serde_json::from_str(&text).map_err(|e| StateError::Parse {
                path: path.display().to_string(),
                reason: e.to_string(),
            })?,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => StateDoc {
                version: 1,
                ..Default::default()
            },
            Err(e) => {
                return Err(StateError::Io {
                    path: path.display().to_string(),
                    reason: e.to_string(),
                })
            }
        };
        Ok(Self {
            path: path.to_path_buf(),
            doc: Mutex::new(doc),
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

    /// Records a camera's settings and writes the file. On error the file and the in-memory
    /// state are as before.
    pub fn store(&self, robot: &str, camera: &str, settings: &Settings) -> Result<(), StateError> {
        let io = |e: std::io::Error| StateError::Io {
            path: self.path.display().to_string(),
            reason: e.to_string(),
        };
        let mut doc = self.lock();
        let key = entry_key(robot, camera);
        let previous = doc.cameras.insert(key.clone(), settings.clone());
        doc.version = 1;
        let result = (|| {
            let text = serde_json::to_string_pretty(&*doc).map_err(|e| StateError::Parse {
                path: self.path.display().to_string(),
                reason: e.to_string(),
            })?;
            if let Some(dir) = self.path.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir).map_err(io)?;
            }
            let tmp = self.path.with_extension("json.tmp");
            std::fs::write(&tmp, text).map_err(io)?;
            std::fs::rename(&tmp, &self.path).map_err(io)
        })();
        if result.is_err() {
            match previous {
                Some(p) => doc.cameras.insert(key, p),
                None => doc.cameras.remove(&key),
            };
        }
        result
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
        let again = StateFile::load(&path).unwrap();
        assert_eq!(again.get("r", "c"), Some(settings));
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
}
