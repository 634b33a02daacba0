//! What an executed patrol really captured, and the paper's experiments.
//!
//! [`coverage`] measures coverage the way the paper does — surface samples
//! of the exact target meshes, captured when a point the camera observed
//! lies within the registration distance — from the executed camera
//! stream (`camera_poses.csv`), ray cast against the exact meshes with
//! every asset occluding. It shares nothing with the planner's voxel model,
//! which can only grade itself. [`experiments`] runs the paper's
//! experiments on the executor and scores them so; [`report`] lays the
//! results beside the paper's numbers and checks its claims.

pub mod bench;
pub mod coverage;
pub mod experiments;
pub mod plots;
pub mod report;

pub use coverage::{
    AssetCoverage, CameraFrame, CoverageError, CoverageReport, CoverageSpec, Evaluator, Images,
    Measured, RunCoverage, measure_run_folder, read_camera_poses,
};
