//! Shared helpers of lhvp's end-to-end tests (the tests are in `tests/tests/`).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering};

#[path = "../support/scratch.rs"]
mod scratch;
pub use scratch::Scratch;

/// The repository root.
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."))
}

/// A fresh empty folder under the system temp dir, unique per call,
/// removed when dropped (kept when the test fails).
pub fn scratch_dir(tag: &str) -> Scratch {
    static N: AtomicU32 = AtomicU32::new(0);
    let n = N.fetch_add(1, Ordering::Relaxed);
    Scratch::created(&format!("lhvp-test-{}-{tag}-{n}", std::process::id()))
}

/// Write `files` (name, contents) into a fresh folder and return it.
pub fn write_files(tag: &str, files: &[(&str, &str)]) -> Scratch {
    let dir = scratch_dir(tag);
    for (name, text) in files {
        let p = dir.join(name);
        if let Some(parent) = p.parent() {
            let _ = std::fs::create_dir_all(parent);
        }
        if let Err(e) = std::fs::write(&p, text) {
            panic!("cannot write {}: {e}", p.display());
        }
    }
    dir
}
