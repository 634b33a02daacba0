//! The tick allocates nothing: a counting global allocator around every
//! `Core::tick` call, in steady state and across a trajectory switch and a
//! hold.
// A global allocator needs `unsafe impl GlobalAlloc`; it only forwards to the
// system allocator and counts.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use lhvp_exec::{Core, ExecConfig, Mode, TickInput};
use lhvp_hw::{
    ArmDriver, BaseFault, MockArm, MockArmConfig, MockBase, MockBaseConfig, OdometrySource, TimeNs,
};
use lhvp_kin::{JointDynamics, JointLimits, JointVec};
use lhvp_motion::MotionGenerator;
use lhvp_world::BasePath;

struct Counting;

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<u64> = const { Cell::new(0) };
}

// SAFETY: every call is forwarded unchanged to `System`; the thread-locals
// are const-initialized `Cell`s without destructors, so touching them never
// allocates or re-enters the allocator.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.with(|c| c.get()) {
            COUNT.with(|n| n.set(n.get() + 1));
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        if COUNTING.with(|c| c.get()) {
            COUNT.with(|n| n.set(n.get() + 1));
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.with(|c| c.get()) {
            COUNT.with(|n| n.set(n.get() + 1));
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn counted<T>(f: impl FnOnce() -> T) -> (T, u64) {
    COUNT.with(|n| n.set(0));
    COUNTING.with(|c| c.set(true));
    let r = f();
    COUNTING.with(|c| c.set(false));
    (r, COUNT.with(|n| n.get()))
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
    // Ready, running with a target switch in mid-motion at tick 703, holding
    // at the end of the view, then holding on stale odometry.
    assert_eq!(modes, [Mode::Ready, Mode::Running, Mode::Holding]);
    assert_eq!(core.counters().adopted, 2, "{:?}", core.counters());
    assert!(core.counters().holding_ticks > 900);
    assert_eq!(allocations, 0, "{allocations} allocations in {ticks} ticks");
    // The counter works: an allocation inside `counted` is seen.
    let (_, n) = counted(|| std::hint::black_box(vec![1u8; 16]));
    assert!(n >= 1);
}
