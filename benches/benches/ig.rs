//! Marginal information gain of one candidate view: the 64 x 48 camera
//! bundle cast into the triangle layout's voxel grid, deduplicated against
//! what earlier views have seen.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use glam::{Mat3, Quat, Vec3};
use lhvp_plan::ig::marginal_ig;
use lhvp_plan::{IgScratch, SeenSet};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;

fn look_at(eye: Vec3, target: Vec3) -> Quat {
    let z = (target - eye).normalize();
    let x = z.cross(Vec3::Z).normalize();
    Quat::from_mat3(&Mat3::from_cols(x, z.cross(x), z))
}

fn bench(c: &mut Criterion) {
    let w = lhvp_benches::World::load("triangle");
    let (scene, grid, bundle) = (&w.scene, &w.grid, &w.bundle);
    let centres: Vec<Vec3> = scene
        .targets()
        .map(|a| 0.5 * (a.aabb().min + a.aabb().max))
        .collect();
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let mut views = Vec::new();
    for path in &scene.paths {
        for p in path.discretize(1.0) {
            let eye = Vec3::new(p.x_m as f32, p.y_m as f32, rng.random_range(0.5..1.5));
            views.push((
                eye,
                look_at(eye, centres[rng.random_range(0..centres.len())]),
            ));
        }
    }
    let mut scratch = IgScratch::new(grid);
    // Half the surface already seen, as mid-patrol.
    let mut seen = SeenSet::new(grid.surface_count());
    for id in (0..grid.surface_count() as u32).step_by(2) {
        seen.insert(id);
    }
    let mut k = 0;
    c.bench_function("ig_per_candidate_64x48", |b| {
        b.iter(|| {
            k = (k + 1) % views.len();
            let (eye, rot) = views[k];
            marginal_ig(
                grid,
                bundle,
                black_box(eye),
                black_box(rot),
                &seen,
                &mut scratch,
            )
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
