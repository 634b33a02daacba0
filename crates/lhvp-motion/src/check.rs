//! An independent checker of setpoint streams against joint limits.

use lhvp_kin::JointLimits;

use crate::generator::Setpoint;

/// Which limit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Limit {
    /// Position.
    Position,
    /// Velocity.
    Velocity,
    /// Acceleration.
    Acceleration,
    /// Jerk.
    Jerk,
    /// A value that is not finite, or the wrong number of joints.
    Malformed,
}

/// One limit broken by one setpoint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Violation {
    /// Index of the setpoint in the stream.
    pub index: u64,
    /// Joint.
    pub joint: usize,
    /// Which limit.
    pub limit: Limit,
    /// The value found.
    pub value: f64,
    /// The limit it broke.
    pub bound: f64,
}

/// Checks every setpoint of a stream sampled every `dt_s`: the reported
/// position, velocity and acceleration against the limits, and the jerk as
/// the change of reported acceleration per period. Finite differences of
/// positions and velocities are checked too, so a stream whose reported
/// derivatives lie about its motion is caught. A relative tolerance allows
/// for sampling (a sampled jerk-limited motion meets its limits only in the
/// limit of small periods).
#[derive(Clone, Debug)]
pub struct SetpointChecker {
    limits: Vec<JointLimits>,
    dt_s: f64,
    tolerance: f64,
    prev: Option<Setpoint>,
    /// The period to the next setpoint when it is not `dt_s` (a resume
    /// after setpoints were lost or refused).
    next_dt_s: Option<f64>,
    index: u64,
}

impl SetpointChecker {
    /// A checker for these limits and period; `tolerance` is relative (0.01
    /// allows 1 % over each limit).
    pub fn new(limits: &[JointLimits], dt_s: f64, tolerance: f64) -> Self {
        Self {
            limits: limits.to_vec(),
            dt_s,
            tolerance,
            prev: None,
            next_dt_s: None,
            index: 0,
        }
    }

    /// Forget the previous setpoint (the next one starts a new stream).
    pub fn reset(&mut self) {
        self.prev = None;
        self.next_dt_s = None;
    }

    /// Judge the next setpoint as coming `periods` periods after `sp` (the
    /// arm's state when setpoints were lost on the way, or refused): its
    /// changes of position, velocity and acceleration are bounded by the
    /// limits over that time. At least one period.
    pub fn resume_after(&mut self, sp: &Setpoint, periods: f64) {
        self.prev = Some(*sp);
        self.next_dt_s = Some(self.dt_s * periods.max(1.0));
    }

    /// Continue the stream from `sp`, the last setpoint actually sent (after
    /// one was checked, refused and not sent).
    pub fn resume_from(&mut self, sp: &Setpoint) {
        self.prev = Some(*sp);
    }

    /// Check the next setpoint; the first violation found, if any.
    pub fn check(&mut self, sp: &Setpoint) -> Option<Violation> {
        let index = self.index;
        self.index += 1;
        let dt = self.next_dt_s.take().unwrap_or(self.dt_s);
        let n = self.limits.len();
        let v = |joint, limit, value: f64, bound: f64| {
            Some(Violation {
                index,
                joint,
                limit,
                value,
                bound,
            })
        };
        if sp.q.len() != n || sp.qd.len() != n || sp.qdd.len() != n || !sp.is_finite() {
            self.prev = None;
            return v(0, Limit::Malformed, f64::NAN, 0.0);
        }
        let k = 1.0 + self.tolerance;
        let mut found = None;
        for (i, l) in self.limits.iter().enumerate() {
            let d = &l.dynamics;
            let checks = [
                (
                    Limit::Position,
                    if sp.q[i] < l.lower {
                        l.lower - sp.q[i]
                    } else {
                        (sp.q[i] - l.upper).max(0.0)
                    },
                    1e-9,
                ),
                (Limit::Velocity, sp.qd[i].abs(), d.max_velocity * k + 1e-9),
                (
                    Limit::Acceleration,
                    sp.qdd[i].abs(),
                    d.max_acceleration * k + 1e-9,
                ),
            ];
            for (limit, value, bound) in checks {
                if found.is_none() && value > bound {
                    found = v(i, limit, value, bound);
                }
            }
            if let Some(p) = &self.prev {
                let jerk = (sp.qdd[i] - p.qdd[i]).abs() / dt;
                let fd_vel = (sp.q[i] - p.q[i]).abs() / dt;
                let fd_acc = (sp.qd[i] - p.qd[i]).abs() / dt;
                let diffs = [
                    (Limit::Jerk, jerk, d.max_jerk * k + 1e-6),
                    (Limit::Velocity, fd_vel, d.max_velocity * k + 1e-6),
                    (Limit::Acceleration, fd_acc, d.max_acceleration * k + 1e-6),
                ];
                for (limit, value, bound) in diffs {
                    if found.is_none() && value > bound {
                        found = v(i, limit, value, bound);
                    }
                }
            }
        }
        self.prev = Some(*sp);
        found
    }

    /// Setpoints checked so far.
    pub fn count(&self) -> u64 {
        self.index
    }
}
