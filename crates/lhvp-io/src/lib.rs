//! # lhvp-io — the file edge
//!
//! One job: turn files into the validated values the pure crates take, and
//! draw pictures. Robot configs (URDF, joint limits, camera), scene files and
//! the meshes they name are read here — from disk, or from the copies of
//! `hw/` and `config/` embedded in the binary so that `lhvp` runs anywhere —
//! and every error names the file, the key and what is allowed.
//!
//! Key decision: the robot, world and planner crates never open a file; this
//! crate is where paths are resolved (relative to the file that names them).

pub mod embedded;
pub mod error;
pub mod meshes;
pub mod obj;
pub mod planner;
pub mod render;
pub mod robot;
pub mod scene;
pub mod source;
pub mod views;

pub use error::{LoadError, LoadErrorKind};
pub use planner::{LoadedPlanner, load_planner};
pub use render::{Overlay, render_top_down};
pub use robot::{LoadedRobot, ROBOT_FILE, load_robot};
pub use scene::{LoadedScene, load_scene};
pub use source::Source;
