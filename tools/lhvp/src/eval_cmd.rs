//! `lhvp eval`: the paper's experiments on the executor, scored by the
//! exact coverage of what was executed.

use crate::eval_config::config;
use crate::output::out;
use std::path::PathBuf;
use std::sync::Mutex;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;
use lhvp_eval::experiments::{run_all, runs};

/// The experiments and their settings.
#[derive(Args)]
pub struct EvalArgs {
    /// Print one JSON document on stdout (results.json's figures and the claims); the text goes to
    /// stderr.
    #[arg(long)]
    pub(crate) json: bool,

    /// Where report.md, results.json and every run's folder go.
    #[arg(long, default_value = "runs/eval")]
    pub(crate) out: PathBuf,
    /// The reduced grid (2 seeds, every 10th pixel, the sweeps' ends; the
    /// planner at the paper's settings): about 2 minutes on 2 cores.
    #[arg(long)]
    pub(crate) quick: bool,
    /// Run only these experiments (coverage, ablation, params, stopping,
    /// images, patrols, realworld: the paper's real-world settings; not in
    /// --quick); repeat or separate by commas.
    #[arg(long, value_enum, value_delimiter = ',')]
    pub(crate) only: Vec<crate::choices::ExperimentArg>,
    /// The methods of the coverage study (default lhvp, nearest and, but
    /// for --quick, lhvp-lookahead); repeat or separate by commas.
    #[arg(long, value_enum, value_delimiter = ',')]
    pub(crate) methods: Vec<crate::choices::MethodArg>,
    /// Seeds per cell (0, 1, …, N-1; from --first-seed).
    #[arg(long)]
    pub(crate) seeds: Option<u64>,
    /// The first seed (the seeds are FIRST .. FIRST + N): choose settings
    /// on seeds other than those reported.
    #[arg(long, default_value_t = 0)]
    pub(crate) first_seed: u64,
    /// Evaluate on these scenes (a scene file, or a built-in name) instead
    /// of the two built-in layouts; repeat or separate by commas.
    #[arg(long, value_delimiter = ',')]
    pub(crate) scene: Vec<String>,
    /// Walk these paths of every scene instead of zigzag, straight and
    /// loop; the one-path experiments take zigzag if it is among them,
    /// else the first. Repeat or separate by commas.
    #[arg(long, value_delimiter = ',')]
    pub(crate) path: Vec<String>,
    /// The robot (robot.toml, or its folder) for every run and for the exact coverage's
    /// camera; the built-in Spot when omitted.
    #[arg(long)]
    pub(crate) robot: Option<PathBuf>,
    /// Candidates per step (M).
    #[arg(long)]
    pub(crate) candidates: Option<usize>,
    /// Base speed, m/s.
    #[arg(long)]
    pub(crate) v_base: Option<f64>,
    /// Time between base poses, s.
    #[arg(long)]
    pub(crate) t_step: Option<f64>,
    /// Mean end-effector speed, m/s.
    #[arg(long)]
    pub(crate) v_eef: Option<f64>,
    /// Stop this long at every base pose in the stopping experiment, s.
    #[arg(long)]
    pub(crate) stop_s: Option<f64>,
    /// Cast every Nth pixel along both image axes.
    #[arg(long)]
    pub(crate) pixel_stride: Option<u32>,
    /// Registration distance, m.
    #[arg(long)]
    pub(crate) registration_m: Option<f32>,
    /// Target surface samples per square metre.
    #[arg(long)]
    pub(crate) sample_density: Option<f32>,
    /// What a newly seen voxel is worth to the planner: per-target (each
    /// target's new voxels as a fraction of its surface) or voxels (the
    /// paper's count).
    #[arg(long, value_parser = crate::choices::WeightingArg::parser())]
    pub(crate) ig_weighting: Option<lhvp_plan::IgWeighting>,
    /// How the planner draws candidates: cartesian (the paper's ball of
    /// camera positions, then IK) or joint (each joint within its reach,
    /// then FK); lhvp-nofilter always samples cartesian.
    #[arg(long, value_parser = crate::choices::SamplerArg::parser())]
    pub(crate) sampler: Option<lhvp_plan::Sampler>,
    /// Frames the planner predicts along each move to a view and scores
    /// with it (0: the view alone, the paper's gain).
    #[arg(long)]
    pub(crate) transit_frames: Option<usize>,
    /// With --transit-frames: how many of the best views have their moves
    /// scored.
    #[arg(long)]
    pub(crate) transit_top_k: Option<usize>,
    /// lhvp-lookahead's window: the views each request plans ahead (W).
    #[arg(long)]
    pub(crate) window: Option<usize>,
    /// lhvp-lookahead's beam width: the partial view paths kept per step.
    #[arg(long)]
    pub(crate) beam_width: Option<usize>,
    /// lhvp-lookahead: candidates drawn per step by each beam member but
    /// greedy's (which draws M); M when omitted.
    #[arg(long)]
    pub(crate) beam_candidates: Option<usize>,
    /// Pass-through views: capture each view with the arm still moving, the
    /// camera's speed relative to the base under this, m/s (with
    /// --pass-max-rate-radps; lhvp-nofilter always stops at its views).
    #[arg(long)]
    pub(crate) pass_max_speed_mps: Option<f64>,
    /// Pass-through views: the camera's angular rate relative to the base
    /// at a capture under this, rad/s (with --pass-max-speed-mps).
    #[arg(long)]
    pub(crate) pass_max_rate_radps: Option<f64>,
    /// When the executor plans each view: pipelined (while the arm travels
    /// to the view before; the arm has the whole step) or at-boundary (the
    /// paper's: the arm has the step less the planning budget).
    #[arg(long, value_parser = crate::choices::ScheduleArg::parser())]
    pub(crate) schedule: Option<lhvp_exec::Schedule>,
    /// Worker threads (default: one per core); the results do not depend
    /// on it.
    #[arg(long)]
    pub(crate) threads: Option<usize>,
    /// Exit non-zero when a claim of the paper does not hold.
    #[arg(long)]
    pub(crate) assert_claims: bool,
    /// Keep every run's recording.mcap and setpoints.csv (about 10 MB a
    /// run); by default they are removed once the run is scored.
    #[arg(long)]
    pub(crate) keep_recordings: bool,
}

pub fn eval(a: &EvalArgs) -> Result<()> {
    crate::output::set_json(a.json);
    let cfg = config(a)?;
    if let Some(n) = a.threads {
        if n == 0 {
            bail!("--threads 0: allowed 1 or more");
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .context("starting the worker threads")?;
    }
    std::fs::create_dir_all(&a.out).map_err(|e| {
        crate::output::coded(
            crate::output::Status::Failure,
            format!("creating {}: {e}", a.out.display()),
        )
    })?;
    let specs = runs(&cfg);
    let total = specs.len();
    out!(
        "lhvp eval{}: {total} runs, {} distinct ({} seeds, M = {}, every {} px), into {}",
        if a.quick { " --quick" } else { "" },
        lhvp_eval::experiments::distinct_runs(&specs),
        cfg.seeds.len(),
        cfg.max_candidates,
        cfg.coverage.pixel_stride,
        a.out.display()
    );
    let bar = indicatif::ProgressBar::new(total as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "[{elapsed_precise}] {bar:40} {pos}/{len} ETA {eta}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let t0 = Instant::now();
    let lock = Mutex::new(());
    let say = |line: String| {
        if bar.is_hidden() {
            out!("{line}");
        } else {
            bar.println(line);
        }
    };
    let results = run_all(&cfg, &a.out.join("runs"), &|s, r| {
        let _g = lock.lock();
        if let Ok(r) = r
            && !a.keep_recordings
        {
            for d in &r.dirs {
                let _ = std::fs::remove_file(d.join("recording.mcap"));
                let _ = std::fs::remove_file(d.join("setpoints.csv"));
            }
        }
        match r {
            Ok(r) => say(format!(
                "{}: {:.1}% (viewpoints {:.1}%), {} of {} views on time",
                s.label(),
                100.0 * r.all_images.mean,
                100.0 * r.viewpoint_images.mean,
                r.views[1],
                r.views[0]
            )),
            Err(e) => say(format!("{}: failed: {e}", s.label())),
        }
        bar.inc(1);
    })
    .map_err(|e| crate::output::coded(crate::output::Status::Failure, e.to_string()))?;
    bar.finish_and_clear();
    let wall_s = t0.elapsed().as_secs_f64();
    let (md, claims) = lhvp_eval::report::report(&cfg, &results, wall_s);
    let json = lhvp_eval::report::results_json(&cfg, &results, &claims, wall_s);
    let rj = a.out.join("results.json");
    std::fs::write(&rj, serde_json::to_string_pretty(&json)? + "\n")
        .with_context(|| format!("writing {}", rj.display()))?;
    let mut plots = lhvp_eval::report::plots(&cfg, &results, &a.out.join("plots"))
        .map_err(|e| anyhow::anyhow!("plots: {e}"))?;
    plots.extend(
        lhvp_eval::report::study_plots(&cfg, &results, &a.out.join("plots"))
            .map_err(|e| anyhow::anyhow!("plots: {e}"))?,
    );
    let mut md = md;
    if !plots.is_empty() {
        md.push_str("\n## Plots\n\n");
        if plots.iter().any(|p| {
            p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with("gazes_"))
        }) {
            md.push_str("The maps draw, for every viewpoint image of the first seed, its footprint (the convex hull, seen from above, of where a 16×16 grid of its rays met the scene), shaded, and a line from the camera to where its optical axis meets the scene: lhvp blue, nearest orange, lhvp-lookahead green.\n\n");
        }
        for p in plots
            .iter()
            .filter(|p| p.extension().is_some_and(|e| e == "svg"))
        {
            let name = p
                .file_name()
                .map(|n| n.to_string_lossy())
                .unwrap_or_default();
            md.push_str(&format!("![{name}](plots/{name})\n"));
        }
    }
    let rm = a.out.join("report.md");
    std::fs::write(&rm, &md).with_context(|| format!("writing {}", rm.display()))?;
    out!("{md}");
    out!(
        "{total} runs in {wall_s:.0} s; wrote {} and {}",
        rm.display(),
        rj.display()
    );
    let failed: Vec<&str> = claims
        .iter()
        .filter(|c| !c.holds)
        .map(|c| c.claim.as_str())
        .collect();
    let results: serde_json::Value = std::fs::read_to_string(&rj)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or(serde_json::Value::Null);
    crate::output::json(&serde_json::json!({
        "report": rm.display().to_string(),
        "results_file": rj.display().to_string(),
        "claims_failed": failed,
        "results": results,
    }));
    if a.assert_claims && !failed.is_empty() {
        crate::output::check_failed!("claims that do not hold: {}", failed.join("; "));
    }
    Ok(())
}
