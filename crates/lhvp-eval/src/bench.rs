//! The shared ray-casting benchmark: a ray set cast against a scene's voxel
//! grid, timed, and the same work written out for another ray caster.
//!
//! The ray set is a file of `ox oy oz dx dy dz` records (little-endian
//! `f32`, [`lhvp_world::decode_rays`]), or the camera bundle of every frame
//! of a run's `camera_poses.csv`. The figures are those of the cast that the
//! planner runs ([`VoxelGrid::cast`], which skips empty bricks), beside the
//! walk through every voxel that it must agree with, ray for ray.

use std::fmt::Write as _;
use std::time::Instant;

use glam::Vec3;
use lhvp_world::{Camera, Ray, VoxelGrid};
use serde::Serialize;

use crate::CameraFrame;

/// The rays of `camera`'s bundle (its pixel rays, as downsampled) at every
/// frame.
pub fn rays_of_frames(frames: &[CameraFrame], camera: &Camera) -> Vec<Ray> {
    let dirs = camera.ray_directions();
    frames
        .iter()
        .flat_map(|f| {
            dirs.iter().map(move |d| Ray {
                origin: f.position,
                dir: (f.rotation * *d).normalize(),
            })
        })
        .collect()
}

/// The centres of `grid`'s non-free voxels, one `x y z` line each
/// (metres, `map`), for a ray caster that loads an occupancy.
pub fn occupancy_text(grid: &VoxelGrid) -> String {
    let spec = grid.spec();
    let mut out = String::new();
    for (i, l) in grid.labels().iter().enumerate() {
        if !l.is_free() {
            let c: Vec3 = spec.center(i);
            let _ = writeln!(out, "{} {} {}", c.x, c.y, c.z);
        }
    }
    out
}

/// The figures of one ray-casting benchmark.
#[derive(Clone, Debug, Serialize)]
pub struct RaycastFigures {
    /// Rays cast.
    pub rays: usize,
    /// Rays that met a non-free voxel within the range.
    pub hits: usize,
    /// The range, metres.
    pub max_range_m: f32,
    /// Voxel edge, metres.
    pub voxel_size_m: f32,
    /// Timed passes over the set; the figures are the fastest one's.
    pub passes: u32,
    /// One pass of the planner's cast, seconds (one core).
    pub seconds: f64,
    /// Its rays per second.
    pub rays_per_s: f64,
    /// Voxels the rays pass through before they stop (counted by the
    /// walk through every voxel).
    pub voxel_steps: u64,
    /// Voxel steps per second of the planner's cast: the voxels passed,
    /// over its time (it visits fewer, skipping empty bricks).
    pub voxel_steps_per_s: f64,
    /// What the planner's cast did per ray: voxels visited plus bricks
    /// passed over.
    pub work_per_ray: f64,
    /// One pass of the walk through every voxel, seconds.
    pub full_walk_seconds: f64,
    /// Its rays per second.
    pub full_walk_rays_per_s: f64,
    /// True when both casts met the same voxel at the same distance, bit
    /// for bit, on every ray.
    pub agree: bool,
}

/// Cast `rays` against `grid` for at most `max_range_m`: the fastest of
/// `passes` timed passes of the planner's cast and of the full walk, on the
/// calling thread.
pub fn bench_raycast(
    grid: &VoxelGrid,
    rays: &[Ray],
    max_range_m: f32,
    passes: u32,
) -> RaycastFigures {
    let passes = passes.max(1);
    let mut voxel_steps = 0u64;
    let mut work = 0u64;
    let mut agree = true;
    let mut hits = 0usize;
    for r in rays {
        let (fast, w) = grid.cast_counting(r.origin, r.dir, max_range_m);
        let (full, steps) = grid.cast_reference(r.origin, r.dir, max_range_m);
        let key = |h: Option<lhvp_world::VoxelHit>| h.map(|h| (h.index, h.distance_m.to_bits()));
        agree &= key(fast) == key(full);
        hits += fast.is_some() as usize;
        voxel_steps += u64::from(steps);
        work += u64::from(w);
    }
    let time = |cast: &dyn Fn(&Ray) -> bool| {
        (0..passes)
            .map(|_| {
                let t0 = Instant::now();
                let n = rays.iter().filter(|r| cast(r)).count();
                std::hint::black_box(n);
                t0.elapsed().as_secs_f64()
            })
            .fold(f64::INFINITY, f64::min)
    };
    let seconds = time(&|r: &Ray| {
        grid.cast(
            std::hint::black_box(r.origin),
            std::hint::black_box(r.dir),
            max_range_m,
        )
        .is_some()
    });
    let full_walk_seconds = time(&|r: &Ray| {
        grid.cast_reference(
            std::hint::black_box(r.origin),
            std::hint::black_box(r.dir),
            max_range_m,
        )
        .0
        .is_some()
    });
    let n = rays.len() as f64;
    RaycastFigures {
        rays: rays.len(),
        hits,
        max_range_m,
        voxel_size_m: grid.spec().voxel_size_m,
        passes,
        seconds,
        rays_per_s: n / seconds,
        voxel_steps,
        voxel_steps_per_s: voxel_steps as f64 / seconds,
        work_per_ray: work as f64 / n.max(1.0),
        full_walk_seconds,
        full_walk_rays_per_s: n / full_walk_seconds,
        agree,
    }
}
