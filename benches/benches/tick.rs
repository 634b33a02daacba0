//! One tick — the core alone, and the whole `Executor::tick` — in steady
//! state (streaming a trajectory) and at a target switch (adopting the next
//! one). Prints the percentiles of the tick compute time over a run and
//! over a simulated patrol (target: p99.9 under 50 µs at 500 Hz).

use std::hint::black_box;
use std::time::Instant;

use criterion::{Criterion, criterion_group, criterion_main};
use lhvp_exec::{Core, ExecConfig, TickInput};
use lhvp_hw::{JointState, Odometry, TimeNs};
use lhvp_kin::JointVec;
use lhvp_motion::{MotionGenerator, SampledTrajectory};
use lhvp_world::Pose2;

fn inputs(k: u64, period: u64, q: JointVec) -> TickInput {
    let now = TimeNs(k * period);
    TickInput {
        now,
        odom: Some(Odometry {
            seq: k + 1,
            stamp: now,
            pose: Pose2 {
                x_m: 0.001 * k as f64,
                y_m: 0.0,
                yaw_rad: 0.0,
            },
            v_mps: 0.5,
            yaw_rate_rps: 0.0,
        }),
        joints: Some(JointState {
            seq: k + 1,
            stamp: now,
            q,
            qd: JointVec::zeros(q.len()),
        }),
        driver_dead: false,
        base_dead: false,
        stop: false,
    }
}

fn bench(c: &mut Criterion) {
    let w = lhvp_benches::World::load("triangle");
    let robot = &w.robot.robot;
    let cfg = ExecConfig::default();
    let period = cfg.period_ns();
    let q0 = robot
        .pose("ready")
        .unwrap_or_else(|| panic!("no ready pose"));
    let far = robot.pose("stow").unwrap_or(q0);
    let mut core = Core::new(cfg, &robot.limits, 30.0);
    let mut motion = MotionGenerator::new(&robot.limits);
    let mut k = 0u64;
    core.tick(&inputs(k, period, q0));
    k += 1;
    let from = core.setpoint_at(k);
    motion
        .plan_into(&from, &far, core.next_slot())
        .unwrap_or_else(|e| panic!("{e}"));
    core.adopt_at(k);

    // The figure: every tick of a stream with a target switch every 100 ticks.
    let mut times = Vec::with_capacity(20_000);
    let mut spare = SampledTrajectory::with_capacity(1.0 / cfg.tick_hz, 30.0);
    for n in 0..20_000u64 {
        if n % 100 == 50 {
            let at = core.next_tick() + 1;
            let from = core.setpoint_at(at);
            let target = if (n / 100).is_multiple_of(2) { q0 } else { far };
            motion
                .plan_into(&from, &target, &mut spare)
                .unwrap_or_else(|e| panic!("{e}"));
            std::mem::swap(core.next_slot(), &mut spare);
            core.adopt_at(at);
        }
        let inp = inputs(k, period, core.setpoint().q);
        let t0 = Instant::now();
        black_box(core.tick(black_box(&inp)));
        times.push(t0.elapsed().as_nanos() as f64 / 1e3);
        k += 1;
    }
    let adopted = core.counters().adopted;
    times.sort_by(f64::total_cmp);
    let pct = |p: f64| times[((times.len() as f64 * p) as usize).min(times.len() - 1)];
    println!(
        "FIGURE tick_compute: p50 {:.2} us, p99 {:.2} us, p99.9 {:.2} us, max {:.2} us over {} ticks ({adopted} target switches)",
        pct(0.5),
        pct(0.99),
        pct(0.999),
        times[times.len() - 1],
        times.len()
    );

    c.bench_function("tick_steady_state", |b| {
        b.iter(|| {
            let inp = inputs(k, period, core.setpoint().q);
            k += 1;
            core.tick(black_box(&inp))
        })
    });
    c.bench_function("tick_at_target_switch", |b| {
        b.iter_custom(|iters| {
            let mut total = std::time::Duration::ZERO;
            for _ in 0..iters {
                // Off the tick: the next trajectory, adopted at the next tick.
                let at = core.next_tick();
                let from = core.setpoint_at(at);
                let target = if at.is_multiple_of(2) { q0 } else { far };
                motion
                    .plan_into(&from, &target, &mut spare)
                    .unwrap_or_else(|e| panic!("{e}"));
                std::mem::swap(core.next_slot(), &mut spare);
                core.adopt_at(at);
                let inp = inputs(k, period, core.setpoint().q);
                k += 1;
                let t0 = Instant::now();
                black_box(core.tick(black_box(&inp)));
                total += t0.elapsed();
            }
            total
        })
    });
}

/// A straight patrol driven by hand, the plans answered at once off the
/// clock: for timing `Executor::tick` alone, in steady state and at the
/// tick that is handed a plan.
struct Patrol1d {
    exec: lhvp_exec::Executor,
    motion: MotionGenerator,
    period: u64,
    k: u64,
    q: JointVec,
    targets: [JointVec; 2],
    pending: Option<lhvp_exec::PlanResult>,
    spare: Option<lhvp_exec::PlanResult>,
}

impl Patrol1d {
    fn new(robot: &lhvp_kin::Robot, q0: JointVec, far: JointVec) -> Self {
        let cfg = ExecConfig::default();
        let path = lhvp_world::BasePath {
            name: "line".into(),
            points_m: vec![[0.0, 0.0], [100_000.0, 0.0]],
        };
        let pose_s: Vec<f64> = (0..100_000).map(|i| i as f64).collect();
        Self {
            exec: lhvp_exec::Executor::new(cfg, &robot.limits, 6.0, path, pose_s, 200),
            motion: MotionGenerator::new(&robot.limits),
            period: cfg.period_ns(),
            k: 0,
            q: q0,
            targets: [far, q0],
            pending: None,
            spare: Some(lhvp_exec::PlanResult::with_capacity(1.0 / cfg.tick_hz, 6.0)),
        }
    }

    /// One tick; returns its compute time and whether it was handed a plan.
    fn step(&mut self) -> (std::time::Duration, bool) {
        let mut inp = inputs(self.k, self.period, self.q);
        if let Some(o) = &mut inp.odom {
            o.pose.x_m = 0.5 * inp.now.secs();
        }
        let due = self
            .pending
            .as_ref()
            .is_some_and(|r| r.at_tick <= self.exec.core().next_tick());
        let mut handed = if due { self.pending.take() } else { None };
        let t0 = Instant::now();
        let out = black_box(self.exec.tick(black_box(&inp), handed.as_mut()));
        let dt = t0.elapsed();
        if let Some(r) = handed {
            self.spare = Some(r);
        }
        if out.core.publish {
            self.q = out.core.setpoint.q;
        }
        if let Some(req) = out.request
            && let Some(mut r) = self.spare.take()
        {
            let target = self.targets[(req.id % 2) as usize];
            r.request = req.id;
            r.at_tick = req.at_tick;
            r.step = req.step + 1;
            r.target = target;
            r.status = lhvp_exec::PlanStatus::Planned;
            if self
                .motion
                .plan_into(&req.start, &target, &mut r.traj)
                .is_err()
            {
                r.status = lhvp_exec::PlanStatus::MotionFailed;
            }
            self.pending = Some(r);
        }
        self.k += 1;
        (dt, due)
    }
}

fn executor_bench(c: &mut Criterion) {
    let w = lhvp_benches::World::load("triangle");
    let robot = &w.robot.robot;
    let q0 = robot
        .pose("ready")
        .unwrap_or_else(|| panic!("no ready pose"));
    let far = robot.pose("stow").unwrap_or(q0);
    let mut p = Patrol1d::new(robot, q0, far);
    // Into the patrol: a few plans adopted.
    for _ in 0..3000 {
        p.step();
    }
    assert!(p.exec.core().counters().adopted >= 1, "plans are adopted");
    c.bench_function("executor_tick_steady_state", |b| {
        b.iter_custom(|iters| {
            let mut total = std::time::Duration::ZERO;
            let mut n = 0;
            while n < iters {
                let (dt, handed) = p.step();
                if !handed {
                    total += dt;
                    n += 1;
                }
            }
            total
        })
    });
    c.bench_function("executor_tick_handed_a_plan", |b| {
        b.iter_custom(|iters| {
            let mut total = std::time::Duration::ZERO;
            let mut n = 0;
            while n < iters {
                let (dt, handed) = p.step();
                if handed {
                    total += dt;
                    n += 1;
                }
            }
            total
        })
    });
}

/// The whole executor tick (core, path tracking, handoff, view accounting)
/// over a full simulated patrol, with the planner worker and the recorder
/// busy on the other core.
fn patrol_figure(_c: &mut Criterion) {
    use lhvp_runtime::patrol::{Patrol, PatrolSpec};
    use lhvp_runtime::sim::{SimConfig, SimSinks, run_sim};
    let patrol = Patrol::load(&PatrolSpec {
        scene: "triangle".into(),
        path: "zigzag".into(),
        ..PatrolSpec::default()
    })
    .unwrap_or_else(|e| panic!("{e}"));
    let sinks = SimSinks {
        mcap: std::io::Cursor::new(Vec::new()),
        setpoints: None,
        camera_poses: None,
        metadata: Default::default(),
        start_unix_ns: 0,
        foxglove: None,
    };
    let run = run_sim(&patrol, &SimConfig::default(), sinks).unwrap_or_else(|e| panic!("{e}"));
    if let Some(p) = run.telemetry.tick_compute.percentiles() {
        println!(
            "FIGURE executor_tick_compute (sim patrol triangle/zigzag, 500 Hz): p50 {:.2} us, p99 {:.2} us, p99.9 {:.2} us, max {:.2} us over {} ticks, {} plans adopted",
            p.p50_us, p.p99_us, p.p999_us, p.max_us, p.count, run.core.adopted
        );
    }
    if let Some(p) = run.telemetry.planner.percentiles() {
        println!(
            "FIGURE planner_per_request (W = 3, M = 980, views and motion): p50 {:.1} ms, p99 {:.1} ms, max {:.1} ms over {} requests; budget {:.0} ms, {} over",
            p.p50_us / 1e3,
            p.p99_us / 1e3,
            p.max_us / 1e3,
            p.count,
            run.budget_s * 1e3,
            run.over_budget
        );
    }
}

criterion_group!(benches, bench, executor_bench, patrol_figure);
criterion_main!(benches);
