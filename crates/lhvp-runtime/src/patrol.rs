//! What both runtimes share: the patrol (the scene, the path, the robot and
//! the planner's settings, loaded and checked), the executor's setup from
//! it, what a run did ([`PatrolRun`], from which the run folder and
//! `summary.json` are written), and why a patrol could not be set up or run
//! ([`RunError`]).

use std::path::PathBuf;

use lhvp_hw::MockBaseConfig;
use lhvp_io::{LoadedRobot, LoadedScene};
use lhvp_kin::JointVec;
use lhvp_motion::Violation;
use lhvp_plan::{PlanError, Planner, PlannerParams, RayBundle, SceneCollider};
use lhvp_world::{BasePath, Camera, Pose2, VoxelGrid};

use lhvp_exec::executor::{ExecCounters, ExecutedView, ViewEvent};
use lhvp_exec::telemetry::Telemetry;
use lhvp_exec::tick::{Counters, ExecConfig, FaultReason, Mode, Schedule};
use lhvp_exec::worker::PIPELINE_MARGIN_S;
use lhvp_record::record::{RecordError, Recorded};
use lhvp_record::wire::ExecInit;

/// Why a patrol could not be set up or run.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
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
    /// The run started and then failed (the arm was braked first): what
    /// failed, and how streaming ended.
    #[error("{0}")]
    Failed(String),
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

impl RunError {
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
    pub fn load(spec: &PatrolSpec) -> Result<Self, RunError> {
        let robot = lhvp_io::load_robot(spec.robot.as_deref())?;
        let planner_cfg = lhvp_io::load_planner(spec.planner.as_deref())?;
        let scene = lhvp_io::load_scene(&spec.scene)?;
        let Some(path) = scene.scene.path(&spec.path).cloned() else {
            let names: Vec<&str> = scene.scene.paths.iter().map(|p| p.name.as_str()).collect();
            return Err(RunError::Invalid(format!(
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
            .map_err(|e| RunError::Invalid(format!("{}: {e}", robot.files[3])))?;
        let Some(q_start) = robot.robot.pose(&planner_cfg.start_pose) else {
            return Err(RunError::Invalid(format!(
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
    pub fn set_stop_at_poses(&mut self, stop_s: f64) -> Result<(), RunError> {
        if !(stop_s.is_finite() && (0.0..=60.0).contains(&stop_s)) {
            return Err(RunError::Invalid(format!(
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

/// What a run did, in either runtime.
pub struct PatrolRun<W> {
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
) -> Result<Setup<'a>, RunError> {
    let budget_fraction = budget_fraction.unwrap_or(exec.schedule.default_budget_fraction());
    if !(exec.tick_hz >= 100.0 && exec.tick_hz <= 1000.0) {
        return Err(RunError::Invalid(format!(
            "tick rate {} Hz: allowed 100 ..= 1000 Hz",
            exec.tick_hz
        )));
    }
    if !(budget_fraction > 0.0 && budget_fraction < 1.0) {
        return Err(RunError::Invalid(format!(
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
