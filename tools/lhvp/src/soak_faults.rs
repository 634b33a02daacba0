//! The real-clock soak's fault loop: each fault done to the processes and
//! undone on time, the executor's memory sampled, until the executor exits.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

use anyhow::{Context, Result};
use lhvp_runtime::monotonic_ns;
use lhvp_runtime::soak::{Injection, ProcessFault, rss_kib_of};
use lhvp_runtime::supervise::{EXECUTOR, Procs};
use rustix::process::Signal;

use crate::patrol_args::exit_with;
use crate::soak_real::SoakPlan;

/// What the fault loop saw: the executor's exit, the memory samples, the
/// injections done.
pub(crate) struct Ran {
    pub(crate) status: Option<std::process::ExitStatus>,
    pub(crate) rss: Vec<(f64, u64)>,
    pub(crate) done: usize,
}

/// The patrol with its faults: every injection done and undone on time,
/// the executor's memory sampled once a second (until the driver's death),
/// until the executor exits (or a minute after the patrol's end). A mock
/// that exits early, or a signal to the soak, ends it.
pub(crate) fn run_faults(
    plan: &SoakPlan,
    procs: &mut Procs,
    stop: &AtomicUsize,
    base_args: &[String],
) -> Result<Ran> {
    let exec_pid = procs
        .child(EXECUTOR)
        .map(|c| c.id().to_string())
        .context("no executor process")?;
    let t = || (monotonic_ns() as f64 - plan.start_ns as f64) * 1e-9;
    let mut rss: Vec<(f64, u64)> = Vec::new();
    let mut next_rss = 5.0;
    let mut i = 0;
    // An injection under way: what to undo, and when.
    let mut undo: Option<(f64, ProcessFault)> = None;
    let mut dead_from = f64::INFINITY;
    loop {
        let sig = stop.load(Ordering::Acquire);
        if sig != 0 {
            procs.signal("mock-arm", Signal::CONT);
            procs.signal("mock-base", Signal::CONT);
            procs.shutdown();
            eprintln!("soak: interrupted by signal {sig}; the executor was stopped first");
            exit_with(128 + sig as i32)?;
            return Err(crate::output::with_code(
                128 + sig as i32,
                format!("interrupted by signal {sig}"),
            ));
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
                    procs.signal("mock-arm", Signal::CONT)
                }
                ProcessFault::BaseStall { .. } => procs.signal("mock-base", Signal::CONT),
                ProcessFault::BaseRestart { .. } => procs.spawn("mock-base", base_args)?,
            }
            undo = None;
        }
        if undo.is_none()
            && let Some(inj) = plan.injections.get(i)
            && now >= inj.at_s
        {
            let Injection { at_s, fault } = *inj;
            inject(procs, fault);
            if matches!(fault, ProcessFault::ArmDies { .. }) {
                dead_from = at_s;
            }
            println!(
                "{:>6.1} s  {}",
                now,
                serde_json::to_string(&fault).unwrap_or_default()
            );
            undo = Some((at_s + fault.duration_s(), fault));
            i += 1;
        }
        if let Some(c) = procs.child(EXECUTOR)
            && let Ok(Some(st)) = c.try_wait()
        {
            return Ok(Ran {
                status: Some(st),
                rss,
                done: i,
            });
        }
        let restarting = matches!(undo, Some((_, ProcessFault::BaseRestart { .. })));
        for name in ["mock-arm", "mock-base"] {
            if name == "mock-base" && restarting {
                continue;
            }
            if let Some(c) = procs.child(name)
                && let Ok(Some(st)) = c.try_wait()
            {
                procs.signal("mock-arm", Signal::CONT);
                procs.shutdown();
                crate::output::failed!("{name} exited early ({st}) {now:.1} s into the soak");
            }
        }
        if now > plan.span_s + 60.0 {
            return Ok(Ran {
                status: None,
                rss,
                done: i,
            });
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Do `fault` to the processes: stop one (SIGSTOP), or kill the base
/// (restarted when the fault is undone).
fn inject(procs: &mut Procs, fault: ProcessFault) {
    match fault {
        ProcessFault::ArmStall { .. } | ProcessFault::ArmDies { .. } => {
            procs.signal("mock-arm", Signal::STOP)
        }
        ProcessFault::BaseStall { .. } => procs.signal("mock-base", Signal::STOP),
        ProcessFault::BaseRestart { .. } => {
            if let Some(mut c) = procs.take("mock-base") {
                let _ = c.kill();
                let _ = c.wait();
            }
        }
    }
}
