//! A jerk-limited stop computed on the tick itself: allocation-free, per
//! joint, from any state within the limits.

use lhvp_kin::JointLimits;

use crate::generator::Setpoint;

/// Brings every joint to rest: each tick the acceleration moves, by at most
/// `j_max · dt`, towards the braking acceleration `−sign(v)·min(a_max,
/// √(2·j_max·|v|))` (the profile that reaches zero velocity with zero
/// acceleration). Velocity never grows in magnitude past where it starts,
/// acceleration stays within `a_max`, jerk within `j_max`. It is not time
/// optimal like Ruckig's stop, but it needs no planning call, so the tick can
/// start it the moment it must hold.
#[derive(Clone, Copy, Debug)]
pub struct Brake;

impl Brake {
    /// The setpoint one period `dt_s` after `sp` while braking. Returns true
    /// when every joint is at rest.
    pub fn step(limits: &[JointLimits], sp: &mut Setpoint, dt_s: f64) -> bool {
        let mut at_rest = true;
        for (i, l) in limits.iter().enumerate().take(sp.q.len()) {
            let (a_max, j_max) = (l.dynamics.max_acceleration, l.dynamics.max_jerk);
            let (v, a) = (sp.qd[i], sp.qdd[i]);
            let dj = j_max * dt_s;
            if v.abs() <= 0.5 * dj * dt_s && a.abs() <= dj {
                // Close enough to finish this period within the jerk limit:
                // the velocity falls to zero over it, so the joint moves by
                // its mean, v·dt/2 (moving v·dt would not match the
                // velocities reported either side).
                sp.q[i] += 0.5 * v * dt_s;
                sp.qd[i] = 0.0;
                sp.qdd[i] = 0.0;
                continue;
            }
            at_rest = false;
            // Velocity reached if acceleration were ramped to zero now.
            let v_after_ramp = v + a * a.abs() / (2.0 * j_max);
            let a_des = if v_after_ramp.abs() < 1e-12 {
                0.0
            } else {
                -v_after_ramp.signum() * a_max.min((2.0 * j_max * v_after_ramp.abs()).sqrt())
            };
            let a_new = (a + (a_des - a).clamp(-dj, dj)).clamp(-a_max, a_max);
            let v_new = v + 0.5 * (a + a_new) * dt_s;
            sp.q[i] += v * dt_s + (2.0 * a + a_new) * dt_s * dt_s / 6.0;
            sp.qd[i] = v_new;
            sp.qdd[i] = a_new;
        }
        at_rest
    }
}
