//! The shared ray-casting benchmark: a ray set cast against a scene's voxel
//! grid, timed, and the same work written out for another ray caster.
//!
//! The ray set is a file of `ox oy oz dx dy dz` records (little-endian
//! `f32`, [`lhvp_world::decode_rays`]), or the camera bundle of every frame
//! of a run's `camera_poses.csv`. The figures are those of the cast that the
//! planner runs ([`VoxelGrid::cast`], which skips empty bricks), beside the
//! walk through every voxel that it must agree with, ray for ray.

use std::fmt::Write as _;
use std::time::Instant;

use glam::Vec3;
use lhvp_world::{Camera, Ray, VoxelGrid};
use serde::Serialize;

use crate::CameraFrame;

/// The rays of `camera`'s bundle (its pixel rays, as downsampled) at every
/// frame.
pub fn rays_of_frames(frames: &[CameraFrame], camera: &Camera) -> Vec<Ray> {
    let dirs = camera.ray_directions();
    frames
        .iter()
        .flat_map(|f| {
            dirs.iter().map(move |d| Ray {
                origin: f.position,
                dir: (f.rotation * *d).normalize(),
            })
        })
        .collect()
}

/// The centres of `grid`'s non-free voxels, one `x y z` line each
/// (metres, `map`), for a ray caster that loads an occupancy.
pub fn occupancy_text(grid: &VoxelGrid) -> String {
    let spec = grid.spec();
    let mut out = String::new();
    for (c, _) in grid.non_free() {
        let c: Vec3 = spec.center(spec.index(c));
        let _ = writeln!(out, "{} {} {}", c.x, c.y, c.z);
    }
    out
}

/// The figures of one ray-casting benchmark.
#[derive(Clone, Debug, Serialize)]
pub struct RaycastFigures {
    /// Rays cast.
    pub rays: usize,
    /// Rays that met a non-free voxel within the range.
    pub hits: usize,
    /// The range, metres.
    pub max_range_m: f32,
    /// Voxel edge, metres.
    pub voxel_size_m: f32,
    /// Timed passes over the set; the figures are the fastest one's.
    pub passes: u32,
    /// One pass of the planner's cast, seconds (one core).
    pub seconds: f64,
    /// Its rays per second.
    pub rays_per_s: f64,
    /// Voxels the rays pass through before they stop (counted by the
    /// walk through every voxel).
    pub voxel_steps: u64,
    /// Voxel steps per second of the planner's cast: the voxels passed,
    /// over its time (it visits fewer, skipping empty bricks).
    pub voxel_steps_per_s: f64,
    /// What the planner's cast did per ray: voxels visited plus bricks
    /// passed over.
    pub work_per_ray: f64,
    /// One pass of the walk through every voxel, seconds.
    pub full_walk_seconds: f64,
    /// Its rays per second.
    pub full_walk_rays_per_s: f64,
    /// True when both casts met the same voxel at the same distance, bit
    /// for bit, on every ray.
    pub agree: bool,
}

/// Cast `rays` against `grid` for at most `max_range_m`: the fastest of
/// `passes` timed passes of the planner's cast and of the full walk, on the
/// calling thread.
pub fn bench_raycast(
    grid: &VoxelGrid,
    rays: &[Ray],
    max_range_m: f32,
    passes: u32,
) -> RaycastFigures {
    let passes = passes.max(1);
    let mut voxel_steps = 0u64;
    let mut work = 0u64;
    let mut agree = true;
    let mut hits = 0usize;
    for r in rays {
        let (fast, w) = grid.cast_counting(r.origin, r.dir, max_range_m);
        let (full, steps) = grid.cast_reference(r.origin, r.dir, max_range_m);
        let key = |h: Option<lhvp_world::VoxelHit>| h.map(|h| (h.index, h.distance_m.to_bits()));
        agree &= key(fast) == key(full);
        hits += fast.is_some() as usize;
        voxel_steps += u64::from(steps);
        work += u64::from(w);
    }
    let time = |cast: &dyn Fn(&Ray) -> bool| {
        (0..passes)
            .map(|_| {
                let t0 = Instant::now();
                let n = rays.iter().filter(|r| cast(r)).count();
                std::hint::black_box(n);
                t0.elapsed().as_secs_f64()
            })
            .fold(f64::INFINITY, f64::min)
    };
    let seconds = time(&|r: &Ray| {
        grid.cast(
            std::hint::black_box(r.origin),
            std::hint::black_box(r.dir),
            max_range_m,
        )
        .is_some()
    });
    let full_walk_seconds = time(&|r: &Ray| {
        grid.cast_reference(
            std::hint::black_box(r.origin),
            std::hint::black_box(r.dir),
            max_range_m,
        )
        .0
        .is_some()
    });
    let n = rays.len() as f64;
    RaycastFigures {
        rays: rays.len(),
        hits,
        max_range_m,
        voxel_size_m: grid.spec().voxel_size_m,
        passes,
        seconds,
        rays_per_s: n / seconds,
        voxel_steps,
        voxel_steps_per_s: voxel_steps as f64 / seconds,
        work_per_ray: work as f64 / n.max(1.0),
        full_walk_seconds,
        full_walk_rays_per_s: n / full_walk_seconds,
        agree,
    }
}

/// The planner's step times of one patrol, milliseconds.
#[derive(Clone, Debug, Serialize)]
pub struct StepTimes {
    /// Median over the steps.
    pub median_ms: f64,
    /// 99th percentile (nearest rank).
    pub p99_ms: f64,
    /// The slowest step.
    pub max_ms: f64,
}

impl StepTimes {
    fn of(mut ms: Vec<f64>) -> Self {
        ms.sort_by(f64::total_cmp);
        let at = |q: f64| {
            ms.get(((q * ms.len() as f64).ceil() as usize).saturating_sub(1))
                .copied()
                .unwrap_or(f64::NAN)
        };
        Self {
            median_ms: at(0.5),
            p99_ms: at(0.99),
            max_ms: ms.last().copied().unwrap_or(f64::NAN),
        }
    }
}

/// The planning-step benchmark of one layout and path.
#[derive(Clone, Debug, Serialize)]
pub struct PlanFigures {
    /// Scene name.
    pub scene: String,
    /// Path name.
    pub path: String,
    /// Planning steps timed (the views after the start view).
    pub steps: usize,
    /// Candidates per step (M).
    pub candidates: usize,
    /// Median candidates that pass the filters and are scored.
    pub kept_median: f64,
    /// The naive reference on one core: every candidate's gain by the
    /// reference implementation, no pruning.
    pub reference: StepTimes,
    /// The planner on one core.
    pub fast: StepTimes,
    /// The planner on `threads` cores.
    pub fast_all_cores: StepTimes,
    /// Threads of `fast_all_cores`.
    pub threads: usize,
    /// Reference median over the fast median, one core each.
    pub ratio_median: f64,
    /// The planner chose exactly the reference's views (bit for bit), on
    /// one core and on all.
    pub identical: bool,
    /// `lhvp-lookahead` on one core: each of the executor's requests (a
    /// window of W base poses planned from the committed view before it,
    /// its first view committed).
    pub lookahead: StepTimes,
    /// The same requests on `threads` cores (the executor's planner has
    /// every core).
    pub lookahead_all_cores: StepTimes,
    /// The executor's planning budget per step, ms (T_step times the
    /// pipelined schedule's budget fraction).
    pub budget_ms: f64,
}

/// Time one greedy patrol of `poses`: the step times and the plan.
fn timed_patrol(
    planner: &lhvp_plan::Planner<'_>,
    method: lhvp_plan::Method,
    poses: &[lhvp_world::Pose2],
    q0: &lhvp_kin::JointVec,
) -> Result<(Vec<f64>, lhvp_plan::ViewPlan), lhvp_plan::PlanError> {
    let mut times = Vec::with_capacity(poses.len());
    let mut last = Instant::now();
    let plan = planner.plan_path(
        method,
        poses,
        q0,
        planner.empty_seen(),
        &mut || false,
        &mut |v| {
            if v.step > 0 {
                times.push(last.elapsed().as_secs_f64() * 1e3);
            }
            last = Instant::now();
        },
    )?;
    Ok((times, plan))
}

/// Time the executor's requests of `method` over `poses`: at each base
/// pose after the first, the receding window planned from the view
/// committed before it, as the worker asks for it ahead of the base; its
/// first view and that view's move are then observed and committed. The
/// time of each request.
fn timed_requests(
    planner: &lhvp_plan::Planner<'_>,
    method: lhvp_plan::Method,
    path: &lhvp_world::BasePath,
    poses: &[lhvp_world::Pose2],
    q0: &lhvp_kin::JointVec,
) -> Vec<f64> {
    let mut seen = planner.empty_seen();
    let mut q = *q0;
    planner.observe(&poses[0], &q, &mut seen);
    let spacing = planner.params().spacing_m();
    let mut times = Vec::with_capacity(poses.len());
    for k in 1..poses.len() {
        let state = lhvp_plan::MeasuredState {
            base: poses[k - 1],
            q,
            progress_m: Some((k - 1) as f64 * spacing),
            next_step: Some(k),
            reach_time_s: None,
        };
        let t0 = Instant::now();
        let w = planner.plan_window(method, path, poses, &state, &seen, &mut || false);
        times.push(t0.elapsed().as_secs_f64() * 1e3);
        let Some(v) = w.views.first() else {
            break;
        };
        planner.observe_move(&poses[k - 1], &q, &poses[k], &v.q, &mut seen);
        planner.observe(&poses[k], &v.q, &mut seen);
        q = v.q;
    }
    times
}

/// The planning step of the executor's planner (its pipelined reach, the
/// jerk-limited bound) on `scene`'s `path` from `q0`: the naive reference
/// and the planner on the calling thread, the planner on `pool`, whether
/// all three chose the same views, and `lhvp-lookahead`'s requests on one
/// core and on `pool`; over the
/// first `steps` steps of the patrol when given.
#[allow(clippy::too_many_arguments)]
pub fn bench_plan(
    robot: &lhvp_io::LoadedRobot,
    scene: &lhvp_world::Scene,
    path: &lhvp_world::BasePath,
    mut params: lhvp_plan::PlannerParams,
    q0: &lhvp_kin::JointVec,
    pool: &rayon::ThreadPool,
    steps: Option<usize>,
) -> Result<PlanFigures, lhvp_plan::PlanError> {
    use lhvp_plan::{Method, Planner};
    params.collision_margin_m = robot.collision_margin_m;
    params.reach_time_s =
        Some(params.t_step_s + params.stop_s - lhvp_exec::worker::PIPELINE_MARGIN_S);
    params.jerk_limited_reach = true;
    let camera = robot
        .camera
        .downsampled(robot.ray_downsample)
        .unwrap_or(robot.camera);
    let grid = VoxelGrid::from_scene(scene);
    let collider = lhvp_plan::SceneCollider::new(scene);
    let bundle = lhvp_plan::RayBundle::new(&camera);
    let planner = Planner::new(&robot.robot, &grid, &collider, &bundle, params)?;
    let mut poses = planner.poses(path)?;
    if let Some(n) = steps {
        poses.truncate(n.saturating_add(1));
    }
    let (fast, plan) = timed_patrol(&planner, Method::Lhvp, &poses, q0)?;
    let reference = Planner::new(&robot.robot, &grid, &collider, &bundle, params)?.reference();
    let (slow, ref_plan) = timed_patrol(&reference, Method::Lhvp, &poses, q0)?;
    let (all, all_plan) = pool.install(|| timed_patrol(&planner, Method::Lhvp, &poses, q0))?;
    let look = timed_requests(&planner, Method::LhvpLookahead, path, &poses, q0);
    let look_all =
        pool.install(|| timed_requests(&planner, Method::LhvpLookahead, path, &poses, q0));
    let same =
        |a: &lhvp_plan::ViewPlan, b: &lhvp_plan::ViewPlan| a.golden_hash() == b.golden_hash();
    let mut kept: Vec<f64> = plan.views[1..]
        .iter()
        .map(|v| v.counts.kept as f64)
        .collect();
    kept.sort_by(f64::total_cmp);
    let fast = StepTimes::of(fast);
    let reference = StepTimes::of(slow);
    Ok(PlanFigures {
        scene: scene.name.clone(),
        path: path.name.clone(),
        steps: plan.views.len().saturating_sub(1),
        candidates: params.max_candidates,
        kept_median: kept.get(kept.len() / 2).copied().unwrap_or(0.0),
        ratio_median: reference.median_ms / fast.median_ms,
        reference,
        fast,
        fast_all_cores: StepTimes::of(all),
        threads: pool.current_num_threads(),
        identical: same(&plan, &ref_plan) && same(&plan, &all_plan),
        lookahead: StepTimes::of(look),
        lookahead_all_cores: StepTimes::of(look_all),
        budget_ms: 1e3 * params.t_step_s * lhvp_exec::Schedule::Pipelined.default_budget_fraction(),
    })
}
