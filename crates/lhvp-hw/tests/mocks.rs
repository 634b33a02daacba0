//! The mock base and arm on a manual clock.

use lhvp_hw::{
    ArmDriver, ArmFault, BaseFault, MockArm, MockArmConfig, MockBase, MockBaseConfig,
    OdometrySource, TimeNs, Tracking,
};
use lhvp_kin::{JointDynamics, JointLimits, JointVec};
use lhvp_motion::{Limit, Setpoint};
use lhvp_world::BasePath;

fn path() -> BasePath {
    BasePath {
        name: "l".into(),
        points_m: vec![[0.0, 0.0], [4.0, 0.0], [4.0, 3.0]],
    }
}

fn ms(v: u64) -> TimeNs {
    TimeNs(v * 1_000_000)
}

/// Poll every millisecond up to `until_ms`; every distinct message seen.
fn run(base: &mut MockBase, until_ms: u64) -> Vec<lhvp_hw::Odometry> {
    let mut seen: Vec<lhvp_hw::Odometry> = Vec::new();
    for t in 0..=until_ms {
        if let Some(o) = base.poll(ms(t))
            && seen.last().is_none_or(|l| l.seq != o.seq)
        {
            seen.push(o);
        }
    }
    seen
}

#[test]
fn the_base_walks_at_its_speed_and_publishes_at_its_rate() {
    let mut base = MockBase::new(
        path(),
        MockBaseConfig {
            v_mps: 0.5,
            rate_hz: 50.0,
            ..MockBaseConfig::default()
        },
    );
    let msgs = run(&mut base, 1000);
    assert_eq!(msgs.len(), 51, "0, 20, …, 1000 ms");
    for w in msgs.windows(2) {
        assert_eq!(w[1].seq, w[0].seq + 1);
        assert_eq!(w[1].stamp.since(w[0].stamp), 20_000_000);
    }
    let p = base.true_pose(TimeNs::from_secs(10.0));
    assert!(
        (p.x_m - 4.0).abs() < 1e-9 && (p.y_m - 1.0).abs() < 1e-9,
        "{p:?}"
    );
    assert!((p.yaw_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-9);
    assert!(base.finished(TimeNs::from_secs(14.0)) && !base.finished(TimeNs::from_secs(13.9)));
}

#[test]
fn latency_noise_and_dropouts() {
    let cfg = MockBaseConfig {
        latency_s: 0.03,
        ..MockBaseConfig::default()
    };
    let mut base = MockBase::new(path(), cfg);
    for t in [40, 100, 555] {
        let o = base
            .poll(ms(t))
            .unwrap_or_else(|| panic!("nothing at {t} ms"));
        assert!(
            ms(t).since(o.stamp) >= 30_000_000,
            "stamp {:?} at {t} ms",
            o.stamp
        );
        assert!(ms(t).since(o.stamp) < 50_000_000);
    }
    let noisy = |seed| {
        let mut b = MockBase::new(
            path(),
            MockBaseConfig {
                noise_m: 0.02,
                seed,
                ..MockBaseConfig::default()
            },
        );
        run(&mut b, 2000)
    };
    let a = noisy(1);
    assert_eq!(a, noisy(1), "same seed, same noise");
    assert_ne!(a, noisy(2));
    let truth = MockBase::new(path(), MockBaseConfig::default());
    let mean_err: f64 = a
        .iter()
        .map(|o| o.pose.y_m - truth.true_pose(o.stamp).y_m)
        .sum::<f64>()
        / a.len() as f64;
    assert!(
        mean_err.abs() < 0.01
            && a.iter()
                .any(|o| (o.pose.y_m - truth.true_pose(o.stamp).y_m).abs() > 0.005)
    );
    let mut lossy = MockBase::new(
        path(),
        MockBaseConfig {
            dropout: 0.5,
            ..MockBaseConfig::default()
        },
    );
    let n = run(&mut lossy, 10_000).len();
    assert!((150..350).contains(&n), "{n} of 501 messages arrived");
}

#[test]
fn the_base_can_stop_at_every_pose() {
    let cfg = MockBaseConfig {
        stop_every_m: 1.0,
        stop_s: 2.0,
        ..MockBaseConfig::default()
    };
    let base = MockBase::new(path(), cfg);
    assert!((base.progress_m(TimeNs::from_secs(2.0)) - 1.0).abs() < 1e-9);
    assert!((base.progress_m(TimeNs::from_secs(3.9)) - 1.0).abs() < 1e-9);
    assert!((base.progress_m(TimeNs::from_secs(5.0)) - 1.5).abs() < 1e-9);
    let mut b = MockBase::new(path(), cfg);
    let msgs = run(&mut b, 3000);
    assert!(msgs.iter().any(|o| o.v_mps == 0.0) && msgs.iter().any(|o| o.v_mps > 0.0));
}

#[test]
fn base_faults() {
    let mut base = MockBase::new(path(), MockBaseConfig::default());
    base.inject(ms(1000), BaseFault::Stale);
    let msgs = run(&mut base, 3000);
    assert!(
        msgs.last().is_some_and(|o| o.stamp < ms(1000)),
        "no message after the feed went stale"
    );
    let mut base = MockBase::new(path(), MockBaseConfig::default());
    base.inject(ms(500), BaseFault::NaN);
    base.inject(ms(200), BaseFault::Jump(0.7));
    let msgs = run(&mut base, 1000);
    let at = |t: u64| {
        msgs.iter()
            .find(|o| o.stamp == ms(t))
            .map(|o| o.pose.x_m)
            .unwrap_or(-1.0)
    };
    assert!((at(100) - 0.05).abs() < 1e-9);
    assert!((at(300) - (0.15 + 0.7)).abs() < 1e-9);
    assert!(at(600).is_nan());
}

fn limits() -> Vec<JointLimits> {
    let d = JointDynamics {
        max_velocity: 1.0,
        max_acceleration: 2.0,
        max_jerk: 10.0,
    };
    vec![
        JointLimits {
            lower: -3.0,
            upper: 3.0,
            dynamics: d
        };
        2
    ]
}

fn jv(v: &[f64]) -> JointVec {
    JointVec::from_slice(v).unwrap_or(JointVec::zeros(0))
}

#[test]
fn the_arm_tracks_reports_and_checks() {
    let mut arm = MockArm::new(
        &limits(),
        jv(&[0.0, 0.0]),
        MockArmConfig {
            rate_hz: 100.0,
            ..MockArmConfig::default()
        },
    );
    let s0 = arm.poll(ms(0)).unwrap_or_else(|| panic!("no state"));
    assert_eq!((s0.seq, s0.q), (1, jv(&[0.0, 0.0])));
    // A slow, smooth ramp: no violation.
    for k in 1..=100u64 {
        let q = 0.5 * (k as f64 * 0.002).powi(3);
        let mut sp = Setpoint::at_rest(jv(&[q, 0.0]));
        sp.qd[0] = 1.5 * (k as f64 * 0.002).powi(2);
        sp.qdd[0] = 3.0 * (k as f64 * 0.002);
        arm.send(TimeNs(k * 2_000_000), &sp);
    }
    assert!(arm.violations().is_empty(), "{:?}", arm.violations());
    let s = arm.poll(ms(200)).unwrap_or_else(|| panic!());
    assert!((s.q[0] - 0.5 * 0.2f64.powi(3)).abs() < 1e-12);
    assert_eq!(s.seq, 21);
    // A jump (and the acceleration dropping to zero with it) is recorded,
    // as the 101st setpoint.
    arm.send(ms(202), &Setpoint::at_rest(jv(&[1.0, 0.0])));
    assert_eq!(arm.violations().len(), 1);
    assert_eq!(arm.violations()[0].index, 100);
    assert_eq!(arm.violations()[0].limit, Limit::Jerk);
    assert_eq!(arm.received(), 101);
}

#[test]
fn a_lagging_arm_approaches_its_setpoint() {
    let cfg = MockArmConfig {
        tracking: Tracking::Lag(0.1),
        ..MockArmConfig::default()
    };
    let mut arm = MockArm::new(&limits(), jv(&[0.0, 0.0]), cfg);
    arm.send(ms(0), &Setpoint::at_rest(jv(&[1.0, -1.0])));
    let q1 = arm.poll(ms(100)).map(|s| s.q).unwrap_or(jv(&[0.0, 0.0]));
    assert!((q1[0] - (1.0 - (-1.0f64).exp())).abs() < 1e-9, "{q1:?}");
    let q2 = arm.poll(ms(1000)).map(|s| s.q).unwrap_or(jv(&[0.0, 0.0]));
    assert!((q2[1] + 1.0).abs() < 1e-3);
}

#[test]
fn arm_faults() {
    let mut arm = MockArm::new(&limits(), jv(&[0.0, 0.0]), MockArmConfig::default());
    arm.inject(ms(100), ArmFault::Stall);
    let last = (0..=500)
        .filter_map(|t| arm.poll(ms(t)))
        .last()
        .map(|s| s.stamp);
    assert!(last.is_some_and(|t| t < ms(100)));
    let mut arm = MockArm::new(&limits(), jv(&[0.0, 0.0]), MockArmConfig::default());
    arm.inject(ms(50), ArmFault::NaN);
    assert!(arm.poll(ms(60)).is_some_and(|s| s.q[0].is_nan()));
    // A NaN setpoint is recorded and not followed.
    let mut arm = MockArm::new(&limits(), jv(&[0.0, 0.0]), MockArmConfig::default());
    arm.send(ms(2), &Setpoint::at_rest(jv(&[f64::NAN, 0.0])));
    assert_eq!(
        arm.violations().first().map(|v| v.limit),
        Some(Limit::Malformed)
    );
    assert_eq!(arm.q(), jv(&[0.0, 0.0]));
}

/// A smooth ramp of `n` setpoints every 2 ms from rest: joint 0 at
/// q = 0.5 t³ (within the limits for t ≤ 0.25 s).
fn ramp(k: u64) -> Setpoint {
    let t = k as f64 * 0.002;
    let mut sp = Setpoint::at_rest(jv(&[0.5 * t.powi(3), 0.0]));
    sp.qd[0] = 1.5 * t * t;
    sp.qdd[0] = 3.0 * t;
    sp
}

/// After a gap in the sequence, or a new writer, the next setpoint must
/// continue from the arm's measured state within the limits: a stream
/// 2.02 rad from the arm (a second publisher that took the slot of a dead
/// executor) is refused, every setpoint of it, and the arm stays where it
/// was; a stream that goes on where the arm is, after setpoints were lost,
/// is followed (before: a gap reset the checker, and the arm followed the
/// jump with "0 beyond a limit").
#[test]
fn after_a_gap_a_setpoint_must_continue_from_the_arms_state_or_is_refused() {
    let mut arm = MockArm::new(&limits(), jv(&[0.0, 0.0]), MockArmConfig::default());
    for k in 1..=50u64 {
        arm.send(TimeNs(k * 2_000_000), &ramp(k));
    }
    assert_eq!((arm.violations().len(), arm.refused()), (0, 0));
    // Ten setpoints lost: the 61st continues the motion, 11 periods on.
    arm.gap(10);
    arm.send(TimeNs(61 * 2_000_000), &ramp(61));
    assert_eq!(arm.refused(), 0, "{:?}", arm.violations());
    assert_eq!(arm.q(), ramp(61).q);
    // The writer changes (a new one starts its own sequence) and sends 100
    // setpoints 2.02 rad away: each refused, none followed.
    let here = arm.q();
    arm.gap(0);
    for k in 0..100u64 {
        let mut far = Setpoint::at_rest(here);
        far.q[0] += 2.02;
        arm.send(TimeNs((62 + k) * 2_000_000), &far);
        assert_eq!(arm.q(), here, "setpoint {k} of the stream was followed");
    }
    assert_eq!(arm.refused(), 100);
    assert_eq!(arm.violations().len(), 100);
    assert_eq!(arm.gaps(), 2);
    // A writer that goes on from where the arm is, at rest, is followed.
    let mut hold = Setpoint::at_rest(here);
    hold.qd = ramp(61).qd;
    hold.qdd = ramp(61).qdd;
    arm.send(TimeNs(162 * 2_000_000), &hold);
    assert_eq!(arm.refused(), 100, "{:?}", arm.violations().last());
    assert_eq!(arm.q(), here);
}

/// A setpoint beyond a limit is refused, not followed, also without a gap;
/// the stream resumes from the arm's state.
#[test]
fn a_setpoint_beyond_a_limit_is_refused_and_the_stream_resumes_from_the_arm() {
    let mut arm = MockArm::new(&limits(), jv(&[0.0, 0.0]), MockArmConfig::default());
    for k in 1..=20u64 {
        arm.send(TimeNs(k * 2_000_000), &ramp(k));
    }
    let mut jump = ramp(21);
    jump.q[1] = 0.5;
    arm.send(TimeNs(21 * 2_000_000), &jump);
    assert_eq!(arm.refused(), 1);
    assert_eq!(arm.q(), ramp(20).q, "the jump was followed");
    // The next of the ramp is two periods on from the last followed: fine.
    arm.send(TimeNs(22 * 2_000_000), &ramp(22));
    assert_eq!(arm.refused(), 1, "{:?}", arm.violations());
    assert_eq!(arm.q(), ramp(22).q);
}

/// After a gap the next setpoint may be as many periods on as went by by
/// count (the lost ones, and any refused, delivered in a burst: the clock
/// hardly moved) or by the clock (the writer stalled, nothing counted
/// lost), whichever is longer, and no more.
#[test]
fn after_a_gap_the_allowance_is_the_longer_of_the_count_and_the_clock() {
    let fresh = || {
        let mut arm = MockArm::new(&limits(), jv(&[0.0, 0.0]), MockArmConfig::default());
        for k in 1..=50u64 {
            arm.send(TimeNs(k * 2_000_000), &ramp(k));
        }
        arm
    };
    // By count: ten lost, the 61st comes one period after the 50th.
    let mut arm = fresh();
    arm.gap(10);
    arm.send(TimeNs(51 * 2_000_000), &ramp(61));
    assert_eq!(arm.refused(), 0, "by count: {:?}", arm.violations());
    // By the clock: nothing lost, the writer silent for ten periods.
    let mut arm = fresh();
    arm.gap(0);
    arm.send(TimeNs(61 * 2_000_000), &ramp(61));
    assert_eq!(arm.refused(), 0, "by the clock: {:?}", arm.violations());
    // By neither: one period on by both, eleven by the ramp.
    let mut arm = fresh();
    arm.gap(0);
    arm.send(TimeNs(51 * 2_000_000), &ramp(61));
    assert_eq!(arm.refused(), 1, "allowed beyond the count and the clock");
    // A refused setpoint counts: the next, at the same instant, is two
    // periods on from the last followed.
    let mut arm = fresh();
    let mut jump = ramp(51);
    jump.q[1] = 0.5;
    arm.send(TimeNs(51 * 2_000_000), &jump);
    arm.send(TimeNs(51 * 2_000_000), &ramp(52));
    assert_eq!(arm.refused(), 1, "{:?}", arm.violations());
    assert_eq!(arm.q(), ramp(52).q);
}
