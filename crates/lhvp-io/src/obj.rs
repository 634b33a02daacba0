//! `scene.obj`: the exact meshes of every asset in `map`, one named object
//! per asset, so a run can be viewed and its coverage recomputed by other
//! tools.

use std::io::Write;
use std::path::Path;

use lhvp_world::Scene;

use crate::error::{LoadError, LoadErrorKind};

/// Write the scene as Wavefront OBJ: an `o <asset>` per asset (with its
/// role in a comment), its vertices in metres and its triangles.
pub fn write_scene_obj(out: &Path, scene: &Scene) -> Result<(), LoadError> {
    let err = |e: std::io::Error| {
        LoadError::new(out.display().to_string(), LoadErrorKind::Io(e.to_string()))
    };
    let mut f = std::io::BufWriter::new(std::fs::File::create(out).map_err(err)?);
    writeln!(f, "# lhvp scene `{}`: meshes in map, metres", scene.name).map_err(err)?;
    let mut base = 1usize;
    for a in &scene.assets {
        writeln!(f, "o {}", a.name).map_err(err)?;
        writeln!(f, "# role {:?}", a.role).map_err(err)?;
        for p in &a.parts {
            for v in &p.vertices {
                writeln!(f, "v {} {} {}", v.x, v.y, v.z).map_err(err)?;
            }
            for t in &p.triangles {
                writeln!(
                    f,
                    "f {} {} {}",
                    base + t[0] as usize,
                    base + t[1] as usize,
                    base + t[2] as usize
                )
                .map_err(err)?;
            }
            base += p.vertices.len();
        }
    }
    f.flush().map_err(err)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_obj_reads_back_with_every_asset_and_triangle() {
        let loaded = crate::load_scene("triangle").unwrap_or_else(|e| panic!("{e}"));
        let dir = std::env::temp_dir().join(format!("lhvp-obj-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{e}"));
        let file = dir.join("scene.obj");
        write_scene_obj(&file, &loaded.scene).unwrap_or_else(|e| panic!("{e}"));
        let bytes = std::fs::read(&file).unwrap_or_else(|e| panic!("{e}"));
        let parts = lhvp_world::mesh::parse_obj(&bytes).unwrap_or_else(|e| panic!("{e}"));
        let tris: usize = parts.iter().map(|p| p.triangles.len()).sum();
        assert_eq!(tris, loaded.scene.triangle_soup().1.len());
        let text = String::from_utf8_lossy(&bytes);
        for a in &loaded.scene.assets {
            assert!(text.contains(&format!("o {}\n", a.name)), "{}", a.name);
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
