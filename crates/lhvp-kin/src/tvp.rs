//! The trapezoidal-velocity-profile reach bound of the LHVP paper (Eq. 1).

/// How far (rad, or m for a prismatic joint) a joint starting at rest can
/// travel in `t_s` seconds when it accelerates at `alpha_max` up to
/// `omega_max` and then coasts:
///
/// ```text
/// TVP(ω, α, t) = α/2·T_q² + ω·(t − T_q)   if t > T_q,   T_q = ω/α
///              = α/2·t²                   otherwise
/// ```
///
/// Non-positive or non-finite inputs give 0 (no motion is possible).
pub fn tvp_reach_rad(omega_max: f64, alpha_max: f64, t_s: f64) -> f64 {
    if !(omega_max > 0.0 && alpha_max > 0.0 && t_s > 0.0) {
        return 0.0;
    }
    if !(omega_max.is_finite() && alpha_max.is_finite() && t_s.is_finite()) {
        return 0.0;
    }
    let t_q = omega_max / alpha_max;
    if t_s > t_q {
        0.5 * alpha_max * t_q * t_q + omega_max * (t_s - t_q)
    } else {
        0.5 * alpha_max * t_s * t_s
    }
}

/// Like [`tvp_reach_rad`], for the jerk-limited motion the executor really
/// streams: the farthest a joint can go from rest to rest in `t_s` with
/// velocity, acceleration and jerk bounded by `omega_max`, `alpha_max`
/// and `jerk_max` (the time-optimal double-S profile). With `v_p` the peak
/// velocity and `T_a(v) = v/α + α/j` (or `2·sqrt(v/j)` when α is never
/// reached, `v < α²/j`) the time to reach it:
///
/// ```text
/// reach = ω·(t − T_a(ω))     if 2·T_a(ω) ≤ t   (cruises at ω)
///       = v_p·t/2            otherwise, with 2·T_a(v_p) = t
/// ```
///
/// It is below the TVP bound by about `ω·α/j`, which is what a plan that
/// ignores jerk loses per view. Non-positive or non-finite inputs give 0.
pub fn jerk_reach_rad(omega_max: f64, alpha_max: f64, jerk_max: f64, t_s: f64) -> f64 {
    let ok = |x: f64| x.is_finite() && x > 0.0;
    if !(ok(omega_max) && ok(alpha_max) && ok(jerk_max) && ok(t_s)) {
        return 0.0;
    }
    let t_a = |v: f64| {
        if v >= alpha_max * alpha_max / jerk_max {
            v / alpha_max + alpha_max / jerk_max
        } else {
            2.0 * (v / jerk_max).sqrt()
        }
    };
    if 2.0 * t_a(omega_max) <= t_s {
        return omega_max * (t_s - t_a(omega_max));
    }
    // Peak velocity with an accelerating phase of exactly t/2.
    let half = 0.5 * t_s;
    let v_p = if half >= 2.0 * alpha_max / jerk_max {
        alpha_max * (half - alpha_max / jerk_max)
    } else {
        jerk_max * (0.5 * half) * (0.5 * half)
    };
    v_p * half
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jerk_reach_is_continuous_and_below_tvp() {
        let (w, a, j) = (1.0, 2.0, 10.0);
        let mut last = 0.0;
        for i in 1..400 {
            let t = i as f64 * 0.01;
            let r = jerk_reach_rad(w, a, j, t);
            assert!(r <= tvp_reach_rad(w, a, t) + 1e-12, "t {t}");
            assert!(r >= last - 1e-12, "monotone at t {t}");
            assert!(r - last < 2.0 * w * 0.01, "continuous at t {t}");
            last = r;
        }
        // Cruising: ω·(t − ω/α − α/j).
        assert!((jerk_reach_rad(w, a, j, 3.0) - (3.0 - 0.5 - 0.2)).abs() < 1e-12);
        assert_eq!(jerk_reach_rad(w, a, 0.0, 1.0), 0.0);
    }

    #[test]
    fn both_branches() {
        // ω=1, α=2 → T_q = 0.5 s.
        assert!((tvp_reach_rad(1.0, 2.0, 0.25) - 0.0625).abs() < 1e-12);
        assert!((tvp_reach_rad(1.0, 2.0, 2.0) - (0.25 + 1.5)).abs() < 1e-12);
        // Continuous at T_q.
        let a = tvp_reach_rad(1.0, 2.0, 0.5 - 1e-9);
        let b = tvp_reach_rad(1.0, 2.0, 0.5 + 1e-9);
        assert!((a - b).abs() < 1e-8);
    }

    #[test]
    fn degenerate_inputs_give_zero() {
        assert_eq!(tvp_reach_rad(0.0, 1.0, 1.0), 0.0);
        assert_eq!(tvp_reach_rad(1.0, -1.0, 1.0), 0.0);
        assert_eq!(tvp_reach_rad(1.0, 1.0, f64::NAN), 0.0);
    }

    #[test]
    fn never_exceeds_pure_coasting() {
        for i in 1..50 {
            let t = i as f64 * 0.1;
            let r = tvp_reach_rad(1.5, 3.0, t);
            assert!(r <= 1.5 * t + 1e-12);
            assert!(r >= 0.0);
        }
    }
}
