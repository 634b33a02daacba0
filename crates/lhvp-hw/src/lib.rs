//! # lhvp-hw — hardware ports and their mocks
//!
//! One job: the boundary between the executor and the robot. The executor
//! talks to an [`OdometrySource`] (the walking base) and an [`ArmDriver`]
//! (the arm); on the robot these are the real drivers, and in tests,
//! simulation, hardware-in-the-loop runs and benchmarks they are the
//! [`MockBase`] and [`MockArm`] here.
//!
//! Key decisions: mocks run on time handed to them (a [`TimeNs`] per call),
//! never a clock of their own, so a simulation is repeatable bit for bit;
//! every mock publishes at its own rate with configurable latency, noise and
//! dropouts, and takes injected faults (stale feeds, NaN, jumps, stalls); the
//! mock arm checks every setpoint it receives with the independent
//! [`lhvp_motion::SetpointChecker`] and records violations.

pub mod arm;
pub mod base;
pub mod ports;
pub mod time;

pub use arm::{ArmFault, MockArm, MockArmConfig, Tracking};
pub use base::{BaseFault, MockBase, MockBaseConfig};
pub use ports::{ArmDriver, JointState, Odometry, OdometrySource};
pub use time::TimeNs;
