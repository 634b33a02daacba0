//! Area-weighted surface samples of every target, for coverage.

use std::ops::Range;

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;

use crate::math::Vec3;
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
    let c = p + Vec3::new(1.37e-6, 2.71e-6, 0.0);
    let mut crossings = 0u32;
    for t in 0..part.triangles.len() {
        let [p0, p1, p2] = part.triangle(t);
        let w0 = (p1.x - c.x) * (p2.y - c.y) - (p2.x - c.x) * (p1.y - c.y);
        let w1 = (p2.x - c.x) * (p0.y - c.y) - (p0.x - c.x) * (p2.y - c.y);
        let w2 = (p0.x - c.x) * (p1.y - c.y) - (p1.x - c.x) * (p0.y - c.y);
        let inside = (w0 > 0.0 && w1 > 0.0 && w2 > 0.0) || (w0 < 0.0 && w1 < 0.0 && w2 < 0.0);
        if !inside {
            continue;
        }
        let z = (w0 * p0.z + w1 * p1.z + w2 * p2.z) / (w0 + w1 + w2);
        if z > c.z + 1e-5 {
            crossings += 1;
        }
    }
    crossings % 2 == 1
}

impl SurfaceSamples {
    /// About `per_m2` samples per square metre of target surface, drawn with
    /// a ChaCha RNG seeded by `seed`.
    pub fn new(scene: &Scene, per_m2: f32, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut points = Vec::new();
        let mut normals = Vec::new();
        let mut target_ranges = Vec::new();
        let all_parts: Vec<&Part> = scene.assets.iter().flat_map(|a| a.parts.iter()).collect();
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
                if all_parts.iter().any(|q| part_contains(q, probe)) {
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
