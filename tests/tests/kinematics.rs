//! The robot model end to end: FK of the Spot arm against hand-computed
//! poses, FK of the UR5e against its DH parameters, FK → IK → FK round trips,
//! and IK failures.

use std::f64::consts::{FRAC_PI_2, PI};

use lhvp_kin::math::angle_between;
use lhvp_kin::{IkError, IkParams, Iso3, JointVec, Robot, UnitQuat, Vec3};
use lhvp_tests::repo_root;
use proptest::prelude::*;

#[path = "../support/proptest_config.rs"]
mod proptest_config;
use proptest_config::config;

fn spot() -> Robot {
    match lhvp_io::load_robot(None) {
        Ok(r) => r.robot,
        Err(e) => panic!("{e}"),
    }
}

fn ur5e() -> Robot {
    match lhvp_io::load_robot(Some(&repo_root().join("hw/ur5e/robot.toml"))) {
        Ok(r) => r.robot,
        Err(e) => panic!("{e}"),
    }
}

fn q(v: &[f64]) -> JointVec {
    JointVec::from_slice(v).unwrap_or_else(|| panic!("too many joints"))
}

fn assert_pos(robot: &Robot, config: &[f64], expected: [f64; 3]) -> Iso3 {
    let tip = robot.chain.fk(&q(config));
    let d = (tip.translation.vector - Vec3::from(expected)).norm();
    assert!(
        d < 1e-6,
        "q = {config:?}: tip at {}, expected {expected:?}",
        tip.translation.vector
    );
    tip
}

/// Camera optical axis (z) in the base frame.
fn gaze(tip: &Iso3) -> Vec3 {
    tip.rotation * Vec3::z()
}

#[test]
fn spot_fk_matches_hand_computed_poses() {
    let robot = spot();
    assert_eq!(robot.dof(), 6);
    // Body centre 0.52 m up; shoulder at (0.292, 0, 0.188) from it.
    let (sx, sz) = (0.292, 0.52 + 0.188);
    let (upper, fore_x, fore_z, tool) = (0.3385, 0.4033, 0.075, 0.19557);
    let (c9, s9) = (9f64.to_radians().cos(), 9f64.to_radians().sin());

    // Zero: arm straight forward, camera pitched up 9 degrees.
    let tip = assert_pos(
        &robot,
        &[0.0; 6],
        [sx + upper + fore_x + tool, 0.0, sz + fore_z],
    );
    assert!((gaze(&tip) - Vec3::new(c9, 0.0, s9)).norm() < 1e-4);
    // Optical x is the image right: -y of the base when looking forward.
    assert!((tip.rotation * Vec3::x() - Vec3::new(0.0, -1.0, 0.0)).norm() < 1e-4);

    // Shoulder yaw +90°: the arm swings to the left (+y).
    assert_pos(
        &robot,
        &[FRAC_PI_2, 0.0, 0.0, 0.0, 0.0, 0.0],
        [sx, upper + fore_x + tool, sz + fore_z],
    );

    // Shoulder pitch −90°: the arm points straight up; the forearm's z offset
    // now points backward.
    let tip = assert_pos(
        &robot,
        &[0.0, -FRAC_PI_2, 0.0, 0.0, 0.0, 0.0],
        [sx - fore_z, 0.0, sz + upper + fore_x + tool],
    );
    assert!((gaze(&tip) - Vec3::new(-s9, 0.0, c9)).norm() < 1e-4);

    // Elbow +90°: the forearm points down.
    assert_pos(
        &robot,
        &[0.0, 0.0, FRAC_PI_2, 0.0, 0.0, 0.0],
        [sx + upper + fore_z, 0.0, sz - fore_x - tool],
    );

    // Elbow roll +90° then wrist pitch +90°: the hand points left.
    assert_pos(
        &robot,
        &[0.0, 0.0, 0.0, FRAC_PI_2, FRAC_PI_2, 0.0],
        [sx + upper + fore_x, tool, sz + fore_z],
    );

    // Wrist roll spins the camera about its own gaze: position and gaze stay.
    let a = robot.chain.fk(&q(&[0.3, -0.5, 1.0, 0.2, -0.4, 0.0]));
    let b = robot.chain.fk(&q(&[0.3, -0.5, 1.0, 0.2, -0.4, 1.0]));
    assert!((a.translation.vector - b.translation.vector).norm() < 1e-9);
    assert!((a.rotation * Vec3::x() - b.rotation * Vec3::x()).norm() > 0.5);
}

#[test]
fn spot_named_poses_are_within_limits() {
    let robot = spot();
    for name in ["stow", "ready"] {
        let p = robot.pose(name).unwrap_or_else(|| panic!("no pose {name}"));
        assert!(robot.within_limits(&p), "{name}");
    }
    // Ready looks level and forward from in front of the body.
    let tip = robot
        .chain
        .fk(&robot.pose("ready").unwrap_or(JointVec::zeros(6)));
    assert!(gaze(&tip).x > 0.95 && tip.translation.vector.x > 0.55);
}

fn dh(theta: f64, d: f64, a: f64, alpha: f64) -> Iso3 {
    let rz = Iso3::from_parts(
        nalgebra::Translation3::new(0.0, 0.0, d),
        UnitQuat::from_euler_angles(0.0, 0.0, theta),
    );
    let rx = Iso3::from_parts(
        nalgebra::Translation3::new(a, 0.0, 0.0),
        UnitQuat::from_euler_angles(alpha, 0.0, 0.0),
    );
    rz * rx
}

#[test]
fn ur5e_fk_matches_its_dh_parameters() {
    let robot = ur5e();
    let d = [0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996];
    let a = [0.0, -0.425, -0.3922, 0.0, 0.0, 0.0];
    let alpha = [FRAC_PI_2, 0.0, 0.0, FRAC_PI_2, -FRAC_PI_2, 0.0];
    let camera = Iso3::translation(0.0, 0.0, 0.03);
    for config in [
        [0.0; 6],
        [0.3, -1.2, 1.4, -0.7, 0.9, 2.0],
        [-2.0, -0.3, -1.9, 2.5, -1.0, -3.0],
        [PI, -FRAC_PI_2, FRAC_PI_2, 0.0, FRAC_PI_2, 0.0],
    ] {
        let mut t = Iso3::identity();
        for i in 0..6 {
            t *= dh(config[i], d[i], a[i], alpha[i]);
        }
        t *= camera;
        let fk = robot.chain.fk(&q(&config));
        assert!(
            (fk.translation.vector - t.translation.vector).norm() < 1e-9,
            "{config:?}"
        );
        assert!(
            angle_between(&fk.rotation, &t.rotation) < 1e-9,
            "{config:?}"
        );
    }
    // The well-known zero pose of the flange.
    let zero = robot.chain.fk(&q(&[0.0; 6])) * Iso3::translation(0.0, 0.0, -0.03);
    assert!((zero.translation.vector - Vec3::new(-0.8172, -0.2329, 0.0628)).norm() < 1e-9);
}

#[test]
fn jacobian_matches_finite_differences() {
    for robot in [spot(), ur5e()] {
        let q0 = q(&[0.2, -0.8, 1.3, 0.4, -0.6, 0.5]);
        let (tip, jac) = robot.chain.jacobian(&q0);
        let h = 1e-6;
        for i in 0..robot.dof() {
            let mut qh = q0;
            qh[i] += h;
            let t2 = robot.chain.fk(&qh);
            let dv = (t2.translation.vector - tip.translation.vector) / h;
            let dw = (t2.rotation * tip.rotation.inverse()).scaled_axis() / h;
            let col = jac.cols[i];
            assert!(
                (dv - Vec3::new(col[0], col[1], col[2])).norm() < 1e-4,
                "joint {i} linear"
            );
            assert!(
                (dw - Vec3::new(col[3], col[4], col[5])).norm() < 1e-4,
                "joint {i} angular"
            );
        }
    }
}

fn in_limit_config(robot: &Robot) -> impl Strategy<Value = Vec<f64>> + use<> {
    let ranges: Vec<(f64, f64)> = robot
        .limits
        .iter()
        .map(|l| {
            let (lo, hi) = (l.lower.max(-PI), l.upper.min(PI));
            let m = 0.02 * (hi - lo);
            (lo + m, hi - m)
        })
        .collect();
    ranges
        .into_iter()
        .map(|(lo, hi)| lo..hi)
        .collect::<Vec<_>>()
}

fn round_trip(robot: &Robot, config: &[f64], offsets: &[f64]) -> Result<(), TestCaseError> {
    let q_true = q(config);
    let target = robot.chain.fk(&q_true);
    let mut seed = q_true;
    for (i, o) in offsets.iter().enumerate() {
        seed[i] = robot.limits[i].clamp(seed[i] + o);
    }
    let sol = robot.ik().solve(&target, &seed, &IkParams::default());
    let sol = match sol {
        Ok(s) => s,
        Err(e) => {
            return Err(TestCaseError::fail(format!(
                "q {config:?} seed {:?}: {e}",
                seed.as_slice()
            )));
        }
    };
    prop_assert!(robot.within_limits(&sol.q));
    let reached = robot.chain.fk(&sol.q);
    let dp = (reached.translation.vector - target.translation.vector).norm();
    let dr = angle_between(&reached.rotation, &target.rotation);
    prop_assert!(dp < 1e-3, "position error {dp} m");
    prop_assert!(dr < 0.5f64.to_radians(), "orientation error {dr} rad");
    Ok(())
}

proptest! {
    #![proptest_config(config(300, 11))]

    #[test]
    fn spot_fk_ik_fk_round_trip(
        config in in_limit_config(&spot()),
        offsets in prop::collection::vec(-0.15f64..0.15, 6),
    ) {
        round_trip(&spot(), &config, &offsets)?;
    }

    #[test]
    fn ur5e_fk_ik_fk_round_trip(
        config in in_limit_config(&ur5e()),
        offsets in prop::collection::vec(-0.15f64..0.15, 6),
    ) {
        round_trip(&ur5e(), &config, &offsets)?;
    }
}

#[test]
fn ik_on_a_target_beyond_reach_is_unreachable() {
    let robot = spot();
    let seed = robot.pose("ready").unwrap_or(JointVec::zeros(6));
    let far = Iso3::translation(3.0, 0.5, 0.8);
    match robot.ik().solve(&far, &seed, &IkParams::default()) {
        Err(IkError::Unreachable {
            distance_m,
            reach_m,
        }) => {
            assert!(distance_m > reach_m);
            assert!((reach_m - robot.chain.reach_bound_m()).abs() < 1e-12);
        }
        other => panic!("expected Unreachable, got {other:?}"),
    }
}

#[test]
fn ik_on_an_impossible_target_within_reach_does_not_converge() {
    let robot = spot();
    let seed = robot.pose("ready").unwrap_or(JointVec::zeros(6));
    // At the shoulder itself, looking straight down: no configuration puts
    // the camera there.
    let root = robot.chain.root_position();
    let target = Iso3::from_parts(
        nalgebra::Translation3::from(root),
        UnitQuat::from_euler_angles(PI, 0.0, 0.0),
    );
    // The cap is honoured, and the solver really iterates up to it: with
    // a larger cap it works longer before giving up (a solver that quit at
    // once, or ignored the cap, fails one of these).
    let mut used = Vec::new();
    for cap in [12, 60] {
        let params = IkParams {
            max_iterations: cap,
            ..IkParams::default()
        };
        match robot.ik().solve(&target, &seed, &params) {
            Err(IkError::NotConverged {
                iterations,
                residual_m,
                residual_rad,
            }) => {
                assert!(
                    iterations <= cap,
                    "{iterations} iterations past the cap {cap}"
                );
                // Far from the target: it did not converge, it says by how much.
                assert!(
                    residual_m > 100.0 * params.tol_position_m || residual_rad > 0.1,
                    "residual {residual_m} m, {residual_rad} rad"
                );
                used.push(iterations);
            }
            other => panic!("cap {cap}: expected NotConverged, got {other:?}"),
        }
    }
    assert!(used[0] >= 8, "gave up after {} iterations", used[0]);
    assert!(
        used[1] > used[0],
        "iterations with caps 12 and 60: {used:?}"
    );
}

#[test]
fn ik_rejects_bad_seeds_and_targets() {
    let robot = spot();
    let target = robot.chain.fk(&JointVec::zeros(6));
    let short = JointVec::zeros(5);
    assert!(matches!(
        robot.ik().solve(&target, &short, &IkParams::default()),
        Err(IkError::DofMismatch {
            expected: 6,
            got: 5
        })
    ));
    let mut nan = JointVec::zeros(6);
    nan[2] = f64::NAN;
    assert_eq!(
        robot.ik().solve(&target, &nan, &IkParams::default()),
        Err(IkError::NonFinite)
    );
}

#[test]
fn ik_result_stays_within_joint_limits_when_the_seed_is_outside() {
    let robot = spot();
    let target = robot
        .chain
        .fk(&robot.pose("ready").unwrap_or(JointVec::zeros(6)));
    // el0 below its lower limit of 0.
    let seed = q(&[0.0, -1.0, -0.5, 0.0, -0.9, 0.0]);
    let sol = robot.ik().solve(&target, &seed, &IkParams::default());
    let sol = sol.unwrap_or_else(|e| panic!("{e}"));
    assert!(robot.within_limits(&sol.q));
}
