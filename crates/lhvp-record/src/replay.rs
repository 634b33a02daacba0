//! Replay: re-execute the tick on a recording's inputs and check that every
//! output is bit-identical to the recorded one.

use crate::record::{RecordError, Recording};
use crate::wire::to_bytes;
use lhvp_exec::executor::{Executor, PlanResult};

/// The first tick whose output differs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Mismatch {
    /// Tick index.
    pub tick: u64,
    /// First differing byte of its encoded output.
    pub byte: usize,
}

/// What a replay found.
#[derive(Clone, Debug, PartialEq)]
pub struct ReplayReport {
    /// Ticks re-executed.
    pub ticks: u64,
    /// Plans handed to the tick.
    pub plans: u64,
    /// Ticks whose output differed.
    pub mismatches: u64,
    /// The first of them.
    pub first_mismatch: Option<Mismatch>,
    /// Set when the recording ends early (the ticks before were replayed).
    pub truncated: Option<String>,
}

impl ReplayReport {
    /// True when every output matched.
    pub fn identical(&self) -> bool {
        self.mismatches == 0
    }
}

/// Replay a recording.
pub fn replay(rec: &Recording) -> Result<ReplayReport, RecordError> {
    let i = &rec.init;
    let mut exec = Executor::new(
        i.cfg,
        &i.limits,
        i.max_trajectory_s,
        i.path.clone(),
        i.pose_s.clone(),
        i.budget_ticks,
    );
    let mut buf = PlanResult::with_capacity(1.0 / i.cfg.tick_hz, i.max_trajectory_s);
    let mut report = ReplayReport {
        ticks: 0,
        plans: 0,
        mismatches: 0,
        first_mismatch: None,
        truncated: rec.truncated.clone(),
    };
    for (t, recorded) in &rec.ticks {
        let delivery = match t.delivered {
            None => None,
            Some(id) => {
                let p = rec.plans.get(&id).ok_or_else(|| {
                    RecordError::Missing(format!(
                        "tick {} was handed the plan for request {id}, which is not in the recording",
                        t.output.core.tick
                    ))
                })?;
                buf.request = p.request;
                buf.at_tick = p.at_tick;
                buf.status = p.status;
                buf.step = p.step;
                buf.target = p.target;
                buf.traj
                    .fill_from(&p.samples, p.duration_s, p.pass_index as usize)
                    .map_err(|e| RecordError::Missing(format!("plan {id}: {e}")))?;
                report.plans += 1;
                Some(&mut buf)
            }
        };
        let out = exec.tick(&t.input, delivery);
        let mine = to_bytes(&out);
        if mine != *recorded {
            report.mismatches += 1;
            if report.first_mismatch.is_none() {
                let byte = mine
                    .iter()
                    .zip(recorded.iter())
                    .position(|(a, b)| a != b)
                    .unwrap_or(mine.len().min(recorded.len()));
                report.first_mismatch = Some(Mismatch {
                    tick: t.output.core.tick,
                    byte,
                });
            }
        }
        report.ticks += 1;
    }
    Ok(report)
}
