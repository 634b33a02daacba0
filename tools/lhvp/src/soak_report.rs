//! The real-clock soak's report: built from what its fault loop saw and
//! the run folder's `latency.json` and `arm_report.json`, written as JSON
//! and told in words.

use std::path::Path;

use anyhow::{Context, Result};
use lhvp_runtime::soak::ProcessFault;
use serde::Serialize;

use crate::soak_faults::Ran;
use crate::soak_real::SoakPlan;

/// The report of a real-clock soak.
#[derive(Serialize)]
pub(crate) struct RealSoakReport {
    /// Seconds of patrol asked for, and wall seconds it took.
    pub(crate) real_s: f64,
    pub(crate) wall_s: f64,
    pub(crate) seed: u64,
    /// Faults done to the processes, and how many went as specified.
    pub(crate) faults: usize,
    pub(crate) recovered: usize,
    pub(crate) latched: usize,
    pub(crate) unexpected: usize,
    /// Setpoints the mock arm checked independently, and how many broke a
    /// limit (must be 0).
    pub(crate) setpoints_checked: u64,
    pub(crate) violations: u64,
    /// Setpoints the mock arm's validation rejected (must be 0: the
    /// executor sends nothing invalid), and why.
    pub(crate) arm_rejected: u64,
    pub(crate) arm_rejected_why: String,
    /// The executor's resident memory: at the first sample (5 s into the
    /// patrol), after the first lap of the path (the first patrol), the
    /// most after that and how far above, and at the last sample before
    /// the driver's death, KiB; flat when the growth is at most
    /// `FLAT_WITHIN_KIB`.
    pub(crate) rss_start_kib: u64,
    pub(crate) first_lap_s: f64,
    pub(crate) rss_after_first_lap_kib: u64,
    pub(crate) rss_max_after_first_lap_kib: u64,
    pub(crate) rss_growth_kib: u64,
    pub(crate) rss_end_kib: u64,
    /// Every sample, once a second: (s from the patrol's start, KiB).
    pub(crate) rss_trace: Vec<(f64, u64)>,
    /// The executor's exit status (3: Faulted, as the driver's death must
    /// leave it) and its latency figures (tick jitter and compute
    /// percentiles, deadline misses, inputs rejected, writer restarts).
    pub(crate) exit_code: Option<i32>,
    pub(crate) latency: serde_json::Value,
    pub(crate) judged: Vec<lhvp_runtime::soak::Judged>,
}

/// The report, from what the loop saw and the run folder's
/// `latency.json` and `arm_report.json`.
pub(crate) fn build_report(
    plan: &SoakPlan,
    dir: &Path,
    ran: Ran,
    judged: Vec<lhvp_runtime::soak::Judged>,
    real_s: f64,
    seed: u64,
    wall_s: f64,
) -> Result<RealSoakReport> {
    let read = |name: &str| -> Result<serde_json::Value> {
        let f = dir.join(name);
        let text =
            std::fs::read_to_string(&f).with_context(|| format!("reading {}", f.display()))?;
        serde_json::from_str(&text).with_context(|| format!("reading {}", f.display()))
    };
    let latency = read("latency.json")?;
    let arm = read("arm_report.json")?;
    let violations = arm["violations"].as_array().map_or(0, |v| v.len()) as u64;
    let rss = ran.rss;
    let after_lap: Vec<u64> = rss
        .iter()
        .filter(|r| r.0 >= plan.first_lap_s)
        .map(|r| r.1)
        .collect();
    let (rss_after_first_lap_kib, rss_max_after_first_lap_kib, rss_growth_kib) =
        lhvp_runtime::soak::growth(&after_lap);
    let ok_latched = judged
        .iter()
        .filter(|j| j.ok && matches!(j.injection.fault, ProcessFault::ArmDies { .. }))
        .count();
    let ok_all = judged.iter().filter(|j| j.ok).count();
    let faults = plan.injections.len();
    let exit_code = ran.status.and_then(|s| s.code());
    let mut report = RealSoakReport {
        real_s,
        wall_s,
        seed,
        faults,
        recovered: ok_all - ok_latched,
        latched: ok_latched,
        unexpected: faults - ok_all,
        setpoints_checked: arm["setpoints_checked"].as_u64().unwrap_or(0),
        violations,
        arm_rejected: arm["rejected"].as_u64().unwrap_or(0),
        arm_rejected_why: arm["rejected_why"].as_str().unwrap_or("").into(),
        rss_start_kib: rss.first().map_or(0, |r| r.1),
        first_lap_s: plan.first_lap_s,
        rss_after_first_lap_kib,
        rss_max_after_first_lap_kib,
        rss_growth_kib,
        rss_end_kib: rss.last().map_or(0, |r| r.1),
        rss_trace: rss,
        exit_code,
        latency,
        judged,
    };
    // The driver's death latches and ends the run with exit 3; anything
    // else is not as specified.
    if exit_code != Some(3) {
        report.unexpected = report.unexpected.max(1);
    }
    Ok(report)
}

/// What the soak found, in words.
pub(crate) fn print_report(report: &RealSoakReport, flat_within_kib: u64) {
    if report.arm_rejected > 0 {
        println!(
            "NOT as specified: the mock arm rejected {} setpoints ({})",
            report.arm_rejected, report.arm_rejected_why
        );
    }
    for j in report.judged.iter().filter(|j| !j.ok) {
        println!(
            "NOT as specified: {} at {:.1} s (reacted after {:?} s, resumed after {:?} s)",
            serde_json::to_string(&j.injection.fault).unwrap_or_default(),
            j.injection.at_s,
            j.reacted_after_s,
            j.resumed_after_s
        );
    }
    let pct = |key: &str| {
        let p = &report.latency[key];
        format!(
            "p50 {:.1} µs, p99 {:.1} µs, p99.9 {:.1} µs, max {:.1} µs (n = {})",
            p["p50_us"].as_f64().unwrap_or(f64::NAN),
            p["p99_us"].as_f64().unwrap_or(f64::NAN),
            p["p999_us"].as_f64().unwrap_or(f64::NAN),
            p["max_us"].as_f64().unwrap_or(f64::NAN),
            p["count"]
        )
    };
    println!(
        "{:.0} s of patrol in {:.0} s; {} faults: {} recovered, {} latched, {} not as specified; the mock arm checked {} setpoints: {} beyond a limit, {} rejected; executor exit {:?} ({})",
        report.real_s,
        report.wall_s,
        report.faults,
        report.recovered,
        report.latched,
        report.unexpected,
        report.setpoints_checked,
        report.violations,
        report.arm_rejected,
        report.exit_code,
        report.latency["stop_cause"].as_str().unwrap_or("?")
    );
    println!(
        "executor RSS {} KiB at 5 s, {} KiB after the first lap ({:.0} s), at most {} KiB after that (+{} KiB; flat within {} KiB), {} KiB at the end",
        report.rss_start_kib,
        report.rss_after_first_lap_kib,
        report.first_lap_s,
        report.rss_max_after_first_lap_kib,
        report.rss_growth_kib,
        flat_within_kib,
        report.rss_end_kib
    );
    if report.rss_growth_kib > flat_within_kib {
        println!(
            "NOT as specified: the executor's resident memory grew {} KiB after the first lap",
            report.rss_growth_kib
        );
    }
    println!("tick jitter: {}", pct("tick_jitter"));
    println!("tick compute: {}", pct("tick_compute"));
    println!(
        "deadline misses {}; inputs rejected: odometry {}, joint state {}; writer restarts: odometry {}",
        report.latency["deadline_misses"],
        report.latency["rejected_odometry"],
        report.latency["rejected_joint_state"],
        report.latency["restarts_odometry"]
    );
}
