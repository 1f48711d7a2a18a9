//! Output folders as transactions: a run writes into a private staging folder beside its
//! target and renames it into place only when it is done, so that a reader of the target sees
//! either the previous complete run or the new complete run, never a mix.
//!
//! - [`RunFolder::begin`] takes a lock beside the target (`.<name>.lock`, holding the process
//!   id), refuses when another live process holds it, removes what dead runs left behind
//!   (their staging folders and locks), refuses to replace a folder that is not a run's (one
//!   that lacks the run's marker file, e.g. `summary.json`), and creates the staging folder
//!   `.<name>.staging-<pid>-<k>`.
//! - [`RunFolder::publish`] writes `manifest.json` (the run id, the commit, every file with its
//!   size: [`Manifest`]) and swaps the staging folder into place: on Linux in one atomic
//!   `renameat2(RENAME_EXCHANGE)`, elsewhere by two renames (the old folder is restored if the
//!   second fails). The old folder is then removed.
//! - Dropping a [`RunFolder`] that was not published (an error, a panic) removes its staging
//!   folder and its lock: the target is left as it was.
//! - A process killed outright (SIGKILL, power loss) leaves its staging folder and lock; the
//!   next run into the same target removes them, because their process is gone.
//!
//! [`abandon_all`] removes the staging folders and locks of every open [`RunFolder`] of this
//! process; the interrupt handler ([`super::interrupt`]) calls it before it exits.

use super::{IoFailure, write_file};
use serde::{Deserialize, Serialize};
use std::io;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

/// The manifest's file name, written last into every published folder.
pub const MANIFEST: &str = "manifest.json";

/// Staging folders and locks of this process's open run folders.
static OPEN: Mutex<Vec<(PathBuf, PathBuf)>> = Mutex::new(Vec::new());

/// Set by [`abandon_all`]: no new run folder may begin.
static ABANDONED: AtomicBool = AtomicBool::new(false);

/// An output folder being written: files go into [`path`](Self::path) (the staging folder),
/// and [`publish`](Self::publish) puts them in place.
#[derive(Debug)]
pub struct RunFolder {
    target: PathBuf,
    staging: PathBuf,
    lock: PathBuf,
    run_id: String,
    commit: String,
    published: bool,
}

/// One file of a [`Manifest`].
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ManifestFile {
    /// Path relative to the folder, with `/` separators.
    pub path: String,
    /// Size in bytes.
    pub bytes: u64,
}

/// `manifest.json`: what one run wrote into its folder.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Manifest {
    /// The run's id (`<pid>-<unix ns>`), also in the run's `summary.json`.
    pub run_id: String,
    /// The commit the running binary was built from ([`super::commit`]).
    pub commit: String,
    /// Every file but the manifest, sorted by path.
    pub files: Vec<ManifestFile>,
}

impl Manifest {
    /// Reads `dir/manifest.json`.
    pub fn read(dir: &Path) -> Result<Manifest, String> {
        let p = dir.join(MANIFEST);
        let text = std::fs::read_to_string(&p).map_err(|e| format!("{}: {e}", p.display()))?;
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", p.display()))
    }

    /// Checks `dir` against the manifest: every file listed is there with its size, no file is
    /// there that the manifest does not list (a stale file of another run), and every PNG
    /// decodes. Returns every problem found, one sentence each.
    pub fn check(&self, dir: &Path) -> Vec<String> {
        let mut problems = vec![];
        let listed: std::collections::BTreeMap<&str, u64> = self
            .files
            .iter()
            .map(|f| (f.path.as_str(), f.bytes))
            .collect();
        let present = match list_files(dir) {
            Ok(v) => v,
            Err(e) => return vec![format!("cannot list {}: {e}", dir.display())],
        };
        for (path, bytes) in &present {
            match listed.get(path.as_str()) {
                None if path == MANIFEST => {}
                None => problems.push(format!(
                    "{path} is not in the manifest of run {} (a file left by another run)",
                    self.run_id
                )),
                Some(&b) if b != *bytes => problems.push(format!(
                    "{path} has {bytes} bytes but run {} wrote {b}",
                    self.run_id
                )),
                Some(_) => {
                    if path.to_ascii_lowercase().ends_with(".png")
                        && let Err(e) = super::png_decodes(&dir.join(path))
                    {
                        problems.push(format!("{path} is {e}"));
                    }
                }
            }
        }
        for f in &self.files {
            if !present.iter().any(|(p, _)| p == &f.path) {
                problems.push(format!(
                    "{} is listed in the manifest of run {} but missing",
                    f.path, self.run_id
                ));
            }
        }
        problems
    }
}

/// Every file under `dir` (recursively) as `(relative path with '/', size)`, sorted.
fn list_files(dir: &Path) -> io::Result<Vec<(String, u64)>> {
    let mut out = vec![];
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d)? {
            let e = e?;
            let t = e.file_type()?;
            if t.is_dir() {
                stack.push(e.path());
            } else {
                let rel = e.path();
                let rel = rel.strip_prefix(dir).unwrap_or(&rel);
                let name: Vec<String> = rel
                    .components()
                    .map(|c| c.as_os_str().to_string_lossy().into_owned())
                    .collect();
                out.push((name.join("/"), e.metadata()?.len()));
            }
        }
    }
    out.sort();
    Ok(out)
}

/// True when process `pid` is alive (Linux: `/proc/<pid>` exists). Where there is no `/proc`,
/// every process counts as alive, so that a lock is never broken on a guess.
fn alive(pid: u32) -> bool {
    let proc = Path::new("/proc");
    !proc.is_dir() || proc.join(pid.to_string()).exists()
}

/// The process id a lock or leftover name carries (`…-<pid>-<k>` or the lock's first line).
fn pid_in(name: &str, prefix: &str) -> Option<u32> {
    name.strip_prefix(prefix)?.split('-').next()?.parse().ok()
}

fn unix_nanos() -> u128 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos())
}

impl RunFolder {
    /// Opens a run folder for `target`: takes its lock, cleans what dead runs left, checks that
    /// an existing `target` is a run folder (it holds `marker`, or nothing), and creates the
    /// staging folder. Fails, naming what to do, when another live process writes `target`,
    /// when `target` is something else, or when the parent folder is not writable.
    pub fn begin(target: &Path, marker: &str) -> Result<RunFolder, IoFailure> {
        let name = match target.file_name() {
            Some(n) => n.to_string_lossy().into_owned(),
            None => {
                return Err(IoFailure::with_hint(
                    target,
                    io::Error::new(io::ErrorKind::InvalidInput, "not a folder name"),
                    "give the output a folder name (not `/`, `.` or `..`)",
                ));
            }
        };
        let parent = match target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        std::fs::create_dir_all(&parent).map_err(|e| IoFailure::new(&parent, e))?;
        let me = std::process::id();
        let lock = parent.join(format!(".{name}.lock"));
        // The register is held from the lock's creation to the staging folder's registration,
        // so that a signal handler's `abandon_all` (another thread) waits for both to be
        // registered, or runs first and makes this call fail: no lock or staging folder is
        // left behind by an interruption during `begin`.
        let mut open = OPEN.lock().unwrap_or_else(|p| p.into_inner());
        if ABANDONED.load(Ordering::SeqCst) {
            return Err(IoFailure::new(
                target,
                io::Error::new(io::ErrorKind::Interrupted, "the run was interrupted"),
            ));
        }
        take_lock(&lock, target, me)?;
        // From here on, a failure must give the lock back.
        let release = |e: IoFailure| {
            let _ = std::fs::remove_file(&lock);
            e
        };
        clean_leftovers(&parent, &name, target).map_err(release)?;
        if target.exists() {
            let ours = target.is_dir()
                && (target.join(marker).exists()
                    || std::fs::read_dir(target).is_ok_and(|mut d| d.next().is_none()));
            if !ours {
                return Err(release(IoFailure::with_hint(
                    target,
                    io::Error::new(
                        io::ErrorKind::AlreadyExists,
                        format!("it exists and is not a run's output folder (it has no {marker})"),
                    ),
                    "choose another output folder, or move that one away",
                )));
            }
        }
        let staging = parent.join(format!(".{name}.staging-{me}-{}", unix_nanos()));
        std::fs::create_dir(&staging).map_err(|e| release(IoFailure::new(&staging, e)))?;
        open.push((staging.clone(), lock.clone()));
        drop(open);
        Ok(RunFolder {
            target: target.to_path_buf(),
            staging,
            lock,
            run_id: format!("{me}-{}", unix_nanos()),
            commit: super::commit(),
            published: false,
        })
    }

    /// The folder to write into (the private staging folder).
    pub fn path(&self) -> &Path {
        &self.staging
    }

    /// The folder the run is published to.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// The run's id (`<pid>-<unix ns>`), written into the manifest.
    pub fn run_id(&self) -> &str {
        &self.run_id
    }

    /// The commit the running binary was built from ([`super::commit`]), written into the
    /// manifest.
    pub fn commit(&self) -> &str {
        &self.commit
    }

    /// Writes the manifest and puts the staging folder in place of the target (the previous
    /// folder, if any, is removed). Returns the target.
    pub fn publish(mut self) -> Result<PathBuf, IoFailure> {
        let files = list_files(&self.staging)
            .map_err(|e| IoFailure::new(&self.staging, e))?
            .into_iter()
            .filter(|(p, _)| p != MANIFEST)
            .map(|(path, bytes)| ManifestFile { path, bytes })
            .collect();
        let manifest = Manifest {
            run_id: self.run_id.clone(),
            commit: self.commit.clone(),
            files,
        };
        let text = serde_json::to_string_pretty(&manifest).map_err(|e| {
            IoFailure::other(&self.staging.join(MANIFEST), format!("manifest: {e}"))
        })?;
        write_file(&self.staging.join(MANIFEST), text.as_bytes())?;
        // Hold the registry while swapping, so that the interrupt handler does not remove a
        // folder half-way through its rename.
        let guard = OPEN.lock();
        swap_into_place(&self.staging, &self.target)?;
        self.published = true;
        if let Ok(mut open) = guard {
            open.retain(|(s, _)| s != &self.staging);
        }
        Ok(self.target.clone())
    }
}

impl Drop for RunFolder {
    fn drop(&mut self) {
        if let Ok(mut open) = OPEN.lock() {
            open.retain(|(s, _)| s != &self.staging);
        }
        if !self.published {
            let _ = std::fs::remove_dir_all(&self.staging);
        }
        // Only our own lock (a test, or a user, may have replaced it).
        let ours = std::fs::read_to_string(&self.lock)
            .is_ok_and(|t| t.trim() == std::process::id().to_string());
        if ours {
            let _ = std::fs::remove_file(&self.lock);
        }
    }
}

/// Removes the staging folders and locks of every open [`RunFolder`] of this process (for an
/// exit that will not run their destructors).
/// After it, [`RunFolder::begin`] fails: a folder begun while the process exits would be left.
pub fn abandon_all() {
    let mut open = OPEN.lock().unwrap_or_else(|p| p.into_inner());
    ABANDONED.store(true, Ordering::SeqCst);
    for (staging, lock) in std::mem::take(&mut *open) {
        let _ = std::fs::remove_dir_all(&staging);
        let _ = std::fs::remove_file(&lock);
    }
}

fn take_lock(lock: &Path, target: &Path, me: u32) -> Result<(), IoFailure> {
    use std::io::Write as _;
    for _ in 0..5 {
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(lock)
        {
            Ok(mut f) => {
                return writeln!(f, "{me}").map_err(|e| IoFailure::new(lock, e));
            }
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => {
                let text = std::fs::read_to_string(lock).unwrap_or_default();
                match text.trim().parse::<u32>() {
                    Ok(pid) if pid != me && alive(pid) => {
                        return Err(IoFailure::with_hint(
                            target,
                            io::Error::new(
                                io::ErrorKind::ResourceBusy,
                                format!("another run (process {pid}) is writing this folder"),
                            ),
                            format!(
                                "wait for it to finish, or choose another output folder (if no \
                                 such run is alive, remove {})",
                                lock.display()
                            ),
                        ));
                    }
                    // A lock being written (empty for an instant): try again.
                    Err(_) if text.is_empty() => {
                        std::thread::sleep(std::time::Duration::from_millis(20));
                    }
                    // A dead process's lock (or an unreadable one): break it.
                    _ => {
                        let _ = std::fs::remove_file(lock);
                    }
                }
            }
            Err(e) => return Err(IoFailure::new(lock, e)),
        }
    }
    Err(IoFailure::with_hint(
        target,
        io::Error::new(io::ErrorKind::ResourceBusy, "its lock keeps changing hands"),
        "another run is starting in the same folder: choose another output folder",
    ))
}

/// Removes the staging folders of dead runs into `target`, and restores or removes their
/// `.old` folders (a run killed between its two renames left the previous folder there).
fn clean_leftovers(parent: &Path, name: &str, target: &Path) -> Result<(), IoFailure> {
    let staging = format!(".{name}.staging-");
    let old = format!(".{name}.old-");
    let entries = std::fs::read_dir(parent).map_err(|e| IoFailure::new(parent, e))?;
    for e in entries.flatten() {
        let file = e.file_name().to_string_lossy().into_owned();
        let path = e.path();
        if let Some(pid) = pid_in(&file, &staging)
            && !alive(pid)
        {
            let _ = std::fs::remove_dir_all(&path);
        } else if let Some(pid) = pid_in(&file, &old)
            && !alive(pid)
        {
            if target.exists() {
                let _ = std::fs::remove_dir_all(&path);
            } else {
                std::fs::rename(&path, target).map_err(|e| IoFailure::new(target, e))?;
            }
        }
    }
    Ok(())
}

/// Puts `staging` at `target`; the previous `target` is removed.
fn swap_into_place(staging: &Path, target: &Path) -> Result<(), IoFailure> {
    if !target.exists() {
        return std::fs::rename(staging, target).map_err(|e| IoFailure::new(target, e));
    }
    if exchange(staging, target) {
        // `staging` now holds the previous run.
        let _ = std::fs::remove_dir_all(staging);
        return Ok(());
    }
    let name = target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let old = target.with_file_name(format!(
        ".{name}.old-{}-{}",
        std::process::id(),
        unix_nanos()
    ));
    std::fs::rename(target, &old).map_err(|e| IoFailure::new(target, e))?;
    if let Err(e) = std::fs::rename(staging, target) {
        let _ = std::fs::rename(&old, target);
        return Err(IoFailure::new(target, e));
    }
    let _ = std::fs::remove_dir_all(&old);
    Ok(())
}

/// Swaps `a` and `b` atomically (Linux `renameat2(RENAME_EXCHANGE)`); false where that is not
/// available (another system, a file system without it).
#[cfg(target_os = "linux")]
fn exchange(a: &Path, b: &Path) -> bool {
    use std::ffi::CString;
    use std::os::unix::ffi::OsStrExt;
    let (Ok(ca), Ok(cb)) = (
        CString::new(a.as_os_str().as_bytes()),
        CString::new(b.as_os_str().as_bytes()),
    ) else {
        return false;
    };
    // SAFETY: both paths are NUL-terminated C strings that live across the call; the call
    // reads them and touches nothing else of this process.
    let rc = unsafe {
        libc::renameat2(
            libc::AT_FDCWD,
            ca.as_ptr(),
            libc::AT_FDCWD,
            cb.as_ptr(),
            libc::RENAME_EXCHANGE,
        )
    };
    rc == 0
}

#[cfg(not(target_os = "linux"))]
fn exchange(_a: &Path, _b: &Path) -> bool {
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("mlsph-rf-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn publish_replaces_whole_and_leaves_nothing_behind() {
        let d = scratch("publish");
        let t = d.join("run");
        let f = RunFolder::begin(&t, "summary.json").unwrap();
        write_file(&f.path().join("summary.json"), b"one").unwrap();
        write_file(&f.path().join("stale.csv"), b"x").unwrap();
        f.publish().unwrap();
        let f = RunFolder::begin(&t, "summary.json").unwrap();
        // Until published, the target is the first run's.
        assert!(t.join("stale.csv").exists());
        write_file(&f.path().join("summary.json"), b"two").unwrap();
        let id = f.run_id().to_string();
        f.publish().unwrap();
        assert_eq!(
            std::fs::read_to_string(t.join("summary.json")).unwrap(),
            "two"
        );
        assert!(
            !t.join("stale.csv").exists(),
            "the first run's files are gone"
        );
        assert_eq!(
            names(&d),
            vec!["run"],
            "no lock, staging or old folder left"
        );
        let m = Manifest::read(&t).unwrap();
        assert_eq!(m.run_id, id);
        assert_eq!(m.files.len(), 1);
        assert!(m.check(&t).is_empty(), "{:?}", m.check(&t));
        // A stale file and a truncated file are both caught.
        std::fs::write(t.join("extra.txt"), b"?").unwrap();
        std::fs::write(t.join("summary.json"), b"tw").unwrap();
        let problems = m.check(&t);
        assert_eq!(problems.len(), 2, "{problems:?}");
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_dropped_folder_leaves_the_target_untouched() {
        let d = scratch("drop");
        let t = d.join("run");
        let f = RunFolder::begin(&t, "summary.json").unwrap();
        write_file(&f.path().join("summary.json"), b"kept").unwrap();
        f.publish().unwrap();
        {
            let f = RunFolder::begin(&t, "summary.json").unwrap();
            write_file(&f.path().join("summary.json"), b"lost").unwrap();
        }
        assert_eq!(
            std::fs::read_to_string(t.join("summary.json")).unwrap(),
            "kept"
        );
        assert_eq!(names(&d), vec!["run"]);
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_live_lock_refuses_and_a_dead_one_is_broken() {
        let d = scratch("lock");
        let t = d.join("run");
        let f = RunFolder::begin(&t, "summary.json").unwrap();
        // A second folder in the same process is a different run: the lock holds its own pid,
        // so pretend it is another live process (pid 1 is always alive).
        std::fs::write(d.join(".run.lock"), "1\n").unwrap();
        let e = RunFolder::begin(&t, "summary.json").unwrap_err();
        assert!(e.to_string().contains("process 1"), "{e}");
        drop(f);
        assert!(
            d.join(".run.lock").exists(),
            "another process's lock is left alone"
        );
        // A lock and a staging folder of a dead process are cleaned up.
        let dead = u32::MAX - 7;
        std::fs::write(d.join(".run.lock"), format!("{dead}\n")).unwrap();
        std::fs::create_dir(d.join(format!(".run.staging-{dead}-5"))).unwrap();
        let f = RunFolder::begin(&t, "summary.json").unwrap();
        f.publish().unwrap();
        assert_eq!(names(&d), vec!["run"]);
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_folder_that_is_not_a_run_is_not_replaced() {
        let d = scratch("foreign");
        std::fs::write(d.join("thesis.tex"), b"precious").unwrap();
        let e = RunFolder::begin(&d, "summary.json").unwrap_err();
        assert!(e.to_string().contains("not a run's output folder"), "{e}");
        assert!(d.join("thesis.tex").exists());
        let parent = d.parent().unwrap();
        let name = d.file_name().unwrap().to_string_lossy().into_owned();
        assert!(!parent.join(format!(".{name}.lock")).exists());
        std::fs::remove_dir_all(&d).unwrap();
    }
}
