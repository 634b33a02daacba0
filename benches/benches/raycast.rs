//! Voxel ray casting with the planner's camera bundle (64 x 48 rays, 3 m) on
//! the triangle layout: the walk that skips empty bricks, and the full walk
//! it must agree with. Prints rays and voxel steps per second on one core
//! (the voxels the rays pass, counted by the full walk).

use std::hint::black_box;
use std::time::Instant;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use glam::{Quat, Vec3};
use lhvp_world::{Camera, VoxelGrid};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;

struct Fixture {
    grid: VoxelGrid,
    rays: Vec<(Vec3, Vec3)>,
    steps: u64,
    work: u64,
}

fn fixture() -> Fixture {
    let scene = match lhvp_io::load_scene("triangle") {
        Ok(s) => s.scene,
        Err(e) => panic!("{e}"),
    };
    let grid = VoxelGrid::from_scene(&scene);
    let camera = Camera::from_fov(640, 480, 60.2, 46.4, 0.1, 3.0)
        .and_then(|c| c.downsampled(10))
        .unwrap_or_else(|e| panic!("{e}"));
    let dirs = camera.ray_directions();
    let centres: Vec<Vec3> = scene
        .targets()
        .map(|a| 0.5 * (a.aabb().min + a.aabb().max))
        .collect();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut rays = Vec::new();
    for path in &scene.paths {
        for p in path.discretize(1.0) {
            let origin = Vec3::new(p.x_m as f32, p.y_m as f32, rng.random_range(0.5..1.5));
            let look = centres[rng.random_range(0..centres.len())];
            let rot = Quat::from_rotation_arc(Vec3::Z, (look - origin).normalize());
            rays.extend(dirs.iter().map(|d| (origin, rot * *d)));
        }
    }
    let steps = rays
        .iter()
        .map(|(o, d)| grid.cast_reference(*o, *d, 3.0).1 as u64)
        .sum();
    let work = rays
        .iter()
        .map(|(o, d)| grid.cast_counting(*o, *d, 3.0).1 as u64)
        .sum();
    Fixture {
        grid,
        rays,
        steps,
        work,
    }
}

fn cast_all(f: &Fixture) -> u32 {
    let mut hits = 0;
    for (o, d) in &f.rays {
        if f.grid.cast(black_box(*o), black_box(*d), 3.0).is_some() {
            hits += 1;
        }
    }
    hits
}

fn cast_all_reference(f: &Fixture) -> u32 {
    let mut hits = 0;
    for (o, d) in &f.rays {
        if f.grid
            .cast_reference(black_box(*o), black_box(*d), 3.0)
            .0
            .is_some()
        {
            hits += 1;
        }
    }
    hits
}

/// Best of 10 timed passes over every ray, seconds.
fn best_of_10(f: &Fixture, cast: fn(&Fixture) -> u32) -> f64 {
    let mut best = f64::INFINITY;
    for _ in 0..10 {
        let t0 = Instant::now();
        black_box(cast(f));
        best = best.min(t0.elapsed().as_secs_f64());
    }
    best
}

fn bench(c: &mut Criterion) {
    let f = fixture();
    let best = best_of_10(&f, cast_all);
    let full = best_of_10(&f, cast_all_reference);
    println!(
        "FIGURE voxel_raycast: {:.3e} rays/s, {:.3e} voxel steps/s on one core ({} rays, {:.1} voxels/ray passed, {:.1} visits+skips/ray, {:.2} us per 64x48 bundle); the full walk {:.3e} rays/s ({:.1}x slower)",
        f.rays.len() as f64 / best,
        f.steps as f64 / best,
        f.rays.len(),
        f.steps as f64 / f.rays.len() as f64,
        f.work as f64 / f.rays.len() as f64,
        best * 1e6 / (f.rays.len() as f64 / 3072.0),
        f.rays.len() as f64 / full,
        full / best
    );
    let mut g = c.benchmark_group("voxel_raycast");
    g.throughput(Throughput::Elements(f.steps));
    g.bench_function("camera_bundles_triangle", |b| b.iter(|| cast_all(&f)));
    g.bench_function("camera_bundles_triangle_full_walk", |b| {
        b.iter(|| cast_all_reference(&f))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
