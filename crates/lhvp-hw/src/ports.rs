//! The ports the executor talks to.

use lhvp_kin::JointVec;
use lhvp_motion::Setpoint;
use lhvp_world::Pose2;

use crate::time::TimeNs;

/// Base odometry: pose and twist in `map`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Odometry {
    /// Sequence number, increasing by one per published message.
    pub seq: u64,
    /// When the pose was measured.
    pub stamp: TimeNs,
    /// Pose in `map`.
    pub pose: Pose2,
    /// Forward speed, m/s.
    pub v_mps: f64,
    /// Yaw rate, rad/s.
    pub yaw_rate_rps: f64,
}

/// Measured arm joint state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointState {
    /// Sequence number.
    pub seq: u64,
    /// When it was measured.
    pub stamp: TimeNs,
    /// Positions, rad.
    pub q: JointVec,
    /// Velocities, rad/s.
    pub qd: JointVec,
}

/// Where base odometry comes from.
pub trait OdometrySource {
    /// Advance to `now` and return the latest message published by then, if any.
    fn poll(&mut self, now: TimeNs) -> Option<Odometry>;
}

/// The arm: takes setpoints, reports joint state.
pub trait ArmDriver {
    /// Send one setpoint at `now`.
    fn send(&mut self, now: TimeNs, setpoint: &Setpoint);
    /// Advance to `now` and return the latest joint state published by then, if any.
    fn poll(&mut self, now: TimeNs) -> Option<JointState>;
}
