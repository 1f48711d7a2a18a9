//! File output shared by every case and study: atomic writes, run folders as transactions
//! ([`run_folder`]: staging, lock, manifest), interruption ([`interrupt`]), VTU/PVD series for
//! ParaView and particle snapshots as PNG.
//!
//! Every writer goes through [`write_atomic`] (or writes to [`tmp_path`] and renames), so a
//! reader, or a run that fails half-way, never leaves a half-written file behind. Failures are
//! returned as [`IoFailure`] (the path and the operating system's error; defined in the fluid's
//! error module so that `FluidError::Io` can hold it without an import up the layers): a disk
//! failure is not a configuration error.

pub mod interrupt;
pub mod png;
pub mod run_folder;
pub mod vtk;

pub use run_folder::{Manifest, RunFolder};

use std::io;
use std::path::{Path, PathBuf};

/// Writes `bytes` to `path` atomically: first to `path` + `.tmp`, then renamed over `path`, so
/// that a reader never sees a half-written file. The parent folder must exist.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let tmp = tmp_path(path, "");
    std::fs::write(&tmp, bytes).inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
    })?;
    std::fs::rename(&tmp, path).inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
    })
}

/// The temporary name used for an atomic write of `path`: `name.tmp-<pid>-<k>` followed by
/// `ext` (an extension some writers need to pick the format, e.g. `".png"`). The process id and
/// a per-process counter make it unique, so that two runs (or two threads) writing the same
/// file never share a temporary.
pub fn tmp_path(path: &Path, ext: &str) -> PathBuf {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let k = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let mut name = path
        .file_name()
        .map(|n| n.to_os_string())
        .unwrap_or_default();
    name.push(format!(".tmp-{}-{k}", std::process::id()));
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

/// Finishes a write through the temporary `tmp`: when `written` is an error, or when a PNG does
/// not decode whole (a full disk can leave a truncated image without the encoder noticing),
/// removes `tmp` and returns the error; else renames `tmp` over `path`.
pub fn finish_tmp(tmp: &Path, path: &Path, written: Result<(), String>) -> Result<(), String> {
    let checked = written.and_then(|()| {
        if tmp
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("png"))
        {
            png_decodes(tmp)
        } else {
            Ok(())
        }
    });
    let done = checked.and_then(|()| std::fs::rename(tmp, path).map_err(|e| e.to_string()));
    if done.is_err() {
        let _ = std::fs::remove_file(tmp);
    }
    done
}

/// Decodes the whole PNG at `path`: `Err` with the decoder's message when it is truncated or
/// corrupt.
pub fn png_decodes(path: &Path) -> Result<(), String> {
    let file = std::fs::File::open(path).map_err(|e| e.to_string())?;
    let decoder = ::png::Decoder::new(std::io::BufReader::new(file));
    let mut reader = decoder
        .read_info()
        .map_err(|e| format!("not a readable PNG: {e}"))?;
    let mut buf = vec![0; reader.output_buffer_size()];
    reader
        .next_frame(&mut buf)
        .map_err(|e| format!("a truncated or corrupt PNG: {e}"))?;
    Ok(())
}

pub use crate::fluid::error::{IoFailure, IoSource};

/// The commit the binary was built from (`git rev-parse --short HEAD` at build time, with
/// `+dirty` when the sources — `src`, `Cargo.toml`, `Cargo.lock`, `build.rs` — differed from it;
/// recorded by the crate's `build.rs`), or `unknown` (built outside a git checkout): recorded in
/// every run's manifest and summary, and in the report. Taken at build time, not from the
/// checkout at run time, so that editing the sources while a run goes on does not change what
/// the run says it is.
pub fn commit() -> String {
    match env!("MLSPH_BUILD_COMMIT") {
        "" => "unknown".into(),
        c => c.into(),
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

    /// The build-time commit is a short hash, `+dirty` at most, or `unknown`; in a checkout
    /// whose sources are as committed it is the checkout's HEAD (it is recorded at build time,
    /// so a test binary built from this checkout names its commit).
    #[test]
    fn commit_is_the_build_commit() {
        let c = commit();
        let hash = c.strip_suffix("+dirty").unwrap_or(&c);
        assert!(
            c == "unknown" || (hash.len() >= 7 && hash.chars().all(|ch| ch.is_ascii_hexdigit())),
            "{c:?}"
        );
        let head = std::process::Command::new("git")
            .args(["rev-parse", "--short", "HEAD"])
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string());
        if let Some(head) = head.filter(|_| c != "unknown") {
            assert_eq!(hash, head, "built from {c}, checkout at {head}");
        }
    }

    #[test]
    fn atomic_write_replaces() {
        let dir = std::env::temp_dir().join(format!("mlsph-atomic-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("a.txt");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "two");
        let left: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
        assert_eq!(left.len(), 1, "only a.txt is left: {left:?}");
        assert_ne!(
            tmp_path(&p, ""),
            tmp_path(&p, ""),
            "temporary names are unique"
        );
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
