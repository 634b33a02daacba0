//! FK, Jacobian and IK of the Spot arm. Prints the IK median from a nearby
//! seed (target: under 20 µs).

use std::hint::black_box;
use std::time::Instant;

use criterion::{Criterion, criterion_group, criterion_main};
use lhvp_benches::{median_p99, random_configs};
use lhvp_kin::{IkParams, Iso3, JointVec};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;

fn fixtures() -> (lhvp_kin::Robot, Vec<(Iso3, JointVec)>) {
    let robot = match lhvp_io::load_robot(None) {
        Ok(r) => r.robot,
        Err(e) => panic!("{e}"),
    };
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let cases = random_configs(&robot, 1000, &mut rng)
        .into_iter()
        .map(|q| {
            let target = robot.chain.fk(&q);
            let mut seed = q;
            for i in 0..robot.dof() {
                seed[i] = robot.limits[i].clamp(q[i] + rng.random_range(-0.1..0.1));
            }
            (target, seed)
        })
        .collect();
    (robot, cases)
}

fn bench(c: &mut Criterion) {
    let (robot, cases) = fixtures();
    let params = IkParams::default();

    // The figure: per-solve wall time over every case, and how many converge.
    let mut times = Vec::with_capacity(cases.len() * 5);
    let mut iterations = Vec::new();
    let mut failures = 0;
    for _ in 0..5 {
        for (target, seed) in &cases {
            let t0 = Instant::now();
            let r = robot
                .ik()
                .solve(black_box(target), black_box(seed), &params);
            times.push(t0.elapsed().as_secs_f64() * 1e6);
            match r {
                Ok(s) => iterations.push(s.iterations as f64),
                Err(_) => failures += 1,
            }
        }
    }
    let (med, p99) = median_p99(times);
    let (it_med, it_p99) = median_p99(iterations);
    println!(
        "FIGURE ik_nearby_seed: median {med:.2} us, p99 {p99:.2} us over {} solves (seed within 0.1 rad); iterations median {it_med}, p99 {it_p99}; {failures} did not converge",
        cases.len() * 5
    );

    let q = cases[0].1;
    c.bench_function("fk_tip", |b| b.iter(|| robot.chain.fk(black_box(&q))));
    c.bench_function("fk_jacobian", |b| {
        b.iter(|| robot.chain.jacobian(black_box(&q)))
    });
    c.bench_function("fk_all_links", |b| {
        b.iter(|| robot.chain.link_poses(black_box(&q)))
    });
    let mut k = 0;
    c.bench_function("ik_nearby_seed", |b| {
        b.iter(|| {
            k = (k + 1) % cases.len();
            let (target, seed) = &cases[k];
            robot
                .ik()
                .solve(black_box(target), black_box(seed), &params)
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
