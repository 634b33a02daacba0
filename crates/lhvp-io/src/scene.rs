//! Loading a scene file and the meshes it names.

use std::path::Path;

use lhvp_world::{AssetSource, Scene, SceneSpec};

use crate::embedded;
use crate::error::{LoadError, LoadErrorKind};
use crate::source::Source;

/// A scene, loaded and built.
#[derive(Clone, Debug)]
pub struct LoadedScene {
    /// The validated file.
    pub spec: SceneSpec,
    /// The geometry.
    pub scene: Scene,
    /// Where it came from.
    pub file: String,
}

/// Resolve a scene argument: an existing file path, or the name of a
/// built-in scene (`triangle`, `linear`).
pub fn scene_source(arg: &str) -> Result<Source, LoadError> {
    let p = Path::new(arg);
    if p.is_file() {
        return Ok(Source::File(p.to_path_buf()));
    }
    let rel = format!("config/scenes/{arg}.toml");
    if let Some((q, _)) = embedded::FILES.iter().find(|(q, _)| *q == rel) {
        return Ok(Source::Embedded(q));
    }
    Err(LoadError::new(
        arg,
        LoadErrorKind::NotFound(format!(
            "no such file, and not a built-in scene (built-in: {})",
            embedded::SCENES.join(", ")
        )),
    ))
}

/// Load and build a scene from a path or built-in name.
pub fn load_scene(arg: &str) -> Result<LoadedScene, LoadError> {
    load_scene_from(&scene_source(arg)?)
}

/// Load and build a scene from a source.
pub fn load_scene_from(src: &Source) -> Result<LoadedScene, LoadError> {
    let file = src.display();
    let spec =
        SceneSpec::from_toml_str(&src.read_text()?).map_err(|e| LoadError::new(file.clone(), e))?;
    let mut meshes = Vec::new();
    for a in &spec.assets {
        if let AssetSource::Mesh { file: rel } = &a.source {
            if meshes.iter().any(|(f, _)| f == rel) {
                continue;
            }
            let msrc = src.sibling(rel);
            let bytes = msrc.read_bytes()?;
            let parts = if rel.to_ascii_lowercase().ends_with(".stl") {
                lhvp_world::mesh::parse_stl(&bytes)
            } else {
                lhvp_world::mesh::parse_obj(&bytes)
            }
            .map_err(|e| LoadError::new(msrc.display(), e))?;
            meshes.push((rel.clone(), parts));
        }
    }
    let scene = Scene::build(&spec, &meshes).map_err(|e| LoadError::new(file.clone(), e))?;
    Ok(LoadedScene { spec, scene, file })
}
