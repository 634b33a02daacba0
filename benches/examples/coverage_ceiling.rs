//! What any planner could see along a patrol, in the planner's voxel
//! model: from base poses every fifth of a step along the path, every
//! camera pose of configurations drawn over each joint's whole range
//! (camera free, in the elevation band, arm clear), unioned. A ceiling on
//! the coverage of any plan whose camera stays on the path's base poses,
//! beside what greedy's own candidates of each step see together (from
//! where its view before left the arm) and greedy's own planned coverage,
//! in the same model:
//! `cargo run --release -p lhvp-benches --example coverage_ceiling -- triangle zigzag 3000`.

use lhvp_plan::ig::{IgScratch, marginal_ig};
use lhvp_plan::{Planner, PlannerParams, SeenSet};
use lhvp_world::Pose2;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;
use rayon::prelude::*;

/// The mean over targets of the share of each one's surface voxels in `seen`, %.
fn per_target(w: &lhvp_benches::World, seen: &SeenSet) -> f64 {
    let n = w.grid.target_count();
    let sum: f64 = (0..n)
        .map(|t| seen.share_of(w.grid.target_surface(t as u16)))
        .sum();
    100.0 * sum / n as f64
}

/// The surface ids that `planner`'s candidates for base pose `base`, `n`
/// drawn from the arm at `q` with `seed`, see (each once or more).
fn seen_from(
    w: &lhvp_benches::World,
    planner: &Planner<'_>,
    (base, q): (&Pose2, &lhvp_kin::JointVec),
    n: usize,
    seed: u64,
) -> Vec<u32> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut cands = Vec::new();
    planner.candidates(base, q, n, &mut rng, &mut || false, &mut cands);
    let empty = planner.empty_seen();
    let mut scratch = IgScratch::new(&w.grid);
    let mut ids = Vec::new();
    for c in &cands {
        marginal_ig(
            &w.grid,
            &w.bundle,
            c.position(),
            c.rotation(),
            &empty,
            &mut scratch,
        );
        ids.extend_from_slice(scratch.new_ids());
    }
    ids
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let scene = args.get(1).map_or("triangle", String::as_str);
    let path = args.get(2).map_or("zigzag", String::as_str);
    let per_pose: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(3000);
    let w = lhvp_benches::World::load(scene);
    let (greedy_planner, poses, plan) = w.greedy_patrol(path);
    let wide = Planner::new(
        &w.robot.robot,
        &w.grid,
        &w.collider,
        &w.bundle,
        PlannerParams {
            t_step_s: 60.0,
            ..w.params()
        },
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let q0 = w.robot.robot.pose("ready").unwrap_or_else(|| panic!());
    let mut bases = Vec::new();
    for pair in poses.windows(2) {
        // The turn between the two poses, the short way round.
        let dyaw = (pair[1].yaw_rad - pair[0].yaw_rad + std::f64::consts::PI)
            .rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI;
        for k in 0..5 {
            let s = k as f64 / 5.0;
            bases.push(Pose2 {
                x_m: pair[0].x_m + s * (pair[1].x_m - pair[0].x_m),
                y_m: pair[0].y_m + s * (pair[1].y_m - pair[0].y_m),
                yaw_rad: pair[0].yaw_rad + s * dyaw,
            });
        }
    }
    bases.extend(poses.last().copied());
    let sets: Vec<Vec<u32>> = bases
        .par_iter()
        .enumerate()
        .map(|(i, base)| seen_from(&w, &wide, (base, &q0), per_pose, i as u64))
        .collect();
    let mut all = greedy_planner.empty_seen();
    for s in &sets {
        for &id in s {
            all.insert(id);
        }
    }
    // Within reach: what the candidates of each of greedy's steps, drawn
    // from where its view before left the arm, see together.
    let reach_sets: Vec<Vec<u32>> = (1..poses.len())
        .into_par_iter()
        .map(|i| {
            let from = (&poses[i], &plan.views[i - 1].q);
            seen_from(&w, &greedy_planner, from, per_pose, i as u64)
        })
        .collect();
    let mut in_reach = greedy_planner.empty_seen();
    for &id in reach_sets
        .iter()
        .flatten()
        .chain(plan.seen.iter().collect::<Vec<_>>().iter())
    {
        in_reach.insert(id);
    }
    let total = w.grid.surface_count() as f64;
    println!(
        "{scene}/{path}: {} base poses, {per_pose} draws each; ceiling {:.1} % of voxels, {:.1} % mean over targets; greedy's plan {:.1} % / {:.1} %",
        bases.len(),
        100.0 * all.len() as f64 / total,
        per_target(&w, &all),
        100.0 * plan.coverage(),
        per_target(&w, &plan.seen),
    );
    println!(
        "  within each greedy step's reach (its candidates from where its view before left the arm, with its plan): {:.1} % mean over targets",
        per_target(&w, &in_reach)
    );
    for t in w.scene.targets() {
        let r = w.grid.target_surface(t.target_id.unwrap_or(0));
        let of = |s: &SeenSet| 100.0 * s.share_of(r.clone());
        println!(
            "  {}: ceiling {:.1} %, within reach {:.1} %, greedy {:.1} %",
            t.name,
            of(&all),
            of(&in_reach),
            of(&plan.seen)
        );
    }
}
