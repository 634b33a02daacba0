//! A run folder: `summary.json`, `camera_poses.csv`, `setpoints.csv`,
//! `views.csv`, `recording.mcap`, `scene.obj` and `top_down.png` (the
//! scene, the path, the committed views and the executed camera path).

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use lhvp_plan::ViewPlan;
use serde::Serialize;

use crate::sim::{Patrol, SimConfig, SimError, SimRun, SimSinks, run_sim};
use lhvp_exec::executor::ViewOutcome;
use lhvp_exec::telemetry::Percentiles;

/// `summary.json`.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// `sim` (manual clock) or `hil`/`run` (real clock).
    pub runtime: String,
    /// Scene name.
    pub scene: String,
    /// Path name.
    pub path: String,
    /// Method.
    pub method: String,
    /// Planner and executor parameters.
    pub params: SummaryParams,
    /// The camera, full resolution.
    pub camera: SummaryCamera,
    /// Base poses (steps) of the patrol.
    pub base_poses: usize,
    /// What became of the committed views.
    pub views: SummaryViews,
    /// The planner handoff.
    pub plans: SummaryPlans,
    /// The supervisor.
    pub safety: SummarySafety,
    /// Coverage in the planner's own voxel model: what it optimised, not a
    /// measurement (the exact-mesh coverage of the executed camera stream,
    /// `coverage_exact`, is added by `lhvp-eval`).
    #[serde(rename = "coverage_planner_voxel_model")]
    pub coverage_voxel: SummaryCoverage,
    /// Timing percentiles.
    pub timing: SummaryTiming,
    /// Ticks run.
    pub ticks: u64,
    /// Simulated time, s.
    pub sim_s: f64,
    /// Wall time, s.
    pub wall_s: f64,
}

/// Parameters in the summary.
#[derive(Clone, Debug, Serialize)]
pub struct SummaryParams {
    /// M.
    pub max_candidates: usize,
    /// W.
    pub window: usize,
    /// m/s.
    pub v_base_mps: f64,
    /// m/s.
    pub v_eef_mps: f64,
    /// s.
    pub t_step_s: f64,
    /// Time the arm has per view, s.
    pub reach_time_s: f64,
    /// The base stood still this long at every base pose, s.
    pub stop_at_poses_s: f64,
    /// Planning budget per step, s.
    pub budget_s: f64,
    /// Seed.
    pub seed: u64,
    /// What a newly seen voxel was worth to the planner (`voxels` or
    /// `per-target`).
    pub ig_weighting: String,
    /// How the planner drew its candidates (`cartesian` or `joint`;
    /// `lhvp-nofilter` always the first).
    pub sampler: String,
    /// Frames predicted along each move and scored with its view (0: the
    /// view alone, as `lhvp-nofilter` always scores).
    pub transit_frames: usize,
    /// The best views by their own score whose moves were scored.
    pub transit_top_k: usize,
    /// When each view was planned (`pipelined` or `at-boundary`).
    pub schedule: String,
    /// Pipelined: the capture deviation that replans, rad.
    pub replan_deviation_rad: f64,
    /// Pass-through views: the blur limit, the camera's speed relative to
    /// the base at a capture, m/s (absent: the arm stops at every view,
    /// as `lhvp-nofilter` always does).
    pub pass_max_speed_mps: Option<f64>,
    /// Its angular rate, rad/s.
    pub pass_max_rate_radps: Option<f64>,
    /// Hz.
    pub tick_hz: f64,
    /// Hz.
    pub camera_rate_hz: f64,
    /// Ray downsample of the information gain.
    pub ray_downsample: u32,
}

/// Camera intrinsics.
#[derive(Clone, Debug, Serialize)]
pub struct SummaryCamera {
    /// px.
    pub width_px: u32,
    /// px.
    pub height_px: u32,
    /// px.
    pub fx: f32,
    /// px.
    pub fy: f32,
    /// px.
    pub cx: f32,
    /// px.
    pub cy: f32,
    /// m.
    pub depth_min_m: f32,
    /// m.
    pub depth_max_m: f32,
}

/// Views.
#[derive(Clone, Debug, Serialize)]
pub struct SummaryViews {
    /// Views that fell due.
    pub due: usize,
    /// Reached before the base reached their pose.
    pub on_time: u64,
    /// Reached after the base reached their pose, before the next.
    pub late: u64,
    /// Never adopted.
    pub not_adopted: u64,
    /// The base reached the next pose first.
    pub overtaken: u64,
    /// Largest lateness, s.
    pub max_late_s: f64,
    /// Largest joint error of the measured arm at a view, rad.
    pub max_q_err_rad: f64,
    /// One line per view that was not on time, saying why.
    pub misses: Vec<String>,
    /// Committed views whose gain, in the planner's voxel model, was zero
    /// with the predicted frames of the move to them: steps that looked at
    /// nothing new.
    pub zero_gain: usize,
}

/// Plans.
#[derive(Clone, Debug, Serialize)]
pub struct SummaryPlans {
    /// Requests.
    pub requests: u64,
    /// Accepted for adoption.
    pub accepted: u64,
    /// Adopted by the tick.
    pub adopted: u64,
    /// Refused at adoption (not starting where the arm was).
    pub refused: u64,
    /// Arrived after their adoption tick.
    pub late: u64,
    /// Wall-clock time over budget (on a manual clock these are waited
    /// for; on the real clock they would be late).
    pub over_budget: u64,
    /// No view or no motion.
    pub empty: u64,
    /// Boundaries with a request still outstanding.
    pub skipped: u64,
    /// Pipelined plans adopted at the capture of the view before them.
    pub pipelined: u64,
    /// Pipelined plans dropped for a capture that deviated beyond
    /// `params.replan_deviation_rad`, each replanned at once.
    pub replans: u64,
    /// Motions that pass through their view (pass-through views; the
    /// others stop at it).
    pub pass_through: usize,
}

/// Safety.
#[derive(Clone, Debug, Serialize)]
pub struct SummarySafety {
    /// Mode at the end.
    pub final_mode: String,
    /// Fault, if any.
    pub fault: String,
    /// Ticks spent holding.
    pub holding_ticks: u64,
    /// Odometry messages rejected.
    pub odom_rejected: u64,
    /// Joint states rejected.
    pub joints_rejected: u64,
    /// Setpoints checked by the mock arm.
    pub setpoints_checked: u64,
    /// Of them, beyond a limit.
    pub limit_violations: usize,
    /// Tick deadlines missed (real clock only).
    pub deadline_misses: u64,
    /// Odometry writers that restarted and were resynchronised (real clock
    /// only).
    pub odom_restarts: u64,
    /// Joint-state writers that restarted and were resynchronised (real
    /// clock only).
    pub joints_restarts: u64,
}

/// Coverage.
#[derive(Clone, Debug, Serialize)]
pub struct SummaryCoverage {
    /// The committed views as planned.
    pub planned: f64,
    /// The views as executed.
    pub executed: f64,
}

/// Timing.
#[derive(Clone, Debug, Serialize)]
pub struct SummaryTiming {
    /// Tick compute.
    pub tick_compute: Option<Percentiles>,
    /// Tick start against its deadline (real clock only).
    pub tick_jitter: Option<Percentiles>,
    /// Planner (views and motion) per request.
    pub planner: Option<Percentiles>,
    /// Time past the budget, of the plans over it.
    pub plan_over_budget: Option<Percentiles>,
}

/// The summary of a simulated run.
pub fn summarize(patrol: &Patrol, cfg: &SimConfig, run: &SimRun<impl Sized>) -> Summary {
    summarize_as(
        patrol,
        "sim",
        cfg.method,
        &cfg.exec,
        RealClock::default(),
        run,
    )
}

/// What only a run on the real clock counts, for its summary (zero in a
/// simulated one).
#[derive(Clone, Copy, Debug, Default)]
pub struct RealClock {
    /// Tick deadlines missed.
    pub deadline_misses: u64,
    /// Odometry writers that restarted (resynchronised).
    pub odom_restarts: u64,
    /// Joint-state writers that restarted (resynchronised).
    pub joints_restarts: u64,
}

/// The summary of a run on any runtime.
pub fn summarize_as(
    patrol: &Patrol,
    runtime: &str,
    method: lhvp_plan::Method,
    exec: &lhvp_exec::tick::ExecConfig,
    rt: RealClock,
    run: &SimRun<impl Sized>,
) -> Summary {
    let c = &run.counters;
    let dt = 1.0 / exec.tick_hz;
    let mut max_late_s: f64 = 0.0;
    let mut max_q_err_rad: f64 = 0.0;
    let mut misses = Vec::new();
    for v in &run.views {
        if v.q_err_rad.is_finite() {
            max_q_err_rad = max_q_err_rad.max(v.q_err_rad);
        }
        match v.outcome {
            ViewOutcome::OnTime => {}
            ViewOutcome::Late { ticks } => {
                max_late_s = max_late_s.max(ticks as f64 * dt);
                misses.push(format!(
                    "view {}: the arm arrived {:.3} s after the base reached its pose",
                    v.step,
                    ticks as f64 * dt
                ));
            }
            ViewOutcome::NotAdopted => misses.push(format!(
                "view {}: no motion to it was adopted (its plan was late, empty or refused, or the executor was holding)",
                v.step
            )),
            ViewOutcome::Overtaken => misses.push(format!(
                "view {}: the base reached the next pose before the arm arrived",
                v.step
            )),
        }
    }
    let cam = &patrol.robot.camera;
    let p = &run.params;
    // The paper's ablation runs on its own sampler and gain.
    let nofilter = method == lhvp_plan::Method::LhvpNoFilter;
    Summary {
        runtime: runtime.into(),
        scene: patrol.scene.scene.name.clone(),
        path: patrol.path.name.clone(),
        method: method.name().into(),
        params: SummaryParams {
            max_candidates: p.max_candidates,
            window: p.window,
            v_base_mps: p.v_base_mps,
            v_eef_mps: p.v_eef_mps,
            t_step_s: p.t_step_s,
            reach_time_s: p.reach_time_s.unwrap_or(p.t_step_s),
            stop_at_poses_s: p.stop_s,
            budget_s: run.budget_s,
            seed: p.seed,
            ig_weighting: p.ig_weighting.name().into(),
            sampler: if nofilter {
                lhvp_plan::Sampler::Cartesian.name().into()
            } else {
                p.sampler.name().into()
            },
            transit_frames: if nofilter { 0 } else { p.transit_frames },
            transit_top_k: p.transit_top_k,
            schedule: exec.schedule.name().into(),
            replan_deviation_rad: exec.replan_deviation_rad,
            pass_max_speed_mps: p
                .pass_through
                .filter(|_| !nofilter)
                .map(|t| t.max_speed_mps),
            pass_max_rate_radps: p
                .pass_through
                .filter(|_| !nofilter)
                .map(|t| t.max_rate_radps),
            tick_hz: exec.tick_hz,
            camera_rate_hz: exec.camera_rate_hz,
            ray_downsample: patrol.robot.ray_downsample,
        },
        camera: SummaryCamera {
            width_px: cam.width_px,
            height_px: cam.height_px,
            fx: cam.fx,
            fy: cam.fy,
            cx: cam.cx,
            cy: cam.cy,
            depth_min_m: cam.depth_min_m,
            depth_max_m: cam.depth_max_m,
        },
        base_poses: run.poses.len(),
        views: SummaryViews {
            due: run.views.len(),
            on_time: c.views_on_time,
            late: c.views_late,
            not_adopted: c.views_not_adopted,
            overtaken: c.views_overtaken,
            max_late_s,
            max_q_err_rad,
            misses,
            zero_gain: run
                .recorded
                .plans
                .iter()
                .filter(|p| p.view.is_some_and(|v| v.ig + v.transit_ig == 0))
                .count(),
        },
        plans: SummaryPlans {
            requests: c.requests,
            accepted: c.accepted,
            adopted: run.core.adopted,
            refused: run.core.refused,
            late: c.late_plans,
            over_budget: run.over_budget,
            empty: c.empty_plans,
            skipped: c.requests_skipped,
            pipelined: c.pipelined,
            replans: c.replans,
            pass_through: run
                .recorded
                .plans
                .iter()
                .filter(|p| p.passes_through)
                .count(),
        },
        safety: SummarySafety {
            final_mode: format!("{:?}", run.final_mode),
            fault: format!("{:?}", run.fault),
            holding_ticks: run.core.holding_ticks,
            odom_rejected: run.core.odom_rejected,
            joints_rejected: run.core.joints_rejected,
            setpoints_checked: run.setpoints_checked,
            limit_violations: run.violations.len(),
            deadline_misses: rt.deadline_misses,
            odom_restarts: rt.odom_restarts,
            joints_restarts: rt.joints_restarts,
        },
        coverage_voxel: SummaryCoverage {
            planned: run.planned_coverage,
            executed: run.executed_coverage,
        },
        timing: SummaryTiming {
            tick_compute: run.telemetry.tick_compute.percentiles(),
            tick_jitter: run.telemetry.tick_jitter.percentiles(),
            planner: run.telemetry.planner.percentiles(),
            plan_over_budget: run.telemetry.plan_lateness.percentiles(),
        },
        ticks: run.ticks,
        sim_s: run.sim_s,
        wall_s: run.wall_s,
    }
}

/// Every file a run writes into its folder (a new run removes these first,
/// so the folder never mixes two runs).
pub const RUN_FILES: [&str; 9] = [
    "summary.json",
    "latency.json",
    "arm_report.json",
    "camera_poses.csv",
    "setpoints.csv",
    "views.csv",
    "recording.mcap",
    "scene.obj",
    "top_down.png",
];

/// A run's hold on its folder: an exclusive lock on `<dir>/.lock`, released
/// when this is dropped or the process dies.
#[derive(Debug)]
pub struct FolderClaim {
    _lock: File,
}

/// Claim `dir` for one run: create it, take the lock (refused, naming the
/// holder, while another run has it), and remove what an earlier run left.
///
/// The folder and its lock must be the user's own: the owner of a folder
/// could put links in it that the run would write through, and so could
/// anyone who can write to it (refused: it may hold such links already).
/// A folder that exists already is made the owner's alone (0700), as a new
/// one is, and
/// the lock is opened without following a link (a `.lock` that is one is
/// refused, its target left alone).
pub fn claim(dir: &Path) -> Result<FolderClaim, SimError> {
    use std::os::unix::fs::{MetadataExt, PermissionsExt};
    let err = |e: &dyn std::fmt::Display| SimError::Invalid(format!("{}: {e}", dir.display()));
    std::fs::create_dir_all(dir).map_err(|e| err(&e))?;
    let me = rustix::process::geteuid().as_raw();
    let owned = |what: &Path, md: &std::fs::Metadata| {
        if md.uid() == me {
            Ok(())
        } else {
            Err(SimError::Invalid(format!(
                "{} belongs to user {}, not to this run's user {me}: give this run a folder of your own (--out)",
                what.display(),
                md.uid()
            )))
        }
    };
    let md = std::fs::metadata(dir).map_err(|e| err(&e))?;
    owned(dir, &md)?;
    if md.mode() & 0o022 != 0 {
        // Others may have put links in it already (and chmod on a shared
        // folder such as /tmp would take it from everyone).
        return Err(SimError::Invalid(format!(
            "{} can be written by others (mode {:o}): lhvp writes a run only into a folder no one else can write to; give it a folder of its own (--out)",
            dir.display(),
            md.mode() & 0o7777
        )));
    }
    if md.mode() & 0o077 != 0 {
        std::fs::set_permissions(dir, std::fs::Permissions::from_mode(0o700))
            .map_err(|e| err(&format!("making it the owner's alone (0700): {e}")))?;
    }
    let path = dir.join(".lock");
    let mut lock = crate::bus::open_lock_file(&path).map_err(|e| {
            if e.raw_os_error() == Some(rustix::io::Errno::LOOP.raw_os_error()) {
                SimError::Invalid(format!(
                    "{} is a symbolic link: lhvp does not follow it (remove it, or give this run another --out)",
                    path.display()
                ))
            } else {
                err(&format!(".lock: {e}"))
            }
        })?;
    let md = lock.metadata().map_err(|e| err(&e))?;
    owned(&path, &md)?;
    if !md.is_file() {
        return Err(SimError::Invalid(format!(
            "{} is not a regular file: remove it, or give this run another --out",
            path.display()
        )));
    }
    if md.mode() & 0o077 != 0 {
        lock.set_permissions(std::fs::Permissions::from_mode(0o600))
            .map_err(|e| err(&format!(".lock: {e}")))?;
    }
    if rustix::fs::flock(&lock, rustix::fs::FlockOperation::NonBlockingLockExclusive).is_err() {
        let holder = std::fs::read_to_string(&path).unwrap_or_default();
        return Err(SimError::Invalid(format!(
            "run folder {} is in use by another run (process {}): give this run another --out",
            dir.display(),
            holder.trim()
        )));
    }
    lock.set_len(0).map_err(|e| err(&e))?;
    write!(lock, "{}", std::process::id()).map_err(|e| err(&e))?;
    for f in RUN_FILES {
        match std::fs::remove_file(dir.join(f)) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(err(&format!("removing {f} of an earlier run: {e}"))),
        }
    }
    Ok(FolderClaim { _lock: lock })
}

fn create(dir: &Path, name: &str) -> Result<BufWriter<File>, SimError> {
    let file = dir.join(name);
    File::create(&file)
        .map(BufWriter::new)
        .map_err(|e| SimError::Invalid(format!("{}: {e}", file.display())))
}

/// The files of a run folder.
#[derive(Clone, Debug)]
pub struct RunFiles {
    /// The folder.
    pub dir: PathBuf,
    /// Every file written, in order.
    pub files: Vec<PathBuf>,
}

/// Run one simulated patrol and write its run folder into `dir`. The
/// recording and the CSV files stream as the run goes, so they hold
/// everything up to a failure; the other files follow the run.
pub fn sim_to_folder(
    patrol: &Patrol,
    cfg: &SimConfig,
    dir: &Path,
) -> Result<(Summary, SimRun<BufWriter<File>>, RunFiles), SimError> {
    let _claim = claim(dir)?;
    let mut metadata = BTreeMap::new();
    metadata.insert("runtime".into(), "sim".into());
    metadata.insert("scene".into(), patrol.scene.scene.name.clone());
    metadata.insert("path".into(), patrol.path.name.clone());
    metadata.insert("method".into(), cfg.method.name().into());
    metadata.insert("seed".into(), patrol.params.seed.to_string());
    let sinks = SimSinks {
        mcap: create(dir, "recording.mcap")?,
        setpoints: Some(Box::new(create(dir, "setpoints.csv")?)),
        camera_poses: Some(Box::new(create(dir, "camera_poses.csv")?)),
        metadata,
    };
    let mut run = run_sim(patrol, cfg, sinks)?;
    run.recorded
        .mcap
        .flush()
        .map_err(|e| SimError::Invalid(format!("{}: {e}", dir.join("recording.mcap").display())))?;
    let summary = summarize(patrol, cfg, &run);

    write_rest(patrol, cfg.method, &run, &summary, dir)?;
    let files = [
        "summary.json",
        "camera_poses.csv",
        "setpoints.csv",
        "views.csv",
        "recording.mcap",
        "scene.obj",
        "top_down.png",
    ]
    .iter()
    .map(|f| dir.join(f))
    .collect();
    Ok((
        summary,
        run,
        RunFiles {
            dir: dir.to_path_buf(),
            files,
        },
    ))
}

/// The files of a run folder that follow the run: `views.csv`,
/// `scene.obj`, `top_down.png` and `summary.json`.
pub fn write_rest<W>(
    patrol: &Patrol,
    method: lhvp_plan::Method,
    run: &SimRun<W>,
    summary: &Summary,
    dir: &Path,
) -> Result<(), SimError> {
    // views.csv: the committed view of every plan.
    let views: Vec<_> = run.recorded.plans.iter().filter_map(|p| p.view).collect();
    let plan = ViewPlan {
        method,
        views,
        seen: patrol.planner(run.params)?.empty_seen(),
        surface_total: patrol.grid.surface_count(),
    };
    lhvp_io::views::write_views_csv(&dir.join("views.csv"), &plan, run.params.t_step_s)?;
    lhvp_io::obj::write_scene_obj(&dir.join("scene.obj"), &patrol.scene.scene)?;

    // The picture: path and poses, committed views, executed camera path.
    let scene = &patrol.scene.scene;
    let mut overlay = lhvp_io::Overlay::default();
    if let Some(pi) = scene.paths.iter().position(|p| p.name == patrol.path.name) {
        overlay.paths.push((pi, run.poses.clone()));
    }
    // The executed camera path, read back from the run's own file (not kept
    // in memory through the run, so a long run's memory stays flat).
    let poses_file = dir.join("camera_poses.csv");
    let frames = std::fs::read_to_string(&poses_file)
        .map_err(|e| e.to_string())
        .and_then(|t| lhvp_record::record::read_camera_poses(&t).map_err(|e| e.to_string()))
        .map_err(|e| SimError::Invalid(format!("{}: {e}", poses_file.display())))?;
    let track: Vec<[f64; 2]> = frames
        .iter()
        .map(|f| [f.pose.translation.vector.x, f.pose.translation.vector.y])
        .collect();
    if track.len() > 1 {
        overlay.polylines.push((track, (0, 110, 220)));
    }
    for f in frames.iter().filter(|f| f.viewpoint) {
        let t = f.pose.translation.vector;
        let g = f.pose.rotation * lhvp_kin::Vec3::z();
        overlay.points.push(([t.x, t.y], (20, 20, 20)));
        overlay.polylines.push((
            vec![[t.x, t.y], [t.x + 0.6 * g.x, t.y + 0.6 * g.y]],
            (20, 20, 20),
        ));
    }
    lhvp_io::render_top_down(scene, &overlay, &dir.join("top_down.png"))?;

    let json = serde_json::to_string_pretty(summary)
        .map_err(|e| SimError::Invalid(format!("summary.json: {e}")))?;
    std::fs::write(dir.join("summary.json"), json + "\n")
        .map_err(|e| SimError::Invalid(format!("{}: {e}", dir.join("summary.json").display())))?;
    Ok(())
}
