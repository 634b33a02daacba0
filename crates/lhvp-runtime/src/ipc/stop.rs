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

    fn limits(dof: usize) -> Vec<lhvp_kin::JointLimits> {
        let d = lhvp_kin::JointDynamics {
            max_velocity: 2.0,
            max_acceleration: 8.0,
            max_jerk: 40.0,
        };
        vec![
            lhvp_kin::JointLimits {
                lower: -3.0,
                upper: 3.0,
                dynamics: d,
            };
            dof
        ]
    }

    #[test]
    fn the_brake_after_a_tick_panic_streams_a_checked_stop_to_rest() {
        // From a moving setpoint: every setpoint it publishes is received,
        // in sequence, on the tick's period, within the limits step to
        // step (the independent checker), and the last is at rest; each is
        // also a row for setpoints.csv, timed from the patrol's start.
        let ns = crate::bus::Namespace::named(&format!("brake-{}", std::process::id()))
            .unwrap_or_else(|e| panic!("{e}"));
        let bus = crate::Bus::join_in(&ns, "brake", "t").unwrap_or_else(|e| panic!("{e}"));
        let name = bus.services().joint_setpoint();
        let p = bus
            .publisher::<JointSetpointMsg>(&name)
            .unwrap_or_else(|e| panic!("{e}"));
        let sub = bus
            .subscriber::<JointSetpointMsg>(&name)
            .unwrap_or_else(|e| panic!("{e}"));
        let dof = 3;
        let lim = limits(dof);
        let mut last = JointSetpointMsg {
            seq: 41,
            n_joints: dof as u32,
            ..JointSetpointMsg::default()
        };
        last.qd[..dof].copy_from_slice(&[1.0, -0.5, 0.25]);
        last.q[..dof].copy_from_slice(&[0.1, 0.2, 0.3]);
        let period = 2_000_000; // 500 Hz
        let t0 = monotonic_ns().saturating_sub(1_000_000_000);
        let (mut rows, mut read) = rtrb::RingBuffer::new(4096);
        let sent = brake_out(&lim, last, &p, (period, t0), dof, &mut rows);
        assert!(sent > 10 && sent < 2000, "{sent}");
        let mut got = Vec::new();
        while let Ok(Some(m)) = sub.receive() {
            got.push(*m);
        }
        // The service buffers 64: the last of them were received.
        let n = got.len();
        assert!(n > 0 && n <= sent as usize, "{n} of {sent}");
        assert_eq!(
            got[n - 1].seq,
            last.seq + sent,
            "the sequence goes on from the last"
        );
        for w in got.windows(2) {
            assert_eq!(w[1].seq, w[0].seq + 1);
        }
        let at_rest = |m: &JointSetpointMsg| m.qd[..dof].iter().all(|v| *v == 0.0);
        assert!(at_rest(&got[n - 1]), "{:?}", got[n - 1]);
        let mut rowv = Vec::new();
        while let Ok(r) = read.pop() {
            rowv.push(r);
        }
        assert_eq!(rowv.len() as u64, sent);
        let mut check = lhvp_motion::SetpointChecker::new(&lim, period as f64 * 1e-9, 1e-6);
        let mut prev = None;
        for r in &rowv {
            assert!(r.t_s >= 1.0, "timed from t0: {}", r.t_s);
            if let Some(p) = prev {
                let dt = r.t_s - p;
                assert!(dt > 0.0, "rows in time order");
            }
            prev = Some(r.t_s);
            assert!(check.check(&r.sp).is_none(), "{:?}", r.sp);
        }
        assert!(
            rowv.last()
                .is_some_and(|r| r.sp.qd.as_slice().iter().all(|v| *v == 0.0))
        );
        // Paced on the tick's period, not sent in a burst: an absolute
        // deadline per setpoint (a sleep may end late, never early).
        let span = rowv[rowv.len() - 1].t_s - rowv[0].t_s;
        assert!(
            span >= (sent - 1) as f64 * period as f64 * 1e-9 * 0.999,
            "{sent} setpoints in {span} s"
        );
        // The first row is one braking step from the last setpoint sent.
        let first = &rowv[0].sp;
        assert!(first.qd[0] < 1.0 && first.qd[0] > 0.9, "{:?}", first.qd);
    }

    #[test]
    fn each_stop_cause_has_its_documented_exit_status() {
        // README, "On the robot": 0 done, 128 + the signal, 3 faulted, 4 a
        // thread died, 5 no driver, 6 the time limit, 7 stalled.
        for (cause, code, panic) in [
            (StopCause::Finished, 0, false),
            (StopCause::Signal(2), 130, false),
            (StopCause::Signal(15), 143, false),
            (StopCause::Faulted(FaultReason::DriverDead), 3, false),
            (StopCause::ThreadDied("recorder"), 4, true),
            (StopCause::TickPanicked, 4, true),
            (StopCause::NoDriver, 5, false),
            (StopCause::TimeLimit, 6, false),
            (StopCause::Stalled(900), 7, false),
        ] {
            assert_eq!(cause.exit_code(), code, "{cause:?}");
            assert_eq!(cause.is_panic(), panic, "{cause:?}");
        }
        assert_eq!(StopCause::Signal(15).describe(), "stopped by SIGTERM");
        assert_eq!(StopCause::Signal(1).describe(), "stopped by SIGHUP");
        assert_eq!(StopCause::Signal(3).describe(), "stopped by SIGQUIT");
        assert_eq!(StopCause::Signal(2).describe(), "stopped by SIGINT");
        assert_eq!(StopCause::Signal(10).describe(), "stopped by signal 10");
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
