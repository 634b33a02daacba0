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

#[cfg(test)]
mod tests {
    use super::*;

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
