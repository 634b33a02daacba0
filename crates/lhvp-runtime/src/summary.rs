//! `summary.json`, typed: what a run folder says of its run, written in one
//! place ([`write`]) and read back with the same types ([`read`]). The
//! runtimes write it; `lhvp-eval` adds the exact coverage and `lhvp hil` the
//! mock arm's own check through [`update`].
//!
//! Enums are snake_case strings. A reader checks [`Summary::schema_version`]:
//! it changes whenever a field changes its meaning or goes away.

use std::path::Path;

use lhvp_exec::telemetry::Percentiles;
use lhvp_exec::{FaultReason, Mode};
use serde::{Deserialize, Serialize};

/// The layout version [`write`] gives a summary.
pub const SCHEMA_VERSION: u32 = 1;

/// What ran the executor.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Runtime {
    /// The simulated runtime: manual clock, mock hardware in process
    /// (`lhvp sim`).
    Sim,
    /// The real-clock runtime against the mock base and arm as processes,
    /// started together (`lhvp hil`).
    Hil,
    /// The real-clock runtime against whatever drivers are on the bus
    /// (`lhvp run`).
    Run,
}

impl Runtime {
    /// Its name, as in the summary and the recording's metadata.
    pub fn name(self) -> &'static str {
        match self {
            Self::Sim => "sim",
            Self::Hil => "hil",
            Self::Run => "run",
        }
    }
}

/// A view that was not on time.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Miss {
    /// Its step.
    pub step: usize,
    /// What happened.
    pub reason: MissReason,
    /// How late the arm arrived, s (`late` only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub late_s: Option<f64>,
}

/// What happened to a view that was not on time.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MissReason {
    /// The arm arrived after the base reached the view's pose.
    Late,
    /// No motion to it was adopted (its plan was late, empty or refused, or
    /// the executor was holding).
    NotAdopted,
    /// The base reached the next pose before the arm arrived.
    Overtaken,
}

impl std::fmt::Display for Miss {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.reason {
            MissReason::Late => write!(
                f,
                "view {}: the arm arrived {:.3} s after the base reached its pose",
                self.step,
                self.late_s.unwrap_or(f64::NAN)
            ),
            MissReason::NotAdopted => write!(
                f,
                "view {}: no motion to it was adopted (its plan was late, empty or refused, or the executor was holding)",
                self.step
            ),
            MissReason::Overtaken => write!(
                f,
                "view {}: the base reached the next pose before the arm arrived",
                self.step
            ),
        }
    }
}

/// `summary.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// The version of this file's layout: [`SCHEMA_VERSION`] when written.
    pub schema_version: u32,
    /// The lhvp that wrote it (its crate version).
    pub lhvp_version: String,
    /// What ran the executor.
    pub runtime: Runtime,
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
    /// The exact-mesh coverage of the executed camera stream, when
    /// `lhvp-eval` has measured it (`lhvp sim --eval`, `lhvp eval`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coverage_exact: Option<RunCoverage>,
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
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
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
    /// Camera rolls sampled per viewing direction. This and the fields
    /// below it are absent (`None`) in summaries written before they were
    /// recorded (2026-12-25); a run writes them all.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub roll_samples: Option<u32>,
    /// The band of viewing directions sampled, degrees above the horizon.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_elevation_deg: Option<f64>,
    /// See `min_elevation_deg`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_elevation_deg: Option<f64>,
    /// Later base poses weighed in each step's scores (0: none, as
    /// `lhvp-nofilter` always weighs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub later_poses: Option<usize>,
    /// What each later pose in sight of a voxel takes off its worth.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub later_discount: Option<f64>,
    /// With nothing new in sight, the camera turned toward the nearest
    /// unseen target surface (`lhvp-nofilter`: never, the paper's random
    /// tie break).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seek_unseen: Option<bool>,
    /// `lhvp-lookahead`'s beam width.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub beam_width: Option<usize>,
    /// `lhvp-lookahead`: candidates drawn per step by each beam member but
    /// greedy's (M unless `beam_candidates` was set).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub beam_candidates: Option<usize>,
    /// Hz.
    pub tick_hz: f64,
    /// Hz.
    pub camera_rate_hz: f64,
    /// Ray downsample of the information gain.
    pub ray_downsample: u32,
}

/// Camera intrinsics.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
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
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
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
    /// Every view that was not on time, and why.
    pub misses: Vec<Miss>,
    /// Committed views whose gain, in the planner's voxel model, was zero
    /// with the predicted frames of the move to them: steps that looked at
    /// nothing new.
    pub zero_gain: usize,
}

/// Plans.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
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
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SummarySafety {
    /// Mode at the end.
    pub final_mode: Mode,
    /// Fault, if any (`none`).
    pub fault: FaultReason,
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
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SummaryCoverage {
    /// The committed views as planned.
    pub planned: f64,
    /// The views as executed.
    pub executed: f64,
}

/// Timing.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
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

// The exact coverage's figures, as `lhvp-eval` measures them (it
// re-exports these types).

/// How coverage is measured.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CoverageSpec {
    /// A sample is captured when an observed point lies this close, m.
    pub registration_m: f32,
    /// Target surface samples per square metre.
    pub density_per_m2: f32,
    /// Every `pixel_stride`-th pixel along both image axes is cast (1: the
    /// full image).
    pub pixel_stride: u32,
    /// Seed of the sample placement.
    pub sample_seed: u64,
}

impl Default for CoverageSpec {
    /// The paper's 5 cm registration distance; 1000 samples per m²; the
    /// full image.
    fn default() -> Self {
        Self {
            registration_m: 0.05,
            density_per_m2: 1000.0,
            pixel_stride: 1,
            sample_seed: 0,
        }
    }
}

/// Which images count.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Images {
    /// Every camera frame.
    All,
    /// The frames taken at planned views only.
    Viewpoints,
}

/// Coverage of one target.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AssetCoverage {
    /// The asset's name.
    pub name: String,
    /// Its surface samples.
    pub samples: u32,
    /// Of them, captured.
    pub captured: u32,
    /// `captured / samples`.
    pub fraction: f64,
}

/// Coverage of a patrol: per target, and over targets.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CoverageReport {
    /// Which images were used.
    pub images: Images,
    /// Frames used.
    pub frames: usize,
    /// Rays cast.
    pub rays: u64,
    /// Mean over targets.
    pub mean: f64,
    /// Best target.
    pub max: f64,
    /// Worst target.
    pub min: f64,
    /// Every target, in scene order.
    pub per_asset: Vec<AssetCoverage>,
}

/// Exact coverage of a run folder, both ways: all images and viewpoint
/// images only.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunCoverage {
    /// The settings it was measured with.
    pub spec: CoverageSpec,
    /// Camera image the rays were cast through, pixels.
    pub image_px: [u32; 2],
    /// Target surface samples.
    pub samples: usize,
    /// Every camera frame.
    pub all_images: CoverageReport,
    /// The frames at planned views.
    pub viewpoint_images: CoverageReport,
    /// Wall time of the measurement, s.
    pub wall_s: f64,
}

/// A summary that cannot be written or read.
#[derive(Debug, thiserror::Error)]
pub enum SummaryError {
    /// The file could not be read or written.
    #[error("{file}: {why}")]
    File {
        /// The file.
        file: String,
        /// What went wrong.
        why: String,
    },
    /// It is not a summary of this layout.
    #[error("{file}: not a summary of schema version {SCHEMA_VERSION}: {why}")]
    Schema {
        /// The file.
        file: String,
        /// What does not fit.
        why: String,
    },
}

/// Write `summary` as `dir/summary.json` (pretty, one trailing newline):
/// the one writer of the file.
pub fn write(dir: &Path, summary: &Summary) -> Result<(), SummaryError> {
    let file = dir.join("summary.json");
    let err = |why: String| SummaryError::File {
        file: file.display().to_string(),
        why,
    };
    let json = serde_json::to_string_pretty(summary).map_err(|e| err(e.to_string()))?;
    std::fs::write(&file, json + "\n").map_err(|e| err(e.to_string()))
}

/// Read `dir/summary.json` back, refusing another layout.
pub fn read(dir: &Path) -> Result<Summary, SummaryError> {
    let file = dir.join("summary.json");
    let name = file.display().to_string();
    let text = std::fs::read_to_string(&file).map_err(|e| SummaryError::File {
        file: name.clone(),
        why: e.to_string(),
    })?;
    let s: Summary = serde_json::from_str(&text).map_err(|e| SummaryError::Schema {
        file: name.clone(),
        why: e.to_string(),
    })?;
    if s.schema_version != SCHEMA_VERSION {
        return Err(SummaryError::Schema {
            file: name,
            why: format!("it says version {}", s.schema_version),
        });
    }
    Ok(s)
}

/// Read `dir/summary.json`, change it with `f`, and write it back.
pub fn update(dir: &Path, f: impl FnOnce(&mut Summary)) -> Result<Summary, SummaryError> {
    let mut s = read(dir)?;
    f(&mut s);
    write(dir, &s)?;
    Ok(s)
}
