//! `lhvp soak`: the simulated patrol again and again with random faults
//! (`--ticks`), or the HIL processes on the real clock through one long
//! patrol with faults done to them (`--real-s`).

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use lhvp_runtime::patrol::{Patrol, PatrolSpec};
use lhvp_runtime::sim::SimConfig;
use lhvp_runtime::soak::soak_sim;

/// Soak the executor: patrols with randomised faults until a number of
/// ticks (simulated) or seconds (HIL, real clock); every fault recovered or
/// latched as specified, no setpoint beyond a limit, memory flat.
#[derive(Args)]
#[command(group(clap::ArgGroup::new("length").required(true).args(["ticks", "real_s"])))]
pub struct SoakArgs {
    /// Simulated ticks to run in all (the full soak: 1000000 or more).
    #[arg(long)]
    ticks: Option<u64>,
    /// Seconds of one real-clock HIL patrol (the executor, mock base and
    /// mock arm as processes; the full soak: 600 or more), with the
    /// processes stopped, killed and restarted at random times.
    #[arg(long, value_name = "S")]
    real_s: Option<f64>,
    /// A scene file, or a built-in scene name (triangle, linear).
    #[arg(long, default_value = "triangle")]
    scene: String,
    /// The patrol path.
    #[arg(long, default_value = "zigzag")]
    path: String,
    /// Candidates per step (M).
    #[arg(long)]
    candidates: Option<usize>,
    /// Seed of the fault draws.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// The report (JSON; default runs/soak.json, or runs/soak-real.json
    /// with --real-s, whose run folder is runs/soak-real/).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Resident memory may grow this much after the first full patrol and
    /// still count as flat, KiB. The full soak's limit is the default; a
    /// short soak of a few patrols measures the allocator's run-to-run
    /// variation more than a trend (docs/testing.md), and may allow more.
    #[arg(long, default_value_t = lhvp_runtime::soak::FLAT_WITHIN_KIB)]
    flat_within_kib: u64,
}

pub fn soak(a: &SoakArgs) -> Result<()> {
    if let Some(s) = a.real_s {
        return crate::soak_real::soak_real(
            s,
            &a.scene,
            &a.path,
            a.candidates,
            a.seed,
            a.out.as_deref(),
            a.flat_within_kib,
        );
    }
    let out = a.out.clone().unwrap_or_else(|| "runs/soak.json".into());
    let ticks = a.ticks.unwrap_or(0);
    if ticks == 0 {
        bail!("--ticks 0: allowed 1 or more");
    }
    let mut patrol = Patrol::load(&PatrolSpec {
        scene: a.scene.clone(),
        path: a.path.clone(),
        robot: None,
        planner: None,
    })?;
    if let Some(m) = a.candidates {
        patrol.params.max_candidates = m;
    }
    println!(
        "soak on {}/{}: patrols with random faults until {} ticks (seed {})",
        patrol.scene.scene.name, patrol.path.name, ticks, a.seed
    );
    let bar = crate::output::progress(
        ticks,
        "{spinner} soak [{elapsed_precise}] {bar:30} {pos}/{len} ticks, ETA {eta}",
    );
    let mut done = 0u64;
    let report = soak_sim(&patrol, &SimConfig::default(), ticks, a.seed, &mut |p| {
        done += p.ticks;
        bar.set_position(done.min(ticks));
        crate::output::above(
            &bar,
            format!(
                "patrol {:>3}: {} ticks, {} beyond a limit, {} → {} ({}), RSS {} KiB; {}",
                p.index,
                p.ticks,
                p.violations,
                p.expected,
                p.ended,
                if p.ok {
                    "as specified"
                } else {
                    "NOT as specified"
                },
                p.rss_kib,
                p.faults.join(", ")
            ),
        );
    })?;
    bar.finish_and_clear();
    if let Some(parent) = out.parent() {
        std::fs::create_dir_all(parent).with_context(|| parent.display().to_string())?;
    }
    let json = serde_json::to_string_pretty(&report).context("the report")?;
    std::fs::write(&out, json + "\n").with_context(|| out.display().to_string())?;
    println!(
        "{} patrols, {} ticks in {:.0} s; {} faults: {} patrols recovered, {} latched, {} not as specified; {} setpoints beyond a limit; RSS {} KiB after the first patrol, {} KiB after the first that ran to its end, at most {} KiB after that (+{} KiB; flat within {} KiB), {} KiB after the last",
        report.patrols,
        report.ticks,
        report.wall_s,
        report.faults,
        report.recovered,
        report.latched,
        report.unexpected,
        report.violations,
        report.rss_start_kib,
        report.rss_baseline_kib,
        report.rss_max_after_baseline_kib,
        report.rss_growth_kib,
        a.flat_within_kib,
        report.rss_end_kib
    );
    if let Some(p) = report.tick_compute {
        println!("tick compute: {p}");
    }
    println!("report {}", out.display());
    if report.rss_growth_kib > a.flat_within_kib {
        println!(
            "NOT as specified: resident memory grew {} KiB after the first full patrol",
            report.rss_growth_kib
        );
    }
    if report.unexpected > 0 || report.violations > 0 || report.rss_growth_kib > a.flat_within_kib {
        crate::output::check_failed!("the soak failed: see {}", out.display());
    }
    Ok(())
}
