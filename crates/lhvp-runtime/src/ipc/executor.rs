//! The executor on the real clock: [`run_executor`] opens the services and
//! the run folder, starts the planner worker, the recorder, the liveness
//! watch (and the ping receiver) beside the tick, runs the real-time loop
//! ([`RtLoop`]) until a [`StopCause`] has braked the arm to rest, and
//! writes the run folder and `latency.json`.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};

use lhvp_exec::executor::{ExecOutput, ExecutedView, Executor, ViewEvent};
use lhvp_exec::telemetry::{Latency, Telemetry};
use lhvp_exec::tick::{Mode, TickInput};
use lhvp_exec::worker::{Budget, TickSide, WorkerJob, handoff, run_worker};
use lhvp_hw::TimeNs;
use lhvp_record::record::{
    Recorded, RecorderJob, SetpointRow, TickRecord, run_recorder, setpoints_trailer,
};

use super::bridge::Bridge;
use super::liveness::{self, Shared};
use super::stop::{StopCheck, brake_out, stop_cause};
use super::{
    EXECUTOR_ROLE, PanicSite, RunConfig, RunLatency, Severity, StopCause, Wakeup, apply_realtime,
    ipc,
};
use crate::clock::sleep_until_ns;
use crate::patrol::{Patrol, PatrolRun, RunError, Setup, setup};
use crate::run_folder::{RealClock, summarize_as, write_rest};
use crate::summary::Summary;
use crate::{Bus, monotonic_ns};

/// The recording's file type.
type Mcap = BufWriter<File>;

/// Run the executor until the patrol is done, or `stop` holds a signal's
/// number, or a fault, a thread's death or a time limit ends it (the
/// [`StopCause`] in [`RunLatency`]): then brake to rest, flush the
/// recording and write the run folder.
pub fn run_executor(
    patrol: &Patrol,
    cfg: &RunConfig,
    stop: &AtomicUsize,
    log: &mut dyn FnMut(Severity, &str),
) -> Result<(Summary, RunLatency), RunError> {
    cfg.realtime.validate()?;
    let st = setup(patrol, &cfg.exec, cfg.budget_fraction)?;
    // One executor per prefix, one writer per service: refused before the
    // run folder is touched. The role first, before any node or service:
    // one per prefix, atomically.
    let _role = crate::bus::claim_role(&cfg.prefix, EXECUTOR_ROLE).map_err(ipc)?;
    let bus = Bus::join(&cfg.prefix, EXECUTOR_ROLE).map_err(ipc)?;
    bus.refuse_if_alive(EXECUTOR_ROLE).map_err(ipc)?;
    let mut rt = RtLoop::new(cfg, stop, Bridge::open(&bus, st.limits.len())?, &st);
    let _claim = crate::run_folder::claim(&cfg.out)?;

    let tick_hz = st.exec_cfg.tick_hz;
    let mut exec = Executor::new(
        st.exec_cfg,
        &st.limits,
        st.max_traj_s,
        patrol.path.clone(),
        st.init.pose_s.clone(),
        st.init.budget_ticks,
    );
    // The brake after a panic on the tick sends setpoints the tick never
    // records: they reach setpoints.csv through this ring (10 s of them;
    // the brake takes about one).
    let (mut late_tx, late_rx) =
        lhvp_tick_alloc::resident_ring::<SetpointRow>((10.0 * tick_hz).ceil() as usize);
    let setpoint_rows = AtomicU64::new(0);
    let fox = crate::foxglove::FoxgloveParts::new(patrol, cfg.foxglove, cfg.foxglove_live)?;
    if let Some(port) = fox.live_port() {
        log(
            Severity::Info,
            &format!("Foxglove: ws://127.0.0.1:{port} (open it in Foxglove)"),
        );
    }
    let mut rjob = recorder_job(patrol, cfg, &st, late_rx, &setpoint_rows)?;
    rjob.foxglove = fox.job(patrol);
    let (mut tick_side, worker_side) = handoff(3, 1.0 / tick_hz, st.max_traj_s);
    let (mut rec_tx, rec_rx) = lhvp_tick_alloc::resident_ring::<TickRecord>(16_384);
    let (log_tx, log_rx) = std::sync::mpsc::channel();
    let sh = Shared::default();
    let job = WorkerJob {
        planner: &st.planner,
        method: cfg.method,
        path: &patrol.path,
        poses: &st.poses,
        limits: &st.limits,
        budget: Budget::Wall {
            ns: (0.9 * st.budget_s * 1e9) as u64,
        },
        seen: patrol.carried_seen.as_ref(),
        boundary_reach_s: st.boundary_reach_s,
        budget_ticks: st.init.budget_ticks,
        pose_s: &st.init.pose_s,
        // All cores but the tick's.
        threads: lhvp_exec::worker::planner_threads(true),
        clock: crate::clock::WORKER_CLOCK,
    };
    let t0 = cfg
        .start_ns
        .unwrap_or_else(monotonic_ns)
        .max(monotonic_ns());
    rt.bridge.t0 = t0;
    // The wall clock at t0: the recording's log times are on the epoch.
    let start_unix_ns = (crate::clock::unix_now_ns() + t0).saturating_sub(monotonic_ns());
    rjob.start_unix_ns = start_unix_ns;
    rjob.metadata
        .insert("start_unix_ns".into(), start_unix_ns.to_string());
    rjob.metadata
        .insert("start_monotonic_ns".into(), t0.to_string());
    let mut ipc_raw = Latency::new();
    let recorded = std::thread::scope(|sc| {
        if cfg.ping {
            let (prefix, stop_watch, ipc_raw) = (&cfg.prefix, &sh.stop_watch, &mut ipc_raw);
            sc.spawn(move || liveness::ping(prefix, t0, stop_watch, ipc_raw));
        }
        let worker = sc.spawn(|| {
            run_worker(job, worker_side, log_tx, &sh.stop_worker);
            sh.panic_if_injected(PanicSite::Worker);
        });
        let recorder = sc.spawn(|| {
            let r = run_recorder(rjob, rec_rx, log_rx, &sh.stop_recorder);
            sh.panic_if_injected(PanicSite::Recorder);
            r
        });
        let watch = sc.spawn(|| liveness::watch(&cfg.prefix, t0, &sh));

        // Only the tick thread: the worker, recorder and watch threads were
        // started before, so they keep the default scheduler.
        for (sev, line) in apply_realtime(&cfg.realtime) {
            log(sev, &line);
        }
        let s = bus.services();
        log(
            Severity::Info,
            &format!(
                "waiting for the arm driver on `{}` (up to {} s) and the base on `{}`",
                s.joint_state(),
                cfg.init_timeout_s,
                s.odometry()
            ),
        );
        // The loop, with anything that panics on the tick caught: the arm is
        // then braked from the last setpoint sent, without the state the
        // panic may have left half-updated.
        let looped = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            let done = || {
                [
                    worker.is_finished(),
                    recorder.is_finished(),
                    watch.is_finished(),
                ]
            };
            rt.run(&sh, &mut exec, &mut tick_side, &mut rec_tx, &done);
        }));
        lhvp_tick_alloc::mark_tick_thread(false);
        if let Some(probe) = cfg.tick_probe {
            probe(false);
        }
        rt.lat.tick_alloc_fallbacks = lhvp_tick_alloc::tick_fallbacks();
        if looped.is_err() {
            rt.cause = Some(StopCause::TickPanicked);
            if let Some(m) = rt.bridge.last_sent {
                let p = rt.bridge.setpoint_publisher();
                let sent = brake_out(&st.limits, m, p, (rt.period, t0), rt.dof, &mut late_tx);
                rt.bridge.seq += sent;
            }
        }
        sh.stop_all();
        let worker_ok = worker.join().is_ok();
        let recorded = match recorder.join() {
            Ok(r) => r.map_err(RunError::from),
            Err(_) => Err(RunError::Thread("recorder")),
        };
        let watch_ok = watch.join().is_ok();
        for (ok, name) in [(worker_ok, "planner worker"), (watch_ok, "liveness watch")] {
            if !ok && rt.cause.is_none_or(|c| !c.is_panic()) {
                rt.cause = Some(StopCause::ThreadDied(name));
            }
        }
        recorded
    });
    let cause = rt.cause.unwrap_or(StopCause::Finished);
    rt.lat.rss_at_start_kib = sh.rss_at_start.load(Ordering::Relaxed);
    rt.lat.rss_max_kib = sh.rss_max.load(Ordering::Relaxed);
    rt.lat.ipc_raw = ipc_raw.percentiles();
    rt.lat.setpoints_in_file = setpoint_rows.load(Ordering::Acquire);
    rt.report(cause);
    append_trailer(cfg, &rt.lat, &recorded, cause);
    let mut recorded = recorded.map_err(|e| {
        RunError::Failed(format!(
            "{e}; streaming ended with the arm braked to rest ({})",
            cause.describe()
        ))
    })?;
    recorded
        .mcap
        .flush()
        .map_err(RunError::io(cfg.out.join("recording.mcap").display()))?;
    write_outputs(patrol, cfg, st, &exec, rt, recorded, t0)
}

/// The recorder's files and metadata, in the run folder.
fn recorder_job<'a>(
    patrol: &'a Patrol,
    cfg: &RunConfig,
    st: &Setup<'_>,
    late_setpoints: rtrb::Consumer<SetpointRow>,
    setpoint_rows: &'a AtomicU64,
) -> Result<RecorderJob<'a, Mcap>, RunError> {
    let create = |name: &str| {
        let f = cfg.out.join(name);
        File::create(&f)
            .map(BufWriter::new)
            .map_err(RunError::io(f.display()))
    };
    let mut metadata = BTreeMap::new();
    metadata.insert("runtime".into(), cfg.runtime.name().into());
    metadata.insert("scene".into(), patrol.scene.scene.name.clone());
    metadata.insert("path".into(), patrol.path.name.clone());
    metadata.insert("method".into(), cfg.method.name().into());
    metadata.insert("seed".into(), st.params.seed.to_string());
    Ok(RecorderJob {
        mcap: create("recording.mcap")?,
        setpoints: Some(Box::new(create("setpoints.csv")?)),
        late_setpoints: Some(late_setpoints),
        setpoint_rows: Some(setpoint_rows),
        camera_poses: Some(Box::new(create("camera_poses.csv")?)),
        robot: &patrol.robot.robot,
        init: st.init.clone(),
        metadata,
        expected_plans: 2 * st.poses.len() + 8,
        start_unix_ns: 0,
        foxglove: None,
    })
}

/// setpoints.csv holds every setpoint sent, or its last line says where
/// and why it ends (best effort: a full disk that stopped the recorder
/// stops this too).
fn append_trailer<T>(
    cfg: &RunConfig,
    lat: &RunLatency,
    recorded: &Result<T, RunError>,
    cause: StopCause,
) {
    let (rows, sent) = (lat.setpoints_in_file, lat.setpoints_sent);
    if rows >= sent {
        return;
    }
    let why = match recorded {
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
    let _ = std::fs::OpenOptions::new()
        .append(true)
        .open(&f)
        .and_then(|mut w| writeln!(w, "{}", setpoints_trailer(rows, sent, &why)));
}

/// The run folder's files and `latency.json`, from what the run recorded.
fn write_outputs(
    patrol: &Patrol,
    cfg: &RunConfig,
    st: Setup<'_>,
    exec: &Executor,
    mut rt: RtLoop<'_>,
    recorded: Recorded<Mcap>,
    t0: u64,
) -> Result<(Summary, RunLatency), RunError> {
    let (over_budget, planned_coverage, executed_coverage) = crate::patrol::account(
        patrol,
        &st.planner,
        st.budget_s,
        &recorded,
        &rt.executed,
        &mut rt.telemetry,
    );
    // The summary's rejections: those the validators caught before the
    // tick, and any the tick's own checks caught.
    let mut core = exec.core().counters();
    core.odom_rejected += rt.lat.rejected_odometry;
    core.joints_rejected += rt.lat.rejected_joint_state;
    let lat = rt.lat;
    let run = PatrolRun {
        recorded,
        telemetry: rt.telemetry,
        counters: exec.counters(),
        core,
        violations: Vec::new(),
        setpoints_checked: 0,
        final_mode: exec.core().mode(),
        fault: exec.core().fault(),
        ticks: rt.k,
        views: rt.views,
        executed: rt.executed,
        params: st.params,
        over_budget,
        budget_s: st.budget_s,
        poses: st.poses,
        sim_s: rt.k as f64 / st.exec_cfg.tick_hz,
        wall_s: monotonic_ns().saturating_sub(t0) as f64 * 1e-9,
        planned_coverage,
        executed_coverage,
    };
    let clock = RealClock {
        deadline_misses: lat.deadline_misses,
        odom_restarts: lat.restarts_odometry,
        joints_restarts: lat.restarts_joint_state,
    };
    let summary = summarize_as(patrol, cfg.runtime, cfg.method, &st.exec_cfg, clock, &run);
    write_rest(patrol, cfg.method, &run, &summary, &cfg.out)?;
    let lj = serde_json::to_string_pretty(&lat)
        .map_err(|e| RunError::Failed(format!("latency.json: {e}")))?;
    let f = cfg.out.join("latency.json");
    std::fs::write(&f, lj + "\n").map_err(RunError::io(f.display()))?;
    Ok((summary, lat))
}

/// The real-time loop: what it carries from one tick to the next, and what
/// it reports after. Everything it touches on the tick is allocated and
/// made resident before the start.
struct RtLoop<'a> {
    cfg: &'a RunConfig,
    /// A signal's number once one asked for the stop.
    stop: &'a AtomicUsize,
    bridge: Bridge,
    period: u64,
    tick_hz: f64,
    dof: usize,
    /// The next tick's deadline, CLOCK_MONOTONIC ns.
    deadline: u64,
    last_wake: Option<u64>,
    /// Ticks done.
    k: u64,
    /// Why streaming ends; the first cause wins but for a fault.
    cause: Option<StopCause>,
    /// The tick at which a stop cause was first seen.
    stopping_since: Option<u64>,
    /// From the driver's death to Faulted, ms (NaN: faulted otherwise).
    fault_ms: Option<f64>,
    lat: RunLatency,
    telemetry: Telemetry,
    views: Vec<ViewEvent>,
    executed: Vec<ExecutedView>,
}

impl<'a> RtLoop<'a> {
    fn new(cfg: &'a RunConfig, stop: &'a AtomicUsize, bridge: Bridge, st: &Setup<'_>) -> Self {
        // Reserved and resident before the start: the tick pushes into
        // these without allocating or a page fault (at most a settled and a
        // new view per base pose).
        let views = 2 * st.poses.len() + 8;
        Self {
            cfg,
            stop,
            bridge,
            period: st.exec_cfg.period_ns(),
            tick_hz: st.exec_cfg.tick_hz,
            dof: st.limits.len(),
            deadline: 0,
            last_wake: None,
            k: 0,
            cause: None,
            stopping_since: None,
            fault_ms: None,
            lat: RunLatency {
                wakeup: cfg.wakeup.describe(),
                tick_hz: st.exec_cfg.tick_hz,
                ..RunLatency::default()
            },
            telemetry: Telemetry::default(),
            views: lhvp_tick_alloc::resident_vec(views),
            executed: lhvp_tick_alloc::resident_vec(views),
        }
    }

    /// Tick until a stop cause has braked the arm to rest. `done` says
    /// which of the worker, recorder and watch threads have ended.
    fn run(
        &mut self,
        sh: &Shared,
        exec: &mut Executor,
        side: &mut TickSide,
        rec: &mut rtrb::Producer<TickRecord>,
        done: &dyn Fn() -> [bool; 3],
    ) {
        let t0 = self.bridge.t0;
        self.deadline = monotonic_ns().max(t0);
        let max_ticks = (self.cfg.max_s * self.tick_hz) as u64;
        let init_ticks = (self.cfg.init_timeout_s * self.tick_hz) as u64;
        let inject = self
            .cfg
            .inject_panic
            .map(|(site, after_s)| (site, (after_s * self.tick_hz).round().max(0.0) as u64));
        let probe = self.cfg.tick_probe.unwrap_or(|_| {});
        lhvp_tick_alloc::mark_tick_thread(true);
        loop {
            probe(false);
            let wake = self.wait();
            probe(true);
            let t_start = std::time::Instant::now();
            if let Some((site, at)) = inject
                && self.k == at
            {
                if site == PanicSite::Tick {
                    panic!("injected panic (--inject-panic tick)");
                }
                sh.inject(site);
            }
            if self.cause.is_none() {
                let [worker, recorder, watch] = done();
                self.cause = stop_cause(&StopCheck {
                    signal: self.stop.load(Ordering::Acquire),
                    worker_ended: worker,
                    recorder_ended: recorder,
                    watch_ended: watch,
                    arm_dead: sh.arm_dead.load(Ordering::Acquire),
                    tick: self.k,
                    max_ticks,
                    init_ticks,
                    mode: exec.core().mode(),
                    finished: exec.finished(),
                });
            }
            let (odom, joints) = self.bridge.read(wake);
            let input = TickInput {
                now: TimeNs(wake.saturating_sub(t0)),
                odom,
                joints,
                driver_dead: sh.arm_dead.load(Ordering::Acquire),
                base_dead: sh.base_dead.load(Ordering::Acquire),
                stop: self.cause.is_some(),
            };
            let (out, delivered) = side.exchange(exec, &input);
            self.send(&out, exec, wake);
            self.telemetry
                .tick_compute
                .record(t_start.elapsed().as_nanos() as u64);
            let record = TickRecord {
                input,
                delivered,
                output: out,
            };
            if rec.push(record).is_err() {
                self.lat.recording_dropped += 1;
            }
            self.views.extend(out.settled);
            self.views.extend(out.view);
            self.executed.extend(out.executed(&input));
            self.k += 1;
            if out.core.mode == Mode::Faulted {
                self.on_fault(&out, wake, sh.arm_dead_at.load(Ordering::Acquire));
            }
            if self.braked_to_rest(&out) {
                break;
            }
        }
    }

    /// Wait for the next deadline; its lateness, the gap since the last
    /// wake-up and a missed deadline are counted. Returns the wake-up.
    fn wait(&mut self) -> u64 {
        self.deadline += self.period;
        match self.cfg.wakeup {
            Wakeup::Sleep => sleep_until_ns(self.deadline),
            Wakeup::SleepThenSpin { spin_us } => {
                sleep_until_ns(self.deadline.saturating_sub(spin_us * 1000));
                while monotonic_ns() < self.deadline {
                    std::hint::spin_loop();
                }
            }
        }
        let wake = monotonic_ns();
        let late = wake.saturating_sub(self.deadline);
        self.telemetry.tick_jitter.record(late);
        let gap = self.last_wake.map_or(0, |w| wake.saturating_sub(w));
        self.last_wake = Some(wake);
        self.lat.max_tick_gap_ns = self.lat.max_tick_gap_ns.max(gap);
        if gap > self.cfg.max_tick_gap_ns && self.cause.is_none() {
            self.cause = Some(StopCause::Stalled(gap / 1_000_000));
        }
        if late > self.period {
            self.lat.deadline_misses += 1;
            // Keep the absolute schedule, but do not try to catch up a
            // backlog of ticks.
            self.deadline = wake;
        }
        wake
    }

    /// Publish what the tick decided: its setpoint, its camera trigger,
    /// and every tenth tick (and every faulted one) the status.
    fn send(&mut self, out: &ExecOutput, exec: &Executor, wake: u64) {
        if out.core.publish {
            self.bridge.send_setpoint(&out.core.setpoint, wake);
        }
        self.bridge.send_trigger(out, self.k, wake);
        if self.k.is_multiple_of(10) || out.core.mode == Mode::Faulted {
            self.bridge.send_status(out, exec, self.k, wake);
        }
    }

    /// A faulted tick: the time from the driver's death (`arm_dead_at`, 0
    /// if it did not die) to the fault, the brake's setpoints, the time to
    /// rest; the fault is the cause whatever else was asked but a signal.
    fn on_fault(&mut self, out: &ExecOutput, wake: u64, arm_dead_at: u64) {
        let lat = &mut self.lat;
        if self.fault_ms.is_none() {
            lat.faulted_at_ns = wake;
            self.fault_ms = Some(if arm_dead_at > 0 {
                wake.saturating_sub(arm_dead_at) as f64 / 1e6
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
        if lat.fault_to_rest_ms.is_none() && at_rest(out) {
            lat.fault_to_rest_ms = Some(wake.saturating_sub(lat.faulted_at_ns) as f64 / 1e6);
        }
        // A fault ends the run once the brake has stopped the arm.
        if !matches!(self.cause, Some(StopCause::Signal(_))) {
            self.cause = Some(StopCause::Faulted(out.core.fault));
        }
    }

    /// Once a stop cause holds: at rest, and a few ticks more so the driver
    /// holds there, or 5 s of braking at most (the brake takes seconds).
    fn braked_to_rest(&mut self, out: &ExecOutput) -> bool {
        if self.cause.is_some() && self.stopping_since.is_none() {
            self.stopping_since = Some(self.k);
        }
        let Some(since) = self.stopping_since else {
            return false;
        };
        let waited = self.k - since;
        (at_rest(out) && waited > 10) || waited as f64 > 5.0 * self.tick_hz
    }

    /// Fill in what the loop measured, once it has ended with `cause`.
    fn report(&mut self, cause: StopCause) {
        let lat = &mut self.lat;
        lat.stop_cause = cause.describe();
        lat.exit_code = cause.exit_code();
        lat.setpoints_sent = self.bridge.seq;
        lat.receive_errors = self.bridge.receive_errors;
        [lat.rejected_odometry, lat.rejected_joint_state] = self.bridge.rejected();
        [lat.restarts_odometry, lat.restarts_joint_state] = self.bridge.restarts();
        lat.driver_death_to_fault_ms = self.fault_ms.filter(|v| v.is_finite());
        lat.tick_jitter = self.telemetry.tick_jitter.percentiles();
        lat.tick_compute = self.telemetry.tick_compute.percentiles();
        let [odom, joints] = self.bridge.e2e();
        lat.e2e_odometry = odom.percentiles();
        lat.e2e_joint_state = joints.percentiles();
    }
}

/// The setpoint a tick sent is at rest.
fn at_rest(out: &ExecOutput) -> bool {
    out.core.setpoint.qd.as_slice().iter().all(|v| *v == 0.0)
}
