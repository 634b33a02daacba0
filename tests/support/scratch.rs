//! A test's scratch folder under the system temp dir: created empty,
//! removed when the test is done with it, and kept when the test fails, so
//! that what the run wrote can be looked at (its path is printed).
//!
//! Written here rather than taken from `tempfile`: the folder's name says
//! which test and process made it, and a failing test keeps it.

#![allow(dead_code)]

use std::ops::Deref;
use std::path::{Path, PathBuf};

/// A scratch folder, removed on drop unless the thread is panicking; it
/// derefs to the folder, or to a path in it ([`Scratch::file`]).
#[derive(Debug)]
pub struct Scratch {
    dir: PathBuf,
    path: PathBuf,
}

impl Scratch {
    /// `<temp>/<name>`, emptied (any earlier run's left-overs removed) and
    /// not yet created: a command under test may create it itself.
    pub fn at(name: &str) -> Self {
        let dir = std::env::temp_dir().join(name);
        let _ = std::fs::remove_dir_all(&dir);
        let _ = std::fs::remove_file(&dir);
        Self {
            path: dir.clone(),
            dir,
        }
    }

    /// The same, created.
    pub fn created(name: &str) -> Self {
        let s = Self::at(name);
        if let Err(e) = std::fs::create_dir_all(&s.dir) {
            panic!("cannot create {}: {e}", s.dir.display());
        }
        s
    }

    /// The same folder, deref'd as its entry `name` (a file a test wrote
    /// there): the folder still goes when this drops.
    pub fn file(mut self, name: &str) -> Self {
        self.path = self.dir.join(name);
        self
    }
}

impl Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.path
    }
}

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        &self.path
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if std::thread::panicking() {
            eprintln!("kept for a look: {}", self.dir.display());
        } else {
            let _ = std::fs::remove_dir_all(&self.dir);
            let _ = std::fs::remove_file(&self.dir);
        }
    }
}
