//! Errors the fluid layer shares with the layers above it: an output file that could not be
//! written ([`IoFailure`], held by `FluidError::Io` and returned by `crate::io`).

use std::io;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// An operating-system error, shareable and comparable (by kind and message) so that it can sit
/// inside the crate's `Clone + PartialEq` error enums.
#[derive(Clone, Debug)]
pub struct IoSource(pub Arc<io::Error>);

impl IoSource {
    /// The error's kind.
    pub fn kind(&self) -> io::ErrorKind {
        self.0.kind()
    }
}

impl PartialEq for IoSource {
    fn eq(&self, other: &Self) -> bool {
        self.0.kind() == other.0.kind() && self.0.to_string() == other.0.to_string()
    }
}

impl std::fmt::Display for IoSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.fmt(f)
    }
}

impl std::error::Error for IoSource {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        Some(&*self.0)
    }
}

impl From<io::Error> for IoSource {
    fn from(e: io::Error) -> Self {
        IoSource(Arc::new(e))
    }
}

/// A file that could not be written (or a folder that could not be created).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("cannot write {}: {source}; {}", path.display(), hint.as_deref().unwrap_or("check the disk and that the output folder is writable"))]
pub struct IoFailure {
    /// The file or folder.
    pub path: PathBuf,
    /// The operating system's error.
    pub source: IoSource,
    /// What to do about it, when it is not the usual "check the disk and that the output folder
    /// is writable" (another run holding the folder, a folder that is not a run's).
    pub hint: Option<String>,
}

impl IoFailure {
    /// The failure of `path` with `e`.
    pub fn new(path: &Path, e: io::Error) -> Self {
        IoFailure {
            path: path.to_path_buf(),
            source: e.into(),
            hint: None,
        }
    }
    /// The failure of `path` with `e`, and what to do about it.
    pub fn with_hint(path: &Path, e: io::Error, hint: impl Into<String>) -> Self {
        IoFailure {
            hint: Some(hint.into()),
            ..Self::new(path, e)
        }
    }
    /// A failure that has only a message (a plotting back end's error).
    pub fn other(path: &Path, message: impl std::fmt::Display) -> Self {
        Self::new(path, io::Error::other(message.to_string()))
    }
}
