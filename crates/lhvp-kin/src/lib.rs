//! # lhvp-kin — the robot model
//!
//! One job: turn a URDF and a few facts the URDF cannot hold into a serial
//! kinematic chain that the planner and the executor can query fast — forward
//! kinematics of every link, the geometric Jacobian, seeded limit-aware inverse
//! kinematics, joint limits, the TVP reach bound of the LHVP paper (Eq. 1) and
//! the collision shapes of the arm links.
//!
//! Key decision: the chain is extracted between a `base_link` and a `tip_link`
//! named by the caller, so no joint or link name of any particular robot
//! appears in code. Everything on the hot path (FK, Jacobian, IK) works on
//! fixed-capacity stack storage ([`MAX_DOF`] joints) and allocates nothing.
//!
//! The crate is pure: it parses URDF *text* handed to it and never touches the
//! file system, a clock or a thread.

pub mod chain;
pub mod collision;
pub mod ik;
pub mod limits;
pub mod math;
pub mod robot;
pub mod tvp;

pub use chain::{Chain, ChainLink, Joint, JointKind, ModelError};
pub use collision::{ArmCollision, CapsuleSpec, CollisionShape, LinkCollision, MeshVertices};
pub use ik::{IkError, IkParams, IkSolution, IkSolver};
pub use limits::{JointDynamics, JointLimits};
pub use math::{Iso3, JointVec, MAX_DOF, UnitQuat, Vec3, iso_from_xyz_rpy};
pub use robot::{Robot, RobotSpec};
pub use tvp::{jerk_reach_rad, tvp_reach_rad};
