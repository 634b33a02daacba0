//! The tick allocates nothing: a counting global allocator (counting on the
//! tick thread only) around every `Core::tick` call, in steady state and
//! across a trajectory switch and a hold; and around the whole tick-thread
//! side of a patrol (handoff, `Executor::tick`, request, recording push)
//! while the planner worker plans on its own thread.
#[path = "../../../tests/support/counting_alloc.rs"]
mod counting_alloc;

use lhvp_exec::{Core, ExecConfig, Mode, TickInput};
use lhvp_hw::{
    ArmDriver, BaseFault, MockArm, MockArmConfig, MockBase, MockBaseConfig, OdometrySource, TimeNs,
};
use lhvp_kin::{JointDynamics, JointLimits, JointVec};
use lhvp_motion::MotionGenerator;
use lhvp_world::BasePath;

use counting_alloc::{Counting, count, counting, reset};

#[global_allocator]
static GLOBAL: Counting = Counting;

fn counted<T>(f: impl FnOnce() -> T) -> (T, u64) {
    reset();
    counting(true);
    let r = f();
    counting(false);
    (r, count())
}

#[test]
fn steady_state_ticks_allocate_nothing() {
    let d = JointDynamics {
        max_velocity: 1.0,
        max_acceleration: 2.0,
        max_jerk: 10.0,
    };
    let limits = vec![
        JointLimits {
            lower: -3.0,
            upper: 3.0,
            dynamics: d
        };
        6
    ];
    let cfg = ExecConfig::default();
    let mut core = Core::new(cfg, &limits, 20.0);
    let path = BasePath {
        name: "p".into(),
        points_m: vec![[0.0, 0.0], [20.0, 0.0]],
    };
    let mut base = MockBase::new(path, MockBaseConfig::default());
    let q0 = JointVec::from_slice(&[0.1, -0.2, 0.3, 0.0, 0.5, -0.5]).unwrap_or(JointVec::zeros(6));
    let mut arm = MockArm::new(&limits, q0, MockArmConfig::default());
    let mut motion = MotionGenerator::new(&limits);
    let period = cfg.period_ns();
    let mut allocations = 0;
    let mut ticks = 0;
    let mut modes = Vec::new();
    for k in 0..3000u64 {
        let now = TimeNs(k * period);
        if k == 2000 {
            base.inject(now, BaseFault::Stale);
        }
        let input = TickInput {
            now,
            odom: base.poll(now),
            joints: arm.poll(now),
            driver_dead: false,
            base_dead: false,
            stop: false,
        };
        // Off the tick: plan the next view now and then.
        if k == 10 || k == 700 {
            let at = core.next_tick() + 3;
            let from = core.setpoint_at(at);
            let target = if k == 10 {
                [0.9, 0.4, -0.6, 0.8, -0.4, 0.4]
            } else {
                [0.0; 6]
            };
            let slot = core.next_slot();
            motion
                .plan_into(&from, &JointVec::from_slice(&target).unwrap_or(q0), slot)
                .unwrap_or_else(|e| panic!("{e}"));
            core.adopt_at(at);
        }
        let (out, n) = counted(|| core.tick(&input));
        if k >= 5 {
            allocations += n;
            ticks += 1;
        }
        if modes.last() != Some(&out.mode) {
            modes.push(out.mode);
        }
        if out.publish {
            arm.send(now, &out.setpoint);
        }
    }
    // Ready, running with a target switch in mid-motion at tick 703, resting
    // at the view, then holding on stale odometry.
    assert_eq!(modes, [Mode::Ready, Mode::Running, Mode::Holding]);
    assert_eq!(core.counters().adopted, 2, "{:?}", core.counters());
    assert!(core.counters().holding_ticks > 900);
    assert_eq!(allocations, 0, "{allocations} allocations in {ticks} ticks");
    // The counter works: an allocation inside `counted` is seen.
    let (_, n) = counted(|| std::hint::black_box(vec![1u8; 16]));
    assert!(n >= 1);
}

#[test]
fn the_tick_thread_of_a_patrol_allocates_nothing_while_the_worker_plans() {
    patrol_ticks_allocate_nothing(None);
}

#[test]
fn the_tick_thread_allocates_nothing_with_pass_through_views() {
    let passed = patrol_ticks_allocate_nothing(Some(lhvp_plan::PassThrough {
        max_speed_mps: 0.2,
        max_rate_radps: 0.5,
    }));
    assert!(passed >= 3, "{passed} motions passed through their views");
}

/// Six steps of a patrol, the tick counted for allocations; the motions
/// the worker planned that pass through their views.
fn patrol_ticks_allocate_nothing(pass: Option<lhvp_plan::PassThrough>) -> usize {
    use lhvp_exec::worker::{Budget, WorkerJob, handoff, run_worker};
    use lhvp_exec::{Executor, Trigger};
    use lhvp_record::record::TickRecord;
    use lhvp_runtime::patrol::{Patrol, PatrolSpec};
    use std::sync::atomic::{AtomicBool, Ordering};

    let mut patrol = Patrol::load(&PatrolSpec {
        scene: "triangle".into(),
        path: "zigzag".into(),
        ..PatrolSpec::default()
    })
    .unwrap_or_else(|e| panic!("{e}"));
    patrol.params.max_candidates = 120;
    patrol.params.pass_through = pass;
    let mut params = patrol.params;
    params.reach_time_s = Some(1.6);
    params.jerk_limited_reach = true;
    let planner = patrol.planner(params).unwrap_or_else(|e| panic!("{e}"));
    let poses = planner
        .poses(&patrol.path)
        .unwrap_or_else(|e| panic!("{e}"));
    let spacing = params.spacing_m();
    let pose_s: Vec<f64> = (0..poses.len()).map(|k| k as f64 * spacing).collect();
    let cfg = ExecConfig::default();
    let limits = patrol.robot.robot.limits.clone();
    let budget_ticks = 200;
    let mut exec = Executor::new(
        cfg,
        &limits,
        6.0,
        patrol.path.clone(),
        pose_s.clone(),
        budget_ticks,
    );
    let mut base = MockBase::new(patrol.path.clone(), MockBaseConfig::default());
    let mut arm = MockArm::new(&limits, patrol.q_start, MockArmConfig::default());
    let (mut tick_side, worker_side) = handoff(3, 1.0 / cfg.tick_hz, 6.0);
    let (mut rec_tx, mut rec_rx) = rtrb::RingBuffer::<TickRecord>::new(64);
    let (log_tx, log_rx) = std::sync::mpsc::channel();
    let stop = AtomicBool::new(false);
    let period = cfg.period_ns();
    let (mut allocations, mut ticks, mut views) = (0u64, 0u64, 0u64);
    std::thread::scope(|s| {
        let job = WorkerJob {
            planner: &planner,
            method: lhvp_plan::Method::Lhvp,
            path: &patrol.path,
            poses: &poses,
            limits: &limits,
            budget: Budget::Work,
            seen: None,
            boundary_reach_s: Some(1.6),
            budget_ticks,
            pose_s: &pose_s,
            threads: 1,
            clock: lhvp_runtime::clock::WORKER_CLOCK,
        };
        s.spawn(|| run_worker(job, worker_side, log_tx, &stop));
        for k in 0..6000u64 {
            let now = TimeNs(k * period);
            while exec.plan_due() && !tick_side.ready() {
                std::thread::sleep(std::time::Duration::from_micros(50));
            }
            let input = TickInput {
                now,
                odom: base.poll(now),
                joints: arm.poll(now),
                driver_dead: false,
                base_dead: false,
                stop: false,
            };
            let (out, n) = counted(|| {
                let (out, delivered) = tick_side.exchange(&mut exec, &input);
                let _ = rec_tx.push(TickRecord {
                    input,
                    delivered,
                    output: out,
                });
                out
            });
            allocations += n;
            ticks += 1;
            views += (out.trigger == Trigger::View) as u64;
            if out.core.publish {
                arm.send(now, &out.core.setpoint);
            }
            while rec_rx.pop().is_ok() {}
        }
        stop.store(true, Ordering::Release);
    });
    let logs: Vec<_> = log_rx.try_iter().collect();
    let plans = logs.len();
    // 12 s of patrol: six steps planned, adopted and viewed.
    assert!(plans >= 6, "{plans} plans");
    assert!(
        exec.core().counters().adopted >= 5,
        "{:?}",
        exec.core().counters()
    );
    assert!(views >= 5, "{views} views");
    assert_eq!(allocations, 0, "{allocations} allocations in {ticks} ticks");
    logs.iter().filter(|l| l.passes_through()).count()
}
