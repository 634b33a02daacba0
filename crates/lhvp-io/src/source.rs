//! Where a file comes from: the disk, or the copies built into the binary.

use std::path::{Path, PathBuf};

use crate::embedded;
use crate::error::{LoadError, LoadErrorKind};

/// The most a text file (a scene, robot, planner or run file, a URDF) may
/// hold.
pub const MAX_TEXT_BYTES: u64 = 16 << 20;

/// The most a mesh file may hold (an OBJ of about 8 M triangles).
pub const MAX_MESH_BYTES: u64 = 512 << 20;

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

    /// Read the whole file as UTF-8 text (at most [`MAX_TEXT_BYTES`]).
    pub fn read_text(&self) -> Result<String, LoadError> {
        match self {
            Self::File(_) => String::from_utf8(self.read_limited(MAX_TEXT_BYTES)?).map_err(|_| {
                LoadError::new(self.display(), LoadErrorKind::Io("not UTF-8 text".into()))
            }),
            Self::Embedded(p) => embedded::get(p).map(str::to_string).ok_or_else(|| {
                LoadError::new(
                    self.display(),
                    LoadErrorKind::Io("no such built-in file".into()),
                )
            }),
        }
    }

    /// Read the whole file as bytes (a mesh: at most [`MAX_MESH_BYTES`]).
    pub fn read_bytes(&self) -> Result<Vec<u8>, LoadError> {
        match self {
            Self::File(_) => self.read_limited(MAX_MESH_BYTES),
            Self::Embedded(_) => self.read_text().map(String::into_bytes),
        }
    }

    /// Read a regular file on disk of at most `limit` bytes: a longer one
    /// is refused before it is read, and so is a device or a pipe (a path
    /// to `/dev/zero` would never end); one that grows while read stops at
    /// the limit.
    fn read_limited(&self, limit: u64) -> Result<Vec<u8>, LoadError> {
        use std::io::Read;
        let err = |why: String| LoadError::new(self.display(), LoadErrorKind::Io(why));
        let Self::File(p) = self else {
            return Err(err("not a file on disk".into()));
        };
        let f = std::fs::File::open(p).map_err(|e| err(e.to_string()))?;
        let md = f.metadata().map_err(|e| err(e.to_string()))?;
        if !md.is_file() {
            return Err(err(
                "not a regular file (a device, a pipe or a folder)".into()
            ));
        }
        if md.len() > limit {
            return Err(err(format!(
                "{} MiB, larger than the {} MiB lhvp reads of such a file",
                md.len() >> 20,
                limit >> 20
            )));
        }
        let mut out = Vec::new();
        f.take(limit + 1)
            .read_to_end(&mut out)
            .map_err(|e| err(e.to_string()))?;
        if out.len() as u64 > limit {
            return Err(err(format!(
                "larger than the {} MiB lhvp reads of such a file",
                limit >> 20
            )));
        }
        Ok(out)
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
