//! The scene as the planner's collision checker sees it: every asset's
//! triangles in one parry BVH, the floor, and the voxel grid for "inside".

use glam::Vec3;
use lhvp_kin::{ArmCollision, Chain, Iso3, MAX_DOF};
use lhvp_world::math::Aabb;
use lhvp_world::{Scene, VoxelGrid};
use parry3d::query;
use parry3d::shape::{Shape, TriMesh};

/// Scene geometry for collision tests, and the boxes of the targets.
pub struct SceneCollider {
    mesh: Option<TriMesh>,
    /// Bounding box of every target, by target id.
    pub target_boxes: Vec<Aabb>,
}

impl SceneCollider {
    /// Build from a scene.
    pub fn new(scene: &Scene) -> Self {
        let (vertices, indices, _) = scene.triangle_soup();
        let mesh = lhvp_world::exact::trimesh(vertices, indices);
        Self {
            mesh,
            target_boxes: scene.targets().map(|a| a.aabb()).collect(),
        }
    }

    /// True when one shape at `pose` touches the scene surface, dips below
    /// the floor, or sits in an occupied (or out-of-grid) voxel.
    pub fn shape_collides(
        &self,
        grid: &VoxelGrid,
        shape: &dyn Shape,
        pose: &parry3d::math::Pose,
    ) -> bool {
        let aabb = shape.compute_aabb(pose);
        if aabb.mins.z < 0.0 {
            return true;
        }
        let centre = pose.translation;
        match grid.spec().voxel_of(centre) {
            Some(c) if grid.label(grid.spec().index(c)).is_free() => {}
            _ => return true,
        }
        match &self.mesh {
            Some(m) => query::intersection_test(pose, shape, &parry3d::math::Pose::IDENTITY, m)
                .is_ok_and(|i| i.intersecting),
            None => false,
        }
    }

    /// True when any arm shape, with the arm at `frames` on a base at
    /// `base_in_map`, collides with the scene.
    pub fn arm_collides(
        &self,
        grid: &VoxelGrid,
        arm: &ArmCollision,
        chain: &Chain,
        frames: &[Iso3; MAX_DOF],
        base_in_map: &Iso3,
    ) -> bool {
        let mut hit = false;
        arm.for_each_in_world(chain, frames, base_in_map, |_, shape, pose| {
            hit = hit || self.shape_collides(grid, shape.as_ref(), pose);
        });
        hit
    }

    /// Distance in the floor plane from `(x, y)` to target `id`'s box.
    pub fn target_distance_xy(&self, id: usize, x: f64, y: f64) -> f64 {
        let b = &self.target_boxes[id];
        let dx = (b.min.x as f64 - x).max(x - b.max.x as f64).max(0.0);
        let dy = (b.min.y as f64 - y).max(y - b.max.y as f64).max(0.0);
        dx.hypot(dy)
    }

    /// Centre of target `id`'s box.
    pub fn target_centre(&self, id: usize) -> Vec3 {
        let b = &self.target_boxes[id];
        0.5 * (b.min + b.max)
    }
}
