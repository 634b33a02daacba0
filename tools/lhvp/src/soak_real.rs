//! `lhvp soak --real-s S`: the executor, the mock base and the mock arm as
//! processes on iceoryx2 and the real clock, through one patrol of S
//! seconds, with faults done to the processes at random times (stopped,
//! killed, restarted); what the executor did about each is judged from the
//! statuses it published, its memory sampled from /proc throughout.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use anyhow::{Context, Result, bail};
use lhvp_msgs::StatusMsg;
use lhvp_runtime::monotonic_ns;
use lhvp_runtime::soak::{
    Injection, ProcessFault, SeenStatus, draw_process_faults, judge, rss_kib_of,
};
use rustix::process::{Pid, Signal, kill_process};
use serde::Serialize;

use crate::hil_cmd::{Procs, arm_report};
use crate::patrol_args::{Common, exit_with, stop_flag};

/// The report of a real-clock soak.
#[derive(Serialize)]
struct RealSoakReport {
    /// Seconds of patrol asked for, and wall seconds it took.
    real_s: f64,
    wall_s: f64,
    seed: u64,
    /// Faults done to the processes, and how many went as specified.
    faults: usize,
    recovered: usize,
    latched: usize,
    unexpected: usize,
    /// Setpoints the mock arm checked independently, and how many broke a
    /// limit (must be 0).
    setpoints_checked: u64,
    violations: u64,
    /// Setpoints the mock arm's validation rejected (must be 0: the
    /// executor sends nothing invalid), and why.
    arm_rejected: u64,
    arm_rejected_why: String,
    /// The executor's resident memory: at the first sample (5 s into the
    /// patrol), after the first lap of the path (the first patrol), the
    /// most after that and how far above, and at the last sample before
    /// the driver's death, KiB; flat when the growth is at most
    /// `FLAT_WITHIN_KIB`.
    rss_start_kib: u64,
    first_lap_s: f64,
    rss_after_first_lap_kib: u64,
    rss_max_after_first_lap_kib: u64,
    rss_growth_kib: u64,
    rss_end_kib: u64,
    /// Every sample, once a second: (s from the patrol's start, KiB).
    rss_trace: Vec<(f64, u64)>,
    /// The executor's exit status (3: Faulted, as the driver's death must
    /// leave it) and its latency figures (tick jitter and compute
    /// percentiles, deadline misses, inputs rejected, writer restarts).
    exit_code: Option<i32>,
    latency: serde_json::Value,
    judged: Vec<lhvp_runtime::soak::Judged>,
}

/// The statuses the executor publishes, as received (changes only).
fn watch_status(
    prefix: String,
    start_ns: u64,
    stop: Arc<AtomicBool>,
    seen: Arc<Mutex<Vec<SeenStatus>>>,
) -> Result<std::thread::JoinHandle<()>> {
    let (ready_tx, ready_rx) = std::sync::mpsc::channel();
    let h = std::thread::spawn(move || {
        let joined = lhvp_runtime::Bus::join(&prefix, "soak").and_then(|bus| {
            let sub = bus.subscriber::<StatusMsg>(&bus.services().status())?;
            Ok((bus, sub))
        });
        let (_bus, sub) = match joined {
            Ok(v) => {
                let _ = ready_tx.send(Ok(()));
                v
            }
            Err(e) => {
                let _ = ready_tx.send(Err(e.to_string()));
                return;
            }
        };
        let mut last = None;
        while !stop.load(Ordering::Acquire) {
            while let Ok(Some(m)) = sub.receive() {
                let now = (monotonic_ns() as f64 - start_ns as f64) * 1e-9;
                let s = SeenStatus {
                    t_s: now,
                    mode: m.mode,
                    fault: m.fault,
                };
                if last != Some((m.mode, m.fault)) {
                    last = Some((m.mode, m.fault));
                    seen.lock().unwrap_or_else(|p| p.into_inner()).push(s);
                }
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    });
    match ready_rx.recv_timeout(Duration::from_secs(10)) {
        Ok(Ok(())) => Ok(h),
        Ok(Err(e)) => bail!("the soak's status watch: {e}"),
        Err(_) => bail!("the soak's status watch never joined the bus"),
    }
}

fn signal(procs: &mut Procs, name: &str, sig: Signal) {
    if let Some(c) = procs.child(name)
        && let Some(pid) = Pid::from_raw(c.id() as i32)
    {
        let _ = kill_process(pid, sig);
    }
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
    // One patrol a little longer than asked: laps of the path, cut to the
    // steps that take `real_s` (the driver's death ends it 8 s early).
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
    let dir = PathBuf::from("runs/soak-real");
    std::fs::create_dir_all(&dir)
        .map_err(|e| anyhow::anyhow!("creating {}: {e}", dir.display()))?;
    let out = out.map_or_else(|| PathBuf::from("runs/soak-real.json"), Path::to_path_buf);
    // Everyone loads the scene first; the patrol starts together.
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
    let stop = stop_flag()?;
    let stop_watch = Arc::new(AtomicBool::new(false));
    let seen = Arc::new(Mutex::new(Vec::new()));
    let watch = watch_status(
        common.prefix.clone(),
        start_ns,
        Arc::clone(&stop_watch),
        Arc::clone(&seen),
    )?;
    let mut procs = Procs {
        children: Vec::new(),
    };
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
    procs.spawn("executor", &run_args)?;
    let exec_pid = procs
        .child("executor")
        .map(|c| c.id().to_string())
        .context("no executor process")?;

    let t = || (monotonic_ns() as f64 - start_ns as f64) * 1e-9;
    let wall0 = std::time::Instant::now();
    let mut rss: Vec<(f64, u64)> = Vec::new();
    let mut next_rss = 5.0;
    let mut i = 0;
    // An injection under way: what to undo, and when.
    let mut undo: Option<(f64, ProcessFault)> = None;
    let mut dead_from = f64::INFINITY;
    let status = loop {
        let sig = stop.load(Ordering::Acquire);
        if sig != 0 {
            signal(&mut procs, "mock-arm", Signal::CONT);
            signal(&mut procs, "mock-base", Signal::CONT);
            procs.shutdown();
            stop_watch.store(true, Ordering::Release);
            eprintln!("soak: interrupted by signal {sig}; the executor was stopped first");
            return exit_with(128 + sig as i32);
        }
        let now = t();
        if now >= next_rss && now < dead_from {
            rss.push((now, rss_kib_of(&exec_pid)));
            next_rss += 1.0;
        }
        if let Some((until, fault)) = undo
            && now >= until
        {
            match fault {
                ProcessFault::ArmStall { .. } | ProcessFault::ArmDies { .. } => {
                    signal(&mut procs, "mock-arm", Signal::CONT)
                }
                ProcessFault::BaseStall { .. } => signal(&mut procs, "mock-base", Signal::CONT),
                ProcessFault::BaseRestart { .. } => {
                    procs.children.retain(|(n, _)| *n != "mock-base");
                    procs.spawn("mock-base", &base_args)?;
                }
            }
            undo = None;
        }
        if undo.is_none()
            && let Some(inj) = injections.get(i)
            && now >= inj.at_s
        {
            let Injection { at_s, fault } = *inj;
            match fault {
                ProcessFault::ArmStall { .. } => signal(&mut procs, "mock-arm", Signal::STOP),
                ProcessFault::ArmDies { .. } => {
                    signal(&mut procs, "mock-arm", Signal::STOP);
                    dead_from = at_s;
                }
                ProcessFault::BaseStall { .. } => signal(&mut procs, "mock-base", Signal::STOP),
                ProcessFault::BaseRestart { .. } => {
                    if let Some(c) = procs.child("mock-base") {
                        let _ = c.kill();
                        let _ = c.wait();
                    }
                }
            }
            println!(
                "{:>6.1} s  {}",
                now,
                serde_json::to_string(&fault).unwrap_or_default()
            );
            undo = Some((at_s + fault.duration_s(), fault));
            i += 1;
        }
        if let Some(c) = procs.child("executor")
            && let Ok(Some(st)) = c.try_wait()
        {
            break Some(st);
        }
        let restarting = matches!(undo, Some((_, ProcessFault::BaseRestart { .. })));
        for name in ["mock-arm", "mock-base"] {
            if name == "mock-base" && restarting {
                continue;
            }
            if let Some(c) = procs.child(name)
                && let Ok(Some(st)) = c.try_wait()
            {
                signal(&mut procs, "mock-arm", Signal::CONT);
                procs.shutdown();
                stop_watch.store(true, Ordering::Release);
                bail!("{name} exited early ({st}) {now:.1} s into the soak");
            }
        }
        if now > span_s + 60.0 {
            break None;
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    // The arm comes back to take the last setpoints and write its report.
    signal(&mut procs, "mock-arm", Signal::CONT);
    signal(&mut procs, "mock-base", Signal::CONT);
    std::thread::sleep(Duration::from_millis(300));
    procs.shutdown();
    std::thread::sleep(Duration::from_millis(100));
    stop_watch.store(true, Ordering::Release);
    let _ = watch.join();
    if let Ok(bus) = lhvp_runtime::Bus::join(&common.prefix, "soak-cleanup") {
        bus.cleanup_dead();
    }
    let seen = std::mem::take(&mut *seen.lock().unwrap_or_else(|p| p.into_inner()));
    let judged = judge(&injections[..i], &seen, driver_dead_s);
    let read = |name: &str| -> Result<serde_json::Value> {
        let f = dir.join(name);
        let text =
            std::fs::read_to_string(&f).with_context(|| format!("reading {}", f.display()))?;
        serde_json::from_str(&text).with_context(|| format!("reading {}", f.display()))
    };
    let latency = read("latency.json")?;
    let arm = read("arm_report.json")?;
    let violations = arm["violations"].as_array().map_or(0, |v| v.len()) as u64;
    let after_lap: Vec<u64> = rss
        .iter()
        .filter(|r| r.0 >= first_lap_s)
        .map(|r| r.1)
        .collect();
    let (rss_after_first_lap_kib, rss_max_after_first_lap_kib, rss_growth_kib) =
        lhvp_runtime::soak::growth(&after_lap);
    let ok_latched = judged
        .iter()
        .filter(|j| j.ok && matches!(j.injection.fault, ProcessFault::ArmDies { .. }))
        .count();
    let ok_all = judged.iter().filter(|j| j.ok).count();
    let exit_code = status.and_then(|s| s.code());
    let mut report = RealSoakReport {
        real_s,
        wall_s: wall0.elapsed().as_secs_f64(),
        seed,
        faults: injections.len(),
        recovered: ok_all - ok_latched,
        latched: ok_latched,
        unexpected: injections.len() - ok_all,
        setpoints_checked: arm["setpoints_checked"].as_u64().unwrap_or(0),
        violations,
        arm_rejected: arm["rejected"].as_u64().unwrap_or(0),
        arm_rejected_why: arm["rejected_why"].as_str().unwrap_or("").into(),
        rss_start_kib: rss.first().map_or(0, |r| r.1),
        first_lap_s,
        rss_after_first_lap_kib,
        rss_max_after_first_lap_kib,
        rss_growth_kib,
        rss_end_kib: rss.last().map_or(0, |r| r.1),
        rss_trace: rss.clone(),
        exit_code,
        latency,
        judged,
    };
    // The driver's death latches and ends the run with exit 3; anything
    // else is not as specified.
    if exit_code != Some(3) {
        report.unexpected = report.unexpected.max(1);
    }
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
    if let Some(parent) = out.parent() {
        std::fs::create_dir_all(parent).with_context(|| parent.display().to_string())?;
    }
    let json = serde_json::to_string_pretty(&report).context("the report")?;
    std::fs::write(&out, json + "\n").with_context(|| out.display().to_string())?;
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
        real_s,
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
    println!("report {}, run folder {}", out.display(), dir.display());
    if report.unexpected > 0
        || report.violations > 0
        || report.arm_rejected > 0
        || report.rss_growth_kib > flat_within_kib
    {
        bail!("the soak failed: see {}", out.display());
    }
    Ok(())
}
