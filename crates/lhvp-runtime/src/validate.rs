//! From raw payload to domain value: the only way in. A payload with a
//! non-finite number, a joint count that does not match the robot, a
//! sequence number or a stamp going backwards, or a stamp from the future is
//! rejected and counted. Allocation-free: it runs on the tick.
//!
//! Stamps: the one rule is here. A stamp up to the skew ahead of `now` is a
//! sample published between the reader's clock read and its receive (one
//! host, one clock); it is taken as stamped `now`, so what passes is never
//! from the future for the tick.
//!
//! Publisher restarts: a stream has one writer at a time; a sample from
//! another publisher than the last one accepted means the writer restarted
//! (its sequence starts again). The validator then starts the stream
//! afresh, counts the restart, and keeps the domain sequence it hands out
//! (its own count of accepted samples) rising.

use lhvp_hw::{JointState, Odometry, TimeNs};
use lhvp_kin::JointVec;
use lhvp_world::Pose2;

use lhvp_msgs::types::{JointSetpointMsg, JointStateMsg, MAX_JOINTS, OdometryMsg};

/// Why a payload was rejected.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reject {
    /// A number is NaN or infinite.
    NonFinite,
    /// The joint count is not the robot's.
    JointCount,
    /// The sequence number is not after the last accepted one.
    SeqBackwards,
    /// Stamped later than now (beyond the allowed clock skew).
    FromFuture,
    /// Stamped before the last accepted sample of the same writer.
    StampBackwards,
}

/// How far ahead of the reader's `now` a stamp may be (one host, one
/// clock: the time between reading the clock and receiving), ns.
pub const MAX_FUTURE_SKEW_NS: u64 = 50_000;

/// Rejections so far, by reason.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Rejected {
    /// Non-finite numbers.
    pub non_finite: u64,
    /// Wrong joint count.
    pub joint_count: u64,
    /// Sequence going backwards.
    pub seq_backwards: u64,
    /// Stamps from the future.
    pub from_future: u64,
    /// Stamps going backwards.
    pub stamp_backwards: u64,
}

impl Rejected {
    /// All of them.
    pub fn total(&self) -> u64 {
        self.non_finite
            + self.joint_count
            + self.seq_backwards
            + self.from_future
            + self.stamp_backwards
    }
}

/// Validates one stream (its sequence numbers are tracked).
#[derive(Clone, Copy, Debug)]
pub struct Validator {
    dof: usize,
    skew_ns: u64,
    last_seq: Option<u64>,
    last_stamp: Option<u64>,
    source: Option<u128>,
    accepted: u64,
    restarts: u64,
    rejected: Rejected,
}

impl Validator {
    /// For a robot of `dof` joints; stamps up to `skew_ns` ahead of now are
    /// allowed (one host, one clock: a few µs suffice).
    pub fn new(dof: usize, skew_ns: u64) -> Self {
        Self {
            dof,
            skew_ns,
            last_seq: None,
            last_stamp: None,
            source: None,
            accepted: 0,
            restarts: 0,
            rejected: Rejected::default(),
        }
    }

    /// Rejections so far.
    pub fn rejected(&self) -> Rejected {
        self.rejected
    }

    /// Writer restarts seen so far.
    pub fn restarts(&self) -> u64 {
        self.restarts
    }

    /// The next sample comes from the publisher `id` (iceoryx2's unique
    /// publisher id): another one than the last accepted sample's means a
    /// restarted writer, and the stream starts afresh.
    pub fn from_source(&mut self, id: u128) -> &mut Self {
        if self.source.is_some_and(|s| s != id) && self.accepted > 0 {
            self.restarts += 1;
            self.last_seq = None;
            self.last_stamp = None;
        }
        self.source = Some(id);
        self
    }

    /// Accept: the domain sequence number (rising across restarts) and the
    /// stamp, no later than `now`.
    fn accept(&mut self, seq: u64, stamp_ns: u64, now_ns: u64) -> (u64, u64) {
        self.last_seq = Some(seq);
        self.last_stamp = Some(stamp_ns);
        self.accepted += 1;
        (self.accepted, stamp_ns.min(now_ns))
    }

    fn reject<T>(&mut self, r: Reject) -> Result<T, Reject> {
        match r {
            Reject::NonFinite => self.rejected.non_finite += 1,
            Reject::JointCount => self.rejected.joint_count += 1,
            Reject::SeqBackwards => self.rejected.seq_backwards += 1,
            Reject::FromFuture => self.rejected.from_future += 1,
            Reject::StampBackwards => self.rejected.stamp_backwards += 1,
        }
        Err(r)
    }

    fn common(&mut self, seq: u64, stamp_ns: u64, now_ns: u64) -> Result<(), Reject> {
        if self.last_seq.is_some_and(|s| seq <= s) {
            return self.reject(Reject::SeqBackwards);
        }
        if stamp_ns > now_ns.saturating_add(self.skew_ns) {
            return self.reject(Reject::FromFuture);
        }
        if self.last_stamp.is_some_and(|s| stamp_ns < s) {
            return self.reject(Reject::StampBackwards);
        }
        Ok(())
    }

    fn joints(&mut self, n: u32, arrays: &[&[f64; MAX_JOINTS]]) -> Result<[JointVec; 3], Reject> {
        if n as usize != self.dof || self.dof > MAX_JOINTS {
            return self.reject(Reject::JointCount);
        }
        let mut out = [JointVec::zeros(self.dof); 3];
        for (k, a) in arrays.iter().enumerate() {
            if a[..self.dof].iter().any(|v| !v.is_finite()) {
                return self.reject(Reject::NonFinite);
            }
            out[k].as_mut_slice().copy_from_slice(&a[..self.dof]);
        }
        Ok(out)
    }

    /// Odometry in, at `now_ns`.
    pub fn odometry(&mut self, m: &OdometryMsg, now_ns: u64) -> Result<Odometry, Reject> {
        self.common(m.seq, m.stamp_ns, now_ns)?;
        let f = [m.x_m, m.y_m, m.yaw_rad, m.v_mps, m.yaw_rate_rps];
        if f.iter().any(|v| !v.is_finite()) {
            return self.reject(Reject::NonFinite);
        }
        let (seq, stamp) = self.accept(m.seq, m.stamp_ns, now_ns);
        Ok(Odometry {
            seq,
            stamp: TimeNs(stamp),
            pose: Pose2 {
                x_m: m.x_m,
                y_m: m.y_m,
                yaw_rad: m.yaw_rad,
            },
            v_mps: m.v_mps,
            yaw_rate_rps: m.yaw_rate_rps,
        })
    }

    /// A joint state in, at `now_ns`.
    pub fn joint_state(&mut self, m: &JointStateMsg, now_ns: u64) -> Result<JointState, Reject> {
        self.common(m.seq, m.stamp_ns, now_ns)?;
        let [q, qd, _] = self.joints(m.n_joints, &[&m.q, &m.qd])?;
        let (seq, stamp) = self.accept(m.seq, m.stamp_ns, now_ns);
        Ok(JointState {
            seq,
            stamp: TimeNs(stamp),
            q,
            qd,
        })
    }

    /// A setpoint in (the arm driver's side), at `now_ns`.
    pub fn setpoint(
        &mut self,
        m: &JointSetpointMsg,
        now_ns: u64,
    ) -> Result<lhvp_motion::Setpoint, Reject> {
        self.common(m.seq, m.stamp_ns, now_ns)?;
        let [q, qd, qdd] = self.joints(m.n_joints, &[&m.q, &m.qd, &m.qdd])?;
        self.accept(m.seq, m.stamp_ns, now_ns);
        Ok(lhvp_motion::Setpoint { q, qd, qdd })
    }
}

/// Copy a joint vector into a payload array (the rest zero).
pub fn to_array(v: &JointVec) -> [f64; MAX_JOINTS] {
    let mut a = [0.0; MAX_JOINTS];
    let n = v.len().min(MAX_JOINTS);
    a[..n].copy_from_slice(&v.as_slice()[..n]);
    a
}

#[cfg(test)]
mod tests {
    use super::*;

    fn odom(seq: u64, stamp_ns: u64) -> OdometryMsg {
        OdometryMsg {
            seq,
            stamp_ns,
            x_m: 1.0,
            ..OdometryMsg::default()
        }
    }

    #[test]
    fn each_kind_of_bad_payload_is_rejected_and_counted() {
        let mut v = Validator::new(6, 1000);
        assert!(v.odometry(&odom(1, 100), 1000).is_ok());
        assert_eq!(v.odometry(&odom(1, 200), 1000), Err(Reject::SeqBackwards));
        assert_eq!(v.odometry(&odom(2, 5000), 1000), Err(Reject::FromFuture));
        let mut nan = odom(3, 300);
        nan.yaw_rad = f64::NAN;
        assert_eq!(v.odometry(&nan, 1000), Err(Reject::NonFinite));
        // A rejected message does not advance the sequence.
        assert!(v.odometry(&odom(2, 400), 1000).is_ok());
        let r = v.rejected();
        assert_eq!((r.seq_backwards, r.from_future, r.non_finite), (1, 1, 1));

        let mut j = Validator::new(6, 0);
        let mut m = JointStateMsg {
            seq: 1,
            stamp_ns: 10,
            n_joints: 7,
            ..JointStateMsg::default()
        };
        assert_eq!(j.joint_state(&m, 10), Err(Reject::JointCount));
        m.n_joints = 6;
        m.q[6] = f64::NAN; // beyond the robot's joints: not looked at
        let s = j.joint_state(&m, 10).unwrap_or_else(|e| panic!("{e:?}"));
        assert_eq!(s.q.len(), 6);
        m.seq = 2;
        m.qd[2] = f64::INFINITY;
        assert_eq!(j.joint_state(&m, 10), Err(Reject::NonFinite));
        assert_eq!(j.rejected().total(), 2);
    }
}
