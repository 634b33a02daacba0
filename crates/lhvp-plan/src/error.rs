//! Why planning could not start.

/// Planning errors. A step with no feasible view is not an error: the plan
/// holds the previous view and says so.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// A parameter is out of range.
    #[error("planner parameter `{name}` = {value} is out of range; allowed {allowed}")]
    InvalidParam {
        /// Parameter name.
        name: &'static str,
        /// The value given.
        value: f64,
        /// What is allowed.
        allowed: &'static str,
    },
    /// The scene has no target to look at.
    #[error(
        "the scene has no targets (no asset with role = \"target\", or their surfaces are hidden)"
    )]
    NoTargets,
    /// A base pose leaves the voxel grid.
    #[error("base pose {index} at ({x_m:.2}, {y_m:.2}) is outside the voxel grid")]
    PathOutsideGrid {
        /// Pose index.
        index: usize,
        /// x, m.
        x_m: f64,
        /// y, m.
        y_m: f64,
    },
    /// The path has fewer than two poses at this spacing.
    #[error(
        "the path gives {poses} base poses at a spacing of {spacing_m} m; at least 2 are needed"
    )]
    PathTooShort {
        /// Poses.
        poses: usize,
        /// Spacing, m.
        spacing_m: f64,
    },
    /// The start configuration is unusable.
    #[error("start configuration: {reason}")]
    BadStart {
        /// What is wrong.
        reason: String,
    },
}
