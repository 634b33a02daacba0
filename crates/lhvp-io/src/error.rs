//! Load errors: always the file, then what is wrong in it.

use lhvp_kin::ModelError;
use lhvp_world::{CameraError, MeshError, SceneError};

/// A file could not be turned into a value.
#[derive(Debug, thiserror::Error)]
#[error("{file}: {kind}")]
pub struct LoadError {
    /// The file (a path, or `<built-in …>` for an embedded copy).
    pub file: String,
    /// What went wrong.
    pub kind: LoadErrorKind,
}

/// What went wrong in a file.
#[derive(Debug, thiserror::Error)]
pub enum LoadErrorKind {
    /// It could not be read.
    #[error("cannot read: {0}")]
    Io(String),
    /// Its TOML is malformed, or a key is unknown or mistyped.
    #[error("{0}")]
    Toml(String),
    /// The URDF or the robot config is inconsistent.
    #[error("{0}")]
    Model(#[from] ModelError),
    /// The scene is invalid.
    #[error("{0}")]
    Scene(#[from] SceneError),
    /// A mesh is invalid.
    #[error("{0}")]
    Mesh(#[from] MeshError),
    /// Camera parameters are invalid.
    #[error("{0}")]
    Camera(#[from] CameraError),
    /// A value is out of range.
    #[error("`{key}`: {message}")]
    Invalid {
        /// The key.
        key: String,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// A name that refers to nothing.
    #[error("{0}")]
    NotFound(String),
}

impl LoadError {
    /// An error in `file`.
    pub fn new(file: impl Into<String>, kind: impl Into<LoadErrorKind>) -> Self {
        Self {
            file: file.into(),
            kind: kind.into(),
        }
    }
}

/// Strict TOML parsing into a raw struct, the error naming the file.
pub(crate) fn parse_toml<T: serde::de::DeserializeOwned>(
    file: &str,
    text: &str,
) -> Result<T, LoadError> {
    toml::from_str(text).map_err(|e| {
        LoadError::new(
            file,
            LoadErrorKind::Toml(e.to_string().trim_end().to_string()),
        )
    })
}
