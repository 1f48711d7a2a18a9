//! Records the commit the crate is built from, for the runs' manifests and summaries and the
//! report (`mlsph::io::commit`): `git rev-parse --short HEAD`, with `+dirty` when the sources
//! that make the binaries (`src`, `Cargo.toml`, `Cargo.lock`, `build.rs`) differ from it, or
//! empty outside a git checkout. Runs again when those sources or the checked-out commit
//! change, so a binary says which code it was built from, not what the checkout holds later.

use std::path::Path;
use std::process::Command;

fn main() {
    const SOURCES: [&str; 4] = ["src", "Cargo.toml", "Cargo.lock", "build.rs"];
    for p in SOURCES {
        println!("cargo:rerun-if-changed={p}");
    }
    // The checked-out commit: HEAD (a branch switch) and the branch refs (a commit). Only
    // paths that exist: cargo reruns the script every time for a missing one.
    for p in [".git/HEAD", ".git/refs/heads", ".git/packed-refs"] {
        if Path::new(p).exists() {
            println!("cargo:rerun-if-changed={p}");
        }
    }
    let git = |args: &[&str]| {
        Command::new("git")
            .args(args)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    let commit = match git(&["rev-parse", "--short", "HEAD"]) {
        Some(c) if !c.is_empty() => {
            let mut status = vec!["status", "--porcelain", "--untracked-files=no", "--"];
            status.extend(SOURCES);
            let dirty = git(&status).is_some_and(|s| !s.is_empty());
            if dirty { format!("{c}+dirty") } else { c }
        }
        _ => String::new(),
    };
    println!("cargo:rustc-env=MLSPH_BUILD_COMMIT={commit}");
}
