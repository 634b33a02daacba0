//! Exact ray casting against the scene's triangle meshes (parry3d), for
//! evaluation and for checking the voxel model.

use parry3d::query::{PointQuery, Ray, RayCast};
use parry3d::shape::TriMesh;

use crate::math::Vec3;
use crate::scene::Scene;

/// What an exact ray hit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExactHit {
    /// Index of the asset in the scene, `None` for the floor.
    pub asset: Option<usize>,
    /// Target id of that asset, if it is a target.
    pub target_id: Option<u16>,
    /// Distance along the ray, metres.
    pub distance_m: f32,
    /// The hit point in `map`.
    pub point: Vec3,
}

/// A parry triangle mesh (with its BVH) of these buffers; `None` when empty
/// or degenerate.
pub fn trimesh(vertices: Vec<Vec3>, indices: Vec<[u32; 3]>) -> Option<TriMesh> {
    if indices.is_empty() {
        None
    } else {
        TriMesh::new(vertices, indices).ok()
    }
}

/// All asset triangles in one BVH, and the floor plane z = 0.
pub struct ExactScene {
    mesh: Option<TriMesh>,
    /// One mesh per asset, for distance queries.
    per_asset: Vec<Option<TriMesh>>,
    /// Triangle index → asset index.
    tri_asset: Vec<u32>,
    /// Asset index → target id.
    asset_target: Vec<Option<u16>>,
}

impl ExactScene {
    /// Build from a scene.
    pub fn new(scene: &Scene) -> Self {
        let (vertices, indices, tri_asset) = scene.triangle_soup();
        let per_asset = scene
            .assets
            .iter()
            .map(|a| {
                let mut v = Vec::new();
                let mut ix = Vec::new();
                for p in &a.parts {
                    let base = v.len() as u32;
                    v.extend_from_slice(&p.vertices);
                    ix.extend(
                        p.triangles
                            .iter()
                            .map(|t| [t[0] + base, t[1] + base, t[2] + base]),
                    );
                }
                trimesh(v, ix)
            })
            .collect();
        let mesh = trimesh(vertices, indices);
        Self {
            mesh,
            per_asset,
            tri_asset,
            asset_target: scene.assets.iter().map(|a| a.target_id).collect(),
        }
    }

    /// Distance from `p` to the surface of asset `asset` (∞ if it has none).
    pub fn distance_to_asset(&self, asset: usize, p: Vec3) -> f32 {
        match self.per_asset.get(asset) {
            Some(Some(m)) => (m.project_local_point(p, false).point - p).length(),
            _ => f32::INFINITY,
        }
    }

    /// Index of the asset that is target `id`.
    pub fn asset_of_target(&self, id: u16) -> Option<usize> {
        self.asset_target.iter().position(|t| *t == Some(id))
    }

    /// First surface along the ray from `origin` along unit `dir`, within `max_m`.
    pub fn cast(&self, origin: Vec3, dir: Vec3, max_m: f32) -> Option<ExactHit> {
        let mut best: Option<ExactHit> = None;
        if let Some(mesh) = &self.mesh {
            let ray = Ray::new(origin, dir);
            if let Some(hit) = mesh.cast_local_ray_and_get_normal(&ray, max_m, false) {
                let asset = self
                    .tri_asset
                    .get(hit.subshape as usize)
                    .map(|a| *a as usize);
                best = Some(ExactHit {
                    asset,
                    target_id: asset.and_then(|a| self.asset_target[a]),
                    distance_m: hit.time_of_impact,
                    point: origin + dir * hit.time_of_impact,
                });
            }
        }
        if dir.z < 0.0 && origin.z > 0.0 {
            let t = origin.z / -dir.z;
            if t <= max_m && best.is_none_or(|b| t < b.distance_m) {
                best = Some(ExactHit {
                    asset: None,
                    target_id: None,
                    distance_m: t,
                    point: origin + dir * t,
                });
            }
        }
        best
    }
}
