//! A run folder: `summary.json`, `camera_poses.csv`, `setpoints.csv`,
//! `views.csv`, `recording.mcap`, `scene.obj` and `top_down.png` (the
//! scene, the path, the committed views and the executed camera path).

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use lhvp_plan::ViewPlan;

use crate::patrol::{Patrol, PatrolRun, RunError};
use crate::sim::{SimConfig, SimSinks, run_sim};
use crate::summary::{
    Miss, MissReason, Runtime, SCHEMA_VERSION, Summary, SummaryCamera, SummaryCoverage,
    SummaryParams, SummaryPlans, SummarySafety, SummaryTiming, SummaryViews,
};
use lhvp_exec::executor::ViewOutcome;

/// The summary of a simulated run.
pub fn summarize(patrol: &Patrol, cfg: &SimConfig, run: &PatrolRun<impl Sized>) -> Summary {
    summarize_as(
        patrol,
        Runtime::Sim,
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
    runtime: Runtime,
    method: lhvp_plan::Method,
    exec: &lhvp_exec::tick::ExecConfig,
    rt: RealClock,
    run: &PatrolRun<impl Sized>,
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
        let (reason, late_s) = match v.outcome {
            ViewOutcome::OnTime => continue,
            ViewOutcome::Late { ticks } => {
                max_late_s = max_late_s.max(ticks as f64 * dt);
                (MissReason::Late, Some(ticks as f64 * dt))
            }
            ViewOutcome::NotAdopted => (MissReason::NotAdopted, None),
            ViewOutcome::Overtaken => (MissReason::Overtaken, None),
        };
        misses.push(Miss {
            step: v.step,
            reason,
            late_s,
        });
    }
    let cam = &patrol.robot.camera;
    let p = &run.params;
    // The paper's ablation runs on its own sampler and gain.
    let nofilter = method == lhvp_plan::Method::LhvpNoFilter;
    Summary {
        schema_version: SCHEMA_VERSION,
        lhvp_version: env!("CARGO_PKG_VERSION").into(),
        runtime,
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
            roll_samples: Some(p.roll_samples),
            min_elevation_deg: Some(p.min_elevation_deg),
            max_elevation_deg: Some(p.max_elevation_deg),
            later_poses: Some(if nofilter { 0 } else { p.later_poses }),
            later_discount: Some(p.later_discount),
            seek_unseen: Some(p.seek_unseen && !nofilter),
            beam_width: Some(p.beam_width),
            beam_candidates: Some(p.beam_member_candidates()),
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
            final_mode: run.final_mode,
            fault: run.fault,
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
        coverage_exact: None,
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
pub fn claim(dir: &Path) -> Result<FolderClaim, RunError> {
    use std::os::unix::fs::{MetadataExt, PermissionsExt};
    let err = |e: &dyn std::fmt::Display| RunError::Invalid(format!("{}: {e}", dir.display()));
    std::fs::create_dir_all(dir).map_err(|e| err(&e))?;
    let me = rustix::process::geteuid().as_raw();
    let owned = |what: &Path, md: &std::fs::Metadata| {
        if md.uid() == me {
            Ok(())
        } else {
            Err(RunError::Invalid(format!(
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
        return Err(RunError::Invalid(format!(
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
                RunError::Invalid(format!(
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
        return Err(RunError::Invalid(format!(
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
        return Err(RunError::Invalid(format!(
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

fn create(dir: &Path, name: &str) -> Result<BufWriter<File>, RunError> {
    let file = dir.join(name);
    File::create(&file)
        .map(BufWriter::new)
        .map_err(|e| RunError::Failed(format!("{}: {e}", file.display())))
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
) -> Result<(Summary, PatrolRun<BufWriter<File>>, RunFiles), RunError> {
    let _claim = claim(dir)?;
    let mut metadata = BTreeMap::new();
    metadata.insert("runtime".into(), Runtime::Sim.name().into());
    metadata.insert("scene".into(), patrol.scene.scene.name.clone());
    metadata.insert("path".into(), patrol.path.name.clone());
    metadata.insert("method".into(), cfg.method.name().into());
    metadata.insert("seed".into(), patrol.params.seed.to_string());
    let start_unix_ns = cfg.start_unix_ns.unwrap_or_else(crate::clock::unix_now_ns);
    metadata.insert("start_unix_ns".into(), start_unix_ns.to_string());
    // The simulated clock starts at 0.
    metadata.insert("start_monotonic_ns".into(), "0".into());
    let fox = crate::foxglove::FoxgloveParts::new(patrol, cfg.foxglove, cfg.foxglove_live)?;
    let sinks = SimSinks {
        mcap: create(dir, "recording.mcap")?,
        setpoints: Some(Box::new(create(dir, "setpoints.csv")?)),
        camera_poses: Some(Box::new(create(dir, "camera_poses.csv")?)),
        metadata,
        start_unix_ns,
        foxglove: fox.job(patrol),
    };
    let mut run = run_sim(patrol, cfg, sinks)?;
    run.recorded
        .mcap
        .flush()
        .map_err(|e| RunError::Failed(format!("{}: {e}", dir.join("recording.mcap").display())))?;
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
    run: &PatrolRun<W>,
    summary: &Summary,
    dir: &Path,
) -> Result<(), RunError> {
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
        .map_err(|e| RunError::Failed(format!("{}: {e}", poses_file.display())))?;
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
    overlay.legend = vec![
        ("executed camera path".into(), (0, 110, 220)),
        ("views: camera and gaze".into(), (20, 20, 20)),
    ];
    lhvp_io::render_top_down(scene, &overlay, &dir.join("top_down.png"))?;

    crate::summary::write(dir, summary).map_err(|e| RunError::Failed(e.to_string()))
}
