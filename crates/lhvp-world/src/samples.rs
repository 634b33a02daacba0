//! Area-weighted surface samples of every target, for coverage.

use std::ops::Range;

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;

use crate::math::{Aabb, Vec3};
use crate::mesh::Part;
use crate::scene::Scene;

/// Points on the visible surface of the targets: uniform by area, without
/// the faces a target rests on the floor with, nor points buried inside
/// another closed part.
#[derive(Clone, Debug, PartialEq)]
pub struct SurfaceSamples {
    /// Sample points in `map`.
    pub points: Vec<Vec3>,
    /// Outward unit normals.
    pub normals: Vec<Vec3>,
    /// Sample range of every target id.
    pub target_ranges: Vec<Range<u32>>,
}

/// True when `p` is strictly inside the closed part (parity of crossings of
/// a vertical ray upward).
pub fn part_contains(part: &Part, p: Vec3) -> bool {
    let bb = part.aabb();
    if !bb.contains(p) {
        return false;
    }
    let c = p + RAY_OFFSET;
    (0..part.triangles.len())
        .filter(|&t| crosses_above(part.triangle(t), c))
        .count()
        % 2
        == 1
}

/// [`part_contains`] for many points: the part's triangles binned by the
/// cells of an xy grid over the part that their xy bounds overlap, so a
/// point is tested only against the triangles above or below it. The same
/// answer as [`part_contains`] (the vertical ray through a point can only
/// cross triangles whose xy bounds hold it, and those are all in its
/// cell), in time that does not grow with the part's triangles.
#[derive(Clone, Debug)]
pub struct ContainsIndex<'a> {
    part: &'a Part,
    bb: Aabb,
    n: [usize; 2],
    cell_m: [f32; 2],
    /// Triangles of cell `i` are `tris[start[i]..start[i + 1]]`.
    start: Vec<u32>,
    tris: Vec<u32>,
}

impl<'a> ContainsIndex<'a> {
    /// Index `part`: time and memory linear in its triangles.
    pub fn new(part: &'a Part) -> Self {
        let bb = part.aabb();
        let side = ((part.triangles.len() as f64 / 2.0).sqrt().ceil() as usize).clamp(1, 1024);
        let n = [side, side];
        let size = |lo: f32, hi: f32| {
            let w = (hi - lo) / side as f32;
            if w.is_finite() && w > 0.0 { w } else { 1.0 }
        };
        let cell_m = [size(bb.min.x, bb.max.x), size(bb.min.y, bb.max.y)];
        let mut index = Self {
            part,
            bb,
            n,
            cell_m,
            start: vec![0; n[0] * n[1] + 1],
            tris: Vec::new(),
        };
        // Two passes (count, then fill) into one flat list.
        for pass in 0..2 {
            let mut at = if pass == 1 {
                index.start[..n[0] * n[1]].to_vec()
            } else {
                Vec::new()
            };
            if pass == 1 {
                index.tris = vec![0; index.start[n[0] * n[1]] as usize];
            }
            for t in 0..part.triangles.len() {
                let [p0, p1, p2] = part.triangle(t);
                let lo = p0.min(p1).min(p2);
                let hi = p0.max(p1).max(p2);
                let (x0, y0) = index.cell(lo);
                let (x1, y1) = index.cell(hi);
                for y in y0..=y1 {
                    for x in x0..=x1 {
                        let c = y * n[0] + x;
                        if pass == 0 {
                            index.start[c + 1] += 1;
                        } else {
                            index.tris[at[c] as usize] = t as u32;
                            at[c] += 1;
                        }
                    }
                }
            }
            if pass == 0 {
                for c in 0..n[0] * n[1] {
                    index.start[c + 1] += index.start[c];
                }
            }
        }
        index
    }

    fn cell(&self, p: Vec3) -> (usize, usize) {
        let at = |v: f32, lo: f32, w: f32, n: usize| {
            (((v - lo) / w).floor().max(0.0) as usize).min(n - 1)
        };
        (
            at(p.x, self.bb.min.x, self.cell_m[0], self.n[0]),
            at(p.y, self.bb.min.y, self.cell_m[1], self.n[1]),
        )
    }

    /// As [`part_contains`].
    pub fn contains(&self, p: Vec3) -> bool {
        if !self.bb.contains(p) {
            return false;
        }
        let c = p + RAY_OFFSET;
        let (x, y) = self.cell(c);
        let k = y * self.n[0] + x;
        let list = &self.tris[self.start[k] as usize..self.start[k + 1] as usize];
        list.iter()
            .filter(|&&t| crosses_above(self.part.triangle(t as usize), c))
            .count()
            % 2
            == 1
    }
}

/// The ray's offset from the point: off any vertex or edge of a mesh on a
/// round grid.
const RAY_OFFSET: Vec3 = Vec3::new(1.37e-6, 2.71e-6, 0.0);

/// True when the vertical ray up from `c` crosses the triangle.
fn crosses_above([p0, p1, p2]: [Vec3; 3], c: Vec3) -> bool {
    let w0 = (p1.x - c.x) * (p2.y - c.y) - (p2.x - c.x) * (p1.y - c.y);
    let w1 = (p2.x - c.x) * (p0.y - c.y) - (p0.x - c.x) * (p2.y - c.y);
    let w2 = (p0.x - c.x) * (p1.y - c.y) - (p1.x - c.x) * (p0.y - c.y);
    let inside = (w0 > 0.0 && w1 > 0.0 && w2 > 0.0) || (w0 < 0.0 && w1 < 0.0 && w2 < 0.0);
    inside && (w0 * p0.z + w1 * p1.z + w2 * p2.z) / (w0 + w1 + w2) > c.z + 1e-5
}

impl SurfaceSamples {
    /// About `per_m2` samples per square metre of target surface, drawn with
    /// a ChaCha RNG seeded by `seed`.
    pub fn new(scene: &Scene, per_m2: f32, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut points = Vec::new();
        let mut normals = Vec::new();
        let mut target_ranges = Vec::new();
        let all_parts: Vec<ContainsIndex<'_>> = scene
            .assets
            .iter()
            .flat_map(|a| a.parts.iter())
            .map(ContainsIndex::new)
            .collect();
        for a in scene.targets() {
            let start = points.len() as u32;
            // Cumulative areas over every triangle of the asset.
            let mut tris: Vec<[Vec3; 3]> = Vec::new();
            let mut cum: Vec<f32> = Vec::new();
            let mut total = 0.0f32;
            for p in &a.parts {
                for t in 0..p.triangles.len() {
                    let tri = p.triangle(t);
                    let area = 0.5 * (tri[1] - tri[0]).cross(tri[2] - tri[0]).length();
                    if area <= 0.0 {
                        continue;
                    }
                    total += area;
                    tris.push(tri);
                    cum.push(total);
                }
            }
            let n = (total * per_m2).round().max(0.0) as usize;
            let mut drawn = 0;
            let mut attempts = 0;
            while drawn < n && attempts < n * 4 {
                attempts += 1;
                let u: f32 = rng.random::<f32>() * total;
                let k = cum
                    .partition_point(|&c| c < u)
                    .min(tris.len().saturating_sub(1));
                let [p0, p1, p2] = tris[k];
                let (r1, r2): (f32, f32) = (rng.random(), rng.random());
                let s = r1.sqrt();
                let p = p0 * (1.0 - s) + p1 * (s * (1.0 - r2)) + p2 * (s * r2);
                let normal = (p1 - p0).cross(p2 - p0).normalize_or_zero();
                // Resting on the floor: never visible.
                if p.z < 1e-3 && normal.z < -0.5 {
                    continue;
                }
                // Buried in another part (a nozzle end inside a shell).
                let probe = p + normal * 1e-3;
                if all_parts.iter().any(|q| q.contains(probe)) {
                    continue;
                }
                points.push(p);
                normals.push(normal);
                drawn += 1;
            }
            target_ranges.push(start..points.len() as u32);
        }
        Self {
            points,
            normals,
            target_ranges,
        }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// True when there are none.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }
}
