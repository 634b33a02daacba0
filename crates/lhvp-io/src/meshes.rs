//! The collision meshes a robot's URDF names: resolved (`package://`,
//! `file://`, or a path relative to the URDF) and read (STL, OBJ, DAE),
//! for the arm's convex hulls.
//!
//! `package://NAME/REST` is looked up in the robot config's `[packages]`
//! (`NAME = "dir"`, relative to the config), then in each directory of
//! `ROS_PACKAGE_PATH` (`DIR/NAME/REST`, or `DIR/REST` when `DIR` is named
//! `NAME`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::error::{LoadError, LoadErrorKind};
use crate::source::Source;

/// Where to look for `package://` names.
pub struct Packages {
    /// From the robot config: name → directory.
    pub table: BTreeMap<String, PathBuf>,
    /// `ROS_PACKAGE_PATH`'s directories, in order.
    pub ros_path: Vec<PathBuf>,
}

impl Packages {
    /// The config's table (its paths relative to `config_dir`) and
    /// `ROS_PACKAGE_PATH` when it is set.
    pub fn new(table: &BTreeMap<String, String>, config_dir: Option<&Path>) -> Self {
        let base = config_dir.unwrap_or(Path::new("."));
        Packages {
            table: table
                .iter()
                .map(|(k, v)| (k.clone(), base.join(v)))
                .collect(),
            ros_path: std::env::var_os("ROS_PACKAGE_PATH")
                .map(|v| std::env::split_paths(&v).collect())
                .unwrap_or_default(),
        }
    }

    /// The file a URDF mesh name stands for, or why there is none.
    pub fn resolve(&self, name: &str, urdf_dir: Option<&Path>) -> Result<PathBuf, String> {
        if let Some(rest) = name.strip_prefix("package://") {
            let (pkg, rel) = rest.split_once('/').unwrap_or((rest, ""));
            if let Some(dir) = self.table.get(pkg) {
                return Ok(dir.join(rel));
            }
            for d in &self.ros_path {
                if d.join(pkg).is_dir() {
                    return Ok(d.join(pkg).join(rel));
                }
                if d.file_name().is_some_and(|n| n == pkg) {
                    return Ok(d.join(rel));
                }
            }
            let known: Vec<&str> = self.table.keys().map(String::as_str).collect();
            return Err(format!(
                "package `{pkg}` is in neither the robot config's [packages] ({}) nor ROS_PACKAGE_PATH ({})",
                if known.is_empty() {
                    "none".to_string()
                } else {
                    known.join(", ")
                },
                if self.ros_path.is_empty() {
                    "not set".to_string()
                } else {
                    std::env::join_paths(&self.ros_path)
                        .map(|p| p.to_string_lossy().into_owned())
                        .unwrap_or_default()
                }
            ));
        }
        if let Some(rest) = name.strip_prefix("file://") {
            let p = Path::new(rest);
            return Ok(if p.is_absolute() {
                p.to_path_buf()
            } else {
                urdf_dir.unwrap_or(Path::new(".")).join(p)
            });
        }
        if name.contains("://") {
            return Err("only package:// and file:// are resolved".into());
        }
        let p = Path::new(name);
        Ok(if p.is_absolute() {
            p.to_path_buf()
        } else {
            urdf_dir.unwrap_or(Path::new(".")).join(p)
        })
    }
}

/// The vertices of a mesh file (STL, OBJ or DAE), in its own units.
pub fn read_vertices(file: &Path) -> Result<Vec<[f64; 3]>, String> {
    let src = Source::File(file.to_path_buf());
    let bytes = src.read_bytes().map_err(|e| e.kind.to_string())?;
    let ext = file
        .extension()
        .map(|e| e.to_string_lossy().to_lowercase())
        .unwrap_or_default();
    let loader = mesh_loader::Loader::default();
    let scene = match ext.as_str() {
        "stl" => loader.load_stl_from_slice(&bytes, file),
        "obj" => loader.load_obj_from_slice(&bytes, file),
        "dae" => loader.load_collada_from_slice(&bytes, file),
        other => {
            return Err(format!("a `.{other}` mesh: lhvp reads STL, OBJ and DAE"));
        }
    }
    .map_err(|e| format!("not a readable {} mesh: {e}", ext.to_uppercase()))?;
    let v: Vec<[f64; 3]> = scene
        .meshes
        .iter()
        .flat_map(|m| m.vertices.iter())
        .map(|p| [f64::from(p[0]), f64::from(p[1]), f64::from(p[2])])
        .collect();
    if v.is_empty() {
        return Err("no vertices".into());
    }
    Ok(v)
}

/// Every collision mesh of the links `links` (the arm's moving links that
/// no capsule replaces), read: by the name the URDF gives it. An error
/// names the link and the file.
pub fn collision_meshes(
    urdf: &urdf_rs::Robot,
    links: &[&str],
    urdf_src: &Source,
    packages: &Packages,
) -> Result<lhvp_kin::MeshVertices, LoadError> {
    let urdf_dir = match urdf_src {
        Source::File(p) => p.parent().map(Path::to_path_buf),
        Source::Embedded(_) => None,
    };
    let mut out: lhvp_kin::MeshVertices = Vec::new();
    for l in urdf
        .links
        .iter()
        .filter(|l| links.contains(&l.name.as_str()))
    {
        for c in &l.collision {
            let urdf_rs::Geometry::Mesh { filename, .. } = &c.geometry else {
                continue;
            };
            if out.iter().any(|(f, _)| f == filename) {
                continue;
            }
            let err = |why: String| {
                LoadError::new(
                    urdf_src.display(),
                    LoadErrorKind::NotFound(format!(
                        "link `{}`: collision mesh `{filename}`: {why}",
                        l.name
                    )),
                )
            };
            let path = packages
                .resolve(filename, urdf_dir.as_deref())
                .map_err(err)?;
            let v =
                read_vertices(&path).map_err(|why| err(format!("{}: {why}", path.display())))?;
            out.push((filename.clone(), v));
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn packages(table: &[(&str, &str)], ros: &[&Path]) -> Packages {
        Packages {
            table: table
                .iter()
                .map(|(k, v)| (k.to_string(), PathBuf::from(v)))
                .collect(),
            ros_path: ros.iter().map(|p| p.to_path_buf()).collect(),
        }
    }

    #[test]
    fn package_names_resolve_through_the_table_then_ros_package_path() {
        let tmp = std::env::temp_dir().join(format!("lhvp-pkgs-{}", std::process::id()));
        let (a, b) = (tmp.join("ws_a"), tmp.join("ws_b"));
        std::fs::create_dir_all(a.join("ur_description")).unwrap_or_else(|e| panic!("{e}"));
        std::fs::create_dir_all(b.join("panda")).unwrap_or_else(|e| panic!("{e}"));
        let urdf_dir = Path::new("/robots/x/urdf");
        // The table first, whatever ROS_PACKAGE_PATH holds.
        let p = packages(&[("ur_description", "/mine/ur")], &[&a]);
        assert_eq!(
            p.resolve("package://ur_description/meshes/a.stl", Some(urdf_dir)),
            Ok(PathBuf::from("/mine/ur/meshes/a.stl"))
        );
        // A directory holding the package, in path order; a directory that
        // is the package.
        let p = packages(&[], &[&b, &a]);
        assert_eq!(
            p.resolve("package://ur_description/m.dae", None),
            Ok(a.join("ur_description/m.dae"))
        );
        let p = packages(&[], &[&b.join("panda")]);
        assert_eq!(
            p.resolve("package://panda/m.stl", None),
            Ok(b.join("panda/m.stl"))
        );
        // Neither: the error says where it looked.
        let e = packages(&[("other", "/o")], &[&a])
            .resolve("package://panda/m.stl", None)
            .err()
            .unwrap_or_default();
        assert!(
            e.contains("package `panda`") && e.contains("other") && e.contains("ws_a"),
            "{e}"
        );
        // file:// and plain paths: absolute, or relative to the URDF.
        let p = packages(&[], &[]);
        assert_eq!(
            p.resolve("file:///abs/m.stl", Some(urdf_dir)),
            Ok(PathBuf::from("/abs/m.stl"))
        );
        assert_eq!(
            p.resolve("../meshes/m.stl", Some(urdf_dir)),
            Ok(urdf_dir.join("../meshes/m.stl"))
        );
        assert!(p.resolve("http://example.com/m.stl", None).is_err());
        let _ = std::fs::remove_dir_all(&tmp);
    }

    #[test]
    fn a_collision_mesh_is_read_by_its_extension_and_named_when_it_is_not() {
        let tmp = std::env::temp_dir().join(format!("lhvp-meshes-{}", std::process::id()));
        std::fs::create_dir_all(&tmp).unwrap_or_else(|e| panic!("{e}"));
        let obj = tmp.join("tri.OBJ");
        std::fs::write(
            &obj,
            "v 0 0 0\nv 1 0 0\nv 0 2 0\nv 0 0 3\nf 1 2 3\nf 1 2 4\n",
        )
        .unwrap_or_else(|e| panic!("{e}"));
        let v = read_vertices(&obj).unwrap_or_else(|e| panic!("{e}"));
        // Three corners per face (the reader does not weld them).
        assert_eq!(v.len(), 6, "{v:?}");
        assert!(
            v.contains(&[0.0, 2.0, 0.0]) && v.contains(&[0.0, 0.0, 3.0]),
            "{v:?}"
        );
        let ply = tmp.join("m.ply");
        std::fs::write(&ply, "ply").unwrap_or_else(|e| panic!("{e}"));
        assert!(read_vertices(&ply).is_err_and(|e| e.contains("STL, OBJ and DAE")));
        let stl = tmp.join("m.stl");
        std::fs::write(&stl, [1u8; 90]).unwrap_or_else(|e| panic!("{e}"));
        assert!(read_vertices(&stl).is_err_and(|e| e.contains("STL")));
        assert!(read_vertices(&tmp.join("none.stl")).is_err());

        // The meshes of the links asked for, once each by the URDF's name;
        // an error names the link and the file.
        let urdf = |file: &str| {
            urdf_rs::read_from_string(&format!(
                r#"<robot name="r"><link name="a"><collision><geometry><mesh filename="{file}"/></geometry></collision><collision><geometry><mesh filename="{file}"/></geometry></collision></link><link name="b"><collision><geometry><mesh filename="missing.stl"/></geometry></collision></link></robot>"#
            ))
            .unwrap_or_else(|e| panic!("{e}"))
        };
        let src = Source::File(tmp.join("robot.urdf"));
        let none = packages(&[], &[]);
        let got = collision_meshes(&urdf("tri.OBJ"), &["a"], &src, &none)
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(got.len(), 1);
        assert_eq!(got[0].0, "tri.OBJ");
        assert_eq!(got[0].1.len(), 6);
        let e = collision_meshes(&urdf("tri.OBJ"), &["a", "b"], &src, &none)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(e.contains("link `b`") && e.contains("missing.stl"), "{e}");
        let _ = std::fs::remove_dir_all(&tmp);
    }
}
