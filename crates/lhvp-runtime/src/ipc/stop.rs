//! Why streaming ends ([`StopCause`], each with its exit status), and the
//! brake after a panic on the tick.

use lhvp_exec::tick::{FaultReason, Mode};
use lhvp_hw::TimeNs;
use lhvp_msgs::JointSetpointMsg;
use lhvp_record::record::SetpointRow;

use crate::bus::{Pub, publish};
use crate::clock::sleep_until_ns;
use crate::monotonic_ns;
use crate::validate::to_array;

/// Why the executor stopped streaming. Whatever it is, the arm was braked
/// to rest first. Each has its own exit status.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopCause {
    /// The patrol is done (exit 0).
    Finished,
    /// A signal asked for the stop: SIGINT, SIGTERM, SIGHUP or SIGQUIT
    /// (exit 128 + its number, as a shell reports a signal).
    Signal(i32),
    /// A fault latched (exit 3).
    Faulted(FaultReason),
    /// A thread of the executor died (a panic, or the recorder's I/O
    /// error) (exit 4).
    ThreadDied(&'static str),
    /// The tick itself panicked; the arm was braked from the last setpoint
    /// sent (exit 4).
    TickPanicked,
    /// No valid joint state from the arm driver within the init timeout
    /// (exit 5).
    NoDriver,
    /// The patrol did not finish within the time limit (exit 6).
    TimeLimit,
    /// A tick woke this many ms after the one before, beyond
    /// [`RunConfig::max_tick_gap_ns`] (the process stopped or starved): the
    /// arm driver may have stopped the arm on its own by then, so the
    /// motion is not taken up again; the arm is braked from the last
    /// setpoint sent (exit 7).
    Stalled(u64),
}

impl StopCause {
    /// The process exit status that says what happened.
    pub fn exit_code(&self) -> i32 {
        match self {
            Self::Finished => 0,
            Self::Signal(s) => 128 + s,
            Self::Faulted(_) => 3,
            Self::ThreadDied(_) | Self::TickPanicked => 4,
            Self::NoDriver => 5,
            Self::TimeLimit => 6,
            Self::Stalled(_) => 7,
        }
    }

    /// True for a thread that died.
    pub fn is_panic(&self) -> bool {
        matches!(self, Self::ThreadDied(_) | Self::TickPanicked)
    }

    /// In words.
    pub fn describe(&self) -> String {
        match self {
            Self::Finished => "the patrol finished".into(),
            Self::Signal(s) => format!("stopped by {}", signal_name(*s)),
            Self::Faulted(f) => format!("Faulted ({f:?})"),
            Self::ThreadDied(t) => format!("the {t} thread died"),
            Self::TickPanicked => "the tick panicked".into(),
            Self::NoDriver => "no joint state from the arm driver".into(),
            Self::TimeLimit => "the patrol did not finish within the time limit".into(),
            Self::Stalled(ms) => format!(
                "the tick stalled: it woke {ms} ms after the one before (the process was stopped or starved)"
            ),
        }
    }
}

fn signal_name(s: i32) -> String {
    match s {
        1 => "SIGHUP".into(),
        2 => "SIGINT".into(),
        3 => "SIGQUIT".into(),
        15 => "SIGTERM".into(),
        _ => format!("signal {s}"),
    }
}

/// After a panic on the tick: brake from the last setpoint sent with the
/// jerk-limited brake, on the tick's period, until at rest; each setpoint
/// also into `rows` (for `setpoints.csv`; time from `t0`, as the tick's).
/// Returns the setpoints sent.
pub(super) fn brake_out(
    limits: &[lhvp_kin::JointLimits],
    last: JointSetpointMsg,
    p: &Pub<JointSetpointMsg>,
    (period, t0): (u64, u64),
    dof: usize,
    rows: &mut rtrb::Producer<SetpointRow>,
) -> u64 {
    let take = |a: &[f64; lhvp_msgs::MAX_JOINTS]| {
        lhvp_kin::JointVec::from_slice(&a[..dof]).unwrap_or(lhvp_kin::JointVec::zeros(dof))
    };
    let mut sp = lhvp_motion::Setpoint {
        q: take(&last.q),
        qd: take(&last.qd),
        qdd: take(&last.qdd),
    };
    let dt = period as f64 * 1e-9;
    let mut deadline = monotonic_ns();
    let mut msg = last;
    let mut sent = 0;
    // The brake reaches rest in seconds; the cap only guards a bug.
    for _ in 0..(60.0 / dt) as u64 {
        let rest = lhvp_motion::Brake::step(limits, &mut sp, dt);
        deadline += period;
        sleep_until_ns(deadline);
        msg.seq += 1;
        msg.stamp_ns = monotonic_ns();
        msg.q = to_array(&sp.q);
        msg.qd = to_array(&sp.qd);
        msg.qdd = to_array(&sp.qdd);
        let _ = publish(p, msg);
        sent += 1;
        // A row that does not fit is missing from the file, which then
        // says so (the count of rows falls short of the count sent).
        let _ = rows.push(SetpointRow {
            t_s: TimeNs(msg.stamp_ns.saturating_sub(t0)).secs(),
            sp,
        });
        if rest {
            break;
        }
    }
    sent
}

/// What decides whether streaming must end at a tick.
#[derive(Clone, Copy, Debug)]
pub(super) struct StopCheck {
    /// A signal's number (0: none).
    pub signal: usize,
    /// The planner worker's thread has ended.
    pub worker_ended: bool,
    /// The recorder's thread has ended.
    pub recorder_ended: bool,
    /// The liveness watch's thread has ended.
    pub watch_ended: bool,
    /// The watch ended because it saw the arm driver dead (the tick faults
    /// on that itself).
    pub arm_dead: bool,
    /// This tick.
    pub tick: u64,
    /// The time limit, ticks.
    pub max_ticks: u64,
    /// The init timeout, ticks.
    pub init_ticks: u64,
    /// The executor's mode.
    pub mode: Mode,
    /// The patrol is done.
    pub finished: bool,
}

/// Why streaming must end, if it must: the first that holds of a signal,
/// a thread that died, no driver, the time limit and the patrol done. The
/// tick then brakes to rest before the loop ends.
pub(super) fn stop_cause(c: &StopCheck) -> Option<StopCause> {
    if c.signal != 0 {
        Some(StopCause::Signal(c.signal as i32))
    } else if c.worker_ended {
        Some(StopCause::ThreadDied("planner worker"))
    } else if c.recorder_ended {
        Some(StopCause::ThreadDied("recorder"))
    } else if c.watch_ended && !c.arm_dead {
        Some(StopCause::ThreadDied("liveness watch"))
    } else if c.tick >= c.max_ticks {
        Some(StopCause::TimeLimit)
    } else if c.tick >= c.init_ticks && c.mode == Mode::Init {
        Some(StopCause::NoDriver)
    } else if c.finished {
        Some(StopCause::Finished)
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn running() -> StopCheck {
        StopCheck {
            signal: 0,
            worker_ended: false,
            recorder_ended: false,
            watch_ended: false,
            arm_dead: false,
            tick: 100,
            max_ticks: 1000,
            init_ticks: 200,
            mode: Mode::Running,
            finished: false,
        }
    }

    #[test]
    fn a_running_patrol_has_no_stop_cause() {
        assert_eq!(stop_cause(&running()), None);
        // Still in Init, but before the init timeout.
        let init = StopCheck {
            mode: Mode::Init,
            ..running()
        };
        assert_eq!(stop_cause(&init), None);
    }

    #[test]
    fn each_stop_cause_holds_alone() {
        let r = running();
        let cases = [
            (StopCheck { signal: 15, ..r }, StopCause::Signal(15)),
            (
                StopCheck {
                    worker_ended: true,
                    ..r
                },
                StopCause::ThreadDied("planner worker"),
            ),
            (
                StopCheck {
                    recorder_ended: true,
                    ..r
                },
                StopCause::ThreadDied("recorder"),
            ),
            (
                StopCheck {
                    watch_ended: true,
                    ..r
                },
                StopCause::ThreadDied("liveness watch"),
            ),
            (StopCheck { tick: 1000, ..r }, StopCause::TimeLimit),
            (
                StopCheck {
                    tick: 200,
                    mode: Mode::Init,
                    ..r
                },
                StopCause::NoDriver,
            ),
            (
                StopCheck {
                    finished: true,
                    ..r
                },
                StopCause::Finished,
            ),
        ];
        for (check, cause) in cases {
            assert_eq!(stop_cause(&check), Some(cause), "{check:?}");
        }
    }

    #[test]
    fn the_first_stop_cause_wins() {
        let all = StopCheck {
            signal: 2,
            worker_ended: true,
            recorder_ended: true,
            watch_ended: true,
            arm_dead: false,
            tick: 5000,
            max_ticks: 1000,
            init_ticks: 200,
            mode: Mode::Init,
            finished: true,
        };
        let mut c = all;
        let order = [
            StopCause::Signal(2),
            StopCause::ThreadDied("planner worker"),
            StopCause::ThreadDied("recorder"),
            StopCause::ThreadDied("liveness watch"),
            StopCause::TimeLimit,
            StopCause::NoDriver,
            StopCause::Finished,
        ];
        for want in order {
            assert_eq!(stop_cause(&c), Some(want), "{c:?}");
            // Take away the cause that won: the next one wins.
            match want {
                StopCause::Signal(_) => c.signal = 0,
                StopCause::ThreadDied("planner worker") => c.worker_ended = false,
                StopCause::ThreadDied("recorder") => c.recorder_ended = false,
                StopCause::ThreadDied(_) => c.watch_ended = false,
                StopCause::TimeLimit => c.tick = 300,
                StopCause::NoDriver => c.mode = Mode::Running,
                _ => c.finished = false,
            }
        }
        assert_eq!(stop_cause(&c), None);
    }

    #[test]
    fn the_watch_ending_on_the_drivers_death_is_no_thread_death() {
        // The watch returns once it saw the driver dead; the tick faults on
        // that (DriverDead), so it is not the watch thread dying.
        let c = StopCheck {
            watch_ended: true,
            arm_dead: true,
            ..running()
        };
        assert_eq!(stop_cause(&c), None);
    }
}
