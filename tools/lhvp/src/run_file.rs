//! `config/run.toml` laid over `lhvp run`'s flags: a flag given wins over
//! the file, the file over a flag's default; every key checked and named.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use crate::choices;
use anyhow::{Context, Result, bail};

use crate::run_cmd::RunArgs;

/// A tick this long after the one before stops the run (exit 7) unless
/// `[supervision] max_tick_gap_ms` says otherwise: 250 ms, half the time
/// after which the executor takes its arm driver for dead.
pub(crate) const DEFAULT_MAX_TICK_GAP_NS: u64 = 250_000_000;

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
    pub(crate) fn apply(&self, file: &Path, c: &mut lhvp_exec::ExecConfig) -> Result<()> {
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
    pub(crate) fn max_tick_gap_ns(&self, file: &Path) -> Result<Option<u64>> {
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
pub(crate) fn with_run_file(a: &RunArgs, given: &BTreeSet<String>) -> Result<RunArgs> {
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
