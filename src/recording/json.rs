//! Reading the BOP JSON files field by field, so that every error names the file and the field
//! (`"12"[3].cam_R_m2c[4]`), not just a line and column.

use std::path::{Path, PathBuf};

use serde_json::{Map, Value};

use super::RecordingError;

/// Reads and parses a JSON file. A missing file is [`RecordingError::MissingFile`].
pub(super) fn read_json(path: &Path) -> Result<Value, RecordingError> {
    let bytes = std::fs::read(path).map_err(|e| io_error(path, e))?;
    serde_json::from_slice(&bytes).map_err(|error| RecordingError::Json {
        path: path.to_path_buf(),
        error,
    })
}

/// Maps an I/O error on `path` to a missing-file or I/O error.
pub(super) fn io_error(path: &Path, e: std::io::Error) -> RecordingError {
    if e.kind() == std::io::ErrorKind::NotFound {
        RecordingError::MissingFile {
            path: path.to_path_buf(),
        }
    } else {
        RecordingError::Io {
            path: path.to_path_buf(),
            error: e,
        }
    }
}

/// A cursor on one JSON value that knows the file and the field path it came from.
#[derive(Clone, Copy)]
pub(super) struct Field<'a> {
    pub path: &'a Path,
    pub value: &'a Value,
    name: &'a dyn Fn(&mut String),
}

impl<'a> Field<'a> {
    /// The field's name as a path from the file's root (`"3".cam_K[2]`).
    pub fn name(&self) -> String {
        let mut s = String::new();
        (self.name)(&mut s);
        if s.is_empty() {
            s.push_str("(root)");
        }
        s
    }

    pub fn error(&self, reason: impl Into<String>) -> RecordingError {
        RecordingError::Field {
            path: PathBuf::from(self.path),
            field: self.name(),
            reason: reason.into(),
        }
    }

    pub fn object(&self) -> Result<&'a Map<String, Value>, RecordingError> {
        self.value
            .as_object()
            .ok_or_else(|| self.error(format!("expected an object, found {}", kind(self.value))))
    }

    pub fn array(&self) -> Result<&'a [Value], RecordingError> {
        self.value
            .as_array()
            .map(Vec::as_slice)
            .ok_or_else(|| self.error(format!("expected an array, found {}", kind(self.value))))
    }

    /// A finite number.
    pub fn f64(&self) -> Result<f64, RecordingError> {
        match self.value.as_f64() {
            Some(v) if v.is_finite() => Ok(v),
            Some(v) => Err(self.error(format!("expected a finite number, found {v}"))),
            None => Err(self.error(format!("expected a number, found {}", kind(self.value)))),
        }
    }

    /// A non-negative integer (BOP writes counts and ids as integers; `3.0` is accepted).
    pub fn u64(&self) -> Result<u64, RecordingError> {
        if let Some(v) = self.value.as_u64() {
            return Ok(v);
        }
        match self.value.as_f64() {
            Some(v) if v >= 0.0 && v.fract() == 0.0 && v < 9.0e15 => Ok(v as u64),
            _ => Err(self.error(format!(
                "expected a non-negative integer, found {}",
                self.value
            ))),
        }
    }

    /// An integer, possibly negative (box corners may lie left of the image).
    pub fn i64(&self) -> Result<i64, RecordingError> {
        if let Some(v) = self.value.as_i64() {
            return Ok(v);
        }
        match self.value.as_f64() {
            Some(v) if v.fract() == 0.0 && v.abs() < 9.0e15 => Ok(v as i64),
            _ => Err(self.error(format!("expected an integer, found {}", self.value))),
        }
    }

    pub fn u32(&self) -> Result<u32, RecordingError> {
        let v = self.u64()?;
        u32::try_from(v).map_err(|_| self.error(format!("{v} does not fit in 32 bits")))
    }

    pub fn string(&self) -> Result<&'a str, RecordingError> {
        self.value
            .as_str()
            .ok_or_else(|| self.error(format!("expected a string, found {}", kind(self.value))))
    }

    /// Exactly `N` finite numbers.
    pub fn f64_array<const N: usize>(&self) -> Result<[f64; N], RecordingError> {
        let items = self.array()?;
        if items.len() != N {
            return Err(self.error(format!("expected {N} numbers, found {}", items.len())));
        }
        let mut out = [0.0; N];
        for (i, o) in out.iter_mut().enumerate() {
            *o = self.index(i, &items[i], |f| f.f64())?;
        }
        Ok(out)
    }

    /// Exactly `N` integers.
    pub fn i64_array<const N: usize>(&self) -> Result<[i64; N], RecordingError> {
        let items = self.array()?;
        if items.len() != N {
            return Err(self.error(format!("expected {N} integers, found {}", items.len())));
        }
        let mut out = [0; N];
        for (i, o) in out.iter_mut().enumerate() {
            *o = self.index(i, &items[i], |f| f.i64())?;
        }
        Ok(out)
    }

    /// Runs `f` on member `key`; an absent member is an error naming it.
    pub fn key<T>(
        &self,
        key: &str,
        f: impl FnOnce(Field<'_>) -> Result<T, RecordingError>,
    ) -> Result<T, RecordingError> {
        match self.key_opt(key, f)? {
            Some(v) => Ok(v),
            None => {
                let name = |s: &mut String| {
                    (self.name)(s);
                    push_key(s, key);
                };
                Err(Field {
                    path: self.path,
                    value: self.value,
                    name: &name,
                }
                .error("missing field"))
            }
        }
    }

    /// Runs `f` on member `key` when it is present (and not `null`).
    pub fn key_opt<T>(
        &self,
        key: &str,
        f: impl FnOnce(Field<'_>) -> Result<T, RecordingError>,
    ) -> Result<Option<T>, RecordingError> {
        let map = self.object()?;
        match map.get(key) {
            None | Some(Value::Null) => Ok(None),
            Some(v) => {
                let name = |s: &mut String| {
                    (self.name)(s);
                    push_key(s, key);
                };
                f(Field {
                    path: self.path,
                    value: v,
                    name: &name,
                })
                .map(Some)
            }
        }
    }

    /// Runs `f` on array element `i` (already fetched as `v`).
    pub fn index<T>(
        &self,
        i: usize,
        v: &Value,
        f: impl FnOnce(Field<'_>) -> Result<T, RecordingError>,
    ) -> Result<T, RecordingError> {
        let name = |s: &mut String| {
            (self.name)(s);
            s.push_str(&format!("[{i}]"));
        };
        f(Field {
            path: self.path,
            value: v,
            name: &name,
        })
    }

    /// Runs `f` on every member of an object, in the file's key order.
    pub fn each_member(
        &self,
        mut f: impl FnMut(&str, Field<'_>) -> Result<(), RecordingError>,
    ) -> Result<(), RecordingError> {
        for (k, v) in self.object()? {
            let name = |s: &mut String| {
                (self.name)(s);
                push_key(s, k);
            };
            f(
                k,
                Field {
                    path: self.path,
                    value: v,
                    name: &name,
                },
            )?;
        }
        Ok(())
    }
}

/// Runs `f` on the root value of a file.
pub(super) fn root<T>(
    path: &Path,
    value: &Value,
    f: impl FnOnce(Field<'_>) -> Result<T, RecordingError>,
) -> Result<T, RecordingError> {
    let name = |_: &mut String| {};
    f(Field {
        path,
        value,
        name: &name,
    })
}

fn push_key(s: &mut String, key: &str) {
    if !s.is_empty() {
        s.push('.');
    }
    s.push('"');
    s.push_str(key);
    s.push('"');
}

pub use crate::num::json_kind as kind;
