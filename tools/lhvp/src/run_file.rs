//! `config/run.toml` laid over `lhvp run`'s flags, by the library's rule
//! (`lhvp_runtime::run_file`): a flag given wins over the file, the file
//! over a flag's default; every key checked and named there.

use std::collections::BTreeSet;

use anyhow::Result;
use lhvp_runtime::run_file::{RunFile, layer};

use crate::choices::{MethodArg, WakeupArg};
use crate::run_cmd::RunArgs;

/// A tick this long after the one before stops the run (exit 7) unless
/// `[supervision] max_tick_gap_ms` says otherwise: 250 ms, half the time
/// after which the executor takes its arm driver for dead.
pub(crate) const DEFAULT_MAX_TICK_GAP_NS: u64 = 250_000_000;

/// The flags, with a run file's keys laid over the ones not given on the
/// command line (`given` holds the ids of those that were): a flag given
/// explicitly wins over the file, the file over a flag's default.
pub(crate) fn with_run_file(a: &RunArgs, given: &BTreeSet<String>) -> Result<RunArgs> {
    let mut r = RunArgs {
        run_file: None,
        supervision: None,
        ..a.clone()
    };
    let Some(file) = &a.run_file else {
        return Ok(r);
    };
    let f = RunFile::read(file)?;
    let g = |id: &str| given.contains(id);
    let c = &mut r.common;
    c.prefix = layer(c.prefix.clone(), g("prefix"), f.prefix);
    c.scene = layer(c.scene.clone(), g("scene"), f.scene);
    c.path = layer(c.path.clone(), g("path"), f.path);
    c.laps = layer(c.laps, g("laps"), f.laps);
    c.steps = layer(c.steps, g("steps"), f.steps.map(Some));
    c.robot = layer(c.robot.clone(), g("robot"), f.robot.map(Some));
    c.planner = layer(c.planner.clone(), g("planner"), f.planner.map(Some));
    c.tick_hz = layer(c.tick_hz, g("tick_hz"), f.tick_hz);
    c.stop_at_poses = layer(c.stop_at_poses, g("stop_at_poses"), f.stop_at_poses_s);
    r.method = layer(r.method, g("method"), f.method.map(MethodArg));
    r.wakeup = layer(r.wakeup, g("wakeup"), f.wakeup.map(WakeupArg));
    let s = &mut r.schedule;
    s.schedule = layer(s.schedule, g("schedule"), f.schedule);
    s.replan_deviation_rad = layer(
        s.replan_deviation_rad,
        g("replan_deviation_rad"),
        f.replan_deviation_rad,
    );
    r.out = layer(r.out.clone(), g("out"), f.out);
    r.fifo_priority = layer(
        r.fifo_priority,
        g("fifo_priority"),
        f.fifo_priority.map(Some),
    );
    r.lock_memory = layer(r.lock_memory, g("lock_memory"), f.lock_memory);
    r.cpu = layer(r.cpu, g("cpu"), f.cpu.map(Some));
    r.supervision = Some((file.clone(), f.supervision));
    Ok(r)
}
