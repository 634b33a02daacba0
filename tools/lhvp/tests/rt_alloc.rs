//! The real-clock tick never reaches the system allocator: `run_executor`
//! in this process, under the same global allocator as the `lhvp` binary
//! (the tick thread's pool in front of the system allocator),
//! with the mock base and mock arm as processes of their own over
//! iceoryx2, and a counting global allocator that counts on the tick
//! thread between the start and the end of each tick's work (the probe the
//! executor calls), for a whole patrol: wake-up, receive, validation, the
//! handoff, `Executor::tick`, publish, telemetry, the recording push, and
//! the brake at the end.
//!
//! The same patrol shows the tick makes no system call but its sleep, bar
//! iceoryx2 mapping a new peer's segment when one joins: the tick thread is
//! traced with strace, and the probe marks each tick's work
//! with two syscalls of its own (getpgid of two process ids that cannot
//! exist, one at the start, one at the end), so any other syscall between
//! a pair is one the tick made — a futex wait
//! of a contended lock, an I/O call, an mmap, a log line.
#[path = "../../../tests/support/counting_alloc.rs"]
mod counting_alloc;
#[path = "../../../tests/support/kid.rs"]
mod kid;
#[path = "../../../tests/support/skip.rs"]
mod skip;

use lhvp_runtime::ipc::{RealTime, RunConfig, Wakeup, run_executor};
use lhvp_runtime::monotonic_ns;
use lhvp_runtime::patrol::{Patrol, PatrolSpec};
use std::cell::Cell;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};

use kid::Kid;

use counting_alloc::{Counting, count, counting, reset};

thread_local! {
    static TICKS: Cell<u64> = const { Cell::new(0) };
}

/// Ticks begun, for the other threads: the mocks are started once the
/// first has (an atomic add on the tick: no allocation, no syscall).
static TICKS_BEGUN: AtomicU64 = AtomicU64::new(0);

/// As the `lhvp` binary has it: the tick thread's pool in front, then what
/// reaches the system allocator is counted.
#[global_allocator]
static GLOBAL: lhvp_tick_alloc::TickAlloc<Counting> = lhvp_tick_alloc::TickAlloc::new(Counting);

/// The marks: getpgid of a process id beyond any `pid_max` (2^22), which
/// the kernel answers with ESRCH, and strace shows with its argument.
const START: i32 = 2_000_000_001;
const END: i32 = 2_000_000_002;

fn mark(id: i32) {
    let _ = rustix::process::getpgid(rustix::process::Pid::from_raw(id));
}

fn probe(on: bool) {
    if on {
        TICKS.with(|t| t.set(t.get() + 1));
        TICKS_BEGUN.fetch_add(1, Ordering::Relaxed);
        mark(START);
    }
    counting(on);
    if !on {
        mark(END);
    }
}

/// strace attached to one thread, writing every syscall it makes to a file.
struct Trace {
    child: Child,
    file: std::path::PathBuf,
}

impl Trace {
    /// strace on thread `tid`; the reason when it cannot trace here (no
    /// strace, or no right to ptrace).
    fn attach(tid: i32, file: std::path::PathBuf) -> Result<Self, String> {
        skip::strace()?;
        // strace is this process's child, and may trace it even where
        // Yama allows tracing descendants only.
        let _ = rustix::process::set_ptracer(rustix::process::PTracer::Any);
        let mut child = Command::new("strace")
            .args(["-qq", "-o"])
            .arg(&file)
            .args(["-p", &tid.to_string()])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| format!("strace: {e}"))?;
        // Attached once the thread's syscalls show in the file (an end
        // mark, so nothing here opens a window).
        let t0 = std::time::Instant::now();
        while std::fs::metadata(&file).map_or(true, |m| m.len() == 0) {
            if let Ok(Some(status)) = child.try_wait() {
                let mut err = String::new();
                if let Some(mut e) = child.stderr.take() {
                    use std::io::Read;
                    let _ = e.read_to_string(&mut err);
                }
                return Err(format!(
                    "strace cannot trace here ({status}): {}",
                    err.trim()
                ));
            }
            assert!(
                t0.elapsed().as_secs() < 30,
                "strace never traced thread {tid}"
            );
            mark(END);
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        Ok(Self { child, file })
    }

    /// Detach; the number of marked windows, and the syscalls of each
    /// window that made any.
    fn finish(self) -> (u64, Vec<Vec<String>>) {
        if let Some(pid) = rustix::process::Pid::from_raw(self.child.id() as i32) {
            let _ = rustix::process::kill_process(pid, rustix::process::Signal::INT);
        }
        let o = self
            .child
            .wait_with_output()
            .unwrap_or_else(|e| panic!("{e}"));
        let text = std::fs::read_to_string(&self.file).unwrap_or_else(|e| panic!("{e}"));
        assert!(
            !text.is_empty(),
            "strace wrote nothing: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let (mut windows, mut inside, mut made) = (0, false, Vec::new());
        let mut this: Vec<String> = Vec::new();
        for line in text.lines() {
            if line.starts_with("---") || line.starts_with("+++") {
                continue;
            }
            let start = line.starts_with(&format!("getpgid({START})"));
            let end = line.starts_with(&format!("getpgid({END})"));
            match (start, end, inside) {
                (true, _, false) => inside = true,
                (_, true, true) => {
                    inside = false;
                    windows += 1;
                    if !this.is_empty() {
                        made.push(std::mem::take(&mut this));
                    }
                }
                (_, true, false) => {}
                _ if inside => this.push(line.to_string()),
                _ => {}
            }
        }
        let _ = std::fs::remove_file(&self.file);
        (windows, made)
    }
}

/// A syscall iceoryx2 makes when a peer's port appears: it opens and maps
/// the new connection's or data segment's shared memory (in /dev/shm,
/// non-blocking) on the port's next receive or send.
fn connecting(windows: &[String]) -> bool {
    let opens_ours = windows
        .iter()
        .filter(|l| l.starts_with("openat("))
        .all(|l| l.contains("\"/dev/shm/lhvp_"));
    opens_ours
        && windows.iter().all(|l| {
            let name = l.split('(').next().unwrap_or("");
            matches!(
                name,
                "openat" | "fcntl" | "newfstatat" | "fstat" | "mmap" | "munmap" | "close"
            )
        })
}

fn spawn(args: &[&str]) -> Kid {
    Kid::new(
        Command::new(env!("CARGO_BIN_EXE_lhvp"))
            .args(args)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot run lhvp: {e}")),
    )
}

#[test]
fn the_real_clock_tick_allocates_nothing_and_makes_no_syscall_but_connecting_over_a_patrol() {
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
    // The mocks join once the first tick has begun, so that their ports
    // always appear while the tick runs (in a fast build they were there
    // before it, in a slow one after): the probe counts the ticks.
    let (arm_args, base_args) = (
        [&["mock-arm"][..], &common]
            .concat()
            .iter()
            .map(|a| a.to_string())
            .collect::<Vec<_>>(),
        [&["mock-base"][..], &common]
            .concat()
            .iter()
            .map(|a| a.to_string())
            .collect::<Vec<_>>(),
    );
    let mocks = std::thread::spawn(move || {
        let t0 = std::time::Instant::now();
        while TICKS_BEGUN.load(Ordering::Relaxed) == 0 {
            assert!(t0.elapsed().as_secs() < 120, "the tick never began");
            std::thread::sleep(std::time::Duration::from_millis(10));
        }
        fn args(v: &[String]) -> Vec<&str> {
            v.iter().map(String::as_str).collect()
        }
        (spawn(&args(&arm_args)), spawn(&args(&base_args)))
    });
    let cfg = RunConfig {
        runtime: lhvp_runtime::summary::Runtime::Run,
        prefix: prefix.clone(),
        method: lhvp_plan::Method::Lhvp,
        exec: lhvp_exec::ExecConfig {
            camera_rate_hz: patrol.robot.camera_rate_hz,
            ..lhvp_exec::ExecConfig::default()
        },
        budget_fraction: None,
        out: out.clone(),
        start_ns: Some(start_ns),
        max_s: 60.0,
        realtime: RealTime::default(),
        wakeup: Wakeup::Sleep,
        ping: false,
        init_timeout_s: 20.0,
        max_tick_gap_ns: 250_000_000,
        inject_panic: None,
        tick_probe: Some(probe),
        // The Foxglove channels on, as a run has them: the recorder's
        // thread encodes them, and the tick still allocates nothing.
        foxglove: true,
        foxglove_live: None,
    };
    let stop = AtomicUsize::new(0);
    let trace = Trace::attach(
        rustix::thread::gettid().as_raw_nonzero().get(),
        std::env::temp_dir().join(format!("lhvp-rtalloc-{}.strace", std::process::id())),
    );
    // Without strace (or the right to trace), the allocations are still
    // counted; the syscall part is skipped, and says so.
    let trace = match trace {
        Ok(t) => Some(t),
        Err(why) => {
            assert!(skip::skipped(
                "the real-clock tick's syscall trace (rt_alloc)",
                Err(why)
            ));
            None
        }
    };
    reset();
    let r = run_executor(&patrol, &cfg, &stop, &mut |_, _| {});
    let traced = trace.map(Trace::finish);
    let (arm, base) = mocks
        .join()
        .unwrap_or_else(|_| panic!("spawning the mocks"));
    drop((arm, base));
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
    let Some((windows, syscalls)) = traced else {
        let _ = std::fs::remove_dir_all(&out);
        return;
    };
    let (connect, other): (Vec<_>, Vec<_>) = syscalls.iter().partition(|w| connecting(w));
    println!(
        "{windows} ticks traced: {} with syscalls, all iceoryx2 mapping a new peer's segment: {} syscalls in all",
        connect.len(),
        connect.iter().map(|w| w.len()).sum::<usize>()
    );
    assert!(windows + 10 >= ticks, "{windows} of {ticks} ticks traced");
    assert!(
        other.is_empty(),
        "syscalls on the real-clock tick: {:?}",
        &other[..other.len().min(5)]
    );
    // A connection for each port that appeared: the arm's joint state and
    // its setpoint subscriber, the base's odometry (a few ticks each).
    assert!(
        !connect.is_empty() && connect.len() <= 12,
        "{} ticks connecting: {connect:?}",
        connect.len()
    );
    let _ = std::fs::remove_dir_all(&out);
}
