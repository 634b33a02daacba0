//! `lhvp bench raycast`: the shared ray-casting benchmark.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use lhvp_world::VoxelGrid;

/// Arguments of `lhvp bench raycast`.
#[derive(clap::Args)]
#[command(group(clap::ArgGroup::new("set").required(true).args(["rays", "from_run"])))]
pub struct RaycastArgs {
    /// A scene file, or a built-in scene name (triangle, linear).
    #[arg(long)]
    scene: String,
    /// A ray file: little-endian float32 records `ox oy oz dx dy dz`
    /// (metres, unit direction, map frame).
    #[arg(long)]
    rays: Option<PathBuf>,
    /// A run folder: the camera bundle of every frame of its
    /// camera_poses.csv (the robot's camera, as downsampled for planning).
    #[arg(long)]
    from_run: Option<PathBuf>,
    /// Robot config (robot.toml, or its folder) whose camera makes the bundles of
    /// --from-run; the built-in Spot when omitted.
    #[arg(long)]
    robot: Option<PathBuf>,
    /// How far a ray goes, metres (the camera's far depth when omitted).
    #[arg(long)]
    max_range: Option<f32>,
    /// Timed passes over the set (the fastest is reported).
    #[arg(long, default_value_t = 3)]
    passes: u32,
    /// Write the ray set that was cast here, in the ray file format.
    #[arg(long)]
    write_rays: Option<PathBuf>,
    /// Write the occupied voxel centres here, one `x y z` line each.
    #[arg(long)]
    write_occupancy: Option<PathBuf>,
}

pub fn raycast(a: &RaycastArgs) -> Result<()> {
    let scene = lhvp_io::load_scene(&a.scene)?.scene;
    let robot = lhvp_io::load_robot(a.robot.as_deref())?;
    let camera = robot
        .camera
        .downsampled(robot.ray_downsample)
        .unwrap_or(robot.camera);
    let max_range = a.max_range.unwrap_or(camera.depth_max_m);
    if !(max_range.is_finite() && max_range > 0.0) {
        bail!("--max-range must be a finite number > 0 (metres), got {max_range}");
    }
    if a.passes == 0 || a.passes > 1000 {
        bail!("--passes must be 1 to 1000, got {}", a.passes);
    }
    let rays = match (&a.rays, &a.from_run) {
        (Some(file), None) => {
            let bytes =
                std::fs::read(file).with_context(|| format!("cannot read {}", file.display()))?;
            lhvp_world::decode_rays(&bytes).with_context(|| format!("{}", file.display()))?
        }
        (None, Some(dir)) => {
            let file = dir.join("camera_poses.csv");
            let text = std::fs::read_to_string(&file)
                .with_context(|| format!("cannot read {}", file.display()))?;
            let frames = lhvp_eval::read_camera_poses(&text)
                .with_context(|| format!("{}", file.display()))?;
            lhvp_eval::bench::rays_of_frames(&frames, &camera)
        }
        _ => bail!("give one of --rays FILE and --from-run DIR"),
    };
    if rays.is_empty() {
        bail!("the ray set is empty: nothing to cast");
    }
    let grid = VoxelGrid::from_scene(&scene);
    if let Some(out) = &a.write_rays {
        write(out, &lhvp_world::encode_rays(&rays))?;
    }
    if let Some(out) = &a.write_occupancy {
        write(out, lhvp_eval::bench::occupancy_text(&grid).as_bytes())?;
    }
    let figures = lhvp_eval::bench::bench_raycast(&grid, &rays, max_range, a.passes);
    let mut json = serde_json::to_value(&figures)?;
    json["scene"] = serde_json::Value::String(scene.name.clone());
    println!("{}", serde_json::to_string_pretty(&json)?);
    if !figures.agree {
        crate::output::check_failed!(
            "the cast and the walk through every voxel disagree on some ray: a defect"
        );
    }
    Ok(())
}

fn write(path: &Path, bytes: &[u8]) -> Result<()> {
    std::fs::write(path, bytes).with_context(|| format!("cannot write {}", path.display()))
}

/// Arguments of `lhvp bench plan`.
#[derive(clap::Args)]
pub struct PlanArgs {
    /// A scene file, or a built-in scene name; both built-in layouts when
    /// omitted.
    #[arg(long)]
    scene: Option<String>,
    /// Only this path of each scene (all its paths when omitted).
    #[arg(long)]
    path: Option<String>,
    /// Robot config (robot.toml, or the folder holding it); the built-in Spot when omitted.
    #[arg(long)]
    robot: Option<PathBuf>,
    /// Planner settings (config/planner.toml); the built-in defaults when
    /// omitted.
    #[arg(long)]
    planner: Option<PathBuf>,
    /// Candidates per step (M).
    #[arg(long)]
    candidates: Option<usize>,
    /// Threads of the all-cores figure (every core when omitted).
    #[arg(long)]
    threads: Option<usize>,
    /// Only the first N steps of each patrol (a long one's start).
    #[arg(long)]
    steps: Option<usize>,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

pub fn plan(a: &PlanArgs) -> Result<()> {
    let robot = lhvp_io::load_robot(a.robot.as_deref())?;
    let cfg = lhvp_io::load_planner(a.planner.as_deref())?;
    let mut params = cfg.params;
    if let Some(m) = a.candidates {
        params.max_candidates = m;
    }
    let Some(q0) = robot.robot.pose(&cfg.start_pose) else {
        bail!(
            "{}: start_pose `{}` is not a pose of the robot config {}",
            cfg.file,
            cfg.start_pose,
            robot.files[0]
        );
    };
    if a.steps == Some(0) {
        bail!("--steps must be at least 1");
    }
    let threads = match a.threads {
        Some(0) | Some(1025..) => bail!("--threads must be 1 to 1024"),
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("cannot start the thread pool")?;
    let scenes: Vec<String> = match &a.scene {
        Some(s) => vec![s.clone()],
        None => vec!["triangle".into(), "linear".into()],
    };
    let mut rows = Vec::new();
    for name in &scenes {
        let scene = lhvp_io::load_scene(name)?.scene;
        let paths: Vec<&lhvp_world::BasePath> = match &a.path {
            Some(p) => match scene.path(p) {
                Some(path) => vec![path],
                None => {
                    let names: Vec<&str> = scene.paths.iter().map(|p| p.name.as_str()).collect();
                    bail!(
                        "scene `{}` has no path `{p}` (paths: {})",
                        scene.name,
                        names.join(", ")
                    );
                }
            },
            None => scene.paths.iter().collect(),
        };
        for path in paths {
            let f =
                lhvp_eval::bench::bench_plan(&robot, &scene, path, params, &q0, &pool, a.steps)?;
            if !a.json {
                print_plan_row(&f, rows.is_empty());
            }
            rows.push(f);
        }
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
    }
    if let Some(f) = rows.iter().find(|f| !f.identical) {
        crate::output::check_failed!(
            "{}/{}: the planner chose other views than the reference: a defect",
            f.scene,
            f.path
        );
    }
    Ok(())
}

fn print_plan_row(f: &lhvp_eval::bench::PlanFigures, header: bool) {
    if header {
        println!(
            "planning step, ms (median / p99), M = {}, budget {:.0} ms; reference and planner on one core, the planner on {} threads; lhvp-lookahead's requests (a window of its views) on one core and on all",
            f.candidates, f.budget_ms, f.threads
        );
        println!(
            "{:<22} {:>6} {:>6} {:>17} {:>15} {:>15} {:>7} {:>9} {:>15} {:>15}",
            "scene/path",
            "steps",
            "kept",
            "reference",
            "planner",
            "all cores",
            "ratio",
            "identical",
            "lookahead",
            "lookahead, all"
        );
    }
    let t = |s: &lhvp_eval::bench::StepTimes| format!("{:.1} / {:.1}", s.median_ms, s.p99_ms);
    println!(
        "{:<22} {:>6} {:>6.0} {:>17} {:>15} {:>15} {:>6.1}x {:>9} {:>15} {:>15}",
        format!("{}/{}", f.scene, f.path),
        f.steps,
        f.kept_median,
        t(&f.reference),
        t(&f.fast),
        t(&f.fast_all_cores),
        f.ratio_median,
        if f.identical { "yes" } else { "NO" },
        t(&f.lookahead),
        t(&f.lookahead_all_cores)
    );
}
