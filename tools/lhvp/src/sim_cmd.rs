//! `lhvp sim` and `lhvp replay`.

use crate::output::out;
use crate::printing::{print_coverage, print_summary};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use lhvp_runtime::patrol::{Patrol, PatrolSpec};
use lhvp_runtime::run_folder::sim_to_folder;
use lhvp_runtime::sim::SimConfig;

/// One closed-loop patrol on a manual clock: the executor, the planner
/// worker and the mock base and arm in one process.
#[derive(Args)]
pub struct SimArgs {
    /// A scene file, or a built-in scene name (triangle, linear).
    #[arg(long, default_value = "triangle")]
    scene: String,
    /// The base path, by name.
    #[arg(long, default_value = "zigzag")]
    path: String,
    /// The planning method.
    #[arg(long, value_enum, default_value = "lhvp")]
    method: crate::choices::MethodArg,
    /// The run folder (default: runs/sim-SCENE-PATH-METHOD).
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
    /// RNG seed.
    #[arg(long)]
    seed: Option<u64>,
    /// Tick rate, Hz (100 ..= 1000).
    #[arg(long, default_value_t = 500.0)]
    tick_hz: f64,
    /// The base stands still this many seconds at every base pose (0: it
    /// never stops); the planner gives the arm T_step + S to move.
    #[arg(long, default_value_t = 0.0, value_name = "S")]
    stop_at_poses: f64,
    #[command(flatten)]
    schedule: crate::patrol_args::ScheduleArgs,
    #[command(flatten)]
    coverage: CoverageArgs,
    #[command(flatten)]
    foxglove: crate::patrol_args::FoxgloveArgs,
    /// Print one JSON document on stdout (the run folder and its summary.json); the text goes to
    /// stderr.
    #[arg(long)]
    json: bool,
}

/// How the exact coverage of a run is measured.
#[derive(Args, Clone, Debug)]
pub struct CoverageArgs {
    /// Registration distance: a surface sample is captured when an observed
    /// point lies this close, m.
    #[arg(long, default_value_t = 0.05, value_name = "M")]
    pub registration_m: f32,
    /// Target surface samples per square metre.
    #[arg(long, default_value_t = 1000.0, value_name = "N")]
    pub sample_density: f32,
    /// Cast every Nth pixel along both image axes (1: the full image). The
    /// default 2 casts a quarter of the rays: the full image takes about as
    /// long as the patrol on 2 cores, and every other pixel moves the mean
    /// by about a third of a point.
    #[arg(long, default_value_t = 2, value_name = "N")]
    pub pixel_stride: u32,
    /// Do not measure the exact coverage.
    #[arg(long)]
    pub no_coverage: bool,
}

impl CoverageArgs {
    /// Measure the run folder's exact coverage (unless asked not to), add
    /// it to its summary.json and print it.
    pub fn measure(&self, dir: &Path, patrol: &Patrol) -> Result<()> {
        if self.no_coverage {
            return Ok(());
        }
        let bar = crate::output::progress(0, "{spinner} {msg} [{elapsed_precise}]");
        bar.set_message("exact coverage of the executed camera stream");
        let spec = lhvp_eval::CoverageSpec {
            registration_m: self.registration_m,
            density_per_m2: self.sample_density,
            pixel_stride: self.pixel_stride,
            sample_seed: 0,
        };
        let c = lhvp_eval::measure_run_folder(dir, &patrol.scene.scene, &patrol.robot.camera, spec);
        bar.finish_and_clear();
        let c = c.map_err(|e| {
            crate::output::coded(
                crate::output::Status::Failure,
                format!("exact coverage: {e}"),
            )
        })?;
        print_coverage(&c);
        Ok(())
    }
}

pub fn sim(a: &SimArgs) -> Result<()> {
    crate::output::set_json(a.json);
    let method = a.method.0;
    if !(100.0..=1000.0).contains(&a.tick_hz) {
        bail!("--tick-hz {}: allowed 100 ..= 1000", a.tick_hz);
    }
    let mut patrol = Patrol::load(&PatrolSpec {
        scene: a.scene.clone(),
        path: a.path.clone(),
        robot: a.robot.clone(),
        planner: a.planner.clone(),
    })?;
    if let Some(m) = a.candidates {
        patrol.params.max_candidates = m;
    }
    if let Some(s) = a.seed {
        patrol.params.seed = s;
    }
    patrol.set_stop_at_poses(a.stop_at_poses)?;
    let mut cfg = SimConfig {
        method,
        foxglove: !a.foxglove.no_foxglove_channels,
        foxglove_live: a.foxglove.foxglove,
        ..SimConfig::default()
    };
    cfg.exec.tick_hz = a.tick_hz;
    cfg.exec.camera_rate_hz = patrol.robot.camera_rate_hz;
    a.schedule.apply(&mut cfg.exec)?;
    let dir = a.out.clone().unwrap_or_else(|| {
        PathBuf::from(format!(
            "runs/sim-{}-{}-{}",
            patrol.scene.scene.name,
            patrol.path.name,
            method.name()
        ))
    });
    out!(
        "sim `{}` on {}/{}: {} Hz tick, M = {}, W = {}, T_step = {} s, seed {}, {} sampler, {} transit frames, {} schedule, {}",
        method.name(),
        patrol.scene.scene.name,
        patrol.path.name,
        cfg.exec.tick_hz,
        patrol.params.max_candidates,
        patrol.params.window,
        patrol.params.t_step_s,
        patrol.params.seed,
        patrol.params.sampler.name(),
        patrol.params.transit_frames,
        cfg.exec.schedule.name(),
        match patrol.params.pass_through {
            Some(p) if method != lhvp_plan::Method::LhvpNoFilter => format!(
                "views passed through under {} m/s and {} rad/s",
                p.max_speed_mps, p.max_rate_radps
            ),
            _ => "the arm at rest at each view".to_string(),
        }
    );
    let bar = crate::output::progress(0, "{spinner} {msg} [{elapsed_precise}]");
    bar.set_message(format!(
        "simulating the patrol ({:.0} s of it)",
        patrol.path.length_m() / patrol.params.v_base_mps
    ));
    let ran = sim_to_folder(&patrol, &cfg, &dir);
    bar.finish_and_clear();
    let (summary, _run, files) = ran?;
    print_summary(&summary);
    a.coverage.measure(&dir, &patrol)?;
    out!("run folder {}", files.dir.display());
    for f in &files.files {
        out!(
            "  {}",
            f.file_name()
                .map(|n| n.to_string_lossy())
                .unwrap_or_default()
        );
    }
    crate::output::json(&run_folder_json(&files.dir)?);
    if summary.safety.limit_violations > 0 {
        crate::output::check_failed!(
            "{} setpoints broke a limit on the mock arm",
            summary.safety.limit_violations
        );
    }
    Ok(())
}

/// A run folder for `--json`: where it is, its files, its summary.json.
pub(crate) fn run_folder_json(dir: &Path) -> Result<serde_json::Value> {
    let f = dir.join("summary.json");
    let text = std::fs::read_to_string(&f).with_context(|| format!("reading {}", f.display()))?;
    let summary: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("reading {}", f.display()))?;
    let mut files: Vec<String> = std::fs::read_dir(dir)
        .with_context(|| format!("listing {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().into_owned()))
        .collect();
    files.sort();
    Ok(serde_json::json!({
        "run_folder": dir.display().to_string(),
        "files": files,
        "summary": summary,
    }))
}

/// Re-execute a recording's ticks and check every output is bit-identical.
pub fn replay(file: &Path, partial: bool) -> Result<()> {
    let bytes = std::fs::read(file).with_context(|| format!("reading {}", file.display()))?;
    let rec = lhvp_record::record::read_recording(&bytes)
        .with_context(|| format!("reading the recording {}", file.display()))?;
    let report = lhvp_record::replay::replay(&rec)
        .with_context(|| format!("replaying {}", file.display()))?;
    let meta: Vec<String> = rec
        .metadata
        .iter()
        .map(|(k, v)| format!("{k}={v}"))
        .collect();
    out!("{}: {}", file.display(), meta.join(" "));
    if let Some(t) = &report.truncated {
        out!("the recording ends early ({t}); the ticks before were replayed");
    }
    out!(
        "replayed {} ticks with {} plans: {} outputs differ",
        report.ticks,
        report.plans,
        report.mismatches
    );
    if let Some(m) = report.first_mismatch {
        crate::output::check_failed!(
            "not bit-identical: first difference at tick {}, byte {} of its output",
            m.tick,
            m.byte
        );
    }
    if report.truncated.is_some() && !partial {
        crate::output::check_failed!(
            "{} ends early: the {} ticks before the cut are bit-identical, but the run is not all there (--partial accepts that)",
            file.display(),
            report.ticks
        );
    }
    out!("bit-identical");
    Ok(())
}
