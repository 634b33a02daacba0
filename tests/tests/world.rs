//! The world model end to end on the paper's layouts: voxel ray casting
//! agrees with exact mesh ray casting, voxelization is watertight, the paths
//! are walkable, surface samples lie on the visible target surfaces.

use glam::Vec3;
use lhvp_world::clearance::Occupancy2d;
use lhvp_world::samples::part_contains;
use lhvp_world::{ExactScene, Label, Role, Scene, SurfaceSamples, VoxelGrid};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;

fn scene(name: &str) -> Scene {
    match lhvp_io::load_scene(name) {
        Ok(s) => s.scene,
        Err(e) => panic!("{e}"),
    }
}

fn unit_dir(rng: &mut ChaCha8Rng) -> Vec3 {
    loop {
        let v = Vec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        let l = v.length();
        if l > 0.1 && l <= 1.0 {
            return v / l;
        }
    }
}

/// How one ray's voxel hit compares with the exact one.
#[derive(Debug, Default)]
struct Agreement {
    rays: usize,
    /// Both miss, or both hit the same thing with distances within one voxel
    /// diagonal.
    strict: usize,
    /// The voxel model hits a target earlier than the exact meshes, on a
    /// voxel that target's exact surface marks (it passes within half a
    /// voxel of the centre): a ray that grazes the target closer than the
    /// voxel resolution can tell.
    grazing: usize,
    /// The voxel model misses, hits later than the exact surface by more
    /// than a voxel diagonal, or hits the wrong thing.
    wrong: usize,
}

/// Camera ray bundles (64 x 48, the planner's) from poses along every path
/// (0.4 .. 1.6 m up, within half a metre of the path), each aimed near a
/// random target, cast 3 m into both models.
fn agreement(name: &str) -> Agreement {
    let scene = scene(name);
    let grid = VoxelGrid::from_scene(&scene);
    let exact = ExactScene::new(&scene);
    let s = scene.grid.voxel_size_m;
    let tol = s * 3f32.sqrt();
    let max = 3.0;
    let camera = lhvp_world::Camera::from_fov(640, 480, 60.2, 46.4, 0.1, 3.0)
        .and_then(|c| c.downsampled(10))
        .unwrap_or_else(|e| panic!("{e}"));
    let dirs = camera.ray_directions();
    let centres: Vec<Vec3> = scene
        .targets()
        .map(|a| {
            let b = a.aabb();
            0.5 * (b.min + b.max)
        })
        .collect();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut out = Agreement::default();
    let mut examples = Vec::new();
    for path in &scene.paths {
        for k in 0..12 {
            let p = path.pose_at(path.length_m() * k as f64 / 12.0);
            let origin = Vec3::new(
                p.x_m as f32 + rng.random_range(-0.5..0.5),
                p.y_m as f32 + rng.random_range(-0.5..0.5),
                rng.random_range(0.4..1.6),
            );
            let look = centres[rng.random_range(0..centres.len())]
                + Vec3::new(
                    rng.random_range(-0.5..0.5),
                    rng.random_range(-0.5..0.5),
                    rng.random_range(-0.5..0.5),
                );
            let rot = glam::Quat::from_rotation_arc(Vec3::Z, (look - origin).normalize());
            for d0 in &dirs {
                let dir = rot * *d0;
                out.rays += 1;
                let v = grid.cast(origin, dir, max);
                let e = exact.cast(origin, dir, max + tol);
                let same = |label: Label, target: Option<u16>| match target {
                    Some(t) => label == Label::target(t),
                    None => label == Label::OBSTACLE,
                };
                let verdict = match (v, e) {
                    (None, None) => 0,
                    (None, Some(e)) if e.distance_m > max - tol => 0,
                    (None, Some(_)) => 2,
                    (Some(v), Some(e))
                        if same(v.label, e.target_id)
                            && (e.distance_m - v.distance_m).abs() <= tol =>
                    {
                        0
                    }
                    (Some(v), e) if e.is_none_or(|e| e.distance_m > v.distance_m + tol) => {
                        // The voxelization marks a voxel with a target when
                        // the target's surface passes within half a voxel of
                        // its centre: a hit on such a voxel is the model's
                        // resolution, not a fault.
                        let centre = grid.spec().center(v.index as usize);
                        let grazes = v
                            .label
                            .target_id()
                            .and_then(|t| exact.asset_of_target(t))
                            .is_some_and(|a| exact.distance_to_asset(a, centre) <= 0.5 * s * 1.001);
                        let past_range = e.is_none() && v.distance_m > max - tol;
                        if grazes || past_range { 1 } else { 2 }
                    }
                    _ => 2,
                };
                match verdict {
                    0 => out.strict += 1,
                    1 => out.grazing += 1,
                    _ => {
                        out.wrong += 1;
                        if examples.len() < 5 {
                            examples.push((origin, dir, v, e));
                        }
                    }
                }
            }
        }
    }
    eprintln!("{name}: {out:?}; first wrong rays: {examples:?}");
    out
}

#[test]
fn voxel_ray_casting_agrees_with_exact_mesh_ray_casting() {
    for name in ["triangle", "linear"] {
        let a = agreement(name);
        assert!(a.rays > 100_000, "{name}: {a:?}");
        let rate = (a.strict + a.grazing) as f64 / a.rays as f64;
        let strict = a.strict as f64 / a.rays as f64;
        eprintln!(
            "{name}: agree {:.3}% (strict {:.3}%)",
            100.0 * rate,
            100.0 * strict
        );
        assert!(
            rate >= 0.99,
            "{name}: only {:.2}% of rays agree: {a:?}",
            100.0 * rate
        );
        assert!(
            strict >= 0.9,
            "{name}: only {:.2}% agree strictly: {a:?}",
            100.0 * strict
        );
    }
}

/// A point strictly inside a closed part, found by rejection sampling.
fn interior_point(part: &lhvp_world::Part, rng: &mut ChaCha8Rng) -> Option<Vec3> {
    let b = part.aabb();
    for _ in 0..2000 {
        let p = Vec3::new(
            rng.random_range(b.min.x..=b.max.x),
            rng.random_range(b.min.y..=b.max.y),
            rng.random_range(b.min.z..=b.max.z),
        );
        if part_contains(part, p) {
            return Some(p);
        }
    }
    None
}

#[test]
fn voxelization_is_watertight() {
    for name in ["triangle", "linear"] {
        let scene = scene(name);
        let grid = VoxelGrid::from_scene(&scene);
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut rays = 0;
        for a in &scene.assets {
            for (pi, part) in a.parts.iter().enumerate() {
                assert!(
                    part.is_closed(),
                    "{name}/{} part {pi} is not closed",
                    a.name
                );
                let Some(inside) = interior_point(part, &mut rng) else {
                    panic!("{name}/{} part {pi}: no interior point found", a.name)
                };
                // The voxel holding an interior point is occupied.
                let c = scene.grid.voxel_of(inside).unwrap_or([0, 0, 0]);
                if inside.z > scene.grid.voxel_size_m {
                    assert!(
                        !grid.label(scene.grid.index(c)).is_free(),
                        "{name}/{} part {pi}: interior voxel is free",
                        a.name
                    );
                }
                // Rays from all around towards the interior point stop before it.
                for _ in 0..200 {
                    let d = unit_dir(&mut rng);
                    let from = inside + d * 2.5;
                    if scene.grid.voxel_of(from).is_none() {
                        continue;
                    }
                    let to_inside = (inside - from).length();
                    let hit = grid.cast(from, -d, to_inside);
                    rays += 1;
                    assert!(
                        hit.is_some_and(|h| h.distance_m <= to_inside),
                        "{name}/{} part {pi}: a ray from {from} reached the inside point {inside}",
                        a.name
                    );
                }
            }
        }
        assert!(rays > 5_000, "{rays}");
    }
}

#[test]
fn every_path_is_walkable_by_a_spot_sized_body() {
    let robot = lhvp_io::load_robot(None).unwrap_or_else(|e| panic!("{e}"));
    let half = [
        robot.base_footprint_m[0] / 2.0,
        robot.base_footprint_m[1] / 2.0,
    ];
    for name in ["triangle", "linear"] {
        let scene = scene(name);
        let names: Vec<&str> = scene.paths.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(names, ["straight", "loop", "zigzag"], "{name}");
        let grid = VoxelGrid::from_scene(&scene);
        let occ = Occupancy2d::new(&grid, 0.05, robot.base_height_m as f32);
        for p in &scene.paths {
            let (c, at) = occ.path_clearance(p, half, 0.05);
            assert!(
                c >= 0.15,
                "{name}/{}: clearance {c:.3} m at ({:.2}, {:.2})",
                p.name,
                at.x_m,
                at.y_m
            );
            assert!(
                p.length_m() > 8.0,
                "{name}/{} is only {} m",
                p.name,
                p.length_m()
            );
        }
    }
}

#[test]
fn the_clearance_check_sees_a_collision() {
    // Walk straight through the tank: the check must say so.
    let scene = scene("triangle");
    let grid = VoxelGrid::from_scene(&scene);
    let occ = Occupancy2d::new(&grid, 0.05, 0.84);
    let through = lhvp_world::BasePath {
        name: "bad".into(),
        points_m: vec![[0.0, 1.5], [0.0, 4.5]],
    };
    let (c, _) = occ.path_clearance(&through, [0.55, 0.25], 0.05);
    assert!(c < -0.2, "{c}");
}

#[test]
fn layouts_have_six_targets_with_surfaces_and_samples() {
    for name in ["triangle", "linear"] {
        let scene = scene(name);
        assert_eq!(scene.target_count(), 6, "{name}");
        let kinds: std::collections::BTreeSet<String> = scene
            .assets
            .iter()
            .map(|a| format!("{:?}", a.source))
            .collect();
        assert_eq!(kinds.len(), 6, "{name}: six different assets");
        let grid = VoxelGrid::from_scene(&scene);
        let samples = SurfaceSamples::new(&scene, 400.0, 3);
        let exact = ExactScene::new(&scene);
        for a in scene.targets() {
            let id = a.target_id.unwrap_or(u16::MAX);
            let r = grid.target_surface(id);
            assert!(
                r.end - r.start > 500,
                "{name}/{}: {} surface voxels",
                a.name,
                r.end - r.start
            );
            for s in r.clone() {
                let v = grid.surface_voxels()[s as usize] as usize;
                assert_eq!(grid.label(v), Label::target(id));
                assert_eq!(grid.surface_id(v), Some(s));
            }
            // Samples lie on the asset's surface: a short ray back along the
            // normal hits this asset at the sample.
            let sr = samples.target_ranges[id as usize].clone();
            assert!(sr.end - sr.start > 1000);
            for k in sr.step_by(37) {
                let p = samples.points[k as usize];
                let n = samples.normals[k as usize];
                let hit = exact.cast(p + n * 0.01, -n, 0.05);
                assert!(
                    hit.is_some_and(|h| h.target_id == Some(id)),
                    "{name}/{}: sample {p} not on its surface",
                    a.name
                );
            }
        }
        // Determinism of the samples.
        assert_eq!(samples, SurfaceSamples::new(&scene, 400.0, 3));
        assert_ne!(samples.points, SurfaceSamples::new(&scene, 400.0, 4).points);
        // Obstacles are the floor only in these layouts.
        assert!(scene.assets.iter().all(|a| a.role == Role::Target));
    }
}

#[test]
fn voxel_ray_from_inside_an_obstacle_hits_at_zero() {
    let scene = scene("triangle");
    let grid = VoxelGrid::from_scene(&scene);
    let tank_centre = Vec3::new(0.0, 3.2, 1.0);
    let hit = grid.cast(tank_centre, Vec3::X, 3.0);
    assert!(hit.is_some_and(|h| h.distance_m == 0.0 && h.label == Label::target(0)));
}

/// The path index's windowed projection is the path's own, to the bit, on
/// random paths and windows (it only skips segments outside the window).
#[test]
fn the_indexed_windowed_projection_equals_the_full_walk_bit_for_bit() {
    use lhvp_world::{BasePath, PathIndex};
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for _ in 0..200 {
        let n = rng.random_range(2..40);
        let mut points_m = vec![[0.0, 0.0]];
        for _ in 1..n {
            let [x, y] = points_m[points_m.len() - 1];
            points_m.push([
                x + rng.random_range(-3.0..3.0),
                y + rng.random_range(0.1..3.0),
            ]);
        }
        let path = BasePath {
            name: "p".into(),
            points_m,
        };
        let index = PathIndex::new(&path);
        assert_eq!(index.length_m().to_bits(), path.length_m().to_bits());
        for _ in 0..50 {
            let (x, y) = (rng.random_range(-20.0..20.0), rng.random_range(-5.0..80.0));
            let from = rng.random_range(-2.0..path.length_m() + 2.0);
            let to = from + rng.random_range(0.0..3.0);
            let a = path.project_between(x, y, from, to);
            let b = index.project_between(x, y, from, to);
            assert_eq!(
                (a.0.to_bits(), a.1.to_bits()),
                (b.0.to_bits(), b.1.to_bits()),
                "{a:?} vs {b:?} for ({x}, {y}) in [{from}, {to}]"
            );
        }
    }
}
