//! Where a file comes from: the disk, or the copies built into the binary.

use std::path::{Path, PathBuf};

use crate::embedded;
use crate::error::{LoadError, LoadErrorKind};

/// A file to read.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Source {
    /// A file on disk.
    File(PathBuf),
    /// A built-in copy, by its repository path.
    Embedded(&'static str),
}

impl Source {
    /// The name errors and reports use.
    pub fn display(&self) -> String {
        match self {
            Self::File(p) => p.display().to_string(),
            Self::Embedded(p) => format!("<built-in {p}>"),
        }
    }

    /// Read the whole file as UTF-8 text.
    pub fn read_text(&self) -> Result<String, LoadError> {
        match self {
            Self::File(p) => std::fs::read_to_string(p)
                .map_err(|e| LoadError::new(self.display(), LoadErrorKind::Io(e.to_string()))),
            Self::Embedded(p) => embedded::get(p).map(str::to_string).ok_or_else(|| {
                LoadError::new(
                    self.display(),
                    LoadErrorKind::Io("no such built-in file".into()),
                )
            }),
        }
    }

    /// Read the whole file as bytes.
    pub fn read_bytes(&self) -> Result<Vec<u8>, LoadError> {
        match self {
            Self::File(p) => std::fs::read(p)
                .map_err(|e| LoadError::new(self.display(), LoadErrorKind::Io(e.to_string()))),
            Self::Embedded(_) => self.read_text().map(String::into_bytes),
        }
    }

    /// The file `rel` names, relative to this one's folder.
    pub fn sibling(&self, rel: &str) -> Self {
        match self {
            Self::File(p) => {
                let r = Path::new(rel);
                if r.is_absolute() {
                    Self::File(r.to_path_buf())
                } else {
                    Self::File(p.parent().unwrap_or(Path::new(".")).join(r))
                }
            }
            Self::Embedded(p) => {
                let dir = p.rsplit_once('/').map(|(d, _)| d).unwrap_or("");
                let joined = if dir.is_empty() {
                    rel.to_string()
                } else {
                    format!("{dir}/{rel}")
                };
                match embedded::FILES.iter().find(|(q, _)| *q == joined) {
                    Some((q, _)) => Self::Embedded(q),
                    // Not built in: look for it on disk, relative to the working directory.
                    None => Self::File(PathBuf::from(joined)),
                }
            }
        }
    }
}
