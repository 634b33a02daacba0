//! How tight the IG bound is: per step of the triangle zig-zag, how many
//! candidates the best-bound-first scan must score exactly, and the bound
//! over the gain.

use lhvp_plan::IgWeighting;
use lhvp_plan::ig::{IgBound, IgScratch, IgWeights, marginal_ig};
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;

fn main() {
    let w = lhvp_benches::World::load("triangle");
    let (grid, bundle) = (&w.grid, &w.bundle);
    let (planner, poses, plan) = w.greedy_patrol("zigzag");
    let weights = IgWeights::new(grid, IgWeighting::Voxels);
    let mut bound = IgBound::new(grid, 1, 8);
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mut scratch = IgScratch::new(grid);
    let mut seen = planner.empty_seen();
    for (k, (base, prev)) in poses.iter().skip(1).zip(&plan.views).enumerate() {
        // What the plan's views saw before this step (not its transit frames).
        planner.observe(&poses[k], &prev.q, &mut seen);
        bound.update(&seen, &weights);
        let mut out = Vec::new();
        planner.candidates(base, &prev.q, 980, &mut rng, &mut || false, &mut out);
        let mut rows: Vec<(u64, u64)> = out
            .iter()
            .map(|c| {
                let ub = bound.bound(bundle, &weights, c.position(), c.rotation());
                let ig = marginal_ig(
                    grid,
                    bundle,
                    c.position(),
                    c.rotation(),
                    &seen,
                    &mut scratch,
                );
                (ub, ig as u64)
            })
            .collect();
        let best = rows.iter().map(|r| r.1).max().unwrap_or(0);
        let must = rows.iter().filter(|r| r.0 >= best).count();
        rows.sort();
        let ratio: f64 = rows
            .iter()
            .filter(|r| r.1 > 0)
            .map(|r| r.0 as f64 / r.1 as f64)
            .sum::<f64>()
            / rows.iter().filter(|r| r.1 > 0).count().max(1) as f64;
        let zero = rows.iter().filter(|r| r.1 == 0).count();
        let zero_ub0 = rows.iter().filter(|r| r.0 == 0).count();
        println!(
            "step {k:2}: {} cands, best {best}, must score {must}, mean ub/ig {ratio:.2}, ig=0: {zero} (ub=0: {zero_ub0}), max ub {}",
            out.len(),
            rows.iter().map(|r| r.0).max().unwrap_or(0)
        );
    }
}
