//! One planning step at M = 980 (target: within 250 ms, so a window of
//! views fits a 1 s step budget), measured on every step of the triangle
//! zig-zag, and criterion on one step from a fixed state.

use std::time::Instant;

use criterion::{Criterion, criterion_group, criterion_main};
use lhvp_benches::{World, median_p99};
use lhvp_plan::{MeasuredState, Method, Planner, PlannerParams};

fn bench(c: &mut Criterion) {
    let w = World::load("triangle");
    let params = PlannerParams {
        window: 1,
        ..w.params()
    };
    let planner = Planner::new(&w.robot.robot, &w.grid, &w.collider, &w.bundle, params)
        .unwrap_or_else(|e| panic!("{e}"));
    let (scene, robot) = (&w.scene, &w.robot);
    let path = scene.path("zigzag").unwrap_or_else(|| panic!("no zigzag"));
    let poses = planner.poses(path).unwrap_or_else(|e| panic!("{e}"));
    let q0 = robot
        .robot
        .pose("ready")
        .unwrap_or_else(|| panic!("no ready pose"));

    // The figure: every step of a full greedy patrol.
    let mut times = Vec::new();
    let mut last = Instant::now();
    let plan = planner.plan_path(
        Method::Lhvp,
        &poses,
        &q0,
        planner.empty_seen(),
        &mut || false,
        &mut |v| {
            let ms = last.elapsed().as_secs_f64() * 1e3;
            if v.step > 0 {
                times.push(ms);
            }
            last = Instant::now();
        },
    );
    let plan = plan.unwrap_or_else(|e| panic!("{e}"));
    let kept: Vec<f64> = plan.views[1..]
        .iter()
        .map(|v| v.counts.kept as f64)
        .collect();
    let (med, p99) = median_p99(times.clone());
    let max = times.iter().copied().fold(0.0, f64::max);
    let (kept_med, _) = median_p99(kept);
    println!(
        "FIGURE plan_step_m980: median {med:.1} ms, p99 {p99:.1} ms, max {max:.1} ms over {} steps of triangle/zigzag (median {kept_med} candidates survive the filters)",
        times.len()
    );

    let state = MeasuredState {
        base: poses[5],
        q: plan.views[5].q,
        progress_m: None,
        next_step: None,
        reach_time_s: None,
    };
    let seen = plan
        .views
        .iter()
        .take(6)
        .fold(planner.empty_seen(), |s, _| s);
    let mut g = c.benchmark_group("plan");
    g.sample_size(10);
    g.bench_function("one_step_m980", |b| {
        b.iter(|| planner.plan_window(Method::Lhvp, path, &poses, &state, &seen, &mut || false))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
