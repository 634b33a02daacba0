//! Hardware in the loop: the executor, the mock base and the mock arm as
//! three processes on iceoryx2, on the real clock.
//!
//! These tests share two cores with three busy processes each, so they run
//! one at a time (the `serial` lock), and they observe what happens on the
//! bus with a subscriber of their own (the `Watch`) and their own clock,
//! instead of sleeping for fixed times or trusting the figures the tools
//! under test report about themselves.

// A test reads as one story, from its setup to its last check.
#![allow(clippy::too_many_lines)]

#[path = "../../../tests/support/setpoint_check.rs"]
mod setpoint_check;

#[path = "../../../tests/support/kid.rs"]
mod kid;
#[path = "../../../tests/support/scratch.rs"]
mod scratch;
use scratch::Scratch;
#[path = "../../../tests/support/skip.rs"]
mod skip;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use kid::Kid;
use lhvp_msgs::{IpcError, JointSetpointMsg, JointStateMsg, OdometryMsg, StatusMsg};
use lhvp_runtime::bus::{NAMESPACE_ENV, Namespace};
use lhvp_runtime::supervise::{BusWatch, EXECUTOR, Observed, Procs};
use lhvp_runtime::{Bus, monotonic_ns};
use rustix::process::Signal;
use setpoint_check::{Sample, at_rest, check, parse_csv, spot_limits};

static SERIAL: Mutex<()> = Mutex::new(());

thread_local! {
    /// The iceoryx2 namespace of the test on this thread: by default one
    /// for this test binary, apart from the user's own runs and from every
    /// other test binary; a test that tampers with iceoryx2's shared state
    /// takes one of its own ([`own_namespace`]).
    static NS: std::cell::RefCell<String> =
        std::cell::RefCell::new(format!("hil-{}", std::process::id()));
}

/// The namespace of this thread's test.
fn ns() -> Namespace {
    NS.with(|n| Namespace::named(&n.borrow()))
        .unwrap_or_else(|e| panic!("{e}"))
}

/// Give this thread's test a namespace of its own, `hil-<pid>-<tag>`.
fn own_namespace(tag: &str) -> Namespace {
    NS.with(|n| *n.borrow_mut() = format!("hil-{}-{tag}", std::process::id()));
    ns()
}

/// Join the bus in this test's namespace.
fn bus(prefix: &str, role: &str) -> Result<Bus, IpcError> {
    Bus::join_in(&ns(), prefix, role)
}

/// The `lhvp` binary, in this test's namespace.
fn lhvp_cmd() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_lhvp"));
    c.env(NAMESPACE_ENV, ns().name().unwrap_or(""));
    c
}

/// One HIL test at a time.
fn serial() -> MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|p| p.into_inner())
}

fn lhvp(args: &[&str]) -> Output {
    lhvp_cmd()
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot run lhvp: {e}"))
}

fn spawn(args: &[&str]) -> Kid {
    Kid::new(
        lhvp_cmd()
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot run lhvp: {e}")),
    )
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("lhvp-hil-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn json(p: &Path) -> serde_json::Value {
    let t = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    serde_json::from_str(&t).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn signal(c: &Child, sig: Signal) {
    let pid = rustix::process::Pid::from_raw(c.id() as i32).unwrap_or_else(|| panic!("pid"));
    rustix::process::kill_process(pid, sig).unwrap_or_else(|e| panic!("{e}"));
}

/// Wait for `c` to exit, at most `limit`; kill it (and fail) after that.
fn wait_exit(c: Kid, limit: Duration, what: &str) -> Output {
    c.wait_for(limit, what)
}

fn hil(prefix: &str, out: &Path, extra: &[&str]) -> Output {
    let o = out.to_string_lossy().into_owned();
    let mut args = vec![
        "hil",
        "--scene",
        "triangle",
        "--path",
        "zigzag",
        "--steps",
        "2",
        "--candidates",
        "200",
        "--prefix",
        prefix,
        "--pixel-stride",
        "8",
        "--out",
        &o,
    ];
    args.extend_from_slice(extra);
    lhvp(&args)
}

/// What the test's own subscriber saw on the bus, each with the test's own
/// receive time (CLOCK_MONOTONIC, ns).
#[derive(Default)]
struct Seen {
    setpoints: Vec<(u64, JointSetpointMsg)>,
    status: Vec<(u64, StatusMsg)>,
    odometry: u64,
    joint_states: u64,
    /// When the last joint state was received.
    last_joint_state_ns: u64,
    /// The last joint state's own stamp (the arm's clock: CLOCK_MONOTONIC).
    last_joint_state_stamp_ns: u64,
}

impl Seen {
    /// The first Faulted status: its own stamp (the executor's tick time)
    /// and its fault code.
    fn first_fault(&self) -> Option<(u64, u8)> {
        self.status
            .iter()
            .find(|(_, m)| m.mode == 4)
            .map(|(_, m)| (m.stamp_ns, m.fault))
    }

    /// The setpoints the executor stamped at or after `stamp_ns` (its own
    /// tick times): one per tick, however late each reached the test.
    fn setpoints_from(&self, stamp_ns: u64) -> usize {
        self.setpoints
            .iter()
            .filter(|(_, m)| m.stamp_ns >= stamp_ns)
            .count()
    }
}

/// A run.toml for `lhvp run` whose driver-dead timeout, 5 s, is beyond
/// anything a loaded 2-core machine delays a process by: a DriverDead fault
/// stamped sooner than that after the arm's last joint state can only be
/// the liveness watch's (the driver's node gone), never the silence
/// timeout's. The test then decides which one acted from the two
/// processes' own stamps, with no wall-clock bound.
/// Its folder is removed when the returned file's guard drops.
fn liveness_config(tag: &str) -> Scratch {
    let d = Scratch::created(&format!("lhvp-hil-{}-{tag}-cfg", std::process::id()));
    std::fs::write(
        d.join("run.toml"),
        format!("[supervision]\ndriver_dead_ms = {LIVENESS_DEAD_MS}\n"),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    d.file("run.toml")
}

const LIVENESS_DEAD_MS: f64 = 5000.0;

/// The arm's driver left (killed or stopped by a signal): the executor
/// faulted DriverDead, by its liveness watch (stamped sooner after the
/// arm's last joint state than the silence timeout could fire), and then
/// braked for at most 1.1 s of ticks (v/a_max + 3·a_max/j_max for the
/// shoulder's limits, 550 ticks) plus a few held at rest. Returns the
/// fault's stamp.
fn assert_faulted_by_liveness(seen: &Seen, what: &str) -> u64 {
    let (at, fault) = seen
        .first_fault()
        .unwrap_or_else(|| panic!("{what}: no Faulted status"));
    assert_eq!(fault, 2, "{what}: the fault is DriverDead");
    assert!(
        seen.last_joint_state_stamp_ns > 0,
        "{what}: no joint state seen"
    );
    let silent_ms = at.saturating_sub(seen.last_joint_state_stamp_ns) as f64 / 1e6;
    println!(
        "{what}: Faulted {silent_ms:.1} ms (executor's stamp) after the arm's last joint state"
    );
    assert!(
        silent_ms < LIVENESS_DEAD_MS,
        "{what}: Faulted {silent_ms} ms after the last joint state: the silence timeout, not the liveness watch"
    );
    let brake = seen.setpoints_from(at);
    assert!(
        brake <= 560,
        "{what}: {brake} setpoints stamped after the fault"
    );
    at
}

/// A subscriber of the test's own on every service of a prefix, on its own
/// thread, polling every millisecond (the services buffer 64 samples): the
/// library's outside observer, recording everything into a [`Seen`].
struct Watch {
    seen: Arc<Mutex<Seen>>,
    watch: Option<BusWatch>,
}

impl Watch {
    fn new(prefix: &str) -> Self {
        let seen = Arc::new(Mutex::new(Seen::default()));
        let into = Arc::clone(&seen);
        let watch = BusWatch::start(ns(), prefix, "watch", Duration::from_millis(1), move |o| {
            let mut g = into.lock().unwrap_or_else(|p| p.into_inner());
            match o {
                Observed::Setpoint(t, m) => g.setpoints.push((t, m)),
                Observed::Status(t, m) => g.status.push((t, m)),
                Observed::Odometry(..) => g.odometry += 1,
                Observed::JointState(t, m) => {
                    g.joint_states += 1;
                    g.last_joint_state_ns = t;
                    g.last_joint_state_stamp_ns = m.stamp_ns;
                }
            }
        })
        .unwrap_or_else(|e| panic!("watch never joined the bus: {e}"));
        Self {
            seen,
            watch: Some(watch),
        }
    }

    /// Wait until a moving setpoint was seen, at most 30 s.
    fn until_moving(&self) {
        self.until(Duration::from_secs(30), "the arm moving", |s| {
            s.setpoints.iter().any(|(_, m)| moving(m))
        });
    }

    /// Wait until `cond` holds of what was seen, at most `limit`.
    fn until(&self, limit: Duration, what: &str, cond: impl Fn(&Seen) -> bool) {
        let t0 = Instant::now();
        loop {
            if cond(&self.seen.lock().unwrap_or_else(|p| p.into_inner())) {
                return;
            }
            assert!(t0.elapsed() < limit, "never saw {what} in {limit:?}");
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    fn finish(mut self) -> Seen {
        if let Some(w) = self.watch.take() {
            w.stop();
        }
        std::mem::take(&mut *self.seen.lock().unwrap_or_else(|p| p.into_inner()))
    }
}

/// The executor publishes one setpoint per tick from Ready on, each the
/// motion's value at that tick, so the stream's own time base is its
/// sequence number at the 500 Hz tick (the stamp is the wake-up time, with
/// its jitter). A sample lost on the way is a longer interval.
fn sample(m: &JointSetpointMsg) -> Sample {
    let n = m.n_joints as usize;
    Sample {
        t_s: m.seq as f64 / 500.0,
        q: m.q[..n].to_vec(),
        qd: m.qd[..n].to_vec(),
        qdd: m.qdd[..n].to_vec(),
    }
}

fn moving(m: &JointSetpointMsg) -> bool {
    m.qd[..m.n_joints as usize].iter().any(|v| v.abs() > 0.05)
}

/// The setpoints received after `t` (a fault on the bus) are a brake: the
/// last at rest, none moving after the first at rest.
fn assert_brake_to_rest_after(seen: &Seen, t: u64) {
    let after: Vec<&JointSetpointMsg> = seen
        .setpoints
        .iter()
        .filter(|(at, _)| *at > t)
        .map(|(_, m)| m)
        .collect();
    let first_rest = after.iter().position(|m| at_rest(&sample(m)));
    assert!(
        after.is_empty() || first_rest.is_some(),
        "{} setpoints after the fault, none at rest",
        after.len()
    );
    if let Some(i) = first_rest {
        assert!(
            after[i..].iter().all(|m| at_rest(&sample(m))),
            "moving again after rest"
        );
    }
    assert!(
        seen.setpoints
            .last()
            .is_none_or(|(_, m)| at_rest(&sample(m))),
        "the last setpoint received is not at rest"
    );
}

/// The setpoints a test's subscriber received, checked independently.
fn check_stream(seen: &Seen) {
    let stream: Vec<Sample> = seen.setpoints.iter().map(|(_, m)| sample(m)).collect();
    let broken = check(&stream, &spot_limits(), 0.01, 1e-9);
    assert!(
        broken.is_empty(),
        "{} breaks: {:?}",
        broken.len(),
        &broken[..broken.len().min(5)]
    );
}

fn check_csv(dir: &Path) -> Vec<Sample> {
    let csv = std::fs::read_to_string(dir.join("setpoints.csv"))
        .unwrap_or_else(|e| panic!("setpoints.csv: {e}"));
    let mut rows = parse_csv(&csv, 6);
    // One row per tick from Ready on: the tick is the time base (the
    // column holds the wake-up time, with its jitter).
    for (k, r) in rows.iter_mut().enumerate() {
        r.t_s = k as f64 / 500.0;
    }
    let broken = check(&rows, &spot_limits(), 0.01, 1e-9);
    assert!(
        broken.is_empty(),
        "{} breaks: {:?}",
        broken.len(),
        &broken[..broken.len().min(5)]
    );
    rows
}

/// The three processes of a HIL setup, started by the test itself through
/// the library's supervisor (the one `lhvp hil` and the real-clock soak
/// use), their output piped.
struct Setup {
    prefix: String,
    /// The flags all three share (the patrol and its start).
    common: Vec<String>,
    procs: Procs,
}

impl Setup {
    fn start(prefix: &str, out: &Path, steps: &str) -> Self {
        Self::start_with(prefix, out, steps, &[])
    }

    /// With `extra` flags for `lhvp run`.
    fn start_with(prefix: &str, out: &Path, steps: &str, extra: &[&str]) -> Self {
        let start = (monotonic_ns() + 1_500_000_000).to_string();
        let common: Vec<String> = [
            "--steps",
            steps,
            "--candidates",
            "200",
            "--prefix",
            prefix,
            "--start-ns",
            &start,
        ]
        .iter()
        .map(|a| a.to_string())
        .collect();
        let mut procs = Procs::new(env!("CARGO_BIN_EXE_lhvp"))
            .env(NAMESPACE_ENV, ns().name().unwrap_or(""))
            .piped();
        let o = out.to_string_lossy().into_owned();
        let run = [&["--out", &o, "--pixel-stride", "8"][..], extra].concat();
        for (name, what, extra) in [
            ("mock-arm", "mock-arm", &[][..]),
            ("mock-base", "mock-base", &[][..]),
            (EXECUTOR, "run", &run[..]),
        ] {
            let mut args = vec![what.to_string()];
            args.extend(common.iter().cloned());
            args.extend(extra.iter().map(|a| a.to_string()));
            procs
                .spawn(name, &args)
                .unwrap_or_else(|e| panic!("cannot run lhvp: {e}"));
        }
        Self {
            prefix: prefix.into(),
            common,
            procs,
        }
    }

    /// The process `name` (`mock-arm`, `mock-base` or the executor).
    fn get(&mut self, name: &str) -> &mut Child {
        self.procs
            .child(name)
            .unwrap_or_else(|| panic!("no {name} process"))
    }

    /// Take the process `name` out of the setup: the test's own, killed
    /// when dropped.
    fn take(&mut self, name: &str) -> Kid {
        Kid::new(
            self.procs
                .take(name)
                .unwrap_or_else(|| panic!("no {name} process")),
        )
    }

    /// Wait for the executor to exit (at most `limit`), then kill the mocks.
    fn wait(mut self, limit: Duration, what: &str) -> Output {
        let o = wait_exit(self.take(EXECUTOR), limit, what);
        self.kill_mocks();
        o
    }

    /// Kill the mocks (SIGKILL) and reap them.
    fn kill_mocks(&mut self) {
        for name in ["mock-arm", "mock-base"] {
            drop(self.procs.take(name).map(Kid::new));
        }
    }

    /// A new mock base for the same patrol (the last one gone).
    fn restart_base(&mut self) {
        let mut args = vec!["mock-base".to_string()];
        args.extend(self.common.iter().cloned());
        self.procs
            .spawn("mock-base", &args)
            .unwrap_or_else(|e| panic!("cannot run lhvp: {e}"));
    }

    /// Kill the mocks, clean up what they left on the bus, and hand over the
    /// executor.
    fn stop_mocks(mut self) -> Kid {
        self.kill_mocks();
        if let Ok(bus) = bus(&self.prefix, "cleanup") {
            bus.cleanup_dead();
        }
        self.take(EXECUTOR)
    }
}

#[test]
fn a_short_hil_patrol_passes_the_arm_side_check_and_writes_the_sim_run_folder() {
    let _serial = serial();
    let prefix = format!("lhvp-t-ok-{}", std::process::id());
    let out = dir("ok");
    let watch = Watch::new(&prefix);
    let o = hil(&prefix, &out, &[]);
    let seen = watch.finish();
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(t.contains("0 beyond a limit"), "{t}");
    // The files of `lhvp sim`, plus the latency figures and the arm's report.
    for f in [
        "summary.json",
        "camera_poses.csv",
        "setpoints.csv",
        "views.csv",
        "recording.mcap",
        "scene.obj",
        "top_down.png",
        "latency.json",
        "arm_report.json",
    ] {
        let len = std::fs::metadata(out.join(f)).map(|m| m.len()).unwrap_or(0);
        assert!(len > 0, "{f} missing or empty:\n{t}");
    }
    let s = json(&out.join("summary.json"));
    assert_eq!(s["runtime"], "hil");
    assert_eq!(s["safety"]["limit_violations"], 0);
    // The exact coverage of what the real-clock run executed.
    assert_eq!(s["coverage_exact"]["spec"]["pixel_stride"], 8, "{s}");
    assert!(
        s["coverage_exact"]["all_images"]["mean"]
            .as_f64()
            .is_some_and(|m| m > 0.0)
    );
    assert_eq!(s["views"]["due"], 2, "{s}");
    let arm = json(&out.join("arm_report.json"));
    assert_eq!(arm["violations"].as_array().map(|a| a.len()), Some(0));
    // What the arm received, seen by the test's own subscriber: it moved,
    // within every limit by the independent check, and the file of the run
    // holds the same stream (the executor's count of it too).
    assert!(
        seen.setpoints.iter().any(|(_, m)| moving(m)),
        "the arm never moved"
    );
    check_stream(&seen);
    let rows = check_csv(&out);
    assert_eq!(
        s["safety"]["setpoints_checked"].as_u64(),
        arm["setpoints_checked"].as_u64()
    );
    let received = seen.setpoints.len() as f64;
    assert!(
        (rows.len() as f64 - received).abs() <= 0.02 * rows.len() as f64,
        "{} rows in setpoints.csv, {received} received",
        rows.len()
    );
    // The recording of a real-clock run replays bit-identically too.
    let rec = out.join("recording.mcap");
    let o = lhvp(&["replay", &rec.to_string_lossy()]);
    assert!(
        o.status.success() && text(&o).contains("bit-identical"),
        "{}",
        text(&o)
    );
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn killing_the_mock_arm_faults_the_executor_and_stops_streaming_and_a_restart_needs_no_cleanup() {
    let _serial = serial();
    let prefix = format!("lhvp-t-kill-{}", std::process::id());
    let out = dir("kill");
    let watch = Watch::new(&prefix);
    let cfg = liveness_config("kill");
    let mut setup = Setup::start_with(&prefix, &out, "4", &["--run-file", &cfg.to_string_lossy()]);
    watch.until_moving();
    // An impostor with the driver's node name, alive throughout: the
    // liveness watch follows the node that writes joint state, by id.
    let impostor = bus(&prefix, "arm").unwrap_or_else(|e| panic!("{e}"));
    drop(setup.take("mock-arm"));
    // Faulted, as the executor's own status says on the bus.
    watch.until(Duration::from_secs(5), "a Faulted status", |s| {
        s.status.iter().any(|(_, m)| m.mode == 4)
    });
    // It brakes the arm to rest and exits by itself, saying it faulted.
    let exec = setup.stop_mocks();
    let o = wait_exit(exec, Duration::from_secs(20), "the executor");
    assert_eq!(o.status.code(), Some(3), "{}", text(&o));
    let seen = watch.finish();
    // The liveness watch noticed (not the silence timeout), then the brake,
    // and the stream ends at rest.
    assert_faulted_by_liveness(&seen, "SIGKILL of the mock arm");
    let faulted_at = seen
        .status
        .iter()
        .find(|(_, m)| m.mode == 4)
        .map(|(t, _)| *t)
        .unwrap_or_else(|| panic!("no Faulted status"));
    assert_brake_to_rest_after(&seen, faulted_at);
    check_stream(&seen);
    let s = json(&out.join("summary.json"));
    assert_eq!(s["safety"]["final_mode"], "faulted", "{}", text(&o));
    assert_eq!(s["safety"]["fault"], "driver_dead");
    drop(impostor);

    // A mock base killed outright leaves its node behind; so does an
    // executor killed outright. The next start on the same prefix cleans
    // up and runs.
    let watch = Watch::new(&prefix);
    let base = spawn(&["mock-base", "--steps", "2", "--prefix", &prefix]);
    watch.until(Duration::from_secs(30), "odometry", |s| s.odometry > 5);
    let mut base = base;
    let _ = base.kill();
    let _ = base.wait();
    let run_dir = dir("killed-run");
    let mut run = spawn(&[
        "run",
        "--steps",
        "2",
        "--candidates",
        "100",
        "--prefix",
        &prefix,
        "--out",
        &run_dir.to_string_lossy(),
    ]);
    watch.until(Duration::from_secs(30), "an executor status", |s| {
        !s.status.is_empty()
    });
    let _ = run.kill();
    let _ = run.wait();
    drop(watch);
    let _ = std::fs::remove_dir_all(&run_dir);
    let again = dir("again");
    let o = hil(&prefix, &again, &[]);
    let t = text(&o);
    assert!(o.status.success(), "restart after SIGKILL:\n{t}");
    assert_eq!(
        json(&again.join("summary.json"))["safety"]["final_mode"],
        "holding"
    );
    let _ = std::fs::remove_dir_all(&out);
    let _ = std::fs::remove_dir_all(&again);
}

/// SIGTERM, SIGINT, SIGHUP or SIGQUIT to `lhvp run` while the arm moves: it
/// brakes to rest, exits 128 + the signal's number, and its run folder and
/// recording are complete.
fn a_signal_brakes_the_arm_to_rest_and_stops_cleanly(sig: Signal, tag: &str) {
    let _serial = serial();
    let prefix = format!("lhvp-t-{tag}-{}", std::process::id());
    let out = dir(tag);
    let watch = Watch::new(&prefix);
    let mut setup = Setup::start(&prefix, &out, "10");
    watch.until_moving();
    // Mid-motion, as the test's own subscriber sees it.
    watch.until(Duration::from_secs(30), "the arm moving now", |s| {
        s.setpoints.last().is_some_and(|(_, m)| moving(m))
    });
    let exec = setup.take(EXECUTOR);
    signal(&exec, sig);
    let o = wait_exit(exec, Duration::from_secs(20), "the executor");
    let seen = watch.finish();
    let mut arm = setup.take("mock-arm");
    let mut base = setup.take("mock-base");
    for c in [&mut arm, &mut base] {
        let _ = c.kill();
        let _ = c.wait();
    }
    assert_eq!(
        o.status.code(),
        Some(128 + sig.as_raw()),
        "exit {}:\n{}",
        o.status,
        text(&o)
    );
    let s = json(&out.join("summary.json"));
    assert_eq!(s["safety"]["final_mode"], "holding", "{s}");
    // Stopped mid-patrol: not every view fell due.
    assert!(s["views"]["due"].as_u64().unwrap_or(99) < 10, "{s}");
    // The recording holds every tick up to the stop, and replays.
    let rec = out.join("recording.mcap");
    let r = lhvp(&["replay", &rec.to_string_lossy()]);
    let t = text(&r);
    assert!(r.status.success() && t.contains("bit-identical"), "{t}");
    assert!(!t.contains("ends early"), "{t}");
    // It stopped with a brake: the last setpoint received is at rest, the
    // stream to it is within every limit, and so is the file.
    let last = seen.setpoints.last().map(|(_, m)| sample(m));
    assert!(last.as_ref().is_some_and(at_rest), "last received {last:?}");
    check_stream(&seen);
    let rows = check_csv(&out);
    assert!(
        rows.iter().any(|r| !at_rest(r)),
        "the arm never moved in setpoints.csv"
    );
    assert!(
        rows.last().is_some_and(at_rest),
        "last row {:?}",
        rows.last()
    );
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn sigterm_to_run_brakes_the_arm_to_rest_and_stops_cleanly() {
    a_signal_brakes_the_arm_to_rest_and_stops_cleanly(Signal::TERM, "term");
}

#[test]
fn sigint_to_run_brakes_the_arm_to_rest_and_stops_cleanly() {
    a_signal_brakes_the_arm_to_rest_and_stops_cleanly(Signal::INT, "int");
}

#[test]
fn sighup_to_run_brakes_the_arm_to_rest_and_stops_cleanly() {
    a_signal_brakes_the_arm_to_rest_and_stops_cleanly(Signal::HUP, "hup");
}

#[test]
fn sigquit_to_run_brakes_the_arm_to_rest_and_stops_cleanly() {
    a_signal_brakes_the_arm_to_rest_and_stops_cleanly(Signal::QUIT, "quit");
}

/// SIGINT or SIGTERM to `lhvp hil` (or to its whole process group, as a
/// Ctrl-C at the terminal sends it): it stops its three processes, the
/// executor first (none is left on the bus), and says it was interrupted.
fn a_signal_to_hil_stops_every_process(sig: Signal, tag: &str, group: bool) {
    let _serial = serial();
    let prefix = format!("lhvp-t-hil{tag}-{}", std::process::id());
    let out = dir(&format!("hil{tag}"));
    let watch = Watch::new(&prefix);
    let o = out.to_string_lossy().into_owned();
    let hil = {
        use std::os::unix::process::CommandExt;
        lhvp_cmd()
            .args([
                "hil",
                "--steps",
                "10",
                "--candidates",
                "200",
                "--prefix",
                &prefix,
                "--out",
                &o,
            ])
            .process_group(0)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map(Kid::new)
            .unwrap_or_else(|e| panic!("cannot run lhvp: {e}"))
    };
    watch.until_moving();
    if group {
        let pid = rustix::process::Pid::from_raw(hil.id() as i32).unwrap_or_else(|| panic!("pid"));
        rustix::process::kill_process_group(pid, sig).unwrap_or_else(|e| panic!("{e}"));
    } else {
        signal(&hil, sig);
    }
    let r = wait_exit(hil, Duration::from_secs(20), "lhvp hil");
    drop(watch);
    let t = text(&r);
    assert_eq!(r.status.code(), Some(128 + sig.as_raw()), "{t}");
    assert!(t.contains("interrupted"), "{t}");
    let bus = bus(&prefix, "check").unwrap_or_else(|e| panic!("{e}"));
    let alive: Vec<_> = bus
        .peers()
        .into_iter()
        .filter(|p| p.alive && !p.name.ends_with(":check"))
        .collect();
    assert!(alive.is_empty(), "still on the bus: {alive:?}");
    // The executor was stopped first, while the mock arm still followed:
    // it braked to rest and held (no driver death), and wrote its run
    // folder.
    let s = json(&out.join("summary.json"));
    assert_eq!(s["safety"]["final_mode"], "holding", "{s}");
    assert_eq!(s["safety"]["fault"], "none", "{s}");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn sigint_to_hil_stops_every_process() {
    a_signal_to_hil_stops_every_process(Signal::INT, "int", false);
}

#[test]
fn sigterm_to_hil_stops_every_process() {
    a_signal_to_hil_stops_every_process(Signal::TERM, "term", false);
}

#[test]
fn ctrl_c_to_the_hil_process_group_stops_the_executor_before_the_mocks() {
    a_signal_to_hil_stops_every_process(Signal::INT, "grp", true);
}

/// A mock on its own, signalled once it publishes: it stops and says what
/// it did.
fn a_signal_stops_a_mock(which: &str, sig: Signal, tag: &str) {
    let _serial = serial();
    let prefix = format!("lhvp-t-{which}{tag}-{}", std::process::id());
    let watch = Watch::new(&prefix);
    let report = dir(&format!("{which}{tag}")).with_extension("json");
    let r = report.to_string_lossy().into_owned();
    let mut args = vec![which, "--steps", "4", "--prefix", &prefix];
    if which == "mock-arm" {
        args.extend(["--report", &r]);
    }
    let c = spawn(&args);
    watch.until(Duration::from_secs(30), "it publishing", |s| {
        s.odometry + s.joint_states > 5
    });
    signal(&c, sig);
    let o = wait_exit(c, Duration::from_secs(10), which);
    drop(watch);
    let t = text(&o);
    assert!(o.status.success(), "{which}: {t}");
    let n: u64 = t
        .split_whitespace()
        .skip_while(|w| *w != format!("{which}:"))
        .nth(1)
        .and_then(|w| w.parse().ok())
        .unwrap_or(0);
    if which == "mock-arm" {
        let v = json(&report);
        assert!(v["joint_states"].as_u64().unwrap_or(0) > 5, "{v}");
        let _ = std::fs::remove_file(&report);
    } else {
        assert!(n > 5, "{t}");
    }
}

#[test]
fn sigint_and_sigterm_stop_each_mock() {
    for which in ["mock-base", "mock-arm"] {
        a_signal_stops_a_mock(which, Signal::INT, "int");
        a_signal_stops_a_mock(which, Signal::TERM, "term");
    }
}

/// Bad payloads from the base, into a running executor: the test itself is
/// the base (the one writer odometry may have), walking nowhere at the
/// path's start, and among its good messages it sends a NaN, one stamped in
/// the future and one whose sequence goes backwards. Each is rejected and
/// counted (the status on the bus and `latency.json` agree), and none
/// reaches the tick. Meanwhile no second writer can join either stream, and
/// a second executor on the prefix is refused.
#[test]
fn bad_payloads_published_into_a_running_executor_are_rejected_and_counted() {
    let _serial = serial();
    let prefix = format!("lhvp-t-inject-{}", std::process::id());
    let out = dir("inject");
    let watch = Watch::new(&prefix);
    let start = lhvp_runtime::patrol::Patrol::load(&lhvp_runtime::patrol::PatrolSpec {
        scene: "triangle".into(),
        path: "zigzag".into(),
        robot: None,
        planner: None,
    })
    .unwrap_or_else(|e| panic!("{e}"))
    .path
    .points_m[0];
    // The base: good odometry at 50 Hz, or the bad message put in `next`.
    let next: Arc<Mutex<Option<OdometryMsg>>> = Arc::new(Mutex::new(None));
    let stop = Arc::new(AtomicBool::new(false));
    let base = {
        let (next, stop, prefix) = (next.clone(), stop.clone(), prefix.clone());
        let ns = ns();
        std::thread::spawn(move || {
            let bus = Bus::join_in(&ns, &prefix, "base").unwrap_or_else(|e| panic!("{e}"));
            let p = bus
                .publisher::<OdometryMsg>(&bus.services().odometry())
                .unwrap_or_else(|e| panic!("{e}"));
            let mut seq = 1000;
            while !stop.load(Ordering::Acquire) {
                let bad = next.lock().unwrap_or_else(|p| p.into_inner()).take();
                seq += 1;
                let now = monotonic_ns();
                let m = bad.unwrap_or(OdometryMsg {
                    seq,
                    stamp_ns: now,
                    x_m: start[0],
                    y_m: start[1],
                    yaw_rad: 0.0,
                    v_mps: 0.0,
                    yaw_rate_rps: 0.0,
                    publish_ns: now,
                });
                lhvp_runtime::bus::publish(&p, m).unwrap_or_else(|e| panic!("{e}"));
                std::thread::sleep(Duration::from_millis(20));
            }
        })
    };
    let o = out.to_string_lossy().into_owned();
    let common = ["--steps", "4", "--candidates", "200", "--prefix", &prefix];
    let mut arm = spawn(&[&["mock-arm"][..], &common].concat());
    let exec = spawn(&[&["run"][..], &common, &["--out", &o, "--pixel-stride", "8"]].concat());
    watch.until(Duration::from_secs(30), "an executor status", |s| {
        s.status.iter().any(|(_, m)| m.mode >= 1)
    });
    let rejected = || {
        watch
            .seen
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .status
            .last()
            .map(|(_, m)| m.rejected)
            .unwrap_or(0)
    };
    let good = OdometryMsg {
        seq: 0,
        stamp_ns: 0,
        x_m: start[0],
        y_m: start[1],
        yaw_rad: 0.0,
        v_mps: 0.0,
        yaw_rate_rps: 0.0,
        publish_ns: 0,
    };
    // The executor reads the newest sample each tick: a bad one the next
    // good one overtook within the tick was never read, so it is sent again
    // until the count moves.
    let inject = |what: &str, make: &dyn Fn() -> OdometryMsg| {
        let before = rejected();
        for _ in 0..30 {
            *next.lock().unwrap_or_else(|p| p.into_inner()) = Some(make());
            let t0 = Instant::now();
            while t0.elapsed() < Duration::from_millis(150) {
                if rejected() > before {
                    return;
                }
                std::thread::sleep(Duration::from_millis(5));
            }
        }
        panic!("{what} was never rejected");
    };
    inject("NaN odometry", &|| OdometryMsg {
        seq: u64::MAX / 4,
        stamp_ns: monotonic_ns(),
        x_m: f64::NAN,
        ..good
    });
    inject("odometry from the future", &|| OdometryMsg {
        seq: u64::MAX / 4,
        stamp_ns: monotonic_ns() + 10_000_000_000,
        ..good
    });
    inject("odometry going backwards", &|| OdometryMsg {
        seq: 1,
        stamp_ns: monotonic_ns(),
        ..good
    });
    let counted = rejected();

    // One writer per stream: neither a second base nor a second arm joins.
    let bus = bus(&prefix, "impostor").unwrap_or_else(|e| panic!("{e}"));
    for refused in [
        bus.publisher::<OdometryMsg>(&bus.services().odometry())
            .err()
            .map(|e| e.to_string()),
        bus.publisher::<JointStateMsg>(&bus.services().joint_state())
            .err()
            .map(|e| e.to_string()),
        bus.publisher::<JointSetpointMsg>(&bus.services().joint_setpoint())
            .err()
            .map(|e| e.to_string()),
    ] {
        let why = refused.unwrap_or_else(|| panic!("a second writer was let in"));
        assert!(why.contains("one writer per service"), "{why}");
    }
    drop(bus);
    // One executor per prefix: the second is refused before it touches a
    // run folder, and says why.
    let other = dir("inject-second");
    let second = lhvp(
        &[
            &["run"][..],
            &common,
            &["--out", &other.to_string_lossy(), "--pixel-stride", "8"],
        ]
        .concat(),
    );
    let t2 = text(&second);
    assert_eq!(second.status.code(), Some(1), "{t2}");
    assert!(
        t2.contains("claiming `executor` on prefix")
            && t2.contains("holds it: one `executor` per prefix"),
        "{t2}"
    );
    assert!(
        !other.exists(),
        "the refused executor created its run folder"
    );

    signal(&exec, Signal::TERM);
    let o = wait_exit(exec, Duration::from_secs(20), "the executor");
    stop.store(true, Ordering::Release);
    let _ = base.join();
    let _ = arm.kill();
    let _ = arm.wait();
    let seen = watch.finish();
    assert_eq!(o.status.code(), Some(143), "{}", text(&o));
    assert!(counted >= 3, "{counted} rejections counted");
    let lat = json(&out.join("latency.json"));
    let odom = lat["rejected_odometry"].as_u64().unwrap_or(0);
    assert!(odom >= 3, "{lat}");
    assert_eq!(
        odom + lat["rejected_joint_state"].as_u64().unwrap_or(0),
        counted as u64,
        "{lat}"
    );
    // Not one of them reached the tick: it never faulted, and what it
    // streamed is within every limit.
    assert!(seen.status.iter().all(|(_, m)| m.mode != 4), "faulted");
    check_stream(&seen);
    let _ = std::fs::remove_dir_all(&out);
}

/// `lhvp hil --kill-arm-after-s`: the kill-to-fault time the tool reports
/// agrees with the one seen from outside (the mock arm's last joint state
/// to the executor's first Faulted status on the bus), and what is streamed
/// after the fault is the brake to rest.
#[test]
fn hil_kill_arm_reports_the_kill_to_fault_time_seen_on_the_bus() {
    let _serial = serial();
    let prefix = format!("lhvp-t-hilkill-{}", std::process::id());
    let out = dir("hilkill");
    let watch = Watch::new(&prefix);
    let o = hil(&prefix, &out, &["--kill-arm-after-s", "1.5"]);
    let seen = watch.finish();
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    let lat = json(&out.join("latency.json"));
    let reported = lat["kill_to_fault_ms"].as_f64().unwrap_or(f64::NAN);
    let faulted = seen
        .status
        .iter()
        .find(|(_, m)| m.mode == 4)
        .map(|(t, _)| *t)
        .unwrap_or_else(|| panic!("no Faulted status:\n{t}"));
    // The fault's time in latency.json is the executor's own stamp of its
    // first Faulted status on the bus, to the nanosecond.
    let (stamp, fault) = seen.first_fault().unwrap_or_else(|| panic!("no fault"));
    assert_eq!(fault, 2, "DriverDead");
    assert_eq!(lat["faulted_at_ns"].as_u64(), Some(stamp), "{lat}");
    // The kill came after the arm's last joint state (its own stamp, less
    // a millisecond for one published as it died) and before the fault,
    // so the reported kill-to-fault time lies between 0 and the time from
    // that joint state to the fault, whatever the load.
    let outside = stamp.saturating_sub(seen.last_joint_state_stamp_ns) as f64 / 1e6;
    println!(
        "kill to fault: {reported:.1} ms reported; {outside:.1} ms from the arm's last joint state, by the stamps"
    );
    assert!(
        reported >= 0.0 && reported <= outside + 1.0,
        "reported {reported} ms, {outside} ms from the last joint state"
    );
    assert_brake_to_rest_after(&seen, faulted);
    check_stream(&seen);
    assert_eq!(lat["published_after_rest"], 0);
    let after = seen.setpoints_from(stamp);
    assert!(
        after <= 560,
        "{after} setpoints stamped after the fault (1.1 s of brake)"
    );
    let _ = std::fs::remove_dir_all(&out);
}

/// A panic on any thread of the executor, mid-motion: the tick brakes the
/// arm to rest (from the last setpoint sent when the tick itself panicked),
/// the process exits non-zero saying which thread, within a bounded time,
/// and what it had written is complete.
#[test]
fn a_panic_on_any_executor_thread_brakes_the_arm_to_rest_and_exits_non_zero() {
    let _serial = serial();
    for (site, code, says) in [
        ("tick", 4, "the tick panicked"),
        ("worker", 4, "the planner worker thread died"),
        ("watch", 4, "the liveness watch thread died"),
        ("recorder", 1, "recorder"),
    ] {
        let prefix = format!("lhvp-t-panic-{site}-{}", std::process::id());
        let out = dir(&format!("panic-{site}"));
        let watch = Watch::new(&prefix);
        let mut setup = Setup::start_with(
            &prefix,
            &out,
            "10",
            &["--inject-panic", site, "--inject-panic-after-s", "2.5"],
        );
        let exec = setup.take(EXECUTOR);
        let o = wait_exit(exec, Duration::from_secs(40), "the executor");
        let seen = watch.finish();
        let mut arm = setup.take("mock-arm");
        let mut base = setup.take("mock-base");
        for c in [&mut arm, &mut base] {
            let _ = c.kill();
            let _ = c.wait();
        }
        let t = text(&o);
        assert_eq!(o.status.code(), Some(code), "{site}: {t}");
        assert!(t.contains(says), "{site}: {t}");
        // Moving when it panicked: the brake (at most 1.1 s, 550 ticks) and
        // the few ticks held at rest follow the last moving setpoint.
        let n = seen.setpoints.len();
        let last_moving = seen.setpoints.iter().rposition(|(_, m)| moving(m));
        println!("{site}: last moving setpoint {:?} of {n}", last_moving);
        assert!(
            last_moving.is_some_and(|i| n - i < 600),
            "{site}: not moving when it panicked (last moving {last_moving:?} of {n})"
        );
        assert!(
            seen.setpoints
                .last()
                .is_some_and(|(_, m)| at_rest(&sample(m))),
            "{site}: the last setpoint received is not at rest"
        );
        check_stream(&seen);
        // setpoints.csv holds every setpoint sent, the brake's included
        // (within every limit, ending at rest), or, when the recorder that
        // writes it died, says where and why it ends.
        let rows = check_csv(&out);
        let csv = std::fs::read_to_string(out.join("setpoints.csv")).unwrap_or_default();
        let trailer = setpoint_check::csv_trailer(&csv);
        if site == "recorder" {
            let t = trailer.unwrap_or_else(|| panic!("recorder: the file does not say it ends"));
            let sent = seen.setpoints.len();
            assert!(
                t.contains(&format!(
                    "the {} rows above are {} of the ",
                    rows.len(),
                    rows.len()
                )) && t.contains("setpoints sent")
                    && t.contains("the recorder stopped"),
                "{t}"
            );
            let said: usize = t
                .split(" of the ")
                .nth(1)
                .and_then(|r| r.split(' ').next())
                .and_then(|n| n.parse().ok())
                .unwrap_or_else(|| panic!("no count sent in {t}"));
            assert!(
                said >= sent && said > rows.len(),
                "{said} sent, {sent} seen: {t}"
            );
        } else {
            assert_eq!(trailer, None, "{site}");
            assert!(
                rows.last().is_some_and(at_rest),
                "{site}: the file's last row {:?}",
                rows.last()
            );
            let lat = json(&out.join("latency.json"));
            assert_eq!(
                lat["setpoints_sent"].as_u64(),
                Some(rows.len() as u64),
                "{site}: {lat}"
            );
            assert_eq!(
                lat["setpoints_in_file"], lat["setpoints_sent"],
                "{site}: {lat}"
            );
            assert_eq!(
                rows.len(),
                seen.setpoints.len(),
                "{site}: every one sent was seen"
            );
        }
        if site != "recorder" {
            let s = json(&out.join("summary.json"));
            assert_eq!(s["safety"]["fault"], "none", "{site}: {s}");
            let lat = json(&out.join("latency.json"));
            assert_eq!(lat["exit_code"], code, "{site}: {lat}");
        }
        let _ = std::fs::remove_dir_all(&out);
    }
}

/// An `iceoryx2.toml` in `./config/` of the working directory that turns
/// safe overflow off (iceoryx2 would read it first) changes nothing: the
/// project loads its own config. With the mock arm stopped (SIGSTOP) for
/// 3 s, the tick never blocks in a publish: the driver is called dead after
/// its 500 ms, the arm braked to rest, and no tick starts late by anything
/// near the stall.
#[test]
fn a_working_directory_iceoryx2_config_and_a_stalled_reader_cannot_block_the_tick() {
    let _serial = serial();
    let prefix = format!("lhvp-t-stall-{}", std::process::id());
    let out = dir("stall");
    let cwd = dir("stall-cwd");
    std::fs::create_dir_all(cwd.join("config")).unwrap_or_else(|e| panic!("{e}"));
    std::fs::write(
        cwd.join("config/iceoryx2.toml"),
        "[defaults.publish-subscribe]\nenable-safe-overflow = false\nsubscriber-max-buffer-size = 2\n",
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let start = (monotonic_ns() + 2_500_000_000).to_string();
    let o = out.to_string_lossy().into_owned();
    let common = [
        "--steps",
        "6",
        "--candidates",
        "200",
        "--prefix",
        &prefix,
        "--start-ns",
        &start,
    ];
    let run_in = |args: &[&str]| {
        lhvp_cmd()
            .args(args)
            .current_dir(&cwd)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map(Kid::new)
            .unwrap_or_else(|e| panic!("cannot run lhvp: {e}"))
    };
    let mut arm = run_in(&[&["mock-arm"][..], &common].concat());
    let mut base = run_in(&[&["mock-base"][..], &common].concat());
    let exec = run_in(&[&["run"][..], &common, &["--out", &o, "--pixel-stride", "8"]].concat());
    // The processes, not this test, create the services (as they would
    // on a robot); the test's own subscriber joins once they exist.
    let probe = bus(&prefix, "probe").unwrap_or_else(|e| panic!("{e}"));
    let services = lhvp_msgs::Services::new(&prefix).unwrap_or_else(|e| panic!("{e}"));
    let t0 = Instant::now();
    while ![
        services.status(),
        services.joint_setpoint(),
        services.joint_state(),
    ]
    .iter()
    .all(|s| probe.has_service(s).unwrap_or(false))
    {
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "the services never appeared"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    drop(probe);
    let watch = Watch::new(&prefix);
    watch.until_moving();
    signal(&arm, Signal::STOP);
    // The stall lasts until the executor has held, faulted (the driver
    // silent for 500 ms) and braked to rest, as its own status and
    // setpoints say: all of it while the reader is stopped, which a tick
    // blocked in a publish to it could not do.
    watch.until(
        Duration::from_secs(60),
        "a fault at rest during the stall",
        |s| {
            s.first_fault().is_some()
                && s.setpoints.last().is_some_and(|(_, m)| at_rest(&sample(m)))
        },
    );
    let continued = monotonic_ns();
    signal(&arm, Signal::CONT);
    let o = wait_exit(exec, Duration::from_secs(20), "the executor");
    for c in [&mut arm, &mut base] {
        let _ = c.kill();
        let _ = c.wait();
    }
    let seen = watch.finish();
    let t = text(&o);
    assert_eq!(o.status.code(), Some(3), "{t}");
    let s = json(&out.join("summary.json"));
    assert_eq!(s["safety"]["fault"], "driver_dead", "{s}");
    let lat = json(&out.join("latency.json"));
    let max_ms = lat["tick_jitter"]["max_us"].as_f64().unwrap_or(f64::NAN) / 1e3;
    println!("tick jitter max {max_ms:.1} ms through the stall of the reader");
    // The executor's own stamp: it faulted before the reader was
    // continued, so no tick waited for it.
    let (at, _) = seen.first_fault().unwrap_or_else(|| panic!("no fault"));
    assert!(
        at < continued,
        "Faulted only after the reader was continued"
    );
    assert_brake_to_rest_after(
        &seen,
        seen.status
            .iter()
            .find(|(_, m)| m.mode == 4)
            .map(|(t, _)| *t)
            .unwrap_or_else(|| panic!("no Faulted status")),
    );
    check_stream(&seen);
    let _ = std::fs::remove_dir_all(&out);
    let _ = std::fs::remove_dir_all(&cwd);
}

/// The mock base killed mid-patrol and started again (its sequence from 1
/// again): the executor holds while the base's process is dead, then sees a
/// new writer on odometry, resynchronises,
/// counts the restart and says so, rejects nothing for it, and goes on
/// streaming the patrol.
#[test]
fn a_restarted_base_is_resynchronised_and_counted_not_locked_out() {
    let _serial = serial();
    let prefix = format!("lhvp-t-restart-{}", std::process::id());
    let out = dir("restart");
    let watch = Watch::new(&prefix);
    let start = (monotonic_ns() + 1_500_000_000).to_string();
    let common = [
        "--steps",
        "8",
        "--candidates",
        "200",
        "--prefix",
        &prefix,
        "--start-ns",
        &start,
    ];
    let o = out.to_string_lossy().into_owned();
    let mut arm = spawn(&[&["mock-arm"][..], &common].concat());
    let mut base = spawn(&[&["mock-base"][..], &common].concat());
    let exec = spawn(&[&["run"][..], &common, &["--out", &o, "--pixel-stride", "8"]].concat());
    watch.until_moving();
    let killed_at = monotonic_ns();
    let _ = base.kill();
    let _ = base.wait();
    // The liveness watch sees the base's process gone: Holding, BaseDead
    // (hold reason 8), not just stale odometry.
    watch.until(Duration::from_secs(30), "a BaseDead hold", |s| {
        s.status.iter().any(|(t, m)| *t > killed_at && m.hold == 8)
    });
    let restarted_at = monotonic_ns();
    let mut base = spawn(&[&["mock-base"][..], &common].concat());
    // Streaming a motion again after the restart.
    watch.until(Duration::from_secs(30), "motion after the restart", |s| {
        s.setpoints
            .iter()
            .any(|(t, m)| *t > restarted_at + 1_500_000_000 && moving(m))
    });
    signal(&exec, Signal::TERM);
    let r = wait_exit(exec, Duration::from_secs(20), "the executor");
    for c in [&mut arm, &mut base] {
        let _ = c.kill();
        let _ = c.wait();
    }
    let seen = watch.finish();
    let t = text(&r);
    assert_eq!(r.status.code(), Some(143), "{t}");
    let lat = json(&out.join("latency.json"));
    assert_eq!(lat["restarts_odometry"], 1, "{lat}");
    assert_eq!(lat["rejected_odometry"], 0, "{lat}");
    // And in the summary, beside the safety counters.
    let s = json(&out.join("summary.json"));
    assert_eq!(s["safety"]["odom_restarts"], 1, "{s}");
    assert_eq!(s["safety"]["joints_restarts"], 0, "{s}");
    assert!(
        t.contains("writer restarts (resynchronised): odometry 1"),
        "{t}"
    );
    assert!(seen.status.iter().all(|(_, m)| m.mode != 4), "faulted");
    check_stream(&seen);
    let _ = std::fs::remove_dir_all(&out);
}

/// Each mock stopped (SIGSTOP), terminated (SIGTERM) or hung up (SIGHUP)
/// mid-patrol, then restarted. The arm driver stopped for less than its
/// timeout holds the arm on stale joint state, then the patrol moves on.
/// The base: its stall holds the arm on stale odometry, its exit holds it as BaseDead, and once it is back (continued,
/// or a new process) the patrol moves on; nothing faults. The arm driver:
/// its exit faults the executor (DriverDead, exit 3) with the arm braked to
/// rest, and a new driver and executor on the same prefix run a patrol.
#[test]
fn each_mock_stopped_terminated_or_hung_up_mid_patrol_then_restarted() {
    let _serial = serial();
    let cases = [
        ("arm", Signal::STOP, "astop"),
        ("base", Signal::STOP, "bstop"),
        ("base", Signal::TERM, "bterm"),
        ("base", Signal::HUP, "bhup"),
        ("arm", Signal::TERM, "aterm"),
        ("arm", Signal::HUP, "ahup"),
    ];
    for (who, sig, tag) in cases {
        let prefix = format!("lhvp-t-{tag}-{}", std::process::id());
        let out = dir(tag);
        let watch = Watch::new(&prefix);
        let cfg = liveness_config(tag);
        let mut setup =
            Setup::start_with(&prefix, &out, "8", &["--run-file", &cfg.to_string_lossy()]);
        watch.until_moving();
        let at = monotonic_ns();
        let held = |hold: u8| {
            move |s: &Seen| {
                s.status
                    .iter()
                    .any(|(t, m)| *t > at && m.mode == 3 && m.hold == hold)
            }
        };
        if sig == Signal::STOP || who == "base" {
            let victim: &Child = if who == "arm" {
                setup.get("mock-arm")
            } else {
                setup.get("mock-base")
            };
            signal(victim, sig);
            if who == "arm" {
                // Continued as soon as the hold is seen, far inside the
                // 5 s driver-dead timeout: a hold on stale joint state,
                // not a fault.
                watch.until(Duration::from_secs(30), "a stale-joints hold", held(2));
                signal(setup.get("mock-arm"), Signal::CONT);
            } else if sig == Signal::STOP {
                watch.until(Duration::from_secs(30), "a stale-odometry hold", held(1));
                signal(setup.get("mock-base"), Signal::CONT);
            } else {
                watch.until(Duration::from_secs(30), "a BaseDead hold", held(8));
                let gone = setup
                    .get("mock-base")
                    .wait()
                    .unwrap_or_else(|e| panic!("{e}"));
                assert!(
                    gone.code().is_some(),
                    "{tag}: the base did not exit cleanly"
                );
                setup.restart_base();
            }
            let back = monotonic_ns();
            watch.until(
                Duration::from_secs(30),
                "motion after the base came back",
                |s| {
                    s.setpoints
                        .iter()
                        .any(|(t, m)| *t > back + 200_000_000 && moving(m))
                },
            );
            let exec = setup.take(EXECUTOR);
            let arm = setup.take("mock-arm");
            let mut base = setup.take("mock-base");
            signal(&exec, Signal::TERM);
            let r = wait_exit(exec, Duration::from_secs(20), "the executor");
            let _ = base.kill();
            let _ = base.wait();
            signal(&arm, Signal::TERM);
            let arm_said = text(&wait_exit(arm, Duration::from_secs(10), "the mock arm"));
            let seen = watch.finish();
            assert_eq!(r.status.code(), Some(143), "{tag}: {}", text(&r));
            // The driver took every setpoint it received.
            assert!(
                arm_said.contains(" 0 beyond a limit (0 refused, not followed), 0 rejected"),
                "{tag}: {arm_said}"
            );
            assert!(
                seen.status.iter().all(|(_, m)| m.mode != 4),
                "{tag}: faulted"
            );
            check_stream(&seen);
            println!("{tag}: held, then moving again once the {who} was back");
        } else {
            signal(setup.get("mock-arm"), sig);
            let exec = setup.take(EXECUTOR);
            let mut arm = setup.take("mock-arm");
            let mut base = setup.take("mock-base");
            let r = wait_exit(exec, Duration::from_secs(20), "the executor");
            let _ = arm.wait();
            let _ = base.kill();
            let _ = base.wait();
            let seen = watch.finish();
            assert_eq!(r.status.code(), Some(3), "{tag}: {}", text(&r));
            assert_faulted_by_liveness(&seen, tag);
            let faulted = seen
                .status
                .iter()
                .find(|(_, m)| m.mode == 4)
                .unwrap_or_else(|| panic!("{tag}: no Faulted status"));
            assert_brake_to_rest_after(&seen, faulted.0);
            check_stream(&seen);
            // A new driver and executor on the same prefix.
            let again = dir(&format!("{tag}-again"));
            let setup = Setup::start(&prefix, &again, "2");
            let r = setup.wait(Duration::from_secs(60), "the restarted executor");
            assert_eq!(r.status.code(), Some(0), "{tag} restarted: {}", text(&r));
            let _ = std::fs::remove_dir_all(&again);
        }
        let _ = std::fs::remove_dir_all(&out);
    }
}

/// A patrol that has not finished by `--max-s` ends there: the arm braked
/// to rest from wherever it was, the run folder complete, exit 6.
#[test]
fn a_patrol_past_its_time_limit_brakes_to_rest_and_exits_6() {
    let _serial = serial();
    let prefix = format!("lhvp-t-limit-{}", std::process::id());
    let out = dir("limit");
    let watch = Watch::new(&prefix);
    let setup = Setup::start_with(&prefix, &out, "8", &["--max-s", "4"]);
    let r = setup.wait(Duration::from_secs(30), "the executor");
    let seen = watch.finish();
    let t = text(&r);
    assert_eq!(r.status.code(), Some(6), "{t}");
    assert!(
        t.contains("the patrol did not finish within the time limit"),
        "{t}"
    );
    let lat = json(&out.join("latency.json"));
    assert_eq!(lat["exit_code"], 6, "{lat}");
    assert!(out.join("summary.json").is_file(), "no summary.json");
    let last_moving = seen.setpoints.iter().rev().find(|(_, m)| moving(m));
    assert!(last_moving.is_some(), "never moved");
    assert!(
        seen.setpoints
            .last()
            .is_some_and(|(_, m)| at_rest(&sample(m))),
        "the last setpoint is not at rest"
    );
    check_stream(&seen);
    let _ = std::fs::remove_dir_all(&out);
}

/// The executor itself stopped (SIGSTOP) for a second mid-motion and
/// continued: its next tick comes a second after the last, beyond
/// `max_tick_gap_ms` (250), so it does not take the motion up again (the
/// arm driver may have stopped the arm on its own meanwhile) but brakes
/// from the last setpoint it sent, to rest, and exits 7 saying so; the next
/// executor on the prefix runs.
#[test]
fn a_stopped_executor_brakes_when_continued_and_exits_7() {
    let _serial = serial();
    let prefix = format!("lhvp-t-estop-{}", std::process::id());
    let out = dir("estop");
    let watch = Watch::new(&prefix);
    let mut setup = Setup::start(&prefix, &out, "8");
    let exec = setup.take(EXECUTOR);
    let mut arm = setup.take("mock-arm");
    let mut base = setup.take("mock-base");
    watch.until_moving();
    signal(&exec, Signal::STOP);
    std::thread::sleep(Duration::from_millis(1000));
    let continued = monotonic_ns();
    signal(&exec, Signal::CONT);
    let r = wait_exit(exec, Duration::from_secs(20), "the executor");
    for c in [&mut arm, &mut base] {
        let _ = c.kill();
        let _ = c.wait();
    }
    let seen = watch.finish();
    let t = text(&r);
    assert_eq!(r.status.code(), Some(7), "{t}");
    assert!(t.contains("the tick stalled: it woke"), "{t}");
    let lat = json(&out.join("latency.json"));
    assert!(
        lat["max_tick_gap_ns"].as_u64().unwrap_or(0) > 900_000_000,
        "{lat}"
    );
    let after = seen
        .setpoints
        .iter()
        .filter(|(t, _)| *t > continued)
        .count();
    println!("continued: {after} setpoints to rest, then the stream ended");
    assert!(after > 0, "no brake after the stall");
    assert_brake_to_rest_after(&seen, continued);
    check_stream(&seen);
    let again = dir("estop-again");
    let r = Setup::start(&prefix, &again, "2").wait(Duration::from_secs(60), "the next executor");
    assert_eq!(r.status.code(), Some(0), "restarted: {}", text(&r));
    for d in [out, again] {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// Every file a run creates — the run folder, iceoryx2's files under the
/// project's root (0700) and its shared-memory segments — is readable and
/// writable by the owning user only. The exceptions are iceoryx2's: its
/// 16-byte node counter in /dev/shm, world-accessible by its design, and
/// the folders inside the root, which it makes 0750 (unreachable to anyone
/// else through the 0700 root).
#[test]
fn every_file_a_run_creates_is_the_owners_alone() {
    use std::os::unix::fs::MetadataExt;
    let _serial = serial();
    let prefix = format!("lhvp-t-modes-{}", std::process::id());
    let out = dir("modes");
    let since = std::time::SystemTime::now() - Duration::from_secs(1);
    let uid = rustix::process::getuid().as_raw();
    // Listed while the run is on (the segments go when it ends).
    let mut setup = Setup::start(&prefix, &out, "3");
    let watch = Watch::new(&prefix);
    watch.until_moving();
    let mut files = Vec::new();
    fn walk(p: &Path, out: &mut Vec<PathBuf>) {
        if let Ok(rd) = std::fs::read_dir(p) {
            for e in rd.flatten() {
                out.push(e.path());
                walk(&e.path(), out);
            }
        }
    }
    let root = std::fs::metadata(ns().root_dir()).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(root.mode() & 0o777, 0o700, "the root");
    walk(&ns().root_dir(), &mut files);
    let shm: Vec<PathBuf> = std::fs::read_dir("/dev/shm")
        .unwrap_or_else(|e| panic!("{e}"))
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with("lhvp_"))
        })
        .collect();
    let segments = shm.len();
    files.extend(shm);
    let exec = setup.take(EXECUTOR);
    let mut arm = setup.take("mock-arm");
    let mut base = setup.take("mock-base");
    signal(&exec, Signal::TERM);
    let _ = wait_exit(exec, Duration::from_secs(20), "the executor");
    drop(watch);
    for c in [&mut arm, &mut base] {
        let _ = c.kill();
        let _ = c.wait();
    }
    walk(&out, &mut files);
    let mut checked = 0;
    let mut counter = 0;
    for f in &files {
        let Ok(md) = std::fs::symlink_metadata(f) else {
            continue; // gone meanwhile (a node that left)
        };
        // Only what this run made (the root may hold older files).
        let made = md.modified().is_ok_and(|m| m >= since) || f.starts_with(&out);
        if md.uid() != uid || !made {
            continue;
        }
        let name = f.to_string_lossy();
        if name.starts_with("/dev/shm/") && name.ends_with(".global_mgmt") {
            assert_eq!(md.len(), 16, "{name}");
            counter += 1;
            continue;
        }
        // iceoryx2 gives the folders inside its root a fixed 0750; the
        // root itself is 0700, so no one else can reach them.
        let inside_root = f.starts_with(ns().root_dir()) && md.is_dir();
        let allowed = if inside_root { 0o050 } else { 0 };
        assert_eq!(
            md.mode() & 0o077 & !allowed,
            0,
            "{name}: mode {:o}",
            md.mode() & 0o777
        );
        checked += 1;
    }
    println!("{checked} files and folders checked ({segments} segments), {counter} node counter");
    assert!(segments >= 5, "{segments} shared-memory segments seen");
    assert!(checked >= 20, "{checked} checked");
    assert!(out.join("recording.mcap").exists());
    let _ = std::fs::remove_dir_all(&out);
}

/// iceoryx2's node counter in /dev/shm is world-writable by its design: a
/// hostile local user can rewind it, so that new nodes get ids that nodes
/// already have. With it rewound and impostor nodes named like the driver
/// joined, none of them can write joint state or setpoints (one writer
/// per service), and the driver's death is still seen at once: the watch
/// follows the node that writes joint state by its id and process.
#[test]
fn a_clobbered_node_counter_neither_lets_samples_in_nor_hides_the_drivers_death() {
    let _serial = serial();
    // A namespace of its own: the counter it rewinds is no one else's.
    let ns = own_namespace("counter");
    let prefix = format!("lhvp-t-counter-{}", std::process::id());
    let out = dir("counter");
    let watch = Watch::new(&prefix);
    let cfg = liveness_config("counter");
    let mut setup = Setup::start_with(&prefix, &out, "6", &["--run-file", &cfg.to_string_lossy()]);
    watch.until_moving();
    let counter = std::fs::read_dir("/dev/shm")
        .unwrap_or_else(|e| panic!("{e}"))
        .flatten()
        .map(|e| e.path())
        .find(|p| {
            let n = p
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            n.starts_with(&ns.file_prefix()) && n.ends_with(".global_mgmt")
        })
        .unwrap_or_else(|| panic!("no node counter in /dev/shm"));
    let before = std::fs::read(&counter).unwrap_or_else(|e| panic!("{e}"));
    // An 8-byte header (iceoryx2's version), then the u32 node counter.
    assert_eq!(before.len(), 16);
    let value = u32::from_le_bytes(before[8..12].try_into().unwrap_or([0; 4]));
    let write = |v: u32| {
        let mut b = before.clone();
        b[8..12].copy_from_slice(&v.to_le_bytes());
        std::fs::write(&counter, &b).unwrap_or_else(|e| panic!("{e}"));
    };
    let mut impostors = Vec::new();
    for back in 1..=40u32 {
        write(value.wrapping_sub(back));
        if let Ok(bus) = bus(&prefix, "arm") {
            impostors.push(bus);
        }
    }
    // Forward again, past every id handed out, for whoever comes next.
    write(value.wrapping_add(10_000));
    println!(
        "{} impostor nodes joined with a rewound counter",
        impostors.len()
    );
    assert!(!impostors.is_empty(), "no impostor could join");
    for bus in &impostors {
        let s = bus.services();
        assert!(bus.publisher::<JointStateMsg>(&s.joint_state()).is_err());
        assert!(
            bus.publisher::<JointSetpointMsg>(&s.joint_setpoint())
                .is_err()
        );
        assert!(bus.publisher::<OdometryMsg>(&s.odometry()).is_err());
    }
    let exec = setup.take(EXECUTOR);
    let mut arm = setup.take("mock-arm");
    let mut base = setup.take("mock-base");
    let _ = arm.kill();
    let _ = arm.wait();
    let o = wait_exit(exec, Duration::from_secs(20), "the executor");
    let _ = base.kill();
    let _ = base.wait();
    let seen = watch.finish();
    drop(impostors);
    assert_eq!(o.status.code(), Some(3), "{}", text(&o));
    // The watch, not the silence timeout, with the impostors alive.
    assert_faulted_by_liveness(&seen, "the driver killed, impostors alive");
    let faulted = seen
        .status
        .iter()
        .find(|(_, m)| m.mode == 4)
        .map(|(t, _)| *t)
        .unwrap_or_else(|| panic!("no Faulted status"));
    assert_brake_to_rest_after(&seen, faulted);
    let _ = std::fs::remove_dir_all(ns.root_dir());
    let _ = std::fs::remove_dir_all(&out);
}

/// The recorder's disk fills up mid-patrol (the run folder on a 1 MB
/// tmpfs): the tick brakes the arm to rest, and `lhvp run` exits non-zero
/// saying the recording failed, instead of patrolling on unrecorded or
/// stopping the planner silently.
#[test]
fn a_full_disk_under_the_recorder_brakes_the_arm_and_says_so() {
    if skip::skipped(
        "hil::a_full_disk_under_the_recorder_brakes_the_arm_and_says_so",
        skip::root(),
    ) {
        return;
    }
    let _serial = serial();
    let prefix = format!("lhvp-t-disk-{}", std::process::id());
    let mnt = dir("disk");
    std::fs::create_dir_all(&mnt).unwrap_or_else(|e| panic!("{e}"));
    let m = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=1m", "tmpfs"])
        .arg(&mnt)
        .output()
        .unwrap_or_else(|e| panic!("mount: {e}"));
    assert!(
        m.status.success(),
        "mounting a tmpfs (root needed): {}",
        text(&m)
    );
    let out = mnt.join("run");
    let watch = Watch::new(&prefix);
    let setup = Setup::start(&prefix, &out, "20");
    let o = setup.wait(Duration::from_secs(60), "the executor");
    let seen = watch.finish();
    // What the run recorded before the disk filled, replayed below.
    let rec = dir("disk-recording.mcap");
    let copied = std::fs::copy(out.join("recording.mcap"), &rec);
    let _ = Command::new("umount").arg(&mnt).output();
    let _ = std::fs::remove_dir_all(&mnt);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    copied.unwrap_or_else(|e| panic!("the recording: {e}"));
    let r = lhvp(&["replay", "--partial", &rec.to_string_lossy()]);
    let rt = text(&r);
    assert!(
        r.status.success() && rt.contains("ends early") && rt.contains("bit-identical"),
        "{rt}"
    );
    let _ = std::fs::remove_file(&rec);
    assert!(
        t.contains("No space left") && t.contains("braked to rest"),
        "{t}"
    );
    assert!(seen.setpoints.iter().any(|(_, m)| moving(m)), "never moved");
    assert!(
        seen.setpoints
            .last()
            .is_some_and(|(_, m)| at_rest(&sample(m))),
        "the last setpoint is not at rest"
    );
    check_stream(&seen);
}

/// `lhvp run` killed mid-patrol (SIGKILL: no handler runs, the recorder
/// dies inside an open chunk): its recording replays, with `--partial`, up
/// to its last whole record, bit-identical; without it the replay fails
/// and says the run is not all there.
#[test]
fn a_sigkilled_run_leaves_a_recording_that_replays_up_to_its_last_record() {
    use std::os::unix::process::ExitStatusExt;
    let _serial = serial();
    let prefix = format!("lhvp-t-kill9-{}", std::process::id());
    let out = dir("kill9");
    let watch = Watch::new(&prefix);
    let setup = Setup::start(&prefix, &out, "10");
    watch.until_moving();
    // Well into the patrol: the recorder has closed chunks and opened another.
    watch.until(Duration::from_secs(60), "300 setpoints", |s| {
        s.setpoints.len() > 300
    });
    let mut exec = setup.stop_mocks();
    let _ = exec.kill();
    let o = exec.wait().unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(o.signal(), Some(9), "{o:?}");
    drop(watch);
    let rec = out.join("recording.mcap");
    let r = lhvp(&["replay", &rec.to_string_lossy()]);
    let t = text(&r);
    assert!(!r.status.success() && t.contains("ends early"), "{t}");
    let r = lhvp(&["replay", "--partial", &rec.to_string_lossy()]);
    let t = text(&r);
    assert!(
        r.status.success() && t.contains("ends early") && t.contains("bit-identical"),
        "{t}"
    );
    let _ = std::fs::remove_dir_all(&out);
}

/// Two `hil` started together on one prefix: the prefix is claimed before
/// any process of a setup starts, so exactly one runs its patrol through
/// and the other is refused at once, naming the holder, without a run
/// folder (before: both started, executor A drove mock arm B, and in 5 of
/// 8 pairs neither run got through).
#[test]
fn two_hil_on_one_prefix_one_runs_and_the_other_is_refused() {
    let _serial = serial();
    let prefix = format!("lhvp-t-twohil-{}", std::process::id());
    let (a, b) = (dir("twohil-a"), dir("twohil-b"));
    let (oa, ob) = std::thread::scope(|s| {
        let ta = s.spawn(|| hil(&prefix, &a, &[]));
        let tb = s.spawn(|| hil(&prefix, &b, &[]));
        (
            ta.join().unwrap_or_else(|_| panic!("hil a")),
            tb.join().unwrap_or_else(|_| panic!("hil b")),
        )
    });
    let (ta, tb) = (text(&oa), text(&ob));
    let ran: Vec<bool> = [&oa, &ob].iter().map(|o| o.status.success()).collect();
    assert_eq!(ran.iter().filter(|r| **r).count(), 1, "a: {ta}\nb: {tb}");
    let (refused, folder) = if ran[0] { (&tb, &b) } else { (&ta, &a) };
    assert!(
        refused.contains("holds it") && refused.contains("one `hil` per prefix"),
        "{refused}"
    );
    assert!(!folder.exists(), "the refused hil made its run folder");
    let _ = std::fs::remove_dir_all(&a);
    let _ = std::fs::remove_dir_all(&b);
}

/// A `hil` whose executor fails still puts the mock arm's independent
/// check into the run's summary (before: `setpoints_checked` was 0 whenever
/// `hil` failed, so the failed runs lost the figure that mattered most).
#[test]
fn a_failed_hil_still_has_the_arms_check_in_its_summary() {
    let _serial = serial();
    let prefix = format!("lhvp-t-hilfail-{}", std::process::id());
    let out = dir("hilfail");
    let o = hil(
        &prefix,
        &out,
        &[
            "--inject-panic",
            "tick",
            "--inject-panic-after-s",
            "1.5",
            "--no-coverage",
        ],
    );
    let t = text(&o);
    assert!(
        !o.status.success() && t.contains("the executor failed"),
        "{t}"
    );
    let s = json(&out.join("summary.json"));
    let checked = s["safety"]["setpoints_checked"].as_u64().unwrap_or(0);
    let arm = json(&out.join("arm_report.json"));
    assert!(checked > 500, "{s}");
    assert_eq!(Some(checked), arm["setpoints_checked"].as_u64(), "{arm}");
    assert_eq!(s["safety"]["limit_violations"], 0, "{s}");
    assert_eq!(s["runtime"], "hil", "{s}");
    let _ = std::fs::remove_dir_all(&out);
}

/// A test that fails leaves nothing running: a setup whose test panics
/// (here on purpose, once the three processes are up) has its executor and
/// mocks killed and reaped by their guards while the panic unwinds, so
/// none of them loads the next test.
#[test]
fn a_failing_test_leaves_no_process_of_its_setup_running() {
    let _serial = serial();
    let prefix = format!("lhvp-t-guard-{}", std::process::id());
    let out = dir("guard");
    let pids = std::sync::Mutex::new(Vec::new());
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let watch = Watch::new(&prefix);
        let mut setup = Setup::start(&prefix, &out, "8");
        *pids.lock().unwrap_or_else(|p| p.into_inner()) = vec![
            setup.get("mock-arm").id(),
            setup.get("mock-base").id(),
            setup.get(EXECUTOR).id(),
        ];
        watch.until(Duration::from_secs(60), "an executor status", |s| {
            !s.status.is_empty()
        });
        panic!("a test failing mid-patrol");
    }));
    assert!(r.is_err());
    let pids = pids.into_inner().unwrap_or_else(|p| p.into_inner());
    assert_eq!(pids.len(), 3);
    for pid in pids {
        let p = rustix::process::Pid::from_raw(pid as i32).unwrap_or_else(|| panic!("pid"));
        // Signal 0 tests for existence: the process is gone and reaped.
        assert!(
            rustix::process::test_kill_process(p).is_err(),
            "process {pid} still there"
        );
    }
    let _ = std::fs::remove_dir_all(&out);
}
