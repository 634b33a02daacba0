//! A ray file cast against a scene's grid, for a profiler (the timed,
//! checked figures are `lhvp bench raycast`'s):
//! `valgrind --tool=callgrind --toggle-collect='*cast_all*' cast_rays triangle tri-zig.rays`.

use std::time::Instant;

#[inline(never)]
fn cast_all(grid: &lhvp_world::VoxelGrid, rays: &[lhvp_world::Ray], max_m: f32) -> usize {
    rays.iter()
        .filter(|r| grid.cast(r.origin, r.dir, max_m).is_some())
        .count()
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let (Some(scene), Some(file)) = (args.get(1), args.get(2)) else {
        eprintln!("usage: cast_rays SCENE RAYS [MAX_RANGE_M] [PASSES]");
        std::process::exit(2);
    };
    let max_m: f32 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(3.0);
    let passes: usize = args.get(4).and_then(|s| s.parse().ok()).unwrap_or(1);
    let w = lhvp_benches::World::load(scene);
    let bytes = std::fs::read(file).unwrap_or_else(|e| panic!("{file}: {e}"));
    let rays = lhvp_world::decode_rays(&bytes).unwrap_or_else(|e| panic!("{file}: {e}"));
    for _ in 0..passes {
        let t = Instant::now();
        let hits = cast_all(&w.grid, &rays, max_m);
        let s = t.elapsed().as_secs_f64();
        println!(
            "{} rays, {hits} hits, {:.3e} rays/s",
            rays.len(),
            rays.len() as f64 / s
        );
    }
}
