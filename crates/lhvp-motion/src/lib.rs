//! # lhvp-motion — jerk-limited joint motion
//!
//! One job: turn "go to this joint configuration" into a stream of setpoints
//! (q, q̇, q̈) that never exceeds the arm's position, velocity, acceleration
//! and jerk limits.
//!
//! Key decisions:
//! - Trajectories come from Ruckig's C++ core through its official `ruckig`
//!   crate, computed **off the tick** ([`MotionGenerator::plan_into`]) and
//!   sampled at the tick period into a preallocated [`SampledTrajectory`]
//!   that the tick only reads. The wrapper allocates on every call and reads
//!   out of bounds for vectors that are not exactly `dofs` long, so every
//!   vector handed to it is built here at exactly that length.
//! - Intermediate waypoints are never used: this edition of the wrapper sends
//!   such problems to a cloud service. There is no API here to pass them.
//! - Ruckig's position limits are ignored by this edition, so position limits
//!   are enforced here: targets outside them are refused, and every sampled
//!   setpoint is checked.
//! - [`SetpointChecker`] is independent of Ruckig: it checks a setpoint
//!   sequence against the limits from the sequence itself (reported values
//!   and finite differences), for tests and for the mock arm.

pub mod brake;
pub mod check;
pub mod generator;

pub use brake::Brake;
pub use check::{Limit, SetpointChecker, Violation};
pub use generator::{MotionError, MotionGenerator, SampledTrajectory, Setpoint};
