//! The indexed inside test of a closed part against the brute-force one.

use glam::{Quat, Vec3};
use lhvp_world::assets::ProceduralKind;
use lhvp_world::math::Pose;
use lhvp_world::samples::{ContainsIndex, part_contains};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The indexed inside test answers as the brute-force one, point for
/// point: on every part of every procedural asset, scaled and placed at a
/// random yaw and tilt, at random points in and around each part's bounds,
/// and just above its vertices, which lie on the cells' edges.
#[test]
fn the_indexed_inside_test_agrees_with_the_brute_force_one() {
    let mut rng = ChaCha8Rng::seed_from_u64(23);
    let (mut checked, mut inside) = (0, 0);
    for (name, kind) in ProceduralKind::ALL {
        for placed in 0..3 {
            let yaw = rng.random_range(0.0..std::f32::consts::TAU);
            let tilt = if placed == 2 { 0.3 } else { 0.0 };
            let pose = Pose::from_parts(
                Vec3::new(
                    rng.random_range(-5.0..5.0),
                    rng.random_range(-5.0..5.0),
                    0.0,
                ),
                Quat::from_rotation_z(yaw) * Quat::from_rotation_x(tilt),
            );
            let scale = Vec3::new(1.0 + placed as f32, 1.5, 0.8 + 0.4 * placed as f32);
            for part in kind.parts().iter().map(|p| p.transformed(scale, &pose)) {
                let index = ContainsIndex::new(&part);
                let b = part.aabb();
                let pad = Vec3::splat(0.1);
                let (lo, hi) = (b.min - pad, b.max + pad);
                let mut points: Vec<Vec3> = (0..200)
                    .map(|_| {
                        Vec3::new(
                            rng.random_range(lo.x..=hi.x),
                            rng.random_range(lo.y..=hi.y),
                            rng.random_range(lo.z..=hi.z),
                        )
                    })
                    .collect();
                points.extend(
                    part.vertices
                        .iter()
                        .take(100)
                        .map(|v| *v + Vec3::new(0.0, 0.0, 1e-3)),
                );
                for p in points {
                    let want = part_contains(&part, p);
                    assert_eq!(index.contains(p), want, "{name} placed {placed} at {p}");
                    checked += 1;
                    inside += want as usize;
                }
            }
        }
    }
    // Both answers were exercised.
    assert!(
        inside > checked / 20 && inside < checked,
        "{inside} of {checked} inside"
    );
}

/// Both inside tests against geometry whose inside is known: the unit box
/// and the unit cylinder, scaled and placed at random, at random points at
/// least 1 cm from every face (the cylinder's 32-gon lies within 3 mm of
/// its circle at the radii used).
#[test]
fn both_inside_tests_know_the_inside_of_a_box_and_a_cylinder() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut counts = [0usize; 2];
    for (kind, round) in [
        (ProceduralKind::Box, false),
        (ProceduralKind::Cylinder, true),
    ] {
        for _ in 0..5 {
            let pose = Pose::from_parts(
                Vec3::new(
                    rng.random_range(-5.0..5.0),
                    rng.random_range(-5.0..5.0),
                    0.2,
                ),
                Quat::from_rotation_z(rng.random_range(0.0..std::f32::consts::TAU))
                    * Quat::from_rotation_y(rng.random_range(-0.4..0.4)),
            );
            let scale = Vec3::new(
                rng.random_range(0.5..3.0),
                rng.random_range(0.5..3.0),
                rng.random_range(0.5..3.0),
            );
            let parts: Vec<_> = kind
                .parts()
                .iter()
                .map(|p| p.transformed(scale, &pose))
                .collect();
            let part = &parts[0];
            let index = ContainsIndex::new(part);
            for _ in 0..400 {
                // A point in the unit shape's frame, then placed.
                let l = Vec3::new(
                    rng.random_range(-0.8..0.8),
                    rng.random_range(-0.8..0.8),
                    rng.random_range(-0.3..1.3),
                );
                let margin = 0.01 / scale.min_element();
                let (inside, outside) = if round {
                    let r = l.truncate().length();
                    (
                        r < 0.5 - 0.006 - margin && l.z > margin && l.z < 1.0 - margin,
                        r > 0.5 + margin || l.z < -margin || l.z > 1.0 + margin,
                    )
                } else {
                    let d = (l - Vec3::new(0.0, 0.0, 0.5)).abs();
                    (
                        d.max_element() < 0.5 - margin,
                        d.max_element() > 0.5 + margin,
                    )
                };
                if !inside && !outside {
                    continue;
                }
                let p = pose.transform_point(l * scale);
                assert_eq!(part_contains(part, p), inside, "{kind:?} at {l} (local)");
                assert_eq!(
                    index.contains(p),
                    inside,
                    "{kind:?} at {l} (local), indexed"
                );
                counts[inside as usize] += 1;
            }
        }
    }
    assert!(
        counts[0] > 500 && counts[1] > 500,
        "{counts:?} outside, inside"
    );
}
