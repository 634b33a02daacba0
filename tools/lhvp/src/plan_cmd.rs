//! `lhvp plan`.

use crate::output::out;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;
use lhvp_plan::{Planner, RayBundle, SceneCollider};
use lhvp_world::VoxelGrid;

use crate::plan_report::{print_summary, write_views};

/// Plan views along a path and print what they see.
#[derive(Args)]
pub struct PlanArgs {
    /// A scene file, or a built-in scene name (triangle, linear).
    #[arg(long, default_value = "triangle")]
    scene: String,
    /// The base path, by name.
    #[arg(long, default_value = "zigzag")]
    path: String,
    /// The planning method.
    #[arg(long, value_enum, default_value = "lhvp")]
    method: crate::choices::MethodArg,
    /// Folder for views.csv (not written when omitted).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Planner settings (config/planner.toml); the built-in defaults when omitted.
    #[arg(long)]
    planner: Option<PathBuf>,
    /// Robot config (robot.toml, or the folder holding it); the built-in Spot when omitted.
    #[arg(long)]
    robot: Option<PathBuf>,
    /// Candidates per step (M).
    #[arg(long)]
    candidates: Option<usize>,
    /// Receding-window length (W).
    #[arg(long)]
    window: Option<usize>,
    /// Base speed, m/s.
    #[arg(long)]
    v_base: Option<f64>,
    /// Mean end-effector speed, m/s.
    #[arg(long)]
    v_eef: Option<f64>,
    /// Time between base poses, s.
    #[arg(long)]
    t_step: Option<f64>,
    /// TVP joint velocity bound, rad/s (all joints).
    #[arg(long)]
    omega_max: Option<f64>,
    /// TVP joint acceleration bound, rad/s² (all joints).
    #[arg(long)]
    alpha_max: Option<f64>,
    /// RNG seed.
    #[arg(long)]
    seed: Option<u64>,
    /// Ray downsample factor of the information gain camera.
    #[arg(long)]
    downsample: Option<u32>,
    /// Print only the summary, not the table of steps.
    #[arg(long)]
    summary_only: bool,
    /// Print one JSON document on stdout (every view and the summary); the text goes to
    /// stderr.
    #[arg(long)]
    json: bool,
}

pub fn plan(a: &PlanArgs) -> Result<()> {
    crate::output::set_json(a.json);
    let method = a.method.0;
    let robot = lhvp_io::load_robot(a.robot.as_deref())?;
    let planner_cfg = lhvp_io::load_planner(a.planner.as_deref())?;
    let loaded = lhvp_io::load_scene(&a.scene)?;
    let scene = &loaded.scene;
    let Some(path) = scene.path(&a.path) else {
        let names: Vec<&str> = scene.paths.iter().map(|p| p.name.as_str()).collect();
        bail!(
            "scene `{}` has no path `{}` (paths: {})",
            scene.name,
            a.path,
            names.join(", ")
        );
    };
    let params = params_of(a, &planner_cfg, &robot);
    let downsample = a.downsample.unwrap_or(robot.ray_downsample);
    let camera = robot
        .camera
        .downsampled(downsample)
        .with_context(|| "--downsample")?;
    let Some(q_start) = robot.robot.pose(&planner_cfg.start_pose) else {
        bail!(
            "{}: start_pose `{}` is not a pose of the robot config {}",
            planner_cfg.file,
            planner_cfg.start_pose,
            robot.files[0]
        );
    };

    let t0 = Instant::now();
    let grid = VoxelGrid::from_scene(scene);
    let collider = SceneCollider::new(scene);
    let bundle = RayBundle::new(&camera);
    let planner = Planner::new(&robot.robot, &grid, &collider, &bundle, params)?;
    let poses = planner.poses(path)?;
    let setup_s = t0.elapsed().as_secs_f64();

    out!(
        "plan `{}` on {}/{}: {} base poses {:.2} m apart, M = {}, v_eef = {} m/s, T_step = {} s, {}x{} rays, seed {}",
        method.name(),
        scene.name,
        path.name,
        poses.len(),
        params.spacing_m(),
        params.max_candidates,
        params.v_eef_mps,
        params.t_step_s,
        camera.width_px,
        camera.height_px,
        params.seed
    );
    out!(
        "TVP reach per step (rad): {:?}",
        planner
            .tvp_bound()
            .iter()
            .map(|v| (v * 1000.0).round() / 1000.0)
            .collect::<Vec<_>>()
    );
    if !a.summary_only {
        out!(
            "{:>4} {:>7} {:>7} {:>6} {:>7} {:>8} {:>5}/{:<5} {:>5} {:>5} {:>5} {:>5} {:>5}",
            "step",
            "x_m",
            "y_m",
            "ig",
            "cover%",
            "ms",
            "kept",
            "M",
            "occ",
            "ik",
            "reach",
            "lim",
            "coll"
        );
    }
    let total = grid.surface_count() as f64;
    let mut last = Instant::now();
    let quiet = a.summary_only;
    let bar = crate::output::progress(
        poses.len() as u64,
        "{spinner} planning [{elapsed_precise}] {bar:30} step {pos}/{len} {msg}",
    );
    // Each view's time as the search reports it; the views themselves are
    // read from the plan (for `lhvp-lookahead` its best member, where the
    // search reports the views of greedy's member as it goes).
    let mut view_ms = Vec::new();
    let mut on_view = |v: &lhvp_plan::PlannedView| {
        let ms = last.elapsed().as_secs_f64() * 1e3;
        last = Instant::now();
        view_ms.push(ms);
        bar.inc(1);
        bar.set_message(format!("{:.1}% seen", 100.0 * v.seen_total as f64 / total));
    };
    let plan = planner.plan_path(
        method,
        &poses,
        &q_start,
        planner.empty_seen(),
        &mut || false,
        &mut on_view,
    )?;
    bar.finish_and_clear();
    // The steps' times: every view's but the start's.
    let step_ms: Vec<f64> = plan
        .views
        .iter()
        .zip(&view_ms)
        .filter(|(v, _)| v.step > 0)
        .map(|(_, &ms)| ms)
        .collect();
    let plan_s = last.elapsed().as_secs_f64() + step_ms.iter().sum::<f64>() / 1e3;
    let mut views_json = Vec::with_capacity(plan.views.len());
    for (i, v) in plan.views.iter().enumerate() {
        let ms = view_ms.get(i).copied().unwrap_or(0.0);
        if !quiet {
            print_row(v, total, ms);
        }
        views_json.push(view_json(v, total, ms));
    }

    crate::output::json(&serde_json::json!({
        "method": method.name(),
        "scene": scene.name,
        "path": path.name,
        "base_poses": poses.len(),
        "candidates": params.max_candidates,
        "seed": params.seed,
        "coverage_pct_planner_model": 100.0 * plan.coverage(),
        "target_surface_voxels": grid.surface_count(),
        "step_ms": step_ms,
        "setup_s": setup_s,
        "plan_s": plan_s,
        "views": views_json,
    }));
    print_summary(scene, &grid, &plan, step_ms, setup_s, plan_s);
    if let Some(dir) = &a.out {
        write_views(dir, scene, path, &poses, &plan, params.t_step_s)?;
    }
    Ok(())
}

/// The planner's parameters: planner.toml's, with the robot's collision
/// margin and each flag given over them.
fn params_of(
    a: &PlanArgs,
    planner_cfg: &lhvp_io::LoadedPlanner,
    robot: &lhvp_io::LoadedRobot,
) -> lhvp_plan::PlannerParams {
    let mut params = planner_cfg.params;
    params.collision_margin_m = robot.collision_margin_m;
    if let Some(v) = a.candidates {
        params.max_candidates = v;
    }
    if let Some(v) = a.window {
        params.window = v;
    }
    if let Some(v) = a.v_base {
        params.v_base_mps = v;
    }
    if let Some(v) = a.v_eef {
        params.v_eef_mps = v;
    }
    if let Some(v) = a.t_step {
        params.t_step_s = v;
    }
    if a.omega_max.is_some() {
        params.omega_max_rps = a.omega_max;
    }
    if a.alpha_max.is_some() {
        params.alpha_max_rps2 = a.alpha_max;
    }
    if let Some(v) = a.seed {
        params.seed = v;
    }
    params
}

/// A view of the plan, as a row of the table.
fn print_row(v: &lhvp_plan::PlannedView, surface: f64, ms: f64) {
    let c = &v.counts;
    out!(
        "{:>4} {:>7.2} {:>7.2} {:>6} {:>7.2} {:>8.1} {:>5}/{:<5} {:>5} {:>5} {:>5} {:>5} {:>5}{}",
        v.step,
        v.base.x_m,
        v.base.y_m,
        v.ig,
        100.0 * v.seen_total as f64 / surface,
        ms,
        c.kept,
        c.sampled,
        c.occupied,
        c.ik_failed,
        c.reach,
        c.limits,
        c.collision,
        if v.held {
            "  no feasible view: holding"
        } else {
            ""
        }
    );
}

/// A view of the plan, for `--json`.
fn view_json(v: &lhvp_plan::PlannedView, surface: f64, ms: f64) -> serde_json::Value {
    let c = &v.counts;
    serde_json::json!({
        "step": v.step,
        "base": {"x_m": v.base.x_m, "y_m": v.base.y_m, "yaw_rad": v.base.yaw_rad},
        "q_rad": v.q.as_slice(),
        "ig": v.ig,
        "seen_total": v.seen_total,
        "coverage_pct": 100.0 * v.seen_total as f64 / surface,
        "ms": ms,
        "held": v.held,
        "filters": {"sampled": c.sampled, "kept": c.kept, "occupied": c.occupied,
            "ik_failed": c.ik_failed, "reach": c.reach, "limits": c.limits,
            "collision": c.collision},
    })
}
