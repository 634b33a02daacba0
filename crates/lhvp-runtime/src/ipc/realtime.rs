//! The tick thread's real-time requests, and what the OS granted.

use crate::patrol::RunError;

/// Real-time requests; what the OS grants is reported, not assumed.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RealTime {
    /// SCHED_FIFO priority of the tick thread.
    pub fifo_priority: Option<i32>,
    /// Lock all memory (no page faults on the tick).
    pub lock_memory: bool,
    /// Pin the tick thread to this CPU.
    pub cpu: Option<usize>,
}

impl RealTime {
    /// Check the requests before any thread starts: a CPU the process may
    /// run on, a SCHED_FIFO priority in 1 ..= 99. What the OS then grants
    /// is reported, not assumed; what is asked for must make sense.
    pub fn validate(&self) -> Result<(), RunError> {
        if let Some(cpu) = self.cpu {
            let allowed = rustix::thread::sched_getaffinity(None)
                .map(|set| {
                    (0..rustix::thread::CpuSet::MAX_CPU)
                        .filter(|&c| set.is_set(c))
                        .collect::<Vec<_>>()
                })
                .unwrap_or_default();
            if !allowed.contains(&cpu) {
                let list: Vec<String> = allowed.iter().map(|c| c.to_string()).collect();
                return Err(RunError::Invalid(format!(
                    "realtime cpu {cpu}: allowed: a CPU this process may run on ({})",
                    list.join(", ")
                )));
            }
        }
        if let Some(p) = self.fifo_priority
            && !(1..=99).contains(&p)
        {
            return Err(RunError::Invalid(format!(
                "realtime fifo_priority {p}: allowed 1 ..= 99"
            )));
        }
        Ok(())
    }
}

/// How much a line the runtime reports matters.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Severity {
    /// What it did.
    Info,
    /// Something asked for that it could not do, and went on without.
    Warning,
}

/// Apply to the calling thread (memory locking to the process) what can be
/// granted; what was asked and what was granted, one line each, a warning
/// where it was not.
pub fn apply_realtime(rt: &RealTime) -> Vec<(Severity, String)> {
    apply_realtime_lines(rt)
        .into_iter()
        .map(|(granted, l)| {
            let sev = if granted {
                Severity::Info
            } else {
                Severity::Warning
            };
            (sev, l)
        })
        .collect()
}

fn apply_realtime_lines(rt: &RealTime) -> Vec<(bool, String)> {
    let mut out = Vec::new();
    if rt.lock_memory {
        let r = rustix::mm::mlockall(
            rustix::mm::MlockAllFlags::CURRENT | rustix::mm::MlockAllFlags::FUTURE,
        );
        out.push(match r {
            Ok(()) => (true, "memory locking: granted".into()),
            Err(e) => (
                false,
                format!("memory locking: NOT granted ({e}); going on without it"),
            ),
        });
    } else {
        out.push((true, "memory locking: not requested".into()));
    }
    if let Some(cpu) = rt.cpu {
        let mut set = rustix::thread::CpuSet::new();
        set.set(cpu);
        out.push(match rustix::thread::sched_setaffinity(None, &set) {
            Ok(()) => (true, format!("CPU pinning to {cpu}: granted")),
            Err(e) => (
                false,
                format!("CPU pinning to {cpu}: NOT granted ({e}); going on without it"),
            ),
        });
    } else {
        out.push((true, "CPU pinning: not requested".into()));
    }
    match rt.fifo_priority {
        Some(p) => {
            use thread_priority::{
                RealtimeThreadSchedulePolicy, ThreadPriority, ThreadPriorityValue,
                ThreadSchedulePolicy, set_thread_priority_and_policy, thread_native_id,
            };
            let r = ThreadPriorityValue::try_from(p.clamp(1, 99) as u8) // validated: 1 ..= 99
                .map_err(|e| format!("{e:?}"))
                .and_then(|v| {
                    set_thread_priority_and_policy(
                        thread_native_id(),
                        ThreadPriority::Crossplatform(v),
                        ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo),
                    )
                    .map_err(|e| format!("{e:?}"))
                });
            out.push(match r {
                Ok(()) => (
                    true,
                    format!("SCHED_FIFO priority {p} for the tick thread: granted"),
                ),
                Err(e) => (
                    false,
                    format!(
                        "SCHED_FIFO priority {p}: NOT granted ({e}); going on with the default scheduler"
                    ),
                ),
            });
        }
        None => out.push((true, "real-time scheduling: not requested".into())),
    }
    // The tick's timer: no slack (the default lets a sleep end 50 µs late).
    out.push(
        match rustix::thread::set_current_timer_slack(std::num::NonZeroU64::new(1)) {
            Ok(()) => (true, "timer slack 1 ns: granted".into()),
            Err(e) => (false, format!("timer slack: NOT granted ({e})")),
        },
    );
    out
}
