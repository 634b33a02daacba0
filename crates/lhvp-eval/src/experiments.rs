//! The paper's experiments, run on the executor (manual clock, mock base
//! and arm) and scored by [`crate::coverage`] on what was executed.
//!
//! Every cell is run over several seeds; runs go in parallel over the
//! cores (rayon) and each is deterministic, so the results do not depend on
//! the number of threads. Every run writes its own run folder.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use lhvp_exec::Schedule;
use lhvp_plan::{IgWeighting, Method, PlannerParams, Sampler};
use lhvp_runtime::patrol::{Patrol, PatrolSpec};
use lhvp_runtime::run_folder::sim_to_folder;
use lhvp_runtime::sim::SimConfig;
use rayon::prelude::*;
use serde::Serialize;

use crate::coverage::{CoverageSpec, Evaluator, Images, read_camera_poses};

/// The experiments, by the name `--only` takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Experiment {
    /// Layouts × paths × methods: mean (max, min) coverage.
    Coverage,
    /// `lhvp` against `lhvp-nofilter`, executed.
    Ablation,
    /// Coverage against v_base, T_step and v_eef.
    Params,
    /// Stopping at every base pose or not.
    Stopping,
    /// All images against viewpoint images only.
    Images,
    /// Coverage after patrols 1, 2, 3.
    Patrols,
    /// The paper's real-world settings (v_base 0.35 m/s, v_eef 0.65 m/s,
    /// 4 cm registration) at T_step 1 s and 2 s, lhvp against nearest on
    /// every path.
    Realworld,
}

impl Experiment {
    /// Every experiment with its name.
    pub const ALL: [(&'static str, Self); 7] = [
        ("coverage", Self::Coverage),
        ("ablation", Self::Ablation),
        ("params", Self::Params),
        ("stopping", Self::Stopping),
        ("images", Self::Images),
        ("patrols", Self::Patrols),
        ("realworld", Self::Realworld),
    ];

    /// By name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.iter().find(|(n, _)| *n == name).map(|(_, e)| *e)
    }
}

/// How the evaluation runs.
#[derive(Clone, Debug, Serialize)]
pub struct EvalConfig {
    /// Seeds of every cell.
    pub seeds: Vec<u64>,
    /// Candidates per step (M).
    pub max_candidates: usize,
    /// Base speed, m/s.
    pub v_base_mps: f64,
    /// Time between base poses, s.
    pub t_step_s: f64,
    /// Mean end-effector speed, m/s.
    pub v_eef_mps: f64,
    /// Values swept in the params experiment.
    pub v_base_sweep: Vec<f64>,
    /// See `v_base_sweep`.
    pub t_step_sweep: Vec<f64>,
    /// See `v_base_sweep`.
    pub v_eef_sweep: Vec<f64>,
    /// Stop at every base pose this long in the stopping experiment, s.
    pub stop_s: f64,
    /// Patrols in the multiple-patrol experiment.
    pub patrols: usize,
    /// How coverage is measured.
    pub coverage: CoverageSpec,
    /// The experiments to run.
    pub only: Vec<Experiment>,
    /// Layouts (scene names or files).
    pub layouts: Vec<String>,
    /// Paths.
    pub paths: Vec<String>,
    /// The methods of the coverage study.
    #[serde(serialize_with = "method_names")]
    pub methods: Vec<Method>,
    /// What a newly seen voxel is worth to the planner, in every run.
    #[serde(serialize_with = "weighting_name")]
    pub ig_weighting: IgWeighting,
    /// How the planner draws its candidates, in every run (`lhvp-nofilter`
    /// keeps the paper's Cartesian sampler).
    #[serde(serialize_with = "sampler_name")]
    pub sampler: Sampler,
    /// Frames the planner predicts along each move and scores with its
    /// view, in every run (0: the view alone; `lhvp-nofilter` keeps 0).
    pub transit_frames: usize,
    /// Candidates whose moves are scored, with `transit_frames`.
    pub transit_top_k: usize,
    /// `lhvp-lookahead`'s window: the views each request plans ahead, W.
    pub window: usize,
    /// `lhvp-lookahead`'s beam: the partial view paths it keeps per step.
    pub beam_width: usize,
    /// `lhvp-lookahead`: candidates drawn per step by each beam member but
    /// greedy's; `None` draws M in every member.
    pub beam_candidates: Option<usize>,
    /// Pass-through views in every run but `lhvp-nofilter`'s: the blur
    /// limit (the camera's speed relative to the base at a capture), m/s;
    /// `None` stops the arm at every view.
    pub pass_max_speed_mps: Option<f64>,
    /// Its angular rate, rad/s (set with `pass_max_speed_mps`).
    pub pass_max_rate_radps: Option<f64>,
    /// When the executor plans each view, in every run.
    #[serde(serialize_with = "schedule_name")]
    pub schedule: Schedule,
    /// The robot's config (robot.toml); the built-in Spot when `None`.
    pub robot: Option<PathBuf>,
}

/// A layout as a short name for file names and legends: a scene file's
/// stem, or the built-in name as it is.
pub fn layout_label(layout: &str) -> String {
    let p = Path::new(layout);
    if layout.contains('/') || layout.ends_with(".toml") {
        p.file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| layout.replace('/', "_"))
    } else {
        layout.to_string()
    }
}

impl EvalConfig {
    /// The path the one-path experiments (ablation, sweeps, patrols) run
    /// on: the zig-zag, the paper's, when it is among the paths; else the
    /// first path.
    pub fn main_path(&self) -> &str {
        self.paths
            .iter()
            .find(|p| *p == "zigzag")
            .or(self.paths.first())
            .map_or("zigzag", |p| p.as_str())
    }

    /// The pass-through setting of the runs: both halves of the blur limit,
    /// or neither.
    pub fn pass_through(&self) -> Result<Option<lhvp_plan::PassThrough>, String> {
        match (self.pass_max_speed_mps, self.pass_max_rate_radps) {
            (None, None) => Ok(None),
            (Some(max_speed_mps), Some(max_rate_radps)) => Ok(Some(lhvp_plan::PassThrough {
                max_speed_mps,
                max_rate_radps,
            })),
            _ => Err(
                "pass-through views need both --pass-max-speed-mps and --pass-max-rate-radps (or neither, to stop at every view)"
                    .into(),
            ),
        }
    }

    /// Load every layout with every path and the robot once, so that a bad
    /// name or file is refused before any run; the error names it.
    pub fn check_inputs(&self) -> Result<(), String> {
        for layout in &self.layouts {
            for path in &self.paths {
                Patrol::load(&PatrolSpec {
                    scene: layout.clone(),
                    path: path.clone(),
                    robot: self.robot.clone(),
                    planner: None,
                })
                .map_err(|e| format!("scene {layout}, path {path}: {e}"))?;
            }
        }
        Ok(())
    }
}

fn schedule_name<S: serde::Serializer>(w: &Schedule, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(w.name())
}

fn sampler_name<S: serde::Serializer>(w: &Sampler, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(w.name())
}

fn weighting_name<S: serde::Serializer>(w: &IgWeighting, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(w.name())
}

fn method_names<S: serde::Serializer>(m: &[Method], s: S) -> Result<S::Ok, S::Error> {
    s.collect_seq(m.iter().map(|m| m.name()))
}

impl EvalConfig {
    /// The paper's settings: v_base 0.5 m/s, T_step 2 s, v_eef 0.4 m/s,
    /// M = 980, 5 cm registration; 5 seeds; every experiment.
    pub fn paper() -> Self {
        Self {
            seeds: (0..5).collect(),
            max_candidates: 980,
            v_base_mps: 0.5,
            t_step_s: 2.0,
            v_eef_mps: 0.4,
            v_base_sweep: vec![0.25, 0.5, 0.75, 1.0],
            t_step_sweep: vec![1.0, 1.5, 2.0, 3.0],
            v_eef_sweep: vec![0.2, 0.4, 0.6],
            stop_s: 0.5,
            patrols: 3,
            coverage: CoverageSpec {
                pixel_stride: 4,
                ..CoverageSpec::default()
            },
            only: Experiment::ALL.iter().map(|(_, e)| *e).collect(),
            layouts: vec!["triangle".into(), "linear".into()],
            paths: vec!["zigzag".into(), "straight".into(), "loop".into()],
            methods: vec![Method::Lhvp, Method::Nearest, Method::LhvpLookahead],
            ig_weighting: IgWeighting::default(),
            sampler: Sampler::default(),
            transit_frames: PlannerParams::default().transit_frames,
            transit_top_k: PlannerParams::default().transit_top_k,
            window: PlannerParams::default().window,
            beam_width: PlannerParams::default().beam_width,
            beam_candidates: PlannerParams::default().beam_candidates,
            pass_max_speed_mps: None,
            pass_max_rate_radps: None,
            schedule: Schedule::Pipelined,
            robot: None,
        }
    }

    /// The reduced grid of `lhvp eval --quick`: 2 seeds, every 10th pixel
    /// (64 × 48 rays), the sweeps at their ends, 2 patrols, no lookahead
    /// row and no real-world experiment (its 48 runs would double the
    /// grid). The planner keeps the paper's settings (M = 980 among them), so
    /// the claims are checked on the planner the full run measures; the
    /// coarser image only lowers coverage (ARCHITECTURE.md).
    pub fn quick() -> Self {
        Self {
            seeds: vec![0, 1],
            v_base_sweep: vec![0.25, 0.5, 1.0],
            t_step_sweep: vec![1.0, 2.0],
            v_eef_sweep: vec![0.2, 0.4],
            patrols: 2,
            coverage: CoverageSpec {
                pixel_stride: 10,
                ..CoverageSpec::default()
            },
            methods: vec![Method::Lhvp, Method::Nearest],
            only: Experiment::ALL
                .iter()
                .map(|(_, e)| *e)
                .filter(|e| *e != Experiment::Realworld)
                .collect(),
            ..Self::paper()
        }
    }
}

/// One run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunSpec {
    /// The experiment it belongs to.
    pub experiment: Experiment,
    /// Layout.
    pub layout: String,
    /// Path.
    pub path: String,
    /// Method, by name.
    pub method: &'static str,
    /// Seed.
    pub seed: u64,
    /// m/s.
    pub v_base_mps: f64,
    /// s.
    pub t_step_s: f64,
    /// m/s.
    pub v_eef_mps: f64,
    /// Stop at every base pose, s.
    pub stop_s: f64,
    /// Patrols of the same path, the seen state carried over.
    pub patrols: usize,
    /// What a newly seen voxel is worth to the planner, by name (the
    /// configuration's, or `voxels` for the coverage study's row of the
    /// paper's gain).
    pub ig_weighting: &'static str,
    /// Registration distance of the exact coverage, m.
    pub registration_m: f32,
}

/// The paper's real-world settings (its Table of experimental parameters):
/// v_base, v_eef, the registration distance, and the two T_step.
pub const REALWORLD: RealWorld = RealWorld {
    v_base_mps: 0.35,
    v_eef_mps: 0.65,
    registration_m: 0.04,
    t_steps_s: [1.0, 2.0],
};

/// See [`REALWORLD`].
#[derive(Clone, Copy, Debug)]
pub struct RealWorld {
    /// m/s.
    pub v_base_mps: f64,
    /// m/s.
    pub v_eef_mps: f64,
    /// m.
    pub registration_m: f32,
    /// s.
    pub t_steps_s: [f64; 2],
}

/// Mean (max, min) over targets.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Over {
    /// Mean.
    pub mean: f64,
    /// Max.
    pub max: f64,
    /// Min.
    pub min: f64,
}

/// What a run measured.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunResult {
    /// The run.
    pub spec: RunSpec,
    /// Exact coverage, all images (after the last patrol).
    pub all_images: Over,
    /// Exact coverage, viewpoint images only (after the last patrol).
    pub viewpoint_images: Over,
    /// Mean exact coverage (all images) after each patrol.
    pub after_patrol: Vec<f64>,
    /// Per target, all images, by name.
    pub per_asset: BTreeMap<String, f64>,
    /// Views due, on time, late, overtaken, not adopted (first patrol).
    pub views: [u64; 5],
    /// Time of the first patrol, s (base walk, stops and the last view).
    pub patrol_s: f64,
    /// The planner's own voxel-model coverage of the executed views.
    pub planner_voxel_model: f64,
    /// The latest view of the first patrol, s after its base pose (0: none late).
    pub max_late_s: f64,
    /// Committed views of the first patrol that saw nothing new, their
    /// moves' frames included (`summary.json`'s `views.zero_gain`).
    pub zero_gain: usize,
    /// Candidates kept of those sampled, over the first patrol's plans.
    pub kept_fraction: f64,
    /// The planner's time per step in the first patrol, ms: median and
    /// 99th percentile (wall clock, the runs side by side on the cores; the
    /// one figure of a run that is not the same again).
    pub planner_ms: Option<[f64; 2]>,
    /// Its run folder(s).
    pub dirs: Vec<PathBuf>,
    /// Mean coverage (all images) over the first patrol's time, every
    /// second: (t, coverage). Coverage-study runs only.
    pub over_time: Vec<(f64, f64)>,
    /// Every viewpoint image of the first patrol: the camera's and its
    /// gaze's floor-plane positions (x, y, x, y), m.
    pub gazes: Vec<[f64; 4]>,
    /// Every viewpoint image of the first patrol: the floor-plane footprint
    /// of what it observed ([`Evaluator::footprint`]), m.
    pub footprints: Vec<Vec<[f64; 2]>>,
}

/// Every run the configuration asks for, in a fixed order.
pub fn runs(cfg: &EvalConfig) -> Vec<RunSpec> {
    let mut out = Vec::new();
    let base = |experiment, layout: &str, path: &str, method: Method, seed| RunSpec {
        experiment,
        layout: layout.into(),
        path: path.into(),
        method: method.name(),
        seed,
        v_base_mps: cfg.v_base_mps,
        t_step_s: cfg.t_step_s,
        v_eef_mps: cfg.v_eef_mps,
        stop_s: 0.0,
        patrols: 1,
        ig_weighting: cfg.ig_weighting.name(),
        registration_m: cfg.coverage.registration_m,
    };
    let main = cfg.main_path();
    let want = |e| cfg.only.contains(&e);
    for &seed in &cfg.seeds {
        for layout in &cfg.layouts {
            if want(Experiment::Coverage) || want(Experiment::Images) {
                for path in &cfg.paths {
                    for &m in &cfg.methods {
                        if !want(Experiment::Coverage) && m != Method::Lhvp {
                            continue;
                        }
                        out.push(base(Experiment::Coverage, layout, path, m, seed));
                    }
                    // The paper's gain as a row of its own.
                    if want(Experiment::Coverage)
                        && cfg.methods.contains(&Method::Lhvp)
                        && cfg.ig_weighting != IgWeighting::Voxels
                    {
                        out.push(RunSpec {
                            ig_weighting: IgWeighting::Voxels.name(),
                            ..base(Experiment::Coverage, layout, path, Method::Lhvp, seed)
                        });
                    }
                }
            }
            if want(Experiment::Ablation) {
                for m in [Method::Lhvp, Method::LhvpNoFilter] {
                    out.push(base(Experiment::Ablation, layout, main, m, seed));
                }
            }
            if want(Experiment::Params) {
                for &v in &cfg.v_base_sweep {
                    out.push(RunSpec {
                        v_base_mps: v,
                        ..base(Experiment::Params, layout, main, Method::Lhvp, seed)
                    });
                }
                for &t in &cfg.t_step_sweep {
                    out.push(RunSpec {
                        t_step_s: t,
                        ..base(Experiment::Params, layout, main, Method::Lhvp, seed)
                    });
                }
                for &v in &cfg.v_eef_sweep {
                    out.push(RunSpec {
                        v_eef_mps: v,
                        ..base(Experiment::Params, layout, main, Method::Lhvp, seed)
                    });
                }
            }
            if want(Experiment::Stopping) {
                for path in &cfg.paths {
                    for stop in [0.0, cfg.stop_s] {
                        out.push(RunSpec {
                            stop_s: stop,
                            ..base(Experiment::Stopping, layout, path, Method::Lhvp, seed)
                        });
                    }
                }
            }
            if want(Experiment::Patrols) {
                out.push(RunSpec {
                    patrols: cfg.patrols,
                    ..base(Experiment::Patrols, layout, main, Method::Lhvp, seed)
                });
            }
            if want(Experiment::Realworld) {
                for path in &cfg.paths {
                    for m in [Method::Lhvp, Method::Nearest] {
                        for t in REALWORLD.t_steps_s {
                            out.push(RunSpec {
                                v_base_mps: REALWORLD.v_base_mps,
                                v_eef_mps: REALWORLD.v_eef_mps,
                                t_step_s: t,
                                registration_m: REALWORLD.registration_m,
                                ..base(Experiment::Realworld, layout, path, m, seed)
                            });
                        }
                    }
                }
            }
        }
    }
    out
}

impl RunSpec {
    /// `Experiment layout/path method seed …`, for a person.
    pub fn label(&self) -> String {
        let mut s = format!(
            "{:?} {}/{} {} seed {} v_base {} T_step {} v_eef {} stop {}",
            self.experiment,
            self.layout,
            self.path,
            self.method,
            self.seed,
            self.v_base_mps,
            self.t_step_s,
            self.v_eef_mps,
            self.stop_s
        );
        // The default weighting names nothing; another names itself.
        if self.ig_weighting != IgWeighting::default().name() {
            s.push_str(&format!(" weighting {}", self.ig_weighting));
        }
        // The default registration names nothing, as before.
        if self.registration_m != CoverageSpec::default().registration_m {
            s.push_str(&format!(" registration {}", self.registration_m));
        }
        s
    }
}

fn run_name(s: &RunSpec) -> String {
    s.label().to_lowercase().replace([' ', '/'], "-")
}

/// The footprint of a viewpoint image is traced by this many rays along
/// each image axis.
const FOOTPRINT_RAYS: u32 = 16;

/// A run's patrol and its simulation settings.
fn patrol_of(spec: &RunSpec, cfg: &EvalConfig) -> Result<(Patrol, SimConfig), String> {
    let method =
        Method::from_name(spec.method).ok_or_else(|| format!("no method {}", spec.method))?;
    let mut patrol = Patrol::load(&PatrolSpec {
        scene: spec.layout.clone(),
        path: spec.path.clone(),
        robot: cfg.robot.clone(),
        ..PatrolSpec::default()
    })
    .map_err(|e| e.to_string())?;
    patrol.params.max_candidates = cfg.max_candidates;
    patrol.params.seed = spec.seed;
    patrol.params.v_base_mps = spec.v_base_mps;
    patrol.params.t_step_s = spec.t_step_s;
    patrol.params.v_eef_mps = spec.v_eef_mps;
    patrol.params.ig_weighting = IgWeighting::parse(spec.ig_weighting)?;
    patrol.params.sampler = cfg.sampler;
    patrol.params.transit_frames = cfg.transit_frames;
    patrol.params.transit_top_k = cfg.transit_top_k;
    patrol.params.window = cfg.window;
    patrol.params.beam_width = cfg.beam_width;
    patrol.params.beam_candidates = cfg.beam_candidates;
    patrol.params.pass_through = cfg.pass_through()?;
    patrol
        .set_stop_at_poses(spec.stop_s)
        .map_err(|e| e.to_string())?;
    patrol.params.validate().map_err(|e| e.to_string())?;
    let sim = SimConfig {
        method,
        exec: lhvp_exec::ExecConfig {
            camera_rate_hz: patrol.robot.camera_rate_hz,
            schedule: cfg.schedule,
            ..lhvp_exec::ExecConfig::default()
        },
        // The runs go side by side on the cores.
        planner_threads: 1,
        ..SimConfig::default()
    };
    Ok((patrol, sim))
}

/// Run one: its patrols in simulation, each into its run folder under
/// `out`, and their exact coverage.
pub fn run_one(
    spec: &RunSpec,
    cfg: &EvalConfig,
    evaluator: &Evaluator,
    out: &Path,
) -> Result<RunResult, String> {
    let (mut patrol, sim) = patrol_of(spec, cfg)?;
    let n = evaluator.sample_count();
    let mut hit_all = vec![false; n];
    let mut hit_vp = vec![false; n];
    let mut after = Vec::new();
    let mut dirs = Vec::new();
    let mut first = None;
    let mut frames_all = Vec::new();
    let mut over_time = Vec::new();
    let mut gazes = Vec::new();
    let mut footprints = Vec::new();
    let mut kept_fraction = 0.0;
    for k in 0..spec.patrols {
        let dir = out.join(format!("{}-patrol{}", run_name(spec), k + 1));
        let (summary, run, _) = sim_to_folder(&patrol, &sim, &dir).map_err(|e| e.to_string())?;
        let text = std::fs::read_to_string(dir.join("camera_poses.csv"))
            .map_err(|e| format!("{}: {e}", dir.display()))?;
        let frames = read_camera_poses(&text).map_err(|e| e.to_string())?;
        let measured = evaluator.measure(&frames, 1.0);
        for (acc, got) in [
            (&mut hit_all, &measured.all),
            (&mut hit_vp, &measured.viewpoints),
        ] {
            for (a, b) in acc.iter_mut().zip(got) {
                *a |= b;
            }
        }
        after.push(evaluator.report_of(&hit_all, &frames, Images::All).mean);
        // What this patrol's executed views saw, carried into the next.
        let planner = patrol.planner(run.params).map_err(|e| e.to_string())?;
        let mut seen = patrol
            .carried_seen
            .clone()
            .unwrap_or_else(|| planner.empty_seen());
        // Its moves as the worker counted them, then its views.
        let mut last = None;
        for e in &run.executed {
            if let Some((b, q)) = last {
                planner.observe_move(&b, &q, &e.base, &e.q, &mut seen);
            }
            planner.observe(&e.base, &e.q, &mut seen);
            last = Some((e.base, e.q));
        }
        patrol.carried_seen = Some(seen);
        if first.is_none() {
            let (kept, sampled) = run
                .recorded
                .plans
                .iter()
                .filter_map(|p| p.view.as_ref())
                .fold((0u64, 0u64), |(k, s), v| {
                    (k + v.counts.kept as u64, s + v.counts.sampled as u64)
                });
            kept_fraction = if sampled == 0 {
                0.0
            } else {
                kept as f64 / sampled as f64
            };
            first = Some((summary, run.sim_s - sim.tail_s));
            if spec.experiment == Experiment::Coverage {
                over_time = measured.over_time;
            }
            gazes = frames
                .iter()
                .filter(|f| f.viewpoint)
                .filter_map(|f| {
                    evaluator.gaze_hit(f).map(|h| {
                        [
                            f.position.x as f64,
                            f.position.y as f64,
                            h.x as f64,
                            h.y as f64,
                        ]
                    })
                })
                .collect();
            if spec.experiment == Experiment::Coverage {
                footprints = frames
                    .iter()
                    .filter(|f| f.viewpoint)
                    .map(|f| evaluator.footprint(f, FOOTPRINT_RAYS))
                    .filter(|h| !h.is_empty())
                    .collect();
            }
        }
        frames_all.extend(frames);
        dirs.push(dir);
    }
    let (summary, patrol_s) = first.ok_or("no patrol")?;
    let all = evaluator.report_of(&hit_all, &frames_all, Images::All);
    let vp = evaluator.report_of(&hit_vp, &frames_all, Images::Viewpoints);
    let v = &summary.views;
    Ok(RunResult {
        spec: spec.clone(),
        all_images: Over {
            mean: all.mean,
            max: all.max,
            min: all.min,
        },
        viewpoint_images: Over {
            mean: vp.mean,
            max: vp.max,
            min: vp.min,
        },
        after_patrol: after,
        per_asset: all
            .per_asset
            .iter()
            .map(|a| (a.name.clone(), a.fraction))
            .collect(),
        views: [v.due as u64, v.on_time, v.late, v.overtaken, v.not_adopted],
        patrol_s,
        planner_voxel_model: summary.coverage_voxel.executed,
        max_late_s: v.max_late_s,
        zero_gain: v.zero_gain,
        kept_fraction,
        planner_ms: summary
            .timing
            .planner
            .as_ref()
            .map(|t| [t.p50_us * 1e-3, t.p99_us * 1e-3]),
        dirs,
        over_time,
        gazes,
        footprints,
    })
}

/// The evaluators of every layout (surface samples and the ray engine of
/// each, built once).
/// Keyed by [`evaluator_key`]: the layout, for the configuration's
/// registration distance; and for every other distance a run asks for
/// (the real-world experiment's), the layout with it.
pub fn evaluators(cfg: &EvalConfig) -> Result<BTreeMap<String, Evaluator>, String> {
    let robot = lhvp_io::load_robot(cfg.robot.as_deref()).map_err(|e| e.to_string())?;
    let mut out = BTreeMap::new();
    let mut registrations = vec![cfg.coverage.registration_m];
    for s in runs(cfg) {
        if !registrations.contains(&s.registration_m) {
            registrations.push(s.registration_m);
        }
    }
    for layout in &cfg.layouts {
        let scene = lhvp_io::load_scene(layout).map_err(|e| e.to_string())?;
        for &registration_m in &registrations {
            let spec = CoverageSpec {
                registration_m,
                ..cfg.coverage
            };
            let ev =
                Evaluator::new(&scene.scene, &robot.camera, spec).map_err(|e| e.to_string())?;
            out.insert(evaluator_key(cfg, layout, registration_m), ev);
        }
    }
    Ok(out)
}

/// The key of [`evaluators`] for a layout and a registration distance.
pub fn evaluator_key(cfg: &EvalConfig, layout: &str, registration_m: f32) -> String {
    if registration_m == cfg.coverage.registration_m {
        layout.to_string()
    } else {
        format!("{layout} @ {registration_m} m")
    }
}

/// Run every run of `cfg` in parallel; `done` is called as each finishes
/// (from the worker threads). Results come back in the order of [`runs`].
pub fn run_all(
    cfg: &EvalConfig,
    out: &Path,
    done: &(dyn Fn(&RunSpec, &Result<RunResult, String>) + Sync),
) -> Result<Vec<RunResult>, String> {
    let evs = evaluators(cfg)?;
    let specs = runs(cfg);
    // Runs are deterministic, and experiments share settings (the
    // ablation's lhvp on the zig-zag is the coverage study's, and so are the
    // params sweep's defaults and the stopping experiment's no-stop runs):
    // each distinct setting runs once, the coverage study's first, and every
    // experiment that asks for it gets its result.
    let mut groups = same_runs(&specs);
    for g in &mut groups {
        g.sort_by_key(|&k| specs[k].experiment != Experiment::Coverage);
    }
    let ran: Vec<Vec<Result<RunResult, String>>> = groups
        .par_iter()
        .map(|g| {
            let lead = &specs[g[0]];
            let key = evaluator_key(cfg, &lead.layout, lead.registration_m);
            let r = evs
                .get(&key)
                .ok_or_else(|| format!("no evaluator for {key}"))
                .and_then(|ev| run_one(lead, cfg, ev, out));
            g.iter()
                .map(|&k| {
                    let r = r.clone().map(|mut r| {
                        if specs[k].experiment != r.spec.experiment {
                            r.over_time.clear();
                            r.footprints.clear();
                        }
                        r.spec = specs[k].clone();
                        r
                    });
                    done(&specs[k], &r);
                    r
                })
                .collect()
        })
        .collect();
    let mut by_spec: Vec<Option<Result<RunResult, String>>> = vec![None; specs.len()];
    for (g, rs) in groups.iter().zip(ran) {
        for (&k, r) in g.iter().zip(rs) {
            by_spec[k] = Some(r);
        }
    }
    by_spec
        .into_iter()
        .map(|r| r.unwrap_or_else(|| Err("a run was never started".into())))
        .collect()
}

/// Two specs that differ in their experiment alone: the same run.
fn same_run(a: &RunSpec, b: &RunSpec) -> bool {
    RunSpec {
        experiment: b.experiment,
        ..a.clone()
    } == *b
}

/// The indices of `specs` grouped by run: each group one setting, in the
/// order of its first spec.
fn same_runs(specs: &[RunSpec]) -> Vec<Vec<usize>> {
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for (k, s) in specs.iter().enumerate() {
        match groups.iter_mut().find(|g| same_run(&specs[g[0]], s)) {
            Some(g) => g.push(k),
            None => groups.push(vec![k]),
        }
    }
    groups
}

/// How many distinct runs `specs` hold (see [`run_all`]).
pub fn distinct_runs(specs: &[RunSpec]) -> usize {
    same_runs(specs).len()
}
