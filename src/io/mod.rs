//! File output shared by every case and study: atomic writes, VTU/PVD series for ParaView and
//! particle snapshots as PNG.
//!
//! Every writer goes through [`write_atomic`] (or writes to [`tmp_path`] and renames), so a
//! reader, or a run that fails half-way, never leaves a half-written file behind. Failures are
//! returned as [`IoFailure`] (the path and the operating system's error), which the fluid's
//! drivers turn into `FluidError::Io`: a disk failure is not a configuration error.

pub mod png;
pub mod vtk;

use std::io;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Writes `bytes` to `path` atomically: first to `path` + `.tmp`, then renamed over `path`, so
/// that a reader never sees a half-written file. The parent folder must exist.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let tmp = tmp_path(path, "");
    std::fs::write(&tmp, bytes)?;
    std::fs::rename(&tmp, path).inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
    })
}

/// The temporary name used for an atomic write of `path`: `name.tmp` followed by `ext`
/// (an extension some writers need to pick the format, e.g. `".png"`).
pub fn tmp_path(path: &Path, ext: &str) -> PathBuf {
    let mut name = path
        .file_name()
        .map(|n| n.to_os_string())
        .unwrap_or_default();
    name.push(".tmp");
    name.push(ext);
    path.with_file_name(name)
}

/// The temporary name of `path` that keeps its extension last (`a.png` → `a.png.tmp.png`), for
/// writers that choose the format from the extension.
pub fn tmp_keeping_extension(path: &Path) -> PathBuf {
    let ext = path
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    tmp_path(path, &ext)
}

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
#[error("cannot write {}: {source}; check the disk and that the output folder is writable", path.display())]
pub struct IoFailure {
    /// The file or folder.
    pub path: PathBuf,
    /// The operating system's error.
    pub source: IoSource,
}

impl IoFailure {
    /// The failure of `path` with `e`.
    pub fn new(path: &Path, e: io::Error) -> Self {
        IoFailure {
            path: path.to_path_buf(),
            source: e.into(),
        }
    }
    /// A failure that has only a message (a plotting back end's error).
    pub fn other(path: &Path, message: impl std::fmt::Display) -> Self {
        Self::new(path, io::Error::other(message.to_string()))
    }
}

/// Creates `dir` and its parents.
pub fn create_dir(dir: &Path) -> Result<(), IoFailure> {
    std::fs::create_dir_all(dir).map_err(|e| IoFailure::new(dir, e))
}

/// [`write_atomic`] with the path in the error.
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<(), IoFailure> {
    write_atomic(path, bytes).map_err(|e| IoFailure::new(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_write_replaces() {
        let dir = std::env::temp_dir().join(format!("mlsph-atomic-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("a.txt");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "two");
        assert!(!tmp_path(&p, "").exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn failure_names_the_path_and_kind() {
        let p = Path::new("/nonexistent-mlsph-dir/x.json");
        let e = write_file(p, b"x").unwrap_err();
        assert_eq!(e.source.kind(), io::ErrorKind::NotFound);
        assert!(
            e.to_string().contains("/nonexistent-mlsph-dir/x.json"),
            "{e}"
        );
    }
}
