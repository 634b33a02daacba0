//! # lhvp-plan — view planning
//!
//! One job: choose, along a known base path, the camera views that see the
//! most not-yet-seen target surface while staying reachable by the arm — the
//! long-horizon viewpoint planning of the LHVP paper.
//!
//! Built so far: information gain ([`ig`]) — the occlusion-aware count of
//! target surface voxels a camera pose sees first and that no earlier view
//! has seen, with a naive reference implementation that every faster one is
//! checked against. Candidate sampling and filtering (Algorithm 1), greedy
//! planning (Algorithm 2), the receding window and the baselines come next.
//!
//! The crate is pure: time budgets and seeds are passed in.

pub mod ig;

pub use ig::{IgScratch, RayBundle, SeenSet};
