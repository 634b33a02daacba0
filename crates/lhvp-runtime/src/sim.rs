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
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use lhvp_hw::{
    ArmDriver, MockArm, MockArmConfig, MockBase, MockBaseConfig, OdometrySource, TimeNs,
};
use lhvp_io::{LoadedRobot, LoadedScene};
use lhvp_kin::JointVec;
use lhvp_motion::Violation;
use lhvp_plan::{Method, PlanError, Planner, PlannerParams, RayBundle, SceneCollider};
use lhvp_world::{BasePath, Camera, Pose2, VoxelGrid};

use lhvp_exec::executor::{ExecCounters, ExecutedView, Executor, ViewEvent};
use lhvp_exec::telemetry::Telemetry;
use lhvp_exec::tick::{Counters, ExecConfig, FaultReason, Mode, Schedule, TickInput};
use lhvp_exec::worker::{Budget, PIPELINE_MARGIN_S, WorkerJob, handoff, run_worker};
use lhvp_record::record::{RecordError, Recorded, RecorderJob, TickRecord, run_recorder};
use lhvp_record::wire::ExecInit;

/// Why a patrol could not be set up or run.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A file did not load.
    #[error(transparent)]
    Load(#[from] lhvp_io::LoadError),
    /// The planner refused its inputs.
    #[error(transparent)]
    Plan(#[from] PlanError),
    /// The recording failed.
    #[error(transparent)]
    Record(#[from] RecordError),
    /// A name or setting is not valid.
    #[error("{0}")]
    Invalid(String),
    /// A thread of the runtime died.
    #[error("the {0} thread stopped unexpectedly")]
    Thread(&'static str),
    /// iceoryx2 refused a node, a service, a port or a role.
    #[error(transparent)]
    Ipc(#[from] lhvp_msgs::IpcError),
    /// A file of the run could not be written or read.
    #[error("{file}: {source}")]
    Io {
        /// The file.
        file: String,
        /// Why.
        #[source]
        source: std::io::Error,
    },
}

impl SimError {
    /// An IO error on `file`.
    pub fn io(file: impl std::fmt::Display) -> impl FnOnce(std::io::Error) -> Self {
        let file = file.to_string();
        move |source| Self::Io { file, source }
    }
}

/// What to load for a patrol.
#[derive(Clone, Debug, Default)]
pub struct PatrolSpec {
    /// A scene file, or a built-in scene name.
    pub scene: String,
    /// The path, by name.
    pub path: String,
    /// Robot config; the built-in Spot when `None`.
    pub robot: Option<PathBuf>,
    /// Planner config; the built-in defaults when `None`.
    pub planner: Option<PathBuf>,
}

/// A loaded patrol: the robot, the scene and its models, the path, the
/// planner parameters and the start configuration.
pub struct Patrol {
    /// The robot and its camera.
    pub robot: LoadedRobot,
    /// The scene.
    pub scene: LoadedScene,
    /// The path walked.
    pub path: BasePath,
    /// Planner parameters (the robot's collision margin applied).
    pub params: PlannerParams,
    /// The information-gain camera (downsampled).
    pub camera: Camera,
    /// Arm configuration at the start.
    pub q_start: JointVec,
    /// Labeled voxel grid.
    pub grid: VoxelGrid,
    /// Exact scene collider.
    pub collider: SceneCollider,
    /// Camera rays.
    pub bundle: RayBundle,
    /// What earlier patrols of the same path saw: the sim's planner starts
    /// from it (the multiple-patrol experiment). `None`: a first patrol.
    pub carried_seen: Option<lhvp_plan::SeenSet>,
}

impl Patrol {
    /// Load everything a patrol needs.
    pub fn load(spec: &PatrolSpec) -> Result<Self, SimError> {
        let robot = lhvp_io::load_robot(spec.robot.as_deref())?;
        let planner_cfg = lhvp_io::load_planner(spec.planner.as_deref())?;
        let scene = lhvp_io::load_scene(&spec.scene)?;
        let Some(path) = scene.scene.path(&spec.path).cloned() else {
            let names: Vec<&str> = scene.scene.paths.iter().map(|p| p.name.as_str()).collect();
            return Err(SimError::Invalid(format!(
                "scene `{}` has no path `{}` (paths: {})",
                scene.scene.name,
                spec.path,
                names.join(", ")
            )));
        };
        let mut params = planner_cfg.params;
        params.collision_margin_m = robot.collision_margin_m;
        let camera = robot
            .camera
            .downsampled(robot.ray_downsample)
            .map_err(|e| SimError::Invalid(format!("{}: {e}", robot.files[3])))?;
        let Some(q_start) = robot.robot.pose(&planner_cfg.start_pose) else {
            return Err(SimError::Invalid(format!(
                "{}: start_pose `{}` is not a pose of the robot config {}",
                planner_cfg.file, planner_cfg.start_pose, robot.files[0]
            )));
        };
        let grid = VoxelGrid::from_scene(&scene.scene);
        let collider = SceneCollider::new(&scene.scene);
        let bundle = RayBundle::new(&camera);
        Ok(Self {
            robot,
            scene,
            path,
            params,
            camera,
            q_start,
            grid,
            collider,
            bundle,
            carried_seen: None,
        })
    }

    /// Let the base stand still `stop_s` at every base pose, the first
    /// included (`params.stop_s`): every runtime's mock base stops so, and the
    /// planner knows the arm has `T_step + stop_s` to move. Refused unless
    /// finite and within [0, 60] s.
    pub fn set_stop_at_poses(&mut self, stop_s: f64) -> Result<(), SimError> {
        if !(stop_s.is_finite() && (0.0..=60.0).contains(&stop_s)) {
            return Err(SimError::Invalid(format!(
                "stop at poses {stop_s} s: allowed 0 ..= 60 s"
            )));
        }
        self.params.stop_s = stop_s;
        Ok(())
    }

    /// The mock base of this patrol: walking at `v_base`, stopping at every
    /// base pose when the patrol says so (over what `cfg` sets).
    pub fn base_config(&self, cfg: MockBaseConfig) -> MockBaseConfig {
        let mut c = MockBaseConfig {
            v_mps: self.params.v_base_mps,
            ..cfg
        };
        if self.params.stop_s > 0.0 {
            c.stop_every_m = self.params.spacing_m();
            c.stop_s = self.params.stop_s;
            c.stop_at_start = true;
        }
        c
    }

    /// The planner over this patrol's models, with `params`.
    pub fn planner(&self, params: PlannerParams) -> Result<Planner<'_>, PlanError> {
        Planner::new(
            &self.robot.robot,
            &self.grid,
            &self.collider,
            &self.bundle,
            params,
        )
    }
}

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
}

/// What a simulated run did.
pub struct SimRun<W> {
    /// What the recorder wrote and saw.
    pub recorded: Recorded<W>,
    /// Histograms.
    pub telemetry: Telemetry,
    /// Patrol counters.
    pub counters: ExecCounters,
    /// Tick counters.
    pub core: Counters,
    /// Setpoints the mock arm found beyond a limit (the independent check).
    pub violations: Vec<Violation>,
    /// Setpoints the mock arm received and checked.
    pub setpoints_checked: u64,
    /// Mode at the end.
    pub final_mode: Mode,
    /// Fault, if any.
    pub fault: FaultReason,
    /// Ticks run.
    pub ticks: u64,
    /// Every view that fell due.
    pub views: Vec<ViewEvent>,
    /// Where the base and arm were at each view taken.
    pub executed: Vec<ExecutedView>,
    /// The planner parameters used.
    pub params: PlannerParams,
    /// Plans whose wall-clock time exceeded the budget (they would have
    /// been late on the real clock).
    pub over_budget: u64,
    /// The budget, s.
    pub budget_s: f64,
    /// Base poses.
    pub poses: Vec<Pose2>,
    /// Simulated time, s.
    pub sim_s: f64,
    /// Wall time, s.
    pub wall_s: f64,
    /// Voxel-model coverage of the committed views as planned.
    pub planned_coverage: f64,
    /// Voxel-model coverage of the views as executed (measured base and arm).
    pub executed_coverage: f64,
}

/// What every runtime derives from a patrol: the executor's planner
/// parameters (reach bounded by the time the arm has after the budget, and
/// by the jerk-limited motion), its base poses and their arc lengths, and
/// the executor settings.
pub struct Setup<'a> {
    /// Planner parameters as the executor uses them.
    pub params: PlannerParams,
    /// The planner.
    pub planner: Planner<'a>,
    /// Base poses.
    pub poses: Vec<Pose2>,
    /// Executor settings.
    pub exec_cfg: ExecConfig,
    /// Planning budget, s.
    pub budget_s: f64,
    /// Longest trajectory the buffers hold, s.
    pub max_traj_s: f64,
    /// Joint limits.
    pub limits: Vec<lhvp_kin::JointLimits>,
    /// The executor's construction, as recorded.
    pub init: ExecInit,
    /// The arm's time to a view planned at a step boundary, when the
    /// planner's reach time is longer (pipelined), s.
    pub boundary_reach_s: Option<f64>,
}

/// Derive a runtime's [`Setup`].
pub fn setup<'a>(
    patrol: &'a Patrol,
    exec: &ExecConfig,
    budget_fraction: Option<f64>,
) -> Result<Setup<'a>, SimError> {
    let budget_fraction = budget_fraction.unwrap_or(exec.schedule.default_budget_fraction());
    if !(exec.tick_hz >= 100.0 && exec.tick_hz <= 1000.0) {
        return Err(SimError::Invalid(format!(
            "tick rate {} Hz: allowed 100 ..= 1000 Hz",
            exec.tick_hz
        )));
    }
    if !(budget_fraction > 0.0 && budget_fraction < 1.0) {
        return Err(SimError::Invalid(format!(
            "budget fraction {budget_fraction}: allowed (0, 1)"
        )));
    }
    let mut params = patrol.params;
    let budget_s = params.t_step_s * budget_fraction;
    // From the request at P_k to the base at P_{k+1}: the stop at P_k and
    // the walk, less the planning budget. Pipelined, the motion starts at
    // the capture at P_k and has all of it; only a plan made at a boundary
    // (the first, or one after a hold) has the shorter time.
    let step_s = params.t_step_s + params.stop_s;
    // Pipelined, a view planned at a boundary (the first, or after a hold)
    // keeps the margin too: on the real clock the base's arrival at a pose
    // is seen up to an odometry period late, and the view would be.
    let boundary_reach_s = step_s
        - budget_s
        - if exec.schedule == Schedule::Pipelined {
            PIPELINE_MARGIN_S
        } else {
            0.0
        };
    params.reach_time_s = Some(if exec.schedule == Schedule::Pipelined {
        // Less the tick between the capture and the adoption, and the
        // odometry period by which the base's arrival can be seen late.
        step_s - PIPELINE_MARGIN_S
    } else {
        boundary_reach_s
    });
    params.jerk_limited_reach = true;
    let planner = patrol.planner(params)?;
    let poses = planner.poses(&patrol.path)?;
    let spacing = params.spacing_m();
    let total = patrol.path.length_m();
    let pose_s: Vec<f64> = (0..poses.len())
        .map(|k| (k as f64 * spacing).min(total))
        .collect();
    let mut exec_cfg = *exec;
    exec_cfg.dwell_timeout_ns = exec_cfg
        .dwell_timeout_ns
        .max((1.5 * (params.t_step_s + params.stop_s) * 1e9) as u64);
    let budget_ticks = (budget_s * exec_cfg.tick_hz).round() as u64;
    let max_traj_s = 3.0 * params.t_step_s;
    let limits = patrol.robot.robot.limits.clone();
    let init = ExecInit {
        cfg: exec_cfg,
        limits: limits.clone(),
        max_trajectory_s: max_traj_s,
        path: patrol.path.clone(),
        pose_s,
        budget_ticks,
    };
    Ok(Setup {
        params,
        planner,
        poses,
        exec_cfg,
        budget_s,
        max_traj_s,
        limits,
        init,
        boundary_reach_s: (exec.schedule == Schedule::Pipelined).then_some(boundary_reach_s),
    })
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
) -> Result<(), SimError> {
    while !side.ready() {
        if worker_ended() {
            return Err(SimError::Thread("planner worker"));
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
) -> Result<(), SimError> {
    while let Err(rtrb::PushError::Full(r)) = tx.push(rec) {
        if recorder_ended() {
            return Err(SimError::Thread("recorder"));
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
) -> Result<SimRun<W>, SimError> {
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
    let rjob = RecorderJob {
        mcap: sinks.mcap,
        setpoints: sinks.setpoints,
        // The simulated tick never panics past its loop: every setpoint is
        // a tick's.
        late_setpoints: None,
        setpoint_rows: None,
        camera_poses: sinks.camera_poses,
        robot: &patrol.robot.robot,
        init,
        metadata: sinks.metadata,
        expected_plans: 2 * poses.len() + 8,
    };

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
            thread_err = Some(SimError::Thread("planner worker"));
        }
        let recorded = recorder
            .join()
            .map_or(Err(SimError::Thread("recorder")), |r| {
                r.map_err(SimError::from)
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
    Ok(SimRun {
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

/// After a run: planner times into the histograms, the plans over budget,
/// and the voxel-model coverage of the committed views as planned and as
/// executed.
pub(crate) fn account<W>(
    patrol: &Patrol,
    planner: &Planner<'_>,
    budget_s: f64,
    recorded: &Recorded<W>,
    executed: &[ExecutedView],
    telemetry: &mut Telemetry,
) -> (u64, f64, f64) {
    let budget_ns = (budget_s * 1e9) as u64;
    let mut over_budget = 0;
    for p in &recorded.plans {
        let ns = p.plan_ns + p.motion_ns;
        telemetry.planner.record(ns);
        if ns > budget_ns {
            over_budget += 1;
            telemetry.plan_lateness.record(ns - budget_ns);
        }
    }
    // Coverage in the planner's voxel model: the committed views as
    // planned, and as executed.
    let total_vox = patrol.grid.surface_count().max(1) as f64;
    let mut seen = planner.empty_seen();
    for p in &recorded.plans {
        if let Some(v) = &p.view {
            planner.observe(&v.base, &v.q, &mut seen);
        }
    }
    let planned_coverage = seen.len() as f64 / total_vox;
    let mut seen = planner.empty_seen();
    for e in executed {
        planner.observe(&e.base, &e.q, &mut seen);
    }
    let executed_coverage = seen.len() as f64 / total_vox;

    (over_budget, planned_coverage, executed_coverage)
}
