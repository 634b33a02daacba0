//! The real-clock tick never reaches the system allocator: `run_executor`
//! in this process, under the same global allocator as the `lhvp` binary
//! (the tick thread's pool in front of the system allocator),
//! with the mock base and mock arm as processes of their own over
//! iceoryx2, and a counting global allocator that counts on the tick
//! thread between the start and the end of each tick's work (the probe the
//! executor calls), for a whole patrol: wake-up, receive, validation, the
//! handoff, `Executor::tick`, publish, telemetry, the recording push, and
//! the brake at the end.
#[path = "../../../tests/support/counting_alloc.rs"]
mod counting_alloc;

use lhvp_exec::ipc::{RealTime, RunConfig, Wakeup, run_executor};
use lhvp_exec::sim::{Patrol, PatrolSpec};
use lhvp_msgs::monotonic_ns;
use std::cell::Cell;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::AtomicUsize;

use counting_alloc::{Counting, count, counting, reset};

thread_local! {
    static TICKS: Cell<u64> = const { Cell::new(0) };
}

/// As the `lhvp` binary has it: the tick thread's pool in front, then what
/// reaches the system allocator is counted.
#[global_allocator]
static GLOBAL: lhvp_exec::tick_alloc::TickAlloc<Counting> =
    lhvp_exec::tick_alloc::TickAlloc::new(Counting);

fn probe(on: bool) {
    if on {
        TICKS.with(|t| t.set(t.get() + 1));
    }
    counting(on);
}

fn spawn(args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_lhvp"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot run lhvp: {e}"))
}

#[test]
fn the_real_clock_tick_allocates_nothing_over_a_patrol() {
    let prefix = format!("lhvp-t-rtalloc-{}", std::process::id());
    let out = std::env::temp_dir().join(format!("lhvp-rtalloc-{}", std::process::id()));
    let mut patrol = Patrol::load(&PatrolSpec {
        scene: "triangle".into(),
        path: "zigzag".into(),
        robot: None,
        planner: None,
    })
    .unwrap_or_else(|e| panic!("{e}"));
    patrol.params.max_candidates = 200;
    let steps = 4.0;
    patrol.path = patrol.path.truncated(steps * patrol.params.spacing_m());
    let start_ns = monotonic_ns() + 1_500_000_000;
    let start = start_ns.to_string();
    let common = [
        "--steps",
        "4",
        "--candidates",
        "200",
        "--prefix",
        &prefix,
        "--start-ns",
        &start,
    ];
    let mut arm = spawn(&[&["mock-arm"][..], &common].concat());
    let mut base = spawn(&[&["mock-base"][..], &common].concat());
    let cfg = RunConfig {
        prefix: prefix.clone(),
        method: lhvp_plan::Method::Lhvp,
        exec: lhvp_exec::ExecConfig {
            camera_rate_hz: patrol.robot.camera_rate_hz,
            ..lhvp_exec::ExecConfig::default()
        },
        budget_fraction: 0.2,
        out: out.clone(),
        start_ns: Some(start_ns),
        max_s: 60.0,
        realtime: RealTime::default(),
        wakeup: Wakeup::Sleep,
        ping: false,
        init_timeout_s: 20.0,
        inject_panic: None,
        tick_probe: Some(probe),
    };
    let stop = AtomicUsize::new(0);
    reset();
    let r = run_executor(&patrol, &cfg, &stop, &mut |_| {});
    for c in [&mut arm, &mut base] {
        let _ = c.kill();
        let _ = c.wait();
    }
    let (summary, lat) = r.unwrap_or_else(|e| panic!("{e}"));
    let ticks = TICKS.with(|t| t.get());
    let allocs = count();
    println!(
        "{ticks} real-clock ticks ({}), {} views due: {allocs} allocations on the tick",
        lat.stop_cause, summary.views.due
    );
    assert_eq!(lat.exit_code, 0, "{}", lat.stop_cause);
    assert!(ticks > 2000, "{ticks} ticks");
    assert!(summary.views.due >= 3, "the patrol's views fell due");
    assert_eq!(allocs, 0, "system allocations on the real-clock tick");
    assert_eq!(lat.tick_alloc_fallbacks, 0);
    let _ = std::fs::remove_dir_all(&out);
}
