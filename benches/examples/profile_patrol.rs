//! One scene's patrols planned a few times over, for a profiler:
//! `perf record cargo run --release -p lhvp-benches --example profile_patrol -- triangle zigzag 3`
//! (greedy `lhvp`; a fourth argument names another method, e.g. `lhvp-lookahead`).

use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let scene = args.get(1).map_or("triangle", String::as_str);
    let path = args.get(2).map_or("zigzag", String::as_str);
    let times: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(3);
    let method = match args.get(4) {
        Some(name) => {
            lhvp_plan::Method::from_name(name).unwrap_or_else(|| panic!("no method {name}"))
        }
        None => lhvp_plan::Method::Lhvp,
    };
    let w = lhvp_benches::World::load(scene);
    for _ in 0..times {
        let t = Instant::now();
        let (_, poses, plan) = w.patrol(path, method);
        println!(
            "{scene}/{path}: {} steps in {:.1} ms per step, planned coverage {:.3}",
            poses.len() - 1,
            1e3 * t.elapsed().as_secs_f64() / (poses.len() - 1) as f64,
            plan.coverage()
        );
    }
}
