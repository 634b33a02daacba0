//! What `lhvp hil` reports once its processes are done: the fault's
//! timing when the arm was killed, and the mock arm's own check, merged into
//! the run's summary.

use crate::output::out;
use std::path::Path;

use anyhow::{Context, Result};

/// Report the run in `dir`: the fault's timing when the mock arm was
/// killed (`killed_at_ns`), and the mock arm's own check of every setpoint.
pub(crate) fn report(dir: &Path, killed_at_ns: Option<u64>) -> Result<()> {
    let killed = killed_at_ns.is_some();
    if let Some(k) = killed_at_ns {
        let file = dir.join("latency.json");
        let text = std::fs::read_to_string(&file)
            .with_context(|| format!("reading {}", file.display()))?;
        let v: serde_json::Value =
            serde_json::from_str(&text).with_context(|| format!("reading {}", file.display()))?;
        let at = v["faulted_at_ns"].as_u64().unwrap_or(0);
        if at == 0 {
            crate::output::check_failed!("the mock arm was killed but the executor never faulted");
        }
        let ms = at.saturating_sub(k) as f64 / 1e6;
        out!(
            "hil: the executor went Faulted {ms:.1} ms after the mock arm's SIGKILL; then {} brake setpoints to rest in {} ms, {} after rest",
            v["fault_brake_setpoints"],
            v["fault_to_rest_ms"],
            v["published_after_rest"]
        );
        let mut with = v.clone();
        with["kill_to_fault_ms"] = ms.into();
        let out = serde_json::to_string_pretty(&with).context("latency.json")?;
        std::fs::write(&file, out + "\n").with_context(|| format!("writing {}", file.display()))?;
    }
    let arm = std::fs::read_to_string(dir.join("arm_report.json"));
    match arm {
        Ok(text) => {
            let v: serde_json::Value =
                serde_json::from_str(&text).context("reading arm_report.json")?;
            let n = v["violations"].as_array().map(|a| a.len()).unwrap_or(0);
            out!(
                "hil: mock arm checked {} setpoints independently: {} beyond a limit, {} gaps in their sequence",
                v["setpoints_checked"],
                n,
                v["gaps"]
            );
            // The arm's independent check goes into the run's summary.
            let checked = v["setpoints_checked"].as_u64().unwrap_or(0);
            lhvp_runtime::summary::update(dir, |s| {
                s.safety.setpoints_checked = checked;
                s.safety.limit_violations = n;
            })?;
            if n > 0 {
                crate::output::check_failed!("{n} setpoints broke a limit on the mock arm");
            }
        }
        Err(_) if killed => out!("hil: the mock arm was killed, so it left no report"),
        Err(e) => crate::output::failed!("{}: {e}", dir.join("arm_report.json").display()),
    }
    out!("run folder {}", dir.display());
    Ok(())
}
