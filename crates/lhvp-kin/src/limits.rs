//! Joint limits: position limits from the URDF, and the velocity,
//! acceleration and jerk limits that a URDF cannot hold.

/// Velocity, acceleration and jerk limits of one joint (SI: rad/s, rad/s²,
/// rad/s³, or m/… for a prismatic joint).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointDynamics {
    /// Maximum |velocity|.
    pub max_velocity: f64,
    /// Maximum |acceleration|.
    pub max_acceleration: f64,
    /// Maximum |jerk|.
    pub max_jerk: f64,
}

/// All limits of one joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimits {
    /// Lower position limit (−∞ for a continuous joint).
    pub lower: f64,
    /// Upper position limit (+∞ for a continuous joint).
    pub upper: f64,
    /// Dynamic limits.
    pub dynamics: JointDynamics,
}

impl JointLimits {
    /// True when `q` is within the position limits.
    pub fn contains(&self, q: f64) -> bool {
        q >= self.lower && q <= self.upper
    }

    /// `q` clamped into the position limits.
    pub fn clamp(&self, q: f64) -> f64 {
        q.clamp(self.lower, self.upper)
    }
}
