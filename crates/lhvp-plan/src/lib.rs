//! # lhvp-plan — view planning
//!
//! One job: choose, along a known base path, the camera views that see the
//! most not-yet-seen target surface while staying reachable by the arm — the
//! long-horizon viewpoint planning (LHVP) of Tankasala, Martín-Martín and
//! Pryor.
//!
//! - [`candidates`]: Algorithm 1 — camera poses sampled in the sphere the
//!   end effector can cover in one step, relative to the next base pose, over
//!   a band of viewing directions; filtered cheapest first (camera in free
//!   space, IK seeded at the current configuration, the per-joint TVP reach
//!   bound, joint limits, arm and camera collision with a margin), with a
//!   count of what each filter removed.
//! - [`ig`]: information gain — occlusion-aware first hits of the camera's
//!   downsampled rays on target surface voxels, not seen before; with a naive
//!   reference every faster version is checked against.
//! - [`planner`]: Algorithm 2 (greedy over the path), the `lhvp-nofilter`
//!   ablation, the `nearest` baseline, a beam-search lookahead, and the
//!   receding window the executor calls from a measured state.
//!
//! Key decision: the crate is pure. Seeds, budgets (a candidate count and an
//! out-of-time predicate supplied by the caller) and the measured state are
//! passed in; no clock is read here, so plans are bit-for-bit repeatable.

pub mod candidates;
pub mod collider;
pub mod error;
pub mod ig;
pub mod params;
pub mod planner;
mod transit;

pub use candidates::{Candidate, FilterCounts};
pub use collider::SceneCollider;
pub use error::PlanError;
pub use ig::{IgBound, IgScratch, IgWeights, RayBundle, SeenSet};
pub use params::{IgWeighting, PassThrough, PlannerParams, Sampler};
pub use planner::{MeasuredState, Method, PlannedView, Planner, ViewPlan, WindowPlan};
