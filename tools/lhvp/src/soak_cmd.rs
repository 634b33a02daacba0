//! `lhvp soak`: the simulated patrol again and again with random faults.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use lhvp_exec::sim::{Patrol, PatrolSpec, SimConfig};
use lhvp_exec::soak::soak_sim;

/// Soak the executor: patrols with randomised faults until a number of
/// ticks; every fault recovered or latched as specified, no setpoint beyond
/// a limit, memory flat.
#[derive(Args)]
pub struct SoakArgs {
    /// Simulated ticks to run in all (the full soak: 1000000 or more).
    #[arg(long)]
    ticks: u64,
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
    /// The report (JSON).
    #[arg(long, default_value = "runs/soak.json")]
    out: PathBuf,
}

pub fn soak(a: &SoakArgs) -> Result<()> {
    if a.ticks == 0 {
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
        patrol.scene.scene.name, patrol.path.name, a.ticks, a.seed
    );
    let report = soak_sim(&patrol, &SimConfig::default(), a.ticks, a.seed, &mut |p| {
        println!(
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
        );
    })?;
    if let Some(parent) = a.out.parent() {
        std::fs::create_dir_all(parent).with_context(|| parent.display().to_string())?;
    }
    let json = serde_json::to_string_pretty(&report).context("the report")?;
    std::fs::write(&a.out, json + "\n").with_context(|| a.out.display().to_string())?;
    println!(
        "{} patrols, {} ticks in {:.0} s; {} faults: {} patrols recovered, {} latched, {} not as specified; {} setpoints beyond a limit; RSS {} KiB after the first patrol, {} KiB after a quarter of them, at most {} KiB after that, {} KiB after the last",
        report.patrols,
        report.ticks,
        report.wall_s,
        report.faults,
        report.recovered,
        report.latched,
        report.unexpected,
        report.violations,
        report.rss_start_kib,
        report.rss_warm_kib,
        report.rss_max_after_warm_kib,
        report.rss_end_kib
    );
    if let Some(p) = report.tick_compute {
        println!("tick compute: {p}");
    }
    println!("report {}", a.out.display());
    if report.unexpected > 0 || report.violations > 0 {
        bail!("the soak failed: see {}", a.out.display());
    }
    Ok(())
}
