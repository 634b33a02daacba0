//! Seeded, limit-aware inverse kinematics: Levenberg–Marquardt damped least
//! squares with step acceptance, projected onto the joint limits.
//!
//! Each iteration solves a 6×6 system on the stack; nothing is allocated.

use nalgebra as na;

use crate::chain::Chain;
use crate::limits::JointLimits;
use crate::math::{Iso3, JointVec, MAX_DOF, Vec6};

/// Parameters of the IK solver.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IkParams {
    /// Iteration cap.
    pub max_iterations: u32,
    /// Position tolerance, metres.
    pub tol_position_m: f64,
    /// Orientation tolerance, radians.
    pub tol_orientation_rad: f64,
    /// Metres of position error that one radian of orientation error weighs
    /// as, in the least-squares objective.
    pub orientation_weight_m: f64,
}

impl Default for IkParams {
    fn default() -> Self {
        Self {
            max_iterations: 100,
            tol_position_m: 1e-4,
            tol_orientation_rad: 1e-3,
            orientation_weight_m: 0.3,
        }
    }
}

/// A converged IK solution.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IkSolution {
    /// Joint positions, within the limits.
    pub q: JointVec,
    /// Iterations used.
    pub iterations: u32,
    /// Remaining position error, metres.
    pub residual_m: f64,
    /// Remaining orientation error, radians.
    pub residual_rad: f64,
}

/// Why IK failed.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum IkError {
    /// The seed has the wrong number of joints.
    #[error("IK seed has {got} joints, the chain has {expected}")]
    DofMismatch {
        /// Joints in the chain.
        expected: usize,
        /// Joints in the seed.
        got: usize,
    },
    /// Target or seed is not finite.
    #[error("IK target or seed is not finite")]
    NonFinite,
    /// The target position is farther from the chain root than the chain reaches.
    #[error(
        "IK target is {distance_m:.3} m from the chain root, beyond its reach of {reach_m:.3} m"
    )]
    Unreachable {
        /// Distance from the first joint to the target, metres.
        distance_m: f64,
        /// Reach bound of the chain, metres.
        reach_m: f64,
    },
    /// The iteration cap was hit, or the solver stalled (a local minimum,
    /// often at a joint limit), before the tolerances were met.
    #[error(
        "IK did not converge in {iterations} iterations (residual {residual_m:.2e} m, {residual_rad:.2e} rad)"
    )]
    NotConverged {
        /// Iterations used.
        iterations: u32,
        /// Remaining position error, metres.
        residual_m: f64,
        /// Remaining orientation error, radians.
        residual_rad: f64,
    },
}

/// Pose error of `current` against `target` in the base frame: linear
/// (m) then angular (rotation vector, rad).
fn pose_error(target: &Iso3, current: &Iso3) -> Vec6 {
    let dp = target.translation.vector - current.translation.vector;
    let dr = (target.rotation * current.rotation.inverse()).scaled_axis();
    Vec6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z)
}

fn weighted(e: &Vec6, w: f64) -> Vec6 {
    Vec6::new(e[0], e[1], e[2], e[3] * w, e[4] * w, e[5] * w)
}

fn norms(e: &Vec6) -> (f64, f64) {
    (
        (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt(),
        (e[3] * e[3] + e[4] * e[4] + e[5] * e[5]).sqrt(),
    )
}

/// IK for one chain and its limits.
#[derive(Clone, Copy, Debug)]
pub struct IkSolver<'a> {
    /// The chain.
    pub chain: &'a Chain,
    /// Limits per movable joint.
    pub limits: &'a [JointLimits],
}

impl IkSolver<'_> {
    /// Solve for a configuration whose tip pose is `target` (base frame),
    /// starting from `seed`. The result honours the position limits.
    pub fn solve(
        &self,
        target: &Iso3,
        seed: &JointVec,
        params: &IkParams,
    ) -> Result<IkSolution, IkError> {
        let n = self.chain.dof();
        if seed.len() != n || self.limits.len() != n {
            return Err(IkError::DofMismatch {
                expected: n,
                got: seed.len(),
            });
        }
        let t = target.translation.vector;
        let r = target.rotation.quaternion();
        if !(seed.is_finite() && t.iter().chain(r.coords.iter()).all(|v| v.is_finite())) {
            return Err(IkError::NonFinite);
        }
        let reach_m = self.chain.reach_bound_m();
        let distance_m = (t - self.chain.root_position()).norm();
        if distance_m > reach_m + params.tol_position_m {
            return Err(IkError::Unreachable {
                distance_m,
                reach_m,
            });
        }

        let w = params.orientation_weight_m;
        let mut q = *seed;
        for (i, l) in self.limits.iter().enumerate() {
            q[i] = l.clamp(q[i]);
        }
        let (tip, mut jac) = self.chain.jacobian(&q);
        let mut e = pose_error(target, &tip);
        let mut ew = weighted(&e, w);
        let mut cost = 0.5 * ew.norm_squared();
        let mut mu = 1.0_f64;
        let mut iterations = 0;
        let mut kicks = 0u32;
        // Progress check: the cost should halve every few iterations.
        let (mut ref_cost, mut ref_iter) = (cost, 0u32);
        loop {
            let (ep, er) = norms(&e);
            if ep <= params.tol_position_m && er <= params.tol_orientation_rad {
                return Ok(IkSolution {
                    q,
                    iterations,
                    residual_m: ep,
                    residual_rad: er,
                });
            }
            // Stalled: no halving of the cost in 8 iterations, or every step
            // rejected. Near a singularity (the elbow almost straight, or two
            // wrist axes aligned) the iterate can slide along a badly
            // conditioned valley into a joint limit, away from the solution
            // next to the seed; start again from the seed, nudged
            // (deterministically) and more damped.
            let stalled = mu > 1e8 || iterations.saturating_sub(ref_iter) >= 8;
            if stalled && kicks < 3 && iterations < params.max_iterations {
                kicks += 1;
                for i in 0..n {
                    let sign = if (i + kicks as usize).is_multiple_of(2) {
                        1.0
                    } else {
                        -1.0
                    };
                    q[i] = self.limits[i].clamp(seed[i] + sign * 0.02 * kicks as f64);
                }
                let (tip, j) = self.chain.jacobian(&q);
                jac = j;
                e = pose_error(target, &tip);
                ew = weighted(&e, w);
                cost = 0.5 * ew.norm_squared();
                (ref_cost, ref_iter) = (cost, iterations);
                mu = 100.0;
                continue;
            }
            if iterations >= params.max_iterations || mu > 1e12 {
                return Err(IkError::NotConverged {
                    iterations,
                    residual_m: ep,
                    residual_rad: er,
                });
            }
            iterations += 1;

            // dq = Jwᵀ (Jw Jwᵀ + λ I)⁻¹ ew, with Jw the weighted Jacobian.
            // A joint at a limit that the step would push further out is
            // taken out of the Jacobian and the step solved again (an active
            // set), so the other joints do the work instead of stalling.
            let lambda = mu * cost + 1e-9;
            let mut active = [true; MAX_DOF];
            let mut cand = q;
            let mut solved = false;
            for _pass in 0..2 {
                let mut a = na::Matrix6::<f64>::identity() * lambda;
                for (i, c) in jac.cols[..n].iter().enumerate() {
                    if active[i] {
                        let cw = weighted(c, w);
                        a += cw * cw.transpose();
                    }
                }
                let Some(chol) = a.cholesky() else { break };
                let y = chol.solve(&ew);
                let mut blocked = false;
                for i in 0..n {
                    let step = if active[i] {
                        weighted(&jac.cols[i], w).dot(&y)
                    } else {
                        0.0
                    };
                    let l = &self.limits[i];
                    if active[i]
                        && ((q[i] <= l.lower && step < 0.0) || (q[i] >= l.upper && step > 0.0))
                    {
                        active[i] = false;
                        blocked = true;
                    }
                    cand[i] = l.clamp(q[i] + step);
                }
                solved = true;
                if !blocked {
                    break;
                }
            }
            if !solved {
                mu *= 10.0;
                continue;
            }
            let (cand_tip, cand_jac) = self.chain.jacobian(&cand);
            let cand_e = pose_error(target, &cand_tip);
            let cand_ew = weighted(&cand_e, w);
            let cand_cost = 0.5 * cand_ew.norm_squared();
            if cand_cost < cost {
                q = cand;
                jac = cand_jac;
                e = cand_e;
                ew = cand_ew;
                cost = cand_cost;
                mu = (mu * 0.3).max(1e-6);
                if cost < 0.5 * ref_cost {
                    (ref_cost, ref_iter) = (cost, iterations);
                }
            } else {
                mu *= 10.0;
            }
        }
    }
}
