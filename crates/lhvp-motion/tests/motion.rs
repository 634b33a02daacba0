//! Ruckig trajectories through lhvp-motion, judged by the tests' own
//! setpoint check (`tests/support/setpoint_check.rs`, which shares no code
//! with this crate), and by the crate's `SetpointChecker` beside it.

use lhvp_kin::{JointDynamics, JointLimits, JointVec};
use lhvp_motion::{
    Limit, MotionError, MotionGenerator, SampledTrajectory, Setpoint, SetpointChecker,
};
use proptest::prelude::*;

#[path = "../../../tests/support/proptest_config.rs"]
mod proptest_config;
use proptest_config::config;

#[path = "../../../tests/support/setpoint_check.rs"]
mod setpoint_check;

const DT: f64 = 0.002;

fn limits() -> Vec<JointLimits> {
    let d = |v: f64, a: f64, j: f64| JointDynamics {
        max_velocity: v,
        max_acceleration: a,
        max_jerk: j,
    };
    vec![
        JointLimits {
            lower: -2.6,
            upper: 3.1,
            dynamics: d(1.0, 2.0, 10.0),
        },
        JointLimits {
            lower: -3.1,
            upper: 0.5,
            dynamics: d(1.0, 2.0, 10.0),
        },
        JointLimits {
            lower: 0.0,
            upper: 3.1,
            dynamics: d(1.0, 2.0, 10.0),
        },
        JointLimits {
            lower: -2.7,
            upper: 2.7,
            dynamics: d(1.5, 3.0, 15.0),
        },
        JointLimits {
            lower: -1.8,
            upper: 1.8,
            dynamics: d(1.5, 3.0, 15.0),
        },
        JointLimits {
            lower: -2.8,
            upper: 2.8,
            dynamics: d(1.5, 3.0, 15.0),
        },
    ]
}

fn q(v: &[f64]) -> JointVec {
    JointVec::from_slice(v).unwrap_or_else(|| panic!("too many joints"))
}

/// `limits()` as the independent check takes them.
fn own_limits(l: &[JointLimits]) -> Vec<setpoint_check::Lim> {
    l.iter()
        .map(|l| setpoint_check::Lim {
            lower: l.lower,
            upper: l.upper,
            v: l.dynamics.max_velocity,
            a: l.dynamics.max_acceleration,
            j: l.dynamics.max_jerk,
        })
        .collect()
}

/// A setpoint as the independent check's sample at time `t_s`.
fn sample(t_s: f64, s: &Setpoint) -> setpoint_check::Sample {
    setpoint_check::Sample {
        t_s,
        q: s.q.as_slice().to_vec(),
        qd: s.qd.as_slice().to_vec(),
        qdd: s.qdd.as_slice().to_vec(),
    }
}

/// The first break of a stream that starts at `from` (the state the
/// motion was planned from) and goes on with every sample of `traj` but
/// its first (which must be `from`): by the independent check first, then
/// by the crate's checker.
fn check_stream(l: &[JointLimits], from: &Setpoint, rest: &[Setpoint]) -> Option<String> {
    let stream: Vec<setpoint_check::Sample> = std::iter::once(sample(0.0, from))
        .chain(
            rest.iter()
                .enumerate()
                .map(|(k, s)| sample((k + 1) as f64 * DT, s)),
        )
        .collect();
    if let Some(b) = setpoint_check::check(&stream, &own_limits(l), 0.01, 1e-12).first() {
        return Some(format!("independent check: {b:?}"));
    }
    let mut checker = SetpointChecker::new(l, DT, 0.01);
    std::iter::once(from)
        .chain(rest)
        .find_map(|s| checker.check(s))
        .map(|v| format!("crate checker: {v:?}"))
}

fn check_all(traj: &SampledTrajectory, from: &Setpoint) -> Option<String> {
    // The stream continues from the state it starts at.
    assert_eq!(traj.samples().first().map(|s| s.q), Some(from.q));
    check_stream(&limits(), from, &traj.samples()[1..])
}

#[test]
fn point_to_point_motion_meets_every_limit_and_arrives_together() {
    let mut g = MotionGenerator::new(&limits());
    let mut out = SampledTrajectory::with_capacity(DT, 20.0);
    let cap = out.capacity();
    let from = Setpoint::at_rest(q(&[0.0, -1.0, 1.9, 0.0, -0.9, 0.0]));
    let target = q(&[0.8, -0.4, 1.2, 0.6, 0.3, -1.0]);
    g.plan_into(&from, &target, &mut out)
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(out.capacity(), cap, "sampling must not reallocate");
    assert_eq!(out.samples()[0].q, from.q);
    let last = out.at(usize::MAX).unwrap_or_else(|| panic!("empty"));
    assert!(last.q.max_abs_diff(&target) < 1e-9);
    assert!(last.qd.as_slice().iter().all(|v| v.abs() < 1e-9));
    assert!(
        check_all(&out, &from).is_none(),
        "{:?}",
        check_all(&out, &from)
    );
    // Time synchronization: every joint still moves until near the end.
    let before_end = &out.samples()[out.len() - 3];
    assert!(
        (0..6)
            .filter(|&i| (target[i] - from.q[i]).abs() > 0.1)
            .all(|i| before_end.qd[i].abs() > 1e-6)
    );
    // Longest joint move 1.0 rad at 1 rad/s: at least a second.
    assert!(
        out.duration_s() > 1.0 && out.duration_s() < 3.0,
        "{}",
        out.duration_s()
    );
}

#[test]
fn a_stop_brings_a_moving_arm_to_rest_within_limits() {
    let mut g = MotionGenerator::new(&limits());
    let mut out = SampledTrajectory::with_capacity(DT, 10.0);
    let mut from = Setpoint::at_rest(q(&[0.0, -1.0, 1.9, 0.0, -0.9, 0.0]));
    from.qd = q(&[0.9, -0.5, 0.3, 1.2, -1.0, 0.4]);
    from.qdd = q(&[1.0, 0.5, -0.5, 2.0, 0.0, -1.0]);
    g.stop_into(&from, &mut out)
        .unwrap_or_else(|e| panic!("{e}"));
    let last = out.at(usize::MAX).unwrap_or_else(|| panic!("empty"));
    assert!(
        last.qd.as_slice().iter().all(|v| v.abs() < 1e-9),
        "{:?}",
        last.qd
    );
    assert!(
        check_all(&out, &from).is_none(),
        "{:?}",
        check_all(&out, &from)
    );
}

#[test]
fn bad_requests_are_refused_and_leave_no_plan() {
    let mut g = MotionGenerator::new(&limits());
    let mut out = SampledTrajectory::with_capacity(DT, 10.0);
    let from = Setpoint::at_rest(q(&[0.0, -1.0, 1.9, 0.0, -0.9, 0.0]));
    // Outside the limits.
    let r = g.plan_into(&from, &q(&[0.0, -1.0, 3.5, 0.0, -0.9, 0.0]), &mut out);
    assert!(
        matches!(r, Err(MotionError::TargetOutsideLimits { joint: 2, .. })),
        "{r:?}"
    );
    // Wrong length and NaN.
    assert!(matches!(
        g.plan_into(&from, &q(&[0.0; 5]), &mut out),
        Err(MotionError::DofMismatch {
            expected: 6,
            got: 5
        })
    ));
    let mut bad = from;
    bad.qd[1] = f64::NAN;
    assert_eq!(
        g.plan_into(&bad, &from.q, &mut out),
        Err(MotionError::NonFinite)
    );
    // Heading into the upper limit at full speed: the stop overshoots it, and
    // Ruckig (which ignores position limits) would plan it; we refuse.
    let mut fast = Setpoint::at_rest(q(&[0.0, 0.45, 1.9, 0.0, -0.9, 0.0]));
    fast.qd[1] = 1.0;
    let r = g.plan_into(&fast, &fast.q, &mut out);
    assert!(
        matches!(r, Err(MotionError::PathOutsideLimits { joint: 1, .. })),
        "{r:?}"
    );
    assert!(out.is_empty());
    // Too long for the buffer.
    let mut short = SampledTrajectory::with_capacity(DT, 0.5);
    let r = g.plan_into(&from, &q(&[2.0, -1.0, 1.9, 0.0, -0.9, 0.0]), &mut short);
    assert!(matches!(r, Err(MotionError::TooLong { .. })), "{r:?}");
}

#[test]
fn the_checker_catches_each_kind_of_violation() {
    let l = limits();
    let base = Setpoint::at_rest(q(&[0.0, -1.0, 1.9, 0.0, -0.9, 0.0]));
    type Edit = Box<dyn Fn(&mut Setpoint)>;
    let cases: Vec<(Edit, Limit)> = vec![
        (Box::new(|s: &mut Setpoint| s.q[2] = 3.2), Limit::Position),
        (Box::new(|s: &mut Setpoint| s.qd[0] = 1.2), Limit::Velocity),
        (
            Box::new(|s: &mut Setpoint| s.qdd[3] = 3.5),
            Limit::Acceleration,
        ),
        // Acceleration within limits but switched on in one period: jerk 1000 rad/s³.
        (Box::new(|s: &mut Setpoint| s.qdd[0] = 2.0), Limit::Jerk),
        // Reported at rest but jumped 0.01 rad in 2 ms: 5 rad/s.
        (Box::new(|s: &mut Setpoint| s.q[4] += 0.01), Limit::Velocity),
        (
            Box::new(|s: &mut Setpoint| s.qd[5] = f64::INFINITY),
            Limit::Malformed,
        ),
    ];
    for (edit, want) in cases {
        let mut c = SetpointChecker::new(&l, DT, 0.01);
        assert!(c.check(&base).is_none());
        let mut s = base;
        edit(&mut s);
        let v = c.check(&s);
        assert_eq!(v.map(|v| v.limit), Some(want), "{v:?}");
        assert_eq!(v.map(|v| v.index), Some(1));
    }
}

/// Distance a joint moving at `v` (at zero acceleration) needs to stop
/// with jerk `j` and acceleration `a`: the symmetric S-curve stop, whose
/// mean speed is v/2 over T = v/a + a/j (or 2·sqrt(v/j) when it never
/// reaches a).
fn stop_distance(v: f64, a: f64, j: f64) -> f64 {
    let v = v.abs();
    let t = if v >= a * a / j {
        v / a + a / j
    } else {
        2.0 * (v / j).sqrt()
    };
    0.5 * v * t
}

#[test]
fn every_planned_motion_passes_the_checker() {
    use proptest::test_runner::TestRunner;
    let planned = std::cell::Cell::new(0u32);
    let refused = std::cell::Cell::new(0u32);
    let strategy = (
        prop::collection::vec(0.1f64..0.9, 6),
        prop::collection::vec(0.1f64..0.9, 6),
        prop::collection::vec(-0.5f64..0.5, 6),
    );
    let cfg = config(64, 12);
    let cases = cfg.cases;
    let result = TestRunner::new(cfg).run(&strategy, |(start, goal, vel)| {
        let l = limits();
        let lerp = |i: usize, t: f64| l[i].lower + t * (l[i].upper - l[i].lower);
        let mut from = Setpoint::at_rest(JointVec::zeros(6));
        let mut target = JointVec::zeros(6);
        for i in 0..6 {
            from.q[i] = lerp(i, start[i]);
            from.qd[i] = vel[i] * l[i].dynamics.max_velocity;
            target[i] = lerp(i, goal[i]);
        }
        let mut g = MotionGenerator::new(&l);
        let mut out = SampledTrajectory::with_capacity(DT, 30.0);
        match g.plan_into(&from, &target, &mut out) {
            Ok(()) => {
                prop_assert!(
                    check_all(&out, &from).is_none(),
                    "{:?}",
                    check_all(&out, &from)
                );
                prop_assert!(
                    out.at(usize::MAX)
                        .is_some_and(|s| s.q.max_abs_diff(&target) < 1e-6)
                );
                planned.set(planned.get() + 1);
            }
            // Only a start that cannot stop before a limit may be refused:
            // the refused joint, braking as hard as its limits allow, ends
            // beyond the limit it is moving towards.
            Err(MotionError::PathOutsideLimits { joint, .. }) => {
                let (d, v) = (&l[joint].dynamics, from.qd[joint]);
                let end =
                    from.q[joint] + v.signum() * stop_distance(v, d.max_acceleration, d.max_jerk);
                prop_assert!(
                    !l[joint].contains(end),
                    "joint {} refused, but it stops at {} inside [{}, {}]",
                    joint,
                    end,
                    l[joint].lower,
                    l[joint].upper
                );
                refused.set(refused.get() + 1);
            }
            Err(e) => prop_assert!(false, "{e}"),
        }
        Ok(())
    });
    if let Err(e) = result {
        panic!("{e}");
    }
    // The property was exercised: most random motions are planned.
    assert_eq!(planned.get() + refused.get(), cases);
    assert!(
        planned.get() >= cases * 3 / 4,
        "{} planned, {} refused of {cases}",
        planned.get(),
        refused.get()
    );
}

proptest! {
    #![proptest_config(config(128, 13))]

    #[test]
    fn the_brake_stops_any_state_within_the_limits(
        vel in prop::collection::vec(-1.0f64..1.0, 6),
        acc in prop::collection::vec(-1.0f64..1.0, 6),
    ) {
        let l = limits();
        let mut sp = Setpoint::at_rest(q(&[0.0, -1.0, 1.5, 0.0, 0.0, 0.0]));
        for i in 0..6 {
            sp.qd[i] = vel[i] * l[i].dynamics.max_velocity;
            sp.qdd[i] = acc[i] * l[i].dynamics.max_acceleration;
            // Only states a jerk-limited motion can be in: one accelerating
            // outwards can still level off below the velocity limit.
            let d = &l[i].dynamics;
            if sp.qd[i] * sp.qdd[i] > 0.0 {
                prop_assume!(sp.qd[i].abs() + sp.qdd[i] * sp.qdd[i] / (2.0 * d.max_jerk) <= d.max_velocity);
            }
        }
        let start = sp;
        let mut stream = Vec::new();
        let mut stopped = false;
        for _ in 0..5000 {
            let before = sp;
            stopped = lhvp_motion::Brake::step(&l, &mut sp, DT);
            stream.push(sp);
            for (i, li) in l.iter().enumerate() {
                // Never speeds up by more than one period at full acceleration.
                prop_assert!(sp.qd[i].abs() <= before.qd[i].abs() + li.dynamics.max_acceleration * DT + 1e-9);
            }
            if stopped {
                break;
            }
        }
        prop_assert!(stopped, "not at rest after 10 s: {sp:?}");
        // Every braking step within the limits, by the independent check.
        let broken = check_stream(&l, &start, &stream);
        prop_assert!(broken.is_none(), "{broken:?}");
        prop_assert!(sp.qd.as_slice().iter().all(|v| *v == 0.0));
        // A second stop from rest stays at rest.
        let rest = sp;
        prop_assert!(lhvp_motion::Brake::step(&l, &mut sp, DT));
        prop_assert_eq!(sp, rest);
    }
}

/// The planner's jerk-limited reach bound is what Ruckig really does: a
/// rest-to-rest move of just under the bound fits in the time, one just
/// over it does not.
#[test]
fn the_jerk_reach_bound_matches_ruckig_durations() {
    let cases = [
        (1.0, 2.0, 10.0),
        (1.5, 3.0, 15.0),
        (2.0, 1.0, 50.0),
        (0.5, 4.0, 8.0),
    ];
    for (w, a, j) in cases {
        let l = vec![JointLimits {
            lower: -100.0,
            upper: 100.0,
            dynamics: JointDynamics {
                max_velocity: w,
                max_acceleration: a,
                max_jerk: j,
            },
        }];
        let mut g = MotionGenerator::new(&l);
        let mut out = SampledTrajectory::with_capacity(DT, 60.0);
        for t in [0.3, 0.8, 1.2, 1.6, 2.0, 4.0] {
            let reach = lhvp_kin::jerk_reach_rad(w, a, j, t);
            let from = Setpoint::at_rest(JointVec::zeros(1));
            let duration = |d: f64, g: &mut MotionGenerator, out: &mut SampledTrajectory| {
                g.plan_into(&from, &q(&[d]), out)
                    .unwrap_or_else(|e| panic!("{e}"));
                out.duration_s()
            };
            let under = duration(reach * 0.999, &mut g, &mut out);
            let over = duration(reach * 1.01, &mut g, &mut out);
            assert!(under <= t + 1e-9, "w {w} a {a} j {j} t {t}: {under} s");
            assert!(over > t, "w {w} a {a} j {j} t {t}: {over} s");
        }
    }
}

/// A stream at rest at `q0`, and a checker that has seen it.
fn checker_at_rest() -> (SetpointChecker, Setpoint) {
    let base = Setpoint::at_rest(q(&[0.0, -1.0, 1.9, 0.0, -0.9, 0.0]));
    let mut c = SetpointChecker::new(&limits(), DT, 0.01);
    assert!(c.check(&base).is_none());
    (c, base)
}

/// The largest `x` with `x / DT` not above `bound` (so a change of `x` in
/// one period is exactly at the bound, or one ulp under).
fn at_bound_over_dt(bound: f64) -> f64 {
    let mut x = bound * DT;
    while x / DT > bound {
        x = f64::from_bits(x.to_bits() - 1);
    }
    while f64::from_bits(x.to_bits() + 1) / DT <= bound {
        x = f64::from_bits(x.to_bits() + 1);
    }
    x
}

#[test]
fn the_checker_reports_the_value_and_the_bound_it_broke() {
    let l = limits();
    let k = 1.01;
    // Below the lower limit: the value is the distance past it.
    let (mut c, base) = checker_at_rest();
    let mut s = base;
    s.q[0] = l[0].lower - 0.25;
    let v = c
        .check(&s)
        .unwrap_or_else(|| panic!("below the lower limit"));
    assert_eq!((v.joint, v.limit), (0, Limit::Position));
    assert!((v.value - 0.25).abs() < 1e-12, "{v:?}");
    assert_eq!(v.bound, 1e-9);
    // Above the upper limit.
    let (mut c, base) = checker_at_rest();
    let mut s = base;
    s.q[1] = l[1].upper + 0.125;
    let v = c
        .check(&s)
        .unwrap_or_else(|| panic!("above the upper limit"));
    assert_eq!((v.joint, v.limit), (1, Limit::Position));
    assert!((v.value - 0.125).abs() < 1e-12, "{v:?}");
    // Velocity and acceleration as reported: bounds with the tolerance.
    let (mut c, base) = checker_at_rest();
    let mut s = base;
    s.qd[3] = -2.0;
    s.q[3] = base.q[3] - 2.0 * DT * 0.5;
    let v = c.check(&s).unwrap_or_else(|| panic!("too fast"));
    assert_eq!((v.joint, v.limit, v.value), (3, Limit::Velocity, 2.0));
    assert_eq!(v.bound, l[3].dynamics.max_velocity * k + 1e-9);
    let (mut c, base) = checker_at_rest();
    let mut s = base;
    s.qdd[4] = 4.0;
    let v = c.check(&s).unwrap_or_else(|| panic!("too hard"));
    assert_eq!((v.joint, v.limit, v.value), (4, Limit::Acceleration, 4.0));
    assert_eq!(v.bound, l[4].dynamics.max_acceleration * k + 1e-9);
    // Jerk: acceleration 0.5 rad/s² switched on in one period.
    let (mut c, base) = checker_at_rest();
    let mut s = base;
    s.qdd[2] = 0.5;
    let v = c.check(&s).unwrap_or_else(|| panic!("too jerky"));
    assert_eq!((v.joint, v.limit), (2, Limit::Jerk));
    assert!((v.value - 0.5 / DT).abs() < 1e-9, "{v:?}");
    assert_eq!(v.bound, l[2].dynamics.max_jerk * k + 1e-6);
    // Finite differences: a jump in position, a jump in velocity.
    let (mut c, base) = checker_at_rest();
    let mut s = base;
    s.q[5] += 0.004;
    let v = c.check(&s).unwrap_or_else(|| panic!("jumped"));
    assert_eq!((v.joint, v.limit), (5, Limit::Velocity));
    assert!((v.value - 0.004 / DT).abs() < 1e-9, "{v:?}");
    assert_eq!(v.bound, l[5].dynamics.max_velocity * k + 1e-6);
    let (mut c, base) = checker_at_rest();
    let mut s = base;
    s.qd[0] = 0.02;
    s.q[0] += 0.5 * 0.02 * DT;
    let v = c.check(&s).unwrap_or_else(|| panic!("velocity jumped"));
    assert_eq!((v.joint, v.limit), (0, Limit::Acceleration));
    assert!((v.value - 0.02 / DT).abs() < 1e-9, "{v:?}");
    assert_eq!(v.bound, l[0].dynamics.max_acceleration * k + 1e-6);
    assert_eq!(c.count(), 2);
}

#[test]
fn the_checker_allows_exactly_its_bounds() {
    let l = limits();
    let k = 1.01;
    // Reported velocity and acceleration exactly at their bounds pass.
    let (mut c, base) = checker_at_rest();
    let mut s = base;
    s.qd[0] = l[0].dynamics.max_velocity * k + 1e-9;
    c.reset();
    assert_eq!(c.check(&s), None);
    let mut s = base;
    s.qdd[1] = l[1].dynamics.max_acceleration * k + 1e-9;
    c.reset();
    assert_eq!(c.check(&s), None);
    // At a position limit, exactly.
    let mut s = base;
    s.q[2] = l[2].lower;
    s.q[4] = l[4].upper;
    c.reset();
    assert_eq!(c.check(&s), None);
    // A change of acceleration, of position and of velocity in one period,
    // each exactly at its bound, passes; one ulp more does not.
    type Edit = fn(&mut Setpoint, f64);
    let cases: [(Edit, f64, Limit); 3] = [
        (
            |s, x| s.qdd[3] += x,
            l[3].dynamics.max_jerk * k + 1e-6,
            Limit::Jerk,
        ),
        (
            |s, x| s.q[3] += x,
            l[3].dynamics.max_velocity * k + 1e-6,
            Limit::Velocity,
        ),
        (
            |s, x| s.qd[3] += x,
            l[3].dynamics.max_acceleration * k + 1e-6,
            Limit::Acceleration,
        ),
    ];
    for (edit, bound, limit) in cases {
        let x = at_bound_over_dt(bound);
        let (mut c, base) = checker_at_rest();
        let mut s = base;
        edit(&mut s, x);
        assert_eq!(c.check(&s), None, "{limit:?} at its bound");
        let (mut c, base) = checker_at_rest();
        let mut s = base;
        edit(&mut s, f64::from_bits(x.to_bits() + 1));
        assert_eq!(c.check(&s).map(|v| v.limit), Some(limit), "{limit:?} past");
    }
}

#[test]
fn a_reset_or_a_resume_sets_what_the_next_setpoint_is_judged_from() {
    let (mut c, base) = checker_at_rest();
    // 0.5 rad away, at rest: a jump from `base`, a fine start on its own.
    let mut far = base;
    far.q[0] += 0.5;
    let mut c2 = c.clone();
    assert_eq!(
        c2.check(&far).map(|v| (v.limit, v.index)),
        Some((Limit::Velocity, 1))
    );
    c.reset();
    assert_eq!(c.check(&far), None, "a new stream starts anywhere");
    // A refused setpoint, then the stream goes on from the last one sent.
    let mut bad = far;
    bad.q[0] -= 0.3;
    assert!(c.check(&bad).is_some());
    let mut next = c.clone();
    assert!(
        next.check(&far).is_some(),
        "without a resume, judged from the refused one"
    );
    c.resume_from(&far);
    assert_eq!(c.check(&far), None, "judged from the last one sent");
    assert_eq!(c.count(), 4);
}

#[test]
fn a_setpoint_with_the_wrong_number_of_joints_is_malformed() {
    let six = q(&[0.0; 6]);
    let five = q(&[0.0; 5]);
    for wrong in 0..3 {
        let (mut c, base) = checker_at_rest();
        let mut s = base;
        match wrong {
            0 => s.q = five,
            1 => s.qd = five,
            _ => s.qdd = five,
        }
        let v = c.check(&s).unwrap_or_else(|| panic!("field {wrong}"));
        assert_eq!(v.limit, Limit::Malformed);
        // After a malformed one the stream starts again.
        let mut far = Setpoint::at_rest(six);
        far.q[2] = 1.0;
        assert_eq!(c.check(&far), None);
    }
}

#[test]
fn a_trajectory_buffer_holds_what_it_was_sized_for() {
    let mut g = MotionGenerator::new(&limits());
    assert_eq!(g.dofs(), 6);
    let from = Setpoint::at_rest(q(&[0.0, -1.0, 1.9, 0.0, -0.9, 0.0]));
    let target = q(&[0.8, -0.4, 1.2, 0.6, 0.3, -1.0]);
    let mut big = SampledTrajectory::with_capacity(DT, 20.0);
    assert!(big.is_empty());
    g.plan_into(&from, &target, &mut big)
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(!big.is_empty());
    assert_eq!(big.dt_s(), DT);
    let d = big.duration_s();
    // The samples cover the duration, every DT, and fit the capacity.
    assert_eq!(big.len(), (d / DT).ceil() as usize + 1);
    assert!(big.len() <= big.capacity());
    // A buffer sized just over the duration holds it; one just under does not.
    let mut fits = SampledTrajectory::with_capacity(DT, d + 0.5 * DT);
    assert!(fits.capacity() >= big.len());
    g.plan_into(&from, &target, &mut fits)
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(fits.samples(), big.samples());
    let mut short = SampledTrajectory::with_capacity(DT, 0.9 * d);
    let r = g.plan_into(&from, &target, &mut short);
    assert!(matches!(r, Err(MotionError::TooLong { .. })), "{r:?}");
    assert!(short.is_empty());
    // Refilled from recorded samples (replay): as many as fit, and no more.
    let cap = fits.capacity();
    let samples = big.samples().to_vec();
    let mut replayed = SampledTrajectory::with_capacity(DT, d + 0.5 * DT);
    assert_eq!(replayed.fill_from(&samples, d, samples.len() - 1), Ok(()));
    assert_eq!(
        (
            replayed.samples(),
            replayed.duration_s(),
            replayed.pass_index()
        ),
        (&samples[..], d, big.pass_index())
    );
    // The view's sample must be one of them.
    assert_eq!(
        replayed.fill_from(&samples, d, samples.len()),
        Err(MotionError::PassOutside {
            pass: samples.len(),
            samples: samples.len()
        })
    );
    assert!(replayed.is_empty());
    let full = vec![samples[0]; cap];
    assert_eq!(replayed.fill_from(&full, 9.0, 3), Ok(()));
    assert_eq!(replayed.pass_index(), 3);
    assert_eq!(replayed.len(), cap);
    let over = vec![samples[0]; cap + 1];
    let capacity_s = (cap - 2) as f64 * DT;
    assert_eq!(
        replayed.fill_from(&over, 9.0, 0),
        Err(MotionError::TooLong {
            duration_s: 9.0,
            capacity_s
        })
    );
    assert!(replayed.is_empty() && replayed.duration_s() == 0.0);
    assert_eq!(replayed.capacity(), cap, "refilling never reallocates");
    // Fault injection moves joint 0 of one sample, and only that.
    let mut hurt = big.clone();
    hurt.corrupt_for_test(3, 0.25);
    assert_eq!(hurt.samples()[3].q[0], big.samples()[3].q[0] + 0.25);
    assert_eq!(hurt.samples()[4], big.samples()[4]);
    hurt.corrupt_for_test(usize::MAX, 1.0);
}

/// Time of the fastest jerk-limited stop of a joint moving at `v` with zero
/// acceleration (the S-curve of `stop_distance`).
fn stop_time(v: f64, a: f64, j: f64) -> f64 {
    let v = v.abs();
    if v >= a * a / j {
        v / a + a / j
    } else {
        2.0 * (v / j).sqrt()
    }
}

proptest! {
    #![proptest_config(config(64, 14))]

    /// From a steady motion the brake never reverses a joint (but for a
    /// sliver), and stops
    /// nearly as soon and as short as the time-optimal S-curve: within 25 %
    /// of its time and 10 % of its distance (measured over 0.02–1.5 rad/s
    /// for four sets of limits: at most 22 % and 9 %).
    #[test]
    fn the_brake_stops_a_steady_motion_nearly_as_fast_as_possible(
        vel in prop::collection::vec(-1.0f64..1.0, 6),
    ) {
        let l = limits();
        let mut sp = Setpoint::at_rest(q(&[0.0, -1.0, 1.5, 0.0, 0.0, 0.0]));
        for i in 0..6 {
            sp.qd[i] = vel[i] * l[i].dynamics.max_velocity;
        }
        let start = sp;
        let mut rest_at = [None; 6];
        for k in 1..5000usize {
            let before = sp;
            let stopped = lhvp_motion::Brake::step(&l, &mut sp, DT);
            for (i, li) in l.iter().enumerate() {
                // It tracks its braking curve a period at a time, so its
                // last step may overshoot rest by a sliver: less than half
                // a period's velocity change at full jerk.
                let sliver = 0.5 * li.dynamics.max_jerk * DT * DT;
                prop_assert!(sp.qd[i] * start.qd[i].signum() >= -sliver, "joint {} reversed at tick {}: {}", i, k, sp.qd[i]);
                if rest_at[i].is_none() && sp.qd[i] == 0.0 && before.qd[i] != 0.0 {
                    rest_at[i] = Some(k);
                }
            }
            if stopped {
                break;
            }
        }
        for (i, li) in l.iter().enumerate() {
            let d = &li.dynamics;
            let (v, a, j) = (start.qd[i], d.max_acceleration, d.max_jerk);
            if v.abs() < 1e-3 {
                continue;
            }
            let t = rest_at[i].map(|k| k as f64 * DT);
            let best = stop_time(v, a, j);
            prop_assert!(t.is_some_and(|t| t <= 1.25 * best + 2.0 * DT), "joint {} v {}: stopped at {:?}, best {}", i, v, t, best);
            let dist = (sp.q[i] - start.q[i]).abs();
            let short = stop_distance(v, a, j);
            prop_assert!(dist <= 1.1 * short + 1e-4 && dist >= 0.99 * short - 1e-4, "joint {} v {}: {} rad, best {}", i, v, dist, short);
        }
    }
}

/// A resume after setpoints were lost judges the next one over the time
/// since: a change the limits allow over five periods passes after five,
/// not after four; only for that one setpoint; and a reset forgets it.
#[test]
fn a_resume_after_lost_setpoints_judges_the_next_over_the_time_since() {
    let (mut c, base) = checker_at_rest();
    let v = limits()[0].dynamics.max_velocity;
    let mut moved = base;
    // 4.5 periods at full speed: within five periods' reach, not four.
    moved.q[0] += 4.5 * v * DT;
    let mut four = c.clone();
    four.resume_after(&base, 4.0);
    assert_eq!(four.check(&moved).map(|v| v.limit), Some(Limit::Velocity));
    c.resume_after(&base, 5.0);
    assert_eq!(c.check(&moved), None);
    // The next is one period after that again.
    let mut again = moved;
    again.q[0] += 4.5 * v * DT;
    assert_eq!(
        c.clone().check(&again).map(|v| v.limit),
        Some(Limit::Velocity)
    );
    // Less than a period counts as one; a reset forgets the resume.
    let mut short = checker_at_rest().0;
    short.resume_after(&base, 0.2);
    assert_eq!(short.check(&moved).map(|v| v.limit), Some(Limit::Velocity));
    let mut forgot = checker_at_rest().0;
    forgot.resume_after(&base, 5.0);
    forgot.reset();
    assert!(forgot.check(&base).is_none());
    assert!(
        forgot.check(&moved).is_some(),
        "judged over one period after the reset"
    );
}

#[test]
fn a_pass_through_reaches_the_view_at_its_speed_at_the_time_asked_then_stops_within_limits() {
    let mut g = MotionGenerator::new(&limits());
    let mut out = SampledTrajectory::with_capacity(DT, 20.0);
    let from = Setpoint::at_rest(q(&[0.0, -1.0, 1.9, 0.0, -0.9, 0.0]));
    let target = q(&[0.5, -0.7, 1.5, 0.3, -0.5, -0.4]);
    let qd = q(&[0.2, 0.1, -0.1, 0.1, 0.15, -0.1]);
    let mut rest = SampledTrajectory::with_capacity(DT, 20.0);
    g.plan_into(&from, &target, &mut rest)
        .unwrap_or_else(|e| panic!("{e}"));
    // Asked for later than the fastest motion to rest there.
    let at = rest.duration_s() + 0.3;
    g.plan_pass_into(&from, &target, &qd, at, &mut out)
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(out.passes_through());
    let k = out.pass_index();
    // The view is the first sample at or after the time asked.
    assert_eq!(k, (at / DT).ceil() as usize, "{k}");
    let v = &out.samples()[k];
    // At most one sample period past the pass: within |qd|·dt + a·dt²/2.
    assert!(v.q.max_abs_diff(&target) < 0.3 * DT + 1e-6, "{:?}", v.q);
    assert!(v.qd.max_abs_diff(&qd) < 3.0 * DT + 1e-6, "{:?}", v.qd);
    // Then to rest, every sample within the limits by both checkers.
    let last = out.at(usize::MAX).unwrap_or_else(|| panic!("empty"));
    assert!(last.qd.as_slice().iter().all(|x| x.abs() < 1e-9));
    assert!(out.tail_s() > 0.0 && out.tail_s() < 0.5, "{}", out.tail_s());
    assert!(
        check_all(&out, &from).is_none(),
        "{:?}",
        check_all(&out, &from)
    );
    // Every joint's speed only falls after the view.
    for w in out.samples()[k..].windows(2) {
        for i in 0..6 {
            assert!(w[1].qd[i].abs() <= w[0].qd[i].abs() + 1e-9);
        }
    }
    // Asked for sooner than the joints can get there: refused, nothing kept.
    let r = g.plan_pass_into(&from, &target, &qd, 0.2, &mut out);
    assert!(matches!(r, Err(MotionError::PassLate { .. })), "{r:?}");
    assert!(out.is_empty());
    // Bad pass-throughs are refused, each for its own reason.
    let mut nan_qd = qd;
    nan_qd[2] = f64::NAN;
    for (v, at) in [(nan_qd, at), (qd, f64::NAN), (qd, 0.0), (qd, -1.0)] {
        let r = g.plan_pass_into(&from, &target, &v, at, &mut out);
        assert_eq!(r, Err(MotionError::NonFinite), "{at}");
        assert!(out.is_empty());
    }
    let r = g.plan_pass_into(&from, &target, &q(&[0.1; 5]), at, &mut out);
    assert!(
        matches!(r, Err(MotionError::DofMismatch { got: 5, .. })),
        "{r:?}"
    );
    // A pass asked for at the time asked, down to the smallest.
    g.plan_pass_into(&from, &target, &qd, f64::MIN_POSITIVE, &mut out)
        .map_or_else(
            |e| assert!(matches!(e, MotionError::PassLate { .. }), "{e}"),
            |()| panic!("no motion reaches the view at once"),
        );
    // A motion to rest has its view at its end.
    assert_eq!(rest.pass_index(), rest.len() - 1);
    assert!(!rest.passes_through() && rest.tail_s() == 0.0);
}
