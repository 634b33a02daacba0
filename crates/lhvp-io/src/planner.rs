//! Loading planner settings (`config/planner.toml`).

use std::path::Path;

use serde::Deserialize;

use lhvp_plan::{IgWeighting, PassThrough, PlannerParams, Sampler};

use crate::embedded;
use crate::error::{LoadError, LoadErrorKind, parse_toml};
use crate::source::Source;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPlanner {
    max_candidates: usize,
    window: usize,
    v_base_mps: f64,
    v_eef_mps: f64,
    t_step_s: f64,
    omega_max_rps: Option<f64>,
    alpha_max_rps2: Option<f64>,
    seed: u64,
    roll_samples: u32,
    min_elevation_deg: f64,
    max_elevation_deg: f64,
    beam_width: usize,
    #[serde(default)]
    beam_candidates: Option<usize>,
    #[serde(default)]
    ig_weighting: Option<String>,
    #[serde(default)]
    sampler: Option<String>,
    #[serde(default)]
    transit_frames: Option<usize>,
    #[serde(default)]
    transit_top_k: Option<usize>,
    #[serde(default)]
    seek_unseen: Option<bool>,
    #[serde(default)]
    later_poses: Option<usize>,
    #[serde(default)]
    later_discount: Option<f64>,
    #[serde(default)]
    pass_max_speed_mps: Option<f64>,
    #[serde(default)]
    pass_max_rate_radps: Option<f64>,
    start_pose: String,
}

/// Planner settings, loaded.
#[derive(Clone, Debug)]
pub struct LoadedPlanner {
    /// The parameters (collision margin and IK left at their defaults; the
    /// robot config sets the margin).
    pub params: PlannerParams,
    /// The named configuration a patrol starts from.
    pub start_pose: String,
    /// Where it came from.
    pub file: String,
}

/// Load planner settings from `path`, or the built-in defaults.
pub fn load_planner(path: Option<&Path>) -> Result<LoadedPlanner, LoadError> {
    let src = match path {
        Some(p) => Source::File(p.to_path_buf()),
        None => Source::Embedded(embedded::DEFAULT_PLANNER),
    };
    let file = src.display();
    let r: RawPlanner = parse_toml(&file, &src.read_text()?)?;
    // A named choice: its default when absent, else its parse, the error
    // naming the file and the key.
    fn named<T: Default>(
        file: &str,
        key: &str,
        value: Option<&str>,
        parse: fn(&str) -> Result<T, String>,
    ) -> Result<T, LoadError> {
        value.map_or(Ok(T::default()), |name| {
            parse(name).map_err(|message| {
                LoadError::new(
                    file.to_string(),
                    LoadErrorKind::Invalid {
                        key: key.into(),
                        message,
                    },
                )
            })
        })
    }
    let ig_weighting = named(
        &file,
        "ig_weighting",
        r.ig_weighting.as_deref(),
        IgWeighting::parse,
    )?;
    let sampler = named(&file, "sampler", r.sampler.as_deref(), Sampler::parse)?;
    // Pass-through views: both halves of the blur limit, or neither.
    let pass_through = match (r.pass_max_speed_mps, r.pass_max_rate_radps) {
        (None, None) => None,
        (Some(max_speed_mps), Some(max_rate_radps)) => Some(PassThrough {
            max_speed_mps,
            max_rate_radps,
        }),
        (s, _) => {
            let (given, missing) = if s.is_some() {
                ("pass_max_speed_mps", "pass_max_rate_radps")
            } else {
                ("pass_max_rate_radps", "pass_max_speed_mps")
            };
            return Err(LoadError::new(
                file.clone(),
                LoadErrorKind::Invalid {
                    key: missing.into(),
                    message: format!(
                        "{given} is set and {missing} is not: pass-through views need both halves of the blur limit (or neither, to stop at every view)"
                    ),
                },
            ));
        }
    };
    let params = PlannerParams {
        max_candidates: r.max_candidates,
        window: r.window,
        v_base_mps: r.v_base_mps,
        v_eef_mps: r.v_eef_mps,
        t_step_s: r.t_step_s,
        omega_max_rps: r.omega_max_rps,
        alpha_max_rps2: r.alpha_max_rps2,
        seed: r.seed,
        roll_samples: r.roll_samples,
        min_elevation_deg: r.min_elevation_deg,
        max_elevation_deg: r.max_elevation_deg,
        beam_width: r.beam_width,
        beam_candidates: r.beam_candidates,
        ig_weighting,
        sampler,
        transit_frames: r
            .transit_frames
            .unwrap_or(PlannerParams::default().transit_frames),
        transit_top_k: r
            .transit_top_k
            .unwrap_or(PlannerParams::default().transit_top_k),
        seek_unseen: r
            .seek_unseen
            .unwrap_or(PlannerParams::default().seek_unseen),
        later_poses: r
            .later_poses
            .unwrap_or(PlannerParams::default().later_poses),
        later_discount: r
            .later_discount
            .unwrap_or(PlannerParams::default().later_discount),
        pass_through,
        ..PlannerParams::default()
    };
    params.validate().map_err(|e| {
        LoadError::new(
            file.clone(),
            LoadErrorKind::Invalid {
                key: "planner".into(),
                message: e.to_string(),
            },
        )
    })?;
    Ok(LoadedPlanner {
        params,
        start_pose: r.start_pose,
        file,
    })
}
