//! Scene files: assets with a pose and a scale, each a target or an
//! obstacle, the voxel grid that covers them, and the base paths.
//!
//! Two phases, as for every config of lhvp: [`SceneSpec::from_toml_str`]
//! parses strictly (unknown keys are errors) and validates into plain values;
//! [`Scene::build`] generates the geometry in `map`.

use serde::Deserialize;

use crate::assets::ProceduralKind;
use crate::grid::GridSpec;
use crate::math::{Aabb, Pose, Quat, Vec3};
use crate::mesh::Part;
use crate::path::BasePath;

/// What an asset is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// Equipment to inspect: its surface counts for coverage.
    Target,
    /// Only in the way.
    Obstacle,
}

/// Where an asset's geometry comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum AssetSource {
    /// Generated in code.
    Procedural(ProceduralKind),
    /// An OBJ or STL file, the path as written in the scene file.
    Mesh {
        /// Path relative to the scene file.
        file: String,
    },
}

/// A validated asset entry.
#[derive(Clone, Debug, PartialEq)]
pub struct AssetSpec {
    /// Unique name.
    pub name: String,
    /// Target or obstacle.
    pub role: Role,
    /// Geometry source.
    pub source: AssetSource,
    /// Position of the asset frame in `map`, metres.
    pub position_m: Vec3,
    /// Heading about z, radians.
    pub yaw_rad: f32,
    /// Scale per axis, applied in the asset frame before the pose.
    pub scale: Vec3,
}

/// A validated scene file.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneSpec {
    /// Scene name.
    pub name: String,
    /// Free text.
    pub description: String,
    /// Assets in file order.
    pub assets: Vec<AssetSpec>,
    /// Base paths in file order.
    pub paths: Vec<BasePath>,
    /// Explicit grid, if the file gives one.
    pub grid: Option<GridFile>,
}

/// The `[grid]` table, validated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridFile {
    /// Edge of one voxel, metres.
    pub voxel_size_m: f32,
    /// Minimum x, y, metres.
    pub min_m: [f32; 2],
    /// Maximum x, y, metres.
    pub max_m: [f32; 2],
    /// Height covered above the floor, metres.
    pub height_m: f32,
}

/// Errors in a scene file.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SceneError {
    /// The TOML is malformed or has an unknown or mistyped key.
    #[error("{message}")]
    Toml {
        /// The parser's message (it names the key and the line).
        message: String,
    },
    /// A value is out of its allowed range.
    #[error("`{key}`: {message}")]
    Invalid {
        /// The key, e.g. `asset[2].scale`.
        key: String,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// A mesh asset's file was not supplied to [`Scene::build`].
    #[error("`{key}`: mesh file `{file}` was not loaded")]
    MissingMesh {
        /// The key.
        key: String,
        /// The file.
        file: String,
    },
}

/// The largest an asset may be across, m: more is a mesh in other units.
pub const MAX_ASSET_M: f32 = 500.0;

/// The most voxels a scene's grid may span (a flat voxel index is a
/// `u32`). The grid is sparse: it holds 4 bytes per 8³ voxels of its extent,
/// and memory otherwise grows with the occupied bricks, not the extent; a
/// 200 x 200 m site 3 m high at 5 cm spans 976 M.
pub const MAX_GRID_VOXELS: usize = 4_000_000_000;

fn invalid(key: impl Into<String>, message: impl Into<String>) -> SceneError {
    SceneError::Invalid {
        key: key.into(),
        message: message.into(),
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScene {
    name: String,
    #[serde(default)]
    description: String,
    grid: Option<RawGrid>,
    #[serde(default)]
    asset: Vec<RawAsset>,
    #[serde(default)]
    path: Vec<RawPath>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGrid {
    voxel_size_m: f64,
    min_m: [f64; 2],
    max_m: [f64; 2],
    height_m: f64,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum RawScale {
    Uniform(f64),
    PerAxis([f64; 3]),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawAsset {
    name: String,
    kind: String,
    role: String,
    position_m: Vec<f64>,
    #[serde(default)]
    yaw_deg: f64,
    scale: Option<RawScale>,
    file: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPath {
    name: String,
    points_m: Vec<[f64; 2]>,
    #[serde(default)]
    closed: bool,
}

fn finite(key: &str, v: f64) -> Result<f64, SceneError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(invalid(key, format!("{v} is not a finite number")))
    }
}

/// The `[grid]` table, validated.
fn grid_of(g: RawGrid) -> Result<GridFile, SceneError> {
    let v = finite("grid.voxel_size_m", g.voxel_size_m)?;
    if !(0.005..=1.0).contains(&v) {
        return Err(invalid(
            "grid.voxel_size_m",
            format!("{v} is out of range; allowed 0.005 ..= 1.0 m"),
        ));
    }
    for k in 0..2 {
        finite("grid.min_m", g.min_m[k])?;
        finite("grid.max_m", g.max_m[k])?;
        if g.max_m[k] <= g.min_m[k] {
            return Err(invalid(
                "grid.max_m",
                "must be greater than grid.min_m on both axes",
            ));
        }
    }
    let h = finite("grid.height_m", g.height_m)?;
    if !(h > 0.0 && h <= 50.0) {
        return Err(invalid(
            "grid.height_m",
            format!("{h} is out of range; allowed (0, 50] m"),
        ));
    }
    Ok(GridFile {
        voxel_size_m: v as f32,
        min_m: [g.min_m[0] as f32, g.min_m[1] as f32],
        max_m: [g.max_m[0] as f32, g.max_m[1] as f32],
        height_m: h as f32,
    })
}

/// The `i`-th `[[asset]]`, validated; its name must differ from the
/// `earlier` assets'.
fn asset_of(i: usize, a: RawAsset, earlier: &[AssetSpec]) -> Result<AssetSpec, SceneError> {
    let key = |f: &str| format!("asset[{i}].{f}");
    if a.name.trim().is_empty() {
        return Err(invalid(key("name"), "must not be empty"));
    }
    if earlier.iter().any(|b| b.name == a.name) {
        return Err(invalid(
            key("name"),
            format!(
                "`{}` is used by another asset; names must be unique",
                a.name
            ),
        ));
    }
    let role = match a.role.as_str() {
        "target" => Role::Target,
        "obstacle" => Role::Obstacle,
        other => {
            return Err(invalid(
                key("role"),
                format!("`{other}` is not a role; allowed: target, obstacle"),
            ));
        }
    };
    let source = if a.kind == "mesh" {
        let Some(file) = a.file else {
            return Err(invalid(
                key("file"),
                "kind = \"mesh\" needs `file` (an .obj or .stl path relative to the scene file)",
            ));
        };
        let lower = file.to_ascii_lowercase();
        if !(lower.ends_with(".obj") || lower.ends_with(".stl")) {
            return Err(invalid(
                key("file"),
                format!("`{file}`: allowed mesh formats are .obj and .stl"),
            ));
        }
        AssetSource::Mesh { file }
    } else {
        let Some(kind) = ProceduralKind::from_name(&a.kind) else {
            let allowed: Vec<&str> = ProceduralKind::ALL.iter().map(|(n, _)| *n).collect();
            return Err(invalid(
                key("kind"),
                format!(
                    "`{}` is not an asset kind; allowed: mesh, {}",
                    a.kind,
                    allowed.join(", ")
                ),
            ));
        };
        if a.file.is_some() {
            return Err(invalid(key("file"), "only kind = \"mesh\" takes a file"));
        }
        AssetSource::Procedural(kind)
    };
    let p = &a.position_m;
    if !(p.len() == 2 || p.len() == 3) {
        return Err(invalid(
            key("position_m"),
            format!("has {} values; give [x, y] or [x, y, z] in metres", p.len()),
        ));
    }
    for v in p {
        finite(&key("position_m"), *v)?;
    }
    let position_m = Vec3::new(
        p[0] as f32,
        p[1] as f32,
        p.get(2).copied().unwrap_or(0.0) as f32,
    );
    let yaw = finite(&key("yaw_deg"), a.yaw_deg)?;
    let scale = match a.scale {
        None => Vec3::ONE,
        Some(RawScale::Uniform(s)) => Vec3::splat(s as f32),
        Some(RawScale::PerAxis(s)) => Vec3::new(s[0] as f32, s[1] as f32, s[2] as f32),
    };
    if !(scale.is_finite()
        && scale.cmpgt(Vec3::splat(1e-3)).all()
        && scale.cmplt(Vec3::splat(1e3)).all())
    {
        return Err(invalid(
            key("scale"),
            "each scale factor must be within 0.001 .. 1000 (a number, or [sx, sy, sz])",
        ));
    }
    Ok(AssetSpec {
        name: a.name,
        role,
        source,
        position_m,
        yaw_rad: yaw.to_radians() as f32,
        scale,
    })
}

/// The `i`-th `[[path]]`, validated (a closed path ends at its first
/// point); its name must differ from the `earlier` paths'.
fn path_of(i: usize, p: RawPath, earlier: &[BasePath]) -> Result<BasePath, SceneError> {
    let key = |f: &str| format!("path[{i}].{f}");
    if earlier.iter().any(|q| q.name == p.name) {
        return Err(invalid(
            key("name"),
            format!("`{}` is used by another path; names must be unique", p.name),
        ));
    }
    let mut pts = p.points_m;
    if pts.len() < 2 {
        return Err(invalid(key("points_m"), "needs at least two points [x, y]"));
    }
    for (j, q) in pts.iter().enumerate() {
        finite(&format!("path[{i}].points_m[{j}]"), q[0])?;
        finite(&format!("path[{i}].points_m[{j}]"), q[1])?;
        if j > 0 {
            let prev = pts[j - 1];
            if (q[0] - prev[0]).hypot(q[1] - prev[1]) < 1e-6 {
                return Err(invalid(
                    format!("path[{i}].points_m[{j}]"),
                    "repeats the point before it; consecutive points must differ",
                ));
            }
        }
    }
    if p.closed {
        let first = pts[0];
        pts.push(first);
    }
    Ok(BasePath {
        name: p.name,
        points_m: pts,
    })
}

impl SceneSpec {
    /// Parse and validate a scene file's text.
    pub fn from_toml_str(text: &str) -> Result<Self, SceneError> {
        let raw: RawScene = toml::from_str(text).map_err(|e| SceneError::Toml {
            message: e.to_string().trim_end().to_string(),
        })?;
        if raw.name.trim().is_empty() {
            return Err(invalid("name", "must not be empty"));
        }
        let grid = raw.grid.map(grid_of).transpose()?;
        let mut assets: Vec<AssetSpec> = Vec::new();
        for (i, a) in raw.asset.into_iter().enumerate() {
            let a = asset_of(i, a, &assets)?;
            assets.push(a);
        }
        let mut paths: Vec<BasePath> = Vec::new();
        for (i, p) in raw.path.into_iter().enumerate() {
            let p = path_of(i, p, &paths)?;
            paths.push(p);
        }
        Ok(Self {
            name: raw.name,
            description: raw.description,
            assets,
            paths,
            grid,
        })
    }

    /// The path of this name.
    pub fn path(&self, name: &str) -> Option<&BasePath> {
        self.paths.iter().find(|p| p.name == name)
    }
}

/// An asset, with its geometry in `map`.
#[derive(Clone, Debug, PartialEq)]
pub struct Asset {
    /// Unique name.
    pub name: String,
    /// Target or obstacle.
    pub role: Role,
    /// Where the geometry came from.
    pub source: AssetSource,
    /// Index among the targets (0, 1, …) when a target.
    pub target_id: Option<u16>,
    /// Pose of the asset frame in `map`.
    pub pose: Pose,
    /// Closed parts in `map`.
    pub parts: Vec<Part>,
}

impl Asset {
    /// Bounding box of all parts.
    pub fn aabb(&self) -> Aabb {
        self.parts
            .iter()
            .fold(Aabb::EMPTY, |b, p| b.union(&p.aabb()))
    }

    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.parts.iter().map(|p| p.triangles.len()).sum()
    }

    /// Parts whose surface is not closed (voxelized as a shell only).
    pub fn open_parts(&self) -> usize {
        self.parts.iter().filter(|p| !p.is_closed()).count()
    }
}

/// A built scene: geometry in `map`, the grid that covers it, the paths.
#[derive(Clone, Debug)]
pub struct Scene {
    /// Scene name.
    pub name: String,
    /// Free text.
    pub description: String,
    /// Assets in file order.
    pub assets: Vec<Asset>,
    /// Base paths.
    pub paths: Vec<BasePath>,
    /// The voxel grid layout.
    pub grid: GridSpec,
}

impl Scene {
    /// Generate the geometry. `meshes` gives the parts of every mesh file the
    /// spec names, as `(file as written, parts in the file's frame)`.
    pub fn build(spec: &SceneSpec, meshes: &[(String, Vec<Part>)]) -> Result<Self, SceneError> {
        let mut assets = Vec::with_capacity(spec.assets.len());
        let mut next_target = 0u16;
        for (i, a) in spec.assets.iter().enumerate() {
            let local = match &a.source {
                AssetSource::Procedural(k) => k.parts(),
                AssetSource::Mesh { file } => meshes
                    .iter()
                    .find(|(f, _)| f == file)
                    .map(|(_, p)| p.clone())
                    .ok_or_else(|| SceneError::MissingMesh {
                        key: format!("asset[{i}].file"),
                        file: file.clone(),
                    })?,
            };
            let pose = Pose::from_parts(a.position_m, Quat::from_rotation_z(a.yaw_rad));
            let parts = local
                .iter()
                .map(|p| p.transformed(a.scale, &pose))
                .collect();
            let target_id = match a.role {
                Role::Target => {
                    next_target += 1;
                    Some(next_target - 1)
                }
                Role::Obstacle => None,
            };
            assets.push(Asset {
                name: a.name.clone(),
                role: a.role,
                source: a.source.clone(),
                target_id,
                pose,
                parts,
            });
        }
        for (i, a) in assets.iter().enumerate() {
            let b = a.aabb();
            let size = b.max - b.min;
            let across = size.x.max(size.y).max(size.z);
            if !(across.is_finite() && across <= MAX_ASSET_M) {
                let file = match &a.source {
                    AssetSource::Mesh { file } => format!(" (mesh `{file}`)"),
                    AssetSource::Procedural(_) => String::new(),
                };
                return Err(invalid(
                    format!("asset[{i}]"),
                    format!(
                        "`{}`{file} is {across} m across, larger than any one piece of equipment ({MAX_ASSET_M} m at most): is the mesh in millimetres? Then give the asset scale = 0.001 (or 0.0254 for inches)",
                        a.name
                    ),
                ));
            }
        }
        let grid = match spec.grid {
            Some(g) => GridSpec::covering(
                g.voxel_size_m,
                Vec3::new(g.min_m[0], g.min_m[1], 0.0),
                Vec3::new(g.max_m[0], g.max_m[1], g.height_m),
            ),
            None => {
                let mut b = assets.iter().fold(Aabb::EMPTY, |b, a| b.union(&a.aabb()));
                for p in &spec.paths {
                    for q in &p.points_m {
                        b.grow(Vec3::new(q[0] as f32, q[1] as f32, 0.0));
                    }
                }
                if b.is_empty() {
                    b = Aabb {
                        min: Vec3::splat(-1.0),
                        max: Vec3::splat(1.0),
                    };
                }
                let top = b.max.z.max(2.0) + 0.5;
                GridSpec::covering(
                    0.05,
                    Vec3::new(b.min.x - 1.5, b.min.y - 1.5, 0.0),
                    Vec3::new(b.max.x + 1.5, b.max.y + 1.5, top),
                )
            }
        };
        if grid.voxel_count() > MAX_GRID_VOXELS {
            return Err(invalid(
                if spec.grid.is_some() { "grid" } else { "asset" },
                format!(
                    "the voxel grid would be {} x {} x {} = {} voxels of {} m, more than the {MAX_GRID_VOXELS} allowed; {}",
                    grid.dims[0],
                    grid.dims[1],
                    grid.dims[2],
                    grid.voxel_count(),
                    grid.voxel_size_m,
                    if spec.grid.is_some() {
                        "give [grid] larger voxels or a smaller extent"
                    } else {
                        "the grid covers the assets and paths: give the scene a [grid] with larger voxels, or place them closer"
                    }
                ),
            ));
        }
        let scene = Self {
            name: spec.name.clone(),
            description: spec.description.clone(),
            assets,
            paths: spec.paths.clone(),
            grid,
        };
        for (i, p) in scene.paths.iter().enumerate() {
            for (j, q) in p.points_m.iter().enumerate() {
                let v = Vec3::new(q[0] as f32, q[1] as f32, 0.0);
                if !scene.grid.contains_xy(v) {
                    return Err(invalid(
                        format!("path[{i}].points_m[{j}]"),
                        format!(
                            "[{}, {}] is outside the voxel grid (x {} .. {}, y {} .. {}); move the point or widen [grid]",
                            q[0],
                            q[1],
                            scene.grid.min.x,
                            scene.grid.max().x,
                            scene.grid.min.y,
                            scene.grid.max().y
                        ),
                    ));
                }
            }
        }
        Ok(scene)
    }

    /// Every asset triangle in one vertex and index buffer, with the index
    /// of the asset each triangle belongs to.
    pub fn triangle_soup(&self) -> (Vec<Vec3>, Vec<[u32; 3]>, Vec<u32>) {
        let mut vertices = Vec::new();
        let mut indices = Vec::new();
        let mut owner = Vec::new();
        for (ai, a) in self.assets.iter().enumerate() {
            for p in &a.parts {
                let base = vertices.len() as u32;
                vertices.extend_from_slice(&p.vertices);
                for t in &p.triangles {
                    indices.push([t[0] + base, t[1] + base, t[2] + base]);
                    owner.push(ai as u32);
                }
            }
        }
        (vertices, indices, owner)
    }

    /// The targets, in target-id order.
    pub fn targets(&self) -> impl Iterator<Item = &Asset> {
        self.assets.iter().filter(|a| a.role == Role::Target)
    }

    /// Number of targets.
    pub fn target_count(&self) -> usize {
        self.targets().count()
    }

    /// The path of this name.
    pub fn path(&self, name: &str) -> Option<&BasePath> {
        self.paths.iter().find(|p| p.name == name)
    }
}
