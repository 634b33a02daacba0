//! `lhvp eval`'s flags into the experiments' settings, each checked.

use anyhow::{Result, bail};
use lhvp_eval::experiments::EvalConfig;

use crate::eval_cmd::EvalArgs;

/// The experiments' settings from the flags, each checked.
pub(crate) fn config(a: &EvalArgs) -> Result<EvalConfig> {
    let mut c = if a.quick {
        EvalConfig::quick()
    } else {
        EvalConfig::paper()
    };
    if !a.only.is_empty() {
        c.only = a.only.iter().map(|e| e.0).collect();
    }
    if !a.methods.is_empty() {
        c.methods = a.methods.iter().map(|m| m.0).collect();
    }
    if let Some(n) = a.seeds {
        if n == 0 || n > 1000 {
            bail!("--seeds {n}: allowed 1 ..= 1000");
        }
        c.seeds = (0..n).collect();
    }
    if a.first_seed > 0 {
        if a.first_seed > u64::MAX / 2 {
            bail!(
                "--first-seed {}: allowed 0 ..= {}",
                a.first_seed,
                u64::MAX / 2
            );
        }
        c.seeds = c.seeds.iter().map(|s| s + a.first_seed).collect();
    }
    if let Some(m) = a.candidates {
        c.max_candidates = m;
    }
    if let Some(v) = a.v_base {
        c.v_base_mps = v;
    }
    if let Some(v) = a.t_step {
        c.t_step_s = v;
    }
    if let Some(v) = a.v_eef {
        c.v_eef_mps = v;
    }
    if let Some(v) = a.stop_s {
        c.stop_s = v;
    }
    if let Some(v) = a.pixel_stride {
        c.coverage.pixel_stride = v;
    }
    if let Some(v) = a.registration_m {
        c.coverage.registration_m = v;
    }
    if let Some(v) = a.sample_density {
        c.coverage.density_per_m2 = v;
    }
    if let Some(w) = a.ig_weighting {
        c.ig_weighting = w;
    }
    if let Some(s) = a.sampler {
        c.sampler = s;
    }
    if let Some(s) = a.schedule {
        c.schedule = s;
    }
    if let Some(n) = a.transit_frames {
        c.transit_frames = n;
    }
    if let Some(n) = a.transit_top_k {
        c.transit_top_k = n;
    }
    if let Some(n) = a.window {
        c.window = n;
    }
    if let Some(n) = a.beam_width {
        c.beam_width = n;
    }
    if a.beam_candidates.is_some() {
        c.beam_candidates = a.beam_candidates;
    }
    c.pass_max_speed_mps = a.pass_max_speed_mps;
    c.pass_max_rate_radps = a.pass_max_rate_radps;
    let pass_through = c.pass_through().map_err(|e| anyhow::anyhow!("{e}"))?;
    if !a.scene.is_empty() {
        c.layouts = a.scene.clone();
    }
    if !a.path.is_empty() {
        c.paths = a.path.clone();
    }
    c.robot = a.robot.clone();
    c.check_inputs().map_err(|e| anyhow::anyhow!("{e}"))?;
    // Every run's parameters are checked before any runs.
    let mut p = lhvp_plan::PlannerParams {
        max_candidates: c.max_candidates,
        v_base_mps: c.v_base_mps,
        t_step_s: c.t_step_s,
        v_eef_mps: c.v_eef_mps,
        transit_frames: c.transit_frames,
        transit_top_k: c.transit_top_k,
        window: c.window,
        beam_width: c.beam_width,
        beam_candidates: c.beam_candidates,
        pass_through,
        ..lhvp_plan::PlannerParams::default()
    };
    p.validate().map_err(|e| anyhow::anyhow!("{e}"))?;
    p.stop_s = c.stop_s;
    p.validate().map_err(|e| anyhow::anyhow!("--stop-s: {e}"))?;
    Ok(c)
}
