//! The iceoryx2 runtime: the executor on the real clock between processes
//! (`lhvp run`), and the mock base and mock arm as processes of their own
//! (`lhvp mock-base`, `lhvp mock-arm`), all on the services of
//! [`lhvp_msgs`].
//!
//! Times: every process stamps with `CLOCK_MONOTONIC` (one clock per host);
//! the executor works, records and writes its run folder in time relative
//! to the patrol's start, `start_ns`, which all three processes are given.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::time::Duration;

use crate::bus::{Pub, latest_from, publish};
use crate::clock::sleep_until_ns;
use crate::validate::MAX_FUTURE_SKEW_NS;
use crate::validate::to_array;
use crate::{Bus, Validator, monotonic_ns};
use lhvp_hw::{
    ArmDriver, MockArm, MockArmConfig, MockBase, MockBaseConfig, OdometrySource, TimeNs,
};
use lhvp_msgs::{JointSetpointMsg, JointStateMsg, OdometryMsg, StatusMsg, TriggerMsg};
use lhvp_plan::Method;
use serde::Serialize;

use crate::run_folder::{summarize_as, write_rest};
use crate::sim::{Patrol, Setup, SimError, setup};
use crate::summary::{Runtime, Summary};
use lhvp_exec::executor::{Executor, Trigger};
use lhvp_exec::telemetry::{Latency, Percentiles, Telemetry};
use lhvp_exec::tick::{ExecConfig, FaultReason, Mode, TickInput};
use lhvp_exec::worker::{Budget, WorkerJob, handoff, run_worker};
use lhvp_record::record::{RecorderJob, SetpointRow, TickRecord, run_recorder, setpoints_trailer};

fn ipc(e: lhvp_msgs::IpcError) -> SimError {
    SimError::Invalid(e.to_string())
}

/// The role name of the arm driver's node, watched for liveness.
pub const ARM_ROLE: &str = "arm";
/// The role name of the base's node.
pub const BASE_ROLE: &str = "base";
/// The role name of the executor's node.
pub const EXECUTOR_ROLE: &str = "executor";

/// Real-time requests; what the OS grants is reported, not assumed.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RealTime {
    /// SCHED_FIFO priority of the tick thread.
    pub fifo_priority: Option<i32>,
    /// Lock all memory (no page faults on the tick).
    pub lock_memory: bool,
    /// Pin the tick thread to this CPU.
    pub cpu: Option<usize>,
}

impl RealTime {
    /// Check the requests before any thread starts: a CPU the process may
    /// run on, a SCHED_FIFO priority in 1 ..= 99. What the OS then grants
    /// is reported, not assumed; what is asked for must make sense.
    pub fn validate(&self) -> Result<(), SimError> {
        if let Some(cpu) = self.cpu {
            let allowed = rustix::thread::sched_getaffinity(None)
                .map(|set| {
                    (0..rustix::thread::CpuSet::MAX_CPU)
                        .filter(|&c| set.is_set(c))
                        .collect::<Vec<_>>()
                })
                .unwrap_or_default();
            if !allowed.contains(&cpu) {
                let list: Vec<String> = allowed.iter().map(|c| c.to_string()).collect();
                return Err(SimError::Invalid(format!(
                    "realtime cpu {cpu}: allowed: a CPU this process may run on ({})",
                    list.join(", ")
                )));
            }
        }
        if let Some(p) = self.fifo_priority
            && !(1..=99).contains(&p)
        {
            return Err(SimError::Invalid(format!(
                "realtime fifo_priority {p}: allowed 1 ..= 99"
            )));
        }
        Ok(())
    }
}

/// Apply to the calling thread (memory locking to the process) what can be
/// granted; what was asked and what was granted, one line each.
pub fn apply_realtime(rt: &RealTime) -> Vec<String> {
    let mut out = Vec::new();
    if rt.lock_memory {
        let r = rustix::mm::mlockall(
            rustix::mm::MlockAllFlags::CURRENT | rustix::mm::MlockAllFlags::FUTURE,
        );
        out.push(match r {
            Ok(()) => "memory locking: granted".into(),
            Err(e) => format!("memory locking: NOT granted ({e}); going on without it"),
        });
    } else {
        out.push("memory locking: not requested".into());
    }
    if let Some(cpu) = rt.cpu {
        let mut set = rustix::thread::CpuSet::new();
        set.set(cpu);
        out.push(match rustix::thread::sched_setaffinity(None, &set) {
            Ok(()) => format!("CPU pinning to {cpu}: granted"),
            Err(e) => format!("CPU pinning to {cpu}: NOT granted ({e}); going on without it"),
        });
    } else {
        out.push("CPU pinning: not requested".into());
    }
    match rt.fifo_priority {
        Some(p) => {
            use thread_priority::{
                RealtimeThreadSchedulePolicy, ThreadPriority, ThreadPriorityValue,
                ThreadSchedulePolicy, set_thread_priority_and_policy, thread_native_id,
            };
            let r = ThreadPriorityValue::try_from(p.clamp(1, 99) as u8) // validated: 1 ..= 99
                .map_err(|e| format!("{e:?}"))
                .and_then(|v| {
                    set_thread_priority_and_policy(
                        thread_native_id(),
                        ThreadPriority::Crossplatform(v),
                        ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo),
                    )
                    .map_err(|e| format!("{e:?}"))
                });
            out.push(match r {
                Ok(()) => format!("SCHED_FIFO priority {p} for the tick thread: granted"),
                Err(e) => format!(
                    "SCHED_FIFO priority {p}: NOT granted ({e}); going on with the default scheduler"
                ),
            });
        }
        None => out.push("real-time scheduling: not requested".into()),
    }
    // The tick's timer: no slack (the default lets a sleep end 50 µs late).
    out.push(
        match rustix::thread::set_current_timer_slack(std::num::NonZeroU64::new(1)) {
            Ok(()) => "timer slack 1 ns: granted".into(),
            Err(e) => format!("timer slack: NOT granted ({e})"),
        },
    );
    out
}

/// How the tick thread waits for its deadline.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Wakeup {
    /// `clock_nanosleep` to the absolute deadline.
    Sleep,
    /// Sleep to this many µs before the deadline, then busy-poll the clock
    /// (less jitter, one core busy for that margin every tick).
    SleepThenSpin {
        /// Margin, µs.
        spin_us: u64,
    },
}

impl Wakeup {
    /// Its name in reports.
    pub fn describe(&self) -> String {
        match self {
            Wakeup::Sleep => "sleep (clock_nanosleep to the absolute deadline)".into(),
            Wakeup::SleepThenSpin { spin_us } => format!(
                "sleep then spin (clock_nanosleep to {spin_us} us before the deadline, then busy poll)"
            ),
        }
    }
}

/// How the executor process runs.
#[derive(Clone, Debug)]
pub struct RunConfig {
    /// What the run is, for its summary and recording: `run`, or `hil`
    /// when its peers are the mock base and arm started with it.
    pub runtime: Runtime,
    /// Service prefix.
    pub prefix: String,
    /// Method.
    pub method: Method,
    /// Executor settings.
    pub exec: ExecConfig,
    /// Planning budget as a fraction of T_step (`None`: the schedule's
    /// default).
    pub budget_fraction: Option<f64>,
    /// The run folder.
    pub out: PathBuf,
    /// Patrol start, monotonic ns (now when `None`).
    pub start_ns: Option<u64>,
    /// Give up after this long, s.
    pub max_s: f64,
    /// Real-time requests.
    pub realtime: RealTime,
    /// How the tick waits.
    pub wakeup: Wakeup,
    /// Busy-poll `<prefix>/bench/ping` on a thread of its own and measure
    /// iceoryx2's raw publish→receive latency (the benchmark's reference).
    pub ping: bool,
    /// No valid joint state for this long after the start: give up
    /// ([`StopCause::NoDriver`]), s.
    pub init_timeout_s: f64,
    /// A tick waking this long after the one before stops the run
    /// ([`StopCause::Stalled`]): the process was stopped or starved, and the
    /// arm driver went that long without a setpoint, ns.
    pub max_tick_gap_ns: u64,
    /// Fault injection for tests: panic on this thread this many seconds
    /// into the patrol.
    pub inject_panic: Option<(PanicSite, f64)>,
    /// Called on the tick thread with `true` when a tick's work starts
    /// (after its wake-up) and `false` when it ends: tests count the
    /// allocations in between.
    pub tick_probe: Option<fn(bool)>,
}

/// Where [`RunConfig::inject_panic`] panics.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PanicSite {
    /// The tick thread, inside the loop.
    Tick,
    /// The planner worker.
    Worker,
    /// The recorder (after it closed its file).
    Recorder,
    /// The liveness watch.
    Watch,
}

impl PanicSite {
    /// By name: tick, worker, recorder or watch.
    pub fn parse(name: &str) -> Result<Self, SimError> {
        match name {
            "tick" => Ok(Self::Tick),
            "worker" => Ok(Self::Worker),
            "recorder" => Ok(Self::Recorder),
            "watch" => Ok(Self::Watch),
            _ => Err(SimError::Invalid(format!(
                "panic site `{name}`: allowed tick, worker, recorder, watch"
            ))),
        }
    }
}

/// Why the executor stopped streaming. Whatever it is, the arm was braked
/// to rest first. Each has its own exit status.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopCause {
    /// The patrol is done (exit 0).
    Finished,
    /// A signal asked for the stop: SIGINT, SIGTERM, SIGHUP or SIGQUIT
    /// (exit 128 + its number, as a shell reports a signal).
    Signal(i32),
    /// A fault latched (exit 3).
    Faulted(FaultReason),
    /// A thread of the executor died (a panic, or the recorder's I/O
    /// error) (exit 4).
    ThreadDied(&'static str),
    /// The tick itself panicked; the arm was braked from the last setpoint
    /// sent (exit 4).
    TickPanicked,
    /// No valid joint state from the arm driver within the init timeout
    /// (exit 5).
    NoDriver,
    /// The patrol did not finish within the time limit (exit 6).
    TimeLimit,
    /// A tick woke this many ms after the one before, beyond
    /// [`RunConfig::max_tick_gap_ns`] (the process stopped or starved): the
    /// arm driver may have stopped the arm on its own by then, so the
    /// motion is not taken up again; the arm is braked from the last
    /// setpoint sent (exit 7).
    Stalled(u64),
}

impl StopCause {
    /// The process exit status that says what happened.
    pub fn exit_code(&self) -> i32 {
        match self {
            Self::Finished => 0,
            Self::Signal(s) => 128 + s,
            Self::Faulted(_) => 3,
            Self::ThreadDied(_) | Self::TickPanicked => 4,
            Self::NoDriver => 5,
            Self::TimeLimit => 6,
            Self::Stalled(_) => 7,
        }
    }

    /// True for a thread that died.
    pub fn is_panic(&self) -> bool {
        matches!(self, Self::ThreadDied(_) | Self::TickPanicked)
    }

    /// In words.
    pub fn describe(&self) -> String {
        match self {
            Self::Finished => "the patrol finished".into(),
            Self::Signal(s) => format!("stopped by {}", signal_name(*s)),
            Self::Faulted(f) => format!("Faulted ({f:?})"),
            Self::ThreadDied(t) => format!("the {t} thread died"),
            Self::TickPanicked => "the tick panicked".into(),
            Self::NoDriver => "no joint state from the arm driver".into(),
            Self::TimeLimit => "the patrol did not finish within the time limit".into(),
            Self::Stalled(ms) => format!(
                "the tick stalled: it woke {ms} ms after the one before (the process was stopped or starved)"
            ),
        }
    }
}

fn signal_name(s: i32) -> String {
    match s {
        1 => "SIGHUP".into(),
        2 => "SIGINT".into(),
        3 => "SIGQUIT".into(),
        15 => "SIGTERM".into(),
        _ => format!("signal {s}"),
    }
}

/// After a panic on the tick: brake from the last setpoint sent with the
/// jerk-limited brake, on the tick's period, until at rest; each setpoint
/// also into `rows` (for `setpoints.csv`; time from `t0`, as the tick's).
/// Returns the setpoints sent.
fn brake_out(
    limits: &[lhvp_kin::JointLimits],
    last: JointSetpointMsg,
    p: &Pub<JointSetpointMsg>,
    (period, t0): (u64, u64),
    dof: usize,
    rows: &mut rtrb::Producer<SetpointRow>,
) -> u64 {
    let take = |a: &[f64; lhvp_msgs::MAX_JOINTS]| {
        lhvp_kin::JointVec::from_slice(&a[..dof]).unwrap_or(lhvp_kin::JointVec::zeros(dof))
    };
    let mut sp = lhvp_motion::Setpoint {
        q: take(&last.q),
        qd: take(&last.qd),
        qdd: take(&last.qdd),
    };
    let dt = period as f64 * 1e-9;
    let mut deadline = monotonic_ns();
    let mut msg = last;
    let mut sent = 0;
    // The brake reaches rest in seconds; the cap only guards a bug.
    for _ in 0..(60.0 / dt) as u64 {
        let rest = lhvp_motion::Brake::step(limits, &mut sp, dt);
        deadline += period;
        sleep_until_ns(deadline);
        msg.seq += 1;
        msg.stamp_ns = monotonic_ns();
        msg.q = to_array(&sp.q);
        msg.qd = to_array(&sp.qd);
        msg.qdd = to_array(&sp.qdd);
        let _ = publish(p, msg);
        sent += 1;
        // A row that does not fit is missing from the file, which then
        // says so (the count of rows falls short of the count sent).
        let _ = rows.push(SetpointRow {
            t_s: TimeNs(msg.stamp_ns.saturating_sub(t0)).secs(),
            sp,
        });
        if rest {
            break;
        }
    }
    sent
}

/// What the executor process measured beyond the summary.
#[derive(Clone, Debug, Default, Serialize)]
pub struct RunLatency {
    /// Wake-up method of the tick.
    pub wakeup: String,
    /// Tick start against its deadline.
    pub tick_jitter: Option<Percentiles>,
    /// Tick compute.
    pub tick_compute: Option<Percentiles>,
    /// Odometry publish to the first setpoint publish that used it.
    pub e2e_odometry: Option<Percentiles>,
    /// Joint-state publish to the first setpoint publish that used it.
    pub e2e_joint_state: Option<Percentiles>,
    /// Ticks more than one period late.
    pub deadline_misses: u64,
    /// The longest time between two ticks' wake-ups, ns.
    pub max_tick_gap_ns: u64,
    /// Time from the liveness watch seeing the arm driver dead to Faulted,
    /// ms (if it died).
    pub driver_death_to_fault_ms: Option<f64>,
    /// When the executor went Faulted, CLOCK_MONOTONIC ns (0: never).
    pub faulted_at_ns: u64,
    /// Setpoints sent to the arm, the brake's included.
    pub setpoints_sent: u64,
    /// Of those, the rows in `setpoints.csv` (fewer only when the file's
    /// last line says where and why it ends).
    pub setpoints_in_file: u64,
    /// Brake setpoints published after the executor went Faulted, the last
    /// of them at rest.
    pub fault_brake_setpoints: u64,
    /// From Faulted to the brake's last setpoint (at rest), ms.
    pub fault_to_rest_ms: Option<f64>,
    /// Setpoints published once the fault brake had reached rest (must be 0).
    pub published_after_rest: u64,
    /// The executor's resident memory at the patrol's start, KiB (sampled
    /// off the tick, once a second, by the liveness watch).
    pub rss_at_start_kib: u64,
    /// The most it reached after that, KiB: flat when within a MiB of
    /// `rss_at_start_kib`.
    pub rss_max_kib: u64,
    /// Tick records the recorder could not take (ring full).
    pub recording_dropped: u64,
    /// iceoryx2's raw publish→receive latency between the mock arm and the
    /// executor processes (busy-polling receiver), if measured: in the
    /// seconds before the patrol starts, so the busy poll does not disturb
    /// the patrol's own figures.
    pub ipc_raw: Option<Percentiles>,
    /// Tick rate, Hz.
    pub tick_hz: f64,
    /// Odometry payloads rejected by validation (non-finite, sequence
    /// backwards, from the future).
    pub rejected_odometry: u64,
    /// Joint-state payloads rejected (also: wrong joint count).
    pub rejected_joint_state: u64,
    /// Times the odometry writer restarted (a new publisher on the stream;
    /// resynchronised, its sequence started afresh).
    pub restarts_odometry: u64,
    /// Times the joint-state writer restarted.
    pub restarts_joint_state: u64,
    /// Receive errors from iceoryx2 on the tick's subscribers.
    pub receive_errors: u64,
    /// Allocations on the tick thread its pool could not serve (0 when the
    /// binary installs `lhvp_tick_alloc::TickAlloc`, as `lhvp` does).
    pub tick_alloc_fallbacks: u64,
    /// Why streaming ended ([`StopCause`]).
    pub stop_cause: String,
    /// The exit status that says so.
    pub exit_code: i32,
}

/// Run the executor until the patrol is done, or `stop` holds a signal's
/// number, or a fault, a thread's death or a time limit ends it (the
/// [`StopCause`] in [`RunLatency`]): then brake to rest, flush the
/// recording and write the run folder.
pub fn run_executor(
    patrol: &Patrol,
    cfg: &RunConfig,
    stop: &AtomicUsize,
    log: &mut dyn FnMut(&str),
) -> Result<(Summary, RunLatency), SimError> {
    cfg.realtime.validate()?;
    let Setup {
        params,
        planner,
        poses,
        exec_cfg,
        budget_s,
        max_traj_s,
        limits,
        init,
        boundary_reach_s,
    } = setup(patrol, &cfg.exec, cfg.budget_fraction)?;
    let pose_s = init.pose_s.clone();
    // One executor per prefix, one writer per service: refused before the
    // run folder is touched.
    // The role first, before any node or service: one per prefix, atomically.
    let _role = crate::bus::claim_role(&cfg.prefix, EXECUTOR_ROLE).map_err(ipc)?;
    let bus = Bus::join(&cfg.prefix, EXECUTOR_ROLE).map_err(ipc)?;
    bus.refuse_if_alive(EXECUTOR_ROLE).map_err(ipc)?;
    let s = bus.services().clone();
    let sp_pub = bus
        .publisher::<JointSetpointMsg>(&s.joint_setpoint())
        .map_err(ipc)?;
    let status_pub = bus.publisher::<StatusMsg>(&s.status()).map_err(ipc)?;
    let trig_pub = bus.publisher::<TriggerMsg>(&s.trigger()).map_err(ipc)?;
    let odom_sub = bus.subscriber::<OdometryMsg>(&s.odometry()).map_err(ipc)?;
    let joints_sub = bus
        .subscriber::<JointStateMsg>(&s.joint_state())
        .map_err(ipc)?;
    let _claim = crate::run_folder::claim(&cfg.out)?;

    let dof = limits.len();
    let period = exec_cfg.period_ns();
    let mut exec = Executor::new(
        exec_cfg,
        &limits,
        max_traj_s,
        patrol.path.clone(),
        init.pose_s.clone(),
        init.budget_ticks,
    );
    let budget_ticks = init.budget_ticks;
    let create = |name: &str| {
        let f = cfg.out.join(name);
        File::create(&f)
            .map(BufWriter::new)
            .map_err(|e| SimError::Invalid(format!("{}: {e}", f.display())))
    };
    let mut metadata = BTreeMap::new();
    metadata.insert("runtime".into(), cfg.runtime.name().into());
    metadata.insert("scene".into(), patrol.scene.scene.name.clone());
    metadata.insert("path".into(), patrol.path.name.clone());
    metadata.insert("method".into(), cfg.method.name().into());
    metadata.insert("seed".into(), params.seed.to_string());
    // The brake after a panic on the tick sends setpoints the tick never
    // records: they reach setpoints.csv through this ring (10 s of them;
    // the brake takes about one).
    let (mut late_tx, late_rx) =
        lhvp_tick_alloc::resident_ring::<SetpointRow>((10.0 * exec_cfg.tick_hz).ceil() as usize);
    let setpoint_rows = AtomicU64::new(0);
    let rjob = RecorderJob {
        mcap: create("recording.mcap")?,
        setpoints: Some(Box::new(create("setpoints.csv")?)),
        late_setpoints: Some(late_rx),
        setpoint_rows: Some(&setpoint_rows),
        camera_poses: Some(Box::new(create("camera_poses.csv")?)),
        robot: &patrol.robot.robot,
        init,
        metadata,
        expected_plans: 2 * poses.len() + 8,
    };
    let (mut tick_side, worker_side) = handoff(3, 1.0 / exec_cfg.tick_hz, max_traj_s);
    let (mut rec_tx, rec_rx) = lhvp_tick_alloc::resident_ring::<TickRecord>(16_384);
    let (log_tx, log_rx) = std::sync::mpsc::channel();
    let stop_worker = AtomicBool::new(false);
    let stop_recorder = AtomicBool::new(false);
    let stop_watch = AtomicBool::new(false);
    let arm_dead = AtomicBool::new(false);
    let base_dead = AtomicBool::new(false);
    let arm_dead_at = AtomicU64::new(0);
    let rss_at_start = AtomicU64::new(0);
    let rss_max = AtomicU64::new(0);
    let mut telemetry = Telemetry::default();
    let mut e2e_odom = Latency::new();
    let mut e2e_joints = Latency::new();
    let mut lat = RunLatency {
        wakeup: cfg.wakeup.describe(),
        tick_hz: exec_cfg.tick_hz,
        ..RunLatency::default()
    };
    // Reserved and resident before the start: the tick pushes into these
    // without allocating or a page fault (at most a settled and a new view
    // per base pose).
    let mut views = lhvp_tick_alloc::resident_vec(2 * poses.len() + 8);
    let mut executed = lhvp_tick_alloc::resident_vec(2 * poses.len() + 8);
    let job = WorkerJob {
        planner: &planner,
        method: cfg.method,
        path: &patrol.path,
        poses: &poses,
        limits: &limits,
        budget: Budget::Wall {
            ns: (0.9 * budget_s * 1e9) as u64,
        },
        seen: patrol.carried_seen.as_ref(),
        boundary_reach_s,
        budget_ticks,
        pose_s: &pose_s,
        // All cores but the tick's.
        threads: lhvp_exec::worker::planner_threads(true),
    };
    let t0 = cfg
        .start_ns
        .unwrap_or_else(monotonic_ns)
        .max(monotonic_ns());
    let prefix = cfg.prefix.clone();
    let mut ipc_raw = Latency::new();
    let inject = cfg
        .inject_panic
        .map(|(site, after_s)| (site, (after_s * exec_cfg.tick_hz).round().max(0.0) as u64));
    let worker_inject = AtomicBool::new(false);
    let recorder_inject = AtomicBool::new(false);
    let watch_inject = AtomicBool::new(false);
    let mut last_sent: Option<JointSetpointMsg> = None;
    let mut seq = 0u64;
    let mut cause: Option<StopCause> = None;
    let (recorded, ticks, fault_ms) = std::thread::scope(|sc| {
        if cfg.ping {
            let prefix = prefix.clone();
            let stop_watch = &stop_watch;
            let ipc_raw = &mut ipc_raw;
            sc.spawn(move || {
                let Ok(bus) = Bus::join(&prefix, "executor-ping") else {
                    return;
                };
                let Ok(sub) = bus.subscriber::<lhvp_msgs::PingMsg>(&bus.services().ping()) else {
                    return;
                };
                // Before the patrol starts, so the busy poll does not take
                // a core from the patrol it would be the reference for.
                while !stop_watch.load(Ordering::Acquire) && monotonic_ns() < t0 {
                    while let Ok(Some(m)) = sub.receive() {
                        ipc_raw.record(monotonic_ns().saturating_sub(m.publish_ns));
                    }
                    std::hint::spin_loop();
                }
            });
        }
        let worker = sc.spawn(|| {
            run_worker(job, worker_side, log_tx, &stop_worker);
            if worker_inject.load(Ordering::Acquire) {
                panic!("injected panic (--inject-panic worker)");
            }
        });
        let recorder = sc.spawn(|| {
            let r = run_recorder(rjob, rec_rx, log_rx, &stop_recorder);
            if recorder_inject.load(Ordering::Acquire) {
                panic!("injected panic (--inject-panic recorder)");
            }
            r
        });
        // Liveness, off the tick: the arm driver's node, once seen alive,
        // must stay alive. A subscriber is never told its publisher died.
        let watch = sc.spawn(|| {
            let Ok(watch) = Bus::join(&prefix, "executor-watch") else {
                return;
            };
            // The driver is the node that writes joint state (one writer
            // per service), known by its node id and process, not by a
            // name anyone could take.
            let joint_state = watch.services().joint_state();
            let mut driver: Option<(u128, i32)> = None;
            let odometry = watch.services().odometry();
            let mut base: Option<(u128, i32)> = None;
            let mut next_rss = t0;
            while !stop_watch.load(Ordering::Acquire) {
                // Resident memory once a second from the patrol's start.
                let now = monotonic_ns();
                if now >= next_rss {
                    let kib = crate::soak::rss_kib();
                    if next_rss == t0 {
                        rss_at_start.store(kib, Ordering::Relaxed);
                    }
                    rss_max.fetch_max(kib, Ordering::Relaxed);
                    next_rss = now + 1_000_000_000;
                }
                if watch_inject.load(Ordering::Acquire) {
                    panic!("injected panic (--inject-panic watch)");
                }
                if driver.is_none()
                    && let Ok(ids) = watch.publisher_nodes::<JointStateMsg>(&joint_state)
                    && let Some(id) = ids.first()
                {
                    driver = watch.node(*id).filter(|p| p.alive).map(|p| (p.id, p.pid));
                }
                let dead = |w: Option<(u128, i32)>| {
                    w.is_some_and(|(id, pid)| {
                        watch.node(id).is_none_or(|p| !p.alive || p.pid != pid)
                    })
                };
                // The base likewise, but its death holds (until a new
                // writer of odometry appears) rather than faults.
                if dead(base) {
                    base = None;
                    base_dead.store(true, Ordering::Release);
                }
                if base.is_none()
                    && let Ok(ids) = watch.publisher_nodes::<OdometryMsg>(&odometry)
                    && let Some(id) = ids.first()
                    && let Some(w) = watch.node(*id).filter(|p| p.alive)
                {
                    base = Some((w.id, w.pid));
                    base_dead.store(false, Ordering::Release);
                }
                if dead(driver) {
                    arm_dead_at.store(monotonic_ns(), Ordering::Release);
                    arm_dead.store(true, Ordering::Release);
                    watch.cleanup_dead();
                    break;
                }
                std::thread::sleep(Duration::from_millis(5));
            }
        });

        // Only the tick thread: the worker, recorder and watch threads were
        // started before, so they keep the default scheduler.
        for line in apply_realtime(&cfg.realtime) {
            log(&line);
        }
        log(&format!(
            "waiting for the arm driver on `{}` (up to {} s) and the base on `{}`",
            s.joint_state(),
            cfg.init_timeout_s,
            s.odometry()
        ));
        let mut odom_v = Validator::new(0, MAX_FUTURE_SKEW_NS);
        let mut joints_v = Validator::new(dof, MAX_FUTURE_SKEW_NS);
        let mut k = 0u64;
        let mut fault_ms = None;
        // The loop, with anything that panics on the tick caught: the arm is
        // then braked from the last setpoint sent, without the state the
        // panic may have left half-updated.
        let looped = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            let (mut last_odom, mut last_joints) = (None, None);
            let (mut odom_pub_ns, mut joints_pub_ns) = (0u64, 0u64);
            let (mut fresh_odom, mut fresh_joints) = (false, false);
            let mut deadline = monotonic_ns().max(t0);
            let max_ticks = (cfg.max_s * exec_cfg.tick_hz) as u64;
            let init_ticks = (cfg.init_timeout_s * exec_cfg.tick_hz) as u64;
            let mut stopping_since: Option<u64> = None;
            let mut last_wake: Option<u64> = None;
            let probe = cfg.tick_probe.unwrap_or(|_| {});
            lhvp_tick_alloc::mark_tick_thread(true);
            loop {
                probe(false);
                deadline += period;
                match cfg.wakeup {
                    Wakeup::Sleep => sleep_until_ns(deadline),
                    Wakeup::SleepThenSpin { spin_us } => {
                        sleep_until_ns(deadline.saturating_sub(spin_us * 1000));
                        while monotonic_ns() < deadline {
                            std::hint::spin_loop();
                        }
                    }
                }
                let wake = monotonic_ns();
                probe(true);
                let late = wake.saturating_sub(deadline);
                telemetry.tick_jitter.record(late);
                let gap = last_wake.map_or(0, |w| wake.saturating_sub(w));
                last_wake = Some(wake);
                lat.max_tick_gap_ns = lat.max_tick_gap_ns.max(gap);
                if gap > cfg.max_tick_gap_ns && cause.is_none() {
                    cause = Some(StopCause::Stalled(gap / 1_000_000));
                }
                if late > period {
                    lat.deadline_misses += 1;
                    // Keep the absolute schedule, but do not try to catch up
                    // a backlog of ticks.
                    deadline = wake;
                }
                let t_start = std::time::Instant::now();
                if let Some((site, at)) = inject
                    && k == at
                {
                    match site {
                        PanicSite::Tick => panic!("injected panic (--inject-panic tick)"),
                        PanicSite::Worker => worker_inject.store(true, Ordering::Release),
                        PanicSite::Recorder => recorder_inject.store(true, Ordering::Release),
                        PanicSite::Watch => watch_inject.store(true, Ordering::Release),
                    }
                    if site == PanicSite::Worker {
                        stop_worker.store(true, Ordering::Release);
                    }
                    if site == PanicSite::Recorder {
                        stop_recorder.store(true, Ordering::Release);
                    }
                }
                // Why streaming must end, first cause wins: a signal, a
                // thread that died, no driver, the time limit, the patrol
                // done. The tick then brakes to rest before the loop ends.
                if cause.is_none() {
                    let sig = stop.load(Ordering::Acquire);
                    cause = if sig != 0 {
                        Some(StopCause::Signal(sig as i32))
                    } else if worker.is_finished() {
                        Some(StopCause::ThreadDied("planner worker"))
                    } else if recorder.is_finished() {
                        Some(StopCause::ThreadDied("recorder"))
                    } else if watch.is_finished() && !arm_dead.load(Ordering::Acquire) {
                        Some(StopCause::ThreadDied("liveness watch"))
                    } else if k >= max_ticks {
                        Some(StopCause::TimeLimit)
                    } else if k >= init_ticks && exec.core().mode() == Mode::Init {
                        Some(StopCause::NoDriver)
                    } else if exec.finished() {
                        Some(StopCause::Finished)
                    } else {
                        None
                    };
                }
                let now_abs = wake;
                let rel = |ns: u64| TimeNs(ns.saturating_sub(t0));
                // Each sample is validated against the clock read after it
                // was received (a sample published after the wake-up is not
                // from the future, however long the tick was preempted in
                // between), and a stamp after the wake-up is taken as the
                // tick's now.
                match latest_from(&odom_sub) {
                    Ok(Some((m, from))) => {
                        if let Ok(mut o) = odom_v.from_source(from).odometry(&m, monotonic_ns()) {
                            o.stamp = rel(o.stamp.0.min(now_abs));
                            last_odom = Some(o);
                            odom_pub_ns = m.publish_ns;
                            fresh_odom = true;
                        }
                    }
                    Ok(None) => {}
                    Err(_) => lat.receive_errors += 1,
                }
                match latest_from(&joints_sub) {
                    Ok(Some((m, from))) => {
                        if let Ok(mut j) =
                            joints_v.from_source(from).joint_state(&m, monotonic_ns())
                        {
                            j.stamp = rel(j.stamp.0.min(now_abs));
                            last_joints = Some(j);
                            joints_pub_ns = m.publish_ns;
                            fresh_joints = true;
                        }
                    }
                    Ok(None) => {}
                    Err(_) => lat.receive_errors += 1,
                }
                let input = TickInput {
                    now: rel(now_abs),
                    odom: last_odom,
                    joints: last_joints,
                    driver_dead: arm_dead.load(Ordering::Acquire),
                    base_dead: base_dead.load(Ordering::Acquire),
                    stop: cause.is_some(),
                };
                let (out, delivered) = tick_side.exchange(&mut exec, &input);
                if out.core.publish {
                    seq += 1;
                    let sp = &out.core.setpoint;
                    let msg = JointSetpointMsg {
                        seq,
                        stamp_ns: now_abs,
                        n_joints: dof as u32,
                        reserved: 0,
                        q: to_array(&sp.q),
                        qd: to_array(&sp.qd),
                        qdd: to_array(&sp.qdd),
                        odom_publish_ns: odom_pub_ns,
                        joints_publish_ns: joints_pub_ns,
                        fresh: fresh_odom as u32 | (fresh_joints as u32) << 1,
                        reserved2: 0,
                    };
                    let _ = publish(&sp_pub, msg);
                    last_sent = Some(msg);
                    let sent = monotonic_ns();
                    // Samples from before the patrol started were waiting,
                    // not in flight.
                    if fresh_odom && odom_pub_ns >= t0 {
                        e2e_odom.record(sent.saturating_sub(odom_pub_ns));
                    }
                    if fresh_joints && joints_pub_ns >= t0 {
                        e2e_joints.record(sent.saturating_sub(joints_pub_ns));
                    }
                    fresh_odom = false;
                    fresh_joints = false;
                }
                if out.trigger != Trigger::None {
                    let _ = publish(
                        &trig_pub,
                        TriggerMsg {
                            seq: k,
                            stamp_ns: now_abs,
                            kind: if out.trigger == Trigger::View { 1 } else { 2 },
                            step: out.view.map(|v| v.step as u32).unwrap_or(0),
                        },
                    );
                }
                if k.is_multiple_of(10) || out.core.mode == Mode::Faulted {
                    let c = exec.counters();
                    let _ = publish(
                        &status_pub,
                        StatusMsg {
                            seq: k,
                            stamp_ns: now_abs,
                            tick: k,
                            mode: out.core.mode as u8,
                            hold: out.core.hold as u8,
                            fault: out.core.fault as u8,
                            finished: exec.finished() as u8,
                            step: out.step as u32,
                            views_on_time: c.views_on_time as u32,
                            views_late: c.views_late as u32,
                            views_missed: (c.views_not_adopted + c.views_overtaken) as u32,
                            adopted: exec.core().counters().adopted as u32,
                            late_plans: c.late_plans as u32,
                            rejected: (odom_v.rejected().total() + joints_v.rejected().total())
                                as u32,
                            reserved: 0,
                        },
                    );
                }
                telemetry
                    .tick_compute
                    .record(t_start.elapsed().as_nanos() as u64);
                if rec_tx
                    .push(TickRecord {
                        input,
                        delivered,
                        output: out,
                    })
                    .is_err()
                {
                    lat.recording_dropped += 1;
                }
                views.extend(out.settled);
                views.extend(out.view);
                executed.extend(out.executed(&input));
                k += 1;
                if out.core.mode == Mode::Faulted {
                    if fault_ms.is_none() {
                        lat.faulted_at_ns = wake;
                        let at = arm_dead_at.load(Ordering::Acquire);
                        fault_ms = Some(if at > 0 {
                            wake.saturating_sub(at) as f64 / 1e6
                        } else {
                            f64::NAN
                        });
                    }
                    if out.core.publish {
                        if lat.fault_to_rest_ms.is_some() {
                            lat.published_after_rest += 1;
                        }
                        lat.fault_brake_setpoints += 1;
                    }
                    if lat.fault_to_rest_ms.is_none()
                        && out.core.setpoint.qd.as_slice().iter().all(|v| *v == 0.0)
                    {
                        lat.fault_to_rest_ms =
                            Some(wake.saturating_sub(lat.faulted_at_ns) as f64 / 1e6);
                    }
                    // A fault ends the run once the brake has stopped the arm;
                    // it is the cause whatever else was asked.
                    if !matches!(cause, Some(StopCause::Signal(_))) {
                        cause = Some(StopCause::Faulted(out.core.fault));
                    }
                }
                if cause.is_some() && stopping_since.is_none() {
                    stopping_since = Some(k);
                }
                if let Some(since) = stopping_since {
                    let at_rest = out.core.setpoint.qd.as_slice().iter().all(|v| *v == 0.0);
                    let waited = k - since;
                    // At rest, and a few ticks more so the driver holds there;
                    // the brake takes seconds at most.
                    if (at_rest && waited > 10) || waited as f64 > 5.0 * exec_cfg.tick_hz {
                        break;
                    }
                }
            }
        }));
        lhvp_tick_alloc::mark_tick_thread(false);
        if let Some(probe) = cfg.tick_probe {
            probe(false);
        }
        lat.tick_alloc_fallbacks = lhvp_tick_alloc::tick_fallbacks();
        if looped.is_err() {
            cause = Some(StopCause::TickPanicked);
            if let Some(m) = last_sent {
                let sent = brake_out(&limits, m, &sp_pub, (period, t0), dof, &mut late_tx);
                seq += sent;
            }
        }
        stop_watch.store(true, Ordering::Release);
        stop_worker.store(true, Ordering::Release);
        stop_recorder.store(true, Ordering::Release);
        let worker_ok = worker.join().is_ok();
        let recorded = match recorder.join() {
            Ok(r) => r.map_err(SimError::from),
            Err(_) => Err(SimError::Thread("recorder")),
        };
        let watch_ok = watch.join().is_ok();
        if !worker_ok && cause.is_none_or(|c| !c.is_panic()) {
            cause = Some(StopCause::ThreadDied("planner worker"));
        }
        if !watch_ok && cause.is_none_or(|c| !c.is_panic()) {
            cause = Some(StopCause::ThreadDied("liveness watch"));
        }
        lat.rejected_odometry = odom_v.rejected().total();
        lat.rejected_joint_state = joints_v.rejected().total();
        lat.restarts_odometry = odom_v.restarts();
        lat.restarts_joint_state = joints_v.restarts();
        (recorded, k, fault_ms)
    });
    let cause = cause.unwrap_or(StopCause::Finished);
    lat.stop_cause = cause.describe();
    lat.exit_code = cause.exit_code();
    // setpoints.csv holds every setpoint sent, or its last line says where
    // and why it ends.
    lat.setpoints_sent = seq;
    lat.rss_at_start_kib = rss_at_start.load(Ordering::Relaxed);
    lat.rss_max_kib = rss_max.load(Ordering::Relaxed);
    lat.setpoints_in_file = setpoint_rows.load(Ordering::Acquire);
    if lat.setpoints_in_file < seq {
        let why = match &recorded {
            Err(e) => format!("the recorder stopped ({e}); {}", cause.describe()),
            Ok(_) if lat.recording_dropped > 0 => format!(
                "the recorder fell behind the tick, and {} ticks' records were dropped",
                lat.recording_dropped
            ),
            Ok(_) => format!(
                "they were sent after the recorder's last row ({})",
                cause.describe()
            ),
        };
        let f = cfg.out.join("setpoints.csv");
        // Best effort: a full disk that stopped the recorder stops this too.
        let _ = std::fs::OpenOptions::new()
            .append(true)
            .open(&f)
            .and_then(|mut w| {
                writeln!(w, "{}", setpoints_trailer(lat.setpoints_in_file, seq, &why))
            });
    }
    let mut recorded = recorded.map_err(|e| {
        SimError::Invalid(format!(
            "{e}; streaming ended with the arm braked to rest ({})",
            cause.describe()
        ))
    })?;
    recorded
        .mcap
        .flush()
        .map_err(|e| SimError::Invalid(format!("recording.mcap: {e}")))?;
    lat.driver_death_to_fault_ms = fault_ms.filter(|v| v.is_finite());
    lat.tick_jitter = telemetry.tick_jitter.percentiles();
    lat.tick_compute = telemetry.tick_compute.percentiles();
    lat.e2e_odometry = e2e_odom.percentiles();
    lat.e2e_joint_state = e2e_joints.percentiles();
    lat.ipc_raw = ipc_raw.percentiles();
    let (over_budget, planned_coverage, executed_coverage) = crate::sim::account(
        patrol,
        &planner,
        budget_s,
        &recorded,
        &executed,
        &mut telemetry,
    );
    // The summary's rejections: those the validators caught before the
    // tick, and any the tick's own checks caught.
    let mut core = exec.core().counters();
    core.odom_rejected += lat.rejected_odometry;
    core.joints_rejected += lat.rejected_joint_state;
    let run = crate::sim::SimRun {
        recorded,
        telemetry,
        counters: exec.counters(),
        core,
        violations: Vec::new(),
        setpoints_checked: 0,
        final_mode: exec.core().mode(),
        fault: exec.core().fault(),
        ticks,
        views,
        executed,
        params,
        over_budget,
        budget_s,
        poses,
        sim_s: ticks as f64 / exec_cfg.tick_hz,
        wall_s: monotonic_ns().saturating_sub(t0) as f64 * 1e-9,
        planned_coverage,
        executed_coverage,
    };
    let summary = summarize_as(
        patrol,
        cfg.runtime,
        cfg.method,
        &exec_cfg,
        crate::run_folder::RealClock {
            deadline_misses: lat.deadline_misses,
            odom_restarts: lat.restarts_odometry,
            joints_restarts: lat.restarts_joint_state,
        },
        &run,
    );
    write_rest(patrol, cfg.method, &run, &summary, &cfg.out)?;
    let lj = serde_json::to_string_pretty(&lat)
        .map_err(|e| SimError::Invalid(format!("latency.json: {e}")))?;
    std::fs::write(cfg.out.join("latency.json"), lj + "\n")
        .map_err(|e| SimError::Invalid(format!("latency.json: {e}")))?;
    Ok((summary, lat))
}

/// How a mock process runs.
#[derive(Clone, Debug)]
pub struct MockConfig {
    /// Service prefix.
    pub prefix: String,
    /// Patrol start, monotonic ns.
    pub start_ns: Option<u64>,
    /// Publish rate, Hz.
    pub rate_hz: f64,
    /// Stop after this long, s.
    pub max_s: f64,
    /// Where the mock arm writes its report (setpoints checked, violations).
    pub report: Option<PathBuf>,
    /// Executor tick rate, Hz (the mock arm checks setpoints at this period).
    pub tick_hz: f64,
    /// (mock arm) Publish `<prefix>/bench/ping` at this rate, Hz, until the
    /// patrol starts.
    pub ping_hz: Option<f64>,
}

/// The mock base as a process: walks the patrol path at `v_base` on the
/// real clock and publishes odometry, until `stop` or `max_s`.
pub fn run_mock_base(
    patrol: &Patrol,
    base_cfg: MockBaseConfig,
    cfg: &MockConfig,
    stop: &AtomicUsize,
) -> Result<u64, SimError> {
    // The role first, before any node or service: one per prefix, atomically.
    let _role = crate::bus::claim_role(&cfg.prefix, BASE_ROLE).map_err(ipc)?;
    let bus = Bus::join(&cfg.prefix, BASE_ROLE).map_err(ipc)?;
    let p = bus
        .publisher::<OdometryMsg>(&bus.services().odometry())
        .map_err(ipc)?;
    let mut base = MockBase::new(
        patrol.path.clone(),
        patrol.base_config(MockBaseConfig {
            rate_hz: cfg.rate_hz,
            ..base_cfg
        }),
    );
    let t0 = cfg.start_ns.unwrap_or_else(monotonic_ns);
    let period = (1e9 / cfg.rate_hz) as u64;
    let mut deadline = monotonic_ns();
    let end = t0 + (cfg.max_s * 1e9) as u64;
    let mut sent = 0;
    let mut last_seq = None;
    while stop.load(Ordering::Acquire) == 0 && deadline < end {
        deadline += period;
        sleep_until_ns(deadline);
        let now = monotonic_ns();
        let t = TimeNs(now.saturating_sub(t0));
        if let Some(o) = base.poll(t)
            && last_seq != Some(o.seq)
        {
            last_seq = Some(o.seq);
            publish(
                &p,
                OdometryMsg {
                    seq: o.seq + 1,
                    stamp_ns: t0 + o.stamp.0,
                    x_m: o.pose.x_m,
                    y_m: o.pose.y_m,
                    yaw_rad: o.pose.yaw_rad,
                    v_mps: o.v_mps,
                    yaw_rate_rps: o.yaw_rate_rps,
                    publish_ns: monotonic_ns(),
                },
            )
            .map_err(ipc)?;
            sent += 1;
        }
    }
    Ok(sent)
}

/// The mock arm's report.
#[derive(Clone, Debug, Serialize)]
pub struct ArmReport {
    /// Setpoints received and checked.
    pub setpoints_checked: u64,
    /// Setpoints rejected by validation.
    pub rejected: u64,
    /// Of those: from the future, sequence or stamp backwards, other.
    pub rejected_why: String,
    /// Limit violations the independent checker found.
    pub violations: Vec<String>,
    /// Joint states published.
    pub joint_states: u64,
    /// Gaps in the setpoint sequence (setpoints lost on the way), and
    /// changes of writer.
    pub gaps: u64,
    /// Setpoints refused, not followed: beyond a limit, or, after a gap,
    /// not continuing from the arm's state (each also a violation).
    pub refused: u64,
}

/// The mock arm as a process: takes every setpoint in order, tracks it,
/// checks it with the independent checker, publishes joint state at its
/// rate; on `stop` writes its report.
pub fn run_mock_arm(
    patrol: &Patrol,
    arm_cfg: MockArmConfig,
    cfg: &MockConfig,
    stop: &AtomicUsize,
) -> Result<ArmReport, SimError> {
    // The role first, before any node or service: one per prefix, atomically.
    let _role = crate::bus::claim_role(&cfg.prefix, ARM_ROLE).map_err(ipc)?;
    let bus = Bus::join(&cfg.prefix, ARM_ROLE).map_err(ipc)?;
    let s = bus.services().clone();
    let sub = bus
        .subscriber::<JointSetpointMsg>(&s.joint_setpoint())
        .map_err(ipc)?;
    let p = bus
        .publisher::<JointStateMsg>(&s.joint_state())
        .map_err(ipc)?;
    let ping = match cfg.ping_hz {
        Some(_) => Some(
            bus.publisher::<lhvp_msgs::PingMsg>(&s.ping())
                .map_err(ipc)?,
        ),
        None => None,
    };
    let ping_period = cfg.ping_hz.map(|h| (1e9 / h) as u64).unwrap_or(u64::MAX);
    let mut next_ping = monotonic_ns();
    let mut ping_seq = 0;
    let limits = &patrol.robot.robot.limits;
    let dof = limits.len();
    let mut arm = MockArm::new(
        limits,
        patrol.q_start,
        MockArmConfig {
            rate_hz: cfg.rate_hz,
            setpoint_dt_s: 1.0 / cfg.tick_hz,
            ..arm_cfg
        },
    );
    let mut v = Validator::new(dof, MAX_FUTURE_SKEW_NS);
    let t0 = cfg.start_ns.unwrap_or_else(monotonic_ns);
    let end = t0 + (cfg.max_s * 1e9) as u64;
    let mut seq = 0u64;
    let mut last_state = None;
    let mut last_sp: Option<(u128, u64)> = None;
    let mut report_err = None;
    while stop.load(Ordering::Acquire) == 0 && monotonic_ns() < end {
        let now = monotonic_ns();
        let t = TimeNs(now.saturating_sub(t0));
        // Every setpoint, in order: the checker differentiates the sequence.
        loop {
            match sub.receive() {
                Ok(Some(m)) => {
                    let from = m.header().publisher_id().value();
                    // Against the clock read now: a setpoint published after
                    // `now` (this process preempted or stopped meanwhile) is
                    // not from the future.
                    if let Ok(sp) = v.from_source(from).setpoint(&m, monotonic_ns()) {
                        // A gap in the sequence, or another writer (whose
                        // sequence says nothing of this one's): the next
                        // setpoint must continue from the arm's state.
                        match last_sp {
                            Some((id, s)) if id == from && m.seq > s + 1 => arm.gap(m.seq - s - 1),
                            Some((id, s)) if id != from || m.seq != s + 1 => arm.gap(0),
                            _ => {}
                        }
                        last_sp = Some((from, m.seq));
                        arm.send(t, &sp);
                    }
                }
                Ok(None) => break,
                Err(e) => {
                    report_err = Some(format!("{e:?}"));
                    break;
                }
            }
        }
        if let Some(j) = arm.poll(t)
            && last_state != Some(j.seq)
        {
            last_state = Some(j.seq);
            seq += 1;
            let _ = publish(
                &p,
                JointStateMsg {
                    seq,
                    stamp_ns: t0 + j.stamp.0,
                    n_joints: dof as u32,
                    reserved: 0,
                    q: to_array(&j.q),
                    qd: to_array(&j.qd),
                    publish_ns: monotonic_ns(),
                },
            );
        }
        if let Some(pp) = &ping
            && monotonic_ns() >= next_ping
            && monotonic_ns() < t0
        {
            ping_seq += 1;
            let _ = publish(
                pp,
                lhvp_msgs::PingMsg {
                    seq: ping_seq,
                    publish_ns: monotonic_ns(),
                },
            );
            next_ping += ping_period;
        }
        std::thread::sleep(Duration::from_micros(200));
    }
    let report = ArmReport {
        setpoints_checked: arm.received(),
        rejected: v.rejected().total(),
        rejected_why: format!("{:?}", v.rejected()),
        violations: arm.violations().iter().map(|x| format!("{x:?}")).collect(),
        joint_states: seq,
        gaps: arm.gaps(),
        refused: arm.refused(),
    };
    if let Some(f) = &cfg.report {
        let json = serde_json::to_string_pretty(&report)
            .map_err(|e| SimError::Invalid(format!("{}: {e}", f.display())))?;
        std::fs::write(f, json + "\n")
            .map_err(|e| SimError::Invalid(format!("{}: {e}", f.display())))?;
    }
    if let Some(e) = report_err {
        return Err(SimError::Invalid(format!("receiving setpoints: {e}")));
    }
    Ok(report)
}
