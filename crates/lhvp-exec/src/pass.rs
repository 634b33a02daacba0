//! The motion to a committed view: to rest at it, or, with pass-through
//! views, through it at a speed under the camera's blur limit and to rest
//! after it.

use lhvp_kin::{Chain, JointVec, Robot, jerk_reach_rad};
use lhvp_motion::{MotionError, MotionGenerator, SampledTrajectory, Setpoint};
use lhvp_plan::PassThrough;

/// Of the blur limit the pass speed asks for at most this much, so that the
/// stop after the view, which only slows every joint, stays under it with
/// room.
const PASS_MARGIN: f64 = 0.9;

/// Smaller pass speeds tried, each this fraction of the one before, when
/// one does not fit (the view cannot be reached by then at it, or a sample
/// after it is over the blur limit).
const PASS_BACKOFF: f64 = 0.6;
const PASS_TRIES: usize = 3;

/// With pass-through views, the share of a joint's blur-limited speed
/// (alone, at the longest lever) it is given at a view: the joints move
/// together, and the camera's speed is their sum.
pub const PASS_SPEED_SHARE: f64 = 0.5;

/// Joint `i`'s speed at a pass-through view, rad/s: [`PASS_SPEED_SHARE`]
/// of the speed at which it alone would move the camera at the blur limit
/// (its lever the longest the chain allows), and of its velocity limit.
pub fn pass_joint_speed(robot: &Robot, pass: &PassThrough, i: usize, omega_max: f64) -> f64 {
    let lever = robot.chain.lever_bound_m(i).max(1e-3);
    PASS_SPEED_SHARE
        * omega_max
            .min(pass.max_rate_radps)
            .min(pass.max_speed_mps / lever)
}

/// True when every sample of `traj` from its view on moves the camera
/// (relative to the base) within `limit`.
pub fn within_blur_limit(chain: &Chain, limit: &PassThrough, traj: &SampledTrajectory) -> bool {
    traj.samples()[traj.pass_index().min(traj.len())..]
        .iter()
        .all(|s| {
            let (lin, ang) = chain.tip_speed(&s.q, &s.qd);
            lin <= limit.max_speed_mps && ang <= limit.max_rate_radps
        })
}

/// The joint velocity at which to pass `target` coming from `from`, the
/// view `t_s` after the start: each joint in the direction of its move, at
/// [`pass_joint_speed`] in the proportion of its move to what a stop at
/// the view would reach in `t_s`; all of it scaled down to [`PASS_MARGIN`]
/// of the blur limit where the joints together would pass it. `None` when
/// there is no move.
pub fn pass_velocity(
    robot: &Robot,
    limit: &PassThrough,
    from: &JointVec,
    target: &JointVec,
    t_s: f64,
) -> Option<JointVec> {
    let n = target.len().min(robot.limits.len());
    let mut v = JointVec::zeros(target.len());
    for (i, l) in robot.limits.iter().enumerate().take(n) {
        let d = target[i] - from[i];
        if d == 0.0 {
            continue;
        }
        let dy = &l.dynamics;
        // No reach (no time): the joint needs all of its pass speed.
        let rest = jerk_reach_rad(dy.max_velocity, dy.max_acceleration, dy.max_jerk, t_s);
        let need = (d.abs() / rest).min(1.0);
        v[i] = d.signum() * need * pass_joint_speed(robot, limit, i, dy.max_velocity);
    }
    if v.as_slice().iter().all(|x| *x == 0.0) {
        return None;
    }
    // Each joint is within PASS_SPEED_SHARE of its velocity limit already;
    // the camera's speed is the joints' together. Zero speeds divide to
    // infinity, which `min` passes over.
    let (lin, ang) = robot.chain.tip_speed(target, &v);
    let scale = (PASS_MARGIN * limit.max_speed_mps / lin)
        .min(PASS_MARGIN * limit.max_rate_radps / ang)
        .min(1.0);
    for i in 0..n {
        v[i] *= scale;
    }
    Some(v)
}

/// Plan the motion from `from` to the view `target` into `out`. With
/// `pass`, a pass-through that reaches the view `pass_at_s` after the
/// start ([`MotionGenerator::plan_pass_into`]) at [`pass_velocity`] (or
/// slower), every sample from the view on within the blur limit. When
/// none can be there by then, whichever gets there first of the soonest
/// pass-through and the motion to rest at the view. Without `pass`, the
/// motion to rest at the view. Returns true for a pass-through.
pub fn plan_view_motion(
    motion: &mut MotionGenerator,
    robot: &Robot,
    pass: Option<&PassThrough>,
    from: &Setpoint,
    target: &JointVec,
    pass_at_s: f64,
    out: &mut SampledTrajectory,
) -> Result<bool, MotionError> {
    let Some(limit) = pass else {
        return motion.plan_into(from, target, out).map(|()| false);
    };
    let Some(first) = pass_velocity(robot, limit, &from.q, target, pass_at_s)
        .filter(|_| target.len() == robot.dof())
    else {
        return motion.plan_into(from, target, out).map(|()| false);
    };
    // The soonest pass-through, for a view none can reach by `pass_at_s`.
    let mut soonest: Option<(JointVec, f64)> = None;
    let mut v = first;
    for _ in 0..PASS_TRIES {
        match motion.plan_pass_into(from, target, &v, pass_at_s, out) {
            Ok(()) if within_blur_limit(&robot.chain, limit, out) => return Ok(true),
            Err(MotionError::PassLate { duration_s, .. })
                if soonest.is_none_or(|(_, d)| duration_s < d) =>
            {
                soonest = Some((v, duration_s));
            }
            _ => {}
        }
        for i in 0..v.len() {
            v[i] *= PASS_BACKOFF;
        }
    }
    // None by then: the sooner of the soonest pass and the stop at the
    // view (a stop in time is the sooner: a pass as soon would have been
    // in time too).
    motion.plan_into(from, target, out)?;
    let rest_s = out.duration_s();
    if let Some((v, d)) = soonest
        && d < rest_s
        && motion.plan_pass_into(from, target, &v, d, out).is_ok()
        && within_blur_limit(&robot.chain, limit, out)
    {
        return Ok(true);
    }
    motion.plan_into(from, target, out).map(|()| false)
}
