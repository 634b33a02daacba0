//! # lhvp-world — the known environment
//!
//! One job: everything the planner and the evaluation know about the
//! facility. A scene (TOML) places assets — procedural refinery equipment
//! generated in code, or meshes imported from OBJ/STL — each a *target* to
//! inspect or an *obstacle*, on a floor, with the base paths of the patrols.
//! From it this crate builds a labeled sparse voxel grid (free / obstacle /
//! target id) with per-target surface voxels, area-weighted surface samples of
//! every target, a pinhole camera model with its ray bundle, fast 3D-DDA
//! voxel ray casting, and exact mesh ray casting (parry3d) for evaluation.
//!
//! Key decision: geometry is glam `f32` (the vocabulary of parry3d ≥ 0.26) and
//! every asset is a set of *closed* triangle meshes ("parts"), so that
//! voxelization can fill interiors by parity and be watertight. Base poses
//! are `f64` like the kinematics.
//!
//! The crate is pure: it parses text and bytes handed to it and never reads
//! files, clocks or threads.

pub mod assets;
pub mod camera;
pub mod clearance;
pub mod exact;
pub mod generate;
pub mod grid;
pub mod math;
pub mod mesh;
pub mod path;
pub mod raycast;
pub mod samples;
pub mod scene;

pub use camera::{Camera, CameraError};
pub use exact::{ExactHit, ExactScene};
pub use grid::{GridSpec, Label, VoxelGrid, VoxelHit};
pub use mesh::{MeshError, Part};
pub use path::{BasePath, PathIndex, Pose2};
pub use raycast::{Ray, RaySetError, decode_rays, encode_rays};
pub use samples::SurfaceSamples;
pub use scene::{Asset, AssetSource, Role, Scene, SceneError, SceneSpec};
