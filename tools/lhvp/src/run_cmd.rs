//! `lhvp run`: the executor on iceoryx2 and the real clock, its flags with
//! a run file laid over them.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use crate::choices::{self, MethodArg, WakeupArg};
use crate::patrol_args::{Common, ScheduleArgs, exit_with, stop_flag};
use anyhow::{Context, Result, bail};
use clap::Args;
use lhvp_runtime::ipc::{RealTime, RunConfig, run_executor};

/// The executor on iceoryx2 and the real clock.
#[derive(Args)]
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
}

/// A tick this long after the one before stops the run (exit 7) unless
/// `[supervision] max_tick_gap_ms` says otherwise: 250 ms, half the time
/// after which the executor takes its arm driver for dead.
const DEFAULT_MAX_TICK_GAP_NS: u64 = 250_000_000;

/// `config/run.toml`.
#[derive(serde::Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RunFile {
    prefix: Option<String>,
    scene: Option<String>,
    path: Option<String>,
    laps: Option<usize>,
    steps: Option<usize>,
    method: Option<String>,
    robot: Option<PathBuf>,
    planner: Option<PathBuf>,
    tick_hz: Option<f64>,
    stop_at_poses_s: Option<f64>,
    schedule: Option<String>,
    replan_deviation_rad: Option<f64>,
    wakeup: Option<String>,
    out: Option<PathBuf>,
    realtime: Option<RealTimeFile>,
    supervision: Option<Supervision>,
}

/// `[supervision]` of a run file: the thresholds of input and base
/// supervision (`ExecConfig`'s defaults where omitted).
#[derive(serde::Deserialize, Default, Clone, Copy)]
#[serde(deny_unknown_fields)]
pub struct Supervision {
    /// Odometry older than this holds (the base's liveness by data), ms.
    odom_timeout_ms: Option<f64>,
    /// Joint state older than this holds, ms.
    joints_timeout_ms: Option<f64>,
    /// No joint state for this long: the driver is dead, Faulted, ms.
    driver_dead_ms: Option<f64>,
    /// The base farther than this from the path holds, m.
    max_lateral_m: Option<f64>,
    /// Progress along the path faster than this is a jump and holds, m/s.
    max_base_speed_mps: Option<f64>,
    /// A tick waking this long after the one before stops the run (exit 7),
    /// ms.
    max_tick_gap_ms: Option<f64>,
}

impl Supervision {
    /// Laid over `c`, each value checked against its bound (a watchdog
    /// that never fires is not one).
    fn apply(&self, file: &Path, c: &mut lhvp_exec::ExecConfig) -> Result<()> {
        let ms = |v: f64| (v * 1e6).round() as u64;
        if let Some(v) = self.odom_timeout_ms {
            c.odom_timeout_ns = ms(bounded(file, "odom_timeout_ms", v, 10_000.0)?);
        }
        if let Some(v) = self.joints_timeout_ms {
            c.joints_timeout_ns = ms(bounded(file, "joints_timeout_ms", v, 10_000.0)?);
        }
        if let Some(v) = self.driver_dead_ms {
            c.driver_dead_ns = ms(bounded(file, "driver_dead_ms", v, 60_000.0)?);
        }
        if let Some(v) = self.max_lateral_m {
            c.max_lateral_m = bounded(file, "max_lateral_m", v, 10.0)?;
        }
        if let Some(v) = self.max_base_speed_mps {
            c.max_base_speed_mps = bounded(file, "max_base_speed_mps", v, 10.0)?;
        }
        Ok(())
    }

    /// `max_tick_gap_ms` (checked: > 0, at most 10 s), ns.
    fn max_tick_gap_ns(&self, file: &Path) -> Result<Option<u64>> {
        self.max_tick_gap_ms
            .map(|v| {
                bounded(file, "max_tick_gap_ms", v, 10_000.0).map(|v| (v * 1e6).round() as u64)
            })
            .transpose()
    }
}

/// `v` of `[supervision] key`, or an error naming the file, the key and
/// the range allowed, (0, max].
fn bounded(file: &Path, key: &str, v: f64, max: f64) -> Result<f64> {
    if !(v.is_finite() && v > 0.0 && v <= max) {
        bail!(
            "{}: [supervision] {key} = {v}: allowed a number > 0 and at most {max}",
            file.display()
        );
    }
    Ok(v)
}

#[derive(serde::Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RealTimeFile {
    fifo_priority: Option<i32>,
    lock_memory: Option<bool>,
    cpu: Option<usize>,
}

/// The flags, with a run file's keys laid over the ones not given on the
/// command line (`given` holds the ids of those that were): a flag given
/// explicitly wins over the file, the file over a flag's default.
fn with_run_file(a: &RunArgs, given: &BTreeSet<String>) -> Result<RunArgs> {
    let from_file = |id: &str| !given.contains(id);
    let mut r = RunArgs {
        run_file: None,
        common: a.common.clone(),
        method: a.method,
        out: a.out.clone(),
        lock_memory: a.lock_memory,
        cpu: a.cpu,
        fifo_priority: a.fifo_priority,
        as_hil: a.as_hil,
        wakeup: a.wakeup,
        schedule: a.schedule.clone(),
        ping: a.ping,
        init_timeout_s: a.init_timeout_s,
        max_s: a.max_s,
        inject_panic: a.inject_panic.clone(),
        inject_panic_after_s: a.inject_panic_after_s,
        supervision: None,
        coverage: a.coverage.clone(),
    };
    let Some(file) = &a.run_file else {
        return Ok(r);
    };
    let text =
        std::fs::read_to_string(file).with_context(|| format!("reading {}", file.display()))?;
    let f: RunFile =
        toml::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", file.display()))?;
    let base = file.parent().unwrap_or(Path::new("."));
    let rel = |p: PathBuf| if p.is_absolute() { p } else { base.join(p) };
    if let Some(sv) = f.supervision {
        // Checked now, so a bad value is refused before anything starts.
        sv.apply(file, &mut lhvp_exec::ExecConfig::default())?;
        sv.max_tick_gap_ns(file)?;
        r.supervision = Some((file.clone(), sv));
    }
    let c = &mut r.common;
    if let Some(v) = f.prefix
        && from_file("prefix")
    {
        c.prefix = v;
    }
    if let Some(v) = f.scene
        && from_file("scene")
    {
        // A built-in name stays a name; a file is relative to the run file.
        c.scene = if base.join(&v).is_file() {
            base.join(&v).display().to_string()
        } else {
            v
        };
    }
    if let Some(v) = f.path
        && from_file("path")
    {
        c.path = v;
    }
    if let Some(v) = f.laps
        && from_file("laps")
    {
        c.laps = v;
    }
    if f.steps.is_some() && from_file("steps") {
        c.steps = f.steps;
    }
    if let Some(v) = f.robot
        && from_file("robot")
    {
        c.robot = Some(rel(v));
    }
    if let Some(v) = f.planner
        && from_file("planner")
    {
        c.planner = Some(rel(v));
    }
    if let Some(v) = f.tick_hz
        && from_file("tick_hz")
    {
        c.tick_hz = v;
    }
    if let Some(v) = f.stop_at_poses_s
        && from_file("stop_at_poses")
    {
        c.stop_at_poses = v;
    }
    let in_file = |e: anyhow::Error| anyhow::anyhow!("{}: {e}", file.display());
    if let Some(v) = f.method
        && from_file("method")
    {
        r.method = choices::parse("method", &v).map_err(in_file)?;
    }
    if let Some(v) = f.wakeup
        && from_file("wakeup")
    {
        r.wakeup = choices::parse("wakeup", &v).map_err(in_file)?;
    }
    if let Some(v) = f.schedule
        && from_file("schedule")
    {
        r.schedule.schedule = lhvp_exec::Schedule::parse(&v)
            .map_err(|e| anyhow::anyhow!("{}: schedule = \"{v}\": {e}", file.display()))?;
    }
    if let Some(v) = f.replan_deviation_rad
        && from_file("replan_deviation_rad")
    {
        r.schedule.replan_deviation_rad = v;
    }
    if let Some(v) = f.out
        && from_file("out")
    {
        r.out = rel(v);
    }
    if let Some(rt) = f.realtime {
        if rt.fifo_priority.is_some() && from_file("fifo_priority") {
            r.fifo_priority = rt.fifo_priority;
        }
        if let Some(v) = rt.lock_memory
            && from_file("lock_memory")
        {
            r.lock_memory = v;
        }
        if rt.cpu.is_some() && from_file("cpu") {
            r.cpu = rt.cpu;
        }
    }
    Ok(r)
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
        sv.apply(file, &mut exec)?;
        // A gap of a tick or two is jitter, not a stall.
        if let Some(gap) = sv.max_tick_gap_ns(file)?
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
        max_tick_gap_ns: match &a.supervision {
            Some((file, sv)) => sv.max_tick_gap_ns(file)?,
            None => None,
        }
        .unwrap_or(DEFAULT_MAX_TICK_GAP_NS),
        inject_panic: match &a.inject_panic {
            Some(site) => Some((
                lhvp_runtime::ipc::PanicSite::parse(site).context("--inject-panic")?,
                a.inject_panic_after_s,
            )),
            None => None,
        },
        tick_probe: None,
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
    println!(
        "run `{}` on {}/{} over iceoryx2 (prefix `{}`), {} Hz tick",
        method.name(),
        patrol.scene.scene.name,
        patrol.path.name,
        cfg.prefix,
        cfg.exec.tick_hz
    );
    let (summary, lat) = run_executor(&patrol, &cfg, &stop, &mut |l| println!("{l}"))?;
    crate::sim_cmd::print_summary(&summary);
    if let Some(p) = lat.e2e_joint_state {
        println!("{:>16}: {p}", "e2e joint state");
    }
    if let Some(p) = lat.e2e_odometry {
        println!("{:>16}: {p}", "e2e odometry");
    }
    println!(
        "wake-up: {}; {} deadline misses; {} tick records dropped",
        lat.wakeup, lat.deadline_misses, lat.recording_dropped
    );
    println!(
        "inputs: {} odometry and {} joint states rejected before the tick; writer restarts (resynchronised): odometry {}, joint state {}; {} receive errors",
        lat.rejected_odometry,
        lat.rejected_joint_state,
        lat.restarts_odometry,
        lat.restarts_joint_state,
        lat.receive_errors
    );
    if let Some(ms) = lat.driver_death_to_fault_ms {
        println!("the arm driver died: Faulted {ms:.1} ms later");
    }
    if lat.faulted_at_ns > 0 {
        println!(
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
    println!("run folder {}", cfg.out.display());
    println!(
        "stopped: {}; the arm braked to rest; exit {}",
        lat.stop_cause, lat.exit_code
    );
    exit_with(lat.exit_code)
}
