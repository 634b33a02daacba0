//! `lhvp soak --real-s S`: the executor, the mock base and the mock arm as
//! processes on iceoryx2 and the real clock, through one patrol of S
//! seconds, with faults done to the processes at random times (stopped,
//! killed, restarted); what the executor did about each is judged from the
//! statuses it published, its memory sampled from /proc throughout.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use anyhow::{Context, Result, bail};
use lhvp_runtime::bus::Namespace;
use lhvp_runtime::monotonic_ns;
use lhvp_runtime::soak::{Injection, SeenStatus, draw_process_faults, judge};
use lhvp_runtime::supervise::{BusWatch, EXECUTOR, Observed};
use rustix::process::Signal;

use crate::hil_cmd::{arm_report, procs};
use crate::patrol_args::{Common, stop_flag};
use crate::soak_faults::run_faults;
use crate::soak_report::{build_report, print_report};

/// The statuses the executor publishes, as received (changes only).
fn watch_status(prefix: &str, start_ns: u64) -> Result<(BusWatch, Arc<Mutex<Vec<SeenStatus>>>)> {
    let seen = Arc::new(Mutex::new(Vec::new()));
    let into = Arc::clone(&seen);
    let mut last = None;
    let ns = Namespace::from_env().context("the soak's status watch")?;
    let watch = BusWatch::start(ns, prefix, "soak", Duration::from_millis(2), move |o| {
        if let Observed::Status(at, m) = o
            && last != Some((m.mode, m.fault))
        {
            last = Some((m.mode, m.fault));
            let t_s = (at as f64 - start_ns as f64) * 1e-9;
            let s = SeenStatus {
                t_s,
                mode: m.mode,
                fault: m.fault,
            };
            into.lock().unwrap_or_else(|p| p.into_inner()).push(s);
        }
    })
    .context("the soak's status watch")?;
    Ok((watch, seen))
}

/// The soak's patrol: one patrol a little longer than asked, laps of the
/// path cut to the steps that take `real_s` (the driver's death ends it
/// 8 s early), starting 3 s from now so everyone loads the scene first.
pub(crate) struct SoakPlan {
    pub(crate) common: Common,
    /// The first lap's length, s.
    pub(crate) first_lap_s: f64,
    /// The whole patrol's, s.
    pub(crate) span_s: f64,
    /// When the executor faults after the driver's death, s.
    pub(crate) driver_dead_s: f64,
    pub(crate) injections: Vec<Injection>,
    pub(crate) start_ns: u64,
}

fn plan_soak(
    real_s: f64,
    scene: &str,
    path: &str,
    candidates: Option<usize>,
    seed: u64,
) -> Result<SoakPlan> {
    if !(real_s.is_finite() && (30.0..=86_400.0).contains(&real_s)) {
        bail!("--real-s {real_s}: allowed 30 ..= 86400 seconds");
    }
    let mut common = Common {
        scene: scene.into(),
        path: path.into(),
        laps: 1,
        steps: None,
        robot: None,
        planner: None,
        prefix: format!("lhvp-soak-{}", std::process::id()),
        start_ns: None,
        candidates,
        tick_hz: 500.0,
        stop_at_poses: 0.0,
    };
    let lap = common.patrol()?;
    let first_lap_s = common.patrol_s(&lap);
    let spacing = lap.params.spacing_m();
    let steps = ((real_s + 10.0) * lap.params.v_base_mps / spacing).ceil() as usize;
    common.laps = ((steps as f64 * spacing) / lap.path.length_m()).ceil() as usize + 1;
    common.steps = Some(steps);
    let patrol = common.patrol()?;
    let span_s = common.patrol_s(&patrol);
    let driver_dead_s = lhvp_exec::ExecConfig::default().driver_dead_ns as f64 * 1e-9;
    let injections = draw_process_faults(seed, real_s, driver_dead_s);
    let start_ns = monotonic_ns() + 3_000_000_000;
    common.start_ns = Some(start_ns);
    println!(
        "soak (real clock) on {}/{}: one patrol of {:.0} s ({} laps, {} steps, {:.0} m), {} faults done to the processes (seed {seed}); prefix `{}`",
        patrol.scene.scene.name,
        patrol.path.name,
        span_s,
        common.laps,
        steps,
        patrol.path.length_m(),
        injections.len(),
        common.prefix
    );
    Ok(SoakPlan {
        common,
        first_lap_s,
        span_s,
        driver_dead_s,
        injections,
        start_ns,
    })
}

pub fn soak_real(
    real_s: f64,
    scene: &str,
    path: &str,
    candidates: Option<usize>,
    seed: u64,
    out: Option<&Path>,
    flat_within_kib: u64,
) -> Result<()> {
    let plan = plan_soak(real_s, scene, path, candidates, seed)?;
    let common = &plan.common;
    let dir = PathBuf::from("runs/soak-real");
    std::fs::create_dir_all(&dir).map_err(|e| {
        crate::output::coded(
            crate::output::Status::Failure,
            format!("creating {}: {e}", dir.display()),
        )
    })?;
    let out = out.map_or_else(|| PathBuf::from("runs/soak-real.json"), Path::to_path_buf);
    let stop = stop_flag()?;
    let (watch, seen) = watch_status(&common.prefix, plan.start_ns)?;
    let mut procs = procs()?;
    let mut arm_args = common.command("mock-arm");
    arm_args.extend(arm_report(&dir));
    let base_args = common.command("mock-base");
    let mut run_args = common.command("run");
    run_args.extend([
        "--out".into(),
        dir.display().to_string(),
        "--no-coverage".into(),
    ]);
    procs.spawn("mock-arm", &arm_args)?;
    procs.spawn("mock-base", &base_args)?;
    procs.spawn(EXECUTOR, &run_args)?;
    let wall0 = std::time::Instant::now();
    let ran = run_faults(&plan, &mut procs, &stop, &base_args)?;
    // The arm comes back to take the last setpoints and write its report.
    procs.signal("mock-arm", Signal::CONT);
    procs.signal("mock-base", Signal::CONT);
    std::thread::sleep(Duration::from_millis(300));
    procs.shutdown();
    std::thread::sleep(Duration::from_millis(100));
    watch.stop();
    if let Ok(bus) = lhvp_runtime::Bus::join(&common.prefix, "soak-cleanup") {
        bus.cleanup_dead();
    }
    let seen = std::mem::take(&mut *seen.lock().unwrap_or_else(|p| p.into_inner()));
    let judged = judge(&plan.injections[..ran.done], &seen, plan.driver_dead_s);
    let report = build_report(
        &plan,
        &dir,
        ran,
        judged,
        real_s,
        seed,
        wall0.elapsed().as_secs_f64(),
    )?;
    if let Some(parent) = out.parent() {
        std::fs::create_dir_all(parent).with_context(|| parent.display().to_string())?;
    }
    let json = serde_json::to_string_pretty(&report).context("the report")?;
    std::fs::write(&out, json + "\n").with_context(|| out.display().to_string())?;
    print_report(&report, flat_within_kib);
    println!("report {}, run folder {}", out.display(), dir.display());
    if report.unexpected > 0
        || report.violations > 0
        || report.arm_rejected > 0
        || report.rss_growth_kib > flat_within_kib
    {
        crate::output::check_failed!("the soak failed: see {}", out.display());
    }
    Ok(())
}
