//! `lhvp hil`: the executor, the mock base and the mock arm as three
//! processes, started, watched and stopped together; one run folder.

use crate::output::out;
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use crate::choices::{MethodArg, WakeupArg};
use crate::hil_report::report;
use crate::patrol_args::{Common, PARENT_ENV, ScheduleArgs, exit_with, stop_flag};
use anyhow::{Context, Result};
use clap::Args;
use lhvp_runtime::supervise::{EXECUTOR, Procs};

/// Hardware in the loop: the executor, the mock base and the mock arm as
/// three processes on iceoryx2 and the real clock.
#[derive(Args)]
pub struct HilArgs {
    #[command(flatten)]
    pub(crate) common: Common,
    /// The planning method.
    #[arg(long, value_enum, default_value = "lhvp")]
    pub(crate) method: MethodArg,
    /// The run folder (default: runs/hil-SCENE-PATH-METHOD).
    #[arg(long)]
    pub(crate) out: Option<PathBuf>,
    /// (testing) Kill the mock arm with SIGKILL this many seconds into the
    /// patrol, to see the executor fault.
    #[arg(long)]
    pub(crate) kill_arm_after_s: Option<f64>,
    /// How the executor's tick waits.
    #[arg(long, value_enum, default_value = "sleep")]
    pub(crate) wakeup: WakeupArg,
    #[command(flatten)]
    pub(crate) schedule: ScheduleArgs,
    /// Measure iceoryx2's raw latency too: the mock arm publishes pings at
    /// this rate, the executor busy-polls them.
    #[arg(long)]
    pub(crate) ping_hz: Option<f64>,
    /// Ask for real-time scheduling (SCHED_FIFO 80) of the executor's tick
    /// and locked memory; what the OS grants is printed.
    #[arg(long)]
    pub(crate) rt: bool,
    /// (testing) Passed to the executor: panic on this thread of it
    /// (tick, worker, recorder, watch).
    #[arg(long, hide = true)]
    pub(crate) inject_panic: Option<String>,
    /// (testing) ... this many seconds into the patrol.
    #[arg(long, hide = true, default_value_t = 1.0)]
    pub(crate) inject_panic_after_s: f64,
    #[command(flatten)]
    pub(crate) coverage: crate::sim_cmd::CoverageArgs,
    #[command(flatten)]
    pub(crate) foxglove: crate::patrol_args::FoxgloveArgs,
    /// Print one JSON document on stdout (the run folder and its summary.json); the text goes to
    /// stderr.
    #[arg(long)]
    pub(crate) json: bool,
}

/// The processes of a setup, started from this binary: each in a process
/// group of its own (a terminal's Ctrl-C reaches the supervisor alone,
/// which stops the executor first and the mocks after) and told to ask for
/// SIGTERM should the supervisor die.
pub(crate) fn procs() -> Result<Procs> {
    let exe = std::env::current_exe().context("finding the lhvp binary")?;
    Ok(Procs::new(exe)
        .env(PARENT_ENV, &std::process::id().to_string())
        .own_groups())
}

/// The mock arm's flags for its report in the run folder `dir`.
pub(crate) fn arm_report(dir: &Path) -> [String; 2] {
    [
        "--report".into(),
        dir.join("arm_report.json").display().to_string(),
    ]
}

pub fn hil(a: &HilArgs) -> Result<()> {
    hil_cmd_inner(a)
}

pub(crate) fn hil_cmd_inner(a: &HilArgs) -> Result<()> {
    crate::output::set_json(a.json);
    let method = a.method.0;
    a.schedule.apply(&mut lhvp_exec::ExecConfig::default())?;
    let patrol = a.common.patrol()?;
    let dir = a.out.clone().unwrap_or_else(|| {
        PathBuf::from(format!(
            "runs/hil-{}-{}-{}",
            patrol.scene.scene.name,
            patrol.path.name,
            method.name()
        ))
    });
    let mut common = a.common.clone();
    if common.prefix == "lhvp" {
        common.prefix = format!("lhvp-hil-{}", std::process::id());
    }
    // The prefix is this setup's before any process of it starts: a second
    // `hil` on it is refused here, not cross-wired with this one's.
    let _setup =
        lhvp_runtime::bus::claim_role(&common.prefix, "hil").map_err(|e| anyhow::anyhow!("{e}"))?;
    std::fs::create_dir_all(&dir).map_err(|e| {
        crate::output::coded(
            crate::output::Status::Failure,
            format!("creating {}: {e}", dir.display()),
        )
    })?;
    // Everyone loads the scene first; the patrol starts together.
    common.start_ns = Some(lhvp_runtime::monotonic_ns() + 2_000_000_000);
    let patrol_s = common.patrol_s(&patrol);
    out!(
        "hil `{}` on {}/{}: {:.1} m, about {:.0} s of patrol; prefix `{}`",
        method.name(),
        patrol.scene.scene.name,
        patrol.path.name,
        patrol.path.length_m(),
        patrol_s,
        common.prefix
    );
    let stop = stop_flag()?;
    let mut procs = procs()?;
    let mut arm_args = common.command("mock-arm");
    arm_args.extend(arm_report(&dir));
    if let Some(h) = a.ping_hz {
        arm_args.extend(["--ping-hz".into(), h.to_string()]);
    }
    procs.spawn("mock-arm", &arm_args)?;
    procs.spawn("mock-base", &common.command("mock-base"))?;
    let mut run_args = common.command("run");
    run_args.extend([
        "--method".into(),
        method.name().into(),
        "--out".into(),
        dir.display().to_string(),
        "--wakeup".into(),
        a.wakeup.name().into(),
        "--schedule".into(),
        a.schedule.schedule.name().into(),
        "--replan-deviation-rad".into(),
        a.schedule.replan_deviation_rad.to_string(),
        // Measured here, once the run folder is complete.
        "--no-coverage".into(),
        "--as-hil".into(),
    ]);
    run_args.extend(a.foxglove.command());
    if a.ping_hz.is_some() {
        run_args.push("--ping".into());
    }
    if a.rt {
        run_args.extend([
            "--fifo-priority".into(),
            "80".into(),
            "--lock-memory".into(),
        ]);
    }
    if let Some(site) = &a.inject_panic {
        run_args.extend([
            "--inject-panic".into(),
            site.clone(),
            "--inject-panic-after-s".into(),
            a.inject_panic_after_s.to_string(),
        ]);
    }
    procs.spawn(EXECUTOR, &run_args)?;
    let live = LiveLine::start(&common, patrol_s);

    let t0 = Instant::now();
    let mut killed = false;
    let mut killed_at_ns = 0u64;
    let status = loop {
        let sig = stop.load(Ordering::Acquire);
        if sig != 0 {
            procs.shutdown();
            eprintln!(
                "hil: interrupted by signal {sig}; the executor was stopped first, then the mocks"
            );
            return exit_with(128 + sig as i32);
        }
        if let Some(s) = a.kill_arm_after_s
            && !killed
            && t0.elapsed().as_secs_f64() > 2.0 + s
        {
            if let Some(c) = procs.child("mock-arm") {
                killed_at_ns = lhvp_runtime::monotonic_ns();
                let _ = c.kill();
                let _ = c.wait();
                out!("hil: killed the mock arm with SIGKILL");
            }
            killed = true;
        }
        let Some(exec) = procs.child(EXECUTOR) else {
            crate::output::failed!("no executor process");
        };
        if let Ok(Some(st)) = exec.try_wait() {
            break st;
        }
        for name in ["mock-arm", "mock-base"] {
            if killed && name == "mock-arm" {
                continue;
            }
            if let Some(c) = procs.child(name)
                && let Ok(Some(st)) = c.try_wait()
            {
                procs.shutdown();
                crate::output::failed!(
                    "{name} exited early ({st}); the other processes were stopped"
                );
            }
        }
        if t0.elapsed().as_secs_f64() > patrol_s + 120.0 {
            procs.shutdown();
            crate::output::failed!("the patrol did not finish in {:.0} s", patrol_s + 120.0);
        }
        live.draw();
        std::thread::sleep(Duration::from_millis(20));
    };
    live.finish();
    procs.shutdown();
    // Anything a killed process left behind goes now.
    if let Ok(bus) = lhvp_runtime::Bus::join(&common.prefix, "hil") {
        bus.cleanup_dead();
    }
    // Killing the arm must fault the executor (exit 3); otherwise the
    // patrol must finish (exit 0).
    let expected = if killed { 3 } else { 0 };
    // The arm's independent check goes into the summary whatever the
    // executor's end: a failed run is the one whose figures matter most.
    let reported = report(&dir, killed.then_some(killed_at_ns));
    executor_status(status, expected, reported.as_ref().err())?;
    reported?;
    a.coverage.measure(&dir, &patrol)?;
    crate::output::json(&crate::sim_cmd::run_folder_json(&dir)?);
    Ok(())
}

/// The executor's exit against the one expected: its own status passes
/// through (its stop causes are `lhvp run --help`'s); a patrol that should
/// have faulted and did not is a check that failed; a signal is a failure.
fn executor_status(
    status: std::process::ExitStatus,
    expected: i32,
    reported: Option<&anyhow::Error>,
) -> Result<()> {
    if status.code() == Some(expected) {
        return Ok(());
    }
    let code = match status.code() {
        Some(0) => crate::output::Status::CheckFailed as i32,
        Some(c) => c,
        None => crate::output::Status::Failure as i32,
    };
    Err(crate::output::with_code(
        code,
        format!(
            "the executor failed ({status}; expected exit {expected}){}",
            reported.map(|e| format!("; and {e:#}")).unwrap_or_default()
        ),
    ))
}

/// `hil`'s live line on stderr: the executor's own status messages, as an
/// outside observer on the bus receives them (step, views, mode, how late
/// the tick that published woke).
struct LiveLine {
    bar: indicatif::ProgressBar,
    last: std::sync::Arc<std::sync::Mutex<Option<LiveStatus>>>,
    _watch: Option<lhvp_runtime::supervise::BusWatch>,
}

#[derive(Clone, Copy)]
struct LiveStatus {
    msg: lhvp_msgs::StatusMsg,
    /// The largest wake-up lateness of a published tick so far, ms.
    late_ms: f64,
}

impl LiveLine {
    fn start(common: &Common, patrol_s: f64) -> Self {
        use lhvp_runtime::supervise::{BusWatch, Observed};
        let bar = crate::output::progress(
            patrol_s.ceil() as u64,
            "{spinner} [{elapsed_precise}] {bar:24} {msg}",
        );
        bar.set_message("waiting for the executor");
        let last = std::sync::Arc::new(std::sync::Mutex::new(None::<LiveStatus>));
        let into = std::sync::Arc::clone(&last);
        let period_ns = (1e9 / common.tick_hz).round() as i128;
        // Each tick's stamp less its index's place on the tick's clock; the
        // smallest seen is the clock's origin, and a tick later than it
        // woke that late.
        let mut origin = i128::MAX;
        let watch = lhvp_runtime::bus::Namespace::from_env()
            .ok()
            .filter(|_| !bar.is_hidden())
            .and_then(|ns| {
                BusWatch::start(
                    ns,
                    &common.prefix,
                    "hil-live",
                    Duration::from_millis(20),
                    move |o| {
                        if let Observed::Status(_, m) = o {
                            let offset = i128::from(m.stamp_ns) - i128::from(m.tick) * period_ns;
                            origin = origin.min(offset);
                            let late_ms = (offset - origin) as f64 * 1e-6;
                            let mut l = into.lock().unwrap_or_else(|p| p.into_inner());
                            let worst = l.map_or(0.0, |s| s.late_ms);
                            *l = Some(LiveStatus {
                                msg: m,
                                late_ms: worst.max(late_ms),
                            });
                        }
                    },
                )
                .ok()
            });
        LiveLine {
            bar,
            last,
            _watch: watch,
        }
    }

    fn draw(&self) {
        let Some(s) = *self.last.lock().unwrap_or_else(|p| p.into_inner()) else {
            return;
        };
        let m = s.msg;
        let mode = ["init", "ready", "running", "holding", "faulted"]
            .get(usize::from(m.mode))
            .copied()
            .unwrap_or("?");
        self.bar
            .set_position(self.bar.elapsed().as_secs().saturating_sub(2));
        self.bar.set_message(format!(
            "step {} · views on time {}, late {}, missed {} · {mode} · tick late ≤ {:.2} ms",
            m.step, m.views_on_time, m.views_late, m.views_missed, s.late_ms
        ));
    }

    fn finish(&self) {
        self.bar.finish_and_clear();
    }
}
