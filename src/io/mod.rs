//! File output shared by every case and study: atomic writes, VTU/PVD series for ParaView and
//! particle snapshots as PNG.
//!
//! Every writer goes through [`write_atomic`] (or writes to [`tmp_path`] and renames), so a
//! reader, or a run that fails half-way, never leaves a half-written file behind. Failures are
//! returned as [`IoFailure`] (the path and the operating system's error; defined in the fluid's
//! error module so that `FluidError::Io` can hold it without an import up the layers): a disk
//! failure is not a configuration error.

pub mod png;
pub mod vtk;

use std::io;
use std::path::{Path, PathBuf};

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

pub use crate::fluid::error::{IoFailure, IoSource};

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
