//! The mock arm: tracks setpoints, reports joint state, checks every
//! setpoint against the limits.

use lhvp_kin::{JointLimits, JointVec};
use lhvp_motion::{Setpoint, SetpointChecker, Violation};

use crate::ports::{ArmDriver, JointState};
use crate::time::TimeNs;

/// How the mock arm follows setpoints.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Tracking {
    /// Exactly at the last setpoint.
    Ideal,
    /// First-order lag with this time constant, s.
    Lag(f64),
}

/// How the mock arm behaves.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MockArmConfig {
    /// Tracking model.
    pub tracking: Tracking,
    /// Joint-state rate, Hz.
    pub rate_hz: f64,
    /// Period the setpoints are checked at (the executor's tick), s.
    pub setpoint_dt_s: f64,
    /// Relative tolerance of the setpoint checker.
    pub tolerance: f64,
}

impl Default for MockArmConfig {
    fn default() -> Self {
        Self {
            tracking: Tracking::Ideal,
            rate_hz: 100.0,
            setpoint_dt_s: 0.002,
            tolerance: 0.01,
        }
    }
}

/// Faults to inject from a time on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ArmFault {
    /// Stop reporting joint state (a dead driver).
    Stall,
    /// Report NaN positions.
    NaN,
}

/// A simulated arm.
pub struct MockArm {
    cfg: MockArmConfig,
    q: JointVec,
    qd: JointVec,
    target: Setpoint,
    last_update: TimeNs,
    next_pub: TimeNs,
    seq: u64,
    latest: Option<JointState>,
    checker: SetpointChecker,
    violations: Vec<Violation>,
    received: u64,
    gaps: u64,
    refused: u64,
    /// The next setpoint resumes from the arm's measured state.
    resume: bool,
    /// The setpoint last followed: its index among those received, and
    /// when it came.
    followed: Option<(u64, TimeNs)>,
    /// Setpoints lost on the way since the last one followed.
    lost: u64,
    faults: Vec<(TimeNs, TimeNs, ArmFault)>,
}

impl MockArm {
    /// An arm at rest at `q0`.
    pub fn new(limits: &[JointLimits], q0: JointVec, cfg: MockArmConfig) -> Self {
        Self {
            checker: SetpointChecker::new(limits, cfg.setpoint_dt_s, cfg.tolerance),
            cfg,
            q: q0,
            qd: JointVec::zeros(q0.len()),
            target: Setpoint::at_rest(q0),
            last_update: TimeNs(0),
            next_pub: TimeNs(0),
            seq: 0,
            latest: None,
            violations: Vec::new(),
            received: 0,
            gaps: 0,
            refused: 0,
            resume: false,
            followed: None,
            lost: 0,
            faults: Vec::new(),
        }
    }

    /// Inject `fault` from time `at` on.
    pub fn inject(&mut self, at: TimeNs, fault: ArmFault) {
        self.faults.push((at, TimeNs(u64::MAX), fault));
    }

    /// Inject `fault` from time `at` until `until` (then the arm is well
    /// again).
    pub fn inject_for(&mut self, at: TimeNs, until: TimeNs, fault: ArmFault) {
        self.faults.push((at, until, fault));
    }

    /// Every limit violation found in the setpoints received so far.
    pub fn violations(&self) -> &[Violation] {
        &self.violations
    }

    /// Setpoints received.
    pub fn received(&self) -> u64 {
        self.received
    }

    /// `lost` setpoints were lost on the way (a gap in their sequence
    /// numbers; 0 when unknown, as for a new writer): the next setpoint
    /// must continue from the arm's measured state within the limits over
    /// the time since the last one followed (by count, with the lost ones,
    /// or by the clock, whichever is longer), or it is refused. Counted in
    /// [`MockArm::gaps`].
    pub fn gap(&mut self, lost: u64) {
        self.gaps += 1;
        self.lost += lost;
        self.resume = true;
    }

    /// Setpoints refused: beyond a limit, or not continuing from the arm's
    /// state (each also in [`MockArm::violations`]). A refused setpoint is
    /// not followed; the next is judged from the arm's measured state.
    pub fn refused(&self) -> u64 {
        self.refused
    }

    /// Gaps seen.
    pub fn gaps(&self) -> u64 {
        self.gaps
    }

    /// True joint positions now.
    pub fn q(&self) -> JointVec {
        self.q
    }

    fn advance(&mut self, now: TimeNs) {
        let dt = now.since(self.last_update) as f64 * 1e-9;
        if dt <= 0.0 {
            return;
        }
        self.last_update = now;
        match self.cfg.tracking {
            Tracking::Ideal => {
                self.q = self.target.q;
                self.qd = self.target.qd;
            }
            Tracking::Lag(tau) => {
                let a = 1.0 - (-dt / tau.max(1e-6)).exp();
                for i in 0..self.q.len() {
                    let prev = self.q[i];
                    self.q[i] += a * (self.target.q[i] - self.q[i]);
                    self.qd[i] = (self.q[i] - prev) / dt;
                }
            }
        }
    }
}

impl ArmDriver for MockArm {
    fn send(&mut self, now: TimeNs, setpoint: &Setpoint) {
        self.advance(now);
        let index = self.received;
        self.received += 1;
        if self.resume {
            self.resume = false;
            // From the arm as it is (its last commanded acceleration: the
            // mock measures none), over the time since the last setpoint
            // it followed.
            let measured = Setpoint {
                q: self.q,
                qd: self.qd,
                qdd: self.target.qdd,
            };
            let periods = self.followed.map_or(1.0, |(k, at)| {
                let by_count = (index - k + self.lost) as f64;
                let by_clock = now.since(at) as f64 * 1e-9 / self.cfg.setpoint_dt_s;
                by_count.max(by_clock)
            });
            self.checker.resume_after(&measured, periods);
        }
        if let Some(v) = self.checker.check(setpoint) {
            self.violations.push(v);
            self.refused += 1;
            self.resume = true;
            return;
        }
        self.followed = Some((index, now));
        self.lost = 0;
        self.target = *setpoint;
        if self.cfg.tracking == Tracking::Ideal {
            self.q = setpoint.q;
            self.qd = setpoint.qd;
        }
    }

    fn poll(&mut self, now: TimeNs) -> Option<JointState> {
        self.advance(now);
        let period = TimeNs::from_secs(1.0 / self.cfg.rate_hz).0.max(1);
        while self.next_pub <= now {
            let at = self.next_pub;
            self.next_pub = self.next_pub.plus_ns(period);
            let stalled = self
                .faults
                .iter()
                .any(|(t, u, f)| at >= *t && at < *u && *f == ArmFault::Stall);
            if stalled {
                continue;
            }
            let nan = self
                .faults
                .iter()
                .any(|(t, u, f)| at >= *t && at < *u && *f == ArmFault::NaN);
            let mut q = self.q;
            if nan {
                q[0] = f64::NAN;
            }
            self.seq += 1;
            self.latest = Some(JointState {
                seq: self.seq,
                stamp: at,
                q,
                qd: self.qd,
            });
        }
        self.latest
    }
}
