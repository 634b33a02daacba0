//! `lhvp run`, `lhvp mock-base`, `lhvp mock-arm` and `lhvp hil`: the
//! executor and the mock hardware as processes on iceoryx2.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Child, Command};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use crate::choices::{self, MethodArg, WakeupArg};
use anyhow::{Context, Result, bail};
use clap::Args;
use lhvp_hw::{MockArmConfig, MockBaseConfig};
use lhvp_plan::Method;
use lhvp_runtime::ipc::{
    MockConfig, RealTime, RunConfig, run_executor, run_mock_arm, run_mock_base,
};
use lhvp_runtime::sim::{Patrol, PatrolSpec};

/// What every process of a HIL setup shares.
#[derive(Args, Clone, Debug)]
pub struct Common {
    /// A scene file, or a built-in scene name (triangle, linear).
    #[arg(long, default_value = "triangle")]
    pub(crate) scene: String,
    /// The base path, by name.
    #[arg(long, default_value = "zigzag")]
    pub(crate) path: String,
    /// Walk the path this many times over (a long patrol from a short
    /// path); before --steps.
    #[arg(long, default_value_t = 1)]
    pub(crate) laps: usize,
    /// Walk only the first N steps of the path (N base poses after the start).
    #[arg(long)]
    pub(crate) steps: Option<usize>,
    /// Robot config; the built-in Spot when omitted.
    #[arg(long)]
    pub(crate) robot: Option<PathBuf>,
    /// Planner settings (config/planner.toml); the built-in defaults when omitted.
    #[arg(long)]
    pub(crate) planner: Option<PathBuf>,
    /// Service prefix (two robots on one host need two prefixes).
    #[arg(long, default_value = "lhvp")]
    pub(crate) prefix: String,
    /// Patrol start, CLOCK_MONOTONIC ns (now when omitted); `lhvp hil`
    /// gives all three processes the same.
    #[arg(long)]
    pub(crate) start_ns: Option<u64>,
    /// Candidates per step (M).
    #[arg(long)]
    pub(crate) candidates: Option<usize>,
    /// Executor tick rate, Hz (100 ..= 1000).
    #[arg(long, default_value_t = 500.0)]
    pub(crate) tick_hz: f64,
    /// The base stands still this many seconds at every base pose (0: it
    /// never stops); the planner gives the arm T_step + S to move.
    #[arg(long, default_value_t = 0.0, value_name = "S")]
    pub(crate) stop_at_poses: f64,
}

impl Common {
    /// `lhvp SUB` with the flags every process of the setup shares.
    pub(crate) fn command(&self, sub: &str) -> Vec<String> {
        let mut v = vec![sub.to_string()];
        v.extend(self.args());
        v
    }

    pub(crate) fn args(&self) -> Vec<String> {
        let mut v = vec![
            "--scene".into(),
            self.scene.clone(),
            "--path".into(),
            self.path.clone(),
            "--prefix".into(),
            self.prefix.clone(),
            "--tick-hz".into(),
            self.tick_hz.to_string(),
            "--stop-at-poses".into(),
            self.stop_at_poses.to_string(),
            "--laps".into(),
            self.laps.to_string(),
        ];
        if let Some(n) = self.steps {
            v.extend(["--steps".into(), n.to_string()]);
        }
        if let Some(r) = &self.robot {
            v.extend(["--robot".into(), r.display().to_string()]);
        }
        if let Some(c) = &self.planner {
            v.extend(["--planner".into(), c.display().to_string()]);
        }
        if let Some(s) = self.start_ns {
            v.extend(["--start-ns".into(), s.to_string()]);
        }
        if let Some(m) = self.candidates {
            v.extend(["--candidates".into(), m.to_string()]);
        }
        v
    }

    pub(crate) fn patrol(&self) -> Result<Patrol> {
        if !(100.0..=1000.0).contains(&self.tick_hz) {
            bail!("--tick-hz {}: allowed 100 ..= 1000", self.tick_hz);
        }
        let mut p = Patrol::load(&PatrolSpec {
            scene: self.scene.clone(),
            path: self.path.clone(),
            robot: self.robot.clone(),
            planner: self.planner.clone(),
        })?;
        if let Some(m) = self.candidates {
            if !(1..=MAX_CANDIDATES).contains(&m) {
                bail!("--candidates {m}: allowed 1 ..= {MAX_CANDIDATES}");
            }
            p.params.max_candidates = m;
        }
        p.set_stop_at_poses(self.stop_at_poses)?;
        if !(1..=MAX_LAPS).contains(&self.laps) {
            bail!(
                "--laps {}: allowed 1 ..= {MAX_LAPS} (a longer patrol: a longer path)",
                self.laps
            );
        }
        p.path = p.path.repeated(self.laps);
        if let Some(n) = self.steps {
            if n == 0 {
                bail!("--steps 0: allowed 1 or more");
            }
            p.path = p.path.truncated(n as f64 * p.params.spacing_m());
        }
        Ok(p)
    }

    pub(crate) fn patrol_s(&self, p: &Patrol) -> f64 {
        let poses = (p.path.length_m() / p.params.spacing_m()).ceil();
        p.path.length_m() / p.params.v_base_mps + poses * p.params.stop_s
    }
}

/// The most laps a patrol may walk: set up in about a second, a patrol
/// of days.
const MAX_LAPS: usize = 10_000;

/// The most candidates per step, as the planner file allows.
const MAX_CANDIDATES: usize = 1_000_000;

/// Set by `hil` for its children: its process id.
const PARENT_ENV: &str = "LHVP_HIL_PARENT";

/// A child of `hil` asks for SIGTERM when `hil` dies (and stops at once if
/// it already has).
fn follow_parent(stop: &AtomicUsize) {
    let Some(parent) = std::env::var(PARENT_ENV)
        .ok()
        .and_then(|v| v.parse::<i32>().ok())
    else {
        return;
    };
    let _ = rustix::process::set_parent_process_death_signal(Some(rustix::process::Signal::TERM));
    if rustix::process::getppid().map(|p| p.as_raw_nonzero().get()) != Some(parent) {
        stop.store(signal_hook::consts::SIGTERM as usize, Ordering::Release);
    }
}

/// The number of a signal of SIGINT, SIGTERM, SIGHUP and SIGQUIT that
/// arrived (0 until one does): each asks for a clean stop, the arm braked to
/// rest, everything written. The runtimes read it once, at the first.
pub(crate) fn stop_flag() -> Result<Arc<AtomicUsize>> {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGQUIT, SIGTERM};
    let stop = Arc::new(AtomicUsize::new(0));
    for sig in [SIGINT, SIGTERM, SIGHUP, SIGQUIT] {
        signal_hook::flag::register_usize(sig, Arc::clone(&stop), sig as usize)
            .context("installing signal handlers")?;
    }
    follow_parent(&stop);
    Ok(stop)
}

/// The executor on iceoryx2 and the real clock.
#[derive(Args)]
pub struct RunArgs {
    /// Run settings (see config/run.toml); keys set there win over the
    /// flags' defaults.
    #[arg(long)]
    config: Option<PathBuf>,
    #[command(flatten)]
    common: Common,
    /// The planning method.
    #[arg(long, value_enum, default_value = "lhvp")]
    method: MethodArg,
    /// The run folder.
    #[arg(long, default_value = "runs/run")]
    out: PathBuf,
    /// Lock all memory (mlockall); reported if not granted.
    #[arg(long)]
    lock_memory: bool,
    /// Pin the tick thread to this CPU; reported if not granted.
    #[arg(long)]
    cpu: Option<usize>,
    /// SCHED_FIFO priority for the tick thread; reported if not granted.
    #[arg(long)]
    fifo_priority: Option<i32>,
    /// How the tick waits: `sleep` (to the absolute deadline) or `spin`
    /// (sleep to 200 µs before it, then busy poll).
    #[arg(long, value_enum, default_value = "sleep")]
    wakeup: WakeupArg,
    #[command(flatten)]
    schedule: ScheduleArgs,
    /// Busy-poll `<prefix>/bench/ping` and measure iceoryx2's raw latency.
    #[arg(long)]
    ping: bool,
    /// Give up (exit 5) when no valid joint state has come from the arm
    /// driver this many seconds after the start.
    #[arg(long, default_value_t = 30.0)]
    init_timeout_s: f64,
    /// Give up (exit 6, the arm braked to rest) when the patrol has not
    /// finished this many seconds after its start (default: the patrol's
    /// own length plus 60 s).
    #[arg(long, value_name = "S")]
    max_s: Option<f64>,
    /// Fault injection for tests: panic on this thread (tick, worker,
    /// recorder, watch) --inject-panic-after-s into the patrol.
    #[arg(long, hide = true)]
    inject_panic: Option<String>,
    /// Seconds into the patrol for --inject-panic.
    #[arg(long, hide = true, default_value_t = 2.0)]
    inject_panic_after_s: f64,
    /// Set by `lhvp hil` for the executor it starts: the run's summary and
    /// recording then say `hil`.
    #[arg(long, hide = true)]
    as_hil: bool,
    /// `[supervision]` of the run file, with the file's name.
    #[arg(skip)]
    supervision: Option<(PathBuf, Supervision)>,
    #[command(flatten)]
    coverage: crate::sim_cmd::CoverageArgs,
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

/// When the executor plans each view (`lhvp run`, `hil` and `sim`).
#[derive(clap::Args, Clone, Debug)]
pub struct ScheduleArgs {
    /// When each view is planned: pipelined (while the arm travels to the
    /// view before; the arm has the whole step) or at-boundary (when the
    /// base reaches a pose; the arm has the step less the planning budget).
    #[arg(long, default_value = "pipelined", value_parser = lhvp_exec::Schedule::parse)]
    pub schedule: lhvp_exec::Schedule,
    /// Pipelined: a view captured with the measured arm farther than this
    /// from its committed configuration (largest joint difference) is
    /// replanned from the measured state, rad.
    #[arg(long, default_value_t = lhvp_exec::ExecConfig::default().replan_deviation_rad)]
    pub replan_deviation_rad: f64,
}

impl ScheduleArgs {
    /// Set `exec`'s schedule, or say which value is out of range.
    pub fn apply(&self, exec: &mut lhvp_exec::ExecConfig) -> Result<()> {
        let d = self.replan_deviation_rad;
        if !(d.is_finite() && (0.0..=std::f64::consts::PI).contains(&d)) {
            bail!(
                "--replan-deviation-rad {d} (run file: replan_deviation_rad): allowed 0 ..= π rad"
            );
        }
        exec.schedule = self.schedule;
        exec.replan_deviation_rad = d;
        Ok(())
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
        config: None,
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
    let Some(file) = &a.config else {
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

/// Leave with `code` once everything printed is out.
pub(crate) fn exit_with(code: i32) -> Result<()> {
    if code == 0 {
        return Ok(());
    }
    use std::io::Write;
    let _ = std::io::stdout().flush();
    let _ = std::io::stderr().flush();
    std::process::exit(code)
}

/// The mock base or arm as a process.
#[derive(Args)]
pub struct MockArgs {
    #[command(flatten)]
    common: Common,
    /// Publish rate, Hz (base default 50, arm default 100).
    #[arg(long)]
    rate_hz: Option<f64>,
    /// (mock-arm) Write the report (setpoints checked, violations) here.
    #[arg(long)]
    report: Option<PathBuf>,
    /// (mock-arm) Publish `<prefix>/bench/ping` at this rate, Hz.
    #[arg(long)]
    ping_hz: Option<f64>,
}

fn mock_cfg(a: &MockArgs, patrol: &Patrol, default_rate: f64) -> Result<MockConfig> {
    let rate_hz = a.rate_hz.unwrap_or(default_rate);
    if !(rate_hz > 0.0 && rate_hz <= 10_000.0) {
        bail!("--rate-hz {rate_hz}: allowed (0, 10000]");
    }
    Ok(MockConfig {
        prefix: a.common.prefix.clone(),
        start_ns: a.common.start_ns,
        rate_hz,
        max_s: a.common.patrol_s(patrol) + 120.0,
        report: a.report.clone(),
        tick_hz: a.common.tick_hz,
        ping_hz: a.ping_hz,
    })
}

pub fn mock_base(a: &MockArgs) -> Result<()> {
    let patrol = a.common.patrol()?;
    let stop = stop_flag()?;
    let cfg = mock_cfg(a, &patrol, 50.0)?;
    let n = run_mock_base(&patrol, MockBaseConfig::default(), &cfg, &stop)?;
    println!("mock-base: {n} odometry messages published");
    Ok(())
}

pub fn mock_arm(a: &MockArgs) -> Result<()> {
    let patrol = a.common.patrol()?;
    let stop = stop_flag()?;
    let cfg = mock_cfg(a, &patrol, 100.0)?;
    let r = run_mock_arm(&patrol, MockArmConfig::default(), &cfg, &stop)?;
    println!(
        "mock-arm: {} setpoints checked, {} beyond a limit ({} refused, not followed), {} rejected ({}), {} gaps in their sequence or changes of writer, {} joint states published",
        r.setpoints_checked,
        r.violations.len(),
        r.refused,
        r.rejected,
        r.rejected_why,
        r.gaps,
        r.joint_states
    );
    if !r.violations.is_empty() {
        bail!("{} setpoints broke a limit", r.violations.len());
    }
    Ok(())
}

/// Hardware in the loop: the executor, the mock base and the mock arm as
/// three processes on iceoryx2 and the real clock.
#[derive(Args)]
pub struct HilArgs {
    #[command(flatten)]
    common: Common,
    /// The planning method.
    #[arg(long, value_enum, default_value = "lhvp")]
    method: MethodArg,
    /// The run folder (default: runs/hil-SCENE-PATH-METHOD).
    #[arg(long)]
    out: Option<PathBuf>,
    /// (testing) Kill the mock arm with SIGKILL this many seconds into the
    /// patrol, to see the executor fault.
    #[arg(long)]
    kill_arm_after_s: Option<f64>,
    /// How the executor's tick waits.
    #[arg(long, value_enum, default_value = "sleep")]
    wakeup: WakeupArg,
    #[command(flatten)]
    schedule: ScheduleArgs,
    /// Measure iceoryx2's raw latency too: the mock arm publishes pings at
    /// this rate, the executor busy-polls them.
    #[arg(long)]
    ping_hz: Option<f64>,
    /// Ask for real-time scheduling (SCHED_FIFO 80) of the executor's tick
    /// and locked memory; what the OS grants is printed.
    #[arg(long)]
    rt: bool,
    /// (testing) Passed to the executor: panic on this thread of it
    /// (tick, worker, recorder, watch).
    #[arg(long, hide = true)]
    inject_panic: Option<String>,
    /// (testing) ... this many seconds into the patrol.
    #[arg(long, hide = true, default_value_t = 1.0)]
    inject_panic_after_s: f64,
    #[command(flatten)]
    coverage: crate::sim_cmd::CoverageArgs,
}

pub(crate) struct Procs {
    pub(crate) children: Vec<(&'static str, Child)>,
}

impl Procs {
    pub(crate) fn spawn(&mut self, name: &'static str, args: &[String]) -> Result<()> {
        use std::os::unix::process::CommandExt;
        let exe = std::env::current_exe().context("finding the lhvp binary")?;
        // A process group of their own: a Ctrl-C at the terminal reaches
        // `hil` alone, which stops the executor first and the mocks after
        // (the mocks dying with it would cut the executor's brake short).
        // Should `hil` die outright, each child gets SIGTERM.
        let child = Command::new(exe)
            .args(args)
            .process_group(0)
            .env(PARENT_ENV, std::process::id().to_string())
            .spawn()
            .with_context(|| format!("starting {name}"))?;
        self.children.push((name, child));
        Ok(())
    }

    pub(crate) fn child(&mut self, name: &str) -> Option<&mut Child> {
        self.children
            .iter_mut()
            .find(|(n, _)| *n == name)
            .map(|(_, c)| c)
    }

    /// Stop everyone still running: the executor first, so it brakes the
    /// arm to rest while the mock arm still follows and flushes its run
    /// folder; then the mocks. Each gets SIGTERM, then SIGKILL after a
    /// grace period.
    pub(crate) fn shutdown(&mut self) {
        for group in [&["executor"][..], &["mock-arm", "mock-base"][..]] {
            for (name, c) in &mut self.children {
                if group.contains(name) && matches!(c.try_wait(), Ok(None)) {
                    let pid = rustix::process::Pid::from_raw(c.id() as i32);
                    if let Some(pid) = pid {
                        let _ = rustix::process::kill_process(pid, rustix::process::Signal::TERM);
                    }
                }
            }
            let t0 = Instant::now();
            for (name, c) in &mut self.children {
                if !group.contains(name) {
                    continue;
                }
                while matches!(c.try_wait(), Ok(None)) && t0.elapsed() < Duration::from_secs(5) {
                    std::thread::sleep(Duration::from_millis(10));
                }
                let _ = c.kill();
                let _ = c.wait();
            }
        }
    }
}

impl Drop for Procs {
    fn drop(&mut self) {
        self.shutdown();
    }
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

fn hil_cmd_inner(a: &HilArgs) -> Result<()> {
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
    std::fs::create_dir_all(&dir)
        .map_err(|e| anyhow::anyhow!("creating {}: {e}", dir.display()))?;
    // Everyone loads the scene first; the patrol starts together.
    common.start_ns = Some(lhvp_runtime::monotonic_ns() + 2_000_000_000);
    let patrol_s = common.patrol_s(&patrol);
    println!(
        "hil `{}` on {}/{}: {:.1} m, about {:.0} s of patrol; prefix `{}`",
        method.name(),
        patrol.scene.scene.name,
        patrol.path.name,
        patrol.path.length_m(),
        patrol_s,
        common.prefix
    );
    let stop = stop_flag()?;
    let mut procs = Procs {
        children: Vec::new(),
    };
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
    procs.spawn("executor", &run_args)?;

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
                println!("hil: killed the mock arm with SIGKILL");
            }
            killed = true;
        }
        let Some(exec) = procs.child("executor") else {
            bail!("no executor process");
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
                bail!("{name} exited early ({st}); the other processes were stopped");
            }
        }
        if t0.elapsed().as_secs_f64() > patrol_s + 120.0 {
            procs.shutdown();
            bail!("the patrol did not finish in {:.0} s", patrol_s + 120.0);
        }
        std::thread::sleep(Duration::from_millis(20));
    };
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
    if status.code() != Some(expected) {
        bail!(
            "the executor failed ({status}; expected exit {expected}){}",
            reported
                .err()
                .map(|e| format!("; and {e:#}"))
                .unwrap_or_default()
        );
    }
    reported?;
    a.coverage.measure(&dir, &patrol)
}

fn report(dir: &Path, killed_at_ns: Option<u64>) -> Result<()> {
    let killed = killed_at_ns.is_some();
    if let Some(k) = killed_at_ns {
        let file = dir.join("latency.json");
        let text = std::fs::read_to_string(&file)
            .with_context(|| format!("reading {}", file.display()))?;
        let v: serde_json::Value =
            serde_json::from_str(&text).with_context(|| format!("reading {}", file.display()))?;
        let at = v["faulted_at_ns"].as_u64().unwrap_or(0);
        if at == 0 {
            bail!("the mock arm was killed but the executor never faulted");
        }
        let ms = at.saturating_sub(k) as f64 / 1e6;
        println!(
            "hil: the executor went Faulted {ms:.1} ms after the mock arm's SIGKILL; then {} brake setpoints to rest in {} ms, {} after rest",
            v["fault_brake_setpoints"], v["fault_to_rest_ms"], v["published_after_rest"]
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
            println!(
                "hil: mock arm checked {} setpoints independently: {} beyond a limit, {} gaps in their sequence",
                v["setpoints_checked"], n, v["gaps"]
            );
            // The arm's independent check goes into the run's summary.
            let checked = v["setpoints_checked"].as_u64().unwrap_or(0);
            lhvp_runtime::summary::update(dir, |s| {
                s.safety.setpoints_checked = checked;
                s.safety.limit_violations = n;
            })?;
            if n > 0 {
                bail!("{n} setpoints broke a limit on the mock arm");
            }
        }
        Err(_) if killed => println!("hil: the mock arm was killed, so it left no report"),
        Err(e) => bail!("{}: {e}", dir.join("arm_report.json").display()),
    }
    println!("run folder {}", dir.display());
    Ok(())
}

/// `lhvp bench latency`: the HIL setup at a tick rate for a while, and its
/// latency figures.
#[derive(Args)]
pub struct LatencyArgs {
    /// Tick rate, Hz.
    #[arg(long, default_value_t = 500.0)]
    rate: f64,
    /// Seconds of patrol (rounded up to whole steps).
    #[arg(long, default_value_t = 20.0)]
    seconds: f64,
    /// How the tick waits.
    #[arg(long, value_enum, default_value = "sleep")]
    wakeup: WakeupArg,
    /// The JSON file of figures (default: runs/bench-latency-RATE-WAKEUP.json).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Do not ask for real-time scheduling and locked memory.
    #[arg(long)]
    no_rt: bool,
}

pub fn bench_latency(a: &LatencyArgs) -> Result<()> {
    if !(100.0..=1000.0).contains(&a.rate) {
        bail!("--rate {}: allowed 100 ..= 1000", a.rate);
    }
    if !(a.seconds > 0.0 && a.seconds <= 3600.0) {
        bail!("--seconds {}: allowed (0, 3600]", a.seconds);
    }
    let t_step = lhvp_io::load_planner(None)?.params.t_step_s;
    let steps = (a.seconds / t_step).ceil().max(1.0) as usize;
    let dir = PathBuf::from(format!("runs/bench-latency-{}-{}", a.rate, a.wakeup.name()));
    let hil = HilArgs {
        common: Common {
            scene: "linear".into(),
            path: "loop".into(),
            laps: 1,
            steps: Some(steps),
            robot: None,
            planner: None,
            prefix: "lhvp".into(),
            start_ns: None,
            candidates: None,
            tick_hz: a.rate,
            stop_at_poses: 0.0,
        },
        method: MethodArg(Method::Lhvp),
        out: Some(dir.clone()),
        kill_arm_after_s: None,
        inject_panic: None,
        inject_panic_after_s: 1.0,
        wakeup: a.wakeup,
        schedule: ScheduleArgs {
            schedule: lhvp_exec::Schedule::Pipelined,
            replan_deviation_rad: lhvp_exec::ExecConfig::default().replan_deviation_rad,
        },
        ping_hz: Some(1000.0),
        rt: !a.no_rt,
        coverage: crate::sim_cmd::CoverageArgs {
            registration_m: 0.05,
            sample_density: 1000.0,
            pixel_stride: 2,
            no_coverage: true,
        },
    };
    hil_cmd_inner(&hil)?;
    let lat_file = dir.join("latency.json");
    let text = std::fs::read_to_string(&lat_file)
        .with_context(|| format!("reading {}", lat_file.display()))?;
    let v: serde_json::Value = serde_json::from_str(&text).context("latency.json")?;
    let period_us = 1e6 / a.rate;
    println!();
    println!(
        "latency at {} Hz (period {period_us:.0} us), wake-up: {}",
        a.rate, v["wakeup"]
    );
    let show = |name: &str, key: &str| {
        let p = &v[key];
        if p.is_null() {
            println!("{name:>28}: none");
        } else {
            println!(
                "{name:>28}: p50 {:.1} us  p99 {:.1} us  p99.9 {:.1} us  max {:.1} us  (n = {})",
                p["p50_us"].as_f64().unwrap_or(f64::NAN),
                p["p99_us"].as_f64().unwrap_or(f64::NAN),
                p["p999_us"].as_f64().unwrap_or(f64::NAN),
                p["max_us"].as_f64().unwrap_or(f64::NAN),
                p["count"]
            );
        }
    };
    show("tick jitter vs deadline", "tick_jitter");
    show("tick compute", "tick_compute");
    show("e2e joint state -> setpoint", "e2e_joint_state");
    show("e2e odometry -> setpoint", "e2e_odometry");
    show("iceoryx2 raw pub -> recv", "ipc_raw");
    println!(
        "{:>28}: {} (targets: jitter p99.9 < 200 us; e2e p99 < {:.0} us)",
        "deadline misses",
        v["deadline_misses"],
        period_us + 50.0
    );
    let out = a.out.clone().unwrap_or_else(|| {
        PathBuf::from(format!(
            "runs/bench-latency-{}-{}.json",
            a.rate,
            a.wakeup.name()
        ))
    });
    std::fs::write(&out, text).with_context(|| format!("writing {}", out.display()))?;
    println!("wrote {}", out.display());
    Ok(())
}
