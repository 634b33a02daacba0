//! The motion to a pass-through view (`lhvp_exec::pass`), on the built-in
//! Spot arm: the pass velocity is under the blur limit and along the move,
//! the trajectory passes the view at the time asked and stays under the
//! limit to rest, and the soonest motion is taken when none is in time.

use lhvp_exec::pass::{pass_joint_speed, pass_velocity, plan_view_motion, within_blur_limit};
use lhvp_kin::JointVec;
use lhvp_motion::{MotionGenerator, SampledTrajectory, Setpoint};
use lhvp_plan::PassThrough;

const DT: f64 = 0.002;
const LIMIT: PassThrough = PassThrough {
    max_speed_mps: 0.2,
    max_rate_radps: 0.5,
};

fn robot() -> lhvp_kin::Robot {
    lhvp_io::load_robot(None)
        .unwrap_or_else(|e| panic!("{e}"))
        .robot
}

fn moved(q: &JointVec, by: &[f64]) -> JointVec {
    let mut t = *q;
    for (i, d) in by.iter().enumerate() {
        t[i] += d;
    }
    t
}

/// A pass from the ready pose to a view a small move away, 1.8 s after
/// the start: the generator, the start, the view and the trajectory.
fn a_pass(robot: &lhvp_kin::Robot) -> (MotionGenerator, Setpoint, JointVec, SampledTrajectory) {
    let mut motion = MotionGenerator::new(&robot.limits);
    let mut out = SampledTrajectory::with_capacity(DT, 10.0);
    let from = Setpoint::at_rest(robot.pose("ready").unwrap_or_else(|| panic!("ready")));
    let target = moved(&from.q, &[0.3, -0.2, 0.2, 0.1, 0.2, -0.2]);
    let passes = plan_view_motion(
        &mut motion,
        robot,
        Some(&LIMIT),
        &from,
        &target,
        1.8,
        &mut out,
    )
    .unwrap_or_else(|e| panic!("{e}"));
    assert!(passes && out.passes_through());
    (motion, from, target, out)
}

#[test]
fn the_pass_velocity_follows_the_move_under_the_blur_limit() {
    let robot = robot();
    let from = robot.pose("ready").unwrap_or_else(|| panic!("ready"));
    let t_s = 1.5;
    // Each joint's share of its pass speed, over its need (its move
    // against what a stop at the view reaches in t_s): one scale for all.
    let scale_of = |v: &JointVec, target: &JointVec, limit: &PassThrough| {
        let scales: Vec<f64> = (0..6)
            .filter(|&i| target[i] != from[i])
            .map(|i| {
                let dy = &robot.limits[i].dynamics;
                let rest = lhvp_kin::jerk_reach_rad(
                    dy.max_velocity,
                    dy.max_acceleration,
                    dy.max_jerk,
                    t_s,
                );
                let need = ((target[i] - from[i]).abs() / rest).min(1.0);
                v[i].abs() / (need * pass_joint_speed(&robot, limit, i, dy.max_velocity))
            })
            .collect();
        for s in &scales {
            assert!((s - scales[0]).abs() < 1e-9, "{scales:?}");
        }
        scales[0]
    };
    // A small move: every joint at its share of its need, under the limit.
    let small = moved(&from, &[0.4, -0.2, 0.3, 0.0, 0.2, -0.3]);
    let v = pass_velocity(&robot, &LIMIT, &from, &small, t_s).unwrap_or_else(|| panic!("none"));
    assert!((scale_of(&v, &small, &LIMIT) - 1.0).abs() < 1e-9);
    for i in 0..6 {
        let d = small[i] - from[i];
        assert!(v[i] * d >= 0.0, "joint {i} moves against its move");
        assert_eq!(v[i] == 0.0, d == 0.0, "joint {i}");
    }
    let (lin, ang) = robot.chain.tip_speed(&small, &v);
    assert!(lin <= 0.9 * LIMIT.max_speed_mps && ang <= 0.9 * LIMIT.max_rate_radps);
    // Large moves under the rate limit or the speed limit alone, in every
    // direction: where the joints together would pass 90 % of it, all are
    // scaled down to it.
    for (limit, rate_bound) in [
        (
            PassThrough {
                max_speed_mps: 10.0,
                max_rate_radps: 0.5,
            },
            true,
        ),
        (
            PassThrough {
                max_speed_mps: 0.05,
                max_rate_radps: 20.0,
            },
            false,
        ),
    ] {
        let mut scaled = 0;
        for signs in 0..64u32 {
            let by: Vec<f64> = (0..6)
                .map(|i| if signs >> i & 1 == 1 { 0.8 } else { -0.8 })
                .collect();
            let large = moved(&from, &by);
            if !robot.within_limits(&large) {
                continue;
            }
            let v =
                pass_velocity(&robot, &limit, &from, &large, t_s).unwrap_or_else(|| panic!("none"));
            let (lin, ang) = robot.chain.tip_speed(&large, &v);
            let (got, bound) = if rate_bound {
                (ang, limit.max_rate_radps)
            } else {
                (lin, limit.max_speed_mps)
            };
            assert!(got <= 0.9 * bound + 1e-9, "{got}");
            if scale_of(&v, &large, &limit) < 1.0 - 1e-9 {
                assert!((got - 0.9 * bound).abs() < 1e-9, "{got}");
                scaled += 1;
            }
        }
        assert!(scaled > 0, "no move reached the limit {limit:?}");
    }
    // With no time, every moving joint needs all of its pass speed; one
    // that does not move gets none.
    let some = moved(&from, &[0.4, 0.0, 0.3, 0.0, 0.0, 0.0]);
    let v = pass_velocity(&robot, &LIMIT, &from, &some, 0.0).unwrap_or_else(|| panic!("none"));
    for i in [1, 3, 4, 5] {
        assert_eq!(v[i], 0.0, "joint {i}");
    }
    for i in [0, 2] {
        let full = pass_joint_speed(&robot, &LIMIT, i, robot.limits[i].dynamics.max_velocity);
        assert!(
            (v[i] - full).abs() < 1e-12,
            "joint {i}: {} against {full}",
            v[i]
        );
    }
    // No move, no pass velocity.
    assert_eq!(pass_velocity(&robot, &LIMIT, &from, &from, t_s), None);
}

#[test]
fn a_joints_pass_speed_is_its_share_of_the_blur_limit_at_its_lever() {
    let robot = robot();
    let w = robot.limits[0].dynamics.max_velocity;
    let v = pass_joint_speed(&robot, &LIMIT, 0, w);
    let lever = robot.chain.lever_bound_m(0);
    assert!(lever > 0.5, "{lever}");
    let expected = 0.5 * w.min(LIMIT.max_rate_radps).min(LIMIT.max_speed_mps / lever);
    assert!((v - expected).abs() < 1e-12, "{v} against {expected}");
    // The last wrist joint has the shortest lever: the rate bounds it.
    let last = robot.limits.len() - 1;
    let w = robot.limits[last].dynamics.max_velocity;
    assert!(pass_joint_speed(&robot, &LIMIT, last, w) > v);
}

#[test]
fn a_pass_through_is_planned_when_it_fits_and_a_stop_at_the_view_when_not() {
    let robot = robot();
    // Time to spare: a pass at the time asked, under the limit to rest.
    let (mut motion, from, target, mut out) = a_pass(&robot);
    assert_eq!(out.pass_index(), (1.8 / DT).ceil() as usize);
    assert!(within_blur_limit(&robot.chain, &LIMIT, &out));
    let at = out.samples()[out.pass_index()];
    assert!(at.q.max_abs_diff(&target) < 1e-3, "{:?}", at.q);
    assert!(at.qd.as_slice().iter().any(|v| v.abs() > 1e-3));
    // Without a limit: to rest at the view.
    let passes = plan_view_motion(&mut motion, &robot, None, &from, &target, 1.8, &mut out)
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(!passes && !out.passes_through());
    let rest_s = out.duration_s();
    // Asked for sooner than any motion gets there: the soonest of the two,
    // which is a pass (it need not slow down before the view).
    let passes = plan_view_motion(
        &mut motion,
        &robot,
        Some(&LIMIT),
        &from,
        &target,
        0.5 * rest_s,
        &mut out,
    )
    .unwrap_or_else(|e| panic!("{e}"));
    assert!(passes, "the soonest is a pass");
    let pass_s = out.pass_index() as f64 * DT;
    assert!(pass_s < rest_s + DT, "{pass_s} s against {rest_s} s");
    assert!(pass_s > 0.5 * rest_s);
    // The soonest of the speeds tried (the pass velocity, then 0.6 and 0.36
    // of it), each asked for at once.
    let v0 = pass_velocity(&robot, &LIMIT, &from.q, &target, 0.5 * rest_s)
        .unwrap_or_else(|| panic!("none"));
    let mut scratch = SampledTrajectory::with_capacity(DT, 10.0);
    let soonest = [1.0, 0.6, 0.36]
        .iter()
        .map(|k| {
            let mut v = v0;
            for i in 0..6 {
                v[i] *= k;
            }
            match motion.plan_pass_into(&from, &target, &v, 1e-3, &mut scratch) {
                Err(lhvp_motion::MotionError::PassLate { duration_s, .. }) => duration_s,
                other => panic!("{other:?}"),
            }
        })
        .fold(f64::INFINITY, f64::min);
    assert_eq!(
        out.pass_index(),
        (soonest / DT).ceil() as usize,
        "{soonest}"
    );
}

#[test]
fn the_blur_check_is_from_the_view_to_rest() {
    let robot = robot();
    let (_, _, _, out) = a_pass(&robot);
    assert!(within_blur_limit(&robot.chain, &LIMIT, &out));
    // The fastest the camera moves from the view to rest, by the same
    // speeds: a limit just under it is broken, one at it is kept.
    let (lin, ang) = out.samples()[out.pass_index()..]
        .iter()
        .map(|s| robot.chain.tip_speed(&s.q, &s.qd))
        .fold((0.0f64, 0.0f64), |a, b| (a.0.max(b.0), a.1.max(b.1)));
    assert!(lin > 0.01 && ang > 0.01, "{lin} {ang}");
    let at = PassThrough {
        max_speed_mps: lin,
        max_rate_radps: ang,
    };
    assert!(within_blur_limit(&robot.chain, &at, &out));
    for under in [
        PassThrough {
            max_speed_mps: 0.99 * lin,
            ..at
        },
        PassThrough {
            max_rate_radps: 0.99 * ang,
            ..at
        },
    ] {
        assert!(!within_blur_limit(&robot.chain, &under, &out), "{under:?}");
    }
    // Before the view it is not checked: the approach is faster.
    let before = &out.samples()[out.pass_index() / 2];
    let (b_lin, b_ang) = robot.chain.tip_speed(&before.q, &before.qd);
    assert!(b_lin > lin || b_ang > ang, "{b_lin} {b_ang}");
}

/// The shoulder moving fast toward a view `d` rad ahead: a stop at the
/// view overshoots it and comes back; a pass must overshoot, come back
/// past it, and turn again to pass it going forward.
fn toward_just_ahead(robot: &lhvp_kin::Robot, d: f64) -> (Setpoint, JointVec) {
    let mut from = Setpoint::at_rest(robot.pose("ready").unwrap_or_else(|| panic!("ready")));
    from.qd[0] = 0.8;
    let target = moved(&from.q, &[d, 0.0, 0.0, 0.0, 0.0, 0.0]);
    (from, target)
}

#[test]
fn a_stop_at_the_view_is_taken_when_it_is_in_time_and_no_pass_is() {
    let robot = robot();
    let mut motion = MotionGenerator::new(&robot.limits);
    let mut out = SampledTrajectory::with_capacity(DT, 10.0);
    let (from, target) = toward_just_ahead(&robot, 0.05);
    motion
        .plan_into(&from, &target, &mut out)
        .unwrap_or_else(|e| panic!("{e}"));
    let rest_s = out.duration_s();
    // No pass is in time.
    let mut scratch = SampledTrajectory::with_capacity(DT, 10.0);
    let v =
        pass_velocity(&robot, &LIMIT, &from.q, &target, rest_s).unwrap_or_else(|| panic!("none"));
    let r = motion.plan_pass_into(&from, &target, &v, rest_s, &mut scratch);
    assert!(
        matches!(r, Err(lhvp_motion::MotionError::PassLate { .. })),
        "{r:?}"
    );
    let passes = plan_view_motion(
        &mut motion,
        &robot,
        Some(&LIMIT),
        &from,
        &target,
        rest_s,
        &mut out,
    )
    .unwrap_or_else(|e| panic!("{e}"));
    assert!(!passes);
    assert_eq!(out.duration_s(), rest_s);
}

#[test]
fn a_slower_pass_is_tried_when_the_first_is_not_in_time() {
    let robot = robot();
    let mut motion = MotionGenerator::new(&robot.limits);
    let mut scratch = SampledTrajectory::with_capacity(DT, 10.0);
    // The faster the pass, the later.
    let (from, target) = toward_just_ahead(&robot, 0.2);
    let soonest =
        |motion: &mut MotionGenerator, scratch: &mut SampledTrajectory, v: &JointVec| match motion
            .plan_pass_into(&from, &target, v, 1e-3, scratch)
        {
            Err(lhvp_motion::MotionError::PassLate { duration_s, .. }) => duration_s,
            other => panic!("{other:?}"),
        };
    // Asked for just after the second speed's soonest (the speeds depend on
    // the time asked: found by iterating), the first is late.
    let mut at = 1.0;
    let mut v = JointVec::zeros(6);
    for _ in 0..8 {
        v = pass_velocity(&robot, &LIMIT, &from.q, &target, at).unwrap_or_else(|| panic!());
        let mut slower = v;
        slower[0] *= 0.6;
        at = soonest(&mut motion, &mut scratch, &slower) + 0.5 * DT;
    }
    let again = pass_velocity(&robot, &LIMIT, &from.q, &target, at).unwrap_or_else(|| panic!());
    assert!(
        (again[0] - v[0]).abs() < 1e-6 * v[0],
        "{again:?} against {v:?}"
    );
    assert!(soonest(&mut motion, &mut scratch, &v) > at + DT);
    let mut out = SampledTrajectory::with_capacity(DT, 10.0);
    let passes = plan_view_motion(
        &mut motion,
        &robot,
        Some(&LIMIT),
        &from,
        &target,
        at,
        &mut out,
    )
    .unwrap_or_else(|e| panic!("{e}"));
    assert!(passes);
    assert_eq!(out.pass_index(), (at / DT).ceil() as usize);
    let qd = out.samples()[out.pass_index()].qd[0];
    assert!(
        (qd - 0.6 * v[0]).abs() < 0.02 * v[0],
        "{qd} against {}",
        0.6 * v[0]
    );
}
