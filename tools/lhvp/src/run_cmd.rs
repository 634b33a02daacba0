//! `lhvp run`: the executor on iceoryx2 and the real clock, its flags with
//! a run file laid over them.

use crate::output::out;
use std::collections::BTreeSet;
use std::path::PathBuf;

use crate::choices::{MethodArg, WakeupArg};
use crate::patrol_args::{Common, ScheduleArgs, exit_with, stop_flag};
use crate::run_file::{DEFAULT_MAX_TICK_GAP_NS, with_run_file};
use anyhow::{Context, Result, bail};
use clap::Args;
use lhvp_runtime::ipc::{RealTime, RunConfig, run_executor};
use lhvp_runtime::run_file::Supervision;

/// The executor on iceoryx2 and the real clock.
#[derive(Args, Clone)]
pub struct RunArgs {
    /// Run settings (see config/run.toml); keys set there win over the
    /// flags' defaults.
    #[arg(long)]
    pub(crate) run_file: Option<PathBuf>,
    #[command(flatten)]
    pub(crate) common: Common,
    /// The planning method.
    #[arg(long, value_enum, default_value = "lhvp")]
    pub(crate) method: MethodArg,
    /// The run folder.
    #[arg(long, default_value = "runs/run")]
    pub(crate) out: PathBuf,
    /// Lock all memory (mlockall); reported if not granted.
    #[arg(long)]
    pub(crate) lock_memory: bool,
    /// Pin the tick thread to this CPU; reported if not granted.
    #[arg(long)]
    pub(crate) cpu: Option<usize>,
    /// SCHED_FIFO priority for the tick thread; reported if not granted.
    #[arg(long)]
    pub(crate) fifo_priority: Option<i32>,
    /// How the tick waits: `sleep` (to the absolute deadline) or `spin`
    /// (sleep to 200 µs before it, then busy poll).
    #[arg(long, value_enum, default_value = "sleep")]
    pub(crate) wakeup: WakeupArg,
    #[command(flatten)]
    pub(crate) schedule: ScheduleArgs,
    /// Busy-poll `<prefix>/bench/ping` and measure iceoryx2's raw latency.
    #[arg(long)]
    pub(crate) ping: bool,
    /// Give up (exit 5) when no valid joint state has come from the arm
    /// driver this many seconds after the start.
    #[arg(long, default_value_t = 30.0)]
    pub(crate) init_timeout_s: f64,
    /// Give up (exit 6, the arm braked to rest) when the patrol has not
    /// finished this many seconds after its start (default: the patrol's
    /// own length plus 60 s).
    #[arg(long, value_name = "S")]
    pub(crate) max_s: Option<f64>,
    /// Fault injection for tests: panic on this thread (tick, worker,
    /// recorder, watch) --inject-panic-after-s into the patrol.
    #[arg(long, hide = true)]
    pub(crate) inject_panic: Option<String>,
    /// Seconds into the patrol for --inject-panic.
    #[arg(long, hide = true, default_value_t = 2.0)]
    pub(crate) inject_panic_after_s: f64,
    /// Set by `lhvp hil` for the executor it starts: the run's summary and
    /// recording then say `hil`.
    #[arg(long, hide = true)]
    pub(crate) as_hil: bool,
    /// `[supervision]` of the run file, with the file's name.
    #[arg(skip)]
    pub(crate) supervision: Option<(PathBuf, Supervision)>,
    #[command(flatten)]
    pub(crate) coverage: crate::sim_cmd::CoverageArgs,
    #[command(flatten)]
    pub(crate) foxglove: crate::patrol_args::FoxgloveArgs,
}

pub fn run(a: &RunArgs, given: &BTreeSet<String>) -> Result<()> {
    // First: a signal during the setup stops the run as one during the
    // patrol does.
    let stop = stop_flag()?;
    let a = &with_run_file(a, given)?;
    let method = a.method.0;
    let patrol = a.common.patrol()?;
    let mut exec = lhvp_exec::ExecConfig {
        tick_hz: a.common.tick_hz,
        camera_rate_hz: patrol.robot.camera_rate_hz,
        ..lhvp_exec::ExecConfig::default()
    };
    a.schedule.apply(&mut exec)?;
    if let Some((file, sv)) = &a.supervision {
        sv.apply(&mut exec);
        // A gap of a tick or two is jitter, not a stall.
        if let Some(gap) = sv.max_tick_gap_ns
            && gap < 2 * exec.period_ns()
        {
            bail!(
                "{}: [supervision] max_tick_gap_ms = {}: allowed at least two tick periods ({} ms at {} Hz)",
                file.display(),
                gap as f64 * 1e-6,
                2.0 * exec.period_ns() as f64 * 1e-6,
                exec.tick_hz
            );
        }
    }
    let cfg = RunConfig {
        runtime: if a.as_hil {
            lhvp_runtime::summary::Runtime::Hil
        } else {
            lhvp_runtime::summary::Runtime::Run
        },
        prefix: a.common.prefix.clone(),
        method,
        exec,
        budget_fraction: None,
        out: a.out.clone(),
        start_ns: a.common.start_ns,
        max_s: a.max_s.unwrap_or(a.common.patrol_s(&patrol) + 60.0),
        realtime: RealTime {
            fifo_priority: a.fifo_priority,
            lock_memory: a.lock_memory,
            cpu: a.cpu,
        },
        wakeup: a.wakeup.wakeup(),
        ping: a.ping,
        init_timeout_s: a.init_timeout_s,
        max_tick_gap_ns: a
            .supervision
            .as_ref()
            .and_then(|(_, sv)| sv.max_tick_gap_ns)
            .unwrap_or(DEFAULT_MAX_TICK_GAP_NS),
        inject_panic: match &a.inject_panic {
            Some(site) => Some((
                lhvp_runtime::ipc::PanicSite::parse(site).context("--inject-panic")?,
                a.inject_panic_after_s,
            )),
            None => None,
        },
        tick_probe: None,
        foxglove: !a.foxglove.no_foxglove_channels,
        foxglove_live: a.foxglove.foxglove,
    };
    if let Some(v) = a.max_s
        && !(v.is_finite() && v > 0.0)
    {
        bail!("--max-s {v}: allowed a finite number of seconds > 0");
    }
    if !(a.init_timeout_s.is_finite() && a.init_timeout_s > 0.0) {
        bail!(
            "--init-timeout-s {}: allowed a finite number of seconds > 0",
            a.init_timeout_s
        );
    }
    out!(
        "run `{}` on {}/{} over iceoryx2 (prefix `{}`), {} Hz tick",
        method.name(),
        patrol.scene.scene.name,
        patrol.path.name,
        cfg.prefix,
        cfg.exec.tick_hz
    );
    let (summary, lat) = run_executor(&patrol, &cfg, &stop, &mut |sev, l| match sev {
        lhvp_runtime::ipc::Severity::Warning => tracing::warn!("{l}"),
        lhvp_runtime::ipc::Severity::Info => out!("{l}"),
    })?;
    crate::printing::print_summary(&summary);
    if let Some(p) = lat.e2e_joint_state {
        out!("{:>16}: {p}", "e2e joint state");
    }
    if let Some(p) = lat.e2e_odometry {
        out!("{:>16}: {p}", "e2e odometry");
    }
    out!(
        "wake-up: {}; {} deadline misses; {} tick records dropped",
        lat.wakeup,
        lat.deadline_misses,
        lat.recording_dropped
    );
    out!(
        "inputs: {} odometry and {} joint states rejected before the tick; writer restarts (resynchronised): odometry {}, joint state {}; {} receive errors",
        lat.rejected_odometry,
        lat.rejected_joint_state,
        lat.restarts_odometry,
        lat.restarts_joint_state,
        lat.receive_errors
    );
    if let Some(ms) = lat.driver_death_to_fault_ms {
        out!("the arm driver died: Faulted {ms:.1} ms later");
    }
    if lat.faulted_at_ns > 0 {
        out!(
            "fault brake: {} setpoints to rest in {} ms, {} after rest",
            lat.fault_brake_setpoints,
            lat.fault_to_rest_ms
                .map(|v| format!("{v:.1}"))
                .unwrap_or("(not reached)".into()),
            lat.published_after_rest
        );
    }
    if lat.exit_code == 0 {
        a.coverage.measure(&cfg.out, &patrol)?;
    }
    out!("run folder {}", cfg.out.display());
    out!(
        "stopped: {}; the arm braked to rest; exit {}",
        lat.stop_cause,
        lat.exit_code
    );
    exit_with(lat.exit_code)
}
