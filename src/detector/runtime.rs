//! The ONNX Runtime library: finding it, loading it once per process, and its execution
//! providers and thread counts.
//!
//! `ort` is built with `load-dynamic`: the shared library (>= 1.31) is loaded at run time from the
//! path in the config or `ORT_DYLIB_PATH`. Loading is checked before `ort` sees the path (a
//! missing file, a file that is not a shared library, a library without the ONNX Runtime API or
//! one that is too old are typed errors), and `ort` is never used before a successful load, so
//! that its internal fallback (which panics on a bad path) is never reached.

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use ort::environment::Environment;

/// The oldest ONNX Runtime minor version (1.x) this build supports (`ort`'s `api-31`).
pub const MIN_MINOR_VERSION: u32 = ort::MINOR_VERSION;

/// Where inference runs. GPU providers need the matching cargo feature.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ExecutionProvider {
    #[default]
    Cpu,
    Cuda,
    Tensorrt,
}

/// How to load ONNX Runtime and run sessions.
#[derive(Debug, Clone, PartialEq, Default, serde::Deserialize, serde::Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct RuntimeConfig {
    /// The ONNX Runtime shared library; `None` reads `ORT_DYLIB_PATH`.
    pub library: Option<PathBuf>,
    /// Threads within an operator; 0 = ONNX Runtime's default (one per core).
    pub intra_threads: usize,
    /// Threads across operators; 0 = ONNX Runtime's default.
    pub inter_threads: usize,
    pub provider: ExecutionProvider,
    /// GPU index for CUDA / TensorRT.
    pub device_id: i32,
}

/// Why ONNX Runtime could not be loaded or configured.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RuntimeError {
    #[error("no ONNX Runtime library given: set the detector's runtime.library in the config or ORT_DYLIB_PATH (scripts/fetch-ort.sh prints one)")]
    NoLibrary,
    #[error("ONNX Runtime library {path} does not exist or is not a file")]
    LibraryMissing { path: PathBuf },
    #[error("ONNX Runtime library {path} cannot be loaded: {reason}")]
    NotLoadable { path: PathBuf, reason: String },
    #[error("{path} is not an ONNX Runtime library (no OrtGetApiBase)")]
    NotOnnxRuntime { path: PathBuf },
    #[error("ONNX Runtime library {path} is version {version}; 1.{MIN_MINOR_VERSION} or newer is required")]
    TooOld { path: PathBuf, version: String },
    #[error("ONNX Runtime is already loaded from {loaded} in this process; cannot also load {requested}")]
    AlreadyLoaded { loaded: PathBuf, requested: PathBuf },
    #[error(
        "execution provider {provider:?} needs hdf3d built with the cargo feature `{feature}`"
    )]
    ProviderNotBuilt {
        provider: ExecutionProvider,
        feature: &'static str,
    },
    #[error("ONNX Runtime: {0}")]
    Ort(String),
}

struct Loaded {
    path: PathBuf,
    env: Environment,
}

static LOADED: Mutex<Option<Loaded>> = Mutex::new(None);

/// The library path to use: the configured one, else `ORT_DYLIB_PATH`.
pub fn resolve_library(configured: Option<&Path>) -> Result<PathBuf, RuntimeError> {
    match configured {
        Some(p) => Ok(p.to_path_buf()),
        None => match std::env::var_os("ORT_DYLIB_PATH") {
            Some(p) if !p.is_empty() => Ok(PathBuf::from(p)),
            _ => Err(RuntimeError::NoLibrary),
        },
    }
}

/// Loads ONNX Runtime from `library` (or `ORT_DYLIB_PATH`) once per process and returns the
/// process's environment. Later calls with the same library return the same environment.
pub fn environment(library: Option<&Path>) -> Result<Environment, RuntimeError> {
    let requested = resolve_library(library)?;
    if !requested.is_file() {
        return Err(RuntimeError::LibraryMissing { path: requested });
    }
    let path = requested
        .canonicalize()
        .map_err(|_| RuntimeError::LibraryMissing {
            path: requested.clone(),
        })?;
    // A poisoned lock only means another thread panicked while loading; the state is still valid.
    let mut loaded = LOADED.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(l) = loaded.as_ref() {
        if l.path == path {
            return Ok(l.env.clone());
        }
        return Err(RuntimeError::AlreadyLoaded {
            loaded: l.path.clone(),
            requested: path,
        });
    }
    let load = std::panic::catch_unwind(|| ort::init_from(&path));
    let builder = match load {
        Ok(Ok(builder)) => builder,
        Ok(Err(e)) => return Err(load_error(&path, e)),
        Err(_) => {
            return Err(RuntimeError::NotLoadable {
                path,
                reason: "ONNX Runtime panicked while loading".into(),
            })
        }
    };
    let env = builder
        .with_name("hdf3d")
        .build()
        .map_err(|e| RuntimeError::Ort(e.to_string()))?;
    // ONNX Runtime's own INFO messages are per-allocation chatter: keep its warnings and errors.
    env.set_log_level(ort::logging::LogLevel::Warning);
    tracing::info!(library = %path.display(), "loaded ONNX Runtime");
    *loaded = Some(Loaded {
        path,
        env: env.clone(),
    });
    Ok(env)
}

fn load_error(path: &Path, e: ort::LoadDynamicError) -> RuntimeError {
    match e {
        ort::LoadDynamicError::Dlopen { error, .. } => RuntimeError::NotLoadable {
            path: path.to_path_buf(),
            reason: error.to_string(),
        },
        ort::LoadDynamicError::MissingApi { .. } => RuntimeError::NotOnnxRuntime {
            path: path.to_path_buf(),
        },
        ort::LoadDynamicError::InvalidVersionString => RuntimeError::TooOld {
            path: path.to_path_buf(),
            version: "unreadable".into(),
        },
        ort::LoadDynamicError::BadVersion { version_str, .. } => RuntimeError::TooOld {
            path: path.to_path_buf(),
            version: version_str,
        },
    }
}

/// The execution providers to register for `config` (empty for CPU).
pub fn execution_providers(
    config: &RuntimeConfig,
) -> Result<Vec<ort::ep::ExecutionProviderDispatch>, RuntimeError> {
    match config.provider {
        ExecutionProvider::Cpu => Ok(Vec::new()),
        #[cfg(feature = "cuda")]
        ExecutionProvider::Cuda => Ok(vec![ort::ep::CUDA::default()
            .with_device_id(config.device_id)
            .build()
            .error_on_failure()]),
        #[cfg(not(feature = "cuda"))]
        ExecutionProvider::Cuda => Err(RuntimeError::ProviderNotBuilt {
            provider: ExecutionProvider::Cuda,
            feature: "cuda",
        }),
        #[cfg(feature = "tensorrt")]
        ExecutionProvider::Tensorrt => Ok(vec![ort::ep::TensorRT::default()
            .with_device_id(config.device_id)
            .build()
            .error_on_failure()]),
        #[cfg(not(feature = "tensorrt"))]
        ExecutionProvider::Tensorrt => Err(RuntimeError::ProviderNotBuilt {
            provider: ExecutionProvider::Tensorrt,
            feature: "tensorrt",
        }),
    }
}

/// Opens a session on `model` with the config's threads and execution providers.
pub fn open_session(
    config: &RuntimeConfig,
    model: &Path,
) -> Result<ort::session::Session, crate::detector::DetectorError> {
    use crate::detector::DetectorError;
    let env = environment(config.library.as_deref())?;
    let providers = execution_providers(config)?;
    let ort_err = |e: ort::Error| DetectorError::Runtime(e.to_string());
    let mut builder = ort::session::Session::builder(&env).map_err(ort_err)?;
    if config.intra_threads > 0 {
        builder = builder
            .with_intra_threads(config.intra_threads)
            .map_err(|e| DetectorError::Runtime(e.to_string()))?;
    }
    if config.inter_threads > 0 {
        builder = builder
            .with_inter_threads(config.inter_threads)
            .map_err(|e| DetectorError::Runtime(e.to_string()))?;
    }
    if !providers.is_empty() {
        builder = builder
            .with_execution_providers(providers)
            .map_err(|e| DetectorError::Runtime(e.to_string()))?;
    }
    builder
        .commit_from_file(model)
        .map_err(|e| DetectorError::Model {
            path: model.display().to_string(),
            reason: e.to_string(),
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn configured_library_wins_and_missing_files_are_typed_errors() {
        let p = Path::new("/nonexistent/libonnxruntime.so");
        assert_eq!(resolve_library(Some(p)).unwrap(), p);
        assert_eq!(
            environment(Some(p)).unwrap_err(),
            RuntimeError::LibraryMissing {
                path: p.to_path_buf()
            }
        );
        // A directory is not a library either.
        assert!(matches!(
            environment(Some(Path::new("/"))),
            Err(RuntimeError::LibraryMissing { .. })
        ));
    }

    #[test]
    fn gpu_providers_need_their_feature() {
        let cfg = RuntimeConfig {
            provider: ExecutionProvider::Cuda,
            ..Default::default()
        };
        #[cfg(not(feature = "cuda"))]
        assert!(matches!(
            execution_providers(&cfg),
            Err(RuntimeError::ProviderNotBuilt {
                feature: "cuda",
                ..
            })
        ));
        #[cfg(feature = "cuda")]
        assert_eq!(execution_providers(&cfg).unwrap().len(), 1);
        assert!(execution_providers(&RuntimeConfig::default())
            .unwrap()
            .is_empty());
    }
}
