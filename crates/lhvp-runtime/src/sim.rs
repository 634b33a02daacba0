//! The simulation runtime: the tick, the planner worker and the mock
//! hardware in one process on a manual clock, faster than real time and
//! bit-for-bit repeatable.
//!
//! Repeatable because nothing depends on how fast the worker is: the tick
//! takes a plan only at the adoption tick the request named (as the
//! real-time runtime does), and at that tick the manual clock waits for the
//! worker instead of declaring the plan late; the worker's budget is work
//! (M candidates per view), not wall time. Wall-clock planner times are
//! still measured, and the plans that would have missed their budget on
//! the real clock are counted.

use std::io::{Seek, Write};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use lhvp_hw::{
    ArmDriver, MockArm, MockArmConfig, MockBase, MockBaseConfig, OdometrySource, TimeNs,
};
use lhvp_plan::{Method, PlannerParams};

use lhvp_exec::executor::Executor;
use lhvp_exec::telemetry::Telemetry;
use lhvp_exec::tick::{ExecConfig, Mode, TickInput};
use lhvp_exec::worker::{Budget, WorkerJob, handoff, run_worker};
use lhvp_record::record::{RecorderJob, TickRecord, run_recorder};

use crate::patrol::{Patrol, PatrolRun, RunError, Setup, account, setup};

/// How a simulated patrol runs.
#[derive(Clone, Copy, Debug)]
pub struct SimConfig {
    /// Executor settings.
    pub exec: ExecConfig,
    /// Mock base (its speed is set from the planner's `v_base`).
    pub base: MockBaseConfig,
    /// Mock arm.
    pub arm: MockArmConfig,
    /// Planning method.
    pub method: Method,
    /// The planning budget as a fraction of `T_step`: a plan is due this
    /// long after its request. `None`: the schedule's
    /// [`Schedule::default_budget_fraction`].
    pub budget_fraction: Option<f64>,
    /// Threads that score the planner's candidates (the plans do not
    /// depend on it): every core by default; 1 where runs go side by side.
    pub planner_threads: usize,
    /// Time the run goes on after the base has finished or the executor
    /// faulted, s.
    pub tail_s: f64,
    /// Faults injected into the mock base: from, until (s), what.
    pub base_faults: [Option<(f64, f64, lhvp_hw::BaseFault)>; 4],
    /// Faults injected into the mock arm: from, until (s), what.
    pub arm_faults: [Option<(f64, f64, lhvp_hw::ArmFault)>; 4],
    /// Write the Foxglove channels into a run folder's recording.
    pub foxglove: bool,
    /// Serve them live on this address too (needs `foxglove`).
    pub foxglove_live: Option<std::net::SocketAddr>,
    /// The run's start on the wall clock, ns since the epoch, for the
    /// recording's log times (now when `None`; tests fix it so that two
    /// runs write the same bytes).
    pub start_unix_ns: Option<u64>,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            exec: ExecConfig::default(),
            base: MockBaseConfig::default(),
            arm: MockArmConfig::default(),
            method: Method::Lhvp,
            budget_fraction: None,
            planner_threads: lhvp_exec::worker::planner_threads(false),
            tail_s: 0.5,
            base_faults: [None; 4],
            arm_faults: [None; 4],
            foxglove: true,
            foxglove_live: None,
            start_unix_ns: None,
        }
    }
}

/// Where a simulated run writes.
pub struct SimSinks<'a, W: Write + Seek> {
    /// The MCAP recording.
    pub mcap: W,
    /// `setpoints.csv`.
    pub setpoints: Option<Box<dyn Write + Send + 'a>>,
    /// `camera_poses.csv`.
    pub camera_poses: Option<Box<dyn Write + Send + 'a>>,
    /// Metadata for the recording.
    pub metadata: std::collections::BTreeMap<String, String>,
    /// The run's start on the wall clock, ns since the epoch (the
    /// recording's log times are this plus the simulated time).
    pub start_unix_ns: u64,
    /// The recording's Foxglove channels, if wanted.
    pub foxglove: Option<lhvp_record::foxglove::FoxgloveJob<'a>>,
}

/// The recorder's job: the sinks, and no setpoints but the tick's (the
/// simulated tick never panics past its loop).
fn recorder_job<'a, W: Write + Seek>(
    patrol: &'a Patrol,
    sinks: SimSinks<'a, W>,
    init: lhvp_record::wire::ExecInit,
    expected_plans: usize,
) -> RecorderJob<'a, W> {
    RecorderJob {
        mcap: sinks.mcap,
        setpoints: sinks.setpoints,
        late_setpoints: None,
        setpoint_rows: None,
        camera_poses: sinks.camera_poses,
        robot: &patrol.robot.robot,
        init,
        metadata: sinks.metadata,
        expected_plans,
        start_unix_ns: sinks.start_unix_ns,
        foxglove: sinks.foxglove,
    }
}

/// The mock base and arm of a simulated patrol, with their faults.
fn mocks(
    patrol: &Patrol,
    cfg: &SimConfig,
    limits: &[lhvp_kin::JointLimits],
    dt: f64,
) -> (MockBase, MockArm) {
    let mut base = MockBase::new(patrol.path.clone(), patrol.base_config(cfg.base));
    let arm_cfg = MockArmConfig {
        setpoint_dt_s: dt,
        ..cfg.arm
    };
    let mut arm = MockArm::new(limits, patrol.q_start, arm_cfg);
    for (from, until, f) in cfg.base_faults.iter().flatten() {
        base.inject_for(TimeNs::from_secs(*from), TimeNs::from_secs(*until), *f);
    }
    for (from, until, f) in cfg.arm_faults.iter().flatten() {
        arm.inject_for(TimeNs::from_secs(*from), TimeNs::from_secs(*until), *f);
    }
    (base, arm)
}

/// A hard stop, in ticks: the walk, plus slack for stops and a late arm.
fn tick_limit(patrol: &Patrol, cfg: &SimConfig, params: &PlannerParams, tick_hz: f64) -> u64 {
    let total = patrol.path.length_m();
    let base_cfg = patrol.base_config(cfg.base);
    let walk_s = total / params.v_base_mps
        + if base_cfg.stop_every_m > 0.0 {
            (total / base_cfg.stop_every_m + 1.0) * base_cfg.stop_s
        } else {
            0.0
        };
    ((walk_s + 4.0 * params.t_step_s + 10.0) * tick_hz) as u64
}

/// The tick after which a simulated run ends, once known after tick `k`:
/// `tail_ticks` after the patrol is `done` (or a fault), but not before a
/// fault's brake has run to rest.
fn run_end(
    end_at: Option<u64>,
    k: u64,
    tail_ticks: u64,
    done: bool,
    out: &lhvp_exec::executor::ExecOutput,
) -> Option<u64> {
    let faulted = out.core.mode == Mode::Faulted;
    let mut end_at = match end_at {
        None if done || faulted => Some(k + 1 + tail_ticks),
        e => e,
    };
    // A fault's brake runs to rest before the run ends.
    if faulted && out.core.publish && end_at.is_some_and(|e| e <= k + 1) {
        end_at = Some(k + 2);
    }
    end_at
}

/// The manual clock waits for a plan due now, unless the worker has ended.
fn wait_for_plan(
    side: &lhvp_exec::worker::TickSide,
    worker_ended: &dyn Fn() -> bool,
) -> Result<(), RunError> {
    while !side.ready() {
        if worker_ended() {
            return Err(RunError::Thread("planner worker"));
        }
        std::thread::sleep(Duration::from_micros(20));
    }
    Ok(())
}

/// Hand `rec` to the recorder, waiting while its ring is full, unless the
/// recorder has ended.
fn push_waiting(
    tx: &mut rtrb::Producer<TickRecord>,
    mut rec: TickRecord,
    recorder_ended: &dyn Fn() -> bool,
) -> Result<(), RunError> {
    while let Err(rtrb::PushError::Full(r)) = tx.push(rec) {
        if recorder_ended() {
            return Err(RunError::Thread("recorder"));
        }
        rec = r;
        std::thread::sleep(Duration::from_micros(50));
    }
    Ok(())
}

/// Run one closed-loop patrol.
pub fn run_sim<W: Write + Seek + Send>(
    patrol: &Patrol,
    cfg: &SimConfig,
    sinks: SimSinks<'_, W>,
) -> Result<PatrolRun<W>, RunError> {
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
    let period = exec_cfg.period_ns();
    let dt = 1.0 / exec_cfg.tick_hz;
    let mut exec = Executor::new(
        exec_cfg,
        &limits,
        max_traj_s,
        patrol.path.clone(),
        init.pose_s.clone(),
        init.budget_ticks,
    );
    let (mut base, mut arm) = mocks(patrol, cfg, &limits, dt);

    let (mut tick_side, worker_side) = handoff(3, dt, max_traj_s);
    let (mut rec_tx, rec_rx) = lhvp_tick_alloc::resident_ring::<TickRecord>(8192);
    let (log_tx, log_rx) = std::sync::mpsc::channel();
    let stop_worker = AtomicBool::new(false);
    let stop_recorder = AtomicBool::new(false);
    let mut telemetry = Telemetry::default();
    let mut views = Vec::new();
    let mut executed = Vec::new();
    let wall = Instant::now();
    let tail_ticks = (cfg.tail_s * exec_cfg.tick_hz).ceil() as u64;
    let max_ticks = tick_limit(patrol, cfg, &params, exec_cfg.tick_hz);

    let job = WorkerJob {
        planner: &planner,
        method: cfg.method,
        path: &patrol.path,
        poses: &poses,
        limits: &limits,
        budget: Budget::Work,
        seen: patrol.carried_seen.as_ref(),
        boundary_reach_s,
        budget_ticks: init.budget_ticks,
        pose_s: &pose_s,
        threads: cfg.planner_threads,
        clock: crate::clock::WORKER_CLOCK,
    };
    let rjob = recorder_job(patrol, sinks, init, 2 * poses.len() + 8);

    let (ticks, recorded, thread_err) = std::thread::scope(|s| {
        let worker = s.spawn(|| run_worker(job, worker_side, log_tx, &stop_worker));
        let recorder = s.spawn(|| run_recorder(rjob, rec_rx, log_rx, &stop_recorder));
        let mut end_at: Option<u64> = None;
        let mut thread_err = None;
        let mut k = 0u64;
        while k < max_ticks && end_at.is_none_or(|e| k < e) {
            let now = TimeNs(k * period);
            // A plan due now: the manual clock waits for it.
            if exec.plan_due()
                && let Err(e) = wait_for_plan(&tick_side, &|| worker.is_finished())
            {
                thread_err = Some(e);
                break;
            }
            let input = TickInput {
                now,
                odom: base.poll(now),
                joints: arm.poll(now),
                driver_dead: false,
                base_dead: false,
                stop: false,
            };
            let t0 = Instant::now();
            let (out, delivered) = tick_side.exchange(&mut exec, &input);
            if out.core.publish {
                arm.send(now, &out.core.setpoint);
            }
            telemetry
                .tick_compute
                .record(t0.elapsed().as_nanos() as u64);

            let rec = TickRecord {
                input,
                delivered,
                output: out,
            };
            // The manual clock may wait for the recorder too.
            if let Err(e) = push_waiting(&mut rec_tx, rec, &|| recorder.is_finished()) {
                thread_err = Some(e);
                break;
            }
            views.extend(out.settled);
            views.extend(out.view);
            executed.extend(out.executed(&input));
            let done = exec.finished() && base.finished(now);
            end_at = run_end(end_at, k, tail_ticks, done, &out);
            k += 1;
        }
        stop_worker.store(true, Ordering::Release);
        stop_recorder.store(true, Ordering::Release);
        if worker.join().is_err() && thread_err.is_none() {
            thread_err = Some(RunError::Thread("planner worker"));
        }
        let recorded = recorder
            .join()
            .map_or(Err(RunError::Thread("recorder")), |r| {
                r.map_err(RunError::from)
            });
        (k, recorded, thread_err)
    });
    let recorded = recorded?;
    if let Some(e) = thread_err {
        return Err(e);
    }

    let (over_budget, planned_coverage, executed_coverage) = account(
        patrol,
        &planner,
        budget_s,
        &recorded,
        &executed,
        &mut telemetry,
    );
    Ok(PatrolRun {
        recorded,
        telemetry,
        counters: exec.counters(),
        core: exec.core().counters(),
        violations: arm.violations().to_vec(),
        setpoints_checked: arm.received(),
        final_mode: exec.core().mode(),
        fault: exec.core().fault(),
        ticks,
        views,
        executed,
        params,
        over_budget,
        budget_s,
        poses,
        sim_s: ticks as f64 * dt,
        wall_s: wall.elapsed().as_secs_f64(),
        planned_coverage,
        executed_coverage,
    })
}
