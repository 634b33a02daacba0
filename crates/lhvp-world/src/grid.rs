//! The labeled voxel grid, stored sparse in bricks: voxelization of a scene
//! (watertight for closed parts), per-target surface voxels, and 3D-DDA ray
//! casting.

use std::ops::Range;

use crate::math::{Aabb, Vec3};
use crate::mesh::Part;
use crate::raycast::{self, Bricks};
use crate::scene::{Role, Scene};

/// What occupies a voxel: free, an obstacle (the floor included), or target
/// `id` (stored as `id + 2`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub struct Label(pub u16);

impl Label {
    /// Empty space.
    pub const FREE: Self = Self(0);
    /// An obstacle or the floor.
    pub const OBSTACLE: Self = Self(1);

    /// The label of target `id`.
    pub fn target(id: u16) -> Self {
        Self(id.saturating_add(2))
    }

    /// The target id, when this is a target.
    pub fn target_id(self) -> Option<u16> {
        self.0.checked_sub(2)
    }

    /// True when free.
    pub fn is_free(self) -> bool {
        self == Self::FREE
    }
}

/// Layout of a grid: origin (minimum corner), voxel edge, dimensions.
/// The lowest layer (z < 0) is the floor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridSpec {
    /// Edge of one voxel, metres.
    pub voxel_size_m: f32,
    /// Minimum corner, metres.
    pub min: Vec3,
    /// Voxels along x, y, z.
    pub dims: [u32; 3],
}

impl GridSpec {
    /// A grid with voxels of `voxel_size_m` covering `[min, max]` (floor at
    /// z = 0, given as `min.z`), plus one floor layer below z = 0.
    pub fn covering(voxel_size_m: f32, min: Vec3, max: Vec3) -> Self {
        let s = voxel_size_m;
        let n = |lo: f32, hi: f32| (((hi - lo) / s).ceil() as u32).max(1);
        Self {
            voxel_size_m: s,
            min: Vec3::new(min.x, min.y, -s),
            dims: [n(min.x, max.x), n(min.y, max.y), n(0.0, max.z) + 1],
        }
    }

    /// Maximum corner.
    pub fn max(&self) -> Vec3 {
        self.min
            + Vec3::new(
                self.dims[0] as f32,
                self.dims[1] as f32,
                self.dims[2] as f32,
            ) * self.voxel_size_m
    }

    /// Total voxels (saturating: a grid too large to count is too large).
    pub fn voxel_count(&self) -> usize {
        (self.dims[0] as usize)
            .saturating_mul(self.dims[1] as usize)
            .saturating_mul(self.dims[2] as usize)
    }

    /// Flat index of voxel `(x, y, z)`.
    #[inline]
    pub fn index(&self, c: [u32; 3]) -> usize {
        c[0] as usize
            + self.dims[0] as usize * (c[1] as usize + self.dims[1] as usize * c[2] as usize)
    }

    /// Voxel coordinates of a flat index.
    pub fn coords(&self, index: usize) -> [u32; 3] {
        let nx = self.dims[0] as usize;
        let ny = self.dims[1] as usize;
        [
            (index % nx) as u32,
            ((index / nx) % ny) as u32,
            (index / (nx * ny)) as u32,
        ]
    }

    /// Centre of a voxel.
    pub fn center(&self, index: usize) -> Vec3 {
        let c = self.coords(index);
        self.min + (Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32) + 0.5) * self.voxel_size_m
    }

    /// The box of a voxel.
    pub fn voxel_aabb(&self, index: usize) -> Aabb {
        let c = self.center(index);
        let h = Vec3::splat(0.5 * self.voxel_size_m);
        Aabb {
            min: c - h,
            max: c + h,
        }
    }

    /// The voxel containing `p`, if inside the grid.
    pub fn voxel_of(&self, p: Vec3) -> Option<[u32; 3]> {
        let r = (p - self.min) / self.voxel_size_m;
        if !(r.cmpge(Vec3::ZERO).all()) {
            return None;
        }
        let c = [r.x as u32, r.y as u32, r.z as u32];
        (c[0] < self.dims[0] && c[1] < self.dims[1] && c[2] < self.dims[2]).then_some(c)
    }

    /// True when `p`'s x and y are inside the grid.
    pub fn contains_xy(&self, p: Vec3) -> bool {
        let m = self.max();
        p.x >= self.min.x && p.y >= self.min.y && p.x <= m.x && p.y <= m.y
    }

    /// Voxel coordinate range (inclusive) overlapping `[lo, hi]`, clamped.
    fn range(&self, lo: Vec3, hi: Vec3) -> Option<([u32; 3], [u32; 3])> {
        let a = ((lo - self.min) / self.voxel_size_m).floor();
        let b = ((hi - self.min) / self.voxel_size_m).floor();
        let mut out_lo = [0u32; 3];
        let mut out_hi = [0u32; 3];
        for k in 0..3 {
            let n = self.dims[k] as f32;
            if b[k] < 0.0 || a[k] >= n {
                return None;
            }
            out_lo[k] = a[k].max(0.0) as u32;
            out_hi[k] = b[k].min(n - 1.0) as u32;
        }
        Some((out_lo, out_hi))
    }
}

/// The first non-free voxel a ray meets.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VoxelHit {
    /// Flat index of the voxel.
    pub index: u32,
    /// Its coordinates.
    pub coords: [u32; 3],
    /// Its label.
    pub label: Label,
    /// Distance along the ray to where it enters the voxel, metres.
    pub distance_m: f32,
}

/// The labeled voxel grid of a scene, stored sparse: in bricks of 8³
/// voxels, only where a brick holds a non-free voxel ([`Bricks`]).
#[derive(Clone, Debug)]
pub struct VoxelGrid {
    spec: GridSpec,
    /// The labels, the occupancy and the surface ids, by brick.
    bricks: Bricks,
    /// Surface id → flat voxel index, grouped by target.
    surface: Vec<u32>,
    /// Surface id range of every target.
    target_ranges: Vec<Range<u32>>,
}

impl VoxelGrid {
    /// Voxelize a scene on its grid.
    pub fn from_scene(scene: &Scene) -> Self {
        let spec = scene.grid;
        let mut bricks = Bricks::empty(&spec);
        // The floor layer.
        for y in 0..spec.dims[1] {
            for x in 0..spec.dims[0] {
                bricks.set([x as i32, y as i32, 0], Label::OBSTACLE);
            }
        }
        for a in &scene.assets {
            let label = match (a.role, a.target_id) {
                (Role::Target, Some(id)) => Label::target(id),
                _ => Label::OBSTACLE,
            };
            for p in &a.parts {
                voxelize_part(&spec, p, label, &mut bricks);
            }
        }
        Self::from_bricks(spec, bricks, scene.target_count())
    }

    /// A grid from labels, flat with x fastest (for tests and tools).
    /// `targets` is the number of target ids in use.
    pub fn from_labels(spec: GridSpec, labels: Vec<Label>, targets: usize) -> Self {
        Self::from_bricks(spec, Bricks::new(&spec, &labels), targets)
    }

    /// The grid of labelled bricks: its target surface voxels (a target
    /// voxel with a free 6-neighbour inside the grid), by target, each
    /// target's in flat index order.
    fn from_bricks(spec: GridSpec, mut bricks: Bricks, targets: usize) -> Self {
        let mut by_target: Vec<Vec<u32>> = vec![Vec::new(); targets];
        let dims = spec.dims.map(|n| n as i32);
        let free = |b: &Bricks, c: [i32; 3]| {
            (0..3).all(|k| c[k] >= 0 && c[k] < dims[k]) && b.label(c).is_free()
        };
        for (c, label) in bricks.non_free(&spec) {
            let Some(t) = label.target_id() else {
                continue;
            };
            let c = c.map(|v| v as i32);
            let exposed = [
                [1, 0, 0],
                [-1, 0, 0],
                [0, 1, 0],
                [0, -1, 0],
                [0, 0, 1],
                [0, 0, -1],
            ]
            .iter()
            .any(|d| free(&bricks, [c[0] + d[0], c[1] + d[1], c[2] + d[2]]));
            if exposed && (t as usize) < targets {
                by_target[t as usize].push(spec.index(c.map(|v| v as u32)) as u32);
            }
        }
        let mut surface = Vec::new();
        let mut target_ranges = Vec::with_capacity(targets);
        for mut list in by_target {
            list.sort_unstable();
            let start = surface.len() as u32;
            for i in list {
                let c = spec.coords(i as usize).map(|v| v as i32);
                bricks.set_surface_id(c, surface.len() as u32);
                surface.push(i);
            }
            target_ranges.push(start..surface.len() as u32);
        }
        Self {
            bricks,
            spec,
            surface,
            target_ranges,
        }
    }

    /// The layout.
    pub fn spec(&self) -> &GridSpec {
        &self.spec
    }

    /// All labels, flat with x fastest: a dense copy, for tests and tools
    /// on small grids.
    pub fn to_labels(&self) -> Vec<Label> {
        let mut out = vec![Label::FREE; self.spec.voxel_count()];
        for (c, l) in self.bricks.non_free(&self.spec) {
            out[self.spec.index(c)] = l;
        }
        out
    }

    /// Every non-free voxel's coordinates and label, brick by brick.
    pub fn non_free(&self) -> impl Iterator<Item = ([u32; 3], Label)> + '_ {
        self.bricks.non_free(&self.spec)
    }

    /// Label of a voxel.
    pub fn label(&self, index: usize) -> Label {
        self.bricks.label(self.spec.coords(index).map(|v| v as i32))
    }

    /// Surface id of a voxel (`None` unless it is a target surface voxel).
    pub fn surface_id(&self, index: usize) -> Option<u32> {
        self.surface_id_at(self.spec.coords(index))
    }

    /// Surface id of the voxel at `coords` (`None` unless it is a target
    /// surface voxel).
    #[inline]
    pub fn surface_id_at(&self, coords: [u32; 3]) -> Option<u32> {
        self.bricks.surface_id(coords.map(|v| v as i32))
    }

    /// Number of target surface voxels, all targets.
    pub fn surface_count(&self) -> usize {
        self.surface.len()
    }

    /// Flat indices of target surface voxels, by surface id.
    pub fn surface_voxels(&self) -> &[u32] {
        &self.surface
    }

    /// Surface ids of target `id`.
    pub fn target_surface(&self, id: u16) -> Range<u32> {
        self.target_ranges.get(id as usize).cloned().unwrap_or(0..0)
    }

    /// Number of targets.
    pub fn target_count(&self) -> usize {
        self.target_ranges.len()
    }

    /// Count voxels by label: (free, obstacle, target).
    pub fn census(&self) -> (usize, usize, usize) {
        let (mut obstacle, mut target) = (0, 0);
        for (_, l) in self.non_free() {
            match l.target_id() {
                Some(_) => target += 1,
                None => obstacle += 1,
            }
        }
        (
            self.spec.voxel_count() - obstacle - target,
            obstacle,
            target,
        )
    }

    /// Bytes the grid holds, roughly.
    pub fn bytes(&self) -> usize {
        self.bricks.bytes() + self.surface.len() * 4
    }

    /// Cast a ray from `origin` along the unit vector `dir` for at most
    /// `max_m` metres; the first non-free voxel it enters, if any. A ray that
    /// starts in a non-free voxel hits it at distance 0. 3D-DDA (Amanatides &
    /// Woo) that skips empty bricks whole ([`crate::raycast`]): it finds what
    /// a walk through every voxel the ray passes finds, so a ray cannot slip
    /// through a surface that occupies the voxels it crosses.
    #[inline]
    pub fn cast(&self, origin: Vec3, dir: Vec3, max_m: f32) -> Option<VoxelHit> {
        raycast::cast_bricked::<false>(&self.spec, &self.bricks, origin, dir, max_m).0
    }

    /// [`VoxelGrid::cast`], also returning its work: the voxels it visited
    /// and the empty bricks it skipped.
    pub fn cast_counting(&self, origin: Vec3, dir: Vec3, max_m: f32) -> (Option<VoxelHit>, u32) {
        raycast::cast_bricked::<true>(&self.spec, &self.bricks, origin, dir, max_m)
    }

    /// The reference of [`VoxelGrid::cast`]: the same walk through every
    /// voxel the ray passes, one by one, and the number of them.
    pub fn cast_reference(&self, origin: Vec3, dir: Vec3, max_m: f32) -> (Option<VoxelHit>, u32) {
        raycast::cast_flat(&self.spec, &self.bricks, origin, dir, max_m)
    }

    /// The occupancy bricks [`VoxelGrid::cast`] skips by.
    pub fn bricks(&self) -> &Bricks {
        &self.bricks
    }
}

/// Mark the voxels of one part: every voxel its surface touches, and, for a
/// closed part, every voxel whose centre is inside. The floor layer stays
/// obstacle; a target label overrides an obstacle one, never another target.
fn voxelize_part(spec: &GridSpec, part: &Part, label: Label, bricks: &mut Bricks) {
    let s = spec.voxel_size_m;
    let half = Vec3::splat(0.5 * s * (1.0 + 1e-3));
    let write = |bricks: &mut Bricks, c: [u32; 3]| {
        let c = c.map(|v| v as i32);
        let cur = bricks.label(c);
        if cur == Label::FREE || (cur == Label::OBSTACLE && label.target_id().is_some()) {
            bricks.set(c, label);
        }
    };
    let floor_top = 1u32;
    for t in 0..part.triangles.len() {
        let tri = part.triangle(t);
        let lo = tri[0].min(tri[1]).min(tri[2]) - half;
        let hi = tri[0].max(tri[1]).max(tri[2]) + half;
        let Some((a, b)) = spec.range(lo, hi) else {
            continue;
        };
        for z in a[2].max(floor_top)..=b[2] {
            for y in a[1]..=b[1] {
                for x in a[0]..=b[0] {
                    if bricks.label([x as i32, y as i32, z as i32]) == label {
                        continue;
                    }
                    if surface_marks(spec.center(spec.index([x, y, z])), 0.5 * s, &tri) {
                        write(bricks, [x, y, z]);
                    }
                }
            }
        }
    }
    if !part.is_closed() {
        return;
    }
    // Interior: parity of crossings along vertical columns through voxel
    // centres (nudged off any vertex or edge).
    let bb = part.aabb();
    let Some((a, b)) = spec.range(bb.min, bb.max) else {
        return;
    };
    let (cw, ch) = ((b[0] - a[0] + 1) as usize, (b[1] - a[1] + 1) as usize);
    let mut crossings: Vec<(u32, f32)> = Vec::new();
    let nudge = Vec3::new(0.000_137 * s, 0.000_271 * s, 0.0);
    for t in 0..part.triangles.len() {
        let [p0, p1, p2] = part.triangle(t);
        let lo = p0.min(p1).min(p2);
        let hi = p0.max(p1).max(p2);
        let Some((ta, tb)) = spec.range(lo, hi) else {
            continue;
        };
        let area2 = (p1.x - p0.x) * (p2.y - p0.y) - (p2.x - p0.x) * (p1.y - p0.y);
        if area2.abs() < 1e-12 {
            continue;
        }
        for y in ta[1].max(a[1])..=tb[1].min(b[1]) {
            for x in ta[0].max(a[0])..=tb[0].min(b[0]) {
                let c = spec.center(spec.index([x, y, 0])) + nudge;
                let w0 = (p1.x - c.x) * (p2.y - c.y) - (p2.x - c.x) * (p1.y - c.y);
                let w1 = (p2.x - c.x) * (p0.y - c.y) - (p0.x - c.x) * (p2.y - c.y);
                let w2 = (p0.x - c.x) * (p1.y - c.y) - (p1.x - c.x) * (p0.y - c.y);
                let inside =
                    (w0 >= 0.0 && w1 >= 0.0 && w2 >= 0.0) || (w0 <= 0.0 && w1 <= 0.0 && w2 <= 0.0);
                if !inside {
                    continue;
                }
                let z = (w0 * p0.z + w1 * p1.z + w2 * p2.z) / (w0 + w1 + w2);
                let col = (x - a[0]) as usize + cw * (y - a[1]) as usize;
                crossings.push((col as u32, z));
            }
        }
    }
    crossings.sort_by(|p, q| p.0.cmp(&q.0).then(p.1.total_cmp(&q.1)));
    let mut k = 0;
    while k < crossings.len() {
        let col = crossings[k].0;
        let mut end = k;
        while end < crossings.len() && crossings[end].0 == col {
            end += 1;
        }
        let zs = &crossings[k..end];
        if zs.len().is_multiple_of(2) {
            let x = a[0] + (col as usize % cw) as u32;
            let y = a[1] + (col as usize / cw) as u32;
            debug_assert!(((col as usize) / cw) < ch);
            for pair in zs.chunks_exact(2) {
                let z_lo = ((pair[0].1 - spec.min.z) / s - 0.5)
                    .ceil()
                    .max(floor_top as f32);
                let z_hi = ((pair[1].1 - spec.min.z) / s - 0.5)
                    .floor()
                    .min(spec.dims[2] as f32 - 1.0);
                if z_hi < z_lo {
                    continue;
                }
                for z in z_lo as u32..=z_hi as u32 {
                    write(bricks, [x, y, z]);
                }
            }
        }
        k = end;
    }
}

/// Does a triangle mark the voxel centred at `c`? When the triangle passes
/// within `r` (half a voxel) of the centre. Across a plane this layer is at
/// least as thick as the ∞-norm slab `|n·(c − p)| ≤ r·max|nᵢ|`, the thinnest
/// voxelization that no 6-connected voxel path (a DDA ray) can cross; around
/// edges it fattens a surface by at most half a voxel, where the conservative
/// triangle–box test would by up to √3/2 of one.
fn surface_marks(c: Vec3, r: f32, tri: &[Vec3; 3]) -> bool {
    let q = closest_point_on_triangle(c, tri);
    (q - c).length_squared() <= r * r * (1.0 + 2e-3)
}

/// Closest point of a triangle to `p` (Ericson, Real-Time Collision Detection 5.1.5).
pub fn closest_point_on_triangle(p: Vec3, tri: &[Vec3; 3]) -> Vec3 {
    let [a, b, c] = *tri;
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    a + ab * (vb * denom) + ac * (vc * denom)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn empty_grid() -> VoxelGrid {
        let spec = GridSpec::covering(0.1, Vec3::new(0.0, 0.0, 0.0), Vec3::new(1.0, 1.0, 1.0));
        let labels = vec![Label::FREE; spec.voxel_count()];
        VoxelGrid::from_labels(spec, labels, 1)
    }

    #[test]
    fn spec_layout() {
        let g = empty_grid();
        let s = g.spec();
        assert_eq!(s.dims, [10, 10, 11]);
        assert!((s.min.z + 0.1).abs() < 1e-6);
        let i = s.index([3, 4, 5]);
        assert_eq!(s.coords(i), [3, 4, 5]);
        assert_eq!(s.voxel_of(s.center(i)), Some([3, 4, 5]));
    }

    #[test]
    fn ray_hits_the_single_target_voxel_at_its_face() {
        let g = empty_grid();
        let mut labels = g.to_labels();
        let i = g.spec().index([5, 5, 5]);
        labels[i] = Label::target(0);
        let g = VoxelGrid::from_labels(*g.spec(), labels, 1);
        assert_eq!(g.surface_count(), 1);
        // Voxel (5,5,5) spans x 0.5..0.6, z 0.4..0.5 (floor layer below 0).
        let hit = g.cast(Vec3::new(0.05, 0.55, 0.45), Vec3::X, 10.0);
        let hit = hit.unwrap_or(VoxelHit {
            index: 0,
            coords: [0; 3],
            label: Label::FREE,
            distance_m: -1.0,
        });
        assert_eq!(hit.index as usize, i);
        assert_eq!(hit.label, Label::target(0));
        assert!((hit.distance_m - 0.45).abs() < 1e-5, "{}", hit.distance_m);
        // Too short a ray misses.
        assert!(g.cast(Vec3::new(0.05, 0.55, 0.45), Vec3::X, 0.3).is_none());
        // A ray from outside the grid enters it.
        let hit = g.cast(Vec3::new(-2.0, 0.55, 0.45), Vec3::X, 10.0);
        assert!(hit.is_some_and(|h| (h.distance_m - 2.5).abs() < 1e-4));
        // Opposite direction misses.
        assert!(
            g.cast(Vec3::new(0.05, 0.55, 0.45), -Vec3::X, 10.0)
                .is_none()
        );
    }

    #[test]
    fn downward_ray_hits_the_floor() {
        let g = empty_grid();
        let d = Vec3::new(0.3, 0.2, -1.0).normalize();
        // from_labels grids have no floor unless given one: the ray leaves.
        assert!(g.cast(Vec3::new(0.5, 0.5, 0.8), d, 10.0).is_none());
        // The test grid has no floor labels (from_labels), so build one.
        let mut labels = g.to_labels();
        for y in 0..10 {
            for x in 0..10 {
                labels[g.spec().index([x, y, 0])] = Label::OBSTACLE;
            }
        }
        let g = VoxelGrid::from_labels(*g.spec(), labels, 1);
        let hit = g.cast(Vec3::new(0.5, 0.5, 0.8), d, 10.0);
        let h = hit.unwrap_or(VoxelHit {
            index: 0,
            coords: [0; 3],
            label: Label::FREE,
            distance_m: 0.0,
        });
        assert_eq!(h.label, Label::OBSTACLE);
        assert!((h.distance_m - 0.8 / d.z.abs()).abs() < 1e-4);
    }
}
