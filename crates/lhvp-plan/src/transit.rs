//! The camera in transit: the planner's prediction of the frames the
//! camera takes while the arm moves to a view and the base walks to its
//! pose, and what they see.
//!
//! The camera streams all the time, so every frame of a move counts in
//! what a patrol sees. The model: the base walks at constant speed along
//! the straight segment between two base poses; the arm moves from rest to
//! rest along the straight line in joint space (the executor's motions are
//! time-synchronized, so every joint arrives together), in the time the
//! slowest joint needs under its jerk-limited (or TVP) bound, with a
//! smooth S-shaped progress, then waits at the view. `transit_frames`
//! frames are taken evenly over the step, the last one before the view.

use glam::{Quat, Vec3};
use lhvp_kin::math::to_parry_pose;
use lhvp_kin::{JointVec, jerk_reach_rad, tvp_reach_rad};
use lhvp_world::Pose2;

use crate::candidates::{Candidate, base_iso};
use crate::ig::{
    IgBound, IgScratch, SeenSet, marginal_ig_of_all, marginal_ig_of_all_culled,
    marginal_ig_reference,
};
use crate::planner::Planner;

/// What a move's frames and its view see that the seen-set had not, as a
/// transit total found them (culled by its step's bound): the frames' new
/// voxels (the first `frames` of `ids`), then the view's that the frames
/// had not. What counting the move and then the view into the seen-set
/// would find again, so the chosen one is counted without a second cast.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub(crate) struct MoveSight {
    pub ids: Vec<u32>,
    pub frames: usize,
}

/// Where a move starts: the base pose and the arm at rest.
#[derive(Clone, Copy, Debug)]
pub(crate) struct MoveFrom {
    pub base: Pose2,
    pub q: JointVec,
}

impl Planner<'_> {
    /// Time the arm needs from rest at `from` to rest at `to`, s, as the
    /// transit model predicts it: the slowest joint's under the reach bound
    /// the planner uses (jerk-limited, as the executor's motions are, or
    /// the paper's TVP), at most the step.
    pub fn move_time_s(&self, from: &JointVec, to: &JointVec) -> f64 {
        let p = &self.params;
        let t_max = p.t_step_s + p.stop_s;
        let mut t = 0.0f64;
        for (i, l) in self.robot.limits.iter().enumerate().take(from.len()) {
            let d = (to[i] - from[i]).abs();
            if d.is_nan() || d <= 0.0 {
                continue;
            }
            let w = p.omega_max_rps.unwrap_or(l.dynamics.max_velocity);
            let a = p.alpha_max_rps2.unwrap_or(l.dynamics.max_acceleration);
            let reach = |s: f64| {
                if p.jerk_limited_reach {
                    jerk_reach_rad(w, a, l.dynamics.max_jerk, s)
                } else {
                    tvp_reach_rad(w, a, s)
                }
            };
            if reach(t_max) <= d {
                return t_max;
            }
            if reach(t) >= d {
                continue;
            }
            // The reach is monotone in time: bisect for where it is `d`.
            let (mut lo, mut hi) = (t, t_max);
            for _ in 0..40 {
                let mid = 0.5 * (lo + hi);
                if reach(mid) >= d {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            t = hi;
        }
        t
    }

    /// The camera poses of the transit frames of the move from `from` to
    /// the view `q_to` at `base_to`, into `out` (cleared first).
    pub(crate) fn transit_cameras(
        &self,
        from: &MoveFrom,
        base_to: &Pose2,
        q_to: &JointVec,
        out: &mut Vec<(Vec3, Quat)>,
    ) {
        out.clear();
        let n = self.params.transit_frames;
        if n == 0 {
            return;
        }
        let p = &self.params;
        let t_step = p.t_step_s + p.stop_s;
        let t_arm = self.move_time_s(&from.q, q_to);
        let dyaw = wrap_pi(base_to.yaw_rad - from.base.yaw_rad);
        let mut q = from.q;
        for f in 1..=n {
            let t = t_step * f as f64 / (n + 1) as f64;
            let walk = (t / p.t_step_s).min(1.0);
            let base = Pose2 {
                x_m: from.base.x_m + walk * (base_to.x_m - from.base.x_m),
                y_m: from.base.y_m + walk * (base_to.y_m - from.base.y_m),
                yaw_rad: from.base.yaw_rad + walk * dyaw,
            };
            let u = if t_arm > 0.0 {
                (t / t_arm).min(1.0)
            } else {
                1.0
            };
            let s = u * u * (3.0 - 2.0 * u);
            for i in 0..q.len() {
                q[i] = from.q[i] + s * (q_to[i] - from.q[i]);
            }
            let camera = to_parry_pose(&(base_iso(&base) * self.robot.chain.fk(&q)));
            out.push((camera.translation, camera.rotation));
        }
    }

    /// The score of a view with the frames of its move: the new voxels
    /// the frames and the view see together, weighted
    /// (`ig_weighting`). `cameras` is a buffer; with `cull` (a bound
    /// updated with `seen`), only the rays that can meet unseen surface are
    /// cast. `view_ids`, the view's own new voxels as a culled cast with
    /// `cull` found them, spare the view's cast: the frames are cast and
    /// the view's voxels counted after theirs, which is what casting the
    /// view after the frames counts (the same voxels, in the same order);
    /// then the second value is what they saw, split by frames and view.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn score_with_transit(
        &self,
        from: &MoveFrom,
        base_to: &Pose2,
        c: &Candidate,
        view_ids: Option<&[u32]>,
        seen: &SeenSet,
        cull: Option<&IgBound>,
        scratch: &mut IgScratch,
        cameras: &mut Vec<(Vec3, Quat)>,
    ) -> (u64, Option<MoveSight>) {
        self.transit_cameras(from, base_to, &c.q, cameras);
        if let (Some(ids), Some(b), false) = (view_ids, cull, self.reference) {
            let frames =
                marginal_ig_of_all_culled(self.grid, self.bundle, b, cameras, seen, scratch);
            scratch.count_all(ids);
            let sight = MoveSight {
                ids: scratch.new_ids().to_vec(),
                frames: frames as usize,
            };
            return (self.weights.score(scratch.new_ids()), Some(sight));
        }
        cameras.push((c.position(), c.rotation()));
        if self.reference {
            let mut ids = std::collections::BTreeSet::new();
            for &(p, r) in cameras.iter() {
                ids.extend(marginal_ig_reference(self.grid, self.bundle, p, r, seen));
            }
            return (ids.iter().map(|&id| self.weights.of(id)).sum(), None);
        }
        match cull {
            Some(b) => marginal_ig_of_all_culled(self.grid, self.bundle, b, cameras, seen, scratch),
            None => marginal_ig_of_all(self.grid, self.bundle, cameras, seen, scratch),
        };
        (self.weights.score(scratch.new_ids()), None)
    }

    /// What the transit frames of a move see that `seen` has not: marks
    /// it seen and returns how many voxels that is, their ids left in
    /// `scratch.new_ids()` (none with `transit_frames` 0). With `cull` (a
    /// bound updated with `seen` or with less of it, over clusters that
    /// include the frames'), only the rays that can meet unseen surface are
    /// cast: the same voxels.
    pub(crate) fn observe_transit(
        &self,
        from: &MoveFrom,
        base_to: &Pose2,
        q_to: &JointVec,
        seen: &mut SeenSet,
        cull: Option<&IgBound>,
        scratch: &mut IgScratch,
    ) -> u32 {
        if self.params.transit_frames == 0 {
            scratch.begin();
            return 0;
        }
        let mut cameras = Vec::with_capacity(self.params.transit_frames);
        self.transit_cameras(from, base_to, q_to, &mut cameras);
        let n = match cull {
            Some(b) => {
                marginal_ig_of_all_culled(self.grid, self.bundle, b, &cameras, seen, scratch)
            }
            None => marginal_ig_of_all(self.grid, self.bundle, &cameras, seen, scratch),
        };
        for &id in scratch.new_ids() {
            seen.insert(id);
        }
        n
    }

    /// What the frames of the move from `q_from` at `base_from` to `q_to`
    /// at `base_to` see that `seen` has not, as the planner predicts them:
    /// marks it seen and returns how many voxels that is. The executor
    /// feeds its executed moves back through this, as it does its views
    /// through [`Planner::observe`].
    pub fn observe_move(
        &self,
        base_from: &Pose2,
        q_from: &JointVec,
        base_to: &Pose2,
        q_to: &JointVec,
        seen: &mut SeenSet,
    ) -> u32 {
        if self.params.transit_frames == 0 {
            return 0;
        }
        let mut scratch = IgScratch::new(self.grid);
        let from = MoveFrom {
            base: *base_from,
            q: *q_from,
        };
        self.observe_transit(&from, base_to, q_to, seen, None, &mut scratch)
    }
}

/// An angle in (−π, π].
fn wrap_pi(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    let r = a.rem_euclid(t);
    if r > std::f64::consts::PI { r - t } else { r }
}
