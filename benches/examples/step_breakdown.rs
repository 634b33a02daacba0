//! Where one planning step's time goes: candidate sampling and filtering
//! versus information gain, over every step of the triangle zig-zag.

use std::time::Instant;

use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;

fn main() {
    let w = lhvp_benches::World::load("triangle");
    let (grid, bundle) = (&w.grid, &w.bundle);
    let (planner, poses, plan) = w.greedy_patrol("zigzag");
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mut scratch = lhvp_plan::IgScratch::new(grid);
    let seen = planner.empty_seen();
    let (mut t_cand, mut t_ig, mut n) = (0.0, 0.0, 0);
    for (base, prev) in poses.iter().skip(1).zip(&plan.views) {
        let mut out = Vec::new();
        let t0 = Instant::now();
        planner.candidates(base, &prev.q, 980, &mut rng, &mut || false, &mut out);
        t_cand += t0.elapsed().as_secs_f64();
        let t1 = Instant::now();
        for c in &out {
            lhvp_plan::ig::marginal_ig(
                grid,
                bundle,
                c.position(),
                c.rotation(),
                &seen,
                &mut scratch,
            );
        }
        t_ig += t1.elapsed().as_secs_f64();
        n += out.len();
    }
    let steps = (poses.len() - 1) as f64;
    println!(
        "per step: candidates+filters {:.1} ms, IG {:.1} ms ({:.0} survivors, {:.2} ms each)",
        1e3 * t_cand / steps,
        1e3 * t_ig / steps,
        n as f64 / steps,
        1e3 * t_ig / n as f64
    );
}
