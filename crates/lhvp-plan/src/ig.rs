//! Information gain: which target surface voxels a camera pose sees.
//!
//! A ray of the (downsampled) camera bundle sees the first non-free voxel it
//! meets (occlusion-aware); it counts when that voxel is a target surface
//! voxel within the depth range. The marginal gain of a view is the number of
//! distinct such voxels that the views so far have not seen.

use glam::{Quat, Vec3};
use lhvp_world::{Camera, VoxelGrid};

/// The rays of a camera in its optical frame, and its depth range.
#[derive(Clone, Debug, PartialEq)]
pub struct RayBundle {
    /// Unit directions, optical frame (z forward, x right, y down).
    pub dirs: Vec<Vec3>,
    /// Nearest depth that counts, metres.
    pub depth_min_m: f32,
    /// Farthest depth, metres (rays stop there).
    pub depth_max_m: f32,
}

impl RayBundle {
    /// The bundle of a camera (already downsampled).
    pub fn new(camera: &Camera) -> Self {
        Self {
            dirs: camera.ray_directions(),
            depth_min_m: camera.depth_min_m,
            depth_max_m: camera.depth_max_m,
        }
    }
}

/// A set of target surface voxels (by surface id), as a bitset.
#[derive(Clone, Debug, Default, PartialEq, Eq, Hash)]
pub struct SeenSet {
    bits: Vec<u64>,
    count: usize,
}

impl SeenSet {
    /// Empty, for `n` surface voxels.
    pub fn new(n: usize) -> Self {
        Self {
            bits: vec![0; n.div_ceil(64)],
            count: 0,
        }
    }

    /// True when `id` is in the set.
    #[inline]
    pub fn contains(&self, id: u32) -> bool {
        self.bits
            .get(id as usize / 64)
            .is_some_and(|w| w & (1 << (id % 64)) != 0)
    }

    /// Add `id`; true when it was new.
    #[inline]
    pub fn insert(&mut self, id: u32) -> bool {
        let Some(w) = self.bits.get_mut(id as usize / 64) else {
            return false;
        };
        let b = 1u64 << (id % 64);
        let new = *w & b == 0;
        *w |= b;
        self.count += new as usize;
        new
    }

    /// Number of members.
    pub fn len(&self) -> usize {
        self.count
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// Members in increasing order.
    pub fn iter(&self) -> impl Iterator<Item = u32> + '_ {
        self.bits.iter().enumerate().flat_map(|(k, &w)| {
            (0..64)
                .filter(move |b| w & (1 << b) != 0)
                .map(move |b| (k * 64 + b) as u32)
        })
    }
}

/// Reusable buffers for [`marginal_ig`], so that evaluating a candidate
/// allocates nothing.
#[derive(Clone, Debug)]
pub struct IgScratch {
    /// Per surface id: the evaluation that last counted it.
    stamp: Vec<u32>,
    generation: u32,
    /// Surface ids seen by the last evaluation (new ones only).
    pub new_ids: Vec<u32>,
}

impl IgScratch {
    /// Buffers for a grid.
    pub fn new(grid: &VoxelGrid) -> Self {
        Self {
            stamp: vec![0; grid.surface_count()],
            generation: 0,
            new_ids: Vec::with_capacity(4096),
        }
    }
}

/// The surface id a ray from `origin` along unit `dir` sees, if any.
#[inline]
fn seen_by_ray(grid: &VoxelGrid, bundle: &RayBundle, origin: Vec3, dir: Vec3) -> Option<u32> {
    let hit = grid.cast(origin, dir, bundle.depth_max_m)?;
    if hit.distance_m < bundle.depth_min_m {
        return None;
    }
    grid.surface_id(hit.index as usize)
}

/// Marginal information gain of a camera at `position` with orientation
/// `rotation` (optical frame in `map`): the distinct target surface voxels
/// it sees that are not in `seen`. Their ids are left in
/// `scratch.new_ids`, in the order first seen.
pub fn marginal_ig(
    grid: &VoxelGrid,
    bundle: &RayBundle,
    position: Vec3,
    rotation: Quat,
    seen: &SeenSet,
    scratch: &mut IgScratch,
) -> u32 {
    scratch.generation = scratch.generation.wrapping_add(1);
    if scratch.generation == 0 {
        scratch.stamp.iter_mut().for_each(|s| *s = 0);
        scratch.generation = 1;
    }
    let generation = scratch.generation;
    scratch.new_ids.clear();
    for d in &bundle.dirs {
        let Some(id) = seen_by_ray(grid, bundle, position, rotation * *d) else {
            continue;
        };
        if seen.contains(id) {
            continue;
        }
        let s = &mut scratch.stamp[id as usize];
        if *s != generation {
            *s = generation;
            scratch.new_ids.push(id);
        }
    }
    scratch.new_ids.len() as u32
}

/// The naive reference of [`marginal_ig`]: every ray cast on its own into an
/// ordered set, no reuse. Faster implementations must match it exactly.
pub fn marginal_ig_reference(
    grid: &VoxelGrid,
    bundle: &RayBundle,
    position: Vec3,
    rotation: Quat,
    seen: &SeenSet,
) -> std::collections::BTreeSet<u32> {
    bundle
        .dirs
        .iter()
        .filter_map(|d| seen_by_ray(grid, bundle, position, rotation * *d))
        .filter(|id| !seen.contains(*id))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seen_set_basics() {
        let mut s = SeenSet::new(130);
        assert!(s.insert(0) && s.insert(129) && !s.insert(129));
        assert!(!s.insert(500), "out of range ids are ignored");
        assert_eq!(s.len(), 2);
        assert_eq!(s.iter().collect::<Vec<_>>(), vec![0, 129]);
    }
}
